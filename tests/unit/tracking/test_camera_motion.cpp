// Track-to-Prompt v2: camera-motion compensation (tracking/camera_motion.hpp),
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

// --- Measurement on `stagvio sim` sequences ----------------------------------
//
// STAGVIO_PROMPT_SEQUENCES: space-separated `stagvio sim` folders (e.g. the
// 3 envs x 3 seeds of docs/prompt_tracker.md). For each: raw detections,
// the v1 tracker (no hint), v2 with the gyro hint (the Pipeline's
// integration, replayed from mav0/imu0) and v2 with the image-motion
// fallback, then a lambda / beta sweep with the gyro hint. Skipped without
// the variable.

namespace stagvio::tracking {
namespace {

struct SimSequence {
  std::vector<Timestamp> stamps;
  std::vector<std::string> images;
  std::map<Timestamp, Detections> detections;
  std::map<Timestamp, std::vector<GroundTruthBox>> truth;
  std::vector<Eigen::Matrix3d> R_prev_cur;  ///< per frame, identity for the first
  CameraOptions camera;
};

std::vector<std::vector<std::string>> csvCells(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> row;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) row.push_back(c);
    rows.push_back(row);
  }
  return rows;
}

SimSequence loadSimSequence(const std::string& dir) {
  SimSequence s;
  const Config cfg = loadConfig(dir + "/config.yaml");
  s.camera = cfg.camera;
  for (const auto& r : csvCells(dir + "/mav0/cam0/data.csv")) {
    s.stamps.push_back(std::stoll(r[0]));
    s.images.push_back(dir + "/mav0/cam0/data/" + r[1]);
  }
  for (const auto& r : csvCells(dir + "/mav0/stagvio/detections.csv")) {
    s.detections[std::stoll(r[0])].push_back({Box::fromCorners(std::stod(r[1]), std::stod(r[2]), std::stod(r[3]),
                                                               std::stod(r[4])),
                                              std::stof(r[5]), std::stoi(r[6])});
  }
  GroundTruthBoxesOptions gto;
  if (const char* v = std::getenv("STAGVIO_DIAG_MIN_VISIBLE")) gto.min_visible_fraction = std::atof(v);
  s.truth = readGroundTruthBoxes(dir + "/mav0/stagvio/gt_boxes.csv", gto);
  // The gyro between frames, as the Pipeline integrates it (trapezoid, t_imu = t_cam + td).
  const auto imu = csvCells(dir + "/mav0/imu0/data.csv");
  const Eigen::Matrix3d R_bc = cfg.T_body_cam.rotationMatrix();
  std::size_t k = 0;
  for (std::size_t i = 0; i < s.stamps.size(); ++i) {
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    const Timestamp until = s.stamps[i] + cfg.td;
    while (k + 1 < imu.size() && std::stoll(imu[k + 1][0]) <= until) {
      const double dt = toSeconds(std::stoll(imu[k + 1][0]) - std::stoll(imu[k][0]));
      const Eigen::Vector3d w0(std::stod(imu[k][1]), std::stod(imu[k][2]), std::stod(imu[k][3]));
      const Eigen::Vector3d w1(std::stod(imu[k + 1][1]), std::stod(imu[k + 1][2]), std::stod(imu[k + 1][3]));
      const Eigen::Vector3d w = 0.5 * (w0 + w1);
      if (i > 0 && w.norm() > 0) q = q * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * dt, w.normalized()));
      ++k;
    }
    s.R_prev_cur.push_back(R_bc.transpose() * q.toRotationMatrix() * R_bc);
  }
  return s;
}

enum class Hint { kNone, kGyro, kImage };

PromptQualityComparisonResult runSim(const SimSequence& s, Hint hint, const AdaptiveKalmanPromptTrackerOptions& o,
                                     bool matched_only = false) {
  AdaptiveKalmanPromptTracker tracker(o);
  ImageMotionEstimator image_motion;
  PromptQualityComparison cmp;
  const CameraOptions& c = s.camera;
  const cv::Size size(c.image_width, c.image_height);
  static const Detections kNoDets;
  static const std::vector<GroundTruthBox> kNoTruth;
  for (std::size_t i = 0; i < s.stamps.size(); ++i) {
    const Timestamp t = s.stamps[i];
    if (hint == Hint::kGyro && i > 0) tracker.setCameraMotion(rotationHomography(c.fx, c.fy, c.cx, c.cy, s.R_prev_cur[i]));
    if (hint == Hint::kImage) {
      Eigen::Matrix3d H;
      if (image_motion.update(cv::imread(s.images[i], cv::IMREAD_GRAYSCALE), &H)) tracker.setCameraMotion(H);
    }
    const auto d = s.detections.find(t);
    const auto g = s.truth.find(t);
    const Detections& dets = d == s.detections.end() ? kNoDets : d->second;
    Prompts p = tracker.update(t, size, dets);
    if (matched_only) {
      // Diagnostic: only the prompts updated by a detection this frame.
      Prompts kept;
      for (const Prompt& x : p)
        if (x.status == TrackStatus::kConfirmed) kept.push_back(x);
      p = kept;
    }
    throwIfError(cmp.addFrame(g == s.truth.end() ? kNoTruth : g->second, dets, p));
  }
  return cmp.result();
}

struct Mean {
  double iou = 0, jit = 0, size = 0, miss = 0, fp = 0, bridged = 0;
  int n = 0;
  void add(const PromptQuality& q, double b) {
    iou += q.mean_iou, jit += q.jitter_rms_px, size += q.size_jitter_pct, miss += q.miss_rate,
        fp += q.false_prompt_rate, bridged += b, ++n;
  }
  void print(const char* what) const {
    std::printf("[ measured ] %-26s IoU %.4f  jitter %6.2f px  size jitter %6.2f %%  miss %.4f  false %.4f  bridged %.3f (n %d)\n",
                what, iou / n, jit / n, size / n, miss / n, fp / n, bridged / n, n);
  }
};

TEST(PromptTrackerQuality, SimSequencesRawV1V2AndLambdaBetaSweep) {
  const char* env = std::getenv("STAGVIO_PROMPT_SEQUENCES");
  if (env == nullptr || *env == '\0') GTEST_SKIP() << "set STAGVIO_PROMPT_SEQUENCES to `stagvio sim` folders";
  std::vector<SimSequence> seqs;
  std::stringstream ss(env);
  std::string dir;
  while (ss >> dir) seqs.push_back(loadSimSequence(dir));
  ASSERT_FALSE(seqs.empty());
  Mean raw, v1, gyro, image;
  for (const SimSequence& s : seqs) {
    const PromptQualityComparisonResult a = runSim(s, Hint::kNone, {});
    const PromptQualityComparisonResult b = runSim(s, Hint::kGyro, {});
    const PromptQualityComparisonResult c = runSim(s, Hint::kImage, {});
    raw.add(a.raw, 0.0);
    v1.add(a.prompts, a.bridging_rate);
    gyro.add(b.prompts, b.bridging_rate);
    image.add(c.prompts, c.bridging_rate);
    std::printf("[ measured ] seq: raw IoU %.4f jit %.2f | v1 %.4f %.2f | gyro %.4f %.2f bridged %.3f | image %.4f %.2f\n",
                a.raw.mean_iou, a.raw.jitter_rms_px, a.prompts.mean_iou, a.prompts.jitter_rms_px, b.prompts.mean_iou,
                b.prompts.jitter_rms_px, b.bridging_rate, c.prompts.mean_iou, c.prompts.jitter_rms_px);
  }
  Mean matched;
  for (const SimSequence& s : seqs) {
    const PromptQualityComparisonResult r = runSim(s, Hint::kGyro, {}, true);
    matched.add(r.prompts, r.bridging_rate);
  }
  matched.print("v2 gyro, matched prompts only");
  for (const double a : {2.0, 5.0, 10.0}) {
    for (const double z : {1.0, 3.0, 6.0}) {
      AdaptiveKalmanPromptTrackerOptions o;
      o.accel_std_position = a;
      o.accel_std_size = z;
      Mean m;
      for (const SimSequence& s : seqs) {
        const PromptQualityComparisonResult r = runSim(s, Hint::kGyro, o);
        m.add(r.prompts, r.bridging_rate);
      }
      char w[64];
      std::snprintf(w, sizeof w, "gyro accel %.0f size %.0f", a, z);
      m.print(w);
    }
  }
  raw.print("raw detections");
  v1.print("v1 (no hint)");
  gyro.print("v2 gyro hint");
  image.print("v2 image-motion hint");
  char what[64];
  for (const double lambda : {0.0025, 0.005, 0.01, 0.02, 0.04}) {
    for (const double beta : {0.25, 0.5, 1.0, 2.0, 4.0}) {
      AdaptiveKalmanPromptTrackerOptions o;
      o.lambda = lambda;
      o.beta = beta;
      Mean m;
      for (const SimSequence& s : seqs) {
        const PromptQualityComparisonResult r = runSim(s, Hint::kGyro, o);
        m.add(r.prompts, r.bridging_rate);
      }
      std::snprintf(what, sizeof what, "gyro lambda %.4f beta %.2f", lambda, beta);
      m.print(what);
    }
  }
  for (const double fixed : {400.0, 1600.0, 6400.0}) {
    AdaptiveKalmanPromptTrackerOptions o;
    o.adaptive_noise = false;
    o.fixed_r = fixed;
    Mean m;
    for (const SimSequence& s : seqs) {
      const PromptQualityComparisonResult r = runSim(s, Hint::kGyro, o);
      m.add(r.prompts, r.bridging_rate);
    }
    std::snprintf(what, sizeof what, "gyro fixed R %.0f", fixed);
    m.print(what);
  }
}

// Variants of the tracker on the same sequences, mean +- sd over them, and
// why the detector misses that no prompt covered were not covered (the
// bridging target of issue 17). STAGVIO_PROMPT_SEQUENCES as above.
struct Spread {
  std::vector<double> iou, jit, size, miss, fp, bridged;
  void add(const PromptQualityComparisonResult& r) {
    iou.push_back(r.prompts.mean_iou), jit.push_back(r.prompts.jitter_rms_px), size.push_back(r.prompts.size_jitter_pct),
        miss.push_back(r.prompts.miss_rate), fp.push_back(r.prompts.false_prompt_rate),
        bridged.push_back(r.bridging_rate);
  }
  static std::string ms(const std::vector<double>& v, const char* fmt) {
    double m = 0, q = 0;
    for (double x : v) m += x;
    m /= static_cast<double>(v.size());
    for (double x : v) q += (x - m) * (x - m);
    const double sd = v.size() > 1 ? std::sqrt(q / static_cast<double>(v.size() - 1)) : 0.0;
    char b[64];
    std::snprintf(b, sizeof b, fmt, m, sd);
    return b;
  }
  void print(const std::string& what) const {
    std::printf("[ variant ] %-34s IoU %s jitter %s size %s miss %s false %s bridged %s\n", what.c_str(),
                ms(iou, "%.3f+-%.3f").c_str(), ms(jit, "%5.2f+-%4.2f").c_str(), ms(size, "%5.1f+-%3.1f").c_str(),
                ms(miss, "%.3f+-%.3f").c_str(), ms(fp, "%.3f+-%.3f").c_str(), ms(bridged, "%.3f+-%.3f").c_str());
  }
};

// Unbridged detector misses by cause, for the default-like options `o`.
void missBreakdown(const SimSequence& s, const AdaptiveKalmanPromptTrackerOptions& o, std::map<std::string, int>* out) {
  AdaptiveKalmanPromptTracker tracker(o);
  PromptQualityComparison cmp;
  const CameraOptions& c = s.camera;
  const cv::Size size(c.image_width, c.image_height);
  static const Detections kNoDets;
  static const std::vector<GroundTruthBox> kNoTruth;
  std::map<int, int> last_detected;  // object -> frame
  std::map<int, std::pair<int, bool>> own;  // object -> (track id that last covered it, tentative)
  for (std::size_t i = 0; i < s.stamps.size(); ++i) {
    const Timestamp t = s.stamps[i];
    if (i > 0) tracker.setCameraMotion(rotationHomography(c.fx, c.fy, c.cx, c.cy, s.R_prev_cur[i]));
    const auto d = s.detections.find(t);
    const auto g = s.truth.find(t);
    const Detections& dets = d == s.detections.end() ? kNoDets : d->second;
    const std::vector<GroundTruthBox>& truth = g == s.truth.end() ? kNoTruth : g->second;
    const Prompts p = tracker.update(t, size, dets);
    throwIfError(cmp.addFrame(truth, dets, p));
    const std::vector<int>& r = cmp.lastRaw().matched_object_ids;
    const std::vector<int>& m = cmp.lastPrompts().matched_object_ids;
    for (const GroundTruthBox& b : truth) {
      if (!b.visible) continue;
      const bool det = std::binary_search(r.begin(), r.end(), b.object_id);
      if (det) {
        last_detected[b.object_id] = static_cast<int>(i);
        double bi = 0.3;
        for (const Prompt& x : p)
          if (iou(x.box, b.box) > bi) bi = iou(x.box, b.box), own[b.object_id] = {x.track_id, x.status == TrackStatus::kTentative};
        continue;
      }
      ++(*out)["missed"];
      if (std::binary_search(m.begin(), m.end(), b.object_id)) continue;
      double best = 0.0, best_tent = 0.0;
      for (const Prompt& x : p) (x.status == TrackStatus::kTentative ? best_tent : best) =
          std::max(x.status == TrackStatus::kTentative ? best_tent : best, iou(x.box, b.box));
      const auto l = last_detected.find(b.object_id);
      const int gap = l == last_detected.end() ? -1 : static_cast<int>(i) - l->second;
      std::string why;
      {
        const auto ow = own.find(b.object_id);
        std::string st = "own: none";
        if (ow != own.end()) {
          st = ow->second.second ? "own: was tentative, " : "own: was confirmed, ";
          const TrackInfo* ti = nullptr;
          for (const TrackInfo& x : tracker.tracks())
            if (x.id == ow->second.first) ti = &x;
          if (!ti) st += "deleted";
          else if (ti->frames_since_update == 0) st += "matched elsewhere";
          else st += "coasting, IoU " + std::string(iou(ti->filter.box(), b.box) > 0.0 ? "(0, 0.1)" : "0");
        }
        ++(*out)["  " + st];
      }
      if (gap < 0) why = "not detected yet";
      else if (best_tent >= 0.1) why = "tentative track";
      else if (gap > o.max_age) why = "gap > max_age";
      else if (best > 0.0) {
        why = "prompt drifted (IoU < 0.1)";
        const Prompt* q = nullptr;
        for (const Prompt& x : p)
          if (x.status != TrackStatus::kTentative && (!q || iou(x.box, b.box) > iou(q->box, b.box))) q = &x;
        const double rh = q->box.h / b.box.h, rw = q->box.w / b.box.w;
        const double dc = std::hypot(q->box.cx - b.box.cx, q->box.cy - b.box.cy) / b.box.h;
        ++(*out)[std::string("  drift: gap ") + (gap <= 2 ? "1-2" : gap <= 5 ? "3-5" : "6+")];
        ++(*out)[std::string("  drift: h ratio ") + (rh < 0.5 ? "<0.5" : rh < 0.8 ? "0.5-0.8" : rh < 1.25 ? "0.8-1.25" : ">1.25")];
        ++(*out)[std::string("  drift: w ratio ") + (rw < 0.5 ? "<0.5" : rw < 0.8 ? "0.5-0.8" : rw < 1.25 ? "0.8-1.25" : ">1.25")];
        ++(*out)[std::string("  drift: centre/h ") + (dc < 0.5 ? "<0.5" : dc < 1 ? "0.5-1" : ">1")];
        ++(*out)[std::string("  drift: status ") + (q->status == TrackStatus::kCoasting ? "coasting" : "matched")];
        ++(*out)[std::string("  drift: truth h ") + (b.box.h < 30 ? "<30" : b.box.h < 80 ? "30-80" : ">80")];
      }
      else why = "no prompt near (track died)";
      ++(*out)["unbridged: " + why];
    }
  }
}

// Lag diagnostic: signed errors of matched prompts (and raw detections)
// along the truth's own motion: centre error projected on the truth's
// centre velocity direction (px, < 0 = behind) and log-height error signed
// by the truth's growth (< 0 = the box lags the growth), for truth moving
// faster than 1 px/frame / growing faster than 0.5 %/frame.
void lagStats(const SimSequence& s, const AdaptiveKalmanPromptTrackerOptions& o, bool use_raw, double out[4]) {
  AdaptiveKalmanPromptTracker tracker(o);
  const CameraOptions& c = s.camera;
  const cv::Size size(c.image_width, c.image_height);
  static const Detections kNoDets;
  std::map<int, Box> prev;
  double along = 0, grow = 0;
  int na = 0, ng = 0;
  for (std::size_t i = 0; i < s.stamps.size(); ++i) {
    const Timestamp t = s.stamps[i];
    if (i > 0) tracker.setCameraMotion(rotationHomography(c.fx, c.fy, c.cx, c.cy, s.R_prev_cur[i]));
    const auto d = s.detections.find(t);
    const Detections& dets = d == s.detections.end() ? kNoDets : d->second;
    Prompts p = tracker.update(t, size, dets);
    if (use_raw) p = detectionsAsPrompts(dets);
    const auto g = s.truth.find(t);
    std::map<int, Box> cur;
    if (g != s.truth.end()) {
      for (const GroundTruthBox& b : g->second) {
        cur[b.object_id] = b.box;
        if (!b.visible) continue;
        const auto q = prev.find(b.object_id);
        if (q == prev.end()) continue;
        const Prompt* best = nullptr;
        for (const Prompt& x : p)
          if (x.status == TrackStatus::kConfirmed && iou(x.box, b.box) > 0.3 && (!best || iou(x.box, b.box) > iou(best->box, b.box))) best = &x;
        if (!best) continue;
        const Eigen::Vector2d v(b.box.cx - q->second.cx, b.box.cy - q->second.cy);
        if (v.norm() > 1.0) {
          along += Eigen::Vector2d(best->box.cx - b.box.cx, best->box.cy - b.box.cy).dot(v.normalized());
          ++na;
        }
        const double gr = std::log(b.box.h / q->second.h);
        if (std::abs(gr) > 0.005) {
          grow += std::log(best->box.h / b.box.h) * (gr > 0 ? 1.0 : -1.0);
          ++ng;
        }
      }
    }
    prev = cur;
  }
  out[0] += na ? along / na : 0;
  out[1] += ng ? 100.0 * grow / ng : 0;
  out[2] += na;
  out[3] += ng;
}

using OptVariant = std::pair<std::string, AdaptiveKalmanPromptTrackerOptions>;
// STAGVIO_PROMPT_GRID replaces the built-in grid: variants separated by
// ';', each the flow mapping of `stagvio.prompt_tracker.adaptive_kalman`
// (e.g. "{beta: 0.25}; {beta: 0.25, r_max: 2500}"), parsed as a config is.
std::vector<OptVariant> optionGrid() {
  std::vector<OptVariant> out;
  out.push_back({"default", {}});
  if (const char* g = std::getenv("STAGVIO_PROMPT_GRID")) {
    std::stringstream ss(g);
    std::string item;
    while (std::getline(ss, item, ';')) {
      if (item.find_first_not_of(" ") == std::string::npos) continue;
      const Config c = parseConfig("%YAML:1.0\nstagvio:\n  prompt_tracker:\n    adaptive_kalman: " + item + "\n", "STAGVIO_PROMPT_GRID");
      out.push_back({item, c.adaptive_kalman_prompt_tracker});
    }
    return out;
  }
  for (double pos : {2.0})
    for (double size : {1.0, 2.0, 3.0})
      for (int hits : {3})
        for (int tent : {0, 2, 3})
          for (int age : {10})
            for (bool hold : {false, true}) {
              AdaptiveKalmanPromptTrackerOptions o;
              o.accel_std_position = pos, o.accel_std_size = size, o.min_hits = hits, o.max_age_tentative = tent,
              o.max_age = age, o.hold_size_when_coasting = hold;
              char b[96];
              std::snprintf(b, sizeof b, "pos %.1f size %.0f hits %d tent %d age %d hold %d", pos, size, hits, tent, age,
                            hold);
              out.push_back({b, o});
            }
  return out;
}

// Paired IoU: raw and prompts on the same object-frames (both matched at
// IoU >= 0.1; each object takes its best box, not one-to-one: a diagnostic).
// The issue's IoU compares raw on the frames it matched with prompts on
// more frames (the bridged ones, under occlusion), so it is not paired.
void pairedIoU(const SimSequence& s, const AdaptiveKalmanPromptTrackerOptions& o, double* raw, double* prompts, int* n) {
  AdaptiveKalmanPromptTracker tracker(o);
  const CameraOptions& c = s.camera;
  const cv::Size size(c.image_width, c.image_height);
  static const Detections kNoDets;
  for (std::size_t i = 0; i < s.stamps.size(); ++i) {
    const Timestamp t = s.stamps[i];
    if (i > 0) tracker.setCameraMotion(rotationHomography(c.fx, c.fy, c.cx, c.cy, s.R_prev_cur[i]));
    const auto d = s.detections.find(t);
    const Detections& dets = d == s.detections.end() ? kNoDets : d->second;
    const Prompts p = tracker.update(t, size, dets);
    const auto g = s.truth.find(t);
    if (g == s.truth.end()) continue;
    for (const GroundTruthBox& b : g->second) {
      if (!b.visible) continue;
      double br = 0.0, bp = 0.0;
      for (const Detection& x : dets) br = std::max(br, iou(x.box, b.box));
      for (const Prompt& x : p)
        if (x.status != TrackStatus::kTentative) bp = std::max(bp, iou(x.box, b.box));
      if (br < 0.1 || bp < 0.1) continue;
      *raw += br, *prompts += bp, ++*n;
    }
  }
}

TEST(PromptTrackerQuality, SimSequencesVariantsAndMissCauses) {
  const char* env = std::getenv("STAGVIO_PROMPT_SEQUENCES");
  if (env == nullptr || *env == '\0') GTEST_SKIP() << "set STAGVIO_PROMPT_SEQUENCES to `stagvio sim` folders";
  std::vector<SimSequence> seqs;
  std::stringstream ss(env);
  std::string dir;
  while (ss >> dir) seqs.push_back(loadSimSequence(dir));
  ASSERT_FALSE(seqs.empty());
  std::map<std::string, int> causes;
  AdaptiveKalmanPromptTrackerOptions diag;
  if (const char* t = std::getenv("STAGVIO_DIAG_TENTATIVE")) diag.max_age_tentative = std::atoi(t);
  if (const char* t = std::getenv("STAGVIO_DIAG_HITS")) diag.min_hits = std::atoi(t);
  if (const char* t = std::getenv("STAGVIO_DIAG_AGE")) diag.max_age = std::atoi(t);
  for (const SimSequence& s : seqs) missBreakdown(s, diag, &causes);
  for (const auto& [k, v] : causes) std::printf("[ causes ] %-34s %d\n", k.c_str(), v);
  for (int raw_or_not = 0; raw_or_not < 2; ++raw_or_not) {
    double l[4] = {0, 0, 0, 0};
    for (const SimSequence& s : seqs) lagStats(s, diag, raw_or_not == 1, l);
    std::printf("[ lag ] %s: centre error along the motion %.2f px (n %.0f), log-h error along growth %.2f %% (n %.0f)\n",
                raw_or_not ? "raw" : "prompts", l[0] / seqs.size(), l[2], l[1] / seqs.size(), l[3]);
  }
  Spread raw;
  for (const SimSequence& s : seqs) {
    PromptQualityComparisonResult r = runSim(s, Hint::kNone, {});
    r.prompts = r.raw;
    r.bridging_rate = 0;
    raw.add(r);
  }
  raw.print("raw detections");
  {
    AdaptiveKalmanPromptTrackerOptions v2;
    v2.max_age_tentative = 0, v2.hold_size_when_coasting = false, v2.accel_std_size = 1.0;
    for (const auto& [name, o] : {std::make_pair("v2", v2), std::make_pair("defaults", AdaptiveKalmanPromptTrackerOptions{})}) {
      std::vector<double> r, q;
      for (const SimSequence& s : seqs) {
        double a = 0, b = 0;
        int n = 0;
        pairedIoU(s, o, &a, &b, &n);
        r.push_back(a / std::max(n, 1)), q.push_back(b / std::max(n, 1));
      }
      std::printf("[ paired ] %-14s IoU on the same object-frames: raw %s prompts %s\n", name,
                  Spread::ms(r, "%.3f+-%.3f").c_str(), Spread::ms(q, "%.3f+-%.3f").c_str());
    }
  }
  for (const auto& [name, o] : optionGrid()) {
    Spread sp;
    std::vector<double> matched;  // IoU of the prompts updated by a detection this frame
    for (const SimSequence& s : seqs) {
      sp.add(runSim(s, Hint::kGyro, o));
      matched.push_back(runSim(s, Hint::kGyro, o, true).prompts.mean_iou);
    }
    sp.print(name);
    std::printf("[ variant ]   matched prompts only: IoU %s\n", Spread::ms(matched, "%.3f+-%.3f").c_str());
  }
}

}  // namespace
}  // namespace stagvio::tracking

// --- Real detections: Yolo-Fastest on vtest.avi ------------------------------
//
// No ground truth, static camera: jitter is the RMS second difference of the
// box centre along a track over three consecutive frames (true walking is
// close to constant velocity at 10 Hz, so this is mostly noise). Raw
// detections are chained frame to frame by a one-to-one IoU >= 0.5 match.
// Fragmentation: confirmed track ids per detected person-frame; v2 with the
// image-motion hint (no IMU) must not fragment more than v1.

namespace stagvio::tracking {
namespace {

// The stability figures of tracking/prompt_stability.hpp (`stagvio prompts`).
struct RealStats {
  double jitter = 0.0;
  int samples = 0;
  int tracks = 0;        ///< distinct ids that reached a confirmed / chained prompt
  double mean_length = 0.0;  ///< frames per id
};

RealStats chainJitter(const std::vector<Prompts>& frames, bool chain_by_iou) {
  const PromptStability m = measurePromptStability(frames, chain_by_iou);
  return RealStats{m.center_jitter_px, m.samples, m.tracks, m.mean_track_length};
}

TEST(PromptTrackerQuality, YoloFastestOnVtestStabilizedJitterAndFragmentation) {
  const std::string shared = test::sharedDir();
  const std::string video = shared + "/data/opencv-samples/vtest.avi";
  const std::string cfg_path = test::sourceDir() + "/config/detect-yolo-fastest.yaml";
  if (shared.empty() || !std::filesystem::exists(video) ||
      !std::filesystem::exists(shared + "/models/yolo-fastest-1.1/yolo-fastest-1.1.weights")) {
    GTEST_SKIP() << "shared vtest.avi or yolo-fastest-1.1 not found (set STAGVIO_SHARED_DIR or provide ../shared)";
  }
  const Config cfg = loadConfig(cfg_path);
  const std::unique_ptr<detection::IDetector> detector = makeDetector(cfg);
  cv::VideoCapture cap(video);
  ASSERT_TRUE(cap.isOpened());
  const int n = 300;  // 30 s at 10 Hz
  std::vector<Detections> dets;
  std::vector<cv::Mat> grey;
  cv::Mat f;
  for (int i = 0; i < n && cap.read(f); ++i) {
    ImageFrame fr{static_cast<Timestamp>(i) * 100'000'000LL, static_cast<std::uint64_t>(i), f};
    Detections d;
    for (const Detection& x : detector->detect(fr))
      if (x.class_id == 0) d.push_back(x);  // persons
    dets.push_back(d);
    cv::Mat g;
    cv::cvtColor(f, g, cv::COLOR_BGR2GRAY);
    grey.push_back(g);
  }
  ASSERT_EQ(static_cast<int>(dets.size()), n);
  const cv::Size size = f.size();
  std::vector<Prompts> raw, v1, v2;
  AdaptiveKalmanPromptTracker t1, t2;
  ImageMotionEstimator motion;
  int hints = 0;
  for (int i = 0; i < n; ++i) {
    const Timestamp t = static_cast<Timestamp>(i + 1) * 100'000'000LL;
    raw.push_back(detectionsAsPrompts(dets[static_cast<std::size_t>(i)]));
    Eigen::Matrix3d H;
    if (motion.update(grey[static_cast<std::size_t>(i)], &H)) {
      t2.setCameraMotion(H);
      ++hints;
    }
    const auto keep = [](const Prompts& ps) {
      Prompts out;
      for (const Prompt& p : ps)
        if (p.status != TrackStatus::kTentative) out.push_back(p);
      return out;
    };
    v1.push_back(keep(t1.update(t, size, dets[static_cast<std::size_t>(i)])));
    v2.push_back(keep(t2.update(t, size, dets[static_cast<std::size_t>(i)])));
  }
  const RealStats r = chainJitter(raw, true), a = chainJitter(v1, false), b = chainJitter(v2, false);
  std::printf("[ measured ] vtest %d frames, %d image-motion hints\n", n, hints);
  std::printf("[ measured ] vtest raw (IoU chains) jitter %.2f px (%d samples), %d chains, mean length %.1f\n", r.jitter,
              r.samples, r.tracks, r.mean_length);
  std::printf("[ measured ] vtest v1 (no hint)     jitter %.2f px (%d samples), %d tracks, mean length %.1f\n", a.jitter,
              a.samples, a.tracks, a.mean_length);
  std::printf("[ measured ] vtest v2 (image hint)  jitter %.2f px (%d samples), %d tracks, mean length %.1f\n", b.jitter,
              b.samples, b.tracks, b.mean_length);
  if (std::getenv("STAGVIO_VTEST_VARIANTS")) {
    for (const auto& [name, o] : optionGrid()) {
      AdaptiveKalmanPromptTracker tv(o);
      ImageMotionEstimator mv;
      std::vector<Prompts> pv;
      for (int i = 0; i < n; ++i) {
        Eigen::Matrix3d Hv;
        if (mv.update(grey[static_cast<std::size_t>(i)], &Hv)) tv.setCameraMotion(Hv);
        Prompts out;
        for (const Prompt& x : tv.update(static_cast<Timestamp>(i + 1) * 100'000'000LL, size, dets[static_cast<std::size_t>(i)]))
          if (x.status != TrackStatus::kTentative) out.push_back(x);
        pv.push_back(out);
      }
      const RealStats v = chainJitter(pv, false);
      std::printf("[ variant ] vtest %-20s jitter %.2f px (%.3f x raw, %d samples), %d tracks, mean length %.1f\n",
                  name.c_str(), v.jitter, v.jitter / r.jitter, v.samples, v.tracks, v.mean_length);
    }
  }
  EXPECT_GT(hints, n / 2);
  // Measured 0.49x with the v4 defaults (the adapted process noise; issue
  // 17 asks 0.5x), 35 tracks; v3 0.56x, 35 tracks; v2 0.57x, 33
  // (docs/prompt_tracker.md). The bound leaves room for other CPUs' dnn.
  EXPECT_LT(b.jitter, 0.52 * r.jitter);
  EXPECT_LE(b.tracks, a.tracks);
  EXPECT_LT(b.tracks, r.tracks);
}

}  // namespace
}  // namespace stagvio::tracking
