// The built-in stage types: one registration per type (its name, its
// options and its factory). The options' keys, checks and docs are their
// description (`visit` in each options header, options_description.hpp),
// which reads the YAML map stagvio.<stage>.<type>, validates it and lists
// it (`stagvio config --defaults`, the key table of docs/configuration.md).
// A new type is one more registration here, in its stage's section; its
// options go in Config::stage_options via makeStageRegistration unless the
// CLI or tests need a typed Config field (then `typed` below).

#include "pipeline/builtin_stages.hpp"

#include "stagvio/detection/darknet_yolo_detector.hpp"
#include "stagvio/detection/null_detector.hpp"
#include "stagvio/detection/onnx_yolo_detector.hpp"
#include "stagvio/detection/replay_detector.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "stagvio/estimation/strapdown_estimator.hpp"
#include "stagvio/frontend/anms_redistributor.hpp"
#include "stagvio/frontend/klt_feature_tracker.hpp"
#include "stagvio/frontend/vins_redistributor.hpp"
#include "stagvio/refinement/identity_mask_refiner.hpp"
#include "stagvio/refinement/morphological_mask_refiner.hpp"
#include "stagvio/segmentation/box_segmenter.hpp"
#include "stagvio/segmentation/grabcut_segmenter.hpp"
#include "stagvio/segmentation/oracle_segmenter.hpp"
#include "stagvio/segmentation/sam_like_segmenter.hpp"
#include "stagvio/segmentation/sam_onnx_segmenter.hpp"
#include "stagvio/tracking/adaptive_kalman_prompt_tracker.hpp"
#include "stagvio/tracking/passthrough_prompt_tracker.hpp"

namespace stagvio::detail {

namespace {

// A built-in type whose options are a typed Config field, described by
// their `visit`.
template <typename Interface, typename Options>
StageRegistration<Interface> typed(const char* type, Options Config::*field,
                                   std::function<std::unique_ptr<Interface>(const StageContext&)> make) {
  const std::string path = std::string("stagvio.") + StageTraits<Interface>::name + "." + type;
  StageRegistration<Interface> r;
  r.type = type;
  r.read = [field](OptionsReader& o, Config* c) { o.read(&(c->*field)); };
  r.validate = [field, path](const Config& c) { return validateOptions(c.*field, path); };
  r.describe = [field, path](const Config& c) { return describeOptions(c.*field, path); };
  r.make = std::move(make);
  return r;
}

// Model files are checked by the stage's constructor (IoError); report them against the config key.
template <typename Make>
auto withKey(const StageContext& x, const std::string& key, Make make) {
  try {
    return make();
  } catch (const IoError& e) {
    x.fail(key, e.what());
  }
}

// ---- detector -------------------------------------------------------------
void registerDetectors(StageRegistry& r) {
  using detection::IDetector;
  r.add<IDetector>({"none", nullptr, nullptr,
                    [](const StageContext&) -> std::unique_ptr<IDetector> {
                      return std::make_unique<detection::NullDetector>();
                    },
                    nullptr});
  r.add<IDetector>({"replay",
                    [](OptionsReader& o, Config* c) { o.readPath("file", &c->replay_detections_file); },
                    nullptr,
                    [](const StageContext& x) -> std::unique_ptr<IDetector> {
                      const std::string key = "stagvio.detector.replay.file";
                      if (x.config.replay_detections_file.empty()) x.fail(key, "required by the replay detector");
                      return withKey(x, key, [&]() -> std::unique_ptr<IDetector> {
                        return std::make_unique<detection::ReplayDetector>(x.config.replay_detections_file);
                      });
                    },
                    [](const Config& c) {
                      return std::vector<OptionsKeyInfo>{{"stagvio.detector.replay.file", "path",
                                                          optionText(c.replay_detections_file),
                                                          "detection-replay CSV (required by replay)"}};
                    }});
  r.add(typed<IDetector, detection::OnnxYoloDetectorOptions>(
      "onnx_yolo", &Config::onnx_yolo_detector,
      [](const StageContext& x) {
        return withKey(x, "stagvio.detector.onnx_yolo.model", [&]() -> std::unique_ptr<IDetector> {
          return std::make_unique<detection::OnnxYoloDetector>(x.config.onnx_yolo_detector);
        });
      }));
  r.add(typed<IDetector, detection::DarknetYoloDetectorOptions>(
      "darknet_yolo", &Config::darknet_yolo_detector,
      [](const StageContext& x) {
        return withKey(x, "stagvio.detector.darknet_yolo.cfg/weights", [&]() -> std::unique_ptr<IDetector> {
          return std::make_unique<detection::DarknetYoloDetector>(x.config.darknet_yolo_detector);
        });
      }));
}

// ---- prompt_tracker -------------------------------------------------------
void registerPromptTrackers(StageRegistry& r) {
  using tracking::IPromptTracker;
  r.add(typed<IPromptTracker, tracking::PassthroughPromptTrackerOptions>(
      "passthrough", &Config::passthrough_prompt_tracker,
      [](const StageContext& x) -> std::unique_ptr<IPromptTracker> {
        return std::make_unique<tracking::PassthroughPromptTracker>(x.config.passthrough_prompt_tracker);
      }));
  r.add(typed<IPromptTracker, tracking::AdaptiveKalmanPromptTrackerOptions>(
      "adaptive_kalman", &Config::adaptive_kalman_prompt_tracker,
      [](const StageContext& x) -> std::unique_ptr<IPromptTracker> {
        return std::make_unique<tracking::AdaptiveKalmanPromptTracker>(x.config.adaptive_kalman_prompt_tracker);
      }));
}

// ---- segmenter ------------------------------------------------------------
void registerSegmenters(StageRegistry& r) {
  using segmentation::ISegmenter;
  r.add(typed<ISegmenter, segmentation::BoxSegmenterOptions>(
      "box", &Config::box_segmenter,
      [](const StageContext& x) -> std::unique_ptr<ISegmenter> {
        return std::make_unique<segmentation::BoxSegmenter>(x.config.box_segmenter);
      }));
  r.add(typed<ISegmenter, segmentation::GrabCutSegmenterOptions>(
      "grabcut", &Config::grabcut_segmenter,
      [](const StageContext& x) -> std::unique_ptr<ISegmenter> {
        return std::make_unique<segmentation::GrabCutSegmenter>(x.config.grabcut_segmenter);
      }));
  StageRegistration<ISegmenter> oracle = typed<ISegmenter, segmentation::OracleSegmenterOptions>(
      "oracle", &Config::oracle_segmenter,
      [](const StageContext& x) -> std::unique_ptr<ISegmenter> {
        // A dataset's own instance images win over the config's folder.
        if (x.instances) return std::make_unique<segmentation::OracleSegmenter>(x.config.oracle_segmenter, x.instances);
        const std::string key = "stagvio.segmenter.oracle.instances_dir";
        if (x.config.oracle_instances_dir.empty()) x.fail(key, "required by the oracle segmenter");
        return withKey(x, key, [&]() -> std::unique_ptr<ISegmenter> {
          return std::make_unique<segmentation::OracleSegmenter>(
              x.config.oracle_segmenter,
              std::make_shared<segmentation::InstanceImageDirectory>(x.config.oracle_instances_dir));
        });
      });
  // instances_dir is the Config's (the sam_like segmenter reads it too).
  oracle.read = [read = oracle.read](OptionsReader& o, Config* c) {
    o.readPath("instances_dir", &c->oracle_instances_dir);
    read(o, c);
  };
  oracle.describe = [describe = oracle.describe](const Config& c) {
    std::vector<OptionsKeyInfo> keys{{"stagvio.segmenter.oracle.instances_dir", "path", optionText(c.oracle_instances_dir),
                                      "folder of 16-bit instance-id images <stamp>.png (required by oracle, sam_like)"}};
    for (OptionsKeyInfo& k : describe(c)) keys.push_back(std::move(k));
    return keys;
  };
  r.add(std::move(oracle));
  r.add(typed<ISegmenter, segmentation::SamLikeSegmenterOptions>(
      "sam_like", &Config::sam_like_segmenter,
      [](const StageContext& x) -> std::unique_ptr<ISegmenter> {
        // The oracle's true masks (the dataset's instance images, or
        // stagvio.segmenter.oracle.instances_dir), degraded like a box-prompted SAM's.
        segmentation::SamLikeSegmenterOptions o = x.config.sam_like_segmenter;
        o.oracle = x.config.oracle_segmenter;
        if (x.instances) return std::make_unique<segmentation::SamLikeSegmenter>(o, x.instances);
        const std::string key = "stagvio.segmenter.oracle.instances_dir";
        if (x.config.oracle_instances_dir.empty()) x.fail(key, "required by the sam_like segmenter");
        return withKey(x, key, [&]() -> std::unique_ptr<ISegmenter> {
          return std::make_unique<segmentation::SamLikeSegmenter>(
              o, std::make_shared<segmentation::InstanceImageDirectory>(x.config.oracle_instances_dir));
        });
      }));
  r.add(typed<ISegmenter, segmentation::SamOnnxSegmenterOptions>(
      "sam_onnx", &Config::sam_onnx_segmenter,
      [](const StageContext& x) {
        return withKey(x, "stagvio.segmenter.sam_onnx.encoder/decoder", [&]() -> std::unique_ptr<ISegmenter> {
          return std::make_unique<segmentation::SamOnnxSegmenter>(x.config.sam_onnx_segmenter);
        });
      }));
}

// ---- mask_refiner ---------------------------------------------------------
void registerMaskRefiners(StageRegistry& r) {
  using refinement::IMaskRefiner;
  r.add<IMaskRefiner>({"identity", nullptr, nullptr,
                       [](const StageContext&) -> std::unique_ptr<IMaskRefiner> {
                         return std::make_unique<refinement::IdentityMaskRefiner>();
                       },
                       nullptr});
  r.add(typed<IMaskRefiner, refinement::MorphologicalMaskRefinerOptions>(
      "morphological", &Config::morphological_mask_refiner,
      [](const StageContext& x) -> std::unique_ptr<IMaskRefiner> {
        return std::make_unique<refinement::MorphologicalMaskRefiner>(x.config.morphological_mask_refiner);
      }));
}

// ---- feature_tracker ------------------------------------------------------
void registerFeatureTrackers(StageRegistry& r) {
  using frontend::IFeatureTracker;
  r.add(typed<IFeatureTracker, frontend::KltFeatureTrackerOptions>(
      "klt", &Config::klt_feature_tracker,
      [](const StageContext& x) -> std::unique_ptr<IFeatureTracker> {
        return std::make_unique<frontend::KltFeatureTracker>(
            x.config.klt_feature_tracker, std::shared_ptr<const CameraModel>(makeCamera(x.config.camera)));
      }));
}

// ---- redistributor --------------------------------------------------------
void registerRedistributors(StageRegistry& r) {
  using frontend::IFeatureRedistributor;
  r.add(typed<IFeatureRedistributor, frontend::VinsRedistributorOptions>(
      "vins", &Config::vins_redistributor,
      [](const StageContext& x) -> std::unique_ptr<IFeatureRedistributor> {
        return std::make_unique<frontend::VinsRedistributor>(x.config.vins_redistributor);
      }));
  r.add(typed<IFeatureRedistributor, frontend::AnmsRedistributorOptions>(
      "anms", &Config::anms_redistributor,
      [](const StageContext& x) -> std::unique_ptr<IFeatureRedistributor> {
        return std::make_unique<frontend::AnmsRedistributor>(x.config.anms_redistributor);
      }));
}

// ---- estimator ------------------------------------------------------------
void registerEstimators(StageRegistry& r) {
  using estimation::IEstimator;
  r.add(typed<IEstimator, estimation::StrapdownEstimatorOptions>(
      "strapdown", &Config::strapdown_estimator,
      [](const StageContext& x) -> std::unique_ptr<IEstimator> {
        return std::make_unique<estimation::StrapdownEstimator>(x.config.strapdown_estimator);
      }));
  r.add(typed<IEstimator, estimation::SlidingWindowEstimatorOptions>(
      "sliding_window", &Config::sliding_window_estimator,
      [](const StageContext& x) -> std::unique_ptr<IEstimator> {
        if (x.config.cam1) {
          return std::make_unique<estimation::SlidingWindowEstimator>(
              x.config.sliding_window_estimator, x.config.imu, x.config.T_body_cam, x.config.cam1->T_body_cam);
        }
        return std::make_unique<estimation::SlidingWindowEstimator>(x.config.sliding_window_estimator, x.config.imu,
                                                                    x.config.T_body_cam);
      }));
}

}  // namespace

void registerBuiltinStages(StageRegistry& r) {
  registerDetectors(r);
  registerPromptTrackers(r);
  registerSegmenters(r);
  registerMaskRefiners(r);
  registerFeatureTrackers(r);
  registerRedistributors(r);
  registerEstimators(r);
}

}  // namespace stagvio::detail
