#pragma once
/// \file pipeline/pipeline.hpp
/// `Pipeline`: composes the stages of the paper's information chain
/// D_t -> B^_t -> M_t^ref -> P_t^static -> x_t. It owns the stages, checks
/// the inputs, times each stage and reports a diagnostics record per frame;
/// all estimation work is done by the stages themselves.
///
/// Threading contract: a Pipeline is not thread-safe. Call `onImu` and
/// `onImage` from one thread (or serialise them yourself). Processing is
/// synchronous and deterministic: `onImage` runs every stage for that frame
/// and invokes the output callback on the calling thread before returning.
/// An input call made while another runs (from the output callback, or a
/// second thread) returns kFailedPrecondition and takes nothing.
///
/// Input contract: IMU samples and images each arrive in strictly increasing
/// stamp order; feed IMU samples up to (at least) an image's stamp before the
/// image for the best estimate. Rejected inputs return a non-OK Status, are
/// counted in `stats()`, and leave the pipeline's state unchanged.

#include <functional>
#include <memory>

#include "stagvio/core/camera.hpp"
#include "stagvio/core/pose.hpp"
#include "stagvio/detection/detector.hpp"
#include "stagvio/segmentation/encoder_schedule.hpp"
#include "stagvio/pipeline/diagnostics.hpp"
#include "stagvio/pipeline/pipeline_interface.hpp"
#include "stagvio/estimation/estimator.hpp"
#include "stagvio/frontend/feature_redistributor.hpp"
#include "stagvio/frontend/feature_tracker.hpp"
#include "stagvio/frontend/stereo_matcher.hpp"
#include "stagvio/refinement/mask_refiner.hpp"
#include "stagvio/tracking/prompt_tracker.hpp"
#include "stagvio/segmentation/segmenter.hpp"

namespace stagvio::segmentation {
class IInstanceImageSource;
}  // namespace stagvio::segmentation

namespace stagvio {

struct Config;
namespace detail {
struct PipelineCore;  // the halves of onImage, for AsyncPipeline (src/pipeline/pipeline_core.hpp)
}  // namespace detail

/// How the Pipeline composes the stages. The image size is not here: it is
/// the camera's (CameraOptions::image_width/height), given to the Pipeline.
struct STAGVIO_EXPORT PipelineOptions {
  /// Also segment tentative prompts (tracks not yet confirmed). Off by
  /// default: a one-frame false positive should not blank out static
  /// background.
  bool segment_tentative_prompts = false;
  /// When the segmenter's encoder runs (paper: every K = 2 frames); the
  /// decoder runs on every frame with prompts.
  segmentation::EncoderScheduleOptions encoder;

  /// Camera-motion hints (tracking/camera_motion.hpp).
  /// The gyro samples between two images are integrated into
  /// R_cam_prev_cam_cur = R_body_cam^T R_body_prev_body_cur R_body_cam
  /// (raw gyro: the bias, ~0.01 rad/s, moves the hint by < 0.2 px a frame
  /// at 20 Hz, and a diverged estimate must not corrupt it) and passed to
  /// `IFeatureTracker::setPredictedRotation` and, as the rotation homography
  /// K R^T K^-1, to `IPromptTracker::setCameraMotion`. Needs
  /// `hint_calibration_set` (fromConfig sets it from the config's
  /// T_body_cam); no hint when the IMU covered less than half the frame
  /// interval.
  bool gyro_hint = true;
  /// Frames without a gyro hint: estimate the image motion from the images
  /// (tracking::ImageMotionEstimator, a few ms a frame) and pass it to the
  /// prompt tracker instead (BoT-SORT-style camera-motion compensation).
  bool image_motion_fallback = false;
  /// `T_body_cam` below is valid (the intrinsics are the Pipeline's camera).
  bool hint_calibration_set = false;
  Pose3 T_body_cam;  ///< camera-to-body extrinsic

  /// `stagvio.pipeline` (the calibration is the config's top level).
  template <class V>
  void visit(V& v) {
    v("segment_tentative_prompts", segment_tentative_prompts, "also segment tracks not yet confirmed");
    v.inlined(encoder);
    v("gyro_hint", gyro_hint, "gyro rotation hints to the feature and prompt trackers");
    v("image_motion_fallback", image_motion_fallback, "image-based camera motion when there is no gyro hint");
  }
  Status validate() const;
};

/// The stages, each replaceable. All must be non-null but `stereo_matcher`.
struct PipelineStages {
  std::unique_ptr<detection::IDetector> detector;
  std::unique_ptr<tracking::IPromptTracker> prompt_tracker;
  std::unique_ptr<segmentation::ISegmenter> segmenter;
  std::unique_ptr<refinement::IMaskRefiner> mask_refiner;
  std::unique_ptr<frontend::IFeatureTracker> feature_tracker;
  std::unique_ptr<frontend::IFeatureRedistributor> redistributor;
  std::unique_ptr<estimation::IEstimator> estimator;
  /// A stereo rig's left-right matcher; null: a monocular pipeline. Its
  /// cam0() must be the Pipeline's camera; its cam1() sets the size every
  /// right image (ImageFrame::image_cam1) must have. It runs after the
  /// feature tracker, the mask gating and the redistributor, and sets
  /// `cam1` of the features the estimator receives (PipelineOutput::features).
  std::unique_ptr<frontend::StereoMatcher> stereo_matcher;
};

class STAGVIO_EXPORT Pipeline final : public IPipeline {
 public:
  /// Every image must be of the camera's size (camera.image_width x
  /// image_height, >= 16 px each). Throws InvalidArgumentError when the
  /// camera or the options are invalid, a required stage is null, or the
  /// stereo matcher's cam0 is not `camera`.
  Pipeline(const CameraOptions& camera, const PipelineOptions& options, PipelineStages stages);
  /// Builds every stage from a loaded config (see config.hpp and
  /// stage_factory.hpp); with `config.cam1` set, a stereo pipeline
  /// (makeStereoMatcher: T_cam0_cam1 = T_body_cam^-1 T_body_cam1,
  /// `config.stereo`'s options). Throws ConfigError / InvalidArgumentError.
  static Pipeline fromConfig(const Config& config);
  /// As above; an oracle segmenter reads `instances` (a dataset's ground-truth
  /// instance images) instead of the config's instances_dir when non-null.
  static Pipeline fromConfig(const Config& config, std::shared_ptr<segmentation::IInstanceImageSource> instances);

  Pipeline(Pipeline&&) noexcept;
  Pipeline& operator=(Pipeline&&) noexcept;
  ~Pipeline();

  /// Called after every processed frame, on the caller's thread.
  void setOutputCallback(OutputCallback callback) override;

  /// Rejects (non-OK, state unchanged) a sample with NaN/Inf values or a
  /// stamp not after the previous accepted sample's.
  Status onImu(const ImuSample& sample) override;

  /// An optional wheel-odometry speed (core/wheel_speed.hpp), forwarded to
  /// the estimator. Rejects (non-OK) a non-finite or negative speed, a stamp
  /// not after the previous accepted sample's, and every sample when the
  /// estimator does not use wheel speed (IEstimator::addWheelSpeed): each
  /// refusal is counted in stats().wheel_speed_rejected, none is dropped
  /// silently. Interleave it with onImu in time order.
  Status onWheelSpeed(const WheelSpeedSample& sample) override;

  /// Runs all stages on one frame. Rejects (non-OK, state unchanged) an
  /// empty image, an image that is not CV_8UC1, of another size than the
  /// camera's, or whose stamp is not after the previous accepted image's.
  /// A gap in `seq` is accepted and reported (the frames are missing; KLT
  /// tracks across the gap).
  ///
  /// Stereo: on a pipeline with a stereo matcher, a frame's image_cam1 is
  /// checked like the left image (CV_8UC1, cam1's size; otherwise the frame
  /// is rejected, kInvalidArgument naming image_cam1) and matched; a frame
  /// without image_cam1 is processed as mono and counted in
  /// `stats().stereo_frames_mono`. On a mono pipeline a frame's image_cam1
  /// is not used: the frame is processed as mono and counted in
  /// `stats().images_cam1_ignored`.
  ///
  /// When a stage throws, the frame is counted in
  /// `stats().images_failed` and a kInternal status names the stage; the
  /// stages may then hold partial state for that frame.
  Status onImage(const ImageFrame& frame) override;

  /// Synchronous: nothing is ever in flight, so both return at once.
  void flush() override {}
  Status finish() override { return Status::Ok(); }

  PipelineStats stats() const override;
  const PipelineOptions& options() const;
  /// The size every image must have (the camera's).
  cv::Size imageSize() const;

  /// The stages, read-only (names, a stage's own counters and reports, e.g.
  /// `dynamic_cast<const estimation::SlidingWindowEstimator*>(&p.estimator())`).
  const detection::IDetector& detector() const;
  const tracking::IPromptTracker& promptTracker() const;
  const segmentation::ISegmenter& segmenter() const;
  const refinement::IMaskRefiner& maskRefiner() const;
  const frontend::IFeatureTracker& featureTracker() const;
  const frontend::IFeatureRedistributor& redistributor() const;
  /// The stereo matcher, or null for a monocular pipeline.
  const frontend::StereoMatcher* stereoMatcher() const;
  const estimation::IEstimator& estimator() const override;
  /// The estimator, writable: for a host that seeds it (e.g. an initial
  /// state from ground truth) between frames, on the pipeline's thread.
  estimation::IEstimator& estimator() override;

 private:
  friend struct detail::PipelineCore;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagvio
