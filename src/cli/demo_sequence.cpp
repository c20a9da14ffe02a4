#include "demo_sequence.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace stagvio::cli {

namespace {
constexpr int kWidth = 752;
constexpr int kHeight = 480;
constexpr double kFocal = 376.0;

cv::Mat texture(cv::Size size, std::mt19937& rng, int blobs, int base) {
  cv::Mat img(size, CV_8UC1, cv::Scalar(base));
  std::uniform_int_distribution<int> ux(0, size.width - 1), uy(0, size.height - 1), ur(3, 18), ug(0, 255);
  for (int i = 0; i < blobs; ++i) {
    const cv::Point c(ux(rng), uy(rng));
    if (i % 2 == 0) {
      cv::circle(img, c, ur(rng), cv::Scalar(ug(rng)), cv::FILLED, cv::LINE_AA);
    } else {
      cv::rectangle(img, c, c + cv::Point(ur(rng) * 2, ur(rng)), cv::Scalar(ug(rng)), cv::FILLED);
    }
  }
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}
}  // namespace

DemoSequence::DemoSequence(const DemoSequenceOptions& options) : options_(options) {
  std::mt19937 rng(options_.seed);
  const int width = kWidth + static_cast<int>(std::ceil(options_.pan_px_per_frame * options_.frames)) + 8;
  backdrop_ = texture(cv::Size(width, kHeight), rng, width * kHeight / 400, 90);
  std::uniform_real_distribution<double> uy(80.0, kHeight - 200.0), uv(-9.0, 9.0), uw(120.0, 220.0);
  for (int k = 0; k < options_.objects; ++k) {
    Object o;
    const int w = static_cast<int>(uw(rng));
    o.texture = texture(cv::Size(w, static_cast<int>(0.8 * w)), rng, w / 2, 200);
    const double vx = (k % 2 == 0 ? 1.0 : -1.0) * (4.0 + std::abs(uv(rng)));
    o.velocity = {vx, 0.3 * uv(rng) / 9.0};
    o.start = {vx > 0 ? 40.0 + 150.0 * k : kWidth - 40.0 - w - 150.0 * k, uy(rng)};
    objects_.push_back(std::move(o));
  }
}

CameraOptions DemoSequence::camera() const {
  CameraOptions c;
  c.image_width = kWidth;
  c.image_height = kHeight;
  c.fx = c.fy = kFocal;
  c.cx = kWidth / 2.0;
  c.cy = kHeight / 2.0;
  return c;
}

DemoFrame DemoSequence::frame(int i) const {
  DemoFrame out;
  const Duration frame_ns = fromSeconds(1.0 / options_.fps);
  out.frame.stamp = 1'000'000'000 + i * frame_ns;
  out.frame.seq = static_cast<std::uint64_t>(i);

  const int x0 = static_cast<int>(std::lround(options_.pan_px_per_frame * i));
  out.frame.image = backdrop_(cv::Rect(x0, 0, kWidth, kHeight)).clone();
  for (const Object& o : objects_) {
    const cv::Point2d tl = o.start + o.velocity * i;
    const cv::Rect r(static_cast<int>(std::lround(tl.x)), static_cast<int>(std::lround(tl.y)), o.texture.cols,
                     o.texture.rows);
    const cv::Rect vis = r & cv::Rect(0, 0, kWidth, kHeight);
    if (vis.area() <= 0) continue;
    o.texture(cv::Rect(vis.x - r.x, vis.y - r.y, vis.width, vis.height)).copyTo(out.frame.image(vis));
    Detection d;
    d.box = Box::fromCorners(vis.x, vis.y, vis.x + vis.width, vis.y + vis.height);
    d.score = 0.9f;
    d.class_id = 2;  // COCO "car"
    out.truth.push_back(d);
  }

  // Panning the image by +p px per frame is a yaw of the camera about its
  // y axis (image x grows to the right): rate = atan(p / f) per frame. The
  // body frame is the camera frame here; at rest the accelerometer reads +g
  // along the camera's up direction, which is -y.
  const double yaw_rate = std::atan(options_.pan_px_per_frame / kFocal) * options_.fps;
  const Duration imu_ns = fromSeconds(1.0 / options_.imu_rate_hz);
  const Timestamp begin = i == 0 ? out.frame.stamp - 200 * imu_ns : out.frame.stamp - frame_ns;
  for (Timestamp t = begin + imu_ns; t <= out.frame.stamp; t += imu_ns) {
    ImuSample s;
    s.stamp = t;
    s.gyro = Eigen::Vector3d(0.0, i == 0 ? 0.0 : yaw_rate, 0.0);
    s.accel = Eigen::Vector3d(0.0, -9.81007, 0.0);
    out.imu.push_back(s);
  }
  return out;
}

}  // namespace stagvio::cli
