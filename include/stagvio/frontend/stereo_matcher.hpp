#pragma once
/// \file frontend/stereo_matcher.hpp
/// `StereoMatcher`: finds each tracked left-camera (cam0) feature in the
/// right camera's (cam1) image of the same instant, so that the back-end
/// sees its metric depth in every frame.
///
/// Per frame: pyramidal Lucas-Kanade from the left pixels into the right
/// image (seeded at the pixel a point at `seed_depth_m` would project to),
/// a right-to-left round trip, and two geometric checks with the
/// calibrated rig: the right bearing must lie within
/// `max_epipolar_error_px` of the left feature's epipolar plane, and the
/// point triangulated from the pair must lie in front of both cameras at a
/// depth in [min_depth_m, max_depth_m] (in cam0). A feature that fails any
/// check has no `cam1` observation in that frame (it stays a mono
/// observation); nothing else about it changes. The dynamic mask gates
/// features in the left image before they get here: a static left feature
/// matched to its own point in the right image is static there too.

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>

#include "stagvio/core/camera.hpp"
#include "stagvio/core/feature.hpp"
#include "stagvio/core/pose.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/export.hpp"
#include "stagvio/pipeline/options_description.hpp"

namespace stagvio::frontend {

struct STAGVIO_EXPORT StereoMatcherOptions {
  int window_size = 21;       ///< LK search window side, px, odd in [3, 101]
  int max_pyramid_level = 3;  ///< OpenCV maxLevel, in [0, 8]
  int max_iterations = 30;    ///< LK iterations per level, >= 1
  double epsilon = 0.01;      ///< LK convergence threshold, px, > 0
  /// Right-to-left round trip: a match that does not return within this of
  /// the left pixel is refused, px, > 0.
  double forward_backward_threshold_px = 1.0;
  /// Distance of the right bearing from the left feature's epipolar plane,
  /// px at the right camera's focal length, > 0.
  double max_epipolar_error_px = 1.5;
  /// Depth (cam0 z) of the triangulated pair, m: 0 < min_depth_m < max_depth_m.
  double min_depth_m = 0.2;
  double max_depth_m = 150.0;
  /// Depth (cam0 z; the range along the ray for a bearing at or beyond
  /// 90 deg of a fisheye) at which the LK search is seeded in the right
  /// image, m, > 0. A seed cam1 does not image starts at the left pixel.
  double seed_depth_m = 10.0;

  template <class V>
  void visit(V& v) {
    v("window_size", window_size, "LK search window side", opt::oddIn(3, 101, "px"));
    v("max_pyramid_level", max_pyramid_level, "OpenCV maxLevel", opt::closed(0, 8));
    v("max_iterations", max_iterations, "LK iterations per level", opt::atLeast(1));
    v("epsilon", epsilon, "LK convergence threshold", opt::positive("px"));
    v("forward_backward_threshold_px", forward_backward_threshold_px, "right-to-left round-trip tolerance",
      opt::positive("px"));
    v("max_epipolar_error_px", max_epipolar_error_px, "distance from the epipolar plane", opt::positive("px"));
    v("min_depth_m", min_depth_m, "triangulated depth: lower bound", opt::positive("m"));
    v("max_depth_m", max_depth_m, "triangulated depth: upper bound",
      opt::rule<double>("> min_depth_m", [min = min_depth_m](double d) { return std::isfinite(d) && d > min; }));
    v("seed_depth_m", seed_depth_m, "depth at which the search starts", opt::positive("m"));
  }
  Status validate() const;
};

/// What one `match` call did.
struct StereoMatchStats {
  int candidates = 0;        ///< features given
  int matched = 0;           ///< given a cam1 observation
  /// LK did not converge, ended within 1 px of the right image's edge (as
  /// KltFeatureTracker's default border_px), or cam1 cannot undistort the pixel.
  int lost = 0;
  int rejected_round_trip = 0;  ///< the right-to-left search did not return within forward_backward_threshold_px
  int rejected_epipolar = 0;    ///< farther than max_epipolar_error_px from the epipolar plane
  int rejected_depth = 0;       ///< parallel rays, behind a camera, or cam0 depth outside [min_depth_m, max_depth_m]
};

class STAGVIO_EXPORT StereoMatcher {
 public:
  /// `T_cam0_cam1`: cam1-to-cam0 (T_body_cam0^-1 T_body_cam1). Throws
  /// InvalidArgumentError for invalid options or cameras, a non-finite
  /// extrinsic, or a baseline below 1 mm (no depth to observe).
  StereoMatcher(const StereoMatcherOptions& options, const CameraOptions& cam0, const CameraOptions& cam1,
                const Pose3& T_cam0_cam1);
  ~StereoMatcher();
  StereoMatcher(StereoMatcher&&) noexcept;
  StereoMatcher& operator=(StereoMatcher&&) noexcept;

  /// Sets or clears `cam1` of every feature in `features` (their `pixel`
  /// is in `image_cam0`, `bearing` is its unit bearing in cam0, as
  /// IFeatureTracker gives them). A match's observation holds the LK pixel
  /// in image_cam1 and its undistorted `normalized` and unit `bearing`
  /// through cam1's model. Throws InvalidArgumentError when an image is
  /// empty, not CV_8UC1 or not of its camera's size, or `features` is null.
  StereoMatchStats match(const cv::Mat& image_cam0, const cv::Mat& image_cam1, Features* features) const;

  /// The epipolar check's figure: the distance of `bearing_cam1` from the
  /// plane through both camera centres and the ray `bearing_cam0`
  /// (sin of the angle, times cam1's focal length), px.
  double epipolarErrorPx(const Eigen::Vector3d& bearing_cam0, const Eigen::Vector3d& bearing_cam1) const;
  /// The depth check's point: midpoint of the closest points of the two
  /// rays, in cam0. False for (near-)parallel rays and for a point behind
  /// either camera.
  bool triangulate(const Eigen::Vector3d& bearing_cam0, const Eigen::Vector3d& bearing_cam1,
                   Eigen::Vector3d* p_cam0) const;

  const StereoMatcherOptions& options() const;
  const Pose3& T_cam0_cam1() const;
  /// The intrinsics given to the constructor (their image sizes are what
  /// `match` and a stereo Pipeline require of each image).
  const CameraOptions& cam0() const;
  const CameraOptions& cam1() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagvio::frontend
