#include "stagvio/klt_feature_tracker.hpp"

#include <algorithm>
#include <opencv2/video/tracking.hpp>
#include <sstream>
#include <unordered_set>

#include "internal/validation.hpp"

namespace stagvio {

Status KltFeatureTrackerOptions::validate() const {
  constexpr const char* kOwner = "KltFeatureTrackerOptions";
  STAGVIO_REQUIRE_FIELD(window_size >= 3 && window_size % 2 == 1 && window_size <= 101, kOwner, "window_size",
                        "odd and in [3, 101] px", window_size);
  STAGVIO_REQUIRE_FIELD(max_pyramid_level >= 0 && max_pyramid_level <= 8, kOwner, "max_pyramid_level",
                        "in [0, 8]", max_pyramid_level);
  STAGVIO_REQUIRE_FIELD(max_iterations >= 1, kOwner, "max_iterations", ">= 1", max_iterations);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(epsilon), kOwner, "epsilon", "> 0 px", epsilon);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(forward_backward_threshold_px), kOwner,
                        "forward_backward_threshold_px", "> 0 px", forward_backward_threshold_px);
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(border_px), kOwner, "border_px", ">= 0 px", border_px);
  return Status::Ok();
}

KltFeatureTracker::KltFeatureTracker(const KltFeatureTrackerOptions& options,
                                     std::shared_ptr<const CameraModel> camera)
    : options_(options), camera_(std::move(camera)) {
  throwIfError(options_.validate());
  if (!camera_) throw InvalidArgumentError("KltFeatureTracker: camera must not be null");
}

bool KltFeatureTracker::undistort(Feature* f) const {
  Eigen::Vector3d b;
  if (!camera_->unproject(f->pixel, &b) || b.z() <= 1e-6) return false;
  f->bearing = b;
  f->normalized = b.head<2>() / b.z();
  return true;
}

const Features& KltFeatureTracker::track(const ImageFrame& frame) {
  if (frame.image.empty() || frame.image.type() != CV_8UC1 || frame.image.cols != camera_->width() ||
      frame.image.rows != camera_->height()) {
    std::ostringstream os;
    os << "KltFeatureTracker::track: image must be CV_8UC1 " << camera_->width() << 'x' << camera_->height()
       << " (got " << frame.image.cols << 'x' << frame.image.rows << " type " << frame.image.type() << ')';
    throw InvalidArgumentError(os.str());
  }
  const cv::Size win(options_.window_size, options_.window_size);
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(frame.image, pyramid, win, options_.max_pyramid_level);

  if (has_prev_ && !features_.empty()) {
    std::vector<cv::Point2f> prev_pts, cur_pts;
    prev_pts.reserve(features_.size());
    for (const Feature& f : features_) prev_pts.emplace_back(static_cast<float>(f.pixel.x()), static_cast<float>(f.pixel.y()));
    std::vector<unsigned char> status;
    std::vector<float> err;
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options_.max_iterations,
                                    options_.epsilon);
    cv::calcOpticalFlowPyrLK(prev_pyramid_, pyramid, prev_pts, cur_pts, status, err, win,
                             options_.max_pyramid_level, criteria);
    if (options_.forward_backward_check) {
      std::vector<cv::Point2f> back_pts = prev_pts;
      std::vector<unsigned char> back_status;
      cv::calcOpticalFlowPyrLK(pyramid, prev_pyramid_, cur_pts, back_pts, back_status, err, win,
                               options_.max_pyramid_level, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
      const double thr2 = options_.forward_backward_threshold_px * options_.forward_backward_threshold_px;
      for (std::size_t i = 0; i < status.size(); ++i) {
        const cv::Point2f d = back_pts[i] - prev_pts[i];
        if (!back_status[i] || static_cast<double>(d.dot(d)) > thr2) status[i] = 0;
      }
    }
    const double dt = toSeconds(frame.stamp - prev_stamp_);
    Features survivors;
    survivors.reserve(features_.size());
    for (std::size_t i = 0; i < features_.size(); ++i) {
      if (!status[i]) continue;
      Feature f = features_[i];
      f.pixel = Eigen::Vector2d(cur_pts[i].x, cur_pts[i].y);
      if (!camera_->inImage(f.pixel, options_.border_px)) continue;
      const Eigen::Vector2d prev_normalized = f.normalized;
      if (!undistort(&f)) continue;
      f.velocity = dt > 0.0 ? Eigen::Vector2d((f.normalized - prev_normalized) / dt) : Eigen::Vector2d::Zero();
      ++f.track_length;
      survivors.push_back(f);
    }
    features_ = std::move(survivors);
  }
  prev_pyramid_ = std::move(pyramid);
  prev_stamp_ = frame.stamp;
  has_prev_ = true;
  return features_;
}

void KltFeatureTracker::remove(const std::vector<FeatureId>& ids) {
  if (ids.empty()) return;
  const std::unordered_set<FeatureId> drop(ids.begin(), ids.end());
  features_.erase(std::remove_if(features_.begin(), features_.end(),
                                 [&](const Feature& f) { return drop.count(f.id) > 0; }),
                  features_.end());
}

void KltFeatureTracker::add(const std::vector<cv::Point2f>& pixels) {
  if (!has_prev_ && !pixels.empty()) {
    throw InvalidArgumentError("KltFeatureTracker::add: call track() on a frame before adding features");
  }
  for (const cv::Point2f& p : pixels) {
    Feature f;
    f.pixel = Eigen::Vector2d(p.x, p.y);
    if (!camera_->inImage(f.pixel)) {
      std::ostringstream os;
      os << "KltFeatureTracker::add: pixel (" << p.x << ", " << p.y << ") is outside the " << camera_->width()
         << 'x' << camera_->height() << " image";
      throw InvalidArgumentError(os.str());
    }
    // A pixel the model cannot unproject cannot constrain the estimator.
    if (!undistort(&f)) continue;
    f.id = next_id_++;
    f.track_length = 1;
    f.velocity = Eigen::Vector2d::Zero();
    features_.push_back(f);
  }
}

void KltFeatureTracker::reset() {
  prev_pyramid_.clear();
  has_prev_ = false;
  features_.clear();
  // next_id_ keeps counting: ids are never reused, even across resets.
}

}  // namespace stagvio
