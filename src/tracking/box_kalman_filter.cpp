#include "stagvio/tracking/box_kalman_filter.hpp"

#include <Eigen/Cholesky>

namespace stagvio::tracking {

BoxKalmanFilter::BoxKalmanFilter(const Box& box, const Eigen::Vector4d& box_variance,
                                 const Eigen::Vector4d& velocity_variance) {
  x_ << box.cx, box.cy, box.w, box.h, 0.0, 0.0, 0.0, 0.0;
  P_.setZero();
  P_.diagonal().head<4>() = box_variance;
  P_.diagonal().tail<4>() = velocity_variance;
}

void BoxKalmanFilter::predict(double dt, const Eigen::Vector4d& accel_std) {
  // F = [I dt*I; 0 I]; written out blockwise to avoid 8x8 products.
  x_.head<4>() += dt * x_.tail<4>();
  const Eigen::Matrix4d Ppp = P_.topLeftCorner<4, 4>(), Ppv = P_.topRightCorner<4, 4>(),
                        Pvv = P_.bottomRightCorner<4, 4>();
  const Eigen::Matrix4d new_pv = Ppv + dt * Pvv;
  P_.topLeftCorner<4, 4>() = Ppp + dt * (Ppv + Ppv.transpose()) + dt * dt * Pvv;
  P_.topRightCorner<4, 4>() = new_pv;
  P_.bottomLeftCorner<4, 4>() = new_pv.transpose();
  const Eigen::Vector4d a2 = accel_std.cwiseProduct(accel_std);
  const double dt2 = dt * dt;
  for (int j = 0; j < 4; ++j) {
    P_(j, j) += 0.25 * dt2 * dt2 * a2(j);
    P_(j, j + 4) += 0.5 * dt2 * dt * a2(j);
    P_(j + 4, j) += 0.5 * dt2 * dt * a2(j);
    P_(j + 4, j + 4) += dt2 * a2(j);
  }
}

bool BoxKalmanFilter::warp(const Eigen::Matrix3d& H) {
  const Eigen::Vector3d q = H * Eigen::Vector3d(x_(0), x_(1), 1.0);
  if (!(q.z() > 1e-9) || !q.allFinite()) return false;
  const Eigen::Vector2d c = q.head<2>() / q.z();
  const Eigen::Matrix2d J = (H.topLeftCorner<2, 2>() - c * H.block<1, 2>(2, 0)) / q.z();
  const double sw = J.col(0).norm(), sh = J.col(1).norm();
  if (!(sw > 0.0) || !(sh > 0.0) || !J.allFinite()) return false;
  // A: the linear map of the whole state, per [position | rate] block
  // [J 0; 0 diag(sw, sh)].
  Eigen::Matrix4d B = Eigen::Matrix4d::Zero();
  B.topLeftCorner<2, 2>() = J;
  B(2, 2) = sw;
  B(3, 3) = sh;
  x_(0) = c.x();
  x_(1) = c.y();
  x_.segment<2>(2) = B.bottomRightCorner<2, 2>() * x_.segment<2>(2);
  x_.tail<4>() = B * x_.tail<4>();
  Covariance A = Covariance::Zero();
  A.topLeftCorner<4, 4>() = B;
  A.bottomRightCorner<4, 4>() = B;
  P_ = A * P_ * A.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
  return true;
}

Eigen::Vector4d BoxKalmanFilter::innovation(const Box& z) const {
  return Eigen::Vector4d(z.cx, z.cy, z.w, z.h) - x_.head<4>();
}

void BoxKalmanFilter::update(const Box& z, const Eigen::Matrix4d& R) {
  const Eigen::Vector4d nu = innovation(z);
  // With H = [I 0]: S = Ppp + R, K = P[:, 0:4] S^-1.
  const Eigen::Matrix4d S = P_.topLeftCorner<4, 4>() + R;
  const Eigen::Matrix<double, 8, 4> PHt = P_.leftCols<4>();
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(S);
  const Eigen::Matrix<double, 8, 4> K = ldlt.solve(PHt.transpose()).transpose();
  x_ += K * nu;
  // Joseph form: (I - K H) P (I - K H)^T + K R K^T.
  Covariance IKH = Covariance::Identity();
  IKH.leftCols<4>() -= K;
  P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
}

void BoxKalmanFilter::clampSize(double min_size) {
  for (int j = 2; j < 4; ++j) {
    if (x_(j) < min_size) {
      x_(j) = min_size;
      if (x_(j + 4) < 0.0) x_(j + 4) = 0.0;
    }
  }
}

void BoxKalmanFilter::holdSize() {
  for (int j = 6; j < 8; ++j) {
    x_(j) = 0.0;
    const double var = P_(j, j);
    P_.row(j).setZero();
    P_.col(j).setZero();
    P_(j, j) = var;
  }
}

}  // namespace stagvio::tracking
