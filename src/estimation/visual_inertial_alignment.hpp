#pragma once
/// \file estimation/visual_inertial_alignment.hpp
/// Visual-inertial alignment: the second half of VINS-Mono's loosely coupled
/// initialization (Qin et al. T-RO 2018, Sec. V-B). Given up-to-scale camera
/// poses of consecutive frames (visual_sfm.hpp, in the SfM reference camera
/// frame c0) and the IMU pre-integrations between them:
///
/// 1. gyroscope bias: least squares on the rotation residuals
///    Log(gamma_k(bg)^-1 R_bk^T R_bk+1) linearized with the pre-integrations'
///    bias Jacobians; the pre-integrations are then re-propagated with it;
/// 2. linear alignment: per-frame velocities (c0 frame), gravity g_c0 and the
///    metric scale s from, for each frame pair (k, k+1), with
///    p_bk = s pbar_ck - R_bk p_bc (T_body_cam's translation p_bc):
///      s (pbar_ck+1 - pbar_ck) - v_k dt - 1/2 g dt^2 = R_bk alpha + (R_bk+1 - R_bk) p_bc
///      v_k+1 - v_k - g dt = R_bk beta
///    (accelerometer bias taken as zero, refined later by the estimator);
/// 3. gravity refinement: g = |g| n + B w on the 2-D tangent space of the
///    known magnitude |g| (ImuNoiseOptions::g_norm), re-solved a few times.
///
/// Refusals (Status FailedPrecondition "alignment: <reason>"): too few
/// frames, accelerometer excitation below min_accel_excitation, scale <=
/// min_scale, |g| of the free solution off by more than max_gravity_error,
/// non-finite results.

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "estimation/imu_preintegration.hpp"
#include "stagvio/estimation/backend_options.hpp"
#include "stagvio/core/pose.hpp"
#include "stagvio/core/status.hpp"

namespace stagvio::estimation {

/// Inputs per frame k (oldest first): the SfM camera pose and the
/// pre-integration from frame k-1 to k (null for k = 0).
struct AlignmentFrame {
  Pose3 T_c0_cam;                              ///< up to scale
  ImuPreintegration* preintegration = nullptr; ///< re-propagated by estimateGyroBias
  /// Optional wheel speed |v_k| at the frame, m/s (NaN: none), and its std
  /// (> 0). Each one adds a row n_k^T v_k = speed, n_k the direction of
  /// v_k in the previous solve (a zero-velocity frame, speed 0, adds
  /// v_k = 0): the scale then no longer rests on the speed changes alone.
  /// In the unweighted solves a row counts as one velocity row; in the
  /// whitened model of the scale's std it has weight 1 / wheel_sigma_mps.
  double wheel_speed_mps = std::numeric_limits<double>::quiet_NaN();
  double wheel_sigma_mps = 0.0;
};

struct AlignmentResult {
  Eigen::Vector3d bias_gyro = Eigen::Vector3d::Zero();
  double scale = 0.0;
  Eigen::Vector3d gravity_c0 = Eigen::Vector3d::Zero();   ///< refined, |g| = g_norm, in c0
  double free_gravity_norm = 0.0;                         ///< |g| of the unconstrained solution
  std::vector<Eigen::Vector3d> v_c0;                      ///< per frame, c0 frame, m/s
  std::vector<Pose3> T_c0_body;                           ///< per frame, metric (c0 origin)
  double accel_excitation = 0.0;                          ///< m/s^2
  /// Accelerometer bias (body frame, m/s^2) estimated with the refinement,
  /// relative to the pre-integrations' linearization bias.
  Eigen::Vector3d bias_accel = Eigen::Vector3d::Zero();
  /// Marginal std of the scale / scale; set also when the alignment refuses
  /// because it exceeds max_relative_scale_std (else 0 on a refusal).
  double relative_scale_std = 0.0;
};

/// Step 1: gyroscope bias (the pre-integrations may be linearized at
/// different biases), then re-propagates every pre-integration with it
/// (accel bias kept). Needs >= 2 frames. Writes result->bias_gyro.
Status estimateGyroBias(std::vector<AlignmentFrame>& frames, const Pose3& T_body_cam,
                                       Eigen::Vector3d* bias_gyro);

/// A scale measured by other means (a stereo rig's depths): the SfM
/// scale `scale` with std `sigma` (> 0).
struct KnownScale {
  double scale = 1.0;
  double sigma = 0.0;
};

/// Steps 2 and 3 (call after estimateGyroBias). `g_norm` from ImuNoiseOptions.
/// With `known_scale` the scale is held at its value (one row, weighted
/// 1 / sigma in the model of the scale's std, near-hard in the solves), so
/// gravity and the velocities need no accelerometer excitation: the
/// min_accel_excitation refusal does not apply.
Status alignVisualInertial(const std::vector<AlignmentFrame>& frames, const Pose3& T_body_cam,
                                          double g_norm, const VisualInertialAlignmentOptions& options,
                                          AlignmentResult* result, const KnownScale* known_scale = nullptr);

}  // namespace stagvio::estimation
