#include <gtest/gtest.h>

#include <algorithm>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "stagvio/pipeline/config.hpp"
#include "support/config_errors.hpp"

namespace stagvio {
namespace {

// A VINS-Mono EuRoC camera config (fields as VINS-Mono ships them).
const char* kVinsMono = R"(%YAML:1.0
imu_topic: "/imu0"
image_topic: "/cam0/image_raw"
output_path: "/tmp/"
model_type: PINHOLE
camera_name: camera
image_width: 752
image_height: 480
distortion_parameters:
   k1: -2.917e-01
   k2: 8.228e-02
   p1: 5.333e-05
   p2: -1.578e-04
projection_parameters:
   fx: 4.616e+02
   fy: 4.603e+02
   cx: 3.630e+02
   cy: 2.481e+02
estimate_extrinsic: 0
extrinsicRotation: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [0.0148655429818, -0.999880929698, 0.00414029679422,
           0.999557249008, 0.0149672133247, 0.025715529948,
           -0.0257744366974, 0.00375618835797, 0.999660727178]
extrinsicTranslation: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [-0.0216401454975,-0.064676986768, 0.00981073058949]
max_cnt: 150
min_dist: 30
freq: 10
F_threshold: 1.0
show_track: 1
equalize: 1
fisheye: 0
acc_n: 0.08
gyr_n: 0.004
acc_w: 0.00004
gyr_w: 2.0e-6
g_norm: 9.81007
td: 0.0
)";

std::string withStagvio(const std::string& stagvio_section) { return std::string(kVinsMono) + stagvio_section; }

std::string errorOf(const std::string& yaml) { return test::configErrorOf(yaml, "test.yaml"); }

TEST(Config, ReadsAVinsMonoConfigUnchanged) {
  const Config c = parseConfig(kVinsMono, "euroc.yaml");
  EXPECT_EQ(c.camera.model_type, "PINHOLE");
  EXPECT_EQ(c.camera.image_width, 752);
  EXPECT_DOUBLE_EQ(c.camera.fx, 461.6);
  EXPECT_DOUBLE_EQ(c.camera.distortion[0], -0.2917);
  EXPECT_DOUBLE_EQ(c.camera.distortion[3], -1.578e-04);
  EXPECT_NEAR(c.T_body_cam.rotationMatrix()(0, 1), -0.999880929698, 1e-6);
  EXPECT_DOUBLE_EQ(c.T_body_cam.translation().y(), -0.064676986768);
  EXPECT_DOUBLE_EQ(c.imu.gyr_w, 2.0e-6);
  EXPECT_EQ(c.vins_redistributor.max_features, 150);
  EXPECT_DOUBLE_EQ(c.vins_redistributor.min_distance_px, 30.0);
  EXPECT_EQ(c.detector_type, "none");  // defaults when there is no stagvio section
}

TEST(Config, CalibrationLeftOutIsSaidAndHalfOfItIsAnError) {
  const Config full = parseConfig(kVinsMono, "test.yaml");
  EXPECT_TRUE(full.warnings.empty()) << full.warnings.front();
  // Every IMU noise key deleted: the defaults, said.
  std::string yaml = kVinsMono;
  for (const char* k : {"acc_n: 0.08\n", "gyr_n: 0.004\n", "acc_w: 0.00004\n", "gyr_w: 2.0e-6\n", "g_norm: 9.81007\n"}) {
    yaml.erase(yaml.find(k), std::string(k).size());
  }
  Config c = parseConfig(yaml, "test.yaml");
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].find("the IMU noise is not given"), std::string::npos) << c.warnings[0];
  // Some of it deleted (or misspelt): an error naming what is missing.
  yaml = kVinsMono;
  yaml.replace(yaml.find("acc_n:"), 6, "acc_nn:");
  std::string e = errorOf(yaml);
  EXPECT_NE(e.find("key 'acc_n': missing: the IMU noise needs acc_n, gyr_n, acc_w, gyr_w and g_norm (missing: acc_n)"),
            std::string::npos)
      << e;
  // A misspelt optional VINS key: a "did you mean" warning.
  c = parseConfig(std::string(kVinsMono) + "F_treshold: 2.0\n", "test.yaml");
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_EQ(c.warnings[0], "unknown key 'F_treshold' ignored; did you mean 'F_threshold'?");
  // Other VINS tools' keys pass without a word.
  EXPECT_TRUE(parseConfig(std::string(kVinsMono) + "pose_graph_save_path: /tmp/pg\n", "test.yaml").warnings.empty());
  // The extrinsic: one half is an error, none a warning.
  yaml = kVinsMono;
  const auto t0 = yaml.find("extrinsicTranslation:");
  yaml.erase(t0, yaml.find("max_cnt:") - t0);
  e = errorOf(yaml);
  EXPECT_NE(e.find("key 'extrinsicTranslation': missing: the extrinsic needs both"), std::string::npos) << e;
  const auto r0 = yaml.find("extrinsicRotation:");
  yaml.erase(r0, yaml.find("max_cnt:") - r0);
  c = parseConfig(yaml, "test.yaml");
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].find("the camera-IMU extrinsic is not given"), std::string::npos) << c.warnings[0];
}

TEST(Config, YamlAnchorsAreNamedAsUnsupported) {
  // A merge key in a map: OpenCV's parser fails on it (an indentation error).
  std::string e = errorOf("%YAML:1.0\nbase: &b\n   fx: 1.0\nprojection_parameters:\n   <<: *b\n   cx: 3.0\n");
  EXPECT_NE(e.find("YAML anchors and aliases (&name, *name, <<:) are not supported"), std::string::npos) << e;
  // An anchored scalar: OpenCV reads it as a string.
  std::string yaml = kVinsMono;
  yaml.replace(yaml.find("acc_n: 0.08"), 11, "acc_n: &a 0.08");
  e = errorOf(yaml);
  EXPECT_NE(e.find("key 'acc_n': expected a number (got '&a 0.08': YAML anchors and aliases are not supported"),
            std::string::npos)
      << e;
}

TEST(Config, DuplicateKeysAreErrorsNamingBothLines) {
  std::string yaml = kVinsMono;
  yaml += "g_norm: 9.7\n";
  const std::size_t first = std::count(yaml.begin(), yaml.begin() + yaml.find("g_norm:"), '\n') + 1;
  const std::size_t second = std::count(yaml.begin(), yaml.end(), '\n');
  std::string e = errorOf(yaml);
  EXPECT_NE(e.find("key 'g_norm' is given twice (lines " + std::to_string(first) + " and " + std::to_string(second) +
                   ")"),
            std::string::npos)
      << e;
  // Nested: named by its path. Equal keys in sibling maps are not duplicates.
  e = errorOf(withStagvio("stagvio:\n  segmenter:\n    type: box\n  detector:\n    type: none\n    type: replay\n"));
  EXPECT_NE(e.find("key 'stagvio.detector.type' is given twice"), std::string::npos) << e;
  EXPECT_NO_THROW(parseConfig(withStagvio("stagvio:\n  prompt_tracker:\n    passthrough:\n      min_score: 0.2\n"
                                          "    adaptive_kalman:\n      min_score: 0.2\n"),
                              "test.yaml"));
}

TEST(Config, ImplausibleImuNoiseDistortionGapsAndConflictingExtrinsicsAreErrors) {
  const auto edited = [](const std::string& from, const std::string& to) {
    std::string yaml = kVinsMono;
    const auto at = yaml.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return yaml.replace(at, from.size(), to);
  };
  std::string e = errorOf(edited("acc_n: 0.08", "acc_n: 1.0e6"));
  EXPECT_NE(e.find("key 'acc_n': must be in [1e-6, 10]"), std::string::npos) << e;
  e = errorOf(edited("gyr_w: 2.0e-6", "gyr_w: 1.0e-30"));
  EXPECT_NE(e.find("key 'gyr_w': must be in [1e-10, 1]"), std::string::npos) << e;
  e = errorOf(edited("   p2: -1.578e-04\n", ""));
  EXPECT_NE(e.find("key 'distortion_parameters.p2': missing"), std::string::npos) << e;
  e = errorOf(edited("   p2: -1.578e-04\n", "   p2: -1.578e-04\n   k3: 0.5\n"));
  EXPECT_NE(e.find("distortion_parameters.k3"), std::string::npos) << e;
  // The whole block left out: no distortion, said as a calibration default.
  {
    std::string yaml = kVinsMono;
    const auto d0 = yaml.find("distortion_parameters:");
    yaml.erase(d0, yaml.find("projection_parameters:") - d0);
    const Config c = parseConfig(yaml, "test.yaml");
    ASSERT_EQ(c.warnings.size(), 1u);
    EXPECT_NE(c.warnings[0].find("the distortion is not given"), std::string::npos) << c.warnings[0];
    EXPECT_EQ(c.camera.distortion[0], 0.0);
  }
  e = errorOf(edited("   p2: -1.578e-04", "   p2: 50.0"));
  EXPECT_NE(e.find("key 'distortion_parameters.p2': must be in [-0.1, 0.1]"), std::string::npos) << e;
  // body_T_cam0 beside the VINS pair: they must agree.
  const std::string body = "body_T_cam0: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
                           "   data: [1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n";
  e = errorOf(std::string(kVinsMono) + body);
  EXPECT_NE(e.find("differs from body_T_cam0's"), std::string::npos) << e;
}

TEST(Config, ReadsTheStagvioSection) {
  const Config c = parseConfig(withStagvio(R"(
stagvio:
  prompt_tracker:
    type: passthrough
    passthrough: { min_score: 0.4 }
  segmenter:
    type: box
    box: { margin_px: 6 }
  feature_tracker:
    type: klt
    klt: { window_size: 15, forward_backward_check: false }
  redistributor:
    vins: { quality_level: 0.02 }
  estimator:
    strapdown: { alignment_samples: 100 }
  pipeline: { segment_tentative_prompts: true }
)"),
                               "x.yaml");
  EXPECT_FLOAT_EQ(c.passthrough_prompt_tracker.min_score, 0.4f);
  EXPECT_DOUBLE_EQ(c.box_segmenter.margin_px, 6.0);
  EXPECT_EQ(c.klt_feature_tracker.window_size, 15);
  EXPECT_FALSE(c.klt_feature_tracker.forward_backward_check);
  EXPECT_DOUBLE_EQ(c.vins_redistributor.quality_level, 0.02);
  EXPECT_EQ(c.strapdown_estimator.alignment_samples, 100);
  EXPECT_TRUE(c.pipeline.segment_tentative_prompts);
}

TEST(Config, ErrorsNameTheFileAndTheKey) {
  std::string e = errorOf(withStagvio("stagvio:\n  segmenter:\n    box: { margn_px: 3 }\n"));
  EXPECT_NE(e.find("test.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("stagvio.segmenter.box.margn_px"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;

  e = errorOf(withStagvio("stagvio:\n  feature_tracker:\n    klt: { window_size: big }\n"));
  EXPECT_NE(e.find("stagvio.feature_tracker.klt.window_size"), std::string::npos) << e;
  EXPECT_NE(e.find("integer"), std::string::npos) << e;

  e = errorOf(withStagvio("stagvio:\n  feature_tracker:\n    klt: { window_size: 4 }\n"));
  // The YAML key the user wrote, not the C++ struct.
  EXPECT_NE(e.find("key 'stagvio.feature_tracker.klt.window_size': must be odd"), std::string::npos) << e;

  e = errorOf(withStagvio("stagvio:\n  detectr: { type: none }\n"));
  EXPECT_NE(e.find("stagvio.detectr"), std::string::npos) << e;

  std::string yaml = kVinsMono;
  yaml.replace(yaml.find("fx: 4.616e+02"), 13, "fx: -4.0");
  e = errorOf(yaml);
  // The YAML key, not the C++ field (CameraOptions.fx).
  EXPECT_NE(e.find("key 'projection_parameters.fx': must be > 0 px (got -4)"), std::string::npos) << e;

  yaml = kVinsMono;
  yaml.replace(yaml.find("k1: -2.917e-01"), 14, "k1: .nan");
  e = errorOf(yaml);
  EXPECT_NE(e.find("key 'distortion_parameters.k1': must be finite"), std::string::npos) << e;

  // Implausible calibrations, at load and at their key: k1 a million times
  // too large, a lever arm in millimetres.
  yaml = kVinsMono;
  yaml.replace(yaml.find("k1: -2.917e-01"), 14, "k1: 1.0e+06");
  e = errorOf(yaml);
  EXPECT_NE(e.find("key 'distortion_parameters.k1': must move the image corners by less than 5x"),
            std::string::npos)
      << e;
  yaml = kVinsMono;
  yaml.replace(yaml.find("[-0.0216401454975,"), 18, "[-21.6401454975,");
  e = errorOf(yaml);
  EXPECT_NE(e.find("key 'extrinsicTranslation': a camera-IMU lever arm of 21.64"), std::string::npos) << e;

  yaml = kVinsMono;
  yaml.replace(yaml.find("acc_n: "), 7, "acc_n: -");
  e = errorOf(yaml);
  EXPECT_NE(e.find("key 'acc_n': must be > 0"), std::string::npos) << e;
  EXPECT_EQ(e.find("ImuNoiseOptions"), std::string::npos) << e;

  yaml = kVinsMono;
  yaml.replace(yaml.find("data: [0.0148655429818"), 22, "data: [3.0148655429818");
  e = errorOf(yaml);
  EXPECT_NE(e.find("extrinsicRotation"), std::string::npos) << e;

  yaml = kVinsMono;
  yaml.replace(yaml.find("max_cnt: 150"), 12, "max_cnt: 3e9");
  e = errorOf(yaml);
  EXPECT_NE(e.find("max_cnt"), std::string::npos) << e;
  EXPECT_NE(e.find("integer"), std::string::npos) << e;

  e = errorOf("%YAML:1.0\nbody_T_cam0: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
              "   data: [0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 1]\n");
  EXPECT_NE(e.find("body_T_cam0"), std::string::npos) << e;
  EXPECT_NE(e.find("rigid"), std::string::npos) << e;

  e = errorOf("%YAML:1.0\nimage_width: [1, 2\n");
  EXPECT_NE(e.find("test.yaml"), std::string::npos) << e;
}

TEST(Config, MissingFileIsAConfigErrorNamingIt) {
  try {
    (void)loadConfig("/nonexistent/stagvio.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/stagvio.yaml"), std::string::npos);
  }
}

TEST(Config, ReadsVinsFusionCameraFileAndBodyTCam) {
  const auto dir = std::filesystem::temp_directory_path() / ("stagvio_cfg_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    std::ofstream cam(dir / "cam0_fisheye.yaml");
    cam << "%YAML:1.0\nmodel_type: KANNALA_BRANDT\ncamera_name: camera\nimage_width: 640\nimage_height: 480\n"
           "projection_parameters:\n   k2: 0.01\n   k3: -0.002\n   k4: 0.0003\n   k5: -0.00001\n"
           "   mu: 190.0\n   mv: 191.0\n   u0: 320.0\n   v0: 240.0\n";
    std::ofstream main(dir / "main.yaml");
    main << "%YAML:1.0\ncam0_calib: \"cam0_fisheye.yaml\"\nbody_T_cam0: !!opencv-matrix\n   rows: 4\n"
            "   cols: 4\n   dt: d\n   data: [0, 0, 1, 0.1,  1, 0, 0, 0.2,  0, 1, 0, 0.3,  0, 0, 0, 1]\n"
            "acc_n: 0.2\ngyr_n: 0.05\nacc_w: 0.02\ngyr_w: 4.0e-5\ng_norm: 9.81007\n";
  }
  const Config c = loadConfig((dir / "main.yaml").string());
  EXPECT_EQ(c.camera.model_type, "KANNALA_BRANDT");
  EXPECT_DOUBLE_EQ(c.camera.fy, 191.0);
  EXPECT_DOUBLE_EQ(c.camera.distortion[3], -0.00001);
  EXPECT_DOUBLE_EQ(c.T_body_cam.translation().z(), 0.3);
  EXPECT_TRUE(c.T_body_cam.rotationMatrix().isApprox((Eigen::Matrix3d() << 0, 0, 1, 1, 0, 0, 0, 1, 0).finished()));
  EXPECT_DOUBLE_EQ(c.imu.acc_n, 0.2);
  std::filesystem::remove_all(dir);
}

TEST(Config, ShippedConfigsLoad) {
  const char* dir = std::getenv("STAGVIO_SOURCE_DIR");
  if (dir == nullptr) GTEST_SKIP() << "STAGVIO_SOURCE_DIR not set (ctest sets it)";
  int loaded = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::path(dir) / "config")) {
    if (entry.path().extension() != ".yaml") continue;
    // Camera-only files referenced by cam0_calib are checked through their parents.
    if (entry.path().filename().string().rfind("cam", 0) == 0) continue;
    EXPECT_NO_THROW((void)loadConfig(entry.path().string())) << entry.path();
    ++loaded;
  }
  EXPECT_GT(loaded, 0);
}

}  // namespace
}  // namespace stagvio
