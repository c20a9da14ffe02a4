#pragma once
/// \file estimation/visual_inertial_initializer.hpp
/// Loosely coupled visual-inertial initialization from the frames buffered in
/// the sliding window (VINS-Mono's scheme): visual SfM (visual_sfm.hpp), gyro
/// bias and visual-inertial alignment (visual_inertial_alignment.hpp), then
/// the states expressed in a gravity-aligned world frame:
///   z up (gravity = (0, 0, -g_norm)), origin at the oldest frame's body,
///   yaw of the oldest frame's body = 0,
/// accelerometer bias from the alignment (refined by the estimator), and the SfM points
/// scaled into that world frame. Stateless, so it is re-entrant: the
/// estimator calls it again after its window was cleared.

#include <map>
#include <string>
#include <vector>

#include "estimation/visual_inertial_alignment.hpp"
#include "estimation/visual_sfm.hpp"
#include "stagvio/core/nav_state.hpp"

namespace stagvio::estimation {

struct InitializerFrame {
  Timestamp stamp = 0;
  std::map<FeatureId, Eigen::Vector2d> observations;  ///< undistorted normalized
  ImuPreintegration* preintegration = nullptr;        ///< previous frame -> this (null for the first); re-propagated
};

struct InitializerResult {
  std::vector<NavState> states;                        ///< per input frame, world frame above
  std::map<FeatureId, Eigen::Vector3d> points_world;   ///< metric
  double scale = 0.0;                                  ///< SfM units -> m
  Eigen::Vector3d gravity_c0 = Eigen::Vector3d::Zero();///< in the SfM reference camera frame
  double free_gravity_norm = 0.0;
  Eigen::Vector3d bias_gyro = Eigen::Vector3d::Zero();
  int sfm_reference_frame = -1;
  double sfm_parallax_px = 0.0;
  double accel_excitation = 0.0;
  Eigen::Vector3d bias_accel = Eigen::Vector3d::Zero();  ///< estimated with the alignment, m/s^2
  double relative_scale_std = 0.0;                       ///< marginal std of the scale / scale (also on an observability refusal)
};

/// Non-OK (FailedPrecondition "visual sfm: ..." / "alignment: ...") names
/// why it refused; `result` is then unspecified.
STAGVIO_EXPORT Status initializeVisualInertial(const std::vector<InitializerFrame>& frames, const Pose3& T_body_cam,
                                               double g_norm, const VisualInertialInitializerOptions& options,
                                               InitializerResult* result);

}  // namespace stagvio::estimation
