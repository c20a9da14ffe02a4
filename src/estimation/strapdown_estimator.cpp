#include "stagvio/estimation/strapdown_estimator.hpp"

#include <cmath>
#include <sstream>

#include "estimation/static_alignment.hpp"
#include "internal/validation.hpp"

namespace stagvio::estimation {

Status StrapdownEstimatorOptions::validate() const { return validateOptions(*this, "stagvio.estimator.strapdown"); }

StrapdownEstimator::StrapdownEstimator(const StrapdownEstimatorOptions& options) : options_(options) {
  throwIfError(options_.validate());
}

void StrapdownEstimator::reset() {
  alignment_buffer_.clear();
  aligned_ = false;
  has_last_ = false;
  state_ = NavState();
  method_.clear();
  imu_rejected_ = 0;
  message_ = "waiting for IMU samples to level the platform";
}

Status StrapdownEstimator::addImu(const ImuSample& sample) {
  Status s = checkImuSample(sample, has_last_, last_.stamp);
  if (!s.ok()) {
    ++imu_rejected_;
    return s;
  }
  if (aligned_ && has_last_) {
    integrateTo(sample);
  } else if (aligned_) {
    state_.stamp = sample.stamp;  // an initial state set before any IMU
  } else {
    alignment_buffer_.push_back(sample);
    tryAlign();
  }
  last_ = sample;
  has_last_ = true;
  return Status::Ok();
}

void StrapdownEstimator::tryAlign() {
  const std::size_t n = static_cast<std::size_t>(options_.alignment_samples);
  while (alignment_buffer_.size() > n) alignment_buffer_.pop_front();
  if (alignment_buffer_.size() < n) {
    std::ostringstream os;
    os << "levelling: " << alignment_buffer_.size() << " of " << n << " IMU samples";
    message_ = os.str();
    return;
  }
  std::vector<const ImuSample*> samples;
  for (const ImuSample& s : alignment_buffer_) samples.push_back(&s);
  const StaticImuStats stats = staticImuStats(samples);  // shared with SlidingWindowEstimator's still start
  const double std_norm = stats.accel_norm_std;
  if (std_norm > options_.max_alignment_accel_std || stats.mean_accel.norm() < 1e-3) {
    std::ostringstream os;
    if (stats.mean_accel.norm() < 1e-3) {
      os << "levelling refused: the accelerometer reads " << stats.mean_accel.norm()
         << " m/s^2 (gravity is missing: a dead sensor or an IMU stream of zeros?)";
    } else {
      os << "levelling refused: platform moving (accel norm std " << std_norm << " > "
         << options_.max_alignment_accel_std << " m/s^2)";
    }
    message_ = os.str();
    return;
  }
  // At rest the accelerometer reads +g along the world's up axis: rotate the
  // measured direction onto +z. Yaw is unobservable and set to zero.
  state_ = levelledState(alignment_buffer_.back().stamp, stats);
  aligned_ = true;
  method_ = "stationary";
  alignment_buffer_.clear();
  message_.clear();
}

Status StrapdownEstimator::setInitialState(const NavState& state) {
  if (!state.T_world_body.allFinite() || !state.v_world.allFinite() || !state.bias_accel.allFinite() ||
      !state.bias_gyro.allFinite()) {
    return Status::InvalidArgument("StrapdownEstimator::setInitialState: state has a non-finite value");
  }
  state_ = state;
  if (has_last_) state_.stamp = last_.stamp;
  aligned_ = true;
  method_ = "external";
  alignment_buffer_.clear();
  message_.clear();
  return Status::Ok();
}

EstimatorReport StrapdownEstimator::report() const {
  EstimatorReport r;
  r.initialization.initialized = aligned_;
  r.initialization.method = method_;
  r.initialization.last_refusal = aligned_ ? std::string() : message_;
  r.initialization.bias_gyro = state_.bias_gyro;
  r.recovery.segments = aligned_ ? 1 : 0;
  r.recovery.imu_rejected = imu_rejected_;
  return r;
}

void StrapdownEstimator::integrateTo(const ImuSample& next) {
  // Mid-point rule between the last sample and `next`.
  const double dt = toSeconds(next.stamp - last_.stamp);
  const Eigen::Vector3d g(0.0, 0.0, -options_.gravity);
  const Eigen::Quaterniond q0 = state_.T_world_body.rotation();
  const Eigen::Vector3d w = 0.5 * (last_.gyro + next.gyro) - state_.bias_gyro;
  const Eigen::Quaterniond q1 = (q0 * so3::exp(w * dt)).normalized();
  const Eigen::Vector3d a0 = q0 * (last_.accel - state_.bias_accel) + g;
  const Eigen::Vector3d a1 = q1 * (next.accel - state_.bias_accel) + g;
  const Eigen::Vector3d a = 0.5 * (a0 + a1);
  const Eigen::Vector3d p0 = state_.T_world_body.translation();
  state_.T_world_body = Pose3(q1, p0 + state_.v_world * dt + 0.5 * a * dt * dt);
  state_.v_world += a * dt;
  state_.stamp = next.stamp;
}

EstimatorOutput StrapdownEstimator::addFrame(Timestamp stamp, const Features& /*features*/) {
  EstimatorOutput out;
  if (!aligned_) {
    out.status = EstimatorStatus::kInitializing;
    out.message = message_;
    out.state.stamp = stamp;
    return out;
  }
  // Bring the state to the frame's stamp with the last sample held constant
  // (zero-order hold); negative dt steps back when IMU ran ahead of the frame.
  NavState s = state_;
  const double dt = toSeconds(stamp - state_.stamp);
  if (dt != 0.0) {
    const Eigen::Vector3d g(0.0, 0.0, -options_.gravity);
    const Eigen::Quaterniond q0 = s.T_world_body.rotation();
    const Eigen::Vector3d a = q0 * (last_.accel - s.bias_accel) + g;
    const Eigen::Quaterniond q1 = (q0 * so3::exp((last_.gyro - s.bias_gyro) * dt)).normalized();
    s.T_world_body = Pose3(q1, s.T_world_body.translation() + s.v_world * dt + 0.5 * a * dt * dt);
    s.v_world += a * dt;
  }
  s.stamp = stamp;
  out.status = EstimatorStatus::kTracking;
  out.state = s;
  return out;
}

}  // namespace stagvio::estimation
