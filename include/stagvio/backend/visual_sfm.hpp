#pragma once
/// \file backend/visual_sfm.hpp
/// Vision-only structure from motion over the frames buffered in the
/// sliding window before initialization (the first half of VINS-Mono's
/// loosely coupled initialization, Qin et al. T-RO 2018, Sec. V-A):
///
/// 1. reference frame: the oldest frame whose correspondences with the
///    newest are >= min_correspondences with mean parallax >=
///    min_parallax_px (px at focal_length_px);
/// 2. relative pose reference -> newest by the five-point method with RANSAC
///    on normalized coordinates (OpenCV), translation of unit length; refused
///    when the rotation-compensated parallax of the inliers is below
///    min_translation_parallax_px (pure rotation: no baseline);
/// 3. triangulation (DLT over every posed observation, positive depth and
///    bounded reprojection error in each), PnP for the other frames (nearest
///    posed neighbour as the guess), re-triangulation;
/// 4. a small Ceres bundle adjustment (reference pose fixed, newest frame's
///    distance to the reference fixed: the scale gauge).
///
/// Result: camera poses T_ref_cam per input frame (reference camera = world,
/// the scale is that of the reference->newest baseline = 1) and points in the
/// reference camera frame. Refusals are a Status naming the reason.

#include <Eigen/Core>
#include <map>
#include <vector>

#include "stagvio/export.hpp"
#include "stagvio/feature.hpp"
#include "stagvio/pose.hpp"
#include "stagvio/status.hpp"
#include "stagvio/time.hpp"

namespace stagvio::backend {

struct STAGVIO_EXPORT VisualSfmOptions {
  /// Virtual focal length converting the px thresholds to the unit plane. px, > 0.
  double focal_length_px = 460.0;
  /// Reference frame rule (VINS-Mono: 30 px, 20 correspondences). px, > 0; >= 8.
  double min_parallax_px = 30.0;
  int min_correspondences = 20;
  /// Five-point RANSAC inlier threshold, px at focal_length_px, > 0 (VINS-Mono: 0.3).
  double ransac_threshold_px = 0.3;
  /// Fewer essential-matrix inliers refuse (VINS-Mono: 12). >= 5.
  int min_inliers = 12;
  /// Mean parallax left after removing the estimated rotation, px, > 0:
  /// below it the motion is (nearly) a pure rotation and the SfM refuses.
  double min_translation_parallax_px = 5.0;
  /// Minimum points for PnP of a frame, >= 6 (VINS-Mono: 15 then 10).
  int min_pnp_points = 10;
  /// Triangulated points reprojecting worse than this in any posed view are
  /// left out. px at focal_length_px, > 0.
  double max_reprojection_px = 5.0;
  /// Points are triangulated only once the posed views' rays to them span
  /// this angle (short baselines give unreliable depths). rad, >= 0.
  double min_triangulation_angle_rad = 0.02;
  /// Bundle adjustment iterations (>= 1) and final RMS reprojection limit
  /// (px at focal_length_px, > 0).
  int ba_iterations = 20;
  double max_ba_rms_px = 3.0;

  Status validate() const;
};

/// One frame's observations (undistorted normalized image coordinates).
struct SfmFrame {
  Timestamp stamp = 0;
  std::map<FeatureId, Eigen::Vector2d> observations;
};

struct SfmResult {
  std::vector<Pose3> T_ref_cam;  ///< per input frame
  std::map<FeatureId, Eigen::Vector3d> points;  ///< in the reference camera frame
  int reference_frame = -1;      ///< index of the reference frame
  double mean_parallax_px = 0.0; ///< reference <-> newest, px at focal_length_px
  double ba_rms_px = 0.0;        ///< after the bundle adjustment
};

/// Mean parallax (px at focal) and the number of correspondences of two frames.
STAGVIO_EXPORT double meanParallaxPx(const SfmFrame& a, const SfmFrame& b, double focal_length_px,
                                     int* correspondences);

/// Runs the SfM over `frames` (oldest first, >= 2). Returns FailedPrecondition
/// "visual sfm: <reason>" when it refuses (InvalidArgument for bad options);
/// `result` is then unchanged.
STAGVIO_EXPORT Status runVisualSfm(const std::vector<SfmFrame>& frames, const VisualSfmOptions& options,
                                   SfmResult* result);

}  // namespace stagvio::backend
