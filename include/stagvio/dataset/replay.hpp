#pragma once
/// \file dataset/replay.hpp
/// `replay`: a recorded sequence fed into a pipeline the way its sensors
/// would have delivered it — IMU samples, wheel speeds and camera frames
/// merged in time order (samples up to a frame's stamp in the IMU clock,
/// t_imu = t_cam + td, reach the pipeline before the frame; a wheel speed
/// before the IMU samples later than it). What `stagvio run` does, for a
/// host or a test that replays a dataset into a `Pipeline` or an
/// `AsyncPipeline` (pipeline/pipeline_interface.hpp).
///
/// Recovery (docs/failure_behaviour.md): an unreadable frame is skipped
/// (counted; the pipeline sees the gap in seq); an IMU sample or wheel speed
/// the pipeline rejects is skipped and counted. A frame the pipeline rejects
/// ends the replay with an Error naming the frame. Each skip is reported to
/// `ReplayCallbacks::warning`, the first `max_warnings` of each kind.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "stagvio/core/image_frame.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/core/time.hpp"
#include "stagvio/dataset/dataset.hpp"
#include "stagvio/export.hpp"
#include "stagvio/pipeline/pipeline_interface.hpp"

namespace stagvio::dataset {

struct STAGVIO_EXPORT ReplayOptions {
  /// Camera clock offset (Config::td): t_imu = t_cam + td.
  Duration td = 0;
  /// At most this many camera frames (read, including skipped ones); -1: all.
  std::int64_t max_frames = -1;
  /// Feed the dataset's wheel speeds (IDataset::nextWheelSpeed), if any.
  bool wheel_speeds = true;
  /// Deliver frame i at start + (t_i - t_0), like a live camera.
  bool realtime = false;
  /// With `realtime`: a one-frame camera buffer — a frame is dropped
  /// (counted) when the next one has arrived before the pipeline took it.
  /// For a synchronous Pipeline; an AsyncPipeline drops in its own queues
  /// (AsyncPipelineOptions::realtime), so leave it off there.
  bool drop_late_frames = false;
  /// Warnings reported per kind (frames, IMU samples, wheel speeds), >= 0.
  int max_warnings = 5;

  Status validate() const;
};

struct ReplayCallbacks {
  /// Before the first frame is fed, after every sample before it has been
  /// processed (the pipeline is flushed): e.g. to seed the estimator's
  /// initial state from ground truth.
  std::function<void(const ImageFrame&)> before_first_frame;
  /// Right before a frame is fed (`index` of `count` frames to read).
  std::function<void(std::size_t index, std::size_t count, const ImageFrame&)> before_frame;
  /// Right after a frame was accepted.
  std::function<void(std::size_t index, std::size_t count, const ImageFrame&)> after_frame;
  /// A skipped input, e.g. "IMU sample skipped: ...".
  std::function<void(const std::string&)> warning;
};

struct ReplayResult {
  std::uint64_t frames_fed = 0;       ///< frames passed to onImage
  std::uint64_t frames_missing = 0;   ///< unreadable frames skipped
  std::uint64_t frames_dropped = 0;   ///< drop_late_frames: frames that came while the pipeline was busy
  std::uint64_t imu_fed = 0;
  std::uint64_t imu_rejected = 0;     ///< samples the pipeline refused at the call
  Timestamp first_imu_stamp = 0;      ///< of the samples fed (0 when none)
  /// Mean norm of the fed samples' specific force, m/s^2: g_norm on average
  /// for any motion that starts and ends at rest or cruises; far from it
  /// means a unit (g), an axis or a dead sensor.
  double accel_norm_mean = 0.0;
  Timestamp last_imu_stamp = 0;
  std::uint64_t wheel_fed = 0;
  std::uint64_t wheel_rejected = 0;   ///< refused at the call (an AsyncPipeline's estimator counts later ones in stats())
  Timestamp first_stamp = 0;          ///< camera stamp of the first frame read
  Timestamp last_stamp = 0;           ///< camera stamp of the last frame read
  std::size_t frames_to_read = 0;     ///< the `count` the callbacks saw
};

/// Replays `dataset` into `pipeline` until its last frame (or max_frames),
/// then returns (it does not call `pipeline.finish()`). With an
/// AsyncPipeline the output callback may still run after it returns: what
/// the callback uses must outlive `pipeline.finish()`, on the error paths
/// too. `ReplayResult` counts refusals at the call; an AsyncPipeline's
/// estimator counts its own later ones in `pipeline.stats()`. Throws
/// InvalidArgumentError for invalid options, IoError when the IMU stream has
/// no sample or a stream is malformed, and Error naming the frame when the
/// pipeline rejects one.
STAGVIO_EXPORT ReplayResult replay(IDataset& dataset, IPipeline& pipeline, const ReplayOptions& options = {},
                                   const ReplayCallbacks& callbacks = {});

}  // namespace stagvio::dataset
