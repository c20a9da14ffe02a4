#pragma once
/// \file pipeline/stage_factory.hpp
/// Builds stages by type name from a `Config`, through the StageRegistry
/// (stage_registry.hpp: the built-in types and any a host registered).
/// Built-in types:
///  - detector:        none, replay (needs detector.replay.file), onnx_yolo (needs detector.onnx_yolo.model),
///                     darknet_yolo (cfg, weights)
///  - prompt_tracker:  passthrough, adaptive_kalman (fixed-R baseline: adaptive_noise false)
///  - segmenter:       box, grabcut, oracle (needs segmenter.oracle.instances_dir),
///                     sam_like (the oracle's masks degraded like SAM's; needs
///                     segmenter.oracle.instances_dir), sam_onnx (needs
///                     segmenter.sam_onnx.encoder, decoder)
///  - mask_refiner:    identity, morphological
///  - feature_tracker: klt
///  - redistributor:   vins, anms
///  - estimator:       strapdown, sliding_window
/// Unknown names throw ConfigError listing the known ones.

#include <memory>
#include <string>
#include <vector>

#include "stagvio/pipeline/config.hpp"

namespace stagvio {

STAGVIO_EXPORT std::unique_ptr<detection::IDetector> makeDetector(const Config& config);
STAGVIO_EXPORT std::unique_ptr<tracking::IPromptTracker> makePromptTracker(const Config& config);
STAGVIO_EXPORT std::unique_ptr<segmentation::ISegmenter> makeSegmenter(const Config& config);
STAGVIO_EXPORT std::unique_ptr<refinement::IMaskRefiner> makeMaskRefiner(const Config& config);
STAGVIO_EXPORT std::unique_ptr<frontend::IFeatureTracker> makeFeatureTracker(const Config& config);
STAGVIO_EXPORT std::unique_ptr<frontend::IFeatureRedistributor> makeRedistributor(const Config& config);
STAGVIO_EXPORT std::unique_ptr<estimation::IEstimator> makeEstimator(const Config& config);
/// The left-right matcher of a stereo rig: null when `config.cam1` is
/// absent (mono), else a frontend::StereoMatcher with `config.stereo`,
/// cam0 = config.camera, cam1 = config.cam1->camera and T_cam0_cam1 =
/// config.T_body_cam^-1 * config.cam1->T_body_cam. Throws ConfigError
/// naming the config and the reason (invalid options or camera, no baseline).
STAGVIO_EXPORT std::unique_ptr<frontend::StereoMatcher> makeStereoMatcher(const Config& config);
/// All seven, and the stereo matcher (null for mono).
STAGVIO_EXPORT PipelineStages makeStages(const Config& config);
/// As above, but an oracle segmenter reads `instances` (e.g. a dataset's
/// dataset::IDataset::instanceImages()) instead of segmenter.oracle.instances_dir.
/// A null `instances` means the config's directory.
STAGVIO_EXPORT std::unique_ptr<segmentation::ISegmenter> makeSegmenter(const Config& config,
                                                         std::shared_ptr<segmentation::IInstanceImageSource> instances);
STAGVIO_EXPORT PipelineStages makeStages(const Config& config, std::shared_ptr<segmentation::IInstanceImageSource> instances);

/// Type names registered for a stage ("detector", "prompt_tracker", ...),
/// built-ins first, then the host's in registration order.
STAGVIO_EXPORT std::vector<std::string> knownStageTypes(const std::string& stage);

}  // namespace stagvio
