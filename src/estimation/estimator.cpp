#include "stagvio/estimation/estimator.hpp"

namespace stagvio::estimation {

IEstimator::~IEstimator() = default;

Status IEstimator::setInitialState(const NavState& /*state*/) {
  return Status::FailedPrecondition(name() + ": this estimator does not take an initial state");
}

Status IEstimator::addWheelSpeed(const WheelSpeedSample& /*sample*/) {
  return Status::FailedPrecondition(name() + ": this estimator does not use wheel speed");
}

EstimatorReport IEstimator::report() const { return {}; }

const char* toString(EstimatorStatus status) {
  switch (status) {
    case EstimatorStatus::kInitializing: return "initializing";
    case EstimatorStatus::kTracking: return "tracking";
    case EstimatorStatus::kLost: return "lost";
  }
  return "unknown";
}

const char* toString(EstimatorReason reason) {
  switch (reason) {
    case EstimatorReason::kNone: return "none";
    case EstimatorReason::kTooFewFeatures: return "too_few_features";
    case EstimatorReason::kSolverFailure: return "solver_failure";
    case EstimatorReason::kNonFinite: return "non_finite";
    case EstimatorReason::kSpeed: return "speed";
    case EstimatorReason::kAccelBias: return "accel_bias";
    case EstimatorReason::kGyroBias: return "gyro_bias";
    case EstimatorReason::kPositionJump: return "position_jump";
    case EstimatorReason::kRotationJump: return "rotation_jump";
    case EstimatorReason::kImuPositionDeviation: return "imu_position_deviation";
    case EstimatorReason::kImuRotationDeviation: return "imu_rotation_deviation";
    case EstimatorReason::kImuOnly: return "imu_only";
    case EstimatorReason::kImuGap: return "imu_gap";
    case EstimatorReason::kLost: return "lost";
    case EstimatorReason::kImuGapUnbridged: return "imu_gap_unbridged";
  }
  return "unknown";
}

const char* toString(Observability observability) {
  switch (observability) {
    case Observability::kUnknown: return "unknown";
    case Observability::kGood: return "good";
    case Observability::kWeakScale: return "weak_scale";
    case Observability::kWeakYaw: return "weak_yaw";
  }
  return "unknown";
}

}  // namespace stagvio::estimation
