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

#include <limits>
#include <map>
#include <string>
#include <vector>

#include "estimation/visual_inertial_alignment.hpp"
#include "estimation/visual_sfm.hpp"
#include "stagvio/core/nav_state.hpp"
#include "stagvio/estimation/estimator.hpp"

namespace stagvio::estimation {

struct InitializerFrame {
  Timestamp stamp = 0;
  std::map<FeatureId, Eigen::Vector2d> observations;  ///< undistorted normalized
  /// Stereo: the same features in cam1 (undistorted normalized in cam1).
  std::map<FeatureId, Eigen::Vector2d> observations_cam1;
  ImuPreintegration* preintegration = nullptr;        ///< previous frame -> this (null for the first); re-propagated
  /// Wheel speed at the frame, m/s, and its std (AlignmentFrame); NaN / 0: none.
  double wheel_speed_mps = std::numeric_limits<double>::quiet_NaN();
  double wheel_sigma_mps = 0.0;
};

struct InitializerResult : VisualInertialFigures {
  std::vector<NavState> states;                        ///< per input frame, world frame above
  std::map<FeatureId, Eigen::Vector3d> points_world;   ///< metric
  int sfm_reference_frame = -1;                        ///< -1: the closed form (no SfM)
  double accel_excitation = 0.0;
};

/// Non-OK (FailedPrecondition "visual sfm: ..." / "alignment: ...") names
/// why it refused; `result` is then unspecified. With options.closed_form
/// set, a refusal falls back to initializeClosedForm
/// (init/closed_form_initializer.hpp) on the same frames.
/// `T_cam1_cam0` (a stereo rig, non-null): the SfM's scale is the stereo
/// depths' (VisualInertialInitializerOptions::stereo_scale_*), the alignment
/// holds it (KnownScale) and the closed form is not tried.
Status initializeVisualInertial(const std::vector<InitializerFrame>& frames, const Pose3& T_body_cam,
                                               double g_norm, const VisualInertialInitializerOptions& options,
                                               InitializerResult* result, const Pose3* T_cam1_cam0 = nullptr);

/// The SfM's scale from the stereo observations (metric / SfM depth,
/// median over point-frames), with a std from their spread. Refuses
/// (FailedPrecondition "stereo scale: ...") with too few usable points.
Status stereoScale(const std::vector<InitializerFrame>& frames, const SfmResult& sfm, const Pose3& T_cam1_cam0,
                   const VisualInertialInitializerOptions& options, KnownScale* scale);

/// Rotation from a reference frame into the world frame above: `gravity_ref`
/// is gravity in the reference frame, `R_ref_b0` the oldest body's
/// orientation in it (shared by the SfM path and the closed form).
Eigen::Matrix3d worldFromReference(const Eigen::Vector3d& gravity_ref, const Eigen::Matrix3d& R_ref_b0);

}  // namespace stagvio::estimation
