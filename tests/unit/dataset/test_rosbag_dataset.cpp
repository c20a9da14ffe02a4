// ROS 1 bag reader (RosbagDataset), the dataset abstraction (openDataset),
// the stagvio.rosbag config section and the shipped bag configs. The bag
// tests write small bags with the same library and read them back; they are
// compiled only when stagvio has ROS bag support (STAGVIO_TEST_HAVE_ROSBAG).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stagvio/pipeline/config.hpp"
#include "stagvio/dataset/dataset.hpp"
#include "stagvio/dataset/euroc_dataset.hpp"
#include "stagvio/dataset/rosbag_dataset.hpp"
#include "stagvio/segmentation/oracle_segmenter.hpp"
#include "stagvio/sim/simulation.hpp"

#if STAGVIO_TEST_HAVE_ROSBAG
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include "support/ros_messages.hpp"
#endif

#include "support/test_util.hpp"
#include "support/thrown_by.hpp"
#include "support/tiny_sequence.hpp"

namespace stagvio::dataset {
namespace {

namespace fs = std::filesystem;

fs::path tempDir(const std::string& name) { return test::freshTempDir("bag_" + name); }

template <typename E>
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "<no error>";
}

std::string sourceDir() {
  const char* d = std::getenv("STAGVIO_SOURCE_DIR");
  return d != nullptr ? d : test::sourceDir();
}

// ---------------------------------------------------------------------------
// Independent of ROS.

TEST(RosbagDataset, ColorsMapToInstanceIdsInListOrder) {
  cv::Mat bgr(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));          // background (static)
  bgr(cv::Rect(0, 0, 2, 2)).setTo(cv::Scalar(0, 0, 255));      // RGB (255, 0, 0)
  bgr(cv::Rect(3, 1, 3, 3)).setTo(cv::Scalar(255, 128, 0));    // RGB (0, 128, 255)
  bgr.at<cv::Vec3b>(3, 0) = cv::Vec3b(0, 255, 0);               // RGB (0, 255, 0): not listed -> static
  const cv::Mat ids = RosbagDataset::colorsToInstanceIds(bgr, {{0, 128, 255}, {255, 0, 0}});
  ASSERT_EQ(ids.type(), CV_16UC1);
  EXPECT_EQ(ids.at<std::uint16_t>(0, 0), 2);
  EXPECT_EQ(ids.at<std::uint16_t>(1, 1), 2);
  EXPECT_EQ(ids.at<std::uint16_t>(2, 4), 1);
  EXPECT_EQ(ids.at<std::uint16_t>(0, 5), 0);
  EXPECT_EQ(ids.at<std::uint16_t>(3, 0), 0);
  EXPECT_EQ(cv::countNonZero(ids == 1), 9);
  EXPECT_EQ(cv::countNonZero(ids == 2), 4);
}

TEST(RosbagDataset, OptionsValidateNameTheField) {
  RosbagDatasetOptions o;
  EXPECT_TRUE(o.validate().ok());
  o.image_topic.clear();
  EXPECT_NE(o.validate().message().find("RosbagDatasetOptions.image_topic"), std::string::npos);
  o = RosbagDatasetOptions();
  o.accel_topic = "/a";
  o.gyro_topic = "/g";  // imu_topic still set: ambiguous
  EXPECT_NE(o.validate().message().find("imu_topic"), std::string::npos);
  o.imu_topic.clear();
  EXPECT_TRUE(o.validate().ok());
  o.gyro_topic.clear();
  EXPECT_NE(o.validate().message().find("accel_topic"), std::string::npos);
  o = RosbagDatasetOptions();
  o.dynamic_colors = {{0, 256, 0}};
  EXPECT_NE(o.validate().message().find("dynamic_colors"), std::string::npos);
}

TEST(RosbagDataset, ConfigSectionIsParsedAndStrict) {
  const Config c = parseConfig(
      "%YAML:1.0\nimage_width: 752\nimage_height: 480\nprojection_parameters: {fx: 376, fy: 376, cx: 376, cy: 240}\n"
      "stagvio:\n  rosbag:\n    image_topic: /cam/img\n    accel_topic: /acc\n    gyro_topic: /gyr\n"
      "    ground_truth_topic: /gt\n    segmentation_topic: /seg\n    use_header_stamps: false\n"
      "    dynamic_colors: [[1, 2, 3], [250, 0, 7]]\n    segmentation_tolerance: 0.002\n    mono16_scale: 0\n");
  const RosbagDatasetOptions b = rosbagOptions(c);
  EXPECT_EQ(b.image_topic, "/cam/img");
  EXPECT_TRUE(b.imu_topic.empty()) << "split topics replace the default combined IMU topic";
  EXPECT_EQ(b.accel_topic, "/acc");
  EXPECT_EQ(b.gyro_topic, "/gyr");
  EXPECT_EQ(b.ground_truth_topic, "/gt");
  EXPECT_EQ(b.segmentation_topic, "/seg");
  EXPECT_FALSE(b.use_header_stamps);
  ASSERT_EQ(b.dynamic_colors.size(), 2u);
  EXPECT_EQ(b.dynamic_colors[1][0], 250);
  EXPECT_EQ(b.dynamic_colors[1][2], 7);
  EXPECT_EQ(b.segmentation_tolerance, 2000000);
  EXPECT_EQ(b.mono16_scale, 0.0);
  const std::string head =
      "%YAML:1.0\nimage_width: 752\nimage_height: 480\nprojection_parameters: {fx: 376, fy: 376, cx: 376, cy: 240}\n";
  EXPECT_NE(errorOf<ConfigError>([&] { (void)rosbagOptions(parseConfig(head + "stagvio:\n  rosbag: { imu: /x }\n", "t.yaml")); })
                .find("t.yaml: key 'stagvio.rosbag.imu': unknown key"),
            std::string::npos);
  EXPECT_NE(errorOf<ConfigError>(
                [&] { (void)rosbagOptions(parseConfig(head + "stagvio:\n  rosbag: { dynamic_colors: [[1, 2]] }\n", "t.yaml")); })
                .find("stagvio.rosbag.dynamic_colors"),
            std::string::npos);
}

TEST(RosbagDataset, StereoConfigSetsTheSecondTopicFromVinsFusionsImage1Topic) {
  const fs::path d = tempDir("stereo_cfg");
  std::ofstream(d / "cam1.yaml") << "%YAML:1.0\nmodel_type: PINHOLE\nimage_width: 640\nimage_height: 400\n"
                                    "projection_parameters: {fx: 300, fy: 300, cx: 320, cy: 200}\n";
  const std::string head =
      "%YAML:1.0\nimage_width: 752\nimage_height: 480\nprojection_parameters: {fx: 376, fy: 376, cx: 376, cy: 240}\n";
  const std::string stereo = "num_of_cam: 2\ncam1_calib: cam1.yaml\nbody_T_cam1: !!opencv-matrix\n   rows: 4\n"
                             "   cols: 4\n   dt: d\n   data: [1, 0, 0, 0.1,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]\n";
  auto options = [&](const std::string& yaml) {
    std::ofstream(d / "main.yaml") << yaml;
    return rosbagOptions(loadConfig((d / "main.yaml").string()));
  };
  // Mono: no second topic, whatever image1_topic says (VINS-Fusion's mono configs keep it).
  EXPECT_EQ(options(head + "image1_topic: /right\n").image1_topic, "");
  // Stereo: VIODE's /cam1/image_raw by default, cam1's size as the expected size.
  RosbagDatasetOptions b = options(head + stereo);
  EXPECT_EQ(b.image1_topic, "/cam1/image_raw");
  EXPECT_EQ(b.image1_width, 640);
  EXPECT_EQ(b.image1_height, 400);
  EXPECT_EQ(b.stereo_tolerance, kStereoStampTolerance);
  EXPECT_EQ(options(head + stereo + "image1_topic: /right/image\n").image1_topic, "/right/image");
  EXPECT_NE(errorOf<ConfigError>([&] { (void)options(head + stereo + "image1_topic: /cam0/image_raw\n"); })
                .find("key 'image1_topic': is the first camera's topic"),
            std::string::npos);
  EXPECT_NE(errorOf<ConfigError>([&] { (void)options(head + stereo + "image1_topic: \"\"\n"); })
                .find("key 'image1_topic': empty"),
            std::string::npos);
  fs::remove_all(d);
}

TEST(RosbagDataset, ShippedBagConfigsMatchTheDatasets) {
  const Config v = loadConfig(sourceDir() + "/config/viode.yaml");
  EXPECT_EQ(v.camera.model_type, "PINHOLE");
  EXPECT_EQ(v.camera.image_width, 752);
  EXPECT_EQ(v.camera.image_height, 480);
  EXPECT_DOUBLE_EQ(v.camera.fx, 376.0);
  EXPECT_DOUBLE_EQ(v.camera.fy, 376.0);
  EXPECT_DOUBLE_EQ(v.camera.cx, 376.0);
  EXPECT_DOUBLE_EQ(v.camera.cy, 240.0);
  for (double k : v.camera.distortion) EXPECT_EQ(k, 0.0);
  EXPECT_TRUE(v.T_body_cam.rotationMatrix().isApprox((Eigen::Matrix3d() << 0, 0, 1, 1, 0, 0, 0, 1, 0).finished()));
  EXPECT_EQ(v.T_body_cam.translation().norm(), 0.0);
  EXPECT_DOUBLE_EQ(v.imu.acc_n, 0.2);
  EXPECT_DOUBLE_EQ(v.imu.gyr_n, 0.05);
  EXPECT_DOUBLE_EQ(v.imu.acc_w, 0.02);
  EXPECT_DOUBLE_EQ(v.imu.gyr_w, 4e-5);
  EXPECT_DOUBLE_EQ(v.imu.g_norm, 9.81007);
  const RosbagDatasetOptions vb = rosbagOptions(v);
  EXPECT_EQ(vb.image_topic, "/cam0/image_raw");
  EXPECT_EQ(vb.imu_topic, "/imu0");
  EXPECT_EQ(vb.ground_truth_topic, "/odometry");
  EXPECT_EQ(vb.segmentation_topic, "/cam0/segmentation");

  const Config o = loadConfig(sourceDir() + "/config/openloris.yaml");
  EXPECT_EQ(o.camera.image_width, 848);
  EXPECT_EQ(o.camera.image_height, 480);
  EXPECT_DOUBLE_EQ(o.camera.fx, 611.451);
  EXPECT_DOUBLE_EQ(o.camera.fy, 611.486);
  EXPECT_DOUBLE_EQ(o.camera.cx, 433.204);
  EXPECT_DOUBLE_EQ(o.camera.cy, 249.473);
  const RosbagDatasetOptions ob = rosbagOptions(o);
  EXPECT_EQ(ob.image_topic, "/d400/color/image_raw");
  EXPECT_TRUE(ob.imu_topic.empty());
  EXPECT_EQ(ob.accel_topic, "/d400/accel/sample");
  EXPECT_EQ(ob.gyro_topic, "/d400/gyro/sample");
}

TEST(Dataset, OpenDatasetPicksTheReaderByPath) {
  const fs::path d = tempDir("open");
  EXPECT_NE(errorOf<IoError>([&] { (void)openDataset((d / "nope.bag").string(), {}); }).find("nope.bag: no such file"),
            std::string::npos);
  std::ofstream(d / "notes.txt") << "hello\n";
  EXPECT_NE(errorOf<IoError>([&] { (void)openDataset((d / "notes.txt").string(), {}); }).find("not a dataset"),
            std::string::npos);
  // A folder is read as EuRoC/ASL: without mav0/ that reader says so.
  EXPECT_NE(errorOf<IoError>([&] { (void)openDataset(d.string(), {}); }).find("no mav0/"), std::string::npos);
  fs::remove_all(d);
}

TEST(Dataset, EurocFolderThroughTheInterface) {
  const fs::path d = tempDir("euroc_iface");
  test::writeTinySequence(d.string());
  const std::unique_ptr<IDataset> ds = openDataset(d.string(), {});
  ASSERT_GE(ds->imageCount(), 5u);
  EXPECT_FALSE(ds->configPath().empty());
  EXPECT_FALSE(ds->detectionsPath().empty());
  ASSERT_TRUE(ds->hasGroundTruth());
  EXPECT_GT(ds->groundTruth().size(), ds->imageCount());
  // A missing frame throws naming it, and the stream moves on past it.
  auto* euroc = dynamic_cast<EurocDataset*>(ds.get());
  ASSERT_NE(euroc, nullptr);
  fs::remove(euroc->imageEntry(2).path);
  const std::shared_ptr<segmentation::IInstanceImageSource> inst = ds->instanceImages();
  ASSERT_NE(inst, nullptr);
  std::size_t read = 0;
  Timestamp last = -1;
  for (std::size_t i = 0; i < ds->imageCount(); ++i) {
    ImageFrame f;
    if (i == 2) {
      EXPECT_NE(errorOf<IoError>([&] { ds->nextImage(&f); }).find(euroc->imageEntry(2).path), std::string::npos);
      EXPECT_EQ(ds->currentImageName(), euroc->imageEntry(2).path);
      continue;
    }
    ASSERT_TRUE(ds->nextImage(&f));
    EXPECT_EQ(f.seq, i);
    EXPECT_GT(f.stamp, last);
    last = f.stamp;
    EXPECT_EQ(ds->currentImageName(), euroc->imageEntry(i).path);
    EXPECT_EQ(inst->instanceImage(f).type(), CV_16UC1);
    ++read;
  }
  ImageFrame f;
  EXPECT_FALSE(ds->nextImage(&f));
  EXPECT_EQ(read, ds->imageCount() - 1);
  // The EuRoC state row carries velocity and biases.
  const NavState s = ds->groundTruthStateAt(euroc->imageEntry(0).stamp);
  EXPECT_GE(s.stamp, euroc->imageEntry(0).stamp);
  EXPECT_GT(s.v_world.norm(), 0.1);  // the simulated drive is moving
  EXPECT_NE(errorOf<IoError>([&] { (void)ds->groundTruthStateAt(last + 10 * kNanosPerSecond); })
                .find("no ground truth at or after"),
            std::string::npos);
  fs::remove_all(d);
}

#if !STAGVIO_TEST_HAVE_ROSBAG

TEST(RosbagDataset, NotBuiltSaysHowToGetIt) {
  EXPECT_FALSE(RosbagDataset::supported());
  const fs::path d = tempDir("stub");
  std::ofstream(d / "x.bag") << "not a bag";
  const std::string e = errorOf<Error>([&] { RosbagDataset((d / "x.bag").string(), {}); });
  EXPECT_NE(e.find("STAGVIO_WITH_ROSBAG"), std::string::npos) << e;
  fs::remove_all(d);
  GTEST_SKIP() << "stagvio was built without ROS 1 bag support (STAGVIO_WITH_ROSBAG): the bag reading tests are "
                  "not compiled; install librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev "
                  "libnav-msgs-dev to run them";
}

#else

// ---------------------------------------------------------------------------
// Bags written with rosbag::Bag and read back.

constexpr Timestamp kT0 = 1000000000;  // 1 s (ROS times must be > 0)

using test::rawImage;
using test::rosTime;

sensor_msgs::Imu imuMsg(Timestamp t, const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel) {
  sensor_msgs::Imu m;
  m.header.stamp = rosTime(t);
  m.angular_velocity.x = gyro.x();
  m.angular_velocity.y = gyro.y();
  m.angular_velocity.z = gyro.z();
  m.linear_acceleration.x = accel.x();
  m.linear_acceleration.y = accel.y();
  m.linear_acceleration.z = accel.z();
  return m;
}

// Six frames at 20 Hz in every raw encoding, the same frames compressed (PNG)
// on a second topic, IMU at 200 Hz, split accel (100 Hz) / gyro (250 Hz),
// odometry at 100 Hz and a colour segmentation per frame.
struct TestBag {
  fs::path path;
  std::vector<cv::Mat> grey;  // the expected grey frames
  std::vector<Timestamp> frame_stamps;
  cv::Size size{64, 48};
};

cv::Mat colourFrame(int k, cv::Size size) {
  cv::Mat bgr(size, CV_8UC3);
  cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::rectangle(bgr, cv::Rect(4 + k, 5, 20, 15), cv::Scalar(200, 30, 90), cv::FILLED);
  return bgr;
}

Eigen::Vector3d accelAt(Timestamp t) {  // linear in time: interpolation is exact
  const double s = toSeconds(t - kT0);
  return Eigen::Vector3d(1.0 + s, -2.0 * s, 9.81 + 0.5 * s);
}

TestBag writeTestBag(const fs::path& dir) {
  TestBag tb;
  tb.path = dir / "test.bag";
  rosbag::Bag bag;
  bag.open(tb.path.string(), rosbag::bagmode::Write);
  const char* encodings[] = {"mono8", "bgr8", "rgb8", "bgra8", "rgba8", "mono16"};
  cv::theRNG().state = 7;
  for (int k = 0; k < 6; ++k) {
    const Timestamp t = kT0 + k * 50000000;
    const cv::Mat bgr = colourFrame(k, tb.size);
    cv::Mat grey;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    const std::string enc = encodings[k];
    cv::Mat data;
    if (enc == "mono8") data = grey;
    else if (enc == "bgr8") data = bgr;
    else if (enc == "rgb8") cv::cvtColor(bgr, data, cv::COLOR_BGR2RGB);
    else if (enc == "bgra8") cv::cvtColor(bgr, data, cv::COLOR_BGR2BGRA);
    else if (enc == "rgba8") cv::cvtColor(bgr, data, cv::COLOR_BGR2RGBA);
    else grey.convertTo(data, CV_16U, 256.0);  // mono16: v * 256 -> v with the default scale
    if (enc == "bgr8" || enc == "bgra8") cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    if (enc == "rgb8") cv::cvtColor(data, grey, cv::COLOR_RGB2GRAY);
    if (enc == "rgba8") cv::cvtColor(data, grey, cv::COLOR_RGBA2GRAY);
    if (enc == "bgra8") cv::cvtColor(data, grey, cv::COLOR_BGRA2GRAY);
    tb.grey.push_back(grey);
    tb.frame_stamps.push_back(t);
    bag.write("/cam0/image_raw", rosTime(t), rawImage(data, enc, t));

    sensor_msgs::CompressedImage c;
    c.header.stamp = rosTime(t);
    c.format = "png";
    cv::imencode(".png", grey, c.data);
    bag.write("/cam0/compressed", rosTime(t), c);

    // Segmentation: the rectangle is object (200, 30, 90) BGR = RGB (90, 30, 200).
    cv::Mat seg(tb.size, CV_8UC3, cv::Scalar(5, 5, 5));
    cv::rectangle(seg, cv::Rect(4 + k, 5, 20, 15), cv::Scalar(200, 30, 90), cv::FILLED);
    cv::Mat seg_rgb;
    cv::cvtColor(seg, seg_rgb, cv::COLOR_BGR2RGB);
    if (k != 4) bag.write("/cam0/segmentation", rosTime(t), rawImage(seg_rgb, "rgb8", t));  // frame 4 has none
  }
  for (int i = 0; i <= 60; ++i) {  // 200 Hz over the 0.3 s
    const Timestamp t = kT0 + i * 5000000;
    bag.write("/imu0", rosTime(t), imuMsg(t, Eigen::Vector3d(0.01 * i, 0.0, -0.5), accelAt(t)));
  }
  for (int i = 0; i <= 30; ++i) {  // accel 100 Hz from t0 + 2 ms
    const Timestamp t = kT0 + 2000000 + i * 10000000;
    bag.write("/accel", rosTime(t), imuMsg(t, Eigen::Vector3d::Zero(), accelAt(t)));
  }
  for (int i = 0; i <= 76; ++i) {  // gyro 250 Hz from t0: the first samples precede any accel
    const Timestamp t = kT0 + i * 4000000;
    bag.write("/gyro", rosTime(t), imuMsg(t, Eigen::Vector3d(i, 0.0, 0.0), Eigen::Vector3d::Zero()));
  }
  for (int i = 0; i <= 30; ++i) {  // odometry 100 Hz: moving along x at 2 m/s, yawed 90 degrees
    const Timestamp t = kT0 + i * 10000000;
    nav_msgs::Odometry o;
    o.header.stamp = rosTime(t);
    o.pose.pose.position.x = 2.0 * toSeconds(t - kT0);
    o.pose.pose.orientation.w = std::sqrt(0.5);
    o.pose.pose.orientation.z = std::sqrt(0.5);
    o.twist.twist.linear.y = -2.0;  // body frame: world +x is body -y after a +90 degree yaw
    bag.write("/odometry", rosTime(t), o);
  }
  bag.close();
  return tb;
}

RosbagDatasetOptions testOptions() {
  RosbagDatasetOptions o;
  o.image_topic = "/cam0/image_raw";
  o.imu_topic = "/imu0";
  o.ground_truth_topic = "/odometry";
  o.segmentation_topic = "/cam0/segmentation";
  o.dynamic_colors = {{90, 30, 200}};
  return o;
}

class RosbagDatasetBag : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(tempDir("suite"));
    bag_ = new TestBag(writeTestBag(*dir_));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete bag_;
    delete dir_;
  }
  static fs::path* dir_;
  static TestBag* bag_;
};
fs::path* RosbagDatasetBag::dir_ = nullptr;
TestBag* RosbagDatasetBag::bag_ = nullptr;

TEST_F(RosbagDatasetBag, DecodesEveryEncodingInOrder) {
  EXPECT_TRUE(RosbagDataset::supported());
  RosbagDataset ds(bag_->path.string(), testOptions());
  EXPECT_EQ(ds.source(), bag_->path.string());
  ASSERT_EQ(ds.imageCount(), 6u);
  for (int k = 0; k < 6; ++k) {
    ImageFrame f;
    ASSERT_TRUE(ds.nextImage(&f)) << k;
    EXPECT_EQ(f.stamp, bag_->frame_stamps[k]);
    EXPECT_EQ(f.seq, static_cast<std::uint64_t>(k));
    ASSERT_EQ(f.image.type(), CV_8UC1);
    ASSERT_EQ(f.image.size(), bag_->size);
    EXPECT_EQ(cv::norm(f.image, bag_->grey[k], cv::NORM_INF), 0.0) << "frame " << k;
    EXPECT_NE(ds.currentImageName().find("topic /cam0/image_raw message " + std::to_string(k)), std::string::npos);
  }
  ImageFrame f;
  EXPECT_FALSE(ds.nextImage(&f));

  RosbagDatasetOptions o = testOptions();
  o.image_topic = "/cam0/compressed";
  RosbagDataset dc(bag_->path.string(), o);
  for (int k = 0; k < 6; ++k) {
    ASSERT_TRUE(dc.nextImage(&f));
    EXPECT_EQ(f.stamp, bag_->frame_stamps[k]);
    EXPECT_EQ(cv::norm(f.image, bag_->grey[k], cv::NORM_INF), 0.0) << "compressed frame " << k;
  }
}

TEST_F(RosbagDatasetBag, Mono16IsRefusedWhenTheScaleIsZero) {
  RosbagDatasetOptions o = testOptions();
  o.mono16_scale = 0.0;
  RosbagDataset ds(bag_->path.string(), o);
  ImageFrame f;
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(ds.nextImage(&f));
  const std::string e = errorOf<IoError>([&] { ds.nextImage(&f); });
  EXPECT_NE(e.find("test.bag topic /cam0/image_raw message 5: mono16 image refused"), std::string::npos) << e;
}

TEST_F(RosbagDatasetBag, StreamsImuAndMergesSplitAccelGyro) {
  RosbagDataset ds(bag_->path.string(), testOptions());
  ImuSample s;
  int n = 0;
  Timestamp last = 0;
  while (ds.nextImu(&s)) {
    EXPECT_EQ(s.stamp, kT0 + n * 5000000);
    EXPECT_DOUBLE_EQ(s.gyro.x(), 0.01 * n);
    EXPECT_DOUBLE_EQ(s.gyro.z(), -0.5);
    EXPECT_TRUE(s.accel.isApprox(accelAt(s.stamp)));
    EXPECT_GT(s.stamp, last);
    last = s.stamp;
    ++n;
  }
  EXPECT_EQ(n, 61);

  RosbagDatasetOptions o = testOptions();
  o.imu_topic.clear();
  o.accel_topic = "/accel";
  o.gyro_topic = "/gyro";
  RosbagDataset split(bag_->path.string(), o);
  std::vector<ImuSample> merged;
  while (split.nextImu(&s)) merged.push_back(s);
  // Gyro at 4 ms steps from t0; accel spans [t0 + 2 ms, t0 + 302 ms]: gyro
  // sample 0 (before the first accel) and 76 (after the last) are dropped.
  ASSERT_EQ(merged.size(), 75u);
  for (std::size_t i = 0; i < merged.size(); ++i) {
    EXPECT_EQ(merged[i].stamp, kT0 + static_cast<Timestamp>(i + 1) * 4000000);
    EXPECT_DOUBLE_EQ(merged[i].gyro.x(), static_cast<double>(i + 1));
    EXPECT_LT((merged[i].accel - accelAt(merged[i].stamp)).norm(), 1e-9) << i;
  }
}

TEST_F(RosbagDatasetBag, GroundTruthFromOdometry) {
  RosbagDataset ds(bag_->path.string(), testOptions());
  ASSERT_TRUE(ds.hasGroundTruth());
  const eval::Trajectory gt = ds.groundTruth();
  ASSERT_EQ(gt.size(), 31u);
  EXPECT_EQ(gt.stamps[10], kT0 + 100000000);
  EXPECT_NEAR(gt.T_world_body[10].translation().x(), 0.2, 1e-12);
  const NavState s = ds.groundTruthStateAt(kT0 + 95000000);  // the sample at or after: t0 + 100 ms
  EXPECT_EQ(s.stamp, kT0 + 100000000);
  EXPECT_LT((s.v_world - Eigen::Vector3d(2.0, 0.0, 0.0)).norm(), 1e-9) << s.v_world.transpose();
  EXPECT_NE(errorOf<IoError>([&] { (void)ds.groundTruthStateAt(kT0 + 400000000); }).find("no ground truth at or after"),
            std::string::npos);
}

TEST_F(RosbagDatasetBag, SegmentationFeedsTheOracleSegmenter) {
  RosbagDataset ds(bag_->path.string(), testOptions());
  const std::shared_ptr<segmentation::IInstanceImageSource> src = ds.instanceImages();
  ASSERT_NE(src, nullptr);
  segmentation::OracleSegmenter oracle(segmentation::OracleSegmenterOptions{}, src);
  ImageFrame f;
  for (int k = 0; k < 6; ++k) {
    ASSERT_TRUE(ds.nextImage(&f));
    if (k == 4) {
      EXPECT_NE(errorOf<IoError>([&] { (void)src->instanceImage(f); }).find("no segmentation within"),
                std::string::npos);
      continue;
    }
    const cv::Mat ids = src->instanceImage(f);
    EXPECT_EQ(cv::countNonZero(ids == 1), 20 * 15) << k;
    EXPECT_EQ(ids.at<std::uint16_t>(10, 10 + k), 1);
    EXPECT_EQ(ids.at<std::uint16_t>(40, 60), 0);
    Prompt p;
    p.box = Box::fromCorners(3.5 + k, 4.5, 23.5 + k, 19.5);  // the rectangle (pixel centres at integers)
    p.track_id = 3;
    const auto masks = oracle.decode(*oracle.encode(f), {p});
    ASSERT_EQ(masks.size(), 1u) << k;
    EXPECT_EQ(cv::countNonZero(masks[0].mask), 20 * 15);
  }
  RosbagDatasetOptions o = testOptions();
  o.segmentation_topic.clear();
  EXPECT_EQ(RosbagDataset(bag_->path.string(), o).instanceImages(), nullptr);
}

TEST_F(RosbagDatasetBag, ClearErrorsNameTheBagTopicAndMessage) {
  const std::string bag = bag_->path.string();
  RosbagDatasetOptions o = testOptions();
  o.image_topic = "/cam9/image_raw";
  std::string e = errorOf<IoError>([&] { RosbagDataset(bag, o); });
  EXPECT_NE(e.find(bag + ": topic /cam9/image_raw not found in the bag (topics: "), std::string::npos) << e;
  EXPECT_NE(e.find("/imu0 (sensor_msgs/Imu)"), std::string::npos) << e;

  o = testOptions();
  o.imu_topic = "/cam0/image_raw";  // an image topic given as IMU
  e = errorOf<IoError>([&] { RosbagDataset(bag, o); });
  EXPECT_NE(e.find(bag + ": topic /cam0/image_raw carries sensor_msgs/Image, expected sensor_msgs/Imu"),
            std::string::npos)
      << e;
  o = testOptions();
  o.ground_truth_topic = "/imu0";
  e = errorOf<IoError>([&] { RosbagDataset(bag, o); });
  EXPECT_NE(e.find("expected nav_msgs/Odometry or geometry_msgs/PoseStamped or geometry_msgs/TransformStamped"),
            std::string::npos)
      << e;

  o = testOptions();
  o.image_width = 752;
  o.image_height = 480;
  RosbagDataset ds(bag, o);
  ImageFrame f;
  e = errorOf<IoError>([&] { ds.nextImage(&f); });
  EXPECT_NE(e.find(bag + " topic /cam0/image_raw message 0: image is 64x48, expected 752x480"), std::string::npos)
      << e;
  e = errorOf<IoError>([&] { ds.nextImage(&f); });
  EXPECT_NE(e.find("message 1: image is 64x48"), std::string::npos) << "the stream moves past a bad frame: " << e;

  EXPECT_NE(errorOf<InvalidArgumentError>([&] {
              RosbagDatasetOptions bad = testOptions();
              bad.image_topic.clear();
              RosbagDataset(bag, bad);
            }).find("RosbagDatasetOptions.image_topic"),
            std::string::npos);
}

TEST_F(RosbagDatasetBag, UndecodableAndUnsupportedImagesAreSkippableErrors) {
  const fs::path p = *dir_ / "bad_images.bag";
  {
    rosbag::Bag bag;
    bag.open(p.string(), rosbag::bagmode::Write);
    sensor_msgs::CompressedImage c;
    c.header.stamp = rosTime(kT0);
    c.format = "jpeg";
    c.data = {1, 2, 3, 4, 5};
    bag.write("/img", rosTime(kT0), c);
    cv::Mat f32(4, 4, CV_32FC1, cv::Scalar(0.5));
    bag.write("/img2", rosTime(kT0 + 1), rawImage(f32, "32FC1", kT0 + 1));
    sensor_msgs::Image short_data = rawImage(cv::Mat(4, 4, CV_8UC1, cv::Scalar(1)), "mono8", kT0 + 2);
    short_data.data.resize(7);
    bag.write("/img2", rosTime(kT0 + 2), short_data);
    bag.write("/img2", rosTime(kT0 + 3), rawImage(cv::Mat(4, 4, CV_8UC1, cv::Scalar(9)), "mono8", kT0 + 3));
    bag.write("/imu", rosTime(kT0), imuMsg(kT0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
  }
  RosbagDatasetOptions o;
  o.image_topic = "/img";
  o.imu_topic = "/imu";
  RosbagDataset a(p.string(), o);
  ImageFrame f;
  std::string e = errorOf<IoError>([&] { a.nextImage(&f); });
  EXPECT_NE(e.find("topic /img message 0: cannot decode the compressed image (format 'jpeg')"), std::string::npos) << e;
  EXPECT_FALSE(a.nextImage(&f));

  o.image_topic = "/img2";
  RosbagDataset b(p.string(), o);
  e = errorOf<IoError>([&] { b.nextImage(&f); });
  EXPECT_NE(e.find("message 0: unsupported image encoding '32FC1'"), std::string::npos) << e;
  e = errorOf<IoError>([&] { b.nextImage(&f); });
  EXPECT_NE(e.find("message 1: image data does not match 4x4 mono8"), std::string::npos) << e;
  ASSERT_TRUE(b.nextImage(&f));
  EXPECT_EQ(f.image.at<std::uint8_t>(2, 2), 9);
  EXPECT_EQ(f.seq, 2u);
}

TEST_F(RosbagDatasetBag, CorruptOrTruncatedBagsAreClearErrors) {
  const fs::path junk = *dir_ / "junk.bag";
  std::ofstream(junk) << "#ROSBAG V2.0\nthis is not a bag at all";
  std::string e = errorOf<IoError>([&] { RosbagDataset(junk.string(), testOptions()); });
  EXPECT_NE(e.find(junk.string() + ": cannot read as a ROS 1 bag"), std::string::npos) << e;
  const fs::path text = *dir_ / "text.bag";
  std::ofstream(text) << "hello\n";
  e = errorOf<IoError>([&] { RosbagDataset(text.string(), testOptions()); });
  EXPECT_NE(e.find(text.string() + ": cannot read as a ROS 1 bag"), std::string::npos) << e;

  // The first half of a valid bag: the index at the end is gone.
  const fs::path half = *dir_ / "half.bag";
  {
    std::ifstream in(bag_->path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(half, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  e = errorOf<IoError>([&] {
    RosbagDataset ds(half.string(), testOptions());
    ImageFrame f;
    while (ds.nextImage(&f)) {
    }
  });
  EXPECT_NE(e.find(half.string()), std::string::npos) << e;
}

TEST_F(RosbagDatasetBag, OpenDatasetReadsABag) {
  const std::unique_ptr<IDataset> ds = openDataset(bag_->path.string(), testOptions());
  EXPECT_EQ(ds->imageCount(), 6u);
  EXPECT_TRUE(ds->hasGroundTruth());
  EXPECT_NE(ds->instanceImages(), nullptr);
  EXPECT_TRUE(ds->configPath().empty());
}

// Stereo: a second image topic paired with the first by stamp.
TEST(RosbagStereo, FramesCarryTheSecondTopicsImageOfTheirStampAndMissingOnesAreCounted) {
  const fs::path d = tempDir("stereo");
  const fs::path path = d / "stereo.bag";
  const cv::Size size(16, 12);
  const Timestamp ms = 1000000;
  {
    rosbag::Bag bag;
    bag.open(path.string(), rosbag::bagmode::Write);
    // cam0 at kT0 + 0, 50, 100, 150, 200 ms; grey level 10 k, cam1's 10 k + 5.
    for (int k = 0; k < 5; ++k) {
      const Timestamp t = kT0 + k * 50 * ms;
      bag.write("/cam0/image_raw", rosTime(t), rawImage(cv::Mat(size, CV_8UC1, cv::Scalar(10 * k)), "mono8", t));
    }
    auto right = [&](Timestamp t, int k, cv::Size s) {
      bag.write("/cam1/image_raw", rosTime(t), rawImage(cv::Mat(s, CV_8UC1, cv::Scalar(10 * k + 5)), "mono8", t));
    };
    right(kT0 - 30 * ms, 9, size);         // before every frame: unmatched
    right(kT0 + 400 * 1000, 0, size);      // 0.4 ms after frame 0: paired
    // frame 1 (50 ms): none -> mono
    right(kT0 + 75 * ms, 9, size);         // between frames 1 and 2: unmatched
    right(kT0 + 100 * ms, 2, size);        // exact
    sensor_msgs::Image broken = rawImage(cv::Mat(size, CV_8UC1), "mono8", kT0 + 150 * ms);
    broken.data.resize(10);                // frame 3's: undecodable -> mono
    bag.write("/cam1/image_raw", rosTime(kT0 + 150 * ms), broken);
    right(kT0 + 200 * ms - 300 * 1000, 4, size);  // 0.3 ms before frame 4: paired
    right(kT0 + 500 * ms, 9, size);        // after the last frame: unmatched
    for (int i = 0; i <= 50; ++i) {
      const Timestamp t = kT0 + i * 5 * ms;
      bag.write("/imu0", rosTime(t), imuMsg(t, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.81)));
    }
    bag.close();
  }
  RosbagDatasetOptions o;
  o.image1_topic = "/cam1/image_raw";
  o.image1_width = size.width;
  o.image1_height = size.height;
  RosbagDataset ds(path.string(), o);
  EXPECT_TRUE(ds.isStereo());
  EXPECT_EQ(ds.imageCount(), 5u);
  std::vector<int> right_grey;
  ImageFrame f;
  while (ds.nextImage(&f)) {
    EXPECT_EQ(f.image.size(), size);
    right_grey.push_back(f.isStereo() ? f.image_cam1.at<std::uint8_t>(0, 0) : -1);
    if (f.isStereo()) {
      EXPECT_EQ(f.image_cam1.size(), size);
    }
  }
  EXPECT_EQ(right_grey, (std::vector<int>{5, -1, 25, -1, 45}));
  const StereoPairingCounts c = ds.stereoCounts();
  EXPECT_EQ(c.frames, 3u);
  EXPECT_EQ(c.frames_missing_cam1, 2u);
  EXPECT_EQ(c.cam1_unmatched, 3u);  // before, between, after (the last counted at the end)
  EXPECT_FALSE(ds.nextImage(&f));
  EXPECT_EQ(ds.stereoCounts().cam1_unmatched, 3u) << "the end is counted once";

  // Mono options on the same bag: no second topic read.
  RosbagDataset mono(path.string(), RosbagDatasetOptions());
  EXPECT_FALSE(mono.isStereo());
  ASSERT_TRUE(mono.nextImage(&f));
  EXPECT_FALSE(f.isStereo());

  // cam1 of another size than its camera: an error that stops the run (not an IoError).
  o.image1_width = 20;
  RosbagDataset wrong(path.string(), o);
  const std::string e = test::thrownBy([&] { wrong.nextImage(&f); });
  EXPECT_EQ(e.rfind("Error: ", 0), 0u) << e;
  EXPECT_NE(e.find("/cam1/image_raw message 1: image is 16x12, cam1's camera (cam1_calib) is 20x12"),
            std::string::npos)
      << e;
  // The second topic ends first: the frames after its end are mono, and
  // reading on after either stream's end stays at the end.
  const fs::path short_path = d / "short.bag";
  {
    rosbag::Bag bag;
    bag.open(short_path.string(), rosbag::bagmode::Write);
    for (int k = 0; k < 3; ++k) {
      const Timestamp t = kT0 + k * 50 * ms;
      bag.write("/cam0/image_raw", rosTime(t), rawImage(cv::Mat(size, CV_8UC1, cv::Scalar(1)), "mono8", t));
      if (k == 0) bag.write("/cam1/image_raw", rosTime(t), rawImage(cv::Mat(size, CV_8UC1, cv::Scalar(2)), "mono8", t));
      bag.write("/imu0", rosTime(t), imuMsg(t, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.81)));
    }
    bag.close();
  }
  o.image1_width = size.width;
  RosbagDataset short_ds(short_path.string(), o);
  std::vector<bool> stereo;
  while (short_ds.nextImage(&f)) stereo.push_back(f.isStereo());
  EXPECT_EQ(stereo, (std::vector<bool>{true, false, false}));
  EXPECT_FALSE(short_ds.nextImage(&f));
  EXPECT_EQ(short_ds.stereoCounts().frames_missing_cam1, 2u);
  EXPECT_EQ(short_ds.stereoCounts().cam1_unmatched, 0u);

  // A second topic the bag does not have: named when the bag is opened.
  o.image1_topic = "/right";
  EXPECT_NE(errorOf<IoError>([&] { RosbagDataset(path.string(), o); }).find("topic /right not found"),
            std::string::npos);
  fs::remove_all(d);
}

#endif  // STAGVIO_TEST_HAVE_ROSBAG

}  // namespace
}  // namespace stagvio::dataset
