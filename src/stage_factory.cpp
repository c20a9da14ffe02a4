#include "stagvio/stage_factory.hpp"

#include <map>

#include "stagvio/backend/sliding_window_estimator.hpp"
#include "stagvio/box_segmenter.hpp"
#include "stagvio/identity_mask_refiner.hpp"
#include "stagvio/klt_feature_tracker.hpp"
#include "stagvio/null_detector.hpp"
#include "stagvio/passthrough_prompt_tracker.hpp"
#include "stagvio/strapdown_estimator.hpp"
#include "stagvio/vins_redistributor.hpp"

namespace stagvio {

namespace {

const std::map<std::string, std::vector<std::string>>& typeTable() {
  static const std::map<std::string, std::vector<std::string>> table = {
      {"detector", {"none"}},          {"prompt_tracker", {"passthrough"}}, {"segmenter", {"box"}},
      {"mask_refiner", {"identity"}}, {"feature_tracker", {"klt"}},        {"redistributor", {"vins"}},
      {"estimator", {"strapdown", "sliding_window"}},
  };
  return table;
}

[[noreturn]] void unknownType(const Config& c, const std::string& stage, const std::string& type) {
  std::string known;
  for (const std::string& k : knownStageTypes(stage)) known += (known.empty() ? "" : ", ") + k;
  throw ConfigError((c.source_path.empty() ? std::string("config") : c.source_path) + ": key 'stagvio." + stage +
                    ".type': unknown type '" + type + "' (known: " + known + ")");
}

}  // namespace

std::vector<std::string> knownStageTypes(const std::string& stage) {
  const auto it = typeTable().find(stage);
  return it == typeTable().end() ? std::vector<std::string>{} : it->second;
}

std::unique_ptr<IDetector> makeDetector(const Config& c) {
  if (c.detector_type == "none") return std::make_unique<NullDetector>();
  unknownType(c, "detector", c.detector_type);
}

std::unique_ptr<IPromptTracker> makePromptTracker(const Config& c) {
  if (c.prompt_tracker_type == "passthrough") {
    return std::make_unique<PassthroughPromptTracker>(c.passthrough_prompt_tracker);
  }
  unknownType(c, "prompt_tracker", c.prompt_tracker_type);
}

std::unique_ptr<ISegmenter> makeSegmenter(const Config& c) {
  if (c.segmenter_type == "box") return std::make_unique<BoxSegmenter>(c.box_segmenter);
  unknownType(c, "segmenter", c.segmenter_type);
}

std::unique_ptr<IMaskRefiner> makeMaskRefiner(const Config& c) {
  if (c.mask_refiner_type == "identity") return std::make_unique<IdentityMaskRefiner>();
  unknownType(c, "mask_refiner", c.mask_refiner_type);
}

std::unique_ptr<IFeatureTracker> makeFeatureTracker(const Config& c) {
  if (c.feature_tracker_type == "klt") {
    return std::make_unique<KltFeatureTracker>(c.klt_feature_tracker,
                                               std::shared_ptr<const CameraModel>(makeCamera(c.camera)));
  }
  unknownType(c, "feature_tracker", c.feature_tracker_type);
}

std::unique_ptr<IFeatureRedistributor> makeRedistributor(const Config& c) {
  if (c.redistributor_type == "vins") return std::make_unique<VinsRedistributor>(c.vins_redistributor);
  unknownType(c, "redistributor", c.redistributor_type);
}

std::unique_ptr<IEstimator> makeEstimator(const Config& c) {
  if (c.estimator_type == "strapdown") return std::make_unique<StrapdownEstimator>(c.strapdown_estimator);
  if (c.estimator_type == "sliding_window") {
    return std::make_unique<SlidingWindowEstimator>(c.sliding_window_estimator, c.imu, c.T_body_cam);
  }
  unknownType(c, "estimator", c.estimator_type);
}

PipelineStages makeStages(const Config& c) {
  PipelineStages s;
  s.detector = makeDetector(c);
  s.prompt_tracker = makePromptTracker(c);
  s.segmenter = makeSegmenter(c);
  s.mask_refiner = makeMaskRefiner(c);
  s.feature_tracker = makeFeatureTracker(c);
  s.redistributor = makeRedistributor(c);
  s.estimator = makeEstimator(c);
  return s;
}

}  // namespace stagvio
