#pragma once
/// \file pipeline/config.hpp
/// The configuration of a whole pipeline, loaded from a YAML file with
/// cv::FileStorage.
///
/// Top-level keys use VINS-Mono / VINS-Fusion names so existing VINS camera
/// configs load unchanged: model_type, image_width, image_height,
/// distortion_parameters {k1 k2 p1 p2}, projection_parameters {fx fy cx cy}
/// (KANNALA_BRANDT: {k2 k3 k4 k5 mu mv u0 v0}), extrinsicRotation and
/// extrinsicTranslation (camera-to-IMU, i.e. T_body_cam) or VINS-Fusion's
/// body_T_cam0 (4x4), cam0_calib (a camera file relative to this one),
/// num_of_cam (1 or 2) with cam1_calib and body_T_cam1 for a stereo rig,
/// acc_n, gyr_n, acc_w, gyr_w, g_norm, max_cnt, min_dist, td, equalize,
/// F_threshold. Other VINS keys
/// are ignored. Everything new lives in a `stagvio:` map whose unknown keys
/// are errors (to catch typos); see docs/configuration.md.

#include <any>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "stagvio/tracking/adaptive_kalman_prompt_tracker.hpp"
#include "stagvio/frontend/anms_redistributor.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "stagvio/segmentation/box_segmenter.hpp"
#include "stagvio/core/camera.hpp"
#include "stagvio/detection/darknet_yolo_detector.hpp"
#include "stagvio/export.hpp"
#include "stagvio/segmentation/grabcut_segmenter.hpp"
#include "stagvio/core/imu.hpp"
#include "stagvio/frontend/klt_feature_tracker.hpp"
#include "stagvio/frontend/stereo_matcher.hpp"
#include "stagvio/refinement/morphological_mask_refiner.hpp"
#include "stagvio/detection/onnx_yolo_detector.hpp"
#include "stagvio/segmentation/oracle_segmenter.hpp"
#include "stagvio/segmentation/sam_like_segmenter.hpp"
#include "stagvio/tracking/passthrough_prompt_tracker.hpp"
#include "stagvio/pipeline/options_description.hpp"
#include "stagvio/pipeline/pipeline.hpp"
#include "stagvio/core/pose.hpp"
#include "stagvio/segmentation/sam_onnx_segmenter.hpp"
#include "stagvio/estimation/strapdown_estimator.hpp"
#include "stagvio/frontend/vins_redistributor.hpp"

namespace stagvio {

/// The second camera of a stereo rig (VINS-Fusion: num_of_cam: 2,
/// cam1_calib, body_T_cam1).
struct STAGVIO_EXPORT SecondCameraConfig {
  CameraOptions camera;
  Pose3 T_body_cam;  ///< cam1-to-body (IMU) extrinsic
  /// Smallest distance between cam0's and cam1's centres Config::validate
  /// accepts, m: a rig without a baseline observes no depth.
  static constexpr double kMinBaselineM = 0.001;
};

struct STAGVIO_EXPORT Config {
  CameraOptions camera;
  Pose3 T_body_cam;  ///< camera-to-body (IMU) extrinsic (cam0, the left camera)
  /// Present for a stereo rig (num_of_cam: 2): the right camera. Absent:
  /// mono, whatever images a dataset holds.
  std::optional<SecondCameraConfig> cam1;
  /// Options of the left-right matcher (`stagvio.stereo`), used when cam1 is set.
  frontend::StereoMatcherOptions stereo;
  ImuNoiseOptions imu;
  Duration td = 0;   ///< camera clock offset: t_imu = t_cam + td, ns (YAML: seconds)

  // Stage selection (stagvio: <stage>: type). The registered types are
  // listed by knownStageTypes (stage_factory.hpp, stage_registry.hpp).
  std::string detector_type = "none";
  // Defaults are the paper's chain where it has a stage; baselines by name.
  std::string prompt_tracker_type = "adaptive_kalman";  ///< Eq. 1-3
  std::string segmenter_type = "box";
  std::string mask_refiner_type = "morphological";  ///< the paper's Eq. 5-6
  std::string feature_tracker_type = "klt";
  std::string redistributor_type = "anms";  ///< ANMS + D_min (paper); "vins" is the baseline
  std::string estimator_type = "sliding_window";  ///< the paper's back-end; "strapdown" is IMU-only

  // Options of the built-in stage types (typed fields, set directly by
  // tests and the CLI). Types registered with registerStageType (a host's,
  // or a newer built-in's) keep theirs in `stage_options` instead.
  /// Model paths (model, cfg, weights, encoder, decoder) are resolved against the config's folder.
  detection::OnnxYoloDetectorOptions onnx_yolo_detector;
  detection::DarknetYoloDetectorOptions darknet_yolo_detector;
  segmentation::SamOnnxSegmenterOptions sam_onnx_segmenter;
  tracking::PassthroughPromptTrackerOptions passthrough_prompt_tracker;
  tracking::AdaptiveKalmanPromptTrackerOptions adaptive_kalman_prompt_tracker;
  segmentation::BoxSegmenterOptions box_segmenter;
  segmentation::GrabCutSegmenterOptions grabcut_segmenter;
  segmentation::OracleSegmenterOptions oracle_segmenter;
  /// `sam_like`: the oracle's masks degraded like a box-prompted SAM's; reads the
  /// oracle's instance images and uses oracle_segmenter for the true masks.
  segmentation::SamLikeSegmenterOptions sam_like_segmenter;
  /// Directory of the oracle's 16-bit instance-id images (`<stamp>.png`);
  /// relative paths in the file are resolved against the config's folder.
  std::string oracle_instances_dir;
  refinement::MorphologicalMaskRefinerOptions morphological_mask_refiner;
  frontend::KltFeatureTrackerOptions klt_feature_tracker;
  frontend::VinsRedistributorOptions vins_redistributor;  ///< max_cnt, min_dist at top level
  frontend::AnmsRedistributorOptions anms_redistributor;  ///< max_cnt at top level
  estimation::StrapdownEstimatorOptions strapdown_estimator;
  estimation::SlidingWindowEstimatorOptions sliding_window_estimator;
  PipelineOptions pipeline;  ///< the image size is the camera's

  /// Options of the types registered with registerStageType
  /// (stage_registry.hpp), keyed "<stage>.<type>" ("detector.my_blob"), each
  /// holding that type's options struct. loadConfig fills one entry per such
  /// type; a missing entry means the struct's defaults.
  std::map<std::string, std::any> stage_options;

  /// The options of a registered type (its defaults when absent). Throws
  /// InvalidArgumentError when the entry holds another type.
  template <typename Options>
  Options stageOptions(const std::string& stage, const std::string& type) const {
    const auto it = stage_options.find(stage + "." + type);
    if (it == stage_options.end()) return Options{};
    if (const Options* o = std::any_cast<Options>(&it->second)) return *o;
    throwWrongOptionsType(stage + "." + type);
  }
  template <typename Options>
  void setStageOptions(const std::string& stage, const std::string& type, Options options) {
    stage_options[stage + "." + type] = std::move(options);
  }

  /// Detection-replay file of the `replay` detector (relative paths in the
  /// file are resolved against the config's folder).
  std::string replay_detections_file;

  /// The YAML text it was parsed from: sections owned by other libraries
  /// (`stagvio.rosbag`, read by stagvio::dataset::rosbagOptions) and by
  /// host-registered stage types are read from it.
  std::string source_yaml;

  std::string source_path;  ///< file it was loaded from, for messages
  /// The camera files it read (cam0_calib, cam1_calib), as opened: inputs
  /// that no output may replace.
  std::vector<std::string> calibration_files;

  /// What loading left at a default or ignored that a run should say: a
  /// calibration item not given (the camera-IMU extrinsic, the IMU noise)
  /// and VINS keys that look like a typo of a known one ("unknown key
  /// 'acc_nn' ignored; did you mean 'acc_n'?"). `stagvio run` prints each
  /// and lists them in summary.json (`config_warnings`).
  std::vector<std::string> warnings;

  /// Validates every options struct (the registered types' too) and, for a
  /// stereo rig, cam1's camera, a finite T_body_cam1 and a baseline of at
  /// least SecondCameraConfig::kMinBaselineM; a
  /// described option's message names its YAML key
  /// ("stagvio.feature_tracker.klt.window_size: must be ..."), the top-level
  /// VINS keys' the field ("CameraOptions.fx: ...").
  Status validate() const;

 private:
  [[noreturn]] static void throwWrongOptionsType(const std::string& key);
};

/// Loads and validates a config file. Throws ConfigError naming the file and
/// the offending key (unreadable or empty file, YAML syntax error with its
/// line, wrong type, unknown stagvio key, invalid value: the YAML key of the
/// option, e.g. `stagvio.redistributor.anms.max_features`).
STAGVIO_EXPORT Config loadConfig(const std::string& path);

/// Parses a config from YAML text (`source_name` is used in messages).
STAGVIO_EXPORT Config parseConfig(const std::string& yaml, const std::string& source_name = "<string>");

/// Every `stagvio.*` key a config file may set, in file order, with
/// `config`'s values (the defaults for a default Config): each stage's
/// `type`, the options of every registered type (the host's too, when
/// described), `stagvio.pipeline`. `stagvio config --defaults` prints it and
/// docs/configuration.md's key table is generated from it.
STAGVIO_EXPORT std::vector<OptionsKeyInfo> describeConfig(const Config& config = Config());

}  // namespace stagvio
