// A stereo Pipeline / AsyncPipeline: the matcher built from a Config, cam1
// observations on the estimator's features of a rendered stereo drive, the
// checks of the right image and the counted mono fallbacks.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <vector>

#include "stagvio/pipeline/async_pipeline.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "stagvio/sim/imu_simulator.hpp"
#include "stagvio/sim/renderer.hpp"
#include "stagvio/sim/rng.hpp"
#include "stagvio/sim/scene.hpp"
#include "stagvio/sim/simulation.hpp"
#include "stagvio/sim/trajectory.hpp"
#include "support/test_util.hpp"

namespace stagvio {
namespace {

constexpr int kW = 320, kH = 240;
constexpr Timestamp kFrameNs = 50'000'000;
constexpr double kBaseline = 0.1;
constexpr int kDisparity = 8;  // px: a fronto-parallel plane at f b / 8 = 2.5 m

// The cell of diagnostics.csv's column `name` in `d`'s row (no quoted cells here).
std::string csvCell(const FrameDiagnostics& d, const std::string& name) {
  const auto split = [](const std::string& line) {
    std::vector<std::string> cells(1);
    for (const char ch : line) {
      if (ch == ',') cells.emplace_back();
      else cells.back() += ch;
    }
    return cells;
  };
  const std::vector<std::string> header = split(diagnosticsCsvHeader()), row = split(toCsvRow(d));
  EXPECT_EQ(header.size(), row.size());
  const auto it = std::find(header.begin(), header.end(), name);
  if (it == header.end() || row.size() != header.size()) return "(no column " + name + ")";
  return row[static_cast<std::size_t>(it - header.begin())];
}

int withCam1(const Features& fs) {
  return static_cast<int>(std::count_if(fs.begin(), fs.end(), [](const Feature& f) { return f.cam1.has_value(); }));
}

// A rectified rig looking at a textured plane: the right image is the left
// one shifted by the disparity.
Config planeRigConfig(bool stereo) {
  Config c;
  c.camera = test::centredPinhole(kW, kH, 200.0);
  c.estimator_type = "strapdown";
  c.redistributor_type = "vins";
  if (stereo) c.cam1 = SecondCameraConfig{c.camera, c.T_body_cam * Pose3(Eigen::Quaterniond::Identity(),
                                                                         Eigen::Vector3d(kBaseline, 0, 0))};
  return c;
}

ImageFrame planeFrame(int i, bool right = true) {
  const cv::Mat left = test::shifted(test::texturedImage({kW, kH}, 31), i, 0);
  return {1'000'000'000LL + i * kFrameNs, static_cast<std::uint64_t>(i), left,
          right ? test::shifted(left, -kDisparity, 0) : cv::Mat()};
}

TEST(StereoPipeline, FromConfigBuildsTheMatcherFromTheExtrinsicsAndStaysMonoWithoutCam1) {
  Config c = planeRigConfig(true);
  c.T_body_cam = sim::defaultBodyTCam();
  c.cam1->T_body_cam = c.T_body_cam * Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(kBaseline, 0, 0));
  c.stereo.max_epipolar_error_px = 0.8;
  const Pipeline p = Pipeline::fromConfig(c);
  ASSERT_NE(p.stereoMatcher(), nullptr);
  EXPECT_LT((p.stereoMatcher()->T_cam0_cam1().translation() - Eigen::Vector3d(kBaseline, 0, 0)).norm(), 1e-12);
  EXPECT_LT(Pose3::rotationDistance(p.stereoMatcher()->T_cam0_cam1(), Pose3()), 1e-12);
  EXPECT_EQ(p.stereoMatcher()->options().max_epipolar_error_px, 0.8);
  EXPECT_EQ(Pipeline::fromConfig(planeRigConfig(false)).stereoMatcher(), nullptr);

  // The rig's faults are the config's.
  c.cam1->T_body_cam = c.T_body_cam;
  const std::string no_baseline = test::messageOf<ConfigError>([&] { (void)Pipeline::fromConfig(c); });
  EXPECT_NE(no_baseline.find("baseline"), std::string::npos) << no_baseline;
  // A matcher whose cam0 is another camera than the Pipeline's.
  Config other = planeRigConfig(true);
  PipelineStages s = makeStages(other);
  CameraOptions wider = other.camera;
  wider.image_width = 2 * kW;
  const std::string other_camera =
      test::messageOf<InvalidArgumentError>([&] { (void)Pipeline(wider, other.pipeline, std::move(s)); });
  EXPECT_NE(other_camera.find("stereo matcher's cam0"), std::string::npos) << other_camera;
}

// Both modes: the right image's checks, and the mono fallbacks counted.
class StereoInputs : public ::testing::TestWithParam<bool> {
 protected:
  std::unique_ptr<IPipeline> make(bool stereo) {
    Pipeline p = Pipeline::fromConfig(planeRigConfig(stereo));
    std::unique_ptr<IPipeline> out;
    if (GetParam()) {
      out = std::make_unique<AsyncPipeline>(std::move(p));
    } else {
      out = std::make_unique<Pipeline>(std::move(p));
    }
    out->setOutputCallback([this](const PipelineOutput& o) { outputs.push_back(o); });
    return out;
  }
  std::vector<PipelineOutput> outputs;
};

TEST_P(StereoInputs, TheRightImageIsCheckedLikeTheLeftAndAMissingOneFallsBackToMono) {
  std::unique_ptr<IPipeline> p = make(true);
  ASSERT_TRUE(p->onImage(planeFrame(0)).ok());
  ImageFrame color = planeFrame(1);
  cv::cvtColor(color.image_cam1, color.image_cam1, cv::COLOR_GRAY2BGR);
  Status s = p->onImage(color);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("image_cam1"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("CV_8UC1"), std::string::npos) << s.message();
  ImageFrame small = planeFrame(1);
  small.image_cam1 = cv::Mat(100, 120, CV_8UC1, cv::Scalar(0));
  s = p->onImage(small);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("image_cam1 at t=1050000000 ns is 120x100, cam1 is 320x240"), std::string::npos)
      << s.message();
  ASSERT_TRUE(p->onImage(planeFrame(1)).ok()) << "a rejected frame leaves the state unchanged";
  ASSERT_TRUE(p->onImage(planeFrame(2, /*right=*/false)).ok());
  ASSERT_TRUE(p->onImage(planeFrame(3)).ok());
  ASSERT_TRUE(p->finish().ok());
  const PipelineStats st = p->stats();
  EXPECT_EQ(st.images_accepted, 4u);
  EXPECT_EQ(st.images_rejected, 2u);
  EXPECT_EQ(st.stereo_frames_mono, 1u);
  EXPECT_EQ(st.images_cam1_ignored, 0u);
  ASSERT_EQ(outputs.size(), 4u);
  for (const PipelineOutput& o : outputs) {
    const FrameDiagnostics& d = o.diagnostics;
    EXPECT_EQ(d.features_stereo, withCam1(o.features)) << o.seq;
    if (o.seq == 2) {
      EXPECT_FALSE(d.stereo_matched);
      EXPECT_EQ(withCam1(o.features), 0);
      continue;
    }
    EXPECT_TRUE(d.stereo_matched) << o.seq;
    EXPECT_GT(d.timings.stereo_ms, 0.0) << o.seq;
    EXPECT_GT(d.features_total, 30) << o.seq;
    // Only the features within kDisparity of the left edge are out of cam1's view.
    EXPECT_GT(d.features_stereo, d.features_total * 8 / 10) << o.seq;
    // At the disparity, but for a few (LK on the blurred texture's sharp
    // edges, and a point out of cam1's view matched at its border).
    int at_disparity = 0;
    for (const Feature& f : o.features) {
      if (f.cam1) at_disparity += (f.cam1->pixel - f.pixel + Eigen::Vector2d(kDisparity, 0)).norm() < 0.3;
    }
    EXPECT_GE(at_disparity, d.features_stereo * 9 / 10) << o.seq;
  }
  // diagnostics.csv: the stereo cells of a mono frame are empty.
  EXPECT_EQ(csvCell(outputs[2].diagnostics, "features_stereo"), "");
  EXPECT_EQ(csvCell(outputs[2].diagnostics, "stereo_ms"), "");
  EXPECT_EQ(csvCell(outputs[3].diagnostics, "features_stereo"), std::to_string(outputs[3].diagnostics.features_stereo));
  EXPECT_GT(std::stod(csvCell(outputs[3].diagnostics, "stereo_ms")), 0.0);
}

TEST_P(StereoInputs, AMonoPipelineIgnoresARightImageAndCountsIt) {
  std::unique_ptr<IPipeline> p = make(false);
  ImageFrame odd = planeFrame(0);
  odd.image_cam1 = cv::Mat(10, 10, CV_8UC3);  // not even looked at
  ASSERT_TRUE(p->onImage(odd).ok());
  ASSERT_TRUE(p->onImage(planeFrame(1)).ok());
  ASSERT_TRUE(p->onImage(planeFrame(2, /*right=*/false)).ok());
  ASSERT_TRUE(p->finish().ok());
  EXPECT_EQ(p->stats().images_cam1_ignored, 2u);
  EXPECT_EQ(p->stats().stereo_frames_mono, 0u);
  ASSERT_EQ(outputs.size(), 3u);
  for (const PipelineOutput& o : outputs) {
    EXPECT_FALSE(o.diagnostics.stereo_matched);
    EXPECT_EQ(o.diagnostics.timings.stereo_ms, 0.0);
    EXPECT_EQ(withCam1(o.features), 0);
  }
}

INSTANTIATE_TEST_SUITE_P(SyncAndAsync, StereoInputs, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& i) { return i.param ? "async" : "sync"; });

// The simulator's stereo rig on a drive with traffic (rendered in memory,
// a quarter-size camera): most features the estimator receives have a cam1
// observation, at the pixel where the rendered depth puts their point in cam1.
TEST(StereoPipeline, MostFeaturesOfARenderedStereoDriveHaveACam1Observation) {
  sim::SimulationOptions o;
  o.stereo = true;
  o.camera.image_width = 376;
  o.camera.image_height = 240;
  o.camera.fx = o.camera.fy = 188.0;
  o.camera.cx = 188.0;
  o.camera.cy = 120.0;
  o.scene.level = sim::DynamicLevel::kMid;
  o.scene.duration_s = 10.0;
  const sim::Trajectory traj(o.trajectory);
  const sim::Scene world = sim::buildScene(o.scene, traj);
  const sim::Renderer renderer(o.camera, world, traj, 5);

  Config c;
  c.camera = o.camera;
  c.T_body_cam = o.T_body_cam;
  c.cam1 = SecondCameraConfig{o.camera, o.T_body_cam1()};
  c.estimator_type = "strapdown";
  Pipeline p = Pipeline::fromConfig(c);
  std::vector<PipelineOutput> outputs;
  p.setOutputCallback([&](const PipelineOutput& out) { outputs.push_back(out); });
  std::vector<cv::Mat> depths;
  const Pose3 T_cam1_cam0 = (o.T_body_cam.inverse() * o.T_body_cam1()).inverse();
  const auto cam1 = makeCamera(o.camera);
  Timestamp imu_t = 0;
  const int frames = 12;
  for (int i = 0; i < frames; ++i) {
    const double t = 2.0 + 0.05 * i;
    const Timestamp stamp = fromSeconds(t);
    for (; imu_t <= stamp; imu_t += 5'000'000) {
      ASSERT_TRUE(p.onImu(sim::ImuSimulator::ideal(traj.at(toSeconds(imu_t)), imu_t, o.imu.gravity)).ok());
    }
    const Pose3 T_world_body = traj.at(t).T_world_body();
    const sim::RenderedFrame f0 = renderer.render(t, T_world_body * o.T_body_cam, static_cast<std::uint64_t>(i));
    const sim::RenderedFrame f1 = renderer.render(t, T_world_body * o.T_body_cam1(), static_cast<std::uint64_t>(i),
                                                  sim::Rng::kImageCam1);
    depths.push_back(f0.depth);
    ASSERT_TRUE(p.onImage({stamp, static_cast<std::uint64_t>(i), f0.image, f1.image}).ok());
  }
  ASSERT_EQ(outputs.size(), static_cast<std::size_t>(frames));
  int features = 0, stereo = 0, checked = 0, near = 0;
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    const PipelineOutput& out = outputs[k];
    EXPECT_TRUE(out.diagnostics.stereo_matched);
    EXPECT_EQ(out.diagnostics.features_stereo, withCam1(out.features));
    features += out.diagnostics.features_total;
    stereo += out.diagnostics.features_stereo;
    for (const Feature& f : out.features) {
      if (!f.cam1) continue;
      const float range = depths[k].at<float>(static_cast<int>(std::lround(f.pixel.y())),
                                              static_cast<int>(std::lround(f.pixel.x())));
      Eigen::Vector2d px;
      if (range <= 0.0f || !cam1->project(T_cam1_cam0 * (range * f.bearing.normalized()), &px)) continue;
      ++checked;
      near += (px - f.cam1->pixel).norm() < 1.0;
    }
  }
  std::cout << "[ measured ] rendered stereo drive: " << stereo << " of " << features
            << " features with a cam1 observation; " << near << " of " << checked
            << " within 1 px of the depth image's projection\n";
  EXPECT_GT(stereo, features * 7 / 10);
  EXPECT_GT(near, checked * 85 / 100);
}

}  // namespace
}  // namespace stagvio
