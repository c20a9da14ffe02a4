#pragma once
/// \file pipeline/async_pipeline.hpp
/// `AsyncPipeline`: the same stages as `Pipeline`, on three worker threads
/// (Basalt-style), so that on a 2-core machine the detector of frame t+2,
/// the front-end of frame t+1 and the estimator of frame t overlap.
///
///   caller ──onImage──► [perception queue] ─► perception worker:
///                        detector, prompt tracker, segmenter
///                       [front-end queue, seq order] ─► front-end worker:
///                        refiner, KLT, gating (Eq. 7), redistribution
///   caller ──onImu───►  [estimator queue, in call order] ─► estimator worker:
///                        estimator, output callback
///
/// The front-end never reads the estimator's output (the feature tracker's
/// rotation hint comes from the raw gyro on the caller's thread), so the
/// estimator can lag it by a frame or two without changing anything.
///
/// Order: each worker handles frames one at a time in seq order, and the
/// estimator worker handles IMU samples and frames in exactly the order the
/// caller passed them, so in the default (blocking) mode every stage sees
/// the same calls as in `Pipeline` and the outputs are the same.
///
/// Falling behind (`AsyncPipelineOptions::realtime`): a frame that arrives
/// while `detector_backlog` frames already wait for the perception worker
/// skips the detector: the prompt tracker propagates its tracks without
/// detections (its usual missed-detection path: Kalman prediction, coasting)
/// and the segmenter decodes those prompts on the cached embedding; counted
/// in `AsyncStats::detector_skipped`. A frame that arrives while
/// `queue_capacity` frames are in flight is dropped (never processed, its IMU
/// still reaches the estimator) and counted in `AsyncStats::frames_dropped`.
///
/// Threading contract: call `onImu`, `onImage`, `flush`, `stop` from one
/// thread (or serialise them). The output callback runs on the estimator
/// worker, one frame at a time, in frame order; it must not call back into
/// the AsyncPipeline: an input call from it (or from a stage) returns
/// kFailedPrecondition, and `flush` / `stop` from it return at once with
/// that error kept for `lastError()`, instead of waiting for themselves.
/// Input images are copied, so the caller may reuse its buffers.
///
/// Errors: input checks are the same as `Pipeline`'s and run on the caller
/// (a rejected input returns non-OK, nothing is queued). A stage that throws
/// on a worker is reported asynchronously: the frame is counted in
/// `stats().images_failed`, gives no output, and `lastError()` names it.

#include <cstdint>
#include <memory>

#include "stagvio/pipeline/pipeline.hpp"

namespace stagvio {

struct STAGVIO_EXPORT AsyncPipelineOptions {
  /// Frames accepted but not yet output (both queues together), >= 2. In
  /// blocking mode `onImage` waits while this many are in flight.
  int queue_capacity = 4;
  /// false: never drop or skip, `onImage` blocks instead (offline runs: the
  /// same outputs as `Pipeline`). true: `onImage` never blocks; frames skip
  /// the detector or are dropped as described above (live sensors).
  bool realtime = false;
  /// realtime: a frame arriving while this many frames wait for the
  /// perception worker skips the detector, >= 1.
  int detector_backlog = 1;

  Status validate() const;
};

/// Counters of the asynchronous mode since construction.
struct AsyncStats {
  std::uint64_t detector_skipped = 0;  ///< frames that reused the propagated prompts
  std::uint64_t frames_dropped = 0;    ///< frames never processed (queues full)
  int max_in_flight = 0;               ///< largest number of frames in flight seen
  double perception_busy_ms = 0.0;     ///< perception worker's total working time
  double frontend_busy_ms = 0.0;       ///< front-end worker's total working time
  double estimator_busy_ms = 0.0;      ///< estimator worker's total working time (callback excluded)
  double geometry_busy_ms = 0.0;       ///< frontend_busy_ms + estimator_busy_ms (refiner to estimator)
};

class STAGVIO_EXPORT AsyncPipeline final : public IPipeline {
 public:
  /// Throws InvalidArgumentError when the camera or options are invalid or a stage is null.
  AsyncPipeline(const CameraOptions& camera, const PipelineOptions& options, PipelineStages stages,
                const AsyncPipelineOptions& async = {});
  /// Takes over an (unused) synchronous pipeline's stages and options.
  explicit AsyncPipeline(Pipeline pipeline, const AsyncPipelineOptions& async = {});
  AsyncPipeline(const AsyncPipeline&) = delete;
  AsyncPipeline& operator=(const AsyncPipeline&) = delete;
  /// Processes what is queued, then joins the workers (as `stop`).
  ~AsyncPipeline();

  /// Called on the estimator worker after every processed frame, in frame
  /// order. Set it before the first onImage.
  void setOutputCallback(OutputCallback callback) override;

  /// Checks as `Pipeline::onImu` on the caller; the sample reaches the
  /// estimator on the estimator worker in call order. A sample the estimator
  /// itself rejects is counted in `stats().imu_rejected` later.
  Status onImu(const ImuSample& sample) override;
  /// Checks as `Pipeline::onWheelSpeed` (but for the estimator's refusal,
  /// which is counted in `stats().wheel_speed_rejected` later); the sample
  /// reaches the estimator on the estimator worker in call order.
  Status onWheelSpeed(const WheelSpeedSample& sample) override;
  /// Checks as `Pipeline::onImage`, then queues the frame (blocking while the
  /// queues are full unless `realtime`). kFailedPrecondition after `stop`.
  Status onImage(const ImageFrame& frame) override;

  /// Blocks until every accepted frame and IMU sample has been processed and
  /// its callback has returned.
  void flush() override;
  /// flush(), then ends the workers. Idempotent; later inputs are rejected.
  void stop();
  /// stop(), then lastError().
  Status finish() override;

  /// Snapshots, safe to call while the workers run.
  PipelineStats stats() const override;
  AsyncStats asyncStats() const;
  /// The first stage failure on a worker (OK when none).
  Status lastError() const;
  const PipelineOptions& options() const;
  /// The synchronous core, read-only (its stages through the const
  /// accessors): only while nothing is in flight (after flush or stop).
  const Pipeline& pipeline() const;
  /// The estimator, writable (e.g. to seed an initial state): only while
  /// nothing is in flight (after flush, before the next input).
  estimation::IEstimator& estimator() override;
  const estimation::IEstimator& estimator() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagvio
