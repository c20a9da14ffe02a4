#include "estimation/sliding_window/imu_propagator.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

#include "stagvio/core/pose.hpp"

namespace stagvio::estimation::sw {

using Eigen::Quaterniond;
using Eigen::Vector3d;

ImuPrediction predictFrom(const ImuPreintegration& pre, const NavState& s) {
  ImuPrediction r;
  pre.predict(s.T_world_body.translation(), s.T_world_body.rotation(), s.v_world, s.bias_accel, s.bias_gyro, &r.p,
              &r.q, &r.v);
  return r;
}

NavState predictState(const ImuPreintegration& pre, const NavState& s, Timestamp stamp) {
  const ImuPrediction r = predictFrom(pre, s);
  NavState out = s;
  out.T_world_body = Pose3(r.q, r.p);
  out.v_world = r.v;
  out.stamp = stamp;
  return out;
}

std::vector<ImuSample> ImuPropagator::samplesBetween(Timestamp t0, Timestamp t1) const {
  std::vector<ImuSample> out;
  if (imu_buffer.empty()) return out;
  // Start sample at t0.
  ImuSample start = imu_buffer.front();
  std::size_t k = 0;
  while (k < imu_buffer.size() && imu_buffer[k].stamp <= t0) ++k;
  if (k == 0) {
    start = imu_buffer.front();  // IMU starts after t0: hold the first sample
  } else if (k == imu_buffer.size()) {
    start = imu_buffer.back();
  } else {
    start = interpolateImu(imu_buffer[k - 1], imu_buffer[k], t0);
  }
  start.stamp = t0;
  out.push_back(start);
  for (; k < imu_buffer.size() && imu_buffer[k].stamp < t1; ++k) out.push_back(imu_buffer[k]);
  ImuSample end;
  if (k < imu_buffer.size()) {
    end = interpolateImu(k > 0 ? imu_buffer[k - 1] : imu_buffer[k], imu_buffer[k], t1);
  } else {
    end = imu_buffer.back();
  }
  end.stamp = t1;
  if (end.stamp > out.back().stamp) out.push_back(end);
  return out;
}

bool ImuPropagator::uncovered(Timestamp a, Timestamp b) const {
  const Timestamp mid = a + (b - a) / 2;
  auto next = std::lower_bound(imu_buffer.begin(), imu_buffer.end(), mid,
                               [](const ImuSample& x, Timestamp t) { return x.stamp < t; });
  const double max_gap = max_imu_gap_s_;
  if (next == imu_buffer.end()) return toSeconds(b - imu_buffer.back().stamp) > max_gap;
  if (next == imu_buffer.begin()) return toSeconds(next->stamp - a) > max_gap;
  return toSeconds(next->stamp - std::prev(next)->stamp) > max_gap;
}

const ImuSample& ImuPropagator::heldSample(Timestamp t) const {
  auto next = std::upper_bound(imu_buffer.begin(), imu_buffer.end(), t,
                               [](Timestamp x, const ImuSample& y) { return x < y.stamp; });
  return next == imu_buffer.begin() ? imu_buffer.front() : *std::prev(next);
}

std::unique_ptr<ImuPreintegration> ImuPropagator::preintegrate(Timestamp t0, Timestamp t1, const Vector3d& ba,
                                                               const Vector3d& bg, const Quaterniond* q_world_i,
                                                               const Vector3d* v_world_i) const {
  const std::vector<ImuSample> s = samplesBetween(t0, t1);
  if (s.empty()) return nullptr;
  const bool turn_model = q_world_i != nullptr && v_world_i != nullptr && v_world_i->allFinite();
  const Vector3d up_i =
      q_world_i != nullptr ? Vector3d(q_world_i->conjugate() * Vector3d::UnitZ()) : Vector3d::Zero();
  auto pre = std::make_unique<ImuPreintegration>(noise, s.front(), ba, bg);
  Vector3d rate = Vector3d::Zero();
  if (turn_model) {
    // The rate of the last real sample before the interval's first gap.
    for (std::size_t k = 1; k < s.size(); ++k) {
      if (!uncovered(s[k - 1].stamp, s[k].stamp)) continue;
      rate = heldSample(s[k - 1].stamp).gyro - bg;
      break;
    }
  }
  pre->setGapNoise(gap_accel_sigma_, gap_gyro_sigma_, up_i, rate,
                   turn_model ? Vector3d(q_world_i->conjugate() * *v_world_i) : Vector3d::Zero());
  for (std::size_t k = 1; k < s.size(); ++k) {
    if (!uncovered(s[k - 1].stamp, s[k].stamp)) {
      (void)pre->integrate(s[k]);
      continue;
    }
    // Sub-steps of at most max_imu_gap_s, each with the gap sigmas: the
    // acceleration varies within the stretch, so position and velocity are
    // not fully correlated (one long step makes the factor's covariance
    // near-singular).
    const Duration span = s[k].stamp - s[k - 1].stamp;
    const auto n = std::max<Duration>(1, static_cast<Duration>(std::ceil(toSeconds(span) / max_imu_gap_s_)));
    for (Duration j = 1; j <= n; ++j) {
      ImuSample x = s[k];
      x.stamp = j == n ? s[k].stamp : s[k - 1].stamp + span * j / n;
      (void)pre->integrateGap(x);
    }
  }
  return pre;
}

void ImuPropagator::trim(Timestamp keep_from, std::size_t min_keep) {
  while (imu_buffer.size() > min_keep && imu_buffer[1].stamp <= keep_from) imu_buffer.pop_front();
}

}  // namespace stagvio::estimation::sw
