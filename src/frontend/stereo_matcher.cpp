#include "stagvio/frontend/stereo_matcher.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/video/tracking.hpp>
#include <sstream>
#include <vector>

#include "stagvio/pipeline/options_description.hpp"

namespace stagvio::frontend {

Status StereoMatcherOptions::validate() const { return validateOptions(*this, "stagvio.stereo"); }

namespace {

constexpr double kMinBaselineM = 1e-3;
// A right pixel closer than this to cam1's image edge is lost, as
// KltFeatureTracker's default border_px drops left ones.
constexpr double kBorderPx = 1.0;

cv::Point2f toCv(const Eigen::Vector2d& p) { return {static_cast<float>(p.x()), static_cast<float>(p.y())}; }

void checkImage(const cv::Mat& image, const CameraModel& camera, const char* which) {
  if (image.empty() || image.type() != CV_8UC1 || image.cols != camera.width() || image.rows != camera.height()) {
    std::ostringstream os;
    os << "StereoMatcher::match: " << which << " must be CV_8UC1 " << camera.width() << 'x' << camera.height()
       << " (got " << (image.empty() ? "an empty image" : "") << image.cols << 'x' << image.rows << " type "
       << image.type() << ')';
    throw InvalidArgumentError(os.str());
  }
}

}  // namespace

struct StereoMatcher::Impl {
  StereoMatcherOptions options;
  CameraOptions cam0_options, cam1_options;
  std::unique_ptr<CameraModel> cam0, cam1;
  Pose3 T_cam0_cam1;
  Eigen::Matrix3d R_10;  // cam0 -> cam1 rotation
  Eigen::Vector3d t_10;  // cam0's centre in cam1
  Eigen::Matrix3d R_01;
  Eigen::Vector3d t_01;  // cam1's centre in cam0

  // The pixel in cam1 where a point at the seed depth on the left bearing
  // projects; false when cam1 does not image it.
  bool seed(const Eigen::Vector3d& bearing0, Eigen::Vector2d* px) const {
    const double scale = bearing0.z() > 1e-3 ? options.seed_depth_m / bearing0.z() : options.seed_depth_m;
    return cam1->project(R_10 * (scale * bearing0) + t_10, px) && cam1->inImage(*px);
  }
};

StereoMatcher::StereoMatcher(const StereoMatcherOptions& options, const CameraOptions& cam0, const CameraOptions& cam1,
                             const Pose3& T_cam0_cam1)
    : impl_(std::make_unique<Impl>()) {
  throwIfError(options.validate());
  if (Status s = cam0.validate(); !s.ok()) throw InvalidArgumentError("StereoMatcher: cam0: " + s.message());
  if (Status s = cam1.validate(); !s.ok()) throw InvalidArgumentError("StereoMatcher: cam1: " + s.message());
  if (!T_cam0_cam1.allFinite()) throw InvalidArgumentError("StereoMatcher: T_cam0_cam1 must be finite");
  const double baseline = T_cam0_cam1.translation().norm();
  if (!(baseline >= kMinBaselineM)) {
    std::ostringstream os;
    os << "StereoMatcher: the baseline |T_cam0_cam1.t| must be >= 1 mm to observe depth (got " << baseline << " m)";
    throw InvalidArgumentError(os.str());
  }
  Impl& d = *impl_;
  d.options = options;
  d.cam0_options = cam0;
  d.cam1_options = cam1;
  d.cam0 = makeCamera(cam0);
  d.cam1 = makeCamera(cam1);
  d.T_cam0_cam1 = T_cam0_cam1;
  d.R_01 = T_cam0_cam1.rotationMatrix();
  d.t_01 = T_cam0_cam1.translation();
  d.R_10 = d.R_01.transpose();
  d.t_10 = -d.R_10 * d.t_01;
}

StereoMatcher::~StereoMatcher() = default;
StereoMatcher::StereoMatcher(StereoMatcher&&) noexcept = default;
StereoMatcher& StereoMatcher::operator=(StereoMatcher&&) noexcept = default;

const StereoMatcherOptions& StereoMatcher::options() const { return impl_->options; }
const Pose3& StereoMatcher::T_cam0_cam1() const { return impl_->T_cam0_cam1; }
const CameraOptions& StereoMatcher::cam0() const { return impl_->cam0_options; }
const CameraOptions& StereoMatcher::cam1() const { return impl_->cam1_options; }

double StereoMatcher::epipolarErrorPx(const Eigen::Vector3d& bearing_cam0, const Eigen::Vector3d& bearing_cam1) const {
  const Impl& d = *impl_;
  // The plane through both centres and the left ray, in cam1: it holds the
  // baseline t_10 and the direction R_10 b0.
  const Eigen::Vector3d n = d.t_10.cross(d.R_10 * bearing_cam0);
  const double norm = n.norm();
  if (norm < 1e-12) return 0.0;  // the left ray runs along the baseline: every bearing fits
  return d.cam1->focalLength() * std::abs(n.dot(bearing_cam1.normalized())) / norm;
}

bool StereoMatcher::triangulate(const Eigen::Vector3d& bearing_cam0, const Eigen::Vector3d& bearing_cam1,
                                Eigen::Vector3d* p_cam0) const {
  const Impl& d = *impl_;
  // Midpoint of the closest points of the rays s b0 (from cam0's centre)
  // and t_01 + u b1' (b1' = R_01 b1), in cam0: the normal equations of
  // min |s b0 - u b1' - t_01|^2.
  const Eigen::Vector3d b0 = bearing_cam0.normalized();
  const Eigen::Vector3d b1 = d.R_01 * bearing_cam1.normalized();
  const double c = b0.dot(b1);
  const double det = 1.0 - c * c;  // unit bearings
  if (det < 1e-12) return false;   // parallel rays: no finite point
  const double p = b0.dot(d.t_01), q = b1.dot(d.t_01);
  const double s = (p - c * q) / det;
  const double u = (c * p - q) / det;
  if (!(s > 0.0) || !(u > 0.0)) return false;  // behind a camera
  *p_cam0 = 0.5 * (s * b0 + d.t_01 + u * b1);
  return p_cam0->allFinite();
}

StereoMatchStats StereoMatcher::match(const cv::Mat& image_cam0, const cv::Mat& image_cam1, Features* features) const {
  const Impl& d = *impl_;
  if (features == nullptr) throw InvalidArgumentError("StereoMatcher::match: features is null");
  checkImage(image_cam0, *d.cam0, "image_cam0");
  checkImage(image_cam1, *d.cam1, "image_cam1");
  StereoMatchStats stats;
  stats.candidates = static_cast<int>(features->size());
  for (Feature& f : *features) f.cam1.reset();
  if (features->empty()) return stats;

  const StereoMatcherOptions& o = d.options;
  const cv::Size win(o.window_size, o.window_size);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, o.max_iterations, o.epsilon);
  std::vector<cv::Mat> pyr0, pyr1;
  const int levels0 = cv::buildOpticalFlowPyramid(image_cam0, pyr0, win, o.max_pyramid_level);
  // Two sensors rarely share gain and exposure (EuRoC V1_01's pair differs
  // by 15 grey levels in mean and 8 % in contrast), and LK assumes constant
  // brightness: the right image is mapped to the left's mean and contrast.
  cv::Scalar mean0, std0, mean1, std1;
  cv::meanStdDev(image_cam0, mean0, std0);
  cv::meanStdDev(image_cam1, mean1, std1);
  cv::Mat cam1_matched = image_cam1;
  if (std1[0] > 1e-6) {
    const double gain = std0[0] / std1[0];
    image_cam1.convertTo(cam1_matched, CV_8U, gain, mean0[0] - gain * mean1[0]);
  }
  const int levels1 = cv::buildOpticalFlowPyramid(cam1_matched, pyr1, win, o.max_pyramid_level);
  const int levels = std::min(levels0, levels1);

  const std::size_t n = features->size();
  std::vector<cv::Point2f> left(n), right(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Feature& f = (*features)[i];
    left[i] = toCv(f.pixel);
    Eigen::Vector2d s;
    right[i] = d.seed(f.bearing, &s) ? toCv(s) : left[i];
  }
  std::vector<unsigned char> status;
  cv::calcOpticalFlowPyrLK(pyr0, pyr1, left, right, status, cv::noArray(), win, levels, criteria,
                           cv::OPTFLOW_USE_INITIAL_FLOW);

  // The round trip of the forward survivors, started at the left pixel.
  std::vector<std::size_t> alive;
  std::vector<cv::Point2f> fwd, back;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d px(right[i].x, right[i].y);
    if (!status[i] || !px.allFinite() || !d.cam1->inImage(px, kBorderPx)) {
      ++stats.lost;
      continue;
    }
    alive.push_back(i);
    fwd.push_back(right[i]);
    back.push_back(left[i]);
  }
  if (alive.empty()) return stats;
  std::vector<unsigned char> back_status;
  cv::calcOpticalFlowPyrLK(pyr1, pyr0, fwd, back, back_status, cv::noArray(), win, levels, criteria,
                           cv::OPTFLOW_USE_INITIAL_FLOW);

  const double fb2 = o.forward_backward_threshold_px * o.forward_backward_threshold_px;
  for (std::size_t k = 0; k < alive.size(); ++k) {
    Feature& f = (*features)[alive[k]];
    const cv::Point2f e = back[k] - left[alive[k]];
    if (!back_status[k] || !(static_cast<double>(e.dot(e)) <= fb2)) {
      ++stats.rejected_round_trip;
      continue;
    }
    CameraObservation obs;
    obs.pixel = Eigen::Vector2d(fwd[k].x, fwd[k].y);
    Eigen::Vector3d b1;
    if (!d.cam1->unproject(obs.pixel, &b1) || b1.z() <= 1e-6) {
      ++stats.lost;  // a pixel cam1's model cannot undistort (as KltFeatureTracker drops them)
      continue;
    }
    b1.normalize();
    if (!(epipolarErrorPx(f.bearing, b1) <= o.max_epipolar_error_px)) {
      ++stats.rejected_epipolar;
      continue;
    }
    Eigen::Vector3d p;
    if (!triangulate(f.bearing, b1, &p) || !(p.z() >= o.min_depth_m && p.z() <= o.max_depth_m)) {
      ++stats.rejected_depth;
      continue;
    }
    obs.bearing = b1;
    obs.normalized = b1.head<2>() / b1.z();
    f.cam1 = obs;
    ++stats.matched;
  }
  return stats;
}

}  // namespace stagvio::frontend
