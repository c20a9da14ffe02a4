#include "stagvio/pipeline/stage_factory.hpp"

#include "stagvio/pipeline/stage_registry.hpp"

namespace stagvio {

namespace {

// Builds the type a config selects for the stage of `Interface`.
template <typename Interface>
std::unique_ptr<Interface> make(const Config& c, std::shared_ptr<segmentation::IInstanceImageSource> instances = nullptr) {
  const std::string stage = StageTraits<Interface>::name;
  const std::string& type = c.*StageTraits<Interface>::type;
  const StageContext context{c, std::move(instances)};
  const StageRegistration<Interface>* r = StageRegistry::instance().find<Interface>(type);
  if (r == nullptr) {
    std::string known;
    for (const std::string& k : knownStageTypes(stage)) known += (known.empty() ? "" : ", ") + k;
    context.fail("stagvio." + stage + ".type", "unknown type '" + type + "' (known: " + known + ")");
  }
  std::unique_ptr<Interface> stage_object = r->make(context);
  if (!stage_object) context.fail("stagvio." + stage + ".type", "the factory of type '" + type + "' returned null");
  return stage_object;
}

}  // namespace

std::vector<std::string> knownStageTypes(const std::string& stage) { return StageRegistry::instance().types(stage); }

std::unique_ptr<detection::IDetector> makeDetector(const Config& c) { return make<detection::IDetector>(c); }
std::unique_ptr<tracking::IPromptTracker> makePromptTracker(const Config& c) { return make<tracking::IPromptTracker>(c); }
std::unique_ptr<segmentation::ISegmenter> makeSegmenter(const Config& c) { return make<segmentation::ISegmenter>(c); }
std::unique_ptr<segmentation::ISegmenter> makeSegmenter(const Config& c,
                                                        std::shared_ptr<segmentation::IInstanceImageSource> instances) {
  return make<segmentation::ISegmenter>(c, std::move(instances));
}
std::unique_ptr<refinement::IMaskRefiner> makeMaskRefiner(const Config& c) { return make<refinement::IMaskRefiner>(c); }
std::unique_ptr<frontend::IFeatureTracker> makeFeatureTracker(const Config& c) {
  return make<frontend::IFeatureTracker>(c);
}
std::unique_ptr<frontend::IFeatureRedistributor> makeRedistributor(const Config& c) {
  return make<frontend::IFeatureRedistributor>(c);
}
std::unique_ptr<estimation::IEstimator> makeEstimator(const Config& c) { return make<estimation::IEstimator>(c); }

std::unique_ptr<frontend::StereoMatcher> makeStereoMatcher(const Config& c) {
  if (!c.cam1) return nullptr;
  try {
    return std::make_unique<frontend::StereoMatcher>(c.stereo, c.camera, c.cam1->camera,
                                                     c.T_body_cam.inverse() * c.cam1->T_body_cam);
  } catch (const InvalidArgumentError& e) {
    throw ConfigError((c.source_path.empty() ? std::string("config") : c.source_path) + ": " + e.what());
  }
}

PipelineStages makeStages(const Config& c) { return makeStages(c, nullptr); }

PipelineStages makeStages(const Config& c, std::shared_ptr<segmentation::IInstanceImageSource> instances) {
  PipelineStages s;
  s.detector = makeDetector(c);
  s.prompt_tracker = makePromptTracker(c);
  s.segmenter = makeSegmenter(c, std::move(instances));
  s.mask_refiner = makeMaskRefiner(c);
  s.feature_tracker = makeFeatureTracker(c);
  s.redistributor = makeRedistributor(c);
  s.estimator = makeEstimator(c);
  s.stereo_matcher = makeStereoMatcher(c);
  return s;
}

}  // namespace stagvio
