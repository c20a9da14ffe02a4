#include "estimation/wheel_speed_factor.hpp"

#include <algorithm>
#include <cmath>

namespace stagvio::estimation {

WheelSpeedFactor::WheelSpeedFactor(double speed_mps, double sigma_mps, double zero_speed_mps)
    : speed_(speed_mps), sigma_(sigma_mps), zero_velocity_(speed_mps < zero_speed_mps) {}

bool WheelSpeedFactor::evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* v = parameters[0];
  const double inv = 1.0 / sigma_;
  if (zero_velocity_) {
    for (int i = 0; i < 3; ++i) residuals[i] = v[i] * inv;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      std::fill(jacobians[0], jacobians[0] + 27, 0.0);
      for (int i = 0; i < 3; ++i) jacobians[0][9 * i + i] = inv;
    }
    return true;
  }
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  residuals[0] = (n - speed_) * inv;
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    std::fill(jacobians[0], jacobians[0] + 9, 0.0);
    if (n > 1e-12) {
      for (int i = 0; i < 3; ++i) jacobians[0][i] = v[i] / n * inv;
    }
  }
  return true;
}

}  // namespace stagvio::estimation
