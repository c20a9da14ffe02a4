#pragma once
// Private: the Ceres side of the back-end. Header-only so that the unit
// tests can use it too (they link Ceres themselves).

#include <ceres/ceres.h>
#include <ceres/manifold.h>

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
