// Dataset readers: the EuRoC/ASL folder reader and the detection-replay file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <tuple>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "stagvio/dataset/euroc_dataset.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/detection/replay_detector.hpp"
#include "stagvio/sim/simulation.hpp"
#include "support/test_util.hpp"
#include "support/thrown_by.hpp"
#include "support/tiny_sequence.hpp"

namespace stagvio::dataset {
namespace {

namespace fs = std::filesystem;

fs::path tempDir(const std::string& name) { return test::freshTempDir("ds_" + name); }

fs::path tinySequence(const std::string& name) {
  const fs::path d = tempDir(name);
  test::writeTinySequence(d.string());
  return d;
}

void writeFile(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string ioErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

TEST(EurocDataset, ReadsASimulatedSequenceAndStreamsImu) {
  const fs::path d = tinySequence("read");
  EurocDataset ds(d.string());
  EXPECT_EQ(ds.imageCount(), 11u);
  const ImageFrame f = ds.loadImage(3);
  EXPECT_EQ(f.seq, 3u);
  EXPECT_EQ(f.image.type(), CV_8UC1);
  EXPECT_EQ(f.image.size(), cv::Size(188, 120));
  EXPECT_EQ(f.stamp, ds.imageEntry(3).stamp);
  int n = 0;
  ImuSample s, prev;
  while (ds.nextImu(&s)) {
    if (n > 0) {
      EXPECT_GT(s.stamp, prev.stamp);
    }
    prev = s;
    ++n;
  }
  EXPECT_EQ(n, 101);
  ds.rewindImu();
  ASSERT_TRUE(ds.nextImu(&s));
  EXPECT_EQ(s.stamp, ds.imageEntry(0).stamp);  // the simulator starts both at t = 0
  EXPECT_FALSE(ds.groundTruthPath().empty());
  EXPECT_FALSE(ds.detectionsPath().empty());
  EXPECT_FALSE(ds.instancesDir().empty());
  EXPECT_FALSE(ds.configPath().empty());
  fs::remove_all(d);
}

TEST(EurocDataset, ClearErrorsWithPathsAndLineNumbers) {
  EXPECT_NE(ioErrorOf([] { EurocDataset("/nonexistent/seq"); }).find("no mav0/"), std::string::npos);
  const fs::path d = tempDir("bad");
  writeFile(d / "mav0/cam0/data.csv", "#timestamp [ns],filename\n100,a.png\n200\n");
  writeFile(d / "mav0/imu0/data.csv", "#t\n100,0,0,0,0,0,9.8\n");
  std::string e = ioErrorOf([&] { EurocDataset(d.string()); });
  EXPECT_NE(e.find("cam0/data.csv:3"), std::string::npos) << e;
  writeFile(d / "mav0/cam0/data.csv", "100,a.png\n50,b.png\n");
  e = ioErrorOf([&] { EurocDataset(d.string()); });
  EXPECT_NE(e.find("data.csv:2"), std::string::npos) << e;
  EXPECT_NE(e.find("not after"), std::string::npos) << e;
  writeFile(d / "mav0/cam0/data.csv", "100,a.png\n200,b.png\n");
  writeFile(d / "mav0/imu0/data.csv", "#t\n100,0,0,0,0,0,9.8\n105,0,0,x,0,0,9.8\n");
  EurocDataset ds(d.string());
  ImuSample s;
  EXPECT_TRUE(ds.nextImu(&s));
  e = ioErrorOf([&] { ds.nextImu(&s); });
  EXPECT_NE(e.find("imu0/data.csv:3"), std::string::npos) << e;
  e = ioErrorOf([&] { ds.loadImage(0); });
  EXPECT_NE(e.find("a.png"), std::string::npos) << e;
  fs::remove_all(d);
}

TEST(EurocDataset, WheelSpeedsAreOptionalAndMalformedRowsNameTheLine) {
  const fs::path d = tempDir("wheel");
  writeFile(d / "mav0/cam0/data.csv", "100,a.png\n200,b.png\n");
  writeFile(d / "mav0/imu0/data.csv", "#t\n100,0,0,0,0,0,9.8\n");
  {
    EurocDataset ds(d.string());
    EXPECT_FALSE(ds.hasWheelSpeed());
    WheelSpeedSample w;
    EXPECT_FALSE(ds.nextWheelSpeed(&w));
  }
  writeFile(d / "mav0/wheel0/data.csv", "#timestamp [ns],speed [m s^-1]\n100,3.5\n120,3.25\n140,x\n160\n");
  EurocDataset ds(d.string());
  EXPECT_TRUE(ds.hasWheelSpeed());
  WheelSpeedSample w;
  ASSERT_TRUE(ds.nextWheelSpeed(&w));
  EXPECT_EQ(w.stamp, 100);
  EXPECT_DOUBLE_EQ(w.speed_mps, 3.5);
  ASSERT_TRUE(ds.nextWheelSpeed(&w));
  EXPECT_DOUBLE_EQ(w.speed_mps, 3.25);
  std::string e = ioErrorOf([&] { ds.nextWheelSpeed(&w); });
  EXPECT_NE(e.find("wheel0/data.csv:4"), std::string::npos) << e;
  e = ioErrorOf([&] { ds.nextWheelSpeed(&w); });
  EXPECT_NE(e.find("wheel0/data.csv:5"), std::string::npos) << e;
  EXPECT_NE(e.find("2 fields"), std::string::npos) << e;
  fs::remove_all(d);
}

// Malformed and unusual files: duplicated rows, bad stamps, missing files.
TEST(EurocDataset, DuplicateImageRowIsSkippedAndCounted) {
  const fs::path d = tempDir("dup");
  writeFile(d / "mav0/cam0/data.csv", "#t,f\n100,a.png\n200,b.png\n200,b.png\n300,c.png\n");
  writeFile(d / "mav0/imu0/data.csv", "#t\n100,0,0,0,0,0,9.8\n");
  EurocDataset ds(d.string());
  EXPECT_EQ(ds.imageCount(), 3u);
  EXPECT_EQ(ds.duplicateImagesSkipped(), 1u);
  EXPECT_EQ(ds.imageEntry(2).stamp, 300);
  fs::remove_all(d);
}

TEST(EurocDataset, AbsurdStampsAreErrorsWithTheLine) {
  const fs::path d = tempDir("absurd");
  writeFile(d / "mav0/cam0/data.csv", "#t,f\n100,a.png\n200,b.png\n9000000000000000000,c.png\n");
  writeFile(d / "mav0/imu0/data.csv", "#t\n100,0,0,0,0,0,9.8\n");
  std::string e = ioErrorOf([&] { EurocDataset(d.string()); });
  EXPECT_NE(e.find("cam0/data.csv:4"), std::string::npos) << e;
  EXPECT_NE(e.find("corrupt"), std::string::npos) << e;
  // One IMU stamp far in the future: an error naming its line, not a
  // stream that silently stops delivering.
  writeFile(d / "mav0/cam0/data.csv", "100,a.png\n200,b.png\n");
  writeFile(d / "mav0/imu0/data.csv", "#t\n100,0,0,0,0,0,9.8\n9000000000000000000,0,0,0,0,0,9.8\n150,0,0,0,0,0,9.8\n");
  EurocDataset ds(d.string());
  ImuSample s;
  EXPECT_TRUE(ds.nextImu(&s));
  e = ioErrorOf([&] { ds.nextImu(&s); });
  EXPECT_NE(e.find("imu0/data.csv:3"), std::string::npos) << e;
  // ... and a first IMU sample far from the images.
  writeFile(d / "mav0/imu0/data.csv", "#t\n9000000000000000000,0,0,0,0,0,9.8\n");
  EurocDataset ds2(d.string());
  e = ioErrorOf([&] { ds2.nextImu(&s); });
  EXPECT_NE(e.find("imu0/data.csv:2"), std::string::npos) << e;
  // A header-only IMU file streams nothing (stagvio run makes that an error).
  writeFile(d / "mav0/imu0/data.csv", "#t\n");
  EurocDataset ds3(d.string());
  EXPECT_FALSE(ds3.nextImu(&s));
  fs::remove_all(d);
}

TEST(EurocDataset, SixteenBitImagesAreScaledByTheirRange) {
  const fs::path d = tempDir("png16");
  writeFile(d / "mav0/cam0/data.csv", "100,a.png\n200,b.png\n300,c.png\n");
  writeFile(d / "mav0/imu0/data.csv", "#t\n100,0,0,0,0,0,9.8\n");
  fs::create_directories(d / "mav0/cam0/data");
  cv::Mat v8(4, 4, CV_8UC1);
  for (int i = 0; i < 16; ++i) v8.at<std::uint8_t>(i / 4, i % 4) = static_cast<std::uint8_t>(i * 17);  // 0..255
  cv::Mat v16;
  v8.convertTo(v16, CV_16U);  // 16-bit file holding 0-255 values
  ASSERT_TRUE(cv::imwrite((d / "mav0/cam0/data/a.png").string(), v16));
  cv::Mat full;
  v8.convertTo(full, CV_16U, 256.0);  // full 16-bit range
  ASSERT_TRUE(cv::imwrite((d / "mav0/cam0/data/b.png").string(), full));
  cv::Mat twelve;
  v8.convertTo(twelve, CV_16U, 16.0);  // 12-bit values
  ASSERT_TRUE(cv::imwrite((d / "mav0/cam0/data/c.png").string(), twelve));
  EurocDataset ds(d.string());
  for (std::size_t i = 0; i < 3; ++i) {
    const ImageFrame f = ds.loadImage(i);
    ASSERT_EQ(f.image.type(), CV_8UC1);
    EXPECT_EQ(cv::norm(f.image, v8, cv::NORM_INF), 0.0) << "image " << i;
  }
  fs::remove_all(d);
}

TEST(ReplayDetector, ReadsTheSimulatorsDetectionsAndRoundTrips) {
  const fs::path d = tinySequence("replay");
  EurocDataset ds(d.string());
  detection::ReplayDetector det(ds.detectionsPath());
  EXPECT_GT(det.detectionsInFile(), 0u);
  std::size_t seen = 0;
  for (std::size_t i = 0; i < ds.imageCount(); ++i) seen += det.detect({ds.imageEntry(i).stamp, i, cv::Mat()}).size();
  EXPECT_EQ(seen, det.detectionsInFile());
  EXPECT_TRUE(det.detect({12345, 0, cv::Mat()}).empty());
  // Round trip through the writer.
  const Detections some = {{Box::fromCorners(1.5, 2.25, 30.75, 40), 0.5f, 2}};
  std::ostringstream os;
  os << detection::replayHeader();
  detection::writeReplayLines(os, 777, some);
  writeFile(d / "rt.csv", os.str());
  const Detections back = detection::ReplayDetector((d / "rt.csv").string()).detect({777, 0, cv::Mat()});
  ASSERT_EQ(back.size(), 1u);
  EXPECT_NEAR(back[0].box.left(), 1.5, 1e-9);
  EXPECT_NEAR(back[0].box.bottom(), 40.0, 1e-9);
  EXPECT_EQ(back[0].class_id, 2);
  fs::remove_all(d);
}

TEST(ReplayDetector, MalformedLinesNameTheLine) {
  const fs::path d = tempDir("replay_bad");
  const std::pair<const char*, const char*> cases[] = {
      {"#h\n1,0,0,10,10,0.5,0\n2,0,0,10\n", ":3:"},           // too few fields
      {"1,0,0,10,10,0.5,0\n2,0,0,10,abc,0.5,0\n", ":2:"},     // not a number
      {"1,20,0,10,10,0.5,0\n", "x1 < x0"},                  // inverted box
      {"1,0,0,10,10,1.5,0\n", "score outside"},             // bad score
      {"1,0,0,10,10,0.5,2.5\n", "bad class id"},
      {"1,10,20,30px,40,0.9,2\n", "bad number '30px'"},  // trailing junk is not silently dropped
  };
  for (const auto& [text, expected] : cases) {
    writeFile(d / "det.csv", text);
    const std::string e = ioErrorOf([&] { detection::ReplayDetector((d / "det.csv").string()); });
    EXPECT_NE(e.find(expected), std::string::npos) << text << " -> " << e;
  }
  EXPECT_NE(ioErrorOf([] { detection::ReplayDetector("/nonexistent/det.csv"); }).find("/nonexistent/det.csv"), std::string::npos);
  fs::remove_all(d);
}

TEST(EurocDataset, ReadsTheRealEurocSliceWhenPresent) {
  const fs::path root = test::sharedDataDir("euroc-v1_01-micro");
  if (root.empty() || !fs::exists(root / "mav0")) {
    GTEST_SKIP() << "shared EuRoC slice not found (set STAGVIO_SHARED_DIR); a user's clone does not have it";
  }
  EurocDataset ds(root.string());
  EXPECT_EQ(ds.imageCount(), 95u);
  const ImageFrame f = ds.loadImage(0);
  EXPECT_EQ(f.image.size(), cv::Size(752, 480));
  ImuSample s;
  std::size_t n = 0;
  while (ds.nextImu(&s)) ++n;
  EXPECT_GT(n, 28000u);  // the whole 145 s sequence at 200 Hz
  EXPECT_FALSE(ds.groundTruthPath().empty());
}

// Stereo: cam1 paired with cam0 by stamp; missing ones counted, never fatal.
// A folder of 8x6 grey images: cam0 rows at `stamps0`, cam1 rows at
// `stamps1`, a file named after each stamp whose grey level tells its stamp
// (half-seconds plus the last digit; cam1's 100 brighter) so that a pairing
// can be checked.
fs::path stereoFolder(const std::string& name, const std::vector<Timestamp>& stamps0,
                      const std::vector<Timestamp>& stamps1, cv::Size cam1_size = cv::Size(8, 6)) {
  const fs::path d = tempDir(name);
  writeFile(d / "mav0/imu0/data.csv", "#t\n100,0,0,0,0,0,9.8\n");
  for (const auto& [cam, stamps, size] :
       {std::tuple{"cam0", stamps0, cv::Size(8, 6)}, std::tuple{"cam1", stamps1, cam1_size}}) {
    std::string csv = "#timestamp [ns],filename\n";
    fs::create_directories(d / "mav0" / cam / "data");
    for (const Timestamp t : stamps) {
      csv += std::to_string(t) + "," + std::to_string(t) + ".png\n";
      const double grey = static_cast<double>((t / 500000000) % 100 + t % 10) + (cam[3] == '1' ? 100 : 0);
      const cv::Mat img(size, CV_8UC1, cv::Scalar(grey));
      cv::imwrite((d / "mav0" / cam / "data" / (std::to_string(t) + ".png")).string(), img);
    }
    writeFile(d / "mav0" / cam / "data.csv", csv);
  }
  return d;
}

EurocDatasetOptions stereoOptions() {
  EurocDatasetOptions o;
  o.stereo = true;
  o.cam1_width = 8;
  o.cam1_height = 6;
  return o;
}

TEST(EurocStereo, FramesCarryCam1OfTheirStampAndMissingOnesAreCounted) {
  // cam1: 1001 within 1 ms of 1000; no row for 2000 (frame mono); 2500 of no
  // frame; 3000 exact; 4000's file deleted (unreadable: mono); 9000 of no frame.
  const Timestamp ms = 1000000;
  const fs::path d = stereoFolder("stereo_pairs", {1000 * ms, 2000 * ms, 3000 * ms, 4000 * ms},
                                  {1000 * ms + 1001, 2500 * ms, 3000 * ms, 4000 * ms, 9000 * ms});
  fs::remove(d / "mav0/cam1/data" / (std::to_string(4000 * ms) + ".png"));
  EurocDataset ds(d.string(), stereoOptions());
  EXPECT_TRUE(ds.isStereo());
  EXPECT_EQ(ds.imageCount(), 4u);
  EXPECT_EQ(ds.stereoCounts().cam1_unmatched, 2u);  // 2500 ms and 9000 ms, known up front
  std::vector<bool> stereo;
  ImageFrame f;
  while (ds.nextImage(&f)) {
    stereo.push_back(f.isStereo());
    if (f.isStereo()) {
      EXPECT_EQ(f.image_cam1.type(), CV_8UC1);
      EXPECT_EQ(f.image_cam1.size(), cv::Size(8, 6));
      EXPECT_EQ(f.image_cam1.at<std::uint8_t>(0, 0), 100 + f.image.at<std::uint8_t>(0, 0) + (f.seq == 0 ? 1 : 0))
          << "frame " << f.seq << " paired with another stamp's cam1 image";
    }
  }
  EXPECT_EQ(stereo, (std::vector<bool>{true, false, true, false}));
  const StereoPairingCounts c = ds.stereoCounts();
  EXPECT_EQ(c.frames, 2u);
  EXPECT_EQ(c.frames_missing_cam1, 2u);
  EXPECT_EQ(c.cam1_unmatched, 2u);
  EXPECT_EQ(ds.imageEntry(1).path_cam1, "");

  // 2 ms apart is beyond the tolerance: that frame is mono too.
  const fs::path far = stereoFolder("stereo_far", {1000 * ms, 2000 * ms}, {1000 * ms, 2002 * ms});
  EurocDataset ds_far(far.string(), stereoOptions());
  while (ds_far.nextImage(&f)) {
  }
  EXPECT_EQ(ds_far.stereoCounts().frames, 1u);
  EXPECT_EQ(ds_far.stereoCounts().frames_missing_cam1, 1u);
  EXPECT_EQ(ds_far.stereoCounts().cam1_unmatched, 1u);
  fs::remove_all(d);
  fs::remove_all(far);
}

TEST(EurocStereo, MonoReadOfAStereoFolderIsUnchanged) {
  const fs::path d = stereoFolder("stereo_as_mono", {100, 200}, {100, 200});
  EurocDataset ds(d.string());
  EXPECT_FALSE(ds.isStereo());
  ImageFrame f;
  std::size_t n = 0;
  while (ds.nextImage(&f)) {
    EXPECT_FALSE(f.isStereo());
    ++n;
  }
  EXPECT_EQ(n, 2u);
  const StereoPairingCounts c = ds.stereoCounts();
  EXPECT_EQ(c.frames + c.frames_missing_cam1 + c.cam1_unmatched, 0u);
  EXPECT_EQ(ds.imageEntry(0).path_cam1, "");
  fs::remove_all(d);
}

TEST(EurocStereo, WrongCam1SizeAndMissingCam1FolderAreClearErrors) {
  const fs::path d = stereoFolder("stereo_size", {100, 200}, {100, 200}, cv::Size(6, 6));
  EurocDataset ds(d.string(), stereoOptions());
  ImageFrame f;
  // Not an IoError (a skippable frame): a size mismatch stops the run.
  std::string e = test::thrownBy([&] { ds.nextImage(&f); });
  EXPECT_EQ(e.rfind("Error: ", 0), 0u) << e;
  EXPECT_NE(e.find("100.png is 6x6, cam1's camera (cam1_calib) is 8x6"), std::string::npos) << e;

  fs::remove_all(d / "mav0/cam1");
  e = ioErrorOf([&] { EurocDataset(d.string(), stereoOptions()); });
  EXPECT_NE(e.find((d / "mav0" / "cam1").string()), std::string::npos) << e;
  EXPECT_NE(e.find("does not exist"), std::string::npos) << e;
  // A mono read does not need it.
  EXPECT_NO_THROW(EurocDataset(d.string(), EurocDatasetOptions()));
  EurocDatasetOptions bad = stereoOptions();
  bad.stereo_tolerance = -1;
  EXPECT_THROW(EurocDataset(d.string(), bad), InvalidArgumentError);
  fs::remove_all(d);
}

TEST(EurocStereo, OpenDatasetForAConfigReadsCam1ForAStereoRigOnly) {
  const fs::path d = tempDir("stereo_sim");
  test::writeTinySequence(d.string(), /*stereo=*/true);
  Config stereo = loadConfig((d / "config.yaml").string());
  ASSERT_TRUE(stereo.cam1.has_value());
  const EurocDatasetOptions o = eurocOptions(stereo);
  EXPECT_TRUE(o.stereo);
  EXPECT_EQ(o.cam1_width, 188);
  EXPECT_EQ(o.cam1_height, 120);
  std::unique_ptr<IDataset> ds = openDatasetFor(d.string(), stereo);
  ImageFrame f;
  std::size_t n = 0;
  while (ds->nextImage(&f)) {
    EXPECT_TRUE(f.isStereo()) << f.seq;
    EXPECT_GT(cv::norm(f.image, f.image_cam1, cv::NORM_L1), 0.0) << "cam1 is rendered from its own pose";
    ++n;
  }
  EXPECT_EQ(n, 11u);
  EXPECT_EQ(ds->stereoCounts().frames, 11u);
  EXPECT_EQ(ds->stereoCounts().frames_missing_cam1, 0u);
  EXPECT_EQ(ds->stereoCounts().cam1_unmatched, 0u);
  Config mono = stereo;
  mono.cam1.reset();
  EXPECT_FALSE(openDatasetFor(d.string(), mono)->isStereo());
  fs::remove_all(d);
}

TEST(EurocStereo, ReadsTheRealEurocSliceAsStereoWhenPresent) {
  const fs::path root = test::sharedDataDir("euroc-v1_01-micro");
  if (root.empty() || !fs::exists(root / "mav0/cam1")) {
    GTEST_SKIP() << "shared EuRoC slice not found (set STAGVIO_SHARED_DIR); a user's clone does not have it";
  }
  const Config config = loadConfig(test::sourceDir() + "/config/euroc_stereo.yaml");
  std::unique_ptr<IDataset> ds = openDatasetFor(root.string(), config);
  ImageFrame f;
  ASSERT_TRUE(ds->nextImage(&f));
  EXPECT_EQ(f.image_cam1.size(), cv::Size(752, 480));
  while (ds->nextImage(&f)) {
  }
  EXPECT_EQ(ds->stereoCounts().frames, 95u);
  EXPECT_EQ(ds->stereoCounts().frames_missing_cam1, 0u);
  EXPECT_EQ(ds->stereoCounts().cam1_unmatched, 0u);
}

}  // namespace
}  // namespace stagvio::dataset
