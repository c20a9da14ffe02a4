#include "stagvio/dataset/replay.hpp"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <thread>

namespace stagvio::dataset {

Status ReplayOptions::validate() const {
  if (max_frames < -1) return Status::InvalidArgument("ReplayOptions.max_frames: must be >= -1 (-1: all)");
  if (max_warnings < 0) return Status::InvalidArgument("ReplayOptions.max_warnings: must be >= 0");
  if (drop_late_frames && !realtime) {
    return Status::InvalidArgument("ReplayOptions.drop_late_frames: needs realtime (frames are late only against a clock)");
  }
  return Status::Ok();
}

namespace {

// One kind of skipped input: counted always, reported up to a limit.
void warn(const ReplayCallbacks& cb, const ReplayOptions& o, std::uint64_t count, const std::string& what) {
  if (cb.warning && count <= static_cast<std::uint64_t>(o.max_warnings)) cb.warning(what);
}

}  // namespace

ReplayResult replay(IDataset& ds, IPipeline& pipeline, const ReplayOptions& o, const ReplayCallbacks& cb) {
  if (Status s = o.validate(); !s.ok()) throw InvalidArgumentError(s.message());
  ReplayResult r;
  const std::size_t n = o.max_frames >= 0 ? std::min<std::size_t>(ds.imageCount(), static_cast<std::size_t>(o.max_frames))
                                          : ds.imageCount();
  r.frames_to_read = n;
  ImuSample imu;
  bool has_imu = ds.nextImu(&imu);
  // Without an IMU sample there is no VIO estimate to give.
  if (!has_imu) throw IoError(ds.source() + ": the IMU stream has no sample");
  WheelSpeedSample wheel;
  bool has_wheel = o.wheel_speeds && ds.nextWheelSpeed(&wheel);

  auto feedImu = [&] {
    if (r.imu_fed == 0) r.first_imu_stamp = imu.stamp;
    r.last_imu_stamp = imu.stamp;
    if (imu.allFinite()) r.accel_norm_mean += (imu.accel.norm() - r.accel_norm_mean) / static_cast<double>(r.imu_fed + 1);
    ++r.imu_fed;
    if (Status s = pipeline.onImu(imu); !s.ok()) warn(cb, o, ++r.imu_rejected, "IMU sample skipped: " + s.message());
    has_imu = ds.nextImu(&imu);
  };

  const auto start = std::chrono::steady_clock::now();
  Timestamp previous_stamp = 0;
  bool have_first = false;
  for (std::size_t i = 0; i < n; ++i) {
    ImageFrame frame;
    try {
      if (!ds.nextImage(&frame)) break;
    } catch (const IoError& e) {
      warn(cb, o, ++r.frames_missing, std::string("frame skipped: ") + e.what());
      continue;
    }
    if (!have_first) {
      if (cb.before_first_frame) {
        pipeline.flush();
        cb.before_first_frame(frame);
      }
      r.first_stamp = frame.stamp;
      have_first = true;
    }
    r.last_stamp = frame.stamp;
    const Timestamp until = frame.stamp + o.td;
    while (has_wheel && wheel.stamp <= until) {
      while (has_imu && imu.stamp < wheel.stamp) feedImu();
      ++r.wheel_fed;
      if (Status s = pipeline.onWheelSpeed(wheel); !s.ok()) {
        warn(cb, o, ++r.wheel_rejected, "wheel speed skipped: " + s.message());
      }
      has_wheel = ds.nextWheelSpeed(&wheel);
    }
    while (has_imu && imu.stamp <= until) feedImu();
    const Timestamp period = previous_stamp != 0 ? frame.stamp - previous_stamp : 0;
    previous_stamp = frame.stamp;
    if (o.realtime) {
      const auto due = start + std::chrono::nanoseconds(frame.stamp - r.first_stamp);
      std::this_thread::sleep_until(due);
      if (o.drop_late_frames && period > 0 && std::chrono::steady_clock::now() > due + std::chrono::nanoseconds(period)) {
        ++r.frames_dropped;
        continue;
      }
    }
    if (cb.before_frame) cb.before_frame(i, n, frame);
    if (Status s = pipeline.onImage(frame); !s.ok()) {
      throw Error("frame " + ds.currentImageName() + ": " + s.toString());
    }
    ++r.frames_fed;
    if (cb.after_frame) cb.after_frame(i, n, frame);
  }
  // No inertial data during the images (another recording's IMU, a clock
  // offset): frames were tracked on nothing, and the coverage figures made
  // no sense. Said, not returned.
  if (r.frames_fed > 0) {
    const Timestamp img0 = r.first_stamp + o.td, img1 = r.last_stamp + o.td;
    const bool none_fed = r.imu_fed == 0;
    if (none_fed || r.last_imu_stamp < img0) {
      std::ostringstream os;
      os << ds.source() << ": the IMU stream does not overlap the images (IMU clock, td included): ";
      if (none_fed) {
        os << "its first sample is " << toSeconds(imu.stamp - img1) << " s after the last image";
      } else {
        os << "its last sample is " << toSeconds(img0 - r.last_imu_stamp) << " s before the first image";
      }
      os << " (another recording's IMU, or a clock offset between the streams?)";
      throw IoError(os.str());
    }
  }
  return r;
}

}  // namespace stagvio::dataset
