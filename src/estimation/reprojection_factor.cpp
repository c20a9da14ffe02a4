#include "estimation/reprojection_factor.hpp"

#include "stagvio/core/so3.hpp"

namespace stagvio::estimation {

using Eigen::Map;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

// Tangent basis of a unit bearing: any unit vector not parallel to it, then
// Gram-Schmidt.
Eigen::Matrix<double, 3, 2> tangentBasis(const Vector3d& b) {
  const Vector3d tmp = std::abs(b.z()) < 0.9 ? Vector3d::UnitZ() : Vector3d::UnitX();
  const Vector3d e1 = (tmp - b * b.dot(tmp)).normalized();
  Eigen::Matrix<double, 3, 2> t;
  t.col(0) = e1;
  t.col(1) = b.cross(e1);
  return t;
}

// Whitened residual of the point P (in the observing camera) against the
// observation m (x, y, 1) with bearing b, and reduce = d(residual)/dP.
// False for a point the residual form cannot use.
bool projectionResidual(ReprojectionResidual type, const Vector3d& P, const Vector3d& m, const Vector3d& b,
                        const Eigen::Matrix<double, 3, 2>& tangent, double sqrt_information, double* residuals,
                        Eigen::Matrix<double, 2, 3>* reduce) {
  Map<Eigen::Vector2d> r(residuals);
  if (type == ReprojectionResidual::kUnitPlane) {
    const double z = P.z();
    if (!(z > 1e-9)) return false;
    r = sqrt_information * (P.head<2>() / z - m.head<2>());
    *reduce << 1.0 / z, 0.0, -P.x() / (z * z),  //
        0.0, 1.0 / z, -P.y() / (z * z);
  } else {
    const double n = P.norm();
    if (!(n > 1e-12)) return false;
    const Vector3d u = P / n;
    r = sqrt_information * (tangent.transpose() * (u - b));
    *reduce = tangent.transpose() * (Matrix3d::Identity() - u * u.transpose()) / n;
  }
  *reduce *= sqrt_information;
  return true;
}

// d(residual)/d(landmark block) for the point P = R (m_i / rho) + t in the
// observing camera: [rho] or, with the anchor bearing, [rho, dx, dy]
// (m_i = anchor point + (dx, dy, 0)); row-major 2 x 1 or 2 x 3.
void landmarkJacobian(const Eigen::Matrix<double, 2, 3>& reduce, const Matrix3d& R, const Vector3d& m_i, double rho,
                      bool anchor_bearing, double* jacobian) {
  if (anchor_bearing) {
    Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobian);
    J.col(0) = reduce * (R * (-m_i / (rho * rho)));
    J.rightCols<2>() = reduce * R.leftCols<2>() / rho;
  } else {
    Map<Eigen::Vector2d> J(jacobian);
    J = reduce * (R * (-m_i / (rho * rho)));
  }
}

}  // namespace

ReprojectionFactor::ReprojectionFactor(const Eigen::Vector2d& m_i, const Eigen::Vector2d& m_j,
                                       ReprojectionResidual type, double sqrt_information)
    : m_i_(m_i.x(), m_i.y(), 1.0), m_j_(m_j.x(), m_j.y(), 1.0), type_(type), sqrt_information_(sqrt_information) {
  b_j_ = m_j_.normalized();
  tangent_ = tangentBasis(b_j_);
}

void ReprojectionFactor::observeInRigCamera(const Pose3& T_c_cam0) {
  rig_camera_ = true;
  R_c_cam0_ = T_c_cam0.rotationMatrix();
  t_c_cam0_ = T_c_cam0.translation();
}

StereoAnchorFactor::StereoAnchorFactor(const Eigen::Vector2d& m_i, const Eigen::Vector2d& m_c, const Pose3& T_c_cam0,
                                       ReprojectionResidual type, double sqrt_information)
    : m_i_(m_i.x(), m_i.y(), 1.0),
      m_c_(m_c.x(), m_c.y(), 1.0),
      R_c_cam0_(T_c_cam0.rotationMatrix()),
      t_c_cam0_(T_c_cam0.translation()),
      type_(type),
      sqrt_information_(sqrt_information) {
  b_c_ = m_c_.normalized();
  tangent_ = tangentBasis(b_c_);
}

bool StereoAnchorFactor::evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double rho = parameters[0][0];
  if (!(std::abs(rho) > 1e-12)) return false;
  Vector3d m_i = m_i_;
  if (anchor_bearing_) m_i += Vector3d(parameters[0][1], parameters[0][2], 0.0);
  const Vector3d P = R_c_cam0_ * (m_i / rho) + t_c_cam0_;
  Eigen::Matrix<double, 2, 3> reduce;
  if (!projectionResidual(type_, P, m_c_, b_c_, tangent_, sqrt_information_, residuals, &reduce)) return false;
  if (jacobians == nullptr || jacobians[0] == nullptr) return true;
  landmarkJacobian(reduce, R_c_cam0_, m_i, rho, anchor_bearing_, jacobians[0]);
  return true;
}

ReprojectionFactor::ReprojectionFactor(const Eigen::Vector2d& m_i, const Eigen::Vector2d& v_i, double td_i,
                                       const Eigen::Vector2d& m_j, const Eigen::Vector2d& v_j, double td_j,
                                       ReprojectionResidual type, double sqrt_information)
    : ReprojectionFactor(m_i, m_j, type, sqrt_information) {
  has_td_ = true;
  v_i_ = Vector3d(v_i.x(), v_i.y(), 0.0);
  v_j_ = Vector3d(v_j.x(), v_j.y(), 0.0);
  td_i_ = td_i;
  td_j_ = td_j;
  sizes_.push_back(1);
}

namespace {

struct Chain {
  Matrix3d Ri, Rj, Rbc;
  Vector3d P_ci, P_bi, P_w, P_bj, P_cj;
};

Chain chain(double const* const* x, const Vector3d& m_i) {
  Chain c;
  const Map<const Vector3d> p_i(x[0]), p_j(x[1]), t_bc(x[2]);
  c.Ri = Map<const Quaterniond>(x[0] + 3).normalized().toRotationMatrix();
  c.Rj = Map<const Quaterniond>(x[1] + 3).normalized().toRotationMatrix();
  c.Rbc = Map<const Quaterniond>(x[2] + 3).normalized().toRotationMatrix();
  const double rho = x[3][0];
  c.P_ci = m_i / rho;
  c.P_bi = c.Rbc * c.P_ci + t_bc;
  c.P_w = c.Ri * c.P_bi + p_i;
  c.P_bj = c.Rj.transpose() * (c.P_w - p_j);
  c.P_cj = c.Rbc.transpose() * (c.P_bj - t_bc);
  return c;
}

}  // namespace

Vector3d ReprojectionFactor::pointInCameraJ(double const* const* parameters) const {
  Vector3d m_i = has_td_ ? Vector3d(m_i_ - (parameters[4][0] - td_i_) * v_i_) : m_i_;
  if (anchor_bearing_) m_i += Vector3d(parameters[3][1], parameters[3][2], 0.0);
  const Vector3d P_cj = chain(parameters, m_i).P_cj;
  return rig_camera_ ? Vector3d(R_c_cam0_ * P_cj + t_c_cam0_) : P_cj;
}

bool AnchorBearingFactor::evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  residuals[0] = sqrt_information_ * parameters[0][1];
  residuals[1] = sqrt_information_ * parameters[0][2];
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[0]);
    J << 0.0, sqrt_information_, 0.0,  //
        0.0, 0.0, sqrt_information_;
  }
  return true;
}

bool ReprojectionFactor::evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double rho = parameters[3][0];
  if (!(std::abs(rho) > 1e-12)) return false;
  // Observations moved to the states' instants (time-offset variant).
  const double td = has_td_ ? parameters[4][0] : 0.0;
  Vector3d m_i = has_td_ ? Vector3d(m_i_ - (td - td_i_) * v_i_) : m_i_;
  if (anchor_bearing_) m_i += Vector3d(parameters[3][1], parameters[3][2], 0.0);
  const Vector3d m_j = has_td_ ? Vector3d(m_j_ - (td - td_j_) * v_j_) : m_j_;
  const Vector3d b_j = has_td_ ? m_j.normalized() : b_j_;
  const Chain c = chain(parameters, m_i);
  Eigen::Matrix<double, 2, 3> reduce;  // d(residual)/d(P_cj), whitened
  if (rig_camera_) {
    if (!projectionResidual(type_, R_c_cam0_ * c.P_cj + t_c_cam0_, m_j, b_j, tangent_, sqrt_information_, residuals,
                            &reduce)) {
      return false;
    }
    reduce = reduce * R_c_cam0_;
  } else if (!projectionResidual(type_, c.P_cj, m_j, b_j, tangent_, sqrt_information_, residuals, &reduce)) {
    return false;
  }
  if (jacobians == nullptr) return true;

  using RowMajor2x7 = Eigen::Matrix<double, 2, 7, Eigen::RowMajor>;
  const Matrix3d RbcT = c.Rbc.transpose();
  const Matrix3d RbcT_RjT = RbcT * c.Rj.transpose();
  if (jacobians[0] != nullptr) {  // pose i
    Map<RowMajor2x7> J(jacobians[0]);
    Eigen::Matrix<double, 3, 6> d;
    d.leftCols<3>() = RbcT_RjT;
    d.rightCols<3>() = -RbcT_RjT * c.Ri * so3::hat(c.P_bi);
    J.setZero();
    J.leftCols<6>() = reduce * d;
  }
  if (jacobians[1] != nullptr) {  // pose j
    Map<RowMajor2x7> J(jacobians[1]);
    Eigen::Matrix<double, 3, 6> d;
    d.leftCols<3>() = -RbcT_RjT;
    d.rightCols<3>() = RbcT * so3::hat(c.P_bj);
    J.setZero();
    J.leftCols<6>() = reduce * d;
  }
  if (jacobians[2] != nullptr) {  // extrinsic
    Map<RowMajor2x7> J(jacobians[2]);
    const Matrix3d Rji = c.Rj.transpose() * c.Ri;
    Eigen::Matrix<double, 3, 6> d;
    d.leftCols<3>() = RbcT * (Rji - Matrix3d::Identity());
    d.rightCols<3>() = so3::hat(c.P_cj) - RbcT * Rji * c.Rbc * so3::hat(c.P_ci);
    J.setZero();
    J.leftCols<6>() = reduce * d;
  }
  if (jacobians[3] != nullptr) {  // inverse depth (and the anchor offset: P_ci = m_i / rho)
    const Matrix3d R_cj_ci = RbcT_RjT * c.Ri * c.Rbc;
    landmarkJacobian(reduce, R_cj_ci, m_i, rho, anchor_bearing_, jacobians[3]);
  }
  if (has_td_ && jacobians[4] != nullptr) {  // td: dm_i/dtd = -v_i moves P_ci, dm_j/dtd = -v_j the target
    Map<Eigen::Vector2d> J(jacobians[4]);
    J = reduce * (RbcT_RjT * c.Ri * c.Rbc * (-v_i_ / rho));
    if (type_ == ReprojectionResidual::kUnitPlane) {
      J += sqrt_information_ * v_j_.head<2>();
    } else {
      const double nm = m_j.norm();
      J += sqrt_information_ * (tangent_.transpose() * ((Matrix3d::Identity() - b_j * b_j.transpose()) / nm * v_j_));
    }
  }
  return true;
}

}  // namespace stagvio::estimation
