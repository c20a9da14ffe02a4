#pragma once
/// \file tracking/box_kalman_filter.hpp
/// `BoxKalmanFilter`: the constant-velocity Kalman filter of one prompt
/// track (paper Eq. 1). State x = [cx, cy, w, h, vx, vy, vw, vh]: the box
/// centre and size in px (box.hpp) and their rates in px/s. Measurement
/// z = [cx, cy, w, h] (px), H = [I4 0].
///
/// Motion model over dt seconds: p' = p + dt v, v' = v, with white-noise
/// acceleration of std a_j (px/s^2) per dimension, i.e. per dimension
/// Q = a_j^2 [dt^4/4, dt^3/2; dt^3/2, dt^2] (Bar-Shalom's discrete
/// white-noise acceleration model).

#include <Eigen/Core>

#include "stagvio/core/box.hpp"
#include "stagvio/export.hpp"

namespace stagvio::tracking {

class STAGVIO_EXPORT BoxKalmanFilter {
 public:
  using State = Eigen::Matrix<double, 8, 1>;
  using Covariance = Eigen::Matrix<double, 8, 8>;

  BoxKalmanFilter() = default;
  /// Starts at `box` with zero velocity. `box_variance` (px^2, per
  /// [cx, cy, w, h]) and `velocity_variance` ((px/s)^2) give the diagonal
  /// of the initial covariance.
  BoxKalmanFilter(const Box& box, const Eigen::Vector4d& box_variance, const Eigen::Vector4d& velocity_variance);

  /// x <- F x, P <- F P F^T + Q. `dt` in s (>= 0), `accel_std` in px/s^2.
  void predict(double dt, const Eigen::Vector4d& accel_std);

  /// Camera-motion compensation: re-expresses the state in the frame that
  /// the homography `H_cur_prev` (tracking/camera_motion.hpp) maps to. The
  /// centre goes through H; with J the 2x2 Jacobian of H at the centre,
  /// the centre velocity becomes J v, the sizes and their rates are scaled
  /// by the column norms of J, and P <- A P A^T with A the same linear map
  /// (BoT-SORT's compensation, extended from affine to homography).
  /// Returns false (state unchanged) when H cannot map the centre.
  bool warp(const Eigen::Matrix3d& H_cur_prev);

  /// z - H x, px.
  Eigen::Vector4d innovation(const Box& z) const;

  /// Standard update with measurement noise R (px^2, 4x4 symmetric positive
  /// definite); the covariance uses the Joseph form, which stays symmetric
  /// positive semi-definite for any gain.
  void update(const Box& z, const Eigen::Matrix4d& R);

  /// Keeps w and h at least `min_size` px; a rate that drove a size below
  /// it is zeroed (a coasting box must not invert).
  void clampSize(double min_size);

  /// Sets the size rates vw, vh to zero (and their covariance rows to zero
  /// but for the variances): the box keeps its size while it coasts.
  void holdSize();

  const State& state() const { return x_; }
  const Covariance& covariance() const { return P_; }
  /// The box part H x.
  Box box() const { return {x_(0), x_(1), x_(2), x_(3)}; }
  /// The box part of the covariance, H P H^T, px^2.
  Eigen::Matrix4d boxCovariance() const { return P_.topLeftCorner<4, 4>(); }

  /// For tests and warm starts: set the state and covariance directly.
  void setState(const State& x, const Covariance& P) {
    x_ = x;
    P_ = P;
  }

 private:
  State x_ = State::Zero();
  Covariance P_ = Covariance::Identity();
};

}  // namespace stagvio::tracking
