#pragma once
/// \file pipeline/pipeline_interface.hpp
/// `IPipeline`: what a host feeds and reads, the same for the synchronous
/// `Pipeline` (pipeline.hpp) and the threaded `AsyncPipeline`
/// (async_pipeline.hpp), so that a host program, `stagvio run` and
/// `dataset::replay` (dataset/replay.hpp) are written once for both.
///
/// Call the inputs from one thread, IMU and wheel samples interleaved in
/// time order with the images (each stream strictly increasing). Rejected
/// inputs return a non-OK Status and are counted in `stats()`.

#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>

#include "stagvio/core/detection.hpp"
#include "stagvio/core/feature.hpp"
#include "stagvio/core/image_frame.hpp"
#include "stagvio/core/imu.hpp"
#include "stagvio/core/prompt.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/core/wheel_speed.hpp"
#include "stagvio/estimation/estimator.hpp"
#include "stagvio/export.hpp"
#include "stagvio/pipeline/diagnostics.hpp"

namespace stagvio {

/// Everything produced for one frame.
struct PipelineOutput {
  Timestamp stamp = 0;
  std::uint64_t seq = 0;
  estimation::EstimatorOutput estimate;
  Detections detections;
  Prompts prompts;
  cv::Mat dynamic_mask;  ///< M_t^ref, CV_8UC1 255 = dynamic
  Features features;     ///< P_t^static, what the estimator received (with `cam1` where the stereo matcher matched)
  Features dropped_features;  ///< tracked into this frame but inside M_t^ref (Eq. 7)
  FrameDiagnostics diagnostics;
};

using OutputCallback = std::function<void(const PipelineOutput&)>;

/// Input counters since construction.
struct PipelineStats {
  std::uint64_t imu_accepted = 0;
  std::uint64_t imu_rejected = 0;
  std::uint64_t wheel_speed_accepted = 0;
  std::uint64_t wheel_speed_rejected = 0;  ///< bad samples, or an estimator that does not use wheel speed
  std::uint64_t images_accepted = 0;
  std::uint64_t images_rejected = 0;
  std::uint64_t images_failed = 0;   ///< accepted but a stage threw
  std::uint64_t frames_missing = 0;  ///< total seq gaps between accepted frames
  /// Stereo pipeline: accepted frames without a right image
  /// (ImageFrame::image_cam1 empty), processed as mono.
  std::uint64_t stereo_frames_mono = 0;
  /// Mono pipeline: accepted frames that carried a right image, processed
  /// as mono (the right image unused).
  std::uint64_t images_cam1_ignored = 0;
  /// Estimator health over the processed frames. The interval from a frame
  /// to the next processed one counts with the first frame's status (as
  /// OpenLORIS-Scene's correct rate does), so the three times sum to the
  /// span from the first to the last processed frame.
  std::uint64_t frames_initializing = 0;
  std::uint64_t frames_tracking = 0;
  std::uint64_t frames_lost = 0;
  double time_initializing_s = 0.0;  ///< before the first tracked frame
  double time_tracking_s = 0.0;
  double time_lost_s = 0.0;          ///< kLost frames: failed, waiting to re-initialize
  int segments = 0;                  ///< distinct estimation::EstimatorOutput::segment values of tracked frames
};

class STAGVIO_EXPORT IPipeline {
 public:
  virtual ~IPipeline();

  /// Called once per processed frame, in frame order: on the caller's thread
  /// (Pipeline) or on the estimator worker (AsyncPipeline). Set it before
  /// the first image; what it uses must outlive `finish()` (an
  /// AsyncPipeline drains its queues into it on finish and on destruction).
  virtual void setOutputCallback(OutputCallback callback) = 0;
  virtual Status onImu(const ImuSample& sample) = 0;
  virtual Status onWheelSpeed(const WheelSpeedSample& sample) = 0;
  virtual Status onImage(const ImageFrame& frame) = 0;

  /// Blocks until every accepted input has been processed and its output
  /// callback has returned.
  virtual void flush() = 0;
  /// flush(), then the end of the run (AsyncPipeline: joins its workers;
  /// later inputs are rejected). Returns the first stage failure that could
  /// not be returned by the input call itself (OK when none).
  virtual Status finish() = 0;

  /// Input counters and estimator health since construction (a snapshot).
  virtual PipelineStats stats() const = 0;
  /// The estimator: only while nothing is in flight (after flush(), before
  /// the next input), e.g. to seed an initial state or read its report.
  virtual const estimation::IEstimator& estimator() const = 0;
  virtual estimation::IEstimator& estimator() = 0;
};

}  // namespace stagvio
