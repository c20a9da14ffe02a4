#pragma once
/// \file backend/factor.hpp
/// `Factor`: a residual block of the sliding-window problem, Ceres-free so
/// that the factors, their Jacobians and marginalization are usable and
/// testable without Ceres. `evaluate` has Ceres' CostFunction::Evaluate
/// layout: `parameters[k]` points to block k (ambient size
/// parameterSizes()[k]); `jacobians` may be null, and so may any
/// jacobians[k]; jacobians[k] is row-major residualSize() x
/// parameterSizes()[k], pose blocks in the tangent convention of
/// pose_parameterization.hpp.

#include <cmath>
#include <vector>

#include "stagvio/export.hpp"

namespace stagvio::backend {

class STAGVIO_EXPORT Factor {
 public:
  virtual ~Factor();
  virtual int residualSize() const = 0;
  virtual const std::vector<int>& parameterSizes() const = 0;
  /// False when the residual cannot be evaluated (e.g. a point behind the camera).
  virtual bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const = 0;
};

/// Robust loss rho(s) of a squared residual norm s (Ceres' definitions:
/// Huber rho = s for s <= a^2, else 2 a sqrt(s) - a^2; Cauchy
/// rho = a^2 log(1 + s / a^2)). `scale` a is in residual units.
struct RobustLoss {
  enum class Type { kNone, kHuber, kCauchy };
  Type type = Type::kNone;
  double scale = 1.0;

  /// rho(s) and rho'(s).
  void evaluate(double s, double* rho, double* drho) const {
    const double a2 = scale * scale;
    switch (type) {
      case Type::kNone:
        *rho = s;
        *drho = 1.0;
        return;
      case Type::kHuber:
        if (s <= a2) {
          *rho = s;
          *drho = 1.0;
        } else {
          const double r = std::sqrt(s);
          *rho = 2.0 * scale * r - a2;
          *drho = scale / r;
        }
        return;
      case Type::kCauchy:
        *rho = a2 * std::log1p(s / a2);
        *drho = 1.0 / (1.0 + s / a2);
        return;
    }
  }
};

}  // namespace stagvio::backend
