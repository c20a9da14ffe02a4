#pragma once
// Internal: Pipeline::onImage cut in the steps that AsyncPipeline runs on
// three workers. Pipeline::onImage is acceptImage + perceive + frontEnd +
// estimate + account on one thread, so both modes share one implementation.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "stagvio/pipeline/pipeline.hpp"

namespace stagvio::detail {

/// The camera's motion since the previous image (PipelineOptions::gyro_hint,
/// image_motion_fallback), computed on the caller's thread when the image is
/// accepted and carried with the frame: the prompt tracker gets the
/// homography before its update, the feature tracker the rotation before
/// tracking.
struct CameraHint {
  bool has_rotation = false;
  Eigen::Matrix3d R_cam_prev_cam_cur = Eigen::Matrix3d::Identity();
  bool has_homography = false;
  Eigen::Matrix3d H_cur_prev = Eigen::Matrix3d::Identity();  ///< previous-frame px -> current-frame px
  std::string source = "none";  ///< "gyro", "image" or "none"
  double rotation_deg = 0.0;
  double image_motion_ms = 0.0;  ///< time of the image-motion estimate, counted as prompt time
};

/// What the perception step (detector, prompt tracker, segmenter) hands the
/// front-end (refiner, KLT, gating, redistribution), and the front-end the
/// estimator (out.features, out.dynamic_mask).
struct PerceptionResult {
  PipelineOutput out;  ///< detections, prompts and their diagnostics filled in
  Prompts to_segment;
  std::vector<InstanceMask> masks;
  CameraHint hint;
};

struct PipelineCore {
  /// Input checks and accept/reject counters of onImage; `missing` = seq gap.
  static Status acceptImage(Pipeline& pipeline, const ImageFrame& frame, std::uint64_t* missing,
                            CameraHint* hint = nullptr);
  /// The gyro integration of the camera-motion hint (after the sample was accepted).
  static void integrateGyro(Pipeline& pipeline, const ImuSample& sample);
  /// Touches only the detector, prompt tracker, segmenter and encoder cache.
  /// A stage failure sets *status (kInternal naming the stage).
  static PerceptionResult perceive(Pipeline& pipeline, const ImageFrame& frame, std::uint64_t missing,
                                   bool run_detector, const CameraHint& hint, Status* status);
  /// Touches only the refiner, feature tracker and redistributor.
  static Status frontEnd(Pipeline& pipeline, const ImageFrame& frame, PerceptionResult& r);
  /// Touches only the estimator (nothing of it flows back to the front-end).
  static Status estimate(Pipeline& pipeline, const ImageFrame& frame, PerceptionResult& r);
  /// Health bookkeeping of PipelineStats for one output.
  static void account(Pipeline& pipeline, const PipelineOutput& out);
  static PipelineStats& stats(Pipeline& pipeline);
  static estimation::IEstimator& estimator(Pipeline& pipeline);
};

}  // namespace stagvio::detail
