// Wheel-odometry speed: the sample check, the factor, the per-frame buffer,
// and what it changes in the sliding-window estimator (a moving start on a
// constant-speed turn, the false still start).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "estimation/sliding_window/wheel_speed.hpp"
#include "estimation/wheel_speed_factor.hpp"
#include "stagvio/core/wheel_speed.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "stagvio/estimation/strapdown_estimator.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/sim/trajectory.hpp"
#include "support/aligned_ate.hpp"
#include "support/backend_noise.hpp"
#include "support/backend_test_scene.hpp"

namespace stagvio {
namespace {

using estimation::EstimatorOutput;
using estimation::EstimatorStatus;
using estimation::SlidingWindowEstimator;
using estimation::SlidingWindowEstimatorOptions;
using estimation::WheelSpeedFactor;

TEST(WheelSpeedSample, CheckRejectsNonFiniteNegativeAndOutOfOrder) {
  EXPECT_TRUE(checkWheelSpeedSample({10, 3.0}, false, 0).ok());
  EXPECT_TRUE(checkWheelSpeedSample({10, 0.0}, true, 9).ok());
  const Status nan = checkWheelSpeedSample({10, std::nan("")}, false, 0);
  EXPECT_EQ(nan.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(nan.message().find("finite"), std::string::npos) << nan.message();
  EXPECT_EQ(checkWheelSpeedSample({10, -0.1}, false, 0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(checkWheelSpeedSample({10, 1.0}, true, 10).code(), StatusCode::kOutOfOrder);
}

TEST(WheelSpeedFactor, ResidualAndJacobianMatchNumericDifferences) {
  const WheelSpeedFactor f(4.0, 0.05, 0.05);
  ASSERT_FALSE(f.zeroVelocity());
  ASSERT_EQ(f.residualSize(), 1);
  double sb[9] = {3.0, -2.0, 0.5, 0.1, 0.2, 0.3, 0.01, 0.02, 0.03};
  const double* params[1] = {sb};
  double r = 0.0, J[9];
  double* jac[1] = {J};
  ASSERT_TRUE(f.evaluate(params, &r, jac));
  const double speed = std::sqrt(9.0 + 4.0 + 0.25);
  EXPECT_NEAR(r, (speed - 4.0) / 0.05, 1e-12);
  for (int i = 0; i < 9; ++i) {
    double p[9];
    std::copy(sb, sb + 9, p);
    const double h = 1e-6;
    p[i] += h;
    const double* pp[1] = {p};
    double rp = 0.0;
    ASSERT_TRUE(f.evaluate(pp, &rp, nullptr));
    EXPECT_NEAR(J[i], (rp - r) / h, 1e-4) << "column " << i;
  }
  // Biases do not enter.
  for (int i = 3; i < 9; ++i) EXPECT_EQ(J[i], 0.0);
}

TEST(WheelSpeedFactor, StandingWheelsHoldTheWholeVelocity) {
  const WheelSpeedFactor f(0.01, 0.05, 0.05);
  ASSERT_TRUE(f.zeroVelocity());
  ASSERT_EQ(f.residualSize(), 3);
  double sb[9] = {0.1, -0.2, 0.05, 0, 0, 0, 0, 0, 0};
  const double* params[1] = {sb};
  double r[3], J[27];
  double* jac[1] = {J};
  ASSERT_TRUE(f.evaluate(params, r, jac));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r[i], sb[i] / 0.05, 1e-12);
    for (int j = 0; j < 9; ++j) EXPECT_EQ(J[9 * i + j], i == j ? 1.0 / 0.05 : 0.0);
  }
}

TEST(WheelSpeedBuffer, InterpolatesHoldsOverShortGapsAndRefusesLongOnes) {
  estimation::sw::WheelSpeedBuffer b;
  double s = -1.0;
  EXPECT_FALSE(b.speedAt(100, 0.05, &s));
  const Timestamp ms = 1'000'000;
  b.add({0, 1.0});
  b.add({20 * ms, 3.0});
  b.add({200 * ms, 5.0});  // a 180 ms gap before it
  EXPECT_TRUE(b.speedAt(5 * ms, 0.05, &s));
  EXPECT_NEAR(s, 1.5, 1e-12);
  EXPECT_TRUE(b.speedAt(20 * ms, 0.05, &s));
  EXPECT_EQ(s, 3.0);
  EXPECT_FALSE(b.speedAt(100 * ms, 0.05, &s)) << "interpolated across a 180 ms gap";
  EXPECT_FALSE(b.speedAt(-1, 0.05, &s)) << "before every sample";
  EXPECT_TRUE(b.speedAt(230 * ms, 0.05, &s)) << "the newest sample held for 30 ms";
  EXPECT_EQ(s, 5.0);
  EXPECT_FALSE(b.speedAt(260 * ms, 0.05, &s));
  b.trimBefore(150 * ms);
  EXPECT_EQ(b.size(), 2u) << "keeps the last sample before the stamp";
  EXPECT_TRUE(b.speedAt(200 * ms, 0.05, &s));
}

TEST(WheelSpeedBuffer, AHeldSpeedIsProvisionalUntilALaterSampleBracketsTheFrame) {
  // A host feeds wheel speeds up to the frame's time: the newest frame first
  // gets the last sample held, then the interpolated speed.
  estimation::sw::WheelSpeedBuffer b;
  estimation::sw::Window w(0.1, 200.0);
  const Timestamp ms = 1'000'000;
  NavState s;
  w.frames.push_back(w.makeFrame(30 * ms, s));
  estimation::WheelSpeedOptions opt;
  estimation::BackendRecoveryStats stats;
  b.add({0, 2.0});
  b.add({20 * ms, 3.0});
  EXPECT_EQ(estimation::sw::attachWheelSpeeds(w, b, opt, &stats), 1);
  ASSERT_TRUE(w.frames[0]->wheel_factor);
  EXPECT_TRUE(w.frames[0]->wheel_provisional);
  EXPECT_EQ(w.frames[0]->wheel_factor->speed(), 3.0);
  EXPECT_EQ(estimation::sw::attachWheelSpeeds(w, b, opt, &stats), 0) << "no later sample yet";
  EXPECT_TRUE(w.frames[0]->wheel_provisional);
  b.add({40 * ms, 5.0});
  EXPECT_EQ(estimation::sw::attachWheelSpeeds(w, b, opt, &stats), 0) << "replaced, not a new frame";
  EXPECT_FALSE(w.frames[0]->wheel_provisional);
  EXPECT_NEAR(w.frames[0]->wheel_factor->speed(), 4.0, 1e-12);
  EXPECT_EQ(stats.wheel_speed_frames, 1);
  b.add({60 * ms, 9.0});
  estimation::sw::attachWheelSpeeds(w, b, opt, &stats);
  EXPECT_NEAR(w.frames[0]->wheel_factor->speed(), 4.0, 1e-12) << "a final speed stays";
}

TEST(WheelSpeedOptions, ValidateNamesTheFieldAndYamlKeysParse) {
  SlidingWindowEstimatorOptions o;
  EXPECT_TRUE(o.validate().ok());
  o.wheel_speed.sigma_mps = 0.0;
  EXPECT_NE(o.validate().message().find("wheel_speed."), std::string::npos) << o.validate().message();
  EXPECT_NE(o.validate().message().find("sigma_mps"), std::string::npos) << o.validate().message();
  o = {};
  o.wheel_speed.max_gap_s = std::nan("");
  EXPECT_NE(o.validate().message().find("max_gap_s"), std::string::npos);
  o = {};
  o.wheel_speed.max_still_speed_mps = -1.0;
  EXPECT_NE(o.validate().message().find("max_still_speed_mps"), std::string::npos);

  const std::string path = ::testing::TempDir() + "/wheel_cfg.yaml";
  const auto load = [&](const std::string& body) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs(("%YAML:1.0\nstagvio:\n  estimator:\n    type: sliding_window\n    sliding_window:\n" + body).c_str(), f);
    std::fclose(f);
    return loadConfig(path);
  };
  const Config c = load("      wheel_speed: { sigma_mps: 0.1, max_gap_s: 0.2, zero_speed_mps: 0.02, "
                        "max_still_speed_mps: 0.3, in_alignment: false }\n");
  EXPECT_DOUBLE_EQ(c.sliding_window_estimator.wheel_speed.sigma_mps, 0.1);
  EXPECT_DOUBLE_EQ(c.sliding_window_estimator.wheel_speed.max_gap_s, 0.2);
  EXPECT_DOUBLE_EQ(c.sliding_window_estimator.wheel_speed.zero_speed_mps, 0.02);
  EXPECT_DOUBLE_EQ(c.sliding_window_estimator.wheel_speed.max_still_speed_mps, 0.3);
  EXPECT_FALSE(c.sliding_window_estimator.wheel_speed.in_alignment);
  EXPECT_THROW(load("      wheel_speed: { sigma: 0.1 }\n"), ConfigError);
  EXPECT_THROW(load("      wheel_speed: { sigma_mps: -1 }\n"), ConfigError);
}

TEST(WheelSpeed, AnEstimatorThatCannotUseItSaysSo) {
  estimation::StrapdownEstimator est;
  const Status s = est.addWheelSpeed({1, 2.0});
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("wheel"), std::string::npos) << s.message();
}

TEST(WheelSpeed, SlidingWindowRejectsBadSamples) {
  SlidingWindowEstimator est(SlidingWindowEstimatorOptions{}, ImuNoiseOptions{}, Pose3());
  EXPECT_TRUE(est.addWheelSpeed({10, 1.0}).ok());
  EXPECT_EQ(est.addWheelSpeed({10, 1.0}).code(), StatusCode::kOutOfOrder);
  EXPECT_EQ(est.addWheelSpeed({20, -1.0}).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(est.addWheelSpeed({20, 1.0}).ok());
}

struct WheelRun {
  int init_frame = -1;
  double init_time_s = 0.0;
  std::string method, last_message;
  double relative_scale_std = 0.0;
  double speed_ratio = 0.0;  ///< estimated / true speed at the initialization
  double ate = 0.0;
  int tracked = 0;
  int wheel_frames = 0;
};

/// Runs the estimator over `seq`; with `wheel_sigma` > 0 also wheel speeds
/// at 50 Hz, the trajectory's true speed (times `speed_of_truth`) plus
/// white noise of that std. `truth_speed(t)`: the speed at trajectory time t.
template <typename TruthSpeed>
WheelRun runWith(const estimation_test::Sequence& seq, double wheel_sigma, TruthSpeed truth_speed) {
  SlidingWindowEstimatorOptions opt;
  SlidingWindowEstimator est(opt, estimation_test::noiseFor(seq, true), seq.T_body_cam);
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Timestamp wheel_period = 20'000'000;
  Timestamp next_wheel = seq.start_stamp;
  WheelRun r;
  std::size_t k = 0;
  std::vector<Pose3> gt, es;
  for (std::size_t i = 0; i < seq.frames.size(); ++i) {
    const auto& f = seq.frames[i];
    while (k < seq.imu.size() && seq.imu[k].stamp <= f.stamp) {
      if (wheel_sigma > 0.0) {
        while (next_wheel <= seq.imu[k].stamp) {
          const double v = truth_speed(toSeconds(next_wheel - seq.start_stamp));
          const double s = v < 1e-6 ? 0.0 : std::max(0.0, v + wheel_sigma * gauss(rng));
          EXPECT_TRUE(est.addWheelSpeed({next_wheel, s}).ok());
          next_wheel += wheel_period;
        }
      }
      EXPECT_TRUE(est.addImu(seq.imu[k++]).ok());
    }
    const EstimatorOutput out = est.addFrame(f.stamp, f.features);
    r.last_message = out.message;
    if (out.status != EstimatorStatus::kTracking) continue;
    if (r.init_frame < 0) {
      r.init_frame = static_cast<int>(i);
      r.init_time_s = toSeconds(f.stamp - seq.frames[0].stamp);
      r.method = est.lastInitializationReport().method;
      r.relative_scale_std = est.lastInitializationReport().relative_scale_std;
      const double v_true = f.truth.v_world.norm();
      r.speed_ratio = v_true > 1e-6 ? out.state.v_world.norm() / v_true : 0.0;
    }
    ++r.tracked;
    gt.push_back(f.truth.T_world_body);
    es.push_back(out.state.T_world_body);
  }
  if (gt.size() >= 3) r.ate = test::alignedAteRmse(gt, es);
  r.wheel_frames = est.report().recovery.wheel_speed_frames;
  return r;
}

TEST(WheelSpeed, MovingStartOnAConstantSpeedTurnInitializesWithinThreeSeconds) {
  // The scene of ConstantSpeedTurnInitializesOnceTheBufferIsFull: the
  // simulator's drive moving from t = 0, where the scale is hardly
  // observable from the IMU (a body-fixed centripetal acceleration looks
  // like an accelerometer bias). Without wheel speeds the visual-inertial
  // start waits for max_span_s; with them the alignment's scale is pinned
  // at the first attempt.
  estimation_test::SceneOptions so;
  so.duration_s = 8.0;
  so.max_features = 100;
  so.pixel_noise_px = 0.5;
  so.imu_noise = true;
  so.trajectory = sim::TrajectoryOptions{};
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  const sim::Trajectory traj(seq.trajectory_options);
  const auto speed = [&](double t) { return traj.at(t).v_world.norm(); };
  const WheelRun without = runWith(seq, 0.0, speed);
  const WheelRun with = runWith(seq, 0.05, speed);
  std::printf("constant-speed turn: without wheels init %.2f s (%s), speed ratio %.3f, ATE %.3f m; with wheels "
              "init %.2f s (%s), std %.3f, speed ratio %.3f, ATE %.3f m over %.1f m, %d wheel frames\n",
              without.init_time_s, without.method.c_str(), without.speed_ratio, without.ate, with.init_time_s,
              with.method.c_str(), with.relative_scale_std, with.speed_ratio, with.ate, seq.path_length_m,
              with.wheel_frames);
  ASSERT_GE(with.init_frame, 0) << with.last_message;
  EXPECT_EQ(with.method, "visual_inertial");
  EXPECT_LE(with.init_time_s, 3.0);
  EXPECT_LT(with.relative_scale_std, 0.1);
  EXPECT_NEAR(with.speed_ratio, 1.0, 0.05);
  EXPECT_EQ(with.tracked, static_cast<int>(seq.frames.size()) - with.init_frame);
  EXPECT_GT(with.wheel_frames, 0);
  EXPECT_LT(with.ate, 0.01 * seq.path_length_m);
  // The control: without wheels the same drive does not start this early.
  EXPECT_TRUE(without.init_frame < 0 || without.init_time_s > 3.0) << without.init_time_s;
}

TEST(WheelSpeed, TurningWheelsRefuseAStillStart) {
  // A platform at rest (IMU and image still) while the wheels report 4 m/s
  // (an inconsistent input, as a constant-velocity drive looks to the IMU):
  // no still start; with standing wheels it starts still as usual.
  estimation_test::SceneOptions so;
  so.duration_s = 2.0;
  so.max_features = 100;
  so.stationary = true;
  so.imu_noise = true;
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  const WheelRun turning = runWith(seq, 1e-9, [](double) { return 4.0; });
  EXPECT_LT(turning.init_frame, 0) << "started (" << turning.method << ") at " << turning.init_time_s << " s";
  EXPECT_NE(turning.last_message.find("wheel speed"), std::string::npos) << turning.last_message;
  const WheelRun standing = runWith(seq, 1e-9, [](double) { return 0.0; });
  ASSERT_GE(standing.init_frame, 0) << standing.last_message;
  EXPECT_EQ(standing.method, "stationary");
}

}  // namespace
}  // namespace stagvio
