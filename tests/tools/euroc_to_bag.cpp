// Test helper: converts an EuRoC/ASL folder written by `stagvio sim` into a
// ROS 1 bag with VIODE's topic names (/cam0/image_raw mono8, /cam1/image_raw
// for a stereo folder (`stagvio sim --stereo`), /imu0,
// /odometry, /cam0/segmentation as an rgb8 colour image with instance id k
// drawn as RGB (k % 256, k / 256, 0)), plus two configs next to the bag:
// BAG_folder.yaml (the folder run, oracle segmenter on the instance PNGs)
// and BAG_bag.yaml (the same for the bag, masks from the segmentation topic;
// the sim's box segmenter with --no-segmentation).
//
//   stagvio_euroc_to_bag SEQ OUT.bag [--no-segmentation]
//
// --no-segmentation leaves /cam0/segmentation out (a smaller bag, e.g. for
// measuring memory on a long sequence).

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "stagvio/dataset/euroc_dataset.hpp"
#include "support/ros_messages.hpp"

namespace fs = std::filesystem;
using stagvio::Timestamp;

namespace {

using stagvio::test::rawImage;
using stagvio::test::rosTime;

std::string readText(const fs::path& p) {
  std::ifstream f(p);
  if (!f) throw std::runtime_error("cannot read " + p.string());
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Replaces exactly one occurrence, so a change in the simulator's config fails loudly.
std::string replaceOnce(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  if (at == std::string::npos) throw std::runtime_error("sim config has no '" + from + "'");
  return s.replace(at, from.size(), to);
}

}  // namespace

int main(int argc, char** argv) {
  const bool segmentation = !(argc == 4 && std::string(argv[3]) == "--no-segmentation");
  if (argc != 3 && segmentation) {
    std::cerr << "usage: stagvio_euroc_to_bag SEQ OUT.bag [--no-segmentation]\n";
    return 2;
  }
  try {
    const fs::path seq = fs::absolute(argv[1]), out = fs::absolute(argv[2]);
    stagvio::dataset::EurocDatasetOptions options;
    options.stereo = fs::is_directory(seq / "mav0" / "cam1");
    stagvio::dataset::EurocDataset ds(seq.string(), options);
    const std::string instances = ds.instancesDir();
    if (instances.empty() || ds.groundTruthPath().empty()) throw std::runtime_error("needs a stagvio sim sequence");
    rosbag::Bag bag;
    bag.open(out.string(), rosbag::bagmode::Write);
    int max_id = 0;
    for (std::size_t i = 0; i < ds.imageCount(); ++i) {
      const stagvio::ImageFrame f = ds.loadImage(i);
      bag.write("/cam0/image_raw", rosTime(f.stamp), rawImage(f.image, "mono8", f.stamp));
      if (options.stereo) {
        if (!f.isStereo()) throw std::runtime_error("no cam1 image for t=" + std::to_string(f.stamp));
        bag.write("/cam1/image_raw", rosTime(f.stamp), rawImage(f.image_cam1, "mono8", f.stamp));
      }
      if (!segmentation) continue;
      const cv::Mat ids = cv::imread(instances + "/" + std::to_string(f.stamp) + ".png", cv::IMREAD_UNCHANGED);
      if (ids.type() != CV_16UC1) throw std::runtime_error("bad instance image for t=" + std::to_string(f.stamp));
      cv::Mat rgb(ids.size(), CV_8UC3);
      for (int y = 0; y < ids.rows; ++y) {
        for (int x = 0; x < ids.cols; ++x) {
          const int k = ids.at<std::uint16_t>(y, x);
          max_id = std::max(max_id, k);
          rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>(k % 256), static_cast<std::uint8_t>(k / 256), 0);
        }
      }
      bag.write("/cam0/segmentation", rosTime(f.stamp), rawImage(rgb, "rgb8", f.stamp));
    }
    stagvio::ImuSample s;
    while (ds.nextImu(&s)) {
      sensor_msgs::Imu m;
      m.header.stamp = rosTime(s.stamp);
      m.angular_velocity.x = s.gyro.x();
      m.angular_velocity.y = s.gyro.y();
      m.angular_velocity.z = s.gyro.z();
      m.linear_acceleration.x = s.accel.x();
      m.linear_acceleration.y = s.accel.y();
      m.linear_acceleration.z = s.accel.z();
      bag.write("/imu0", rosTime(s.stamp), m);
    }
    // Ground truth: EuRoC rows (t, p, q wxyz, v_world, ...) as odometry with
    // the twist in the body frame, as nav_msgs/Odometry defines it.
    std::ifstream gt(ds.groundTruthPath());
    std::string line;
    while (std::getline(gt, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::vector<double> v;
      std::istringstream is(line);
      std::string field;
      std::getline(is, field, ',');
      const Timestamp t = std::stoll(field);
      while (std::getline(is, field, ',')) v.push_back(std::stod(field));
      if (v.size() < 10) throw std::runtime_error("bad ground-truth line: " + line);
      const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
      const Eigen::Vector3d v_body = q.normalized().conjugate() * Eigen::Vector3d(v[7], v[8], v[9]);
      nav_msgs::Odometry o;
      o.header.stamp = rosTime(t);
      o.pose.pose.position.x = v[0];
      o.pose.pose.position.y = v[1];
      o.pose.pose.position.z = v[2];
      o.pose.pose.orientation.w = v[3];
      o.pose.pose.orientation.x = v[4];
      o.pose.pose.orientation.y = v[5];
      o.pose.pose.orientation.z = v[6];
      o.twist.twist.linear.x = v_body.x();
      o.twist.twist.linear.y = v_body.y();
      o.twist.twist.linear.z = v_body.z();
      bag.write("/odometry", rosTime(t), o);
    }
    bag.close();

    // Configs: the sim's own, with absolute paths and the oracle segmenter.
    std::string base = readText(seq / "config.yaml");
    base = replaceOnce(base, "file: mav0/stagvio/detections.csv", "file: " + (seq / "mav0/stagvio/detections.csv").string());
    if (segmentation) base = replaceOnce(base, "    type: box\n", "    type: oracle\n");
    if (options.stereo) {
      base = replaceOnce(base, "cam1_calib: cam1_pinhole.yaml", "cam1_calib: " + (seq / "cam1_pinhole.yaml").string());
    }
    const std::string oracle_line = "    oracle: { instances_dir: mav0/cam0/instances }\n";
    const std::string folder = replaceOnce(base, oracle_line, "    oracle: { instances_dir: " + instances + " }\n");
    std::string colours;
    for (int k = 1; k <= max_id; ++k) {
      colours += (k > 1 ? ", [" : "[") + std::to_string(k % 256) + ", " + std::to_string(k / 256) + ", 0]";
    }
    const std::string bag_cfg = replaceOnce(
        replaceOnce(base, oracle_line, ""), "stagvio:\n",
        "stagvio:\n  rosbag:\n    ground_truth_topic: /odometry\n" +
            (segmentation ? "    segmentation_topic: /cam0/segmentation\n    dynamic_colors: [" + colours + "]\n"
                          : std::string()));
    const fs::path stem = out.parent_path() / out.stem();
    std::ofstream(stem.string() + "_folder.yaml") << folder;
    std::ofstream(stem.string() + "_bag.yaml") << bag_cfg;
    std::cout << "wrote " << out.string() << ": " << ds.imageCount() << " frames" << (options.stereo ? " (stereo)" : "")
              << ", " << max_id << " instance ids\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "stagvio_euroc_to_bag: " << e.what() << '\n';
    return 1;
  }
}
