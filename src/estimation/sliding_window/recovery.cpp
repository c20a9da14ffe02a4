#include "estimation/sliding_window/recovery.hpp"

#include <cmath>

namespace stagvio::estimation::sw {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

bool propagate(const ImuPropagator& imu, const NavState& s, Timestamp stamp, NavState* out) {
  if (stamp == s.stamp) {
    *out = s;
    return true;
  }
  if (stamp < s.stamp) return false;
  const Quaterniond q_i = s.T_world_body.rotation();
  auto pre = imu.preintegrate(s.stamp, stamp, s.bias_accel, s.bias_gyro, &q_i, &s.v_world);
  if (!pre) return false;
  const ImuPrediction r = predictFrom(*pre, s);
  *out = s;
  out->T_world_body = Pose3(r.q.normalized(), r.p);
  out->v_world = r.v;
  out->stamp = stamp;
  return stateFinite(*out);
}

NavState Recovery::beginSegment(const NavState& s, bool explicit_state, const ImuPropagator& imu,
                                const SlidingWindowEstimatorOptions& opt, BackendRecoveryStats* rstats) {
  segment_T_old_new = Pose3();
  NavState out = s;
  if (restart_anchor && !explicit_state && opt.align_new_segments) {
    const NavState& a = *restart_anchor;
    const double span = toSeconds(s.stamp - a.stamp);
    NavState ref = a;
    NavState imu_state;
    if (span <= opt.max_imu_only_s && propagate(imu, a, s.stamp, &imu_state) && !stateFailure(imu_state, opt)) {
      ref = imu_state;
    } else if (span <= opt.max_imu_only_s && span > 0.0) {
      ref.T_world_body = Pose3(a.T_world_body.rotation(), a.T_world_body.translation() + a.v_world * span);
    }
    // Best rotation about z taking the new attitude onto the reference.
    const Matrix3d M = ref.T_world_body.rotationMatrix() * s.T_world_body.rotationMatrix().transpose();
    const double yaw = std::atan2(M(1, 0) - M(0, 1), M(0, 0) + M(1, 1));
    const Quaterniond q_yaw(Eigen::AngleAxisd(yaw, Vector3d::UnitZ()));
    segment_T_old_new = Pose3(q_yaw, ref.T_world_body.translation() - (q_yaw * s.T_world_body.translation()));
    out = toSegmentWorld(s);
  }
  ++segment;
  ++rstats->segments;
  restart_anchor.reset();
  lost = false;
  last_visual_stamp = s.stamp;
  frames_since_restart = 0;
  return out;
}

NavState Recovery::toSegmentWorld(const NavState& s) const {
  NavState out = s;
  out.T_world_body = segment_T_old_new * s.T_world_body;
  out.v_world = segment_T_old_new.rotation() * s.v_world;
  return out;
}

std::string Recovery::whyNotWarm(const Failure& failure, Timestamp stamp, const ImuPropagator& imu,
                                 const SlidingWindowEstimatorOptions& opt, NavState* s) const {
  std::string why_not_warm;
  if (failure.kind == BackendFailure::kTooFewFeatures) {
    why_not_warm = "no visual support to restart with";
  } else if (warm_restarts_in_row >= opt.max_warm_restarts) {
    why_not_warm = std::to_string(warm_restarts_in_row) + " warm restarts in a row (max_warm_restarts)";
  } else if (!last_good || toSeconds(stamp - last_good->stamp) > opt.max_imu_only_s) {
    why_not_warm = "no recent good state";
  } else if (!propagate(imu, *last_good, stamp, s)) {
    why_not_warm = "cannot propagate the last good state";
  } else if (Failure pf = stateFailure(*s, opt)) {
    why_not_warm = "the propagated last good state fails too (" + pf.message + ")";
  }
  return why_not_warm;
}

void Recovery::account(Timestamp stamp, const EstimatorOutput& out, bool imu_only,
                       const SlidingWindowEstimatorOptions& opt, BackendRecoveryStats* rstats) {
  if (has_accounted) {
    const double dt = toSeconds(stamp - accounted_stamp);
    switch (accounted_status) {
      case EstimatorStatus::kInitializing: rstats->time_initializing_s += dt; break;
      case EstimatorStatus::kTracking: rstats->time_tracking_s += dt; break;
      case EstimatorStatus::kLost: rstats->time_lost_s += dt; break;
    }
    if (accounted_status == EstimatorStatus::kTracking && accounted_imu_only) rstats->time_imu_only_s += dt;
  }
  has_accounted = true;
  accounted_stamp = stamp;
  accounted_status = out.status;
  accounted_imu_only = imu_only;
  if (out.status == EstimatorStatus::kTracking) {
    last_good = out.state;
    rstats->imu_only_frames += imu_only;
    if (++frames_since_restart >= opt.window_size) warm_restarts_in_row = 0;
  }
}

}  // namespace stagvio::estimation::sw
