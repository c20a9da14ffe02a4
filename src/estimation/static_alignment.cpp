#include "estimation/static_alignment.hpp"

#include <cmath>

namespace stagvio::estimation {

using Eigen::Quaterniond;
using Eigen::Vector3d;

StaticImuStats staticImuStats(const std::vector<const ImuSample*>& s) {
  const std::size_t n = s.size();
  Vector3d mean_acc = Vector3d::Zero(), mean_gyro = Vector3d::Zero();
  double mean_norm = 0.0;
  for (const ImuSample* x : s) {
    mean_acc += x->accel;
    mean_gyro += x->gyro;
    mean_norm += x->accel.norm();
  }
  mean_acc /= static_cast<double>(n);
  mean_gyro /= static_cast<double>(n);
  mean_norm /= static_cast<double>(n);
  double var = 0.0, var_gyro = 0.0;
  for (const ImuSample* x : s) {
    var += std::pow(x->accel.norm() - mean_norm, 2);
    var_gyro += (x->gyro - mean_gyro).squaredNorm();
  }
  StaticImuStats r;
  r.mean_accel = mean_acc;
  r.mean_gyro = mean_gyro;
  r.accel_norm_std = std::sqrt(var / static_cast<double>(n));
  r.gyro_std = std::sqrt(var_gyro / static_cast<double>(n));
  return r;
}

NavState levelledState(Timestamp stamp, const StaticImuStats& stats) {
  NavState state;
  state.stamp = stamp;
  state.T_world_body = Pose3(Quaterniond::FromTwoVectors(stats.mean_accel, Vector3d::UnitZ()), Vector3d::Zero());
  state.bias_gyro = stats.mean_gyro;
  return state;
}

}  // namespace stagvio::estimation
