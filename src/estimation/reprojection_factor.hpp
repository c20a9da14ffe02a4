#pragma once
/// \file estimation/reprojection_factor.hpp
/// `ReprojectionFactor`: a feature first observed (anchored) in frame i at
/// undistorted normalized point m_i = (x_i, y_i, 1), with inverse depth rho
/// (1/z in camera i), re-observed in frame j (VINS-Mono Eq. 17-19):
///
///   P_cj = T_body_cam^-1 T_world_bj^-1 T_world_bi T_body_cam (m_i / rho)
///
/// Residual, whitened by `sqrt_information` (VINS-Mono: focal 460 / 1.5 px):
/// - unit plane:  P_cj.xy / P_cj.z - m_j.xy
/// - unit sphere: B^T (P_cj / |P_cj| - b_j), b_j = m_j / |m_j| and B an
///   orthonormal basis of its tangent plane.
/// Parameters: pose_i (7), pose_j (7), T_body_cam (7), inverse depth (1);
/// analytic Jacobians (pose blocks in tangent convention). `evaluate`
/// returns false when the point is behind camera j (or at its centre) for
/// the unit plane, so Ceres rejects that step.
///
/// Rig variant (stereo): the landmark is anchored in cam0 and observed in
/// frame j by another camera c of the rig, with the constant T_c_cam0
/// (cam0 coordinates into c): the residual is taken on T_c_cam0 P_cj.
/// `StereoAnchorFactor` is the anchor frame's own observation by c, which
/// involves the inverse depth alone.
///
/// Time-offset variant (online temporal calibration, Qin & Shen, IROS
/// 2018): with the camera-IMU offset td (t_imu = t_cam + td) a frame's state
/// sits at the image stamp shifted by td_k, the estimate when frame k
/// arrived; with the current estimate td the image was really taken
/// (td - td_k) later than the state's instant, so the point observed at the
/// state's instant is approximately
///
///   m_k(td) = m_k - (td - td_k) v_k,
///
/// v_k the feature's normalized-plane velocity (1/s). Both m_i and m_j are
/// compensated; a fifth block (td, 1 double, s) is added, with an analytic
/// Jacobian. For the unit sphere the tangent basis stays the one of the
/// uncompensated m_j (the residual is still zero at the true bearing).

#include <Eigen/Core>

#include "estimation/factor.hpp"
#include "stagvio/core/pose.hpp"

namespace stagvio::estimation {


class ReprojectionFactor final : public Factor {
 public:
  /// `m_i`, `m_j`: undistorted normalized points (x/z, y/z).
  ReprojectionFactor(const Eigen::Vector2d& m_i, const Eigen::Vector2d& m_j, ReprojectionResidual type,
                     double sqrt_information);
  /// Rig variant (stereo): the landmark is anchored in cam0 and observed in
/// frame j by another camera c of the rig, with the constant T_c_cam0
/// (cam0 coordinates into c): the residual is taken on T_c_cam0 P_cj.
/// `StereoAnchorFactor` is the anchor frame's own observation by c, which
/// involves the inverse depth alone.
///
/// Time-offset variant: parameters pose_i, pose_j, T_body_cam, inverse
  /// depth, td (s). `v_i`, `v_j`: normalized-plane velocities (1/s);
  /// `td_i`, `td_j`: the td (s) the frames' stamps were shifted by.
  ReprojectionFactor(const Eigen::Vector2d& m_i, const Eigen::Vector2d& v_i, double td_i, const Eigen::Vector2d& m_j,
                     const Eigen::Vector2d& v_j, double td_j, ReprojectionResidual type, double sqrt_information);

  /// Makes the landmark block [rho, dx, dy]: the anchor's normalized point
  /// is m_i + (dx, dy), estimated (estimate_anchor_bearing); pair with an
  /// AnchorBearingFactor on the same block.
  void estimateAnchorBearing() {
    anchor_bearing_ = true;
    sizes_[3] = 3;
  }
  int residualSize() const override { return 2; }
  const std::vector<int>& parameterSizes() const override { return sizes_; }
  bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  /// Observed by another camera of the rig (see the file comment).
  void observeInRigCamera(const Pose3& T_c_cam0);

  bool hasTimeOffset() const { return has_td_; }
  /// Point in the observing camera of frame j (cam0, or the rig camera) for
  /// the given parameters (for depth checks).
  Eigen::Vector3d pointInCameraJ(double const* const* parameters) const;

 private:
  Eigen::Vector3d m_i_, m_j_;
  Eigen::Vector3d b_j_;
  Eigen::Matrix<double, 3, 2> tangent_;
  ReprojectionResidual type_;
  double sqrt_information_;
  std::vector<int> sizes_{7, 7, 7, 1};
  bool has_td_ = false;
  bool anchor_bearing_ = false;
  bool rig_camera_ = false;
  Eigen::Matrix3d R_c_cam0_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_c_cam0_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_i_ = Eigen::Vector3d::Zero(), v_j_ = Eigen::Vector3d::Zero();  ///< (v, 0)
  double td_i_ = 0.0, td_j_ = 0.0;
};

/// A landmark's anchor frame seen by another camera c of the rig: residual
/// of T_c_cam0 (m_i / rho) against that camera's normalized point m_c
/// (the residual forms of ReprojectionFactor). Parameter: the landmark
/// block [rho] or [rho, dx, dy] (estimateAnchorBearing). It carries the
/// rig's metric baseline: the depth of every stereo-matched landmark is
/// observed in its first frame, whatever the motion.
class StereoAnchorFactor final : public Factor {
 public:
  StereoAnchorFactor(const Eigen::Vector2d& m_i, const Eigen::Vector2d& m_c, const Pose3& T_c_cam0,
                     ReprojectionResidual type, double sqrt_information);
  void estimateAnchorBearing() {
    anchor_bearing_ = true;
    sizes_[0] = 3;
  }
  int residualSize() const override { return 2; }
  const std::vector<int>& parameterSizes() const override { return sizes_; }
  bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector3d m_i_, m_c_, b_c_;
  Eigen::Matrix<double, 3, 2> tangent_;
  Eigen::Matrix3d R_c_cam0_;
  Eigen::Vector3d t_c_cam0_;
  ReprojectionResidual type_;
  double sqrt_information_;
  std::vector<int> sizes_{1};
  bool anchor_bearing_ = false;
};

/// The anchor observation of a landmark whose anchor bearing is estimated:
/// residual sqrt_information (dx, dy) on the landmark block [rho, dx, dy]
/// (the unit-plane offset of the anchor's point from its observation; used
/// for the unit-sphere residual too, where near the image centre the two
/// agree).
class AnchorBearingFactor final : public Factor {
 public:
  explicit AnchorBearingFactor(double sqrt_information) : sqrt_information_(sqrt_information) {}
  int residualSize() const override { return 2; }
  const std::vector<int>& parameterSizes() const override { return sizes_; }
  bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double sqrt_information_;
  std::vector<int> sizes_{3};
};

}  // namespace stagvio::estimation
