#pragma once
/// \file core/wheel_speed.hpp
/// Wheel-odometry speed: an optional third sensor for ground vehicles.
///
/// Why: on a car driving a steady turn at nearly constant speed the
/// accelerometer sees a body-fixed centripetal acceleration that an
/// accelerometer bias imitates, so monocular VIO observes the metric scale
/// only through the speed changes (Wu et al., "VINS on Wheels", ICRA 2017;
/// docs/estimator.md, "Why the window cannot hold scale on the drive"). A
/// wheel encoder measures the speed directly.

#include "stagvio/export.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/core/time.hpp"

namespace stagvio {

/// One wheel-odometry reading: the magnitude of the body (IMU) frame's
/// velocity, m/s, >= 0 (a wheel encoder's speed; the lever arm from the
/// wheels to the IMU is neglected, which at a yaw rate w and a lever arm l
/// errs by at most w * l: 0.02 m/s at 0.2 rad/s and 0.1 m).
struct WheelSpeedSample {
  Timestamp stamp = 0;     ///< ns, IMU clock
  double speed_mps = 0.0;  ///< m/s, >= 0
};

/// Checks one sample against the previous accepted stamp: a finite speed
/// >= 0 and strictly increasing time (`previous_stamp` is ignored when
/// `has_previous` is false).
STAGVIO_EXPORT Status checkWheelSpeedSample(const WheelSpeedSample& sample, bool has_previous,
                                            Timestamp previous_stamp);

}  // namespace stagvio
