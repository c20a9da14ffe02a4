// Visual-inertial initialization: visual SfM, gyro bias, alignment, the
// estimator's initialization paths (still start, visual-inertial, refusals)
// on synthetic sequences, and the still start on the real EuRoC slice.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "support/aligned_ate.hpp"
#include "support/backend_noise.hpp"
#include "support/backend_test_scene.hpp"
#include "estimation/imu_preintegration.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "estimation/visual_inertial_alignment.hpp"
#include "estimation/visual_inertial_initializer.hpp"
#include "estimation/visual_sfm.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/dataset/euroc_dataset.hpp"
#include "stagvio/dataset/replay.hpp"
#include "stagvio/eval/alignment.hpp"
#include "stagvio/eval/metrics.hpp"
#include "stagvio/pipeline/pipeline.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "support/test_util.hpp"

namespace stagvio::estimation {
namespace {

using estimation_test::noiseFor;

using estimation::ImuPreintegration;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
double deg(double rad) { return rad * 180.0 / kPi; }

estimation::SfmFrame sfmFrame(const estimation_test::Frame& f) {
  estimation::SfmFrame s;
  s.stamp = f.stamp;
  for (const Feature& ft : f.features) s.observations[ft.id] = ft.normalized;
  return s;
}

/// Pre-integration of the sequence's IMU between two stamps at zero bias.
std::unique_ptr<ImuPreintegration> preintegrate(const estimation_test::Sequence& seq, const ImuNoiseOptions& n,
                                                Timestamp t0, Timestamp t1) {
  std::unique_ptr<ImuPreintegration> pre;
  for (const ImuSample& s : seq.imu) {
    if (s.stamp < t0) continue;
    if (s.stamp > t1) break;
    if (!pre) {
      pre = std::make_unique<ImuPreintegration>(n, s, Vector3d::Zero(), Vector3d::Zero());
    } else {
      EXPECT_TRUE(pre->integrate(s).ok());
    }
  }
  return pre;
}

/// Angle between the true and estimated gravity directions seen from the body.
double gravityErrorDeg(const NavState& est, const NavState& truth) {
  const Vector3d a = est.T_world_body.rotation().conjugate() * Vector3d::UnitZ();
  const Vector3d b = truth.T_world_body.rotation().conjugate() * Vector3d::UnitZ();
  return deg(std::acos(std::min(1.0, a.dot(b))));
}

class VisualSfmDrive : public ::testing::TestWithParam<bool> {};

TEST_P(VisualSfmDrive, RecoversRelativePosesUpToScale) {
  estimation_test::SceneOptions so;
  so.duration_s = 1.0;
  so.pixel_noise_px = 0.5;
  if (GetParam()) so.trajectory = estimation_test::dynamicDrive();
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  std::vector<estimation::SfmFrame> frames;
  for (const auto& f : seq.frames) frames.push_back(sfmFrame(f));
  estimation::SfmResult r;
  const Status st = estimation::runVisualSfm(frames, {}, &r);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(r.T_ref_cam.size(), frames.size());
  EXPECT_GE(r.mean_parallax_px, 30.0);
  EXPECT_LT(r.ba_rms_px, 1.0);
  const auto cam = [&](std::size_t k) { return seq.frames[k].truth.T_world_body * seq.T_body_cam; };
  const std::size_t ref = static_cast<std::size_t>(r.reference_frame);
  const Pose3 T_ref_newest_true = cam(ref).inverse() * cam(frames.size() - 1);
  const double scale = T_ref_newest_true.translation().norm() / r.T_ref_cam.back().translation().norm();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const Pose3 truth = cam(ref).inverse() * cam(k);
    EXPECT_LT(deg(Pose3::rotationDistance(truth, r.T_ref_cam[k])), 0.2) << k;
    EXPECT_LT((truth.translation() - scale * r.T_ref_cam[k].translation()).norm(),
              0.01 * T_ref_newest_true.translation().norm() + 0.005)
        << k;
  }
}

INSTANTIATE_TEST_SUITE_P(DefaultAndDynamic, VisualSfmDrive, ::testing::Bool());

TEST(VisualSfm, RefusesWithoutParallaxAndUnderPureRotation) {
  // Stationary camera: no parallax.
  estimation_test::SceneOptions so;
  so.duration_s = 1.0;
  so.stationary = true;
  so.pixel_noise_px = 0.5;
  const estimation_test::Sequence still = estimation_test::makeSequence(so);
  std::vector<estimation::SfmFrame> frames;
  for (const auto& f : still.frames) frames.push_back(sfmFrame(f));
  estimation::SfmResult r;
  Status st = estimation::runVisualSfm(frames, {}, &r);
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("parallax"), std::string::npos) << st.message();

  // Pure rotation about the camera centre (yaw 0.3 rad over 5 frames): large
  // raw parallax, none once the rotation is removed.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> px(0.0, 0.5 / 460.0);
  std::vector<Vector3d> points;
  for (int i = 0; i < 300; ++i) points.emplace_back(8.0 * u(rng), 5.0 * u(rng), 12.0 + 6.0 * u(rng));
  frames.clear();
  for (int k = 0; k < 5; ++k) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.075 * k, Vector3d::UnitY()).toRotationMatrix();
    estimation::SfmFrame f;
    for (int i = 0; i < 300; ++i) {
      const Vector3d pc = R.transpose() * points[static_cast<std::size_t>(i)];
      const Eigen::Vector2d m = pc.head<2>() / pc.z() + Eigen::Vector2d(px(rng), px(rng));
      if (std::abs(m.x()) < 0.8 && std::abs(m.y()) < 0.5) f.observations[i] = m;
    }
    frames.push_back(f);
  }
  st = estimation::runVisualSfm(frames, {}, &r);
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("no baseline"), std::string::npos) << st.message();

  estimation::VisualSfmOptions bad;
  bad.min_inliers = 2;
  EXPECT_NE(estimation::runVisualSfm(frames, bad, &r).message().find("min_inliers"), std::string::npos);
}

/// Alignment inputs from the truth camera poses (scaled by `sfm_scale`, as a
/// SfM up to scale would give) and the sequence's IMU.
struct AlignmentFixture {
  estimation_test::Sequence seq;
  ImuNoiseOptions noise;
  std::vector<std::unique_ptr<ImuPreintegration>> pre;
  std::vector<estimation::AlignmentFrame> frames;
  Pose3 T_c0_w;

  AlignmentFixture(double sfm_scale, std::size_t n_frames,
                   const sim::TrajectoryOptions& trajectory = estimation_test::dynamicDrive(), bool imu_noise = true) {
    estimation_test::SceneOptions so;
    so.duration_s = 1.0 * static_cast<double>(n_frames) / 10.0;
    so.imu_noise = imu_noise;
    so.max_features = 10;
    so.landmarks = 100;
    so.trajectory = trajectory;
    seq = estimation_test::makeSequence(so);
    noise = noiseFor(seq, true);
    T_c0_w = (seq.frames[0].truth.T_world_body * seq.T_body_cam).inverse();
    for (std::size_t k = 0; k < n_frames && k < seq.frames.size(); ++k) {
      Pose3 T = T_c0_w * seq.frames[k].truth.T_world_body * seq.T_body_cam;
      T.setTranslation(T.translation() / sfm_scale);
      pre.push_back(k == 0 ? nullptr : preintegrate(seq, noise, seq.frames[k - 1].stamp, seq.frames[k].stamp));
      frames.push_back({T, pre.back().get()});
    }
  }
};

TEST(VisualInertialAlignment, RecoversGyroBiasScaleAndGravity) {
  AlignmentFixture fx(0.37, 11);
  Vector3d bg;
  ASSERT_TRUE(estimation::estimateGyroBias(fx.frames, fx.seq.T_body_cam, &bg).ok());
  const Vector3d bg_true = fx.seq.frames[5].truth.bias_gyro;
  std::printf("gyro bias true %.5f %.5f %.5f, estimated %.5f %.5f %.5f\n", bg_true.x(), bg_true.y(), bg_true.z(),
              bg.x(), bg.y(), bg.z());
  EXPECT_GT(bg_true.norm(), 1e-3);
  EXPECT_LT((bg - bg_true).norm(), 0.2 * bg_true.norm());
  EXPECT_LT((fx.pre.back()->linearizedBiasGyro() - bg).norm(), 1e-12);  // re-propagated

  estimation::AlignmentResult r;
  const Status st = estimation::alignVisualInertial(fx.frames, fx.seq.T_body_cam, fx.noise.g_norm, {}, &r);
  ASSERT_TRUE(st.ok()) << st.message();
  std::printf("alignment: scale %.4f (true %.4f), |g_free| %.3f, excitation %.3f m/s^2\n", r.scale, 0.37,
              r.free_gravity_norm, r.accel_excitation);
  EXPECT_NEAR(r.scale, 0.37, 0.02 * 0.37);
  const Vector3d g_true = fx.T_c0_w.rotation() * Vector3d(0, 0, -fx.noise.g_norm);
  EXPECT_LT(deg(std::acos(std::min(1.0, r.gravity_c0.normalized().dot(g_true.normalized())))), 1.0);
  EXPECT_NEAR(r.gravity_c0.norm(), fx.noise.g_norm, 1e-9);
  ASSERT_EQ(r.v_c0.size(), fx.frames.size());
  const Vector3d v_true = fx.T_c0_w.rotation() * fx.seq.frames[5].truth.v_world;
  EXPECT_LT((r.v_c0[5] - v_true).norm(), 0.05 * v_true.norm());
}

TEST(VisualInertialAlignment, ScaleOnAConstantSpeedTurn) {
  // The simulator's default drive: near-constant speed on an ellipse, so the
  // body-frame specific force barely changes (the old excitation gate read
  // ~0.04 m/s^2) while the centripetal acceleration gives the scale. With the
  // simulator's accelerometer bias (0.04 m/s^2 along gravity) ignored, |g|
  // fixed pushed it into the scale: 0.655 for 0.37 over 2 s. Estimated with
  // the refinement, the scale holds; the reported std covers the error.
  for (const int n_frames : {21, 31, 41}) {
    AlignmentFixture fx(0.37, static_cast<std::size_t>(n_frames), sim::TrajectoryOptions{});
    Vector3d bg;
    ASSERT_TRUE(estimation::estimateGyroBias(fx.frames, fx.seq.T_body_cam, &bg).ok());
    estimation::VisualInertialAlignmentOptions o;
    o.max_relative_scale_std = 1.0;  // report, do not refuse
    estimation::AlignmentResult r;
    const Status st = estimation::alignVisualInertial(fx.frames, fx.seq.T_body_cam, fx.noise.g_norm, o, &r);
    ASSERT_TRUE(st.ok()) << st.message();
    const Vector3d ba_true = fx.seq.frames[0].truth.bias_accel;
    std::printf("constant-speed turn, %d frames: scale %.4f (true 0.37), std %.4f of it, excitation %.3f m/s^2, "
                "accel bias %.3f %.3f %.3f (true %.3f %.3f %.3f)\n",
                n_frames, r.scale, r.relative_scale_std, r.accel_excitation, r.bias_accel.x(), r.bias_accel.y(),
                r.bias_accel.z(), ba_true.x(), ba_true.y(), ba_true.z());
    EXPECT_LT(std::abs(r.scale / 0.37 - 1.0), 3.0 * r.relative_scale_std) << "the std is not consistent";
    if (n_frames >= 41) {
      EXPECT_NEAR(r.scale, 0.37, 0.05 * 0.37) << n_frames << " frames";
    }
    EXPECT_NEAR(r.bias_accel.dot(Vector3d::UnitZ()), ba_true.z(), 0.01) << "the bias along gravity is observable";
  }
}

/// A straight line at constant speed (a 4 km loop seen over seconds).
sim::TrajectoryOptions straightLine() {
  sim::TrajectoryOptions straight;
  straight.semi_axis_x_m = 4000.0;
  straight.semi_axis_y_m = 4000.0;
  straight.lap_time_s = 6000.0;
  straight.speed_modulation = 0.0;
  straight.height_amplitude_m = 0.0;
  straight.yaw_wiggle_rad = 0.0;
  straight.pitch_amplitude_rad = 0.0;
  straight.roll_amplitude_rad = 0.0;
  return straight;
}

TEST(VisualInertialAlignment, ConstantVelocityIsRefusedAsUnobservable) {
  // A straight line at constant speed: any scale fits (s pbar = v t); the
  // alignment must say so instead of returning one.
  const sim::TrajectoryOptions straight = straightLine();
  AlignmentFixture fx(0.37, 21, straight);
  Vector3d bg;
  ASSERT_TRUE(estimation::estimateGyroBias(fx.frames, fx.seq.T_body_cam, &bg).ok());
  estimation::AlignmentResult r;
  const Status st = estimation::alignVisualInertial(fx.frames, fx.seq.T_body_cam, fx.noise.g_norm, {}, &r);
  ASSERT_FALSE(st.ok()) << "scale " << r.scale;
  std::printf("constant velocity: %s\n", st.message().c_str());
}

TEST(VisualInertialAlignment, AKnownScaleNeedsNoExcitation) {
  // The constant-velocity line above, with the scale a stereo rig measures:
  // gravity and the velocities follow from metric positions without excitation.
  const sim::TrajectoryOptions straight = straightLine();
  AlignmentFixture fx(0.37, 11, straight);
  Vector3d bg;
  ASSERT_TRUE(estimation::estimateGyroBias(fx.frames, fx.seq.T_body_cam, &bg).ok());
  const estimation::KnownScale known{0.37 * 1.01, 0.01 * 0.37};
  estimation::AlignmentResult r;
  const Status st = estimation::alignVisualInertial(fx.frames, fx.seq.T_body_cam, fx.noise.g_norm, {}, &r, &known);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_NEAR(r.scale, known.scale, 1e-3 * known.scale);
  EXPECT_LT(r.relative_scale_std, 0.02);
  const Vector3d g_true_c0 = fx.T_c0_w.rotation() * Vector3d(0, 0, -fx.noise.g_norm);
  EXPECT_LT(deg(std::acos(std::min(1.0, r.gravity_c0.normalized().dot(g_true_c0.normalized())))), 1.0);
  const Vector3d v_true_c0 = fx.T_c0_w.rotation() * fx.seq.frames[10].truth.v_world;
  EXPECT_LT((r.v_c0.back() - v_true_c0).norm(), 0.03 * v_true_c0.norm() + 0.05);
  const estimation::KnownScale bad{-1.0, 0.1};
  EXPECT_EQ(estimation::alignVisualInertial(fx.frames, fx.seq.T_body_cam, fx.noise.g_norm, {}, &r, &bad).code(),
            StatusCode::kInvalidArgument);
}

TEST(VisualInertialAlignment, BadSolutionsAreRefusedWithTheReason) {
  AlignmentFixture fx(1.0, 11);
  ASSERT_TRUE(estimation::estimateGyroBias(fx.frames, fx.seq.T_body_cam, nullptr).ok());
  // Mirrored SfM translations: no positive scale explains the IMU.
  std::vector<estimation::AlignmentFrame> mirrored = fx.frames;
  for (auto& f : mirrored) f.T_c0_cam.setTranslation(-f.T_c0_cam.translation());
  estimation::AlignmentResult r;
  Status st = estimation::alignVisualInertial(mirrored, fx.seq.T_body_cam, fx.noise.g_norm, {}, &r);
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(st.message().find("scale") != std::string::npos || st.message().find("gravity") != std::string::npos)
      << st.message();
  // The wrong gravity magnitude (an IMU in other units) is refused.
  st = estimation::alignVisualInertial(fx.frames, fx.seq.T_body_cam, 2.0 * fx.noise.g_norm, {}, &r);
  EXPECT_NE(st.message().find("gravity magnitude"), std::string::npos) << st.message();
  // Excitation check.
  estimation::VisualInertialAlignmentOptions o;
  o.min_accel_excitation = 100.0;
  st = estimation::alignVisualInertial(fx.frames, fx.seq.T_body_cam, fx.noise.g_norm, o, &r);
  EXPECT_NE(st.message().find("excitation"), std::string::npos) << st.message();
  o.min_accel_excitation = -1.0;
  EXPECT_NE(estimation::alignVisualInertial(fx.frames, fx.seq.T_body_cam, fx.noise.g_norm, o, &r).message().find(
                "min_accel_excitation"),
            std::string::npos);
  std::vector<estimation::AlignmentFrame> one(fx.frames.begin(), fx.frames.begin() + 1);
  EXPECT_FALSE(estimation::estimateGyroBias(one, fx.seq.T_body_cam, nullptr).ok());
}

TEST(VisualInertialInitializer, GravityAlignedStatesFromNoisyTracksAndImu) {
  for (bool dynamic : {true, false}) {
    estimation_test::SceneOptions so;
    so.duration_s = 2.0;
    so.pixel_noise_px = 0.5;
    so.imu_noise = true;
    if (dynamic) so.trajectory = estimation_test::dynamicDrive();
    const estimation_test::Sequence seq = estimation_test::makeSequence(so);
    const ImuNoiseOptions noise = noiseFor(seq, true);
    std::vector<std::unique_ptr<ImuPreintegration>> pre;
    std::vector<estimation::InitializerFrame> frames;
    for (std::size_t k = 0; k < seq.frames.size(); k += 2) {
      estimation::InitializerFrame f;
      f.stamp = seq.frames[k].stamp;
      for (const Feature& ft : seq.frames[k].features) f.observations[ft.id] = ft.normalized;
      pre.push_back(frames.empty() ? nullptr : preintegrate(seq, noise, frames.back().stamp, f.stamp));
      f.preintegration = pre.back().get();
      frames.push_back(f);
    }
    estimation::InitializerResult r;
    const Status st = estimation::initializeVisualInertial(frames, seq.T_body_cam, noise.g_norm, {}, &r);
    if (!dynamic) {
      // The default drive is too smooth for the scale within 2 s (its
      // acceleration, centripetal, looks like a tilt or a bias): refused.
      EXPECT_NE(st.message().find("not observable"), std::string::npos) << st.message();
      continue;
    }
    ASSERT_TRUE(st.ok()) << st.message();
    const auto truth = [&](Timestamp t) {
      for (const auto& g : seq.frames)
        if (g.stamp == t) return g.truth;
      return NavState();
    };
    const NavState t0 = truth(frames.front().stamp), t1 = truth(frames.back().stamp);
    const double d_true = (t1.T_world_body.translation() - t0.T_world_body.translation()).norm();
    const double d_est = (r.states.back().T_world_body.translation() - r.states.front().T_world_body.translation()).norm();
    double g_err = 0.0;
    for (const NavState& s : r.states) g_err = std::max(g_err, gravityErrorDeg(s, truth(s.stamp)));
    std::printf("initializer (%s drive): scale error %.2f%%, gravity error %.3f deg, |v| error %.3f m/s\n",
                dynamic ? "dynamic" : "default", 100.0 * std::abs(d_est / d_true - 1.0), g_err,
                std::abs(r.states.back().v_world.norm() - t1.v_world.norm()));
    // Over 2 s (over 1 s the same drive gave ~7 % and ~6 deg: min_span_s).
    EXPECT_LT(std::abs(d_est / d_true - 1.0), 0.02);
    EXPECT_LT(g_err, 1.0);
    EXPECT_NEAR(r.states.front().T_world_body.translation().norm(), 0.0, 1e-9);
    const Eigen::Matrix3d R0 = r.states.front().T_world_body.rotationMatrix();
    EXPECT_NEAR(std::atan2(R0(1, 0), R0(0, 0)), 0.0, 1e-9);  // zero yaw
    EXPECT_GT(r.points_world.size(), 50u);
  }
}

struct InitRun {
  int init_frame = -1;        ///< index of the first tracked frame
  double init_time_s = 0.0;   ///< since the first frame
  double scale_error = 0.0;   ///< relative, from the window's first-to-last distance
  double gravity_error_deg = 0.0;
  double ate_rmse = 0.0;      ///< SE(3)-aligned over the tracked frames
  int tracked = 0;
  InitializationReport report;
  std::string last_message;
};

InitRun runFromScratch(const estimation_test::Sequence& seq, SlidingWindowEstimatorOptions opt, bool noisy) {
  opt.solver.max_solver_time_s = 10.0;
  SlidingWindowEstimator est(opt, noiseFor(seq, noisy), seq.T_body_cam);
  InitRun r;
  std::size_t k = 0;
  std::vector<Pose3> gt, es;
  for (std::size_t i = 0; i < seq.frames.size(); ++i) {
    const auto& f = seq.frames[i];
    while (k < seq.imu.size() && seq.imu[k].stamp <= f.stamp) EXPECT_TRUE(est.addImu(seq.imu[k++]).ok());
    const EstimatorOutput out = est.addFrame(f.stamp, f.features);
    r.last_message = out.message;
    if (out.status == EstimatorStatus::kInitializing) {
      EXPECT_FALSE(out.message.empty());
      EXPECT_EQ(est.lastInitializationReport().last_refusal, out.message);
      EXPECT_LT(r.init_frame, 0) << "initializing again at frame " << i << ": " << out.message;
      continue;
    }
    EXPECT_EQ(out.status, EstimatorStatus::kTracking) << i << ": " << out.message;
    if (out.status != EstimatorStatus::kTracking) continue;
    if (r.init_frame < 0) {
      r.init_frame = static_cast<int>(i);
      r.init_time_s = toSeconds(f.stamp - seq.frames[0].stamp);
      r.report = est.lastInitializationReport();
      const std::vector<NavState> w = est.windowStates();
      // Window states vs the truth at their stamps.
      auto truthAt = [&](Timestamp t) {
        for (const auto& g : seq.frames)
          if (g.stamp == t) return g.truth;
        ADD_FAILURE() << "no truth at " << t;
        return NavState();
      };
      const NavState t0 = truthAt(w.front().stamp), t1 = truthAt(w.back().stamp);
      const double d_true = (t1.T_world_body.translation() - t0.T_world_body.translation()).norm();
      const double d_est = (w.back().T_world_body.translation() - w.front().T_world_body.translation()).norm();
      r.scale_error = d_true > 1e-6 ? std::abs(d_est / d_true - 1.0) : 0.0;
      for (const NavState& s : w) r.gravity_error_deg = std::max(r.gravity_error_deg, gravityErrorDeg(s, truthAt(s.stamp)));
    }
    ++r.tracked;
    gt.push_back(f.truth.T_world_body);
    es.push_back(out.state.T_world_body);
  }
  if (gt.size() >= 3) {
    r.ate_rmse = test::alignedAteRmse(gt, es);
  }
  return r;
}

void print(const char* name, const estimation_test::Sequence& seq, const InitRun& r) {
  std::printf("%s: initialized (%s) at %.2f s after %d attempts, scale error %.2f%% (SfM scale %.3f), gravity error "
              "%.3f deg, tracked %d/%zu, ATE RMSE %.3f m over %.1f m\n",
              name, r.report.method.c_str(), r.init_time_s, r.report.attempts, 100.0 * r.scale_error, r.report.scale,
              r.gravity_error_deg, r.tracked, seq.frames.size(), r.ate_rmse, seq.path_length_m);
}

TEST(VisualInertialInitialization, StartsInMotionWithNoisyTracksAndImu) {
  estimation_test::SceneOptions so;
  so.duration_s = 6.0;
  so.max_features = 100;
  so.pixel_noise_px = 0.5;
  so.imu_noise = true;
  so.trajectory = estimation_test::dynamicDrive();
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  SlidingWindowEstimatorOptions opt;  // mode auto: the still start must refuse (parallax) first
  const InitRun r = runFromScratch(seq, opt, true);
  print("in motion", seq, r);
  ASSERT_GE(r.init_frame, 0) << r.last_message;
  EXPECT_EQ(r.report.method, "visual_inertial");
  EXPECT_LT(r.init_time_s, 3.0);
  EXPECT_LT(r.scale_error, 0.02);
  EXPECT_LT(r.gravity_error_deg, 1.0);
  EXPECT_EQ(r.tracked, static_cast<int>(seq.frames.size()) - r.init_frame);
  EXPECT_LT(r.ate_rmse, 0.02 * seq.path_length_m);
}

TEST(VisualInertialInitialization, StartsFromRestOnceTheDriveBegins) {
  estimation_test::SceneOptions so;
  so.duration_s = 7.0;
  so.still_s = 1.5;
  so.max_features = 100;
  so.pixel_noise_px = 0.5;
  so.imu_noise = true;
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  SlidingWindowEstimatorOptions opt;
  opt.initialization.mode = InitializationOptions::Mode::kVisualInertial;
  const InitRun r = runFromScratch(seq, opt, true);
  print("from rest (visual-inertial)", seq, r);
  ASSERT_GE(r.init_frame, 0) << r.last_message;
  EXPECT_EQ(r.report.method, "visual_inertial");
  EXPECT_GT(r.init_time_s, so.still_s);  // no parallax while still
  EXPECT_LT(r.init_time_s, so.still_s + 4.0);
  EXPECT_LT(r.scale_error, 0.02);
  EXPECT_LT(r.gravity_error_deg, 1.0);
  EXPECT_LT(r.ate_rmse, 0.03 * seq.path_length_m);
}

TEST(VisualInertialInitialization, StillStartThenDriveKeepsTracking) {
  estimation_test::SceneOptions so;
  so.duration_s = 6.0;
  so.still_s = 1.5;
  so.max_features = 100;
  so.pixel_noise_px = 0.5;
  so.imu_noise = true;
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  const InitRun r = runFromScratch(seq, SlidingWindowEstimatorOptions{}, true);
  print("from rest (auto)", seq, r);
  ASSERT_GE(r.init_frame, 0) << r.last_message;
  EXPECT_EQ(r.report.method, "stationary");
  EXPECT_LE(r.init_time_s, so.still_s);
  EXPECT_LT(r.gravity_error_deg, 0.5);
  EXPECT_EQ(r.tracked, static_cast<int>(seq.frames.size()) - r.init_frame);
  EXPECT_GT(seq.path_length_m, 10.0);
  EXPECT_LT(r.ate_rmse, 0.03 * seq.path_length_m);
}

TEST(VisualInertialInitialization, LongStillHoldIsNotAVisualOutage) {
  // Waiting longer than max_imu_only_s (a car at a red light) before the
  // drive: the still hold spans the whole wait and tracking continues into
  // the drive without a restart.
  estimation_test::SceneOptions so;
  so.duration_s = 8.0;
  so.still_s = 4.5;
  so.max_features = 100;
  so.pixel_noise_px = 0.5;
  so.imu_noise = true;
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  SlidingWindowEstimatorOptions opt;
  ASSERT_GT(so.still_s, opt.max_imu_only_s + 1.0);
  const InitRun r = runFromScratch(seq, opt, true);
  ASSERT_GE(r.init_frame, 0) << r.last_message;
  EXPECT_EQ(r.report.method, "stationary");
  EXPECT_EQ(r.tracked, static_cast<int>(seq.frames.size()) - r.init_frame) << r.last_message;
  EXPECT_GT(seq.path_length_m, 5.0);
  EXPECT_LT(r.ate_rmse, 0.05 * seq.path_length_m);
}

TEST(VisualInertialInitialization, RefusesWithTheReason) {
  // Stationary camera and IMU, only visual-inertial allowed: no parallax.
  estimation_test::SceneOptions so;
  so.duration_s = 2.0;
  so.stationary = true;
  so.max_features = 60;
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  SlidingWindowEstimatorOptions opt;
  opt.initialization.mode = InitializationOptions::Mode::kVisualInertial;
  SlidingWindowEstimator est(opt, noiseFor(seq, false), seq.T_body_cam);
  std::size_t k = 0;
  EstimatorOutput out;
  for (const auto& f : seq.frames) {
    while (k < seq.imu.size() && seq.imu[k].stamp <= f.stamp) ASSERT_TRUE(est.addImu(seq.imu[k++]).ok());
    out = est.addFrame(f.stamp, f.features);
    ASSERT_EQ(out.status, EstimatorStatus::kInitializing);
  }
  EXPECT_NE(out.message.find("parallax"), std::string::npos) << out.message;
  const InitializationReport& rep = est.lastInitializationReport();
  EXPECT_FALSE(rep.initialized);
  EXPECT_EQ(rep.attempts, static_cast<int>(seq.frames.size()));
  EXPECT_EQ(rep.last_refusal, out.message);
  EXPECT_LE(static_cast<int>(est.windowStates().size()), opt.window_size + 1);
  // External mode waits for setInitialState, and it still wins over the rest.
  ASSERT_TRUE(est.setInitialState(seq.frames.back().truth).ok());
  out = est.addFrame(seq.frames.back().stamp + 100'000'000, {});
  EXPECT_EQ(out.status, EstimatorStatus::kTracking) << out.message;
  EXPECT_EQ(est.lastInitializationReport().method, "external");
}

TEST(VisualInertialInitialization, RefusedAttemptsWaitTheRetryInterval) {
  // A stationary camera, visual-inertial only: every attempt is refused (no
  // parallax). Once the buffer spans min_span_s, each attempt runs an SfM;
  // after a refusal the next waits vi_retry_interval_s, and the frames in
  // between still report the reason.
  estimation_test::SceneOptions so;
  so.duration_s = 5.0;
  so.camera_rate_hz = 20.0;
  so.stationary = true;
  so.max_features = 60;
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  auto run = [&](double interval_s, int* spanned_frames, int* waiting_frames) {
    SlidingWindowEstimatorOptions opt;
    opt.initialization.mode = InitializationOptions::Mode::kVisualInertial;
    opt.initialization.vi_retry_interval_s = interval_s;
    SlidingWindowEstimator est(opt, noiseFor(seq, false), seq.T_body_cam);
    std::size_t k = 0;
    *spanned_frames = 0;
    *waiting_frames = 0;
    for (const auto& f : seq.frames) {
      while (k < seq.imu.size() && seq.imu[k].stamp <= f.stamp) EXPECT_TRUE(est.addImu(seq.imu[k++]).ok());
      const EstimatorOutput out = est.addFrame(f.stamp, f.features);
      EXPECT_EQ(out.status, EstimatorStatus::kInitializing);
      if (out.message.find("min_span_s") != std::string::npos || out.message.find("buffered") != std::string::npos)
        continue;
      ++*spanned_frames;
      EXPECT_NE(out.message.find("parallax"), std::string::npos) << out.message;
      *waiting_frames += out.message.find("vi_retry_interval_s") != std::string::npos;
    }
    return est.lastInitializationReport();
  };
  int spanned0 = 0, spanned = 0, waiting0 = 0, waiting = 0;
  const InitializationReport every = run(0.0, &spanned0, &waiting0);
  const InitializationReport throttled = run(0.25, &spanned, &waiting);
  ASSERT_GT(spanned0, 50);  // 3 s of frames at 20 Hz after the span is reached
  EXPECT_EQ(every.vi_alignments, spanned0);
  EXPECT_EQ(spanned, spanned0);
  // One attempt every 5 frames (0.25 s at 20 Hz).
  EXPECT_GE(throttled.vi_alignments, spanned / 5 - 1);
  EXPECT_LE(throttled.vi_alignments, spanned / 5 + 2);
  EXPECT_EQ(throttled.attempts, every.attempts);
  EXPECT_EQ(waiting0, 0);
  EXPECT_EQ(waiting, spanned - throttled.vi_alignments);
}

TEST(VisualInertialInitialization, ConstantSpeedTurnInitializesOnceTheBufferIsFull) {
  // The simulator's drive moving from t = 0: near-constant speed on an
  // ellipse, the scale only weakly observable. While the buffer grows to
  // max_span_s the strict gate refuses; once it is full the relaxed one
  // (full_span_max_relative_scale_std) accepts, with an honest std.
  estimation_test::SceneOptions so;
  so.duration_s = 8.5;
  so.max_features = 100;
  so.pixel_noise_px = 0.5;
  so.imu_noise = true;
  so.trajectory = sim::TrajectoryOptions{};
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  for (const double relaxed : {0.1, 0.3}) {
    SlidingWindowEstimatorOptions opt;
    opt.initialization.full_span_max_relative_scale_std = relaxed;
    const InitRun r = runFromScratch(seq, opt, true);
    std::printf("full_span_max_relative_scale_std %.1f: ", relaxed);
    print("constant-speed turn", seq, r);
    if (relaxed <= opt.initialization.visual_inertial.alignment.max_relative_scale_std) {
      EXPECT_LT(r.init_frame, 0) << "the strict gate accepted";
      EXPECT_NE(r.last_message.find("max_relative_scale_std"), std::string::npos) << r.last_message;
      continue;
    }
    ASSERT_GE(r.init_frame, 0) << r.last_message;
    EXPECT_EQ(r.report.method, "visual_inertial");
    EXPECT_GE(r.init_time_s, opt.initialization.max_span_s - 0.2) << "accepted before the buffer was full";
    EXPECT_GT(r.report.relative_scale_std, opt.initialization.visual_inertial.alignment.max_relative_scale_std);
    EXPECT_LE(r.report.relative_scale_std, relaxed);
    EXPECT_LT(r.scale_error, 2.0 * r.report.relative_scale_std) << "the std is not honest";
    EXPECT_EQ(r.tracked, static_cast<int>(seq.frames.size()) - r.init_frame);
    EXPECT_LT(r.ate_rmse, 0.02 * seq.path_length_m);
  }
}

TEST(VisualInertialInitialization, ReentrantAfterReset) {
  estimation_test::SceneOptions so;
  so.duration_s = 3.5;
  so.max_features = 80;
  so.trajectory = estimation_test::dynamicDrive();
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  SlidingWindowEstimatorOptions opt;
  opt.initialization.mode = InitializationOptions::Mode::kVisualInertial;
  SlidingWindowEstimator est(opt, noiseFor(seq, false), seq.T_body_cam);
  for (int pass = 0; pass < 2; ++pass) {
    std::size_t k = 0;
    int tracked = 0;
    for (const auto& f : seq.frames) {
      while (k < seq.imu.size() && seq.imu[k].stamp <= f.stamp) ASSERT_TRUE(est.addImu(seq.imu[k++]).ok());
      tracked += est.addFrame(f.stamp, f.features).status == EstimatorStatus::kTracking;
    }
    EXPECT_GT(tracked, 10) << "pass " << pass;
    EXPECT_EQ(est.lastInitializationReport().method, "visual_inertial");
    est.reset();
    EXPECT_FALSE(est.lastInitializationReport().initialized);
  }
}

class EurocSliceStillStart : public ::testing::TestWithParam<const char*> {};

TEST_P(EurocSliceStillStart, StaysPut) {
  const std::filesystem::path root = test::sharedDataDir("euroc-v1_01-micro");
  if (root.empty() || !std::filesystem::exists(root / "mav0")) {
    GTEST_SKIP() << "shared EuRoC slice not found (set STAGVIO_SHARED_DIR); a user's clone does not have it";
  }
  Config c = loadConfig(test::sourceDir() + "/config/" + GetParam());
  c.estimator_type = "sliding_window";
  const bool stereo = c.cam1.has_value();
  Pipeline p = Pipeline::fromConfig(c);
  EXPECT_EQ(dynamic_cast<const SlidingWindowEstimator&>(p.estimator()).isStereo(), stereo);
  std::vector<EstimatorOutput> outs;
  double stereo_share = 0.0;
  p.setOutputCallback([&](const PipelineOutput& o) {
    outs.push_back(o.estimate);
    int n = 0;
    for (const Feature& f : o.features) n += f.cam1.has_value();
    stereo_share += o.features.empty() ? 0.0 : static_cast<double>(n) / static_cast<double>(o.features.size());
  });
  std::unique_ptr<dataset::IDataset> ds = dataset::openDatasetFor(root.string(), c);
  const dataset::ReplayResult r = dataset::replay(*ds, p);
  EXPECT_EQ(r.imu_rejected, 0u);
  EXPECT_EQ(r.frames_missing, 0u);
  ASSERT_EQ(outs.size(), ds->imageCount());
  int first = -1;
  double drift = 0.0, speed = 0.0;
  for (std::size_t i = 0; i < outs.size(); ++i) {
    if (outs[i].status != EstimatorStatus::kTracking) {
      EXPECT_LT(first, 0) << "frame " << i << ": " << outs[i].message;
      continue;
    }
    if (first < 0) first = static_cast<int>(i);
    drift = std::max(drift, (outs[i].state.T_world_body.translation() -
                             outs[static_cast<std::size_t>(first)].state.T_world_body.translation()).norm());
    speed = std::max(speed, outs[i].state.v_world.norm());
  }
  stereo_share /= static_cast<double>(outs.size());
  std::printf("EuRoC V1_01 slice (%s): initialized at frame %d of %zu, max position drift %.4f m, max speed %.4f m/s, "
              "features with a cam1 observation %.1f %%\n",
              GetParam(), first, outs.size(), drift, speed, 100.0 * stereo_share);
  ASSERT_GE(first, 0);
  // Mono: 1 s of IMU at 200 Hz (the rotors spin up after 0.25 s); stereo:
  // stereo_alignment_samples (0.25 s) with the translation bounded in metres.
  EXPECT_LT(first, stereo ? 11 : 40);
  if (stereo) {
    EXPECT_GE(outs.size() - static_cast<std::size_t>(first), 90u);
  }
  EXPECT_LT(drift, stereo ? 0.005 : 0.05);
  EXPECT_LT(speed, 0.05);
  if (stereo) {
    EXPECT_EQ(ds->stereoCounts().frames, 95u);
    EXPECT_GT(stereo_share, 0.35);  // 43 % measured: features near the left edge leave cam1, weak corners fail the round trip
  } else {
    EXPECT_EQ(stereo_share, 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(MonoAndStereo, EurocSliceStillStart, ::testing::Values("euroc.yaml", "euroc_stereo.yaml"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                           return std::string(i.param) == "euroc.yaml" ? std::string("mono") : std::string("stereo");
                         });

}  // namespace
}  // namespace stagvio::estimation
