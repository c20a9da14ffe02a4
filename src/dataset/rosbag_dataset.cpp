// RosbagDataset with ROS 1 bag support (built when STAGVIO_WITH_ROSBAG found
// the packages; rosbag_dataset_stub.cpp otherwise). Every ROS type stays in
// this file.

#include "stagvio/dataset/rosbag_dataset.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "stagvio/segmentation/oracle_segmenter.hpp"

namespace stagvio::dataset {

namespace {

const char* const kImage = "sensor_msgs/Image";
const char* const kCompressed = "sensor_msgs/CompressedImage";
const char* const kImu = "sensor_msgs/Imu";
const char* const kOdometry = "nav_msgs/Odometry";
const char* const kPose = "geometry_msgs/PoseStamped";
const char* const kTransform = "geometry_msgs/TransformStamped";

// Walks the bag's top-level records (int32 header length, header, int32
// data length, data) and refuses one that claims more bytes than the file
// has: rosbag_storage allocates a claimed length before reading it (4 GiB
// from 4 corrupt bytes; found by fuzz_rosbag).
void checkRecordLengths(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return;  // rosbag reports it
  f.seekg(0, std::ios::end);
  const std::int64_t size = static_cast<std::int64_t>(f.tellg());
  std::int64_t pos = 13;  // "#ROSBAG V2.0\n"
  while (pos + 4 <= size) {
    for (int part = 0; part < 2; ++part) {
      std::uint32_t len = 0;
      f.seekg(pos);
      if (!f.read(reinterpret_cast<char*>(&len), 4)) return;
      pos += 4;
      if (static_cast<std::int64_t>(len) > size - pos) {
        throw IoError(path + ": cannot read as a ROS 1 bag: a record at byte " + std::to_string(pos - 4) +
                      " claims " + std::to_string(len) + " bytes, the file has " + std::to_string(size - pos) +
                      " left (truncated or corrupt)");
      }
      if (part == 0) {
        // The header's fields (int32 length, "name=value"): ros::Header::parse
        // reads a field's claimed length without a bound (heap overflow).
        std::string header(len, '\0');
        if (!f.read(header.data(), static_cast<std::streamsize>(len))) return;
        std::size_t p = 0;
        while (p + 4 <= header.size()) {
          std::uint32_t flen = 0;
          std::memcpy(&flen, header.data() + p, 4);
          p += 4;
          if (flen > header.size() - p) {
            throw IoError(path + ": cannot read as a ROS 1 bag: a header field at byte " +
                          std::to_string(pos + static_cast<std::int64_t>(p) - 4) + " claims " + std::to_string(flen) +
                          " bytes, its header has " + std::to_string(header.size() - p) + " left (corrupt)");
          }
          p += flen;
        }
      }
      pos += len;
    }
  }
}

std::unique_ptr<rosbag::Bag> openBag(const std::string& path) {
  checkRecordLengths(path);
  auto bag = std::make_unique<rosbag::Bag>();
  try {
    bag->open(path, rosbag::bagmode::Read);
  } catch (const std::exception& e) {
    throw IoError(path + ": cannot read as a ROS 1 bag: " + e.what());
  }
  return bag;
}

// One topic read in time order through its own Bag (own file handle and
// chunk cache), so interleaved streams do not re-read each other's chunks.
class TopicStream {
 public:
  TopicStream(const std::string& path, const std::string& topic, const std::vector<std::string>& types)
      : path_(path), topic_(topic), bag_(openBag(path)) {
    try {
      view_ = std::make_unique<rosbag::View>(*bag_, rosbag::TopicQuery(topic));
      const auto conns = view_->getConnections();
      if (conns.empty()) {
        rosbag::View all(*bag_);
        std::set<std::string> topics;
        for (const rosbag::ConnectionInfo* c : all.getConnections()) topics.insert(c->topic + " (" + c->datatype + ")");
        std::string list;
        for (const std::string& t : topics) list += (list.empty() ? "" : ", ") + t;
        throw IoError(path + ": topic " + topic + " not found in the bag (topics: " + (list.empty() ? "none" : list) +
                      ")");
      }
      for (const rosbag::ConnectionInfo* c : conns) {
        if (std::find(types.begin(), types.end(), c->datatype) == types.end()) {
          std::string want;
          for (const std::string& t : types) want += (want.empty() ? "" : " or ") + t;
          throw IoError(path + ": topic " + topic + " carries " + c->datatype + ", expected " + want);
        }
      }
      if (conns.size() == 1) type_ = conns.front()->datatype;
      size_ = view_->size();
      it_ = view_->begin();
    } catch (const IoError&) {
      throw;
    } catch (const std::exception& e) {
      throw IoError(path + ": topic " + topic + ": cannot index the bag: " + e.what());
    }
  }

  std::size_t size() const { return size_; }
  const std::string& topic() const { return topic_; }
  /// Index of the message returned by the last next() (0-based).
  std::size_t index() const { return index_ == 0 ? 0 : index_ - 1; }
  std::string where() const { return path_ + " topic " + topic_ + " message " + std::to_string(index()); }

  /// The next message; null at the end. The message's own type is kept in
  /// `datatype`.
  const rosbag::MessageInstance* next() {
    try {
      // At the end it stays there: a call after the end returns null again
      // (incrementing the end iterator crashes in rosbag_storage).
      if (started_ && it_ != view_->end()) ++it_;
      started_ = true;
      if (it_ == view_->end()) return nullptr;
      ++index_;
      current_ = &*it_;
      return current_;
    } catch (const std::exception& e) {
      ++index_;
      throw IoError(where() + ": cannot read: " + e.what());
    }
  }

  /// Deserializes the current message as T; IoError naming the message when
  /// its type differs or its data is truncated.
  template <typename T>
  boost::shared_ptr<T> as(const rosbag::MessageInstance& m) const {
    boost::shared_ptr<T> p;
    try {
      p = m.instantiate<T>();
    } catch (const std::exception& e) {
      throw IoError(where() + ": cannot deserialize " + m.getDataType() + ": " + e.what());
    }
    if (!p) throw IoError(where() + ": unexpected message type " + m.getDataType());
    return p;
  }

 private:
  std::string path_, topic_, type_;
  std::unique_ptr<rosbag::Bag> bag_;
  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
  const rosbag::MessageInstance* current_ = nullptr;
  bool started_ = false;
  std::size_t index_ = 0, size_ = 0;
};

Timestamp stampOf(const ros::Time& header, const rosbag::MessageInstance& m, bool use_header) {
  return static_cast<Timestamp>(use_header ? header.toNSec() : m.getTime().toNSec());
}

// A sensor_msgs/Image as an OpenCV matrix; `grey` picks CV_8UC1, else CV_8UC3 BGR.
cv::Mat decodeRaw(const sensor_msgs::Image& m, bool grey, double mono16_scale, const std::string& where) {
  const std::string& enc = m.encoding;
  int type = -1;
  if (enc == "mono8" || enc == "8UC1") type = CV_8UC1;
  else if (enc == "rgb8" || enc == "bgr8" || enc == "8UC3") type = CV_8UC3;
  else if (enc == "rgba8" || enc == "bgra8" || enc == "8UC4") type = CV_8UC4;
  else if (enc == "mono16" || enc == "16UC1") type = CV_16UC1;
  else {
    throw IoError(where + ": unsupported image encoding '" + enc +
                  "' (supported: mono8, rgb8, bgr8, rgba8, bgra8, mono16, 8UC1, 8UC3, 8UC4, 16UC1)");
  }
  const std::size_t row_bytes = static_cast<std::size_t>(m.width) * CV_ELEM_SIZE(type);
  if (m.width == 0 || m.height == 0 || m.step < row_bytes ||
      m.data.size() < static_cast<std::size_t>(m.step) * m.height) {
    throw IoError(where + ": image data does not match " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                  " " + enc + " with step " + std::to_string(m.step) + " (" + std::to_string(m.data.size()) +
                  " bytes)");
  }
  const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width), type,
                     const_cast<std::uint8_t*>(m.data.data()), m.step);
  cv::Mat out;
  if (type == CV_16UC1) {
    if (!(mono16_scale > 0.0)) throw IoError(where + ": " + enc + " image refused (mono16_scale is 0)");
    cv::Mat v = view;
    if (m.is_bigendian) {
      v = view.clone();
      for (int y = 0; y < v.rows; ++y) {
        auto* row = v.ptr<std::uint16_t>(y);
        for (int x = 0; x < v.cols; ++x) row[x] = static_cast<std::uint16_t>((row[x] >> 8) | (row[x] << 8));
      }
    }
    v.convertTo(out, CV_8U, mono16_scale);  // saturating
    if (!grey) cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
    return out;
  }
  const bool rgb_order = enc == "rgb8" || enc == "rgba8";
  if (type == CV_8UC1) {
    if (grey) return view.clone();
    cv::cvtColor(view, out, cv::COLOR_GRAY2BGR);
  } else if (type == CV_8UC3) {
    if (grey) cv::cvtColor(view, out, rgb_order ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
    else if (rgb_order) cv::cvtColor(view, out, cv::COLOR_RGB2BGR);
    else out = view.clone();
  } else {
    if (grey) cv::cvtColor(view, out, rgb_order ? cv::COLOR_RGBA2GRAY : cv::COLOR_BGRA2GRAY);
    else cv::cvtColor(view, out, rgb_order ? cv::COLOR_RGBA2BGR : cv::COLOR_BGRA2BGR);
  }
  return out;
}

// Decodes the current message of `s` (Image or CompressedImage), with its stamp.
cv::Mat decodeImage(const TopicStream& s, const rosbag::MessageInstance& m, bool grey, const RosbagDatasetOptions& o,
                    Timestamp* stamp) {
  if (m.getDataType() == kCompressed) {
    const auto c = s.as<sensor_msgs::CompressedImage>(m);
    *stamp = stampOf(c->header.stamp, m, o.use_header_stamps);
    cv::Mat img;
    try {
      if (!c->data.empty()) img = cv::imdecode(c->data, grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      img.release();
    }
    if (img.empty()) throw IoError(s.where() + ": cannot decode the compressed image (format '" + c->format + "')");
    return img;
  }
  const auto r = s.as<sensor_msgs::Image>(m);
  *stamp = stampOf(r->header.stamp, m, o.use_header_stamps);
  return decodeRaw(*r, grey, o.mono16_scale, s.where());
}

const std::vector<std::string>& imageTypes() {
  static const std::vector<std::string> t = {kImage, kCompressed};
  return t;
}
const std::vector<std::string>& gtTypes() {
  static const std::vector<std::string> t = {kOdometry, kPose, kTransform};
  return t;
}

struct GtSample {
  Timestamp stamp = 0;
  Pose3 T_world_body;
  bool has_velocity = false;
  Eigen::Vector3d v_body = Eigen::Vector3d::Zero();  // twist in the child frame
};

Pose3 toPose(const geometry_msgs::Point& p, const geometry_msgs::Quaternion& q) {
  return Pose3(Eigen::Quaterniond(q.w, q.x, q.y, q.z).normalized(), Eigen::Vector3d(p.x, p.y, p.z));
}

bool nextGt(TopicStream& s, const RosbagDatasetOptions& o, GtSample* g) {
  const rosbag::MessageInstance* m = s.next();
  if (m == nullptr) return false;
  const std::string type = m->getDataType();
  if (type == kOdometry) {
    const auto od = s.as<nav_msgs::Odometry>(*m);
    g->stamp = stampOf(od->header.stamp, *m, o.use_header_stamps);
    g->T_world_body = toPose(od->pose.pose.position, od->pose.pose.orientation);
    g->has_velocity = true;
    g->v_body = Eigen::Vector3d(od->twist.twist.linear.x, od->twist.twist.linear.y, od->twist.twist.linear.z);
  } else if (type == kPose) {
    const auto ps = s.as<geometry_msgs::PoseStamped>(*m);
    g->stamp = stampOf(ps->header.stamp, *m, o.use_header_stamps);
    g->T_world_body = toPose(ps->pose.position, ps->pose.orientation);
    g->has_velocity = false;
  } else {
    const auto ts = s.as<geometry_msgs::TransformStamped>(*m);
    g->stamp = stampOf(ts->header.stamp, *m, o.use_header_stamps);
    const auto& t = ts->transform.translation;
    const auto& q = ts->transform.rotation;
    g->T_world_body = Pose3(Eigen::Quaterniond(q.w, q.x, q.y, q.z).normalized(), Eigen::Vector3d(t.x, t.y, t.z));
    g->has_velocity = false;
  }
  if (!g->T_world_body.allFinite()) throw IoError(s.where() + ": non-finite ground-truth pose");
  return true;
}

// The segmentation topic as instance ids, streaming with one message of
// look-ahead (frames ask in time order).
class BagInstanceSource final : public segmentation::IInstanceImageSource {
 public:
  BagInstanceSource(const std::string& path, const RosbagDatasetOptions& o)
      : options_(o), stream_(path, o.segmentation_topic, imageTypes()) {}

  cv::Mat instanceImage(const ImageFrame& frame) override {
    const Timestamp tol = options_.segmentation_tolerance;
    while (true) {
      if (!has_) {
        const rosbag::MessageInstance* m = stream_.next();
        if (m == nullptr) break;
        bgr_ = decodeImage(stream_, *m, false, options_, &stamp_);
        where_ = stream_.where();
        has_ = true;
      }
      if (stamp_ + tol < frame.stamp) {  // older than the frame: drop
        has_ = false;
        continue;
      }
      if (stamp_ > frame.stamp + tol) break;  // newer: keep for a later frame
      if (bgr_.size() != frame.image.size()) {
        throw IoError(where_ + ": segmentation is " + std::to_string(bgr_.cols) + "x" + std::to_string(bgr_.rows) +
                      ", the frame is " + std::to_string(frame.image.cols) + "x" + std::to_string(frame.image.rows));
      }
      return RosbagDataset::colorsToInstanceIds(bgr_, options_.dynamic_colors);
    }
    throw IoError(stream_.where() + ": no segmentation within " + std::to_string(tol) + " ns of the frame at t=" +
                  std::to_string(frame.stamp) + " ns");
  }

 private:
  RosbagDatasetOptions options_;
  TopicStream stream_;
  bool has_ = false;
  Timestamp stamp_ = 0;
  cv::Mat bgr_;
  std::string where_;
};

}  // namespace

struct RosbagDataset::Impl {
  std::string path;
  RosbagDatasetOptions o;
  std::unique_ptr<TopicStream> images, imu, accel, gyro;
  std::string current_image;
  // Stereo: image1_topic with one message of look-ahead (frames come in time order).
  std::unique_ptr<TopicStream> images1;
  bool have1 = false;      // a look-ahead message is held
  bool decoded1 = false;   // ... and it decoded (else it pairs, but leaves its frame mono)
  bool ended1 = false;     // the cam0 stream ended and the rest of image1 is counted
  std::size_t read1 = 0;   // image1 messages taken from the stream
  Timestamp stamp1 = 0;
  cv::Mat image1;
  std::string where1;
  StereoPairingCounts stereo;

  // The image1 message within the tolerance of `stamp` (older ones are
  // passed over and counted); empty when there is none or it does not decode.
  cv::Mat pairedImage1(Timestamp stamp) {
    const Duration tol = o.stereo_tolerance;
    while (true) {
      if (!have1) {
        const rosbag::MessageInstance* m = images1->next();
        if (m == nullptr) return cv::Mat();
        ++read1;
        stamp1 = -1;
        try {
          image1 = decodeImage(*images1, *m, true, o, &stamp1);
          decoded1 = true;
        } catch (const IoError&) {
          image1.release();
          decoded1 = false;
          if (stamp1 < 0) {  // not even a stamp: it belongs to no frame
            ++stereo.cam1_unmatched;
            continue;
          }
        }
        where1 = images1->where();
        have1 = true;
      }
      if (stamp1 + tol < stamp) {  // older than the frame: no frame of its own
        have1 = false;
        ++stereo.cam1_unmatched;
        continue;
      }
      if (stamp1 > stamp + tol) return cv::Mat();  // newer: kept for a later frame
      have1 = false;
      if (!decoded1) return cv::Mat();
      if ((o.image1_width > 0 && image1.cols != o.image1_width) ||
          (o.image1_height > 0 && image1.rows != o.image1_height)) {
        throw Error(where1 + ": image is " + std::to_string(image1.cols) + "x" + std::to_string(image1.rows) +
                    ", cam1's camera (cam1_calib) is " + std::to_string(o.image1_width) + "x" +
                    std::to_string(o.image1_height));
      }
      return std::move(image1);
    }
  }

  // At the end of the frames: every image1 message not yet paired is unmatched.
  void endImages1() {
    if (ended1) return;
    ended1 = true;
    stereo.cam1_unmatched += (have1 ? 1 : 0) + (images1->size() - read1);
    have1 = false;
  }
  // Split IMU: the accelerometer samples around the current gyro stamp.
  bool have_a0 = false, have_a1 = false;
  Timestamp a0_t = 0, a1_t = 0;
  Eigen::Vector3d a0 = Eigen::Vector3d::Zero(), a1 = Eigen::Vector3d::Zero();
  std::shared_ptr<segmentation::IInstanceImageSource> instances;

  bool readImu(TopicStream& s, Timestamp* t, Eigen::Vector3d* gyro, Eigen::Vector3d* accel) {
    const rosbag::MessageInstance* m = s.next();
    if (m == nullptr) return false;
    const auto imu = s.as<sensor_msgs::Imu>(*m);
    *t = stampOf(imu->header.stamp, *m, o.use_header_stamps);
    *gyro = Eigen::Vector3d(imu->angular_velocity.x, imu->angular_velocity.y, imu->angular_velocity.z);
    *accel = Eigen::Vector3d(imu->linear_acceleration.x, imu->linear_acceleration.y, imu->linear_acceleration.z);
    return true;
  }
};

bool RosbagDataset::supported() { return true; }

RosbagDataset::RosbagDataset(const std::string& bag_path, const RosbagDatasetOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (Status s = options.validate(); !s.ok()) throw InvalidArgumentError(bag_path + ": " + s.message());
  Impl& d = *impl_;
  d.path = bag_path;
  d.o = options;
  openBag(bag_path);  // a clear error for a missing or corrupt file before any topic check
  d.images = std::make_unique<TopicStream>(bag_path, options.image_topic, imageTypes());
  if (!options.image1_topic.empty()) {
    d.images1 = std::make_unique<TopicStream>(bag_path, options.image1_topic, imageTypes());
  }
  if (!options.imu_topic.empty()) {
    d.imu = std::make_unique<TopicStream>(bag_path, options.imu_topic, std::vector<std::string>{kImu});
  } else {
    d.accel = std::make_unique<TopicStream>(bag_path, options.accel_topic, std::vector<std::string>{kImu});
    d.gyro = std::make_unique<TopicStream>(bag_path, options.gyro_topic, std::vector<std::string>{kImu});
  }
  if (!options.ground_truth_topic.empty()) TopicStream(bag_path, options.ground_truth_topic, gtTypes());
  if (!options.segmentation_topic.empty()) d.instances = std::make_shared<BagInstanceSource>(bag_path, options);
}

RosbagDataset::~RosbagDataset() = default;

std::string RosbagDataset::source() const { return impl_->path; }
std::size_t RosbagDataset::imageCount() const { return impl_->images->size(); }
std::string RosbagDataset::currentImageName() const { return impl_->current_image; }

bool RosbagDataset::nextImage(ImageFrame* frame) {
  Impl& d = *impl_;
  const rosbag::MessageInstance* m = d.images->next();
  if (m == nullptr) {
    if (d.images1) d.endImages1();
    return false;
  }
  d.current_image = d.images->where();
  ImageFrame f;
  f.seq = d.images->index();
  f.image = decodeImage(*d.images, *m, true, d.o, &f.stamp);
  if ((d.o.image_width > 0 && f.image.cols != d.o.image_width) ||
      (d.o.image_height > 0 && f.image.rows != d.o.image_height)) {
    throw IoError(d.current_image + ": image is " + std::to_string(f.image.cols) + "x" + std::to_string(f.image.rows) +
                  ", expected " + std::to_string(d.o.image_width) + "x" + std::to_string(d.o.image_height));
  }
  if (d.images1) {
    f.image_cam1 = d.pairedImage1(f.stamp);
    ++(f.isStereo() ? d.stereo.frames : d.stereo.frames_missing_cam1);
  }
  *frame = std::move(f);
  return true;
}

bool RosbagDataset::isStereo() const { return impl_->images1 != nullptr; }
StereoPairingCounts RosbagDataset::stereoCounts() const { return impl_->stereo; }

bool RosbagDataset::nextImu(ImuSample* sample) {
  Impl& d = *impl_;
  Eigen::Vector3d g, a;
  if (d.imu) {
    if (!d.readImu(*d.imu, &sample->stamp, &g, &a)) return false;
    sample->gyro = g;
    sample->accel = a;
    return true;
  }
  // Split topics: each gyro sample gets the accelerometer interpolated at its stamp.
  while (true) {
    Timestamp t = 0;
    if (!d.readImu(*d.gyro, &t, &g, &a)) return false;
    while (!d.have_a1 || d.a1_t < t) {
      Timestamp at = 0;
      Eigen::Vector3d unused, acc;
      if (!d.readImu(*d.accel, &at, &unused, &acc)) return false;  // no accel after t: the rest is dropped
      d.a0 = d.a1;
      d.a0_t = d.a1_t;
      d.have_a0 = d.have_a1;
      d.a1 = acc;
      d.a1_t = at;
      d.have_a1 = true;
    }
    Eigen::Vector3d acc;
    if (d.a1_t == t) {
      acc = d.a1;
    } else if (!d.have_a0 || d.a1_t <= d.a0_t) {
      continue;  // before the first accelerometer sample (or duplicate stamps): dropped
    } else {
      const double w = static_cast<double>(t - d.a0_t) / static_cast<double>(d.a1_t - d.a0_t);
      acc = (1.0 - w) * d.a0 + w * d.a1;
    }
    sample->stamp = t;
    sample->gyro = g;
    sample->accel = acc;
    return true;
  }
}

bool RosbagDataset::hasGroundTruth() const { return !impl_->o.ground_truth_topic.empty(); }

eval::Trajectory RosbagDataset::groundTruth() {
  if (!hasGroundTruth()) throw IoError(impl_->path + ": no ground_truth_topic configured");
  TopicStream s(impl_->path, impl_->o.ground_truth_topic, gtTypes());
  eval::Trajectory t;
  GtSample g;
  while (nextGt(s, impl_->o, &g)) {
    if (!t.empty() && g.stamp < t.stamps.back()) {
      throw IoError(s.where() + ": ground-truth stamp goes backwards");
    }
    t.add(g.stamp, g.T_world_body);
  }
  return t;
}

NavState RosbagDataset::groundTruthStateAt(Timestamp stamp) {
  if (!hasGroundTruth()) throw IoError(impl_->path + ": no ground_truth_topic configured");
  TopicStream s(impl_->path, impl_->o.ground_truth_topic, gtTypes());
  GtSample g;
  while (nextGt(s, impl_->o, &g)) {
    if (g.stamp < stamp) continue;
    NavState n;
    n.stamp = g.stamp;
    n.T_world_body = g.T_world_body;
    if (g.has_velocity) {
      n.v_world = g.T_world_body.rotation() * g.v_body;
    } else {
      GtSample next;
      if (nextGt(s, impl_->o, &next) && next.stamp > g.stamp) {
        n.v_world = (next.T_world_body.translation() - g.T_world_body.translation()) / toSeconds(next.stamp - g.stamp);
      }
    }
    return n;
  }
  throw IoError(impl_->path + " topic " + impl_->o.ground_truth_topic + ": no ground truth at or after t=" +
                std::to_string(stamp) + " ns");
}

std::shared_ptr<segmentation::IInstanceImageSource> RosbagDataset::instanceImages() { return impl_->instances; }

}  // namespace stagvio::dataset
