#include "estimation/triangulation.hpp"

#include <Eigen/SVD>
#include <cmath>

namespace stagvio::estimation {

void DltTriangulator::add(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector2d& m) {
  Eigen::Matrix<double, 3, 4> P;
  P.leftCols<3>() = R;
  P.col(3) = t;
  A_.row(rows_++) = m.x() * P.row(2) - P.row(0);
  A_.row(rows_++) = m.y() * P.row(2) - P.row(1);
}

bool DltTriangulator::solve(Eigen::Vector3d* X) const {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A_, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h[3]) < 1e-12) return false;
  *X = h.head<3>() / h[3];
  return X->allFinite();
}

double stereoDepth(const Eigen::Vector2d& m0, const Eigen::Vector2d& m1, const Pose3& T_cam0_cam1) {
  const Eigen::Vector3d r0(m0.x(), m0.y(), 1.0);
  const Eigen::Vector3d r1 = T_cam0_cam1.rotation() * Eigen::Vector3d(m1.x(), m1.y(), 1.0);
  Eigen::Matrix<double, 3, 2> A;
  A.col(0) = r0;
  A.col(1) = -r1;
  const Eigen::Vector2d z = (A.transpose() * A).ldlt().solve(A.transpose() * T_cam0_cam1.translation());
  return z[0];
}

}  // namespace stagvio::estimation
