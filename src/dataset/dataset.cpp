#include "stagvio/dataset/dataset.hpp"

#include <cmath>
#include <filesystem>

#include "internal/validation.hpp"
#include "stagvio/dataset/euroc_dataset.hpp"
#include "stagvio/dataset/rosbag_dataset.hpp"
#include "stagvio/pipeline/options_reader.hpp"

namespace stagvio::dataset {

namespace fs = std::filesystem;

IDataset::~IDataset() = default;

std::unique_ptr<IDataset> openDataset(const std::string& path, const RosbagDatasetOptions& bag_options) {
  if (fs::is_directory(path)) return std::make_unique<EurocDataset>(path);
  if (fs::path(path).extension() == ".bag") {
    if (!fs::exists(path)) throw IoError(path + ": no such file");
    return std::make_unique<RosbagDataset>(path, bag_options);
  }
  if (!fs::exists(path)) throw IoError(path + ": no such file or folder");
  throw IoError(path + ": not a dataset (expected an EuRoC/ASL folder containing mav0/, or a ROS 1 .bag file)");
}

std::unique_ptr<IDataset> openDatasetFor(const std::string& path, const Config& config) {
  if (fs::is_directory(path)) return std::make_unique<EurocDataset>(path, eurocOptions(config));
  return openDataset(path, rosbagOptions(config));
}

Status RosbagDatasetOptions::validate() const {
  constexpr const char* kOwner = "RosbagDatasetOptions";
  STAGVIO_REQUIRE_FIELD(!image_topic.empty(), kOwner, "image_topic", "non-empty", "\"\"");
  const bool split = !accel_topic.empty() || !gyro_topic.empty();
  STAGVIO_REQUIRE_FIELD(imu_topic.empty() == split, kOwner, "imu_topic",
                        "non-empty, or empty with accel_topic and gyro_topic set (not both)", imu_topic);
  STAGVIO_REQUIRE_FIELD(!split || (!accel_topic.empty() && !gyro_topic.empty()), kOwner, "accel_topic",
                        "given together with gyro_topic", accel_topic + " / " + gyro_topic);
  STAGVIO_REQUIRE_FIELD(image_width >= 0, kOwner, "image_width", ">= 0 (0 = any)", image_width);
  STAGVIO_REQUIRE_FIELD(image_height >= 0, kOwner, "image_height", ">= 0 (0 = any)", image_height);
  STAGVIO_REQUIRE_FIELD(image1_topic != image_topic, kOwner, "image1_topic", "another topic than image_topic",
                        image1_topic);
  STAGVIO_REQUIRE_FIELD(image1_width >= 0, kOwner, "image1_width", ">= 0 (0 = any)", image1_width);
  STAGVIO_REQUIRE_FIELD(image1_height >= 0, kOwner, "image1_height", ">= 0 (0 = any)", image1_height);
  STAGVIO_REQUIRE_FIELD(stereo_tolerance >= 0 && stereo_tolerance <= 10000000, kOwner, "stereo_tolerance",
                        "in [0, 10 ms]", stereo_tolerance);
  STAGVIO_REQUIRE_FIELD(std::isfinite(mono16_scale) && mono16_scale >= 0.0, kOwner, "mono16_scale",
                        ">= 0 (0 refuses 16-bit images)", mono16_scale);
  STAGVIO_REQUIRE_FIELD(segmentation_tolerance >= 0, kOwner, "segmentation_tolerance", ">= 0 ns",
                        segmentation_tolerance);
  STAGVIO_REQUIRE_FIELD(dynamic_colors.size() < 65535, kOwner, "dynamic_colors", "fewer than 65535 colours",
                        dynamic_colors.size());
  for (const auto& c : dynamic_colors) {
    for (int v : c) STAGVIO_REQUIRE_FIELD(v >= 0 && v <= 255, kOwner, "dynamic_colors", "R, G, B in [0, 255]", v);
  }
  return Status::Ok();
}

cv::Mat RosbagDataset::colorsToInstanceIds(const cv::Mat& bgr, const std::vector<std::array<int, 3>>& dynamic_colors) {
  if (bgr.type() != CV_8UC3) throw InvalidArgumentError("RosbagDataset::colorsToInstanceIds: expected CV_8UC3 BGR");
  cv::Mat ids = cv::Mat::zeros(bgr.size(), CV_16UC1);
  // Packed 0xRRGGBB -> id; a short list, so a linear scan per distinct run is cheap.
  std::vector<std::uint32_t> packed;
  for (const auto& c : dynamic_colors) {
    packed.push_back((static_cast<std::uint32_t>(c[0]) << 16) | (static_cast<std::uint32_t>(c[1]) << 8) |
                     static_cast<std::uint32_t>(c[2]));
  }
  for (int y = 0; y < bgr.rows; ++y) {
    const auto* in = bgr.ptr<cv::Vec3b>(y);
    auto* out = ids.ptr<std::uint16_t>(y);
    std::uint32_t last = 0xFFFFFFFFu;
    std::uint16_t last_id = 0;
    for (int x = 0; x < bgr.cols; ++x) {
      const std::uint32_t p = (static_cast<std::uint32_t>(in[x][2]) << 16) |
                              (static_cast<std::uint32_t>(in[x][1]) << 8) | static_cast<std::uint32_t>(in[x][0]);
      if (p != last) {
        last = p;
        last_id = 0;
        for (std::size_t k = 0; k < packed.size(); ++k) {
          if (packed[k] == p) {
            last_id = static_cast<std::uint16_t>(k + 1);
            break;
          }
        }
      }
      out[x] = last_id;
    }
  }
  return ids;
}

RosbagDatasetOptions rosbagOptions(const Config& config) {
  const std::string source = config.source_path.empty() ? std::string("<string>") : config.source_path;
  RosbagDatasetOptions b;
  cv::FileStorage storage;
  if (!config.source_yaml.empty()) {
    storage = openConfigYaml(config.source_yaml, true, source);
    OptionsReader s(storage.root()["stagvio"], "stagvio", source);
    OptionsReader r = s.child("rosbag");
    r.readString("image_topic", &b.image_topic);
    r.readString("imu_topic", &b.imu_topic);
    r.readString("accel_topic", &b.accel_topic);
    r.readString("gyro_topic", &b.gyro_topic);
    r.readString("ground_truth_topic", &b.ground_truth_topic);
    r.readString("segmentation_topic", &b.segmentation_topic);
    // Split accelerometer/gyro topics replace the default combined one.
    if (!r.has("imu_topic") && (!b.accel_topic.empty() || !b.gyro_topic.empty())) b.imu_topic.clear();
    r.readBool("use_header_stamps", &b.use_header_stamps);
    r.readDouble("mono16_scale", &b.mono16_scale);
    r.readColorList("dynamic_colors", &b.dynamic_colors);
    double tol_s = toSeconds(b.segmentation_tolerance);
    r.readDouble("segmentation_tolerance", &tol_s);
    if (!std::isfinite(tol_s) || tol_s < 0.0 || tol_s > 1.0) {
      r.fail("segmentation_tolerance", "expected seconds in [0, 1]");
    }
    b.segmentation_tolerance = fromSeconds(tol_s);
    r.finish();
  }
  // A stereo rig's second camera: VINS-Fusion's top-level image1_topic
  // (VINS-Fusion's mono configs carry it too: ignored without cam1).
  if (config.cam1) {
    b.image1_topic = "/cam1/image_raw";
    b.image1_width = config.cam1->camera.image_width;
    b.image1_height = config.cam1->camera.image_height;
    if (storage.isOpened()) {
      OptionsReader top(storage.root(), "", source);
      top.readString("image1_topic", &b.image1_topic);
      if (b.image1_topic.empty()) top.fail("image1_topic", "empty: a stereo config (num_of_cam: 2) needs cam1's topic");
      if (b.image1_topic == b.image_topic) {
        top.fail("image1_topic", "is the first camera's topic (stagvio.rosbag.image_topic) too");
      }
    }
  }
  if (Status st = b.validate(); !st.ok()) throw ConfigError(source + ": " + st.message());
  return b;
}

}  // namespace stagvio::dataset
