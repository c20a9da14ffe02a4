// Camera-motion compensation (tracking/camera_motion.hpp),
// its use in the prompt tracker and the Pipeline's gyro hint, and the
// extended prompt-quality metrics.
#include <gtest/gtest.h>

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <sstream>

#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/pipeline.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "stagvio/tracking/adaptive_kalman_prompt_tracker.hpp"
#include "stagvio/tracking/box_kalman_filter.hpp"
#include "stagvio/tracking/camera_motion.hpp"
#include "stagvio/tracking/passthrough_prompt_tracker.hpp"
#include "stagvio/tracking/prompt_quality.hpp"
#include "stagvio/tracking/prompt_stability.hpp"
#include "support/test_util.hpp"

namespace stagvio::tracking {
namespace {

constexpr double kF = 376.0, kCx = 375.5, kCy = 239.5;  // camera pixels; box coords add 0.5
const cv::Size kSize(752, 480);

Eigen::Matrix3d yaw(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }

// Box coordinates of the pinhole projection of a camera-frame point.
Eigen::Vector2d projectBox(const Eigen::Vector3d& p) {
  return {kF * p.x() / p.z() + kCx + 0.5, kF * p.y() / p.z() + kCy + 0.5};
}

TEST(CameraMotion, RotationHomographyMovesFarPointsLikeTheRotation) {
  EXPECT_TRUE(rotationHomography(kF, kF, kCx, kCy, Eigen::Matrix3d::Identity()).isApprox(Eigen::Matrix3d::Identity()));
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(-0.02, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  const Eigen::Matrix3d H = rotationHomography(kF, kF, kCx, kCy, R);
  for (const Eigen::Vector3d& p_prev : {Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(3, -2, 8), Eigen::Vector3d(-4, 1, 5)}) {
    // The same point seen from the current camera: p_cur = R^T p_prev.
    const Eigen::Vector2d expected = projectBox(R.transpose() * p_prev);
    Eigen::Vector2d got;
    ASSERT_TRUE(warpPoint(H, projectBox(p_prev), &got));
    EXPECT_NEAR((got - expected).norm(), 0.0, 1e-9);
  }
  // A yaw to the right (about the camera's y axis, down) moves the scene left.
  Eigen::Vector2d c;
  ASSERT_TRUE(warpPoint(rotationHomography(kF, kF, kCx, kCy, yaw(0.02)), {376, 240}, &c));
  EXPECT_NEAR(c.x(), 376 - kF * std::tan(0.02), 1e-9);
  EXPECT_THROW(rotationHomography(kF, kF, kCx, kCy, 2.0 * Eigen::Matrix3d::Identity()), InvalidArgumentError);
  EXPECT_THROW(rotationHomography(0.0, kF, kCx, kCy, Eigen::Matrix3d::Identity()), InvalidArgumentError);
}

TEST(CameraMotion, WarpBoxAndTheFilterFollowTheHomography) {
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = 12.0;
  T(1, 2) = -5.0;
  const Box b = warpBox(T, Box{100, 200, 40, 80});
  EXPECT_DOUBLE_EQ(b.cx, 112.0);
  EXPECT_DOUBLE_EQ(b.cy, 195.0);
  EXPECT_DOUBLE_EQ(b.w, 40.0);
  EXPECT_DOUBLE_EQ(b.h, 80.0);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  S(0, 0) = S(1, 1) = 1.5;  // zoom about the origin
  const Box z = warpBox(S, Box{100, 200, 40, 80});
  EXPECT_NEAR(z.cx, 150.0, 1e-12);
  EXPECT_NEAR(z.w, 60.0, 1e-12);
  EXPECT_NEAR(z.h, 120.0, 1e-12);
  // A small roll turns the box without inflating it.
  Eigen::Matrix3d Rz = Eigen::Matrix3d::Identity();
  Rz.topLeftCorner<2, 2>() = Eigen::Rotation2Dd(0.05).toRotationMatrix();
  EXPECT_NEAR(warpBox(Rz, Box{100, 200, 40, 80}).w, 40.0, 1e-9);

  // The filter: centre through H, velocity through the Jacobian, P = A P A^T.
  BoxKalmanFilter kf(Box{100, 200, 40, 80}, Eigen::Vector4d(4, 9, 1, 2), Eigen::Vector4d(25, 16, 1, 1));
  BoxKalmanFilter::State x = kf.state();
  x.tail<4>() << 10, -4, 1, 2;
  kf.setState(x, kf.covariance());
  ASSERT_TRUE(kf.warp(S));
  EXPECT_NEAR(kf.state()(0), 150.0, 1e-12);
  EXPECT_NEAR(kf.state()(2), 60.0, 1e-12);
  EXPECT_NEAR(kf.state()(4), 15.0, 1e-12);
  EXPECT_NEAR(kf.state()(7), 3.0, 1e-12);
  EXPECT_NEAR(kf.covariance()(0, 0), 9.0, 1e-12);
  EXPECT_NEAR(kf.covariance()(5, 5), 36.0, 1e-12);
  ASSERT_TRUE(kf.warp(T));
  EXPECT_NEAR(kf.state()(0), 162.0, 1e-12);
  EXPECT_NEAR(kf.state()(4), 15.0, 1e-12);  // a translation leaves rates alone
  Eigen::Matrix3d behind = Eigen::Matrix3d::Identity();
  behind(2, 2) = -1.0;
  const BoxKalmanFilter before = kf;
  EXPECT_FALSE(kf.warp(behind));
  EXPECT_EQ(kf.state(), before.state());
}

TEST(CameraMotion, TrackersRejectBadHintsAndIgnoreThemWhenOff) {
  AdaptiveKalmanPromptTracker tracker;
  PassthroughPromptTracker pass;
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(0, 1) = std::nan("");
  EXPECT_THROW(tracker.setCameraMotion(nan), InvalidArgumentError);
  EXPECT_THROW(pass.setCameraMotion(Eigen::Matrix3d::Zero()), InvalidArgumentError);
  EXPECT_NO_THROW(pass.setCameraMotion(Eigen::Matrix3d::Identity()));

  // A hint shifts the coasting prediction by exactly the homography; the
  // option off (or no hint) leaves it where constant velocity puts it.
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = 30.0;
  for (const bool on : {true, false}) {
    AdaptiveKalmanPromptTrackerOptions o;
    o.camera_motion_compensation = on;
    AdaptiveKalmanPromptTracker t(o);
    Timestamp s = 0;
    for (int i = 0; i < 5; ++i) t.update(s += 50'000'000, kSize, {{Box{300, 200, 60, 150}, 0.9f, 0}});
    t.setCameraMotion(T);
    const Prompts p = t.update(s += 50'000'000, kSize, {});
    ASSERT_EQ(p.size(), 1u);
    EXPECT_NEAR(p[0].box.cx, on ? 330.0 : 300.0, 0.5) << on;
    // The hint was for one frame only.
    EXPECT_NEAR(t.update(s += 50'000'000, kSize, {}).at(0).box.cx, on ? 330.0 : 300.0, 0.5) << on;
  }
}

// World-static and slowly walking objects seen by a camera that pans with a
// varying rate (yaw 0.25 sin(2 pi 0.4 t) rad: up to 1.8 deg, 12 px a frame
// at 20 Hz), detections with the calibrated detector's noise (2.5 % of h
// centre, 6.5 % log-size, 5 % misses).
struct PanStream {
  std::vector<Timestamp> stamps;
  std::vector<std::vector<GroundTruthBox>> truth;
  std::vector<Detections> detections;
  std::vector<Eigen::Matrix3d> R_prev_cur;  ///< the gyro's rotation into each frame (identity for the first)
};

PanStream panStream(std::uint64_t seed, double amplitude = 0.25) {
  PanStream s;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  struct Obj {
    double cx, cy, w, h, vx;  // in the reference (t = 0) image, px, px/s
  };
  const Obj objs[] = {{200, 300, 50, 140, 30}, {420, 320, 160, 95, 0}, {560, 260, 30, 80, -20}, {330, 220, 120, 80, 10}};
  double prev_yaw = 0.0;
  for (int i = 0; i < 160; ++i) {
    const double t = i / 20.0;
    const double psi = amplitude * std::sin(2.0 * M_PI * 0.4 * t);
    s.stamps.push_back(1'000'000'000LL + fromSeconds(t));
    s.R_prev_cur.push_back(yaw(psi - prev_yaw));
    prev_yaw = psi;
    // Reference image -> current image: H = K Ry(psi)^T K^-1.
    const Eigen::Matrix3d H = rotationHomography(kF, kF, kCx, kCy, yaw(psi));
    std::vector<GroundTruthBox> truth;
    Detections dets;
    for (int k = 0; k < 4; ++k) {
      const Obj& o = objs[k];
      const Box b = clipToImage(warpBox(H, Box{o.cx + o.vx * t, o.cy, o.w, o.h}), kSize.width, kSize.height);
      if (b.area() < 400.0) continue;
      truth.push_back({k + 1, b, true});
      if (u01(rng) < 0.05) continue;
      const double j = 0.025 * b.h;
      dets.push_back({Box{b.cx + j * n01(rng), b.cy + j * n01(rng), b.w * std::exp(0.065 * n01(rng)),
                          b.h * std::exp(0.065 * n01(rng))},
                      0.8f, 0});
    }
    s.truth.push_back(truth);
    s.detections.push_back(dets);
  }
  return s;
}

PromptQualityComparisonResult runPan(const PanStream& s, bool hint, const AdaptiveKalmanPromptTrackerOptions& o = {}) {
  AdaptiveKalmanPromptTracker tracker(o);
  PromptQualityComparison cmp;
  for (std::size_t i = 0; i < s.stamps.size(); ++i) {
    if (hint && i > 0) tracker.setCameraMotion(rotationHomography(kF, kF, kCx, kCy, s.R_prev_cur[i]));
    const Prompts p = tracker.update(s.stamps[i], kSize, s.detections[i]);
    throwIfError(cmp.addFrame(s.truth[i], s.detections[i], p));
  }
  return cmp.result();
}

TEST(CameraMotion, CompensationBeatsRawDetectionsWhileTheCameraPans) {
  double iou[3] = {}, jit[3] = {}, bridged[2] = {};
  const int seeds = 6;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    const PanStream s = panStream(seed);
    const PromptQualityComparisonResult off = runPan(s, false), on = runPan(s, true);
    iou[0] += on.raw.mean_iou / seeds;
    jit[0] += on.raw.jitter_rms_px / seeds;
    iou[1] += off.prompts.mean_iou / seeds;
    jit[1] += off.prompts.jitter_rms_px / seeds;
    iou[2] += on.prompts.mean_iou / seeds;
    jit[2] += on.prompts.jitter_rms_px / seeds;
    bridged[0] += off.bridging_rate / seeds;
    bridged[1] += on.bridging_rate / seeds;
  }
  std::printf("[ measured ] pan raw          IoU %.4f jitter %.2f px\n", iou[0], jit[0]);
  std::printf("[ measured ] pan uncompensated IoU %.4f jitter %.2f px bridged %.3f\n", iou[1], jit[1], bridged[0]);
  std::printf("[ measured ] pan gyro-compensated IoU %.4f jitter %.2f px bridged %.3f\n", iou[2], jit[2], bridged[1]);
  EXPECT_GT(iou[2], iou[1] + 0.02);
  EXPECT_GT(iou[2], iou[0] + 0.02);
  EXPECT_LT(jit[2], 0.5 * jit[0]);
  EXPECT_LT(jit[2], jit[1]);
  EXPECT_GT(bridged[1], 0.9);
}

TEST(CameraMotion, ImageMotionIsRecoveredDespiteOutliers) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(0.0f, 752.0f), uy(0.0f, 480.0f), noise(-0.3f, 0.3f);
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  A.topLeftCorner<2, 2>() << 1.01, -0.02, 0.015, 0.99;
  A(0, 2) = -7.5;
  A(1, 2) = 3.0;
  std::vector<cv::Point2f> prev, cur;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d p(ux(rng), uy(rng));
    Eigen::Vector2d q = (A * p.homogeneous()).head<2>();
    if (i % 4 == 0) q += Eigen::Vector2d(40.0, -25.0);  // a quarter on a moving object
    prev.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    cur.emplace_back(static_cast<float>(q.x()) + noise(rng), static_cast<float>(q.y()) + noise(rng));
  }
  for (const ImageMotionModel m : {ImageMotionModel::kAffine, ImageMotionModel::kHomography}) {
    ImageMotionOptions o;
    o.model = m;
    Eigen::Matrix3d H;
    int inliers = 0;
    ASSERT_TRUE(estimateImageMotion(prev, cur, o, &H, &inliers));
    EXPECT_GE(inliers, 140);
    Eigen::Vector2d q;
    ASSERT_TRUE(warpPoint(H, {400, 300}, &q));
    EXPECT_NEAR((q - (A * Eigen::Vector3d(400, 300, 1)).head<2>()).norm(), 0.0, 0.3);
  }
  Eigen::Matrix3d untouched = Eigen::Matrix3d::Zero();
  EXPECT_FALSE(estimateImageMotion({prev.begin(), prev.begin() + 5}, {cur.begin(), cur.begin() + 5}, {}, &untouched));
  EXPECT_TRUE(untouched.isZero());
  ImageMotionOptions bad;
  bad.downscale = 0;
  EXPECT_NE(bad.validate().message().find("ImageMotionOptions.downscale"), std::string::npos);
}

TEST(CameraMotion, ImageMotionEstimatorFindsAShiftBetweenFrames) {
  cv::Mat texture(520, 800, CV_8UC1);
  cv::RNG rng(3);
  rng.fill(texture, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(texture, texture, cv::Size(0, 0), 2.0);
  const cv::Mat a = texture(cv::Rect(20, 20, 752, 480)).clone();
  const cv::Mat b = texture(cv::Rect(26, 16, 752, 480)).clone();  // the scene moves 6 px left, 4 px down
  ImageMotionEstimator est;
  Eigen::Matrix3d H;
  EXPECT_FALSE(est.update(a, &H));  // the first frame has nothing to compare to
  int inliers = 0;
  ASSERT_TRUE(est.update(b, &H, &inliers));
  EXPECT_GT(inliers, 50);
  EXPECT_NEAR(H(0, 2), -6.0, 0.3);
  EXPECT_NEAR(H(1, 2), 4.0, 0.3);
  EXPECT_NEAR(H(0, 0), 1.0, 0.01);
  EXPECT_THROW(est.update(cv::Mat(), &H), InvalidArgumentError);
}

// --- Pipeline: the gyro hint ----------------------------------------------

class RecordingPromptTracker final : public IPromptTracker {
 public:
  Prompts update(Timestamp, const cv::Size&, const Detections&) override {
    hints.push_back(pending);
    pending = Eigen::Matrix3d::Zero();
    return {};
  }
  void setCameraMotion(const Eigen::Matrix3d& H) override { pending = H; }
  void reset() override {}
  std::string name() const override { return "recording"; }
  std::vector<Eigen::Matrix3d> hints;
  Eigen::Matrix3d pending = Eigen::Matrix3d::Zero();
};

TEST(CameraMotion, PipelineIntegratesTheGyroIntoTheCameraRotationHint) {
  Config c = parseConfig(R"(%YAML:1.0
image_width: 160
image_height: 120
projection_parameters: { fx: 100, fy: 110, cx: 80, cy: 60 }
body_T_cam0: !!opencv-matrix
  rows: 4
  cols: 4
  dt: d
  data: [0, 0, 1, 0.1,  1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 0, 1]
stagvio:
  estimator: { type: strapdown }
  prompt_tracker: { type: passthrough }
)");
  PipelineStages st = makeStages(c);
  auto rec = std::make_unique<RecordingPromptTracker>();
  RecordingPromptTracker* r = rec.get();
  st.prompt_tracker = std::move(rec);
  PipelineOptions po = c.pipeline;
  po.T_body_cam = c.T_body_cam;
  po.hint_calibration_set = true;
  Pipeline p(c.camera, po, std::move(st));
  std::vector<PipelineOutput> outs;
  p.setOutputCallback([&](const PipelineOutput& o) { outs.push_back(o); });
  // Body yaw rate 0.4 rad/s about body z (down in VIODE's body frame =
  // the camera's y axis with this extrinsic), 200 Hz, images at 20 Hz.
  const Eigen::Vector3d w_body(0, 0, 0.4);
  Timestamp t = 1'000'000'000;
  cv::Mat img(120, 160, CV_8UC1, cv::Scalar(90));
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 10; ++k, t += 5'000'000) ASSERT_TRUE(p.onImu({t, Eigen::Vector3d(0, 0, 9.81), w_body}).ok());
    ASSERT_TRUE(p.onImage({t - 5'000'000, static_cast<std::uint64_t>(i), img}).ok());
  }
  ASSERT_EQ(r->hints.size(), 4u);
  EXPECT_TRUE(r->hints[0].isZero()) << "no hint on the first frame";
  EXPECT_EQ(outs[0].diagnostics.camera_motion, "none");
  const Eigen::Matrix3d R_bc = c.T_body_cam.rotationMatrix();
  const Eigen::Matrix3d R_cam =
      R_bc.transpose() * Eigen::AngleAxisd(0.4 * 0.05, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_bc;
  const Eigen::Matrix3d expected = rotationHomography(100, 110, 80, 60, R_cam);
  for (int i = 1; i < 4; ++i) {
    EXPECT_TRUE(r->hints[i].isApprox(expected, 1e-9)) << i << "\n" << r->hints[i] << "\nvs\n" << expected;
    EXPECT_EQ(outs[i].diagnostics.camera_motion, "gyro");
    EXPECT_NEAR(outs[i].diagnostics.camera_rotation_deg, 0.02 * 180.0 / M_PI, 1e-6);
  }
  // Turning about the camera's y axis: the principal point slides sideways only.
  Eigen::Vector2d c0;
  ASSERT_TRUE(warpPoint(expected, {80.5, 60.5}, &c0));
  EXPECT_NEAR(c0.x(), 80.5 - 100.0 * std::tan(0.02), 1e-9);
  EXPECT_NEAR(c0.y(), 60.5, 1e-9);
}

// --- Prompt quality: the extended metrics -----------------------------------

TEST(PromptQuality, SizeJitterFalsePromptsAndBridging) {
  PromptQualityComparison cmp;
  // One object; its detection's width wobbles +-1 % (log), missed in frame 3;
  // the prompt is steady, and there is one false detection in frame 1.
  for (int i = 0; i < 6; ++i) {
    const Box truth{100.0 + 4 * i, 100, 50, 100};
    Detections d;
    if (i != 3) d.push_back({Box{truth.cx, 100, 50 * std::exp(i % 2 ? 0.01 : -0.01), 100}, 0.9f, 0});
    if (i == 1) d.push_back({Box{600, 400, 20, 20}, 0.9f, 0});
    Prompt p;
    p.track_id = 4;
    p.box = truth;
    p.status = TrackStatus::kConfirmed;
    ASSERT_TRUE(cmp.addFrame({{1, truth, true}}, d, {p}).ok());
    if (i == 3) {
      EXPECT_EQ(cmp.lastDetectorMissed(), 1);
      EXPECT_EQ(cmp.lastBridged(), 1);
    }
  }
  const PromptQualityComparisonResult r = cmp.result();
  EXPECT_EQ(r.detector_missed, 1);
  EXPECT_DOUBLE_EQ(r.bridging_rate, 1.0);
  EXPECT_NEAR(r.raw.miss_rate, 1.0 / 6.0, 1e-12);
  EXPECT_NEAR(r.raw.false_prompt_rate, 1.0 / 6.0, 1e-12);
  // Frames 0-2 form the raw side's only triple (-1, +1, -1 %: second difference 4 %), and 4-5 are too short.
  EXPECT_EQ(r.raw.jitter_samples, 1);
  EXPECT_NEAR(r.raw.size_jitter_pct, 4.0, 1e-9);
  EXPECT_NEAR(r.prompts.size_jitter_pct, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.prompts.miss_rate, 0.0);
  EXPECT_FALSE(cmp.addFrame({{1, Box{1, 1, 2, 2}, true}, {1, Box{5, 5, 2, 2}, true}}, {}, {}).ok());
  EXPECT_EQ(cmp.result().raw.visible_object_frames, 6);
}

TEST(PromptQuality, PairedIouScoresBothSidesOnTheSameObjectFramesAndBridgingOnItsOwn) {
  PromptQualityComparison cmp;
  // Frames 0-1: detection IoU 0.5 (half the width), prompt exact; frame 2:
  // no detection, the prompt shifted by a quarter width (IoU 0.6).
  const Box truth{100, 100, 40, 40};
  for (int i = 0; i < 3; ++i) {
    Detections d;
    if (i < 2) d.push_back({Box{90, 100, 20, 40}, 0.9f, 0});
    Prompt p;
    p.track_id = 1;
    p.box = i < 2 ? truth : Box{110, 100, 40, 40};
    p.status = TrackStatus::kConfirmed;
    ASSERT_TRUE(cmp.addFrame({{7, truth, true}}, d, {p}).ok());
  }
  const PromptQualityComparisonResult r = cmp.result();
  EXPECT_EQ(r.paired_object_frames, 2);
  EXPECT_NEAR(r.paired_iou_raw, 0.5, 1e-12);
  EXPECT_NEAR(r.paired_iou_prompts, 1.0, 1e-12);
  EXPECT_NEAR(r.bridged_iou, 30.0 * 40.0 / (50.0 * 40.0), 1e-12);
  // The unpaired means mix in the bridged frame on the prompts' side only.
  EXPECT_NEAR(r.prompts.mean_iou, (1.0 + 1.0 + 0.6) / 3.0, 1e-12);
  EXPECT_NEAR(r.raw.mean_iou, 0.5, 1e-12);
}

TEST(PromptQuality, ReadsTheSimulatorsGroundTruthBoxes) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("stagvio_gt_boxes_" + std::to_string(::getpid()) + ".csv")).string();
  {
    std::ofstream f(path);
    f << "#timestamp [ns],object_id,class_id,x0,y0,x1,y1,amodal_x0,amodal_y0,amodal_x1,amodal_y1,visible_px,"
         "silhouette_px,occlusion\n";
    f << "1600000000000000001,3,0,10,20,30,60,10,20,40,80,800,1200,0.3333\n";
    f << "1600000000000000001,4,2,100,100,110,110,90,90,150,150,100,3600,0.9722\n";
    f << "1600000000050000001,3,0,12,20,32,60,12,20,42,80,120,1200,0.9\n";
  }
  const auto gt = readGroundTruthBoxes(path);
  ASSERT_EQ(gt.size(), 2u);
  const auto& a = gt.at(1600000000000000001LL);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].object_id, 3);
  EXPECT_DOUBLE_EQ(a[0].box.cx, 25.0);  // the amodal box
  EXPECT_DOUBLE_EQ(a[0].box.h, 60.0);
  EXPECT_TRUE(a[0].visible);
  EXPECT_FALSE(a[1].visible);  // 2.8 % visible
  EXPECT_FALSE(gt.at(1600000000050000001LL)[0].visible);  // 120 px < 150
  {
    std::ofstream f(path, std::ios::app);
    f << "1600000000100000001,3,0,12,20\n";
  }
  try {
    (void)readGroundTruthBoxes(path);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(":5:"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  EXPECT_THROW(readGroundTruthBoxes(path), IoError);
}

}  // namespace
}  // namespace stagvio::tracking
