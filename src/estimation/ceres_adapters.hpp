#pragma once
// Private: the Ceres side of the back-end. Header-only so that the unit
// tests can use it too (they link Ceres themselves).

#include <ceres/ceres.h>
#include <ceres/manifold.h>

#include <algorithm>
#include <cmath>

#include "estimation/factor.hpp"
#include "estimation/pose_parameterization.hpp"

namespace stagvio::estimation {

/// Pose manifold (ceres 2.1 Manifold API): plus/minus of
/// pose_parameterization.hpp; PlusJacobian = [I_6; 0] and MinusJacobian =
/// [I_6 0] because the factors already return tangent Jacobians (see there).
class PoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return kPoseSize; }
  int TangentSize() const override { return kPoseTangentSize; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    posePlus(x, delta, x_plus_delta);
    return true;
  }
  bool PlusJacobian(const double* /*x*/, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
    J.setZero();
    J.topRows<6>().setIdentity();
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    poseMinus(y, x, y_minus_x);
    return true;
  }
  bool MinusJacobian(const double* /*x*/, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
    J.setZero();
    J.leftCols<6>().setIdentity();
    return true;
  }
};

/// Inverse depth rho, updated multiplicatively and kept in the valid depth
/// range [rho_min, rho_max]: rho (+) d = clamp(rho exp(d / rho)).
/// PlusJacobian at d = 0 is 1, so the linearized problem and the
/// Gauss-Newton step are those of the plain 1-dim block; but no step takes
/// rho through 0. With the plain block, a far point whose step overshoots
/// 0 lands behind the cameras, the whole candidate is invalid, and dogleg
/// retries with a smaller radius until max_iterations: the frame is not
/// optimized at all (issue 15). Here it lands farther away, in front of the
/// cameras. Ceres' own parameter bounds would also hold it, but they switch
/// on a projected line search in every step of every solve (1.7x slower).
class InverseDepthManifold final : public ceres::Manifold {
 public:
  InverseDepthManifold(double rho_min, double rho_max) : rho_min_(rho_min), rho_max_(rho_max) {}
  int AmbientSize() const override { return 1; }
  int TangentSize() const override { return 1; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    if (!(x[0] > 0.0)) return false;
    x_plus_delta[0] = std::clamp(x[0] * std::exp(delta[0] / x[0]), rho_min_, rho_max_);
    return true;
  }
  bool PlusJacobian(const double* /*x*/, double* jacobian) const override {
    jacobian[0] = 1.0;
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    if (!(x[0] > 0.0) || !(y[0] > 0.0)) return false;
    y_minus_x[0] = x[0] * std::log(y[0] / x[0]);
    return true;
  }
  bool MinusJacobian(const double* /*x*/, double* jacobian) const override {
    jacobian[0] = 1.0;
    return true;
  }

 private:
  double rho_min_, rho_max_;
};

/// A ceres::CostFunction forwarding to a Factor it does not own.
class CeresFactor final : public ceres::CostFunction {
 public:
  explicit CeresFactor(const Factor* factor) : factor_(factor) {
    set_num_residuals(factor->residualSize());
    for (int s : factor->parameterSizes()) mutable_parameter_block_sizes()->push_back(static_cast<std::int32_t>(s));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    return factor_->evaluate(parameters, residuals, jacobians);
  }

 private:
  const Factor* factor_;
};

/// A new Ceres loss for `loss` (null for kNone); the caller owns it.
inline ceres::LossFunction* makeCeresLoss(const RobustLoss& loss) {
  switch (loss.type) {
    case RobustLoss::Type::kNone:
      return nullptr;
    case RobustLoss::Type::kHuber:
      return new ceres::HuberLoss(loss.scale);
    case RobustLoss::Type::kCauchy:
      return new ceres::CauchyLoss(loss.scale);
  }
  return nullptr;
}

}  // namespace stagvio::estimation
