// The stereo rig's configuration: VINS-Fusion's num_of_cam, cam1_calib and
// body_T_cam1, the stagvio.stereo section, and the shipped/simulated stereo configs.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "stagvio/pipeline/config.hpp"
#include "stagvio/sim/simulation.hpp"
#include "support/config_errors.hpp"
#include "support/test_util.hpp"
#include "support/tiny_sequence.hpp"

namespace stagvio {
namespace {

namespace fs = std::filesystem;

constexpr const char* kCam1File =
    "%YAML:1.0\nmodel_type: PINHOLE\ncamera_name: cam1\nimage_width: 640\nimage_height: 400\n"
    "distortion_parameters: { k1: -0.1, k2: 0.01, p1: 0.0, p2: 0.0 }\n"
    "projection_parameters: { fx: 320.5, fy: 321.0, cx: 319.0, cy: 201.0 }\n";

std::string matrix(const char* key, double tx) {
  return std::string(key) + ": !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [1, 0, 0, " +
         std::to_string(tx) + ",  0, 1, 0, 0.02,  0, 0, 1, 0,  0, 0, 0, 1]\n";
}

// A cam0 inline (640x400) at x = 0.05 m; `extra` adds the stereo keys.
std::string mainYaml(const std::string& extra) {
  return "%YAML:1.0\nmodel_type: PINHOLE\nimage_width: 640\nimage_height: 400\n"
         "projection_parameters: { fx: 320.0, fy: 320.0, cx: 320.0, cy: 200.0 }\n" +
         matrix("body_T_cam0", 0.05) + "acc_n: 0.2\ngyr_n: 0.05\nacc_w: 0.02\ngyr_w: 4.0e-5\ng_norm: 9.81007\n" + extra;
}

class StereoConfig : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::freshTempDir("cfg_stereo");
    std::ofstream(dir_ / "cam1.yaml") << kCam1File;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // `yaml` as dir/main.yaml (next to cam1.yaml).
  std::string write(const std::string& yaml) {
    std::ofstream(dir_ / "main.yaml") << yaml;
    return (dir_ / "main.yaml").string();
  }
  Config load(const std::string& yaml) { return loadConfig(write(yaml)); }
  std::string errorOf(const std::string& yaml) { return test::configFileErrorOf(write(yaml)); }

  fs::path dir_;
};

TEST_F(StereoConfig, NumOfCamTwoReadsCam1FromItsFileAndBodyTCam1) {
  const Config c = load(mainYaml("num_of_cam: 2\ncam1_calib: cam1.yaml\n" + matrix("body_T_cam1", 0.15) +
                                 "stagvio:\n  stereo: { window_size: 15, max_depth_m: 40.0 }\n"));
  ASSERT_TRUE(c.cam1.has_value());
  EXPECT_EQ(c.cam1->camera.image_width, 640);
  EXPECT_EQ(c.cam1->camera.image_height, 400);
  EXPECT_DOUBLE_EQ(c.cam1->camera.fx, 320.5);
  EXPECT_DOUBLE_EQ(c.cam1->camera.cy, 201.0);
  EXPECT_DOUBLE_EQ(c.cam1->camera.distortion[0], -0.1);
  EXPECT_DOUBLE_EQ(c.cam1->T_body_cam.translation().x(), 0.15);
  EXPECT_DOUBLE_EQ(c.T_body_cam.translation().x(), 0.05);  // cam0 unchanged by cam1's keys
  EXPECT_DOUBLE_EQ(c.camera.fx, 320.0);
  EXPECT_EQ(c.stereo.window_size, 15);
  EXPECT_DOUBLE_EQ(c.stereo.max_depth_m, 40.0);
  EXPECT_DOUBLE_EQ(c.stereo.min_depth_m, frontend::StereoMatcherOptions().min_depth_m);
}

TEST_F(StereoConfig, MonoConfigsHaveNoCam1AndIgnoreVinsFusionsLeftoverCam1Calib) {
  EXPECT_FALSE(load(mainYaml("")).cam1.has_value());
  EXPECT_FALSE(load(mainYaml("num_of_cam: 1\n")).cam1.has_value());
  // VINS-Fusion's own mono configs keep cam1_calib (to a file that may not
  // exist) and image1_topic: ignored with one camera.
  const Config c = load(mainYaml("num_of_cam: 1\ncam1_calib: no_such_file.yaml\nimage1_topic: /cam1/image_raw\n"));
  EXPECT_FALSE(c.cam1.has_value());
}

TEST_F(StereoConfig, BadStereoKeysAreErrorsNamingTheKey) {
  const std::string cam1 = "cam1_calib: cam1.yaml\n";
  const std::string T1 = matrix("body_T_cam1", 0.15);
  struct Case {
    std::string extra, key, what;
  };
  const Case cases[] = {
      {"num_of_cam: 2\n" + T1, "key 'cam1_calib'", "missing"},
      {"num_of_cam: 2\n" + cam1, "key 'body_T_cam1'", "missing"},
      {"num_of_cam: 3\n" + cam1 + T1, "key 'num_of_cam'", "expected 1 (mono) or 2 (stereo), got 3"},
      {"num_of_cam: 0\n", "key 'num_of_cam'", "got 0"},
      {"num_of_cam: two\n", "key 'num_of_cam'", "integer"},
      {"num_of_cam: 1\n" + cam1 + T1, "key 'body_T_cam1'", "given but num_of_cam is 1"},
      {cam1 + T1, "key 'body_T_cam1'", "given but num_of_cam is 1"},  // absent num_of_cam is 1
      {"num_of_cam: 2\ncam1_calib: missing.yaml\n" + T1, "missing.yaml", "cannot open"},
      {"num_of_cam: 2\n" + cam1 + matrix("body_T_cam1", 0.05), "body_T_cam0, body_T_cam1", "baseline"},
      {"num_of_cam: 2\n" + cam1 + matrix("body_T_cam1", 0.0505), "body_T_cam0, body_T_cam1", "at least 0.001 m"},
      {"num_of_cam: 2\n" + cam1 +
           "body_T_cam1: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
           "   data: [2, 0, 0, 0.1,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]\n",
       "key 'body_T_cam1'", "rigid"},
      {"num_of_cam: 2\n" + cam1 + T1 + "stagvio:\n  stereo: { window_size: 4 }\n", "key 'stagvio.stereo.window_size'",
       "odd"},
      {"num_of_cam: 2\n" + cam1 + T1 + "stagvio:\n  stereo: { min_depth_m: 5.0, max_depth_m: 2.0 }\n",
       "key 'stagvio.stereo.max_depth_m'", "> min_depth_m"},
      {"num_of_cam: 2\n" + cam1 + T1 + "stagvio:\n  stereo: { window: 21 }\n", "key 'stagvio.stereo.window'",
       "unknown key"},
  };
  for (const Case& k : cases) {
    const std::string e = errorOf(mainYaml(k.extra));
    EXPECT_NE(e.find("main.yaml"), std::string::npos) << k.extra << "\n-> " << e;
    EXPECT_NE(e.find(k.key), std::string::npos) << k.extra << "\n-> " << e;
    EXPECT_NE(e.find(k.what), std::string::npos) << k.extra << "\n-> " << e;
  }
}

TEST_F(StereoConfig, Cam1FileMustHoldAWholeValidCamera) {
  const std::string stereo = "num_of_cam: 2\ncam1_calib: cam1.yaml\n" + matrix("body_T_cam1", 0.15);
  std::ofstream(dir_ / "cam1.yaml") << "%YAML:1.0\ncamera_name: cam1\n";  // no camera key: not the defaults
  std::string e = errorOf(mainYaml(stereo));
  EXPECT_NE(e.find("cam1.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("projection_parameters"), std::string::npos) << e;

  std::string bad = kCam1File;
  bad.replace(bad.find("fx: 320.5"), 9, "fx: -1.0");
  std::ofstream(dir_ / "cam1.yaml") << bad;
  e = errorOf(mainYaml(stereo));
  EXPECT_NE(e.find("cam1.yaml: key 'projection_parameters.fx': must be > 0 px"), std::string::npos) << e;
}

TEST(StereoConfigValidate, NamesCam1sFieldsAndTheStereoOptions) {
  Config c;
  EXPECT_TRUE(c.validate().ok());
  c.cam1 = SecondCameraConfig{c.camera, c.T_body_cam * Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0))};
  EXPECT_TRUE(c.validate().ok()) << c.validate().message();
  Config nan = c;
  nan.cam1->T_body_cam = Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(std::nan(""), 0, 0));
  EXPECT_NE(nan.validate().message().find("body_T_cam1"), std::string::npos) << nan.validate().message();
  Config same = c;
  same.cam1->T_body_cam = c.T_body_cam;
  EXPECT_NE(same.validate().message().find("baseline"), std::string::npos) << same.validate().message();
  Config small = c;
  small.cam1->camera.image_width = 0;
  EXPECT_NE(small.validate().message().find("cam1"), std::string::npos) << small.validate().message();
  Config opts = c;
  opts.stereo.seed_depth_m = 0.0;
  EXPECT_NE(opts.validate().message().find("stagvio.stereo.seed_depth_m"), std::string::npos)
      << opts.validate().message();
}

TEST(StereoConfigDescribe, ListsTheStereoKeys) {
  int keys = 0;
  bool map = false;
  for (const OptionsKeyInfo& k : describeConfig()) {
    map = map || k.key == "stagvio.stereo";
    if (k.key.rfind("stagvio.stereo.", 0) == 0) ++keys;
    if (k.key == "stagvio.stereo.window_size") {
      EXPECT_EQ(k.value, "21");
    }
  }
  EXPECT_TRUE(map);
  EXPECT_EQ(keys, 9);  // every StereoMatcherOptions key
}

// A simulated stereo folder's config.yaml is a stereo rig's; a mono one's is not.
TEST(StereoConfigShipped, SimulatedStereoFolderLoadsAsStereo) {
  const fs::path stereo = test::freshTempDir("cfg_sim_stereo"), mono = test::freshTempDir("cfg_sim_mono");
  test::writeTinySequence(stereo.string(), /*stereo=*/true);
  test::writeTinySequence(mono.string());
  const Config c = loadConfig((stereo / "config.yaml").string());
  ASSERT_TRUE(c.cam1.has_value());
  EXPECT_EQ(c.cam1->camera.image_width, 188);
  EXPECT_EQ(c.cam1->camera.image_height, 120);
  EXPECT_DOUBLE_EQ(c.cam1->camera.fx, c.camera.fx);
  const Pose3 T_cam0_cam1 = c.T_body_cam.inverse() * c.cam1->T_body_cam;
  EXPECT_NEAR(T_cam0_cam1.translation().x(), sim::SimulationOptions().stereo_baseline_m, 1e-9);
  EXPECT_NEAR(T_cam0_cam1.translation().tail<2>().norm(), 0.0, 1e-9);
  EXPECT_FALSE(loadConfig((mono / "config.yaml").string()).cam1.has_value());
  EXPECT_FALSE(fs::exists(mono / "cam1_pinhole.yaml"));
  // A mono run into the stereo folder leaves no stereo rig behind.
  test::writeTinySequence(stereo.string());
  EXPECT_FALSE(loadConfig((stereo / "config.yaml").string()).cam1.has_value());
  EXPECT_FALSE(fs::exists(stereo / "cam1_pinhole.yaml"));
  fs::remove_all(stereo);
  fs::remove_all(mono);
}

TEST(StereoConfigShipped, EurocStereoHasTheEurocBaseline) {
  const Config c = loadConfig(test::sourceDir() + "/config/euroc_stereo.yaml");
  ASSERT_TRUE(c.cam1.has_value());
  EXPECT_DOUBLE_EQ(c.cam1->camera.fx, 457.587);
  EXPECT_DOUBLE_EQ(c.cam1->camera.cx, 379.999);
  EXPECT_DOUBLE_EQ(c.cam1->camera.distortion[0], -0.28368365);
  EXPECT_EQ(c.cam1->camera.image_width, 752);
  EXPECT_DOUBLE_EQ(c.camera.fx, 458.654);
  // EuRoC's rig: cam1 0.110 m along cam0's x axis, rotated by under a degree.
  const Pose3 T_cam0_cam1 = c.T_body_cam.inverse() * c.cam1->T_body_cam;
  EXPECT_NEAR(T_cam0_cam1.translation().norm(), 0.1101, 2e-4);
  EXPECT_NEAR(T_cam0_cam1.translation().x(), 0.1101, 2e-4);
  EXPECT_LT(Pose3::rotationDistance(c.T_body_cam, c.cam1->T_body_cam), 0.02);
  // cam0 and the rest as config/euroc.yaml.
  const Config mono = loadConfig(test::sourceDir() + "/config/euroc.yaml");
  EXPECT_LT(Pose3::translationDistance(c.T_body_cam, mono.T_body_cam), 1e-12);
  EXPECT_LT(Pose3::rotationDistance(c.T_body_cam, mono.T_body_cam), 1e-9);
  EXPECT_DOUBLE_EQ(c.imu.acc_n, mono.imu.acc_n);
  EXPECT_EQ(c.sliding_window_estimator.initialization.alignment_samples,
            mono.sliding_window_estimator.initialization.alignment_samples);
}

}  // namespace
}  // namespace stagvio
