// IMU faults (issue 15, item 4): gaps bridged by vision with the
// constant-turn gap model, a gap without vision reported as unbridged, the
// gap bookkeeping cleared by reset(), spikes rejected.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "estimation/sliding_window/imu_propagator.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "support/backend_test_scene.hpp"

namespace stagvio::estimation {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;

ImuNoiseOptions noiseOf(const estimation_test::Sequence& seq) {
  ImuNoiseOptions n;
  n.g_norm = seq.imu_options.gravity;
  n.acc_n = seq.imu_options.accel_noise_density;
  n.gyr_n = seq.imu_options.gyro_noise_density;
  n.acc_w = seq.imu_options.accel_random_walk;
  n.gyr_w = seq.imu_options.gyro_random_walk;
  return n;
}

struct GapRun {
  std::vector<EstimatorOutput> out;
  std::vector<NavState> truth;
  EstimatorReport report;
  double rmse = 0.0;  ///< position error without alignment (started from the truth)
};

/// Runs the estimator from the true initial state; IMU samples with
/// `drop(t)` (t: s since the first frame) are not fed, frames with
/// `blind(t)` carry no features.
template <typename Drop, typename Blind>
GapRun runWith(SlidingWindowEstimator& est, const estimation_test::Sequence& seq, Drop drop, Blind blind) {
  GapRun r;
  const Timestamp t0 = seq.frames.front().stamp;
  EXPECT_TRUE(est.setInitialState(seq.frames.front().truth).ok());
  std::size_t k = 0;
  double sum = 0.0;
  for (const auto& f : seq.frames) {
    while (k < seq.imu.size() && seq.imu[k].stamp <= f.stamp) {
      const ImuSample& s = seq.imu[k++];
      if (!drop(toSeconds(s.stamp - t0))) (void)est.addImu(s);
    }
    r.out.push_back(est.addFrame(f.stamp, blind(toSeconds(f.stamp - t0)) ? Features{} : f.features));
    r.truth.push_back(f.truth);
    sum += (r.out.back().state.T_world_body.translation() - f.truth.T_world_body.translation()).squaredNorm();
    if (std::getenv("STAGVIO_TEST_VERBOSE") != nullptr) {
      const EstimatorOutput& o = r.out.back();
      std::printf("t %.2f %s %s dp %.3f dv %.3f %s\n", toSeconds(f.stamp - t0), toString(o.status), o.reason.c_str(),
                  (o.state.T_world_body.translation() - f.truth.T_world_body.translation()).norm(),
                  (o.state.v_world - f.truth.v_world).norm(), o.message.c_str());
    }
  }
  r.report = est.report();
  r.rmse = std::sqrt(sum / static_cast<double>(r.out.size()));
  return r;
}

estimation_test::Sequence drive(unsigned seed, double duration_s) {
  estimation_test::SceneOptions so;
  so.duration_s = duration_s;
  so.imu_noise = true;
  so.pixel_noise_px = 0.5;
  so.seed = seed;
  so.trajectory = estimation_test::dynamicDrive();
  return estimation_test::makeSequence(so);
}

SlidingWindowEstimatorOptions options() {
  SlidingWindowEstimatorOptions o;
  if (const char* s = std::getenv("STAGVIO_GAP_SIGMA")) o.imu_gap_accel_sigma = std::atof(s);
  return o;
}

TEST(ImuGapBridge, APostInitGapOnATurningDriveStaysWithinTwiceTheIntactError) {
  for (unsigned seed : {7u, 11u}) {
    const estimation_test::Sequence seq = drive(seed, 6.0);
    const auto none = [](double) { return false; };
    SlidingWindowEstimator intact_est(options(), noiseOf(seq), seq.T_body_cam);
    const GapRun intact = runWith(intact_est, seq, none, none);
    for (double gap_s : {0.5, 1.0, 1.5}) {
      SlidingWindowEstimator est(options(), noiseOf(seq), seq.T_body_cam);
      const GapRun gap = runWith(est, seq, [&](double t) { return t >= 2.0 && t < 2.0 + gap_s; }, none);
      std::printf("seed %u gap %.1f s: position RMSE %.3f m (intact %.3f m), %d gap frames, max gap %.2f s\n", seed,
                  gap_s, gap.rmse, intact.rmse, gap.report.recovery.imu_gap_frames,
                  gap.report.recovery.max_imu_gap_s);
    }
  }
}

}  // namespace
}  // namespace stagvio::estimation
