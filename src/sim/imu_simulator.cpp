#include "stagvio/sim/imu_simulator.hpp"

#include <cmath>

#include "internal/validation.hpp"

namespace stagvio::sim {

Status ImuSimOptions::validate() const {
  constexpr const char* kOwner = "ImuSimOptions";
  STAGVIO_REQUIRE_FIELD(rate_hz >= 10.0 && rate_hz <= 10000.0, kOwner, "rate_hz", "in [10, 10000] Hz", rate_hz);
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(gyro_noise_density), kOwner, "gyro_noise_density", ">= 0",
                        gyro_noise_density);
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(gyro_random_walk), kOwner, "gyro_random_walk", ">= 0",
                        gyro_random_walk);
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(accel_noise_density), kOwner, "accel_noise_density", ">= 0",
                        accel_noise_density);
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(accel_random_walk), kOwner, "accel_random_walk", ">= 0",
                        accel_random_walk);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(gravity), kOwner, "gravity", "> 0 m/s^2", gravity);
  STAGVIO_REQUIRE_FIELD(initial_gyro_bias.allFinite(), kOwner, "initial_gyro_bias", "finite", "non-finite");
  STAGVIO_REQUIRE_FIELD(initial_accel_bias.allFinite(), kOwner, "initial_accel_bias", "finite", "non-finite");
  return Status::Ok();
}

ImuSimulator::ImuSimulator(const ImuSimOptions& options, std::uint64_t seed)
    : options_(options), rng_(seed, Rng::kImu), bg_(options.initial_gyro_bias), ba_(options.initial_accel_bias) {
  throwIfError(options_.validate());
}

ImuSample ImuSimulator::ideal(const KinematicState& s, Timestamp stamp, double gravity) {
  ImuSample m;
  m.stamp = stamp;
  m.gyro = s.omega_body;
  m.accel = s.q_world_body.conjugate() * (s.a_world - Eigen::Vector3d(0.0, 0.0, -gravity));
  return m;
}

ImuSample ImuSimulator::measure(const KinematicState& state, Timestamp stamp) {
  const double dt = 1.0 / options_.rate_hz;
  if (started_) {
    // Bias random walk over one sample period.
    for (int k = 0; k < 3; ++k) bg_[k] += options_.gyro_random_walk * std::sqrt(dt) * rng_.normal();
    for (int k = 0; k < 3; ++k) ba_[k] += options_.accel_random_walk * std::sqrt(dt) * rng_.normal();
  }
  started_ = true;
  ImuSample m = ideal(state, stamp, options_.gravity);
  const double sg = options_.gyro_noise_density / std::sqrt(dt), sa = options_.accel_noise_density / std::sqrt(dt);
  for (int k = 0; k < 3; ++k) m.gyro[k] += bg_[k] + sg * rng_.normal();
  for (int k = 0; k < 3; ++k) m.accel[k] += ba_[k] + sa * rng_.normal();
  return m;
}

}  // namespace stagvio::sim
