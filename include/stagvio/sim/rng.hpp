#pragma once
/// \file sim/rng.hpp
/// A small, portable, deterministic random generator for the simulator.
///
/// std::normal_distribution and friends are implementation-defined, so the
/// same seed could give other numbers with another standard library. The
/// simulator promises byte-identical output for (config, seed), hence its own
/// generator: xoshiro256** seeded through SplitMix64, uniform doubles from
/// the top 53 bits, normals by Box-Muller. Each sensor / noise source gets its
/// own stream (`Rng(seed, stream)`), as in OpenVINS's simulator, so adding
/// draws to one source does not shift the others.

#include <cmath>
#include <cstdint>

namespace stagvio::sim {

class Rng {
 public:
  /// Named streams so that every noise source is independent.
  enum Stream : std::uint64_t {
    kScene = 1,
    kImu = 2,
    kImage = 3,
    kDetector = 4,
    kWheel = 5,
    kImageCam1 = 6,  ///< the second camera's sensor noise (stereo): cam0's draws stay as they are
  };

  explicit Rng(std::uint64_t seed, std::uint64_t stream = 0) {
    std::uint64_t x = seed ^ (0x9E3779B97F4A7C15ULL * (stream + 1));
    for (auto& s : s_) s = splitmix(&x);
  }

  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Uniform integer in [a, b] (b - a < 2^32; the tiny modulo bias is irrelevant here).
  int uniformInt(int a, int b) {
    return a + static_cast<int>(next() % static_cast<std::uint64_t>(static_cast<std::int64_t>(b) - a + 1));
  }
  /// True with probability p.
  bool bernoulli(double p) { return uniform() < p; }
  /// Standard normal (Box-Muller; the second value is cached).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }
  double normal(double mean, double stddev) { return mean + stddev * normal(); }
  /// Poisson-distributed count with mean `lambda` (Knuth; fine for small lambda).
  int poisson(double lambda) {
    const double limit = std::exp(-lambda);
    int k = 0;
    double p = uniform();
    while (p > limit) {
      ++k;
      p *= uniform();
    }
    return k;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static std::uint64_t splitmix(std::uint64_t* x) {
    std::uint64_t z = (*x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  std::uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace stagvio::sim
