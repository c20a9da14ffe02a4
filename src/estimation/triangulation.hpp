#pragma once
/// \file estimation/triangulation.hpp
/// Linear (DLT) triangulation of one point, shared by the sliding window and
/// the visual SfM of the initializer (internal).

#include <Eigen/Core>

#include "stagvio/core/pose.hpp"

namespace stagvio::estimation {

/// Collects one point's observations, then solves the homogeneous system
/// A X = 0 by SVD (Hartley & Zisserman, 12.2). Observation k is the point's
/// projection m_k on the unit plane of a camera whose pose maps the
/// reference frame into it: x_k = R_k X + t_k.
class DltTriangulator {
 public:
  /// `observations`: how many add() calls follow (the system's size).
  explicit DltTriangulator(int observations) : A_(2 * observations, 4) {}

  void add(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector2d& m);
  /// The point in the reference frame; false when it is at infinity (the
  /// homogeneous coordinate vanishes) or not finite. Needs every add().
  bool solve(Eigen::Vector3d* X) const;

 private:
  Eigen::MatrixXd A_;
  int rows_ = 0;
};

/// Depth in cam0 of a point seen at m0 (cam0's unit plane) and m1 (cam1's):
/// the two rays' closest approach, z0 r0 - z1 r1 = c1 in cam0's frame.
/// Not finite, or <= 0, when the rays are parallel or meet behind the rig.
double stereoDepth(const Eigen::Vector2d& m0, const Eigen::Vector2d& m1, const Pose3& T_cam0_cam1);

}  // namespace stagvio::estimation
