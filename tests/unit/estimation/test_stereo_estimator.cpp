// The sliding-window estimator on a stereo rig: the stereo scale of the
// initialization, the alignment with a known scale, and whole runs from a
// moving start on synthetic stereo tracks.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "estimation/visual_inertial_alignment.hpp"
#include "estimation/visual_inertial_initializer.hpp"
#include "estimation/visual_sfm.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "support/aligned_ate.hpp"
#include "support/backend_noise.hpp"
#include "support/backend_test_scene.hpp"

namespace stagvio::estimation {
namespace {

using estimation_test::noiseFor;
using Eigen::Vector3d;

struct StereoRun {
  double init_time_s = -1.0;  ///< since the first frame; < 0: never
  int tracked = 0;
  int frames = 0;
  double ate_rmse = 0.0;      ///< SE(3)-aligned over the tracked frames
  double ate_unaligned = 0.0; ///< rmse after aligning the first tracked pose only (no scale, no fit)
  double path_m = 0.0;
  InitializationReport report;
  std::string last_message;
};

StereoRun runFromScratch(const estimation_test::Sequence& seq, SlidingWindowEstimatorOptions opt, bool stereo) {
  opt.solver.max_solver_time_s = 10.0;
  std::unique_ptr<SlidingWindowEstimator> est =
      stereo ? std::make_unique<SlidingWindowEstimator>(opt, noiseFor(seq, true), seq.T_body_cam, seq.T_body_cam1)
             : std::make_unique<SlidingWindowEstimator>(opt, noiseFor(seq, true), seq.T_body_cam);
  EXPECT_EQ(est->isStereo(), stereo);
  StereoRun r;
  std::size_t k = 0;
  std::vector<Pose3> gt, es;
  for (const auto& f : seq.frames) {
    while (k < seq.imu.size() && seq.imu[k].stamp <= f.stamp) EXPECT_TRUE(est->addImu(seq.imu[k++]).ok());
    const EstimatorOutput out = est->addFrame(f.stamp, f.features);
    ++r.frames;
    r.last_message = out.message;
    if (out.status != EstimatorStatus::kTracking) continue;
    if (r.init_time_s < 0.0) {
      r.init_time_s = toSeconds(f.stamp - seq.frames.front().stamp);
      r.report = est->lastInitializationReport();
    }
    ++r.tracked;
    gt.push_back(f.truth.T_world_body);
    es.push_back(out.state.T_world_body);
  }
  if (gt.size() >= 3) r.ate_rmse = test::alignedAteRmse(gt, es);
  for (std::size_t i = 1; i < gt.size(); ++i) r.path_m += (gt[i].translation() - gt[i - 1].translation()).norm();
  return r;
}

void print(const char* name, const StereoRun& r) {
  std::printf("%s: initialized (%s) at %.2f s, scale %.3f (std %.3f), tracked %d/%d, SE3 ATE %.3f m over %.1f m "
              "(%.2f %%)\n",
              name, r.report.method.c_str(), r.init_time_s, r.report.scale, r.report.relative_scale_std, r.tracked,
              r.frames, r.ate_rmse, r.path_m, r.path_m > 0 ? 100.0 * r.ate_rmse / r.path_m : 0.0);
}

estimation_test::SceneOptions stereoDrive(double duration_s, unsigned seed) {
  estimation_test::SceneOptions so;
  so.duration_s = duration_s;
  so.max_features = 120;
  so.pixel_noise_px = 0.5;
  so.imu_noise = true;
  so.stereo_baseline_m = 0.11;
  so.seed = seed;
  return so;  // the simulator's default drive: smooth speed, the hard case for a monocular scale
}

TEST(StereoEstimator, RejectsABaselineBelowAMillimetre) {
  const estimation_test::Sequence seq = estimation_test::makeSequence(stereoDrive(0.2, 1));
  EXPECT_THROW(SlidingWindowEstimator({}, noiseFor(seq, true), seq.T_body_cam, seq.T_body_cam), InvalidArgumentError);
  const Pose3 bad(seq.T_body_cam1.rotation(), Vector3d(std::nan(""), 0, 0));
  EXPECT_THROW(SlidingWindowEstimator({}, noiseFor(seq, true), seq.T_body_cam, bad), InvalidArgumentError);
}

TEST(StereoEstimator, StereoScaleOfTheSfmIsTheTrueOne) {
  const estimation_test::Sequence seq = estimation_test::makeSequence(stereoDrive(1.0, 3));
  std::vector<SfmFrame> sfm_frames;
  std::vector<InitializerFrame> frames;
  for (const auto& f : seq.frames) {
    SfmFrame s;
    InitializerFrame i;
    s.stamp = i.stamp = f.stamp;
    for (const Feature& ft : f.features) {
      s.observations[ft.id] = i.observations[ft.id] = ft.normalized;
      if (ft.cam1) i.observations_cam1[ft.id] = ft.cam1->normalized;
    }
    sfm_frames.push_back(s);
    frames.push_back(i);
  }
  SfmResult sfm;
  ASSERT_TRUE(runVisualSfm(sfm_frames, {}, &sfm).ok());
  const auto cam = [&](std::size_t k) { return seq.frames[k].truth.T_world_body * seq.T_body_cam; };
  const std::size_t ref = static_cast<std::size_t>(sfm.reference_frame);
  const double true_scale = (cam(ref).inverse() * cam(frames.size() - 1)).translation().norm() /
                            sfm.T_ref_cam.back().translation().norm();
  const Pose3 T_cam1_cam0 = seq.T_body_cam1.inverse() * seq.T_body_cam;
  KnownScale s;
  ASSERT_TRUE(stereoScale(frames, sfm, T_cam1_cam0, {}, &s).ok());
  std::printf("stereo scale %.4f (std %.4f), true %.4f\n", s.scale, s.sigma, true_scale);
  EXPECT_NEAR(s.scale / true_scale, 1.0, 0.02);
  EXPECT_LT(s.sigma, 0.02 * s.scale);
  EXPECT_GE(s.sigma, 0.005 * s.scale);  // the documented floor
  // A wrong baseline (twice the true one) scales the answer with it.
  const Pose3 wide(T_cam1_cam0.rotation(), 2.0 * T_cam1_cam0.translation());
  KnownScale s2;
  ASSERT_TRUE(stereoScale(frames, sfm, wide, {}, &s2).ok());
  EXPECT_NEAR(s2.scale / s.scale, 2.0, 0.05);
  // Without stereo observations: refused with the reason.
  for (InitializerFrame& f : frames) f.observations_cam1.clear();
  const Status st = stereoScale(frames, sfm, T_cam1_cam0, {}, &s);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("stereo_scale_min_points"), std::string::npos) << st.message();
}

TEST(StereoEstimator, InitializesWithinOneSecondFromAMovingStartAndHoldsTheScale) {
  // A moving start on the smooth drive: the monocular estimator has no
  // observable scale for seconds; the stereo rig gives it in the first frames.
  double worst_init = 0.0, worst_ate_share = 0.0;
  for (unsigned seed : {11u, 12u, 13u}) {
    const estimation_test::Sequence seq = estimation_test::makeSequence(stereoDrive(12.0, seed));
    const StereoRun st = runFromScratch(seq, {}, true);
    const StereoRun mono = runFromScratch(seq, {}, false);
    print(("stereo seed " + std::to_string(seed)).c_str(), st);
    print(("mono   seed " + std::to_string(seed)).c_str(), mono);
    ASSERT_GE(st.init_time_s, 0.0) << st.last_message;
    EXPECT_EQ(st.report.method, "visual_inertial");
    EXPECT_LE(st.init_time_s, 1.0);
    EXPECT_EQ(st.tracked, st.frames - static_cast<int>(std::lround(st.init_time_s * 10.0)));
    EXPECT_LT(st.ate_rmse, 0.005 * st.path_m);
    // Mono needs longer (min_span_s alone is 2 s) on the same input.
    EXPECT_TRUE(mono.init_time_s < 0.0 || mono.init_time_s > st.init_time_s) << mono.init_time_s;
    worst_init = std::max(worst_init, st.init_time_s);
    worst_ate_share = std::max(worst_ate_share, st.ate_rmse / st.path_m);
  }
  std::printf("stereo: worst initialization %.2f s, worst SE3 ATE %.3f %% of the path\n", worst_init,
              100.0 * worst_ate_share);
}

TEST(StereoEstimator, FeaturesWithoutCam1ObservationsStillTrack) {
  // Half the features matched in cam1, the others mono only: both kinds are used.
  estimation_test::SceneOptions so = stereoDrive(8.0, 5);
  estimation_test::Sequence seq = estimation_test::makeSequence(so);
  for (auto& f : seq.frames)
    for (Feature& ft : f.features)
      if (ft.id % 2 == 0) ft.cam1.reset();
  const StereoRun r = runFromScratch(seq, {}, true);
  print("half stereo", r);
  ASSERT_GE(r.init_time_s, 0.0) << r.last_message;
  EXPECT_LE(r.init_time_s, 1.5);
  EXPECT_LT(r.ate_rmse, 0.01 * r.path_m);
}

TEST(StereoEstimator, WithoutAnyCam1ObservationInitializesAsMono) {
  // The right camera dark while moving: the stereo estimator starts as the
  // monocular one does (min_span_s, the IMU's scale), not never.
  estimation_test::SceneOptions so = stereoDrive(10.0, 6);
  so.trajectory = estimation_test::dynamicDrive();
  estimation_test::Sequence seq = estimation_test::makeSequence(so);
  for (auto& f : seq.frames)
    for (Feature& ft : f.features) ft.cam1.reset();
  const StereoRun st = runFromScratch(seq, {}, true);
  const StereoRun mono = runFromScratch(seq, {}, false);
  print("stereo rig, no cam1", st);
  print("mono", mono);
  ASSERT_GE(mono.init_time_s, 0.0) << mono.last_message;
  EXPECT_EQ(st.report.method, "visual_inertial");
  EXPECT_DOUBLE_EQ(st.init_time_s, mono.init_time_s);
  EXPECT_EQ(st.tracked, mono.tracked);
  EXPECT_NEAR(st.ate_rmse, mono.ate_rmse, 1e-6);
}

estimation_test::SceneOptions nearWall(unsigned seed) {
  estimation_test::SceneOptions so = stereoDrive(3.0, seed);
  so.stationary = true;
  so.wall_near_m = 2.0;  // indoors, as the EuRoC rooms
  so.wall_far_m = 5.0;
  return so;
}

TEST(StereoEstimator, StillStartInAQuarterSecondWhenNearFeaturesBoundTheTranslation) {
  for (unsigned seed : {21u, 22u}) {
    const estimation_test::Sequence seq = estimation_test::makeSequence(nearWall(seed));
    const StereoRun st = runFromScratch(seq, {}, true);
    const StereoRun mono = runFromScratch(seq, {}, false);
    print("stereo at rest", st);
    print("mono at rest", mono);
    EXPECT_EQ(st.report.method, "stationary");
    // 50 IMU samples at 200 Hz, the first frame covering them at 10 Hz.
    EXPECT_NEAR(st.init_time_s, 0.3, 1e-9);
    EXPECT_EQ(mono.report.method, "stationary");
    EXPECT_GE(mono.init_time_s, 1.0);  // alignment_samples: 1 s
  }
}

TEST(StereoEstimator, StillStartRefusesACreepTheIMUCannotSee) {
  // Constant velocity reads as rest on the IMU; at 3 cm/s across the view the
  // parallax over 0.3 s stays below max_stationary_parallax_px, and only the
  // stereo depths show that the camera moved 9 mm.
  estimation_test::SceneOptions so = nearWall(23);
  const estimation_test::Sequence still = estimation_test::makeSequence(so);
  const Pose3 T_world_cam = still.frames.front().truth.T_world_body * still.T_body_cam;
  so.creep_velocity = 0.03 * (T_world_cam.rotation() * Vector3d::UnitX());
  const estimation_test::Sequence creep = estimation_test::makeSequence(so);
  const StereoRun st = runFromScratch(creep, {}, true);
  print("stereo creeping", st);
  EXPECT_NE(st.report.method, "stationary") << "started still at " << st.init_time_s << " s";
  // Without the metric bound the same short interval starts still, wrongly.
  SlidingWindowEstimatorOptions loose;
  loose.initialization.max_still_translation_m = 1.0;
  const StereoRun blind = runFromScratch(creep, loose, true);
  print("stereo creeping, no translation bound", blind);
  EXPECT_EQ(blind.report.method, "stationary");
  EXPECT_NEAR(blind.init_time_s, 0.3, 1e-9);
}

TEST(StereoEstimator, StillStartWithoutNearFeaturesWaitsForTheFullInterval) {
  // A wall 6-16 m away: under 40 baselines none of it, so the stereo rig's
  // still start needs alignment_samples as on mono.
  estimation_test::SceneOptions so = stereoDrive(3.0, 24);
  so.stationary = true;
  const StereoRun st = runFromScratch(estimation_test::makeSequence(so), {}, true);
  print("stereo at rest, far wall", st);
  EXPECT_EQ(st.report.method, "stationary");
  EXPECT_GE(st.init_time_s, 1.0);
}

TEST(StereoEstimator, StereoAlignmentSamplesAboveAlignmentSamplesNamesTheKey) {
  SlidingWindowEstimatorOptions o;
  o.initialization.stereo_alignment_samples = o.initialization.alignment_samples + 1;
  const Status st = o.validate();
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("stereo_alignment_samples"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace stagvio::estimation
