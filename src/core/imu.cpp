#include "stagvio/core/imu.hpp"

#include <sstream>

#include "internal/validation.hpp"

namespace stagvio {

Status ImuNoiseOptions::validate() const {
  constexpr const char* kOwner = "ImuNoiseOptions";
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(acc_n), kOwner, "acc_n", "> 0", acc_n);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(gyr_n), kOwner, "gyr_n", "> 0", gyr_n);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(acc_w), kOwner, "acc_w", "> 0", acc_w);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(gyr_w), kOwner, "gyr_w", "> 0", gyr_w);
  // Plausibility: a thousand times beyond any MEMS or tactical IMU's
  // datasheet either way is a typo or a wrong unit (acc_n 1e6 made the
  // estimator ignore the IMU, gyr_n 1e300 gave NaN residuals).
  STAGVIO_REQUIRE_FIELD(acc_n >= 1e-6 && acc_n <= 10.0, kOwner, "acc_n", "in [1e-6, 10] m/s^2/sqrt(Hz)", acc_n);
  STAGVIO_REQUIRE_FIELD(gyr_n >= 1e-7 && gyr_n <= 1.0, kOwner, "gyr_n", "in [1e-7, 1] rad/s/sqrt(Hz)", gyr_n);
  STAGVIO_REQUIRE_FIELD(acc_w >= 1e-9 && acc_w <= 10.0, kOwner, "acc_w", "in [1e-9, 10] m/s^3/sqrt(Hz)", acc_w);
  STAGVIO_REQUIRE_FIELD(gyr_w >= 1e-10 && gyr_w <= 1.0, kOwner, "gyr_w", "in [1e-10, 1] rad/s^2/sqrt(Hz)", gyr_w);
  STAGVIO_REQUIRE_FIELD(std::isfinite(g_norm) && g_norm > 9.0 && g_norm < 10.5, kOwner, "g_norm",
                        "in (9.0, 10.5) m/s^2", g_norm);
  return Status::Ok();
}

Status checkImuSample(const ImuSample& sample, bool has_previous, Timestamp previous_stamp) {
  if (!sample.allFinite()) {
    std::ostringstream os;
    os << "IMU sample at t=" << sample.stamp << " ns has a non-finite value (accel "
       << sample.accel.transpose() << ", gyro " << sample.gyro.transpose() << ')';
    return Status::InvalidArgument(os.str());
  }
  if (has_previous && sample.stamp <= previous_stamp) {
    std::ostringstream os;
    os << "IMU sample at t=" << sample.stamp << " ns is not after the previous one at t="
       << previous_stamp << " ns";
    return Status::OutOfOrder(os.str());
  }
  return Status::Ok();
}

}  // namespace stagvio
