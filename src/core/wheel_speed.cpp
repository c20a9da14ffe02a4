#include "stagvio/core/wheel_speed.hpp"

#include <cmath>
#include <sstream>

namespace stagvio {

Status checkWheelSpeedSample(const WheelSpeedSample& sample, bool has_previous, Timestamp previous_stamp) {
  if (!std::isfinite(sample.speed_mps) || sample.speed_mps < 0.0) {
    std::ostringstream os;
    os << "wheel speed sample at t=" << sample.stamp << " ns has speed " << sample.speed_mps
       << " m/s (expected a finite value >= 0)";
    return Status::InvalidArgument(os.str());
  }
  if (has_previous && sample.stamp <= previous_stamp) {
    std::ostringstream os;
    os << "wheel speed sample at t=" << sample.stamp << " ns is not after the previous one at t=" << previous_stamp
       << " ns";
    return Status::OutOfOrder(os.str());
  }
  return Status::Ok();
}

}  // namespace stagvio
