#pragma once
/// \file dataset/rosbag_dataset.hpp
/// Reader for ROS 1 bags (VIODE and OpenLORIS-Scene are distributed as bags).
/// Optional component: built when Debian's librosbag-storage-dev,
/// libsensor-msgs-dev, libgeometry-msgs-dev and libnav-msgs-dev are present
/// (CMake option STAGVIO_WITH_ROSBAG). No ROS type appears in this header,
/// so programs using stagvio never need ROS; without the component the
/// constructor throws Error saying so (`RosbagDataset::supported()` is false).
///
/// Each stream (camera, IMU, ground truth, segmentation) is read with its
/// own rosbag::View in time order, one message at a time, so memory stays
/// flat however long the bag. Stamps are the messages' header stamps (or the
/// bag's record times, `use_header_stamps: false`).
///
/// Supported messages:
///  - camera: sensor_msgs/Image with encoding mono8, rgb8, bgr8, rgba8, bgra8
///    (converted to grey), mono16/16UC1 (scaled by `mono16_scale` then
///    saturated to 8 bits; refused when mono16_scale is 0), 8UC1; and
///    sensor_msgs/CompressedImage (cv::imdecode: jpeg, png).
///  - IMU: sensor_msgs/Imu on one topic, or split accelerometer and gyroscope
///    topics (OpenLORIS-Scene D435i: /d400/accel/sample, /d400/gyro/sample,
///    at different rates). Split topics are merged onto the gyroscope's
///    stamps: the acceleration is linearly interpolated between the two
///    accelerometer samples around each gyro stamp; gyro samples before the
///    first or after the last accelerometer sample are dropped.
///  - ground truth: nav_msgs/Odometry (VIODE /odometry; velocity from the
///    twist, which ROS defines in the child (body) frame and is rotated into
///    the world frame), geometry_msgs/PoseStamped and
///    geometry_msgs/TransformStamped (velocity by finite difference of the
///    next pose). Poses are taken as T_world_body as published.
///  - segmentation: a colour sensor_msgs/Image (VIODE /cam0/segmentation,
///    one colour per object) or CompressedImage; see `dynamic_colors`.
///
/// Stereo (`image1_topic` set): each frame also carries the second
/// camera's message whose stamp is within `stereo_tolerance` of its own; a
/// frame without one (none on the topic, or undecodable) is returned mono
/// and counted, as are the image1 messages of no frame (stereoCounts()).
/// An image1 image of another size than image1_width x image1_height
/// throws Error (not IoError: replay() stops on it).
///
/// Errors (IoError) name the bag, the topic and the message index: missing
/// topic, wrong message type, unknown encoding, undecodable image, wrong
/// image size, unreadable or corrupt bag.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "stagvio/dataset/dataset.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/export.hpp"
#include "stagvio/core/status.hpp"

namespace stagvio::dataset {

struct STAGVIO_EXPORT RosbagDatasetOptions {
  std::string image_topic = "/cam0/image_raw";  ///< sensor_msgs/Image or CompressedImage
  /// The second camera of a stereo rig (sensor_msgs/Image or
  /// CompressedImage); "" = mono. rosbagOptions sets it for a stereo config.
  std::string image1_topic;
  /// sensor_msgs/Imu with both gyro and accel. Leave empty and set
  /// accel_topic + gyro_topic for split IMU topics.
  std::string imu_topic = "/imu0";
  std::string accel_topic;  ///< sensor_msgs/Imu, only linear_acceleration used (split IMU)
  std::string gyro_topic;   ///< sensor_msgs/Imu, only angular_velocity used (split IMU)
  /// nav_msgs/Odometry, geometry_msgs/PoseStamped or TransformStamped; "" = none.
  std::string ground_truth_topic;
  /// Colour segmentation image (sensor_msgs/Image or CompressedImage); "" = none.
  std::string segmentation_topic;
  /// true: header.stamp; false: the time the message was recorded into the bag.
  bool use_header_stamps = true;
  /// Expected camera image size, px; 0 = accept any (the pipeline checks it too).
  int image_width = 0;
  int image_height = 0;
  /// Expected image1 size, px; 0 = accept any (rosbagOptions: cam1's camera).
  int image1_width = 0;
  int image1_height = 0;
  /// An image1 message belongs to the frame whose stamp is within this, ns.
  Duration stereo_tolerance = kStereoStampTolerance;
  /// mono16 / 16UC1 images: grey8 = clamp(value * mono16_scale); 0 refuses them.
  double mono16_scale = 1.0 / 256.0;
  /// Segmentation colours (R, G, B, each 0..255) of the dynamic objects. The
  /// k-th colour (0-based) becomes instance id k + 1, every other colour is
  /// static (0). The palette is the dataset's: for VIODE, take the colours of
  /// its dynamic objects from the dataset's documentation; stagvio does not
  /// ship one.
  std::vector<std::array<int, 3>> dynamic_colors;
  /// An image's segmentation is the segmentation message whose stamp is
  /// within this of the image's, ns.
  Duration segmentation_tolerance = 1000000;  // 1 ms

  Status validate() const;
};

/// The `stagvio.rosbag` section of a config (docs/datasets.md): defaults
/// for absent keys; ConfigError naming the key for unknown keys or bad values.
/// A stereo config (`config.cam1`) also sets image1_topic from the top-level
/// VINS-Fusion key `image1_topic` (default /cam1/image_raw, VIODE's) and
/// image1_width/height from cam1's camera; a mono config ignores image1_topic.
STAGVIO_EXPORT RosbagDatasetOptions rosbagOptions(const Config& config);

class STAGVIO_EXPORT RosbagDataset final : public IDataset {
 public:
  /// Opens the bag and checks that every configured topic exists and carries
  /// a supported type. Throws IoError naming the bag (and topic), Error when
  /// stagvio was built without ROS bag support, InvalidArgumentError for
  /// invalid options.
  RosbagDataset(const std::string& bag_path, const RosbagDatasetOptions& options);
  ~RosbagDataset() override;
  RosbagDataset(const RosbagDataset&) = delete;
  RosbagDataset& operator=(const RosbagDataset&) = delete;

  /// Whether this build of stagvio can read bags.
  static bool supported();

  std::string source() const override;
  std::size_t imageCount() const override;
  bool nextImage(ImageFrame* frame) override;
  std::string currentImageName() const override;
  bool nextImu(ImuSample* sample) override;
  bool hasGroundTruth() const override;
  eval::Trajectory groundTruth() override;
  /// Velocity: see the file comment; biases are zero (bags carry none).
  NavState groundTruthStateAt(Timestamp stamp) override;
  /// The segmentation topic as instance ids (null without segmentation_topic).
  /// Look-ups must come in non-decreasing stamp order (the source streams).
  std::shared_ptr<segmentation::IInstanceImageSource> instanceImages() override;
  bool isStereo() const override;
  StereoPairingCounts stereoCounts() const override;

  /// Maps a colour segmentation image (CV_8UC3, BGR order as OpenCV stores
  /// it) to instance ids (CV_16UC1) with `dynamic_colors` (RGB). Exposed for
  /// tests and for hosts that read segmentation some other way.
  static cv::Mat colorsToInstanceIds(const cv::Mat& bgr, const std::vector<std::array<int, 3>>& dynamic_colors);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagvio::dataset
