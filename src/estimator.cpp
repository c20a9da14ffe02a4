#include "stagvio/estimator.hpp"

namespace stagvio {

IEstimator::~IEstimator() = default;

const char* toString(EstimatorStatus status) {
  switch (status) {
    case EstimatorStatus::kInitializing: return "initializing";
    case EstimatorStatus::kTracking: return "tracking";
    case EstimatorStatus::kLost: return "lost";
  }
  return "unknown";
}

}  // namespace stagvio
