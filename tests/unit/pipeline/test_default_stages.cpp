#include <gtest/gtest.h>

#include "stagvio/segmentation/box_segmenter.hpp"
#include "stagvio/refinement/identity_mask_refiner.hpp"
#include "stagvio/frontend/klt_feature_tracker.hpp"
#include "stagvio/detection/null_detector.hpp"
#include "stagvio/tracking/passthrough_prompt_tracker.hpp"
#include "stagvio/estimation/strapdown_estimator.hpp"
#include "stagvio/frontend/vins_redistributor.hpp"
#include "support/test_util.hpp"

namespace stagvio {
namespace {

std::shared_ptr<const CameraModel> camera320() {
  CameraOptions o;
  o.image_width = 320;
  o.image_height = 240;
  o.fx = o.fy = 200.0;
  o.cx = 160.0;
  o.cy = 120.0;
  return makeCamera(o);
}

TEST(PassthroughPromptTracker, EveryDetectionAboveMinScoreBecomesAConfirmedPrompt) {
  tracking::PassthroughPromptTrackerOptions o;
  o.min_score = 0.5f;
  tracking::PassthroughPromptTracker t(o);
  const Detections dets = {{Box{50, 50, 20, 20}, 0.9f, 0}, {Box{100, 50, 20, 20}, 0.3f, 0},
                           {Box{-50, 50, 20, 20}, 0.9f, 0}};  // fully outside
  const Prompts p = t.update(0, {320, 240}, dets);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].status, TrackStatus::kConfirmed);
  EXPECT_DOUBLE_EQ(p[0].box.cx, 50.0);
  // No memory: a missed detection means no prompt (the ablation's weakness).
  EXPECT_TRUE(t.update(1, {320, 240}, {}).empty());
  o.min_score = 2.0f;
  EXPECT_THROW(tracking::PassthroughPromptTracker{o}, InvalidArgumentError);
}

TEST(BoxSegmenter, MaskIsTheBoxGrownByTheMargin) {
  segmentation::BoxSegmenterOptions o;
  o.margin_px = 2.0;
  segmentation::BoxSegmenter seg(o);
  ImageFrame f;
  f.image = cv::Mat::zeros(240, 320, CV_8UC1);
  Prompts p(1);
  p[0].track_id = 4;
  p[0].box = Box::fromCorners(10, 20, 30, 50);
  const auto masks = seg.segment(f, p);
  ASSERT_EQ(masks.size(), 1u);
  EXPECT_EQ(masks[0].track_id, 4);
  EXPECT_EQ(cv::countNonZero(masks[0].mask), 24 * 34);
  EXPECT_EQ(masks[0].mask.at<unsigned char>(18, 8), 255);
  EXPECT_EQ(masks[0].mask.at<unsigned char>(17, 8), 0);
  o.margin_px = -1.0;
  EXPECT_THROW(segmentation::BoxSegmenter{o}, InvalidArgumentError);
}

TEST(NullDetector, FindsNothing) {
  detection::NullDetector d;
  ImageFrame f;
  f.image = test::texturedImage({64, 64});
  EXPECT_TRUE(d.detect(f).empty());
}

TEST(KltFeatureTracker, FollowsAKnownShiftToSubpixelAccuracy) {
  frontend::KltFeatureTracker tracker({}, camera320());
  const cv::Mat img = test::texturedImage({320, 240}, 21);
  ImageFrame f0{1'000'000'000, 0, img};
  tracker.track(f0);
  frontend::VinsRedistributor red;
  tracker.add(red.propose(img, cv::Mat(), {}));
  const Features before = tracker.features();
  ASSERT_GT(before.size(), 50u);
  ImageFrame f1{1'050'000'000, 1, test::shifted(img, 3, -2)};
  const Features& after = tracker.track(f1);
  ASSERT_GT(after.size(), before.size() * 8 / 10);
  int checked = 0;
  for (const Feature& a : after) {
    for (const Feature& b : before) {
      if (a.id != b.id) continue;
      EXPECT_NEAR(a.pixel.x() - b.pixel.x(), 3.0, 0.1);
      EXPECT_NEAR(a.pixel.y() - b.pixel.y(), -2.0, 0.1);
      // Velocity on the normalized plane: 3 px / 200 px focal / 0.05 s.
      EXPECT_NEAR(a.velocity.x(), 3.0 / 200.0 / 0.05, 0.02);
      ++checked;
    }
  }
  EXPECT_EQ(checked, static_cast<int>(after.size()));
}

TEST(KltFeatureTracker, ForwardBackwardCheckDropsFeaturesOnAChangedRegion) {
  frontend::KltFeatureTracker tracker({}, camera320());
  const cv::Mat img = test::texturedImage({320, 240}, 22);
  tracker.track({0, 0, img});
  std::vector<cv::Point2f> pts;
  for (int y = 20; y < 220; y += 20)
    for (int x = 20; x < 300; x += 20) pts.emplace_back(static_cast<float>(x), static_cast<float>(y));
  tracker.add(pts);
  // Replace the left half with unrelated texture: those tracks must die.
  cv::Mat next = img.clone();
  test::texturedImage({320, 240}, 99)(cv::Rect(0, 0, 160, 240)).copyTo(next(cv::Rect(0, 0, 160, 240)));
  const Features& after = tracker.track({50'000'000, 1, next});
  int left = 0;
  for (const Feature& f : after) left += f.pixel.x() < 140.0 ? 1 : 0;
  EXPECT_LT(left, 10) << "of " << pts.size() / 2 << " features on the replaced half";
  EXPECT_GT(after.size(), pts.size() / 3);
}

TEST(KltFeatureTracker, RejectsWrongImagesAndBadOptions) {
  frontend::KltFeatureTracker tracker({}, camera320());
  EXPECT_THROW(tracker.track({0, 0, cv::Mat::zeros(100, 100, CV_8UC1)}), InvalidArgumentError);
  EXPECT_THROW(tracker.track({0, 0, cv::Mat::zeros(240, 320, CV_8UC3)}), InvalidArgumentError);
  EXPECT_THROW(tracker.add({cv::Point2f(10, 10)}), InvalidArgumentError);  // before any frame
  frontend::KltFeatureTrackerOptions o;
  o.window_size = 20;
  EXPECT_NE(o.validate().message().find("stagvio.feature_tracker.klt.window_size"), std::string::npos);
  EXPECT_THROW(frontend::KltFeatureTracker(o, camera320()), InvalidArgumentError);
  EXPECT_THROW(frontend::KltFeatureTracker({}, nullptr), InvalidArgumentError);
}

TEST(VinsRedistributor, KeepsMinDistanceAndTopsUpToMaxFeatures) {
  frontend::VinsRedistributorOptions o;
  o.max_features = 60;
  o.min_distance_px = 20.0;
  frontend::VinsRedistributor red(o);
  const cv::Mat img = test::texturedImage({320, 240}, 3);
  Features existing(10);
  for (int i = 0; i < 10; ++i) existing[i].pixel = Eigen::Vector2d(20.0 + 30.0 * i, 120.0);
  const auto p = red.propose(img, cv::Mat(), existing);
  EXPECT_EQ(p.size(), 50u);
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t j = i + 1; j < p.size(); ++j) EXPECT_GE(cv::norm(p[i] - p[j]), 20.0 - 1e-3);
    for (const Feature& e : existing) EXPECT_GT(std::hypot(p[i].x - e.pixel.x(), p[i].y - e.pixel.y()), 20.0);
  }
  Features full(60);
  EXPECT_TRUE(red.propose(img, cv::Mat(), full).empty());
  EXPECT_THROW(red.propose(cv::Mat(), cv::Mat(), {}), InvalidArgumentError);
  EXPECT_THROW(red.propose(img, cv::Mat::zeros(10, 10, CV_8UC1), {}), InvalidArgumentError);
}

// --- estimation::StrapdownEstimator --------------------------------------------------

std::vector<ImuSample> imuSeries(Timestamp t0, int n, Timestamp dt, const Eigen::Vector3d& acc,
                                 const Eigen::Vector3d& gyro) {
  std::vector<ImuSample> out;
  for (int i = 0; i < n; ++i) out.push_back({t0 + i * dt, acc, gyro});
  return out;
}

TEST(StrapdownEstimator, LevelsFromGravityAndStaysPutAtRest) {
  estimation::StrapdownEstimatorOptions o;
  o.alignment_samples = 50;
  estimation::StrapdownEstimator est(o);
  // Tilted IMU at rest: gravity along body (+x +z)/sqrt 2, small gyro bias.
  const Eigen::Vector3d acc = 9.81007 * Eigen::Vector3d(1, 0, 1).normalized();
  const Eigen::Vector3d bias(0.01, -0.02, 0.005);
  EXPECT_EQ(est.addFrame(0, {}).status, estimation::EstimatorStatus::kInitializing);
  for (const ImuSample& s : imuSeries(0, 400, 5'000'000, acc, bias)) ASSERT_TRUE(est.addImu(s).ok());
  const estimation::EstimatorOutput out = est.addFrame(400 * 5'000'000LL, {});
  ASSERT_EQ(out.status, estimation::EstimatorStatus::kTracking) << out.message;
  EXPECT_LT(out.state.T_world_body.translation().norm(), 1e-9);
  EXPECT_TRUE(out.state.bias_gyro.isApprox(bias, 1e-12));
  // The body's gravity reading maps to world +z.
  EXPECT_TRUE((out.state.T_world_body.rotation() * acc).normalized().isApprox(Eigen::Vector3d::UnitZ(), 1e-9));
}

TEST(StrapdownEstimator, IntegratesConstantAccelerationAndRotationExactly) {
  estimation::StrapdownEstimatorOptions o;
  o.alignment_samples = 10;
  estimation::StrapdownEstimator est(o);
  const Timestamp dt = 5'000'000;  // 200 Hz
  for (const ImuSample& s : imuSeries(0, 10, dt, {0, 0, 9.81007}, Eigen::Vector3d::Zero()))
    ASSERT_TRUE(est.addImu(s).ok());
  // 1 s of 1 m/s^2 forward (body x = world x after levelling), no rotation.
  for (const ImuSample& s : imuSeries(10 * dt, 200, dt, {1.0, 0, 9.81007}, Eigen::Vector3d::Zero()))
    ASSERT_TRUE(est.addImu(s).ok());
  const Timestamp t_end = 209 * dt;
  estimation::EstimatorOutput out = est.addFrame(t_end, {});
  ASSERT_EQ(out.status, estimation::EstimatorStatus::kTracking);
  // Motion starts between the last rest sample and the first moving one
  // (mid-point rule): ramp over one step, then exact.
  const double T = toSeconds(t_end - 9 * dt) - 0.5 * toSeconds(dt);
  EXPECT_NEAR(out.state.v_world.x(), T, 1e-9);
  EXPECT_NEAR(out.state.T_world_body.translation().x(), 0.5 * T * T, 1e-4);
  EXPECT_NEAR(out.state.T_world_body.translation().z(), 0.0, 1e-9);

  // A constant yaw rate for 1 s turns the body by exactly that angle.
  estimation::StrapdownEstimator rot(o);
  for (const ImuSample& s : imuSeries(0, 10, dt, {0, 0, 9.81007}, Eigen::Vector3d::Zero())) (void)rot.addImu(s);
  for (const ImuSample& s : imuSeries(10 * dt, 200, dt, {0, 0, 9.81007}, {0, 0, 0.5})) (void)rot.addImu(s);
  out = rot.addFrame(209 * dt, {});
  const double yaw = so3::log(out.state.T_world_body.rotation()).z();
  EXPECT_NEAR(yaw, 0.5 * (toSeconds(200 * dt) - 0.5 * toSeconds(dt)), 1e-9);
}

TEST(StrapdownEstimator, RefusesToLevelWhileMovingAndSaysWhy) {
  estimation::StrapdownEstimatorOptions o;
  o.alignment_samples = 20;
  estimation::StrapdownEstimator est(o);
  for (int i = 0; i < 60; ++i) {
    ImuSample s;
    s.stamp = i * 5'000'000LL;
    s.accel = Eigen::Vector3d(0, 0, 9.81 + ((i % 2) ? 3.0 : -3.0));  // shaking
    ASSERT_TRUE(est.addImu(s).ok());
  }
  const estimation::EstimatorOutput out = est.addFrame(300'000'000, {});
  EXPECT_EQ(out.status, estimation::EstimatorStatus::kInitializing);
  EXPECT_NE(out.message.find("moving"), std::string::npos) << out.message;
  // An accelerometer reading zeros is no moving platform: the message says what is wrong.
  estimation::StrapdownEstimator dead(o);
  for (const ImuSample& s : imuSeries(0, 60, 5'000'000, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()))
    ASSERT_TRUE(dead.addImu(s).ok());
  const estimation::EstimatorOutput zero = dead.addFrame(300'000'000, {});
  EXPECT_EQ(zero.status, estimation::EstimatorStatus::kInitializing);
  EXPECT_NE(zero.message.find("gravity is missing"), std::string::npos) << zero.message;
}

}  // namespace
}  // namespace stagvio
