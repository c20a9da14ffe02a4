// StereoMatcher: depths of matched features against known geometry (a
// slanted textured plane seen through its plane-induced homography, and a
// rendered street with its depth image), the epipolar check against a
// wrong extrinsic, and the input checks.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "stagvio/frontend/stereo_matcher.hpp"
#include "stagvio/sim/renderer.hpp"
#include "stagvio/sim/rng.hpp"
#include "stagvio/sim/scene.hpp"
#include "stagvio/sim/simulation.hpp"
#include "stagvio/sim/trajectory.hpp"
#include "unit/frontend/klt_test_support.hpp"

namespace stagvio::frontend {
namespace {

using namespace klt_test;

/// cam1 `baseline_m` to the right of cam0 (x), no rotation: a rectified rig.
Pose3 rightOf(double baseline_m) { return Pose3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(baseline_m, 0, 0)); }

/// Features at the strongest corners of `image`, with cam0's bearings.
Features cornersOf(const cv::Mat& image, const CameraOptions& cam, int max_corners, double min_dist) {
  std::vector<cv::Point2f> pts;
  cv::goodFeaturesToTrack(image, pts, max_corners, 0.01, min_dist);
  const auto model = makeCamera(cam);
  Features fs;
  for (const cv::Point2f& p : pts) {
    Feature f;
    f.id = static_cast<FeatureId>(fs.size());
    f.pixel = Eigen::Vector2d(p.x, p.y);
    Eigen::Vector3d b;
    if (!model->unproject(f.pixel, &b) || b.z() <= 1e-6) continue;
    f.bearing = b;
    f.normalized = b.head<2>() / b.z();
    fs.push_back(f);
  }
  return fs;
}

/// A textured plane n^T X = d (cam0 frame) seen by both cameras of a rig:
/// cam1's image is cam0's warped by the plane-induced homography
/// K (R_10 + t_10 n^T / d) K^-1.
struct PlaneScene {
  Eigen::Vector3d n = Eigen::Vector3d(0.15, -0.1, 1.0).normalized();
  double d = 4.0;
  cv::Mat left, right;

  explicit PlaneScene(const Pose3& T_cam0_cam1) {
    left = smoothTexture({320, 240}, 7);
    const Pose3 T_10 = T_cam0_cam1.inverse();
    const Eigen::Matrix3d H =
        intrinsics() * (T_10.rotationMatrix() + T_10.translation() * n.transpose() / d) * intrinsics().inverse();
    right = warp(left, H);
  }
  /// cam0 depth (z) of the plane under a pixel.
  double depthAt(const Eigen::Vector2d& px) const {
    const Eigen::Vector3d r = intrinsics().inverse() * px.homogeneous();
    return d / n.dot(r);
  }
};

TEST(StereoMatcher, TriangulatesAConsistentPairAndMeasuresTheEpipolarDistance) {
  const StereoMatcher m({}, options320(), options320(),
                        Pose3(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                              Eigen::Vector3d(0.2, 0.01, -0.02)));
  const Pose3 T_10 = m.T_cam0_cam1().inverse();
  for (const Eigen::Vector3d& p0 : {Eigen::Vector3d(0.3, -0.2, 3.0), Eigen::Vector3d(-2.0, 1.0, 12.0)}) {
    const Eigen::Vector3d b0 = p0.normalized(), b1 = (T_10 * p0).normalized();
    EXPECT_LT(m.epipolarErrorPx(b0, b1), 1e-9);
    Eigen::Vector3d p;
    ASSERT_TRUE(m.triangulate(b0, b1, &p));
    EXPECT_LT((p - p0).norm(), 1e-9 * p0.norm());
    // A bearing 1/f rad off the plane is 1 px off it.
    const Eigen::Vector3d n = (T_10.translation().cross(T_10.rotationMatrix() * b0)).normalized();
    const Eigen::Vector3d off = (b1 + n / kF).normalized();
    EXPECT_NEAR(m.epipolarErrorPx(b0, off), 1.0, 0.01);
  }
  // Rays that meet behind a camera, and parallel rays, give no point.
  Eigen::Vector3d p;
  const Eigen::Vector3d behind(0.0, 0.0, -5.0);
  EXPECT_FALSE(m.triangulate(Eigen::Vector3d::UnitZ(), (T_10 * behind).normalized(), &p));
  EXPECT_FALSE(m.triangulate(Eigen::Vector3d::UnitZ(), T_10.rotationMatrix() * Eigen::Vector3d::UnitZ(), &p));
}

TEST(StereoMatcher, MatchedDepthsOnASlantedPlaneAreWithinTwoPercent) {
  const Pose3 T = rightOf(0.3);
  const PlaneScene scene(T);
  const StereoMatcher m({}, options320(), options320(), T);
  Features fs = cornersOf(scene.left, options320(), 200, 10.0);
  ASSERT_GT(fs.size(), 100u);
  const StereoMatchStats st = m.match(scene.left, scene.right, &fs);
  EXPECT_EQ(st.candidates, static_cast<int>(fs.size()));
  EXPECT_EQ(st.matched + st.lost + st.rejected_round_trip + st.rejected_epipolar + st.rejected_depth, st.candidates);
  std::vector<double> rel;
  for (const Feature& f : fs) {
    if (!f.cam1) continue;
    Eigen::Vector3d p;
    ASSERT_TRUE(m.triangulate(f.bearing, f.cam1->bearing, &p));
    rel.push_back(std::abs(p.z() - scene.depthAt(f.pixel)) / scene.depthAt(f.pixel));
    EXPECT_NEAR(f.cam1->bearing.norm(), 1.0, 1e-12);
    EXPECT_LT((f.cam1->normalized - f.cam1->bearing.head<2>() / f.cam1->bearing.z()).norm(), 1e-12);
  }
  ASSERT_EQ(static_cast<int>(rel.size()), st.matched);
  std::sort(rel.begin(), rel.end());
  std::cout << "[ measured ] plane at ~4 m, baseline 0.3 m: " << st.matched << " of " << st.candidates
            << " matched (lost " << st.lost << ", round trip " << st.rejected_round_trip << ", epipolar "
            << st.rejected_epipolar << ", depth " << st.rejected_depth << "); depth error median "
            << 100.0 * rel[rel.size() / 2] << "%, max " << 100.0 * rel.back() << "%\n";
  // Features whose point leaves cam1's view (the left edge) cannot match.
  EXPECT_GT(st.matched, st.candidates * 8 / 10);
  EXPECT_LT(rel[rel.size() / 2], 0.005);
  EXPECT_LT(rel[rel.size() * 95 / 100], 0.02);
}

TEST(StereoMatcher, ARigRotatedTwoDegreesAboutXFailsTheEpipolarCheck) {
  const Pose3 T = rightOf(0.3);
  const PlaneScene scene(T);
  Features fs = cornersOf(scene.left, options320(), 200, 10.0);
  const Pose3 wrong = T * Pose3(Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                                Eigen::Vector3d::Zero());
  const StereoMatchStats good = StereoMatcher({}, options320(), options320(), T).match(scene.left, scene.right, &fs);
  const StereoMatchStats bad = StereoMatcher({}, options320(), options320(), wrong).match(scene.left, scene.right, &fs);
  std::cout << "[ measured ] 2 deg about x: " << bad.matched << " of " << bad.candidates << " matched (true rig "
            << good.matched << "), " << bad.rejected_epipolar << " off the epipolar plane\n";
  EXPECT_LT(bad.matched, good.matched / 20);
  EXPECT_GT(bad.rejected_epipolar, bad.candidates / 2);
  // The second call cleared the first one's observations where it refused.
  EXPECT_EQ(std::count_if(fs.begin(), fs.end(), [](const Feature& f) { return f.cam1.has_value(); }), bad.matched);
}

// The simulator's street (textures, depth edges, distortion) rendered by
// both cameras of its stereo rig; the depth image is the truth. A corner
// often sits on a depth edge, where the pixel under it holds either
// surface: a match agrees when a depth of its 3x3 neighbourhood does.
// Compared up to 20 m (a disparity of 5.6 px or more: 5 % of the depth is
// 0.3 px there; farther, LK's tenth of a pixel is more than 5 %).
TEST(StereoMatcher, MatchedDepthsOnARenderedStreetFollowTheDepthImage) {
  sim::SimulationOptions o;
  o.stereo = true;
  o.stereo_baseline_m = 0.3;
  o.scene.level = sim::DynamicLevel::kNone;
  o.scene.duration_s = 10.0;
  const sim::Trajectory traj(o.trajectory);
  const sim::Scene world = sim::buildScene(o.scene, traj);
  const sim::Renderer renderer(o.camera, world, traj, 3);
  const double t = 4.0;
  const Pose3 T_world_body = traj.at(t).T_world_body();
  const sim::RenderedFrame f0 = renderer.render(t, T_world_body * o.T_body_cam, 0);
  const sim::RenderedFrame f1 = renderer.render(t, T_world_body * o.T_body_cam1(), 0, sim::Rng::kImageCam1);
  const Pose3 T_cam0_cam1 = o.T_body_cam.inverse() * o.T_body_cam1();
  const StereoMatcher m({}, o.camera, o.camera, T_cam0_cam1);

  Features fs = cornersOf(f0.image, o.camera, 300, 15.0);
  ASSERT_GT(fs.size(), 150u);
  const StereoMatchStats st = m.match(f0.image, f1.image, &fs);
  int within = 0, compared = 0;
  for (const Feature& f : fs) {
    if (!f.cam1) continue;
    const int x = static_cast<int>(std::lround(f.pixel.x())), y = static_cast<int>(std::lround(f.pixel.y()));
    if (x < 1 || y < 1 || x + 1 >= f0.depth.cols || y + 1 >= f0.depth.rows || f0.depth.at<float>(y, x) <= 0.0f) {
      continue;  // at the edge, or sky
    }
    if (f0.depth.at<float>(y, x) * f.bearing.normalized().z() > 20.0) continue;
    Eigen::Vector3d p;
    ASSERT_TRUE(m.triangulate(f.bearing, f.cam1->bearing, &p));
    bool agrees = false;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const double z = f0.depth.at<float>(y + dy, x + dx) * f.bearing.normalized().z();
        agrees = agrees || std::abs(p.z() - z) < 0.05 * z;
      }
    }
    ++compared;
    within += agrees;
  }
  std::cout << "[ measured ] rendered street, baseline 0.3 m: " << st.matched << " of " << st.candidates
            << " matched (lost " << st.lost << ", round trip " << st.rejected_round_trip << ", epipolar "
            << st.rejected_epipolar << ", depth " << st.rejected_depth << "); " << within << " of " << compared
            << " nearer than 20 m within 5% of the depth image (3x3)\n";
  EXPECT_GT(st.matched, st.candidates * 6 / 10);
  EXPECT_GT(within, compared * 9 / 10);
}

TEST(StereoMatcher, ClearsStaleObservationsWhenNothingMatches) {
  const Pose3 T = rightOf(0.3);
  const PlaneScene scene(T);
  const StereoMatcher m({}, options320(), options320(), T);
  Features fs = cornersOf(scene.left, options320(), 50, 10.0);
  for (Feature& f : fs) f.cam1 = CameraObservation{};
  const cv::Mat flat(scene.left.size(), CV_8UC1, cv::Scalar(100));
  const StereoMatchStats st = m.match(scene.left, flat, &fs);
  EXPECT_EQ(st.matched, 0);
  for (const Feature& f : fs) EXPECT_FALSE(f.cam1.has_value());
  Features none;
  EXPECT_EQ(m.match(scene.left, scene.right, &none).candidates, 0);
}

template <typename F>
std::string invalidArgumentMessage(F&& f) {
  return test::messageOf<InvalidArgumentError>(std::forward<F>(f));
}

TEST(StereoMatcher, BadInputsThrowWithTheirReason) {
  const CameraOptions cam = options320();
  const Pose3 T = rightOf(0.11);
  StereoMatcherOptions even;
  even.window_size = 20;
  EXPECT_NE(invalidArgumentMessage([&] { (void)StereoMatcher(even, cam, cam, T); }).find("stagvio.stereo.window_size"),
            std::string::npos);
  StereoMatcherOptions depths;
  depths.max_depth_m = depths.min_depth_m;
  EXPECT_NE(invalidArgumentMessage([&] { (void)StereoMatcher(depths, cam, cam, T); }).find("stagvio.stereo.max_depth_m"),
            std::string::npos);
  CameraOptions bad_cam = cam;
  bad_cam.fx = -1.0;
  EXPECT_NE(invalidArgumentMessage([&] { (void)StereoMatcher({}, cam, bad_cam, T); }).find("cam1"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { (void)StereoMatcher({}, bad_cam, cam, T); }).find("cam0"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] {
              (void)StereoMatcher({}, cam, cam, Pose3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(NAN, 0, 0)));
            }).find("finite"),
            std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { (void)StereoMatcher({}, cam, cam, rightOf(0.0005)); }).find("baseline"),
            std::string::npos);

  const StereoMatcher m({}, cam, cam, T);
  const cv::Mat ok(240, 320, CV_8UC1, cv::Scalar(0));
  Features fs(1);
  EXPECT_NE(invalidArgumentMessage([&] { m.match(ok, ok, nullptr); }).find("features"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { m.match(ok, cv::Mat(), &fs); }).find("image_cam1"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { m.match(cv::Mat(), ok, &fs); }).find("image_cam0"), std::string::npos);
  EXPECT_NE(invalidArgumentMessage([&] { m.match(ok, cv::Mat(240, 320, CV_8UC3), &fs); }).find("image_cam1"),
            std::string::npos);
  const std::string size = invalidArgumentMessage([&] { m.match(ok, cv::Mat(240, 321, CV_8UC1), &fs); });
  EXPECT_NE(size.find("320x240"), std::string::npos) << size;
  EXPECT_NE(size.find("321x240"), std::string::npos) << size;
}

}  // namespace
}  // namespace stagvio::frontend
