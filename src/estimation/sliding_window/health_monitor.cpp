#include "estimation/sliding_window/health_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace stagvio::estimation::sw {

using Eigen::Quaterniond;

void setReason(EstimatorOutput* out, EstimatorReason r) {
  out->reason_code = r;
  out->reason = r == EstimatorReason::kNone ? "" : toString(r);
}

double rotationAngle(const Quaterniond& a, const Quaterniond& b) {
  return Eigen::AngleAxisd((a.conjugate() * b).normalized()).angle();
}

bool stateFinite(const NavState& s) {
  return s.T_world_body.allFinite() && s.v_world.allFinite() && s.bias_accel.allFinite() && s.bias_gyro.allFinite();
}

bool windowFinite(const Window& w) {
  for (const auto& f : w.frames)
    if (!stateFinite(f->state())) return false;
  return true;
}

Failure stateFailure(const NavState& s, const SlidingWindowEstimatorOptions& opt) {
  Failure f;
  std::ostringstream os;
  if (!stateFinite(s)) {
    f.kind = BackendFailure::kNonFinite;
    os << "estimate is not finite";
  } else if (s.v_world.norm() > opt.max_speed_mps) {
    f.kind = BackendFailure::kSpeed;
    os << "speed " << s.v_world.norm() << " m/s > max_speed_mps " << opt.max_speed_mps;
  } else if (s.bias_accel.norm() > opt.max_accel_bias) {
    f.kind = BackendFailure::kAccelBias;
    os << "accel bias " << s.bias_accel.norm() << " m/s^2 > max_accel_bias " << opt.max_accel_bias;
  } else if (s.bias_gyro.norm() > opt.max_gyro_bias) {
    f.kind = BackendFailure::kGyroBias;
    os << "gyro bias " << s.bias_gyro.norm() << " rad/s > max_gyro_bias " << opt.max_gyro_bias;
  }
  f.message = os.str();
  return f;
}

Failure divergence(const SlidingWindowEstimatorOptions& opt, const BackendSolverReport& solve, const NavState& s,
                   const NavState& previous, const NavState& predicted, bool imu_gap, ImuDeviation* dev) {
  Failure f;
  std::ostringstream os;
  if (!solve.usable || !std::isfinite(solve.final_cost)) {
    f.kind = BackendFailure::kSolverFailure;
    os << "solver failed (" << solve.termination << ", final cost " << solve.final_cost << ")";
    f.message = os.str();
    return f;
  }
  f = stateFailure(s, opt);
  if (f) return f;
  const double dt = toSeconds(s.stamp - previous.stamp);
  const double jump = (s.T_world_body.translation() - previous.T_world_body.translation()).norm();
  const double turn = rotationAngle(previous.T_world_body.rotation(), s.T_world_body.rotation());
  const double dev_p = (s.T_world_body.translation() - predicted.T_world_body.translation()).norm();
  const double dev_r = rotationAngle(predicted.T_world_body.rotation(), s.T_world_body.rotation());
  dev->position_m = dev_p;
  dev->rotation_rad = dev_r;
  const double max_jump = std::max(opt.max_frame_jump_m, opt.max_speed_mps * dt);
  const double max_turn = std::max(opt.max_frame_rotation_rad, opt.max_angular_rate_rps * dt);
  if (jump > max_jump) {
    f.kind = BackendFailure::kPositionJump;
    os << "position jumped " << jump << " m from the previous frame in " << dt << " s (limit " << max_jump << " m)";
  } else if (turn > max_turn) {
    f.kind = BackendFailure::kRotationJump;
    os << "rotation jumped " << turn << " rad from the previous frame in " << dt << " s (limit " << max_turn
       << " rad)";
  } else if (imu_gap) {
    // The prediction crossed an IMU gap: not a measurement to check against.
  } else if (dev_p > opt.max_imu_position_deviation_m) {
    f.kind = BackendFailure::kImuPositionDeviation;
    os << "position " << dev_p << " m from the IMU prediction > max_imu_position_deviation_m "
       << opt.max_imu_position_deviation_m;
  } else if (dev_r > opt.max_imu_rotation_deviation_rad) {
    f.kind = BackendFailure::kImuRotationDeviation;
    os << "rotation " << dev_r << " rad from the IMU prediction > max_imu_rotation_deviation_rad "
       << opt.max_imu_rotation_deviation_rad;
  }
  f.message = os.str();
  return f;
}

Failure visualOutage(const SlidingWindowEstimatorOptions& opt, double imu_only_s) {
  Failure failure;
  if (imu_only_s > opt.max_imu_only_s) {
    failure.kind = BackendFailure::kTooFewFeatures;
    std::ostringstream os;
    os << "no visual support (fewer than min_visual_features " << opt.min_visual_features
       << " tracked features) for " << imu_only_s << " s > max_imu_only_s " << opt.max_imu_only_s;
    failure.message = os.str();
  }
  return failure;
}

bool noteImuGap(const ImuPreintegration& pre, double* gap_run_s, BackendRecoveryStats* rstats) {
  const double g = pre.gapTime();
  if (g <= 0.0) {
    *gap_run_s = 0.0;
    return false;
  }
  *gap_run_s += g;
  ++rstats->imu_gap_frames;
  rstats->max_imu_gap_s = std::max(rstats->max_imu_gap_s, *gap_run_s);
  return true;
}

double frameGapS(const Frame& f) { return f.preintegration ? f.preintegration->gapTime() : 0.0; }

}  // namespace stagvio::estimation::sw
