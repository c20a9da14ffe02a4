#include "estimation/sliding_window/wheel_speed.hpp"

#include <algorithm>
#include <memory>

namespace stagvio::estimation::sw {

bool WheelSpeedBuffer::speedAt(Timestamp stamp, double max_gap_s, double* speed, bool* held) const {
  if (held != nullptr) *held = false;
  if (samples_.empty()) return false;
  const Duration max_gap = fromSeconds(max_gap_s);
  // First sample at or after the stamp.
  const auto it = std::lower_bound(samples_.begin(), samples_.end(), stamp,
                                   [](const WheelSpeedSample& s, Timestamp t) { return s.stamp < t; });
  if (it != samples_.end() && it->stamp == stamp) {
    *speed = it->speed_mps;
    return true;
  }
  if (it == samples_.begin()) return false;  // every sample is later
  const WheelSpeedSample& a = *(it - 1);
  if (it == samples_.end()) {
    // The newest sample is older than the frame: hold it over a short gap.
    if (stamp - a.stamp > max_gap) return false;
    *speed = a.speed_mps;
    if (held != nullptr) *held = true;
    return true;
  }
  const WheelSpeedSample& b = *it;
  if (b.stamp - a.stamp > max_gap) return false;
  const double u = static_cast<double>(stamp - a.stamp) / static_cast<double>(b.stamp - a.stamp);
  *speed = (1.0 - u) * a.speed_mps + u * b.speed_mps;
  return true;
}

void WheelSpeedBuffer::trimBefore(Timestamp stamp) {
  while (samples_.size() >= 2 && samples_[1].stamp <= stamp) samples_.pop_front();
}

int attachWheelSpeeds(Window& w, const WheelSpeedBuffer& buffer, const WheelSpeedOptions& opt,
                      BackendRecoveryStats* rstats) {
  if (buffer.empty()) return 0;
  int n = 0;
  for (auto& f : w.frames) {
    if (f->wheel_factor && !f->wheel_provisional) continue;
    double s = 0.0;
    bool held = false;
    if (!buffer.speedAt(f->stamp, opt.max_gap_s, &s, &held)) continue;
    if (f->wheel_factor && held) continue;  // still no later sample
    n += !f->wheel_factor;
    f->wheel_factor = std::make_unique<WheelSpeedFactor>(s, opt.sigma_mps, opt.zero_speed_mps);
    f->wheel_provisional = held;
  }
  rstats->wheel_speed_frames += n;
  return n;
}

}  // namespace stagvio::estimation::sw
