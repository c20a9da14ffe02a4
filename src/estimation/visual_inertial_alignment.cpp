#include "estimation/visual_inertial_alignment.hpp"

#include <Eigen/Dense>
#include <array>
#include <limits>
#include <cmath>
#include <sstream>

#include "internal/validation.hpp"
#include "stagvio/core/so3.hpp"

namespace stagvio::estimation {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::VectorXd;

Status VisualInertialAlignmentOptions::validate() const { return validateOptions(*this, "stagvio.estimator.sliding_window.initialization"); }

namespace {

Status refuse(const std::string& why) { return Status::FailedPrecondition("alignment: " + why); }

Quaterniond bodyRotation(const AlignmentFrame& f, const Pose3& T_body_cam) {
  return (f.T_c0_cam.rotation() * T_body_cam.rotation().conjugate()).normalized();
}

Status checkFrames(const std::vector<AlignmentFrame>& frames) {
  if (frames.size() < 2) return refuse("fewer than 2 frames");
  for (std::size_t k = 1; k < frames.size(); ++k) {
    if (frames[k].preintegration == nullptr) return refuse("frame " + std::to_string(k) + " has no pre-integration");
    if (!(frames[k].preintegration->dt() > 0.0)) return refuse("frame " + std::to_string(k) + ": zero IMU interval");
  }
  return Status::Ok();
}

/// Tangent basis of the unit vector n.
Eigen::Matrix<double, 3, 2> tangentBasis(const Vector3d& n) {
  Vector3d tmp = std::abs(n.z()) < 0.9 ? Vector3d::UnitZ() : Vector3d::UnitX();
  const Vector3d b1 = (tmp - n * n.dot(tmp)).normalized();
  const Vector3d b2 = n.cross(b1);
  Eigen::Matrix<double, 3, 2> B;
  B << b1, b2;
  return B;
}

}  // namespace

Status estimateGyroBias(std::vector<AlignmentFrame>& frames, const Pose3& T_body_cam, Vector3d* bias_gyro) {
  if (Status s = checkFrames(frames); !s.ok()) return s;
  // Each pre-integration may have its own linearization bias bg_k:
  // J_k (bg - bg_k) = Log(gamma_k^-1 q_rel), solved for bg.
  Matrix3d A = Matrix3d::Zero();
  Vector3d b = Vector3d::Zero();
  for (std::size_t k = 1; k < frames.size(); ++k) {
    const ImuPreintegration& pre = *frames[k].preintegration;
    const Quaterniond q_rel = bodyRotation(frames[k - 1], T_body_cam).conjugate() * bodyRotation(frames[k], T_body_cam);
    const Matrix3d J = pre.jacobian().block<3, 3>(kIdxR, kIdxBg);
    const Vector3d r = so3::log(pre.deltas().gamma.conjugate() * q_rel) + J * pre.linearizedBiasGyro();
    A += J.transpose() * J;
    b += J.transpose() * r;
  }
  const Eigen::LDLT<Matrix3d> ldlt(A);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) return refuse("gyro bias is unobservable");
  const Vector3d bg = ldlt.solve(b);
  if (!bg.allFinite()) return refuse("gyro bias is not finite");
  for (std::size_t k = 1; k < frames.size(); ++k) {
    ImuPreintegration& pre = *frames[k].preintegration;
    pre.repropagate(pre.linearizedBiasAccel(), bg);
  }
  if (bias_gyro != nullptr) *bias_gyro = bg;
  return Status::Ok();
}

Status alignVisualInertial(const std::vector<AlignmentFrame>& frames, const Pose3& T_body_cam, double g_norm,
                           const VisualInertialAlignmentOptions& options, AlignmentResult* result,
                           const KnownScale* known_scale) {
  if (known_scale != nullptr && !(detail::finitePositive(known_scale->scale) && detail::finitePositive(known_scale->sigma))) {
    return Status::InvalidArgument("alignVisualInertial: a known scale and its sigma must be > 0");
  }
  if (Status s = options.validate(); !s.ok()) return s;
  if (result == nullptr) return Status::InvalidArgument("alignVisualInertial: result is null");
  if (!detail::finitePositive(g_norm)) return Status::InvalidArgument("alignVisualInertial: g_norm must be > 0");
  if (Status s = checkFrames(frames); !s.ok()) return s;
  const int n = static_cast<int>(frames.size());
  const Vector3d p_bc = T_body_cam.translation();
  std::vector<Matrix3d> R(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) R[static_cast<std::size_t>(k)] = bodyRotation(frames[static_cast<std::size_t>(k)], T_body_cam).toRotationMatrix();

  // Accelerometer excitation.
  double excitation = 0.0;
  {
    std::vector<Vector3d> a;
    Vector3d mean = Vector3d::Zero();
    for (int k = 1; k < n; ++k) {
      const ImuPreintegration& pre = *frames[static_cast<std::size_t>(k)].preintegration;
      a.push_back(pre.deltas().beta / pre.dt());
      mean += a.back();
    }
    mean /= static_cast<double>(a.size());
    double var = 0.0;
    for (const Vector3d& x : a) var += (x - mean).squaredNorm();
    excitation = a.size() > 1 ? std::sqrt(var / static_cast<double>(a.size() - 1)) : 0.0;
  }
  if (known_scale == nullptr && excitation < options.min_accel_excitation) {
    std::ostringstream os;
    os << "accelerometer excitation " << excitation << " m/s^2 < min_accel_excitation " << options.min_accel_excitation;
    return refuse(os.str());
  }

  // Rows: 6 per frame pair. Columns: v_0..v_{n-1} (3n), then gravity (3 or
  // its 2 tangent coordinates), then the scale (1), then (refinement only)
  // the accelerometer bias along gravity, dba = u c with u the body-frame
  // direction of gravity (1).
  //   s dp - v_k dt - 1/2 g dt^2 - Rk Ja u c = Rk alpha + (Rk1 - Rk) p_bc
  //   v_k+1 - v_k - g dt - Rk Jb u c        = Rk beta
  // The bias matters for the scale: with |g| fixed, an uncompensated bias
  // along gravity (0.04 m/s^2 in the simulator) has nowhere to go but the
  // scale, which it moved by 77 % on a 2 s constant-speed turn (unit test
  // ScaleOnAConstantSpeedTurn). The horizontal components are not estimated:
  // over a few seconds they are indistinguishable from a gravity tilt and
  // from a body-fixed (centripetal) acceleration, and freeing them (even
  // with a 0.2 m/s^2 prior) made the scale worse; the estimator refines
  // them. The solve itself is unweighted, as VINS-Mono's (whitening by the
  // pre-integration covariance over-weights the position rows, whose error
  // is the SfM's, and cost the dynamic-drive tests half their accuracy);
  // `whiten` builds the covariance-weighted model (per-part variance
  // factors, prior accel_bias_sigma on the bias) for the scale's std.
  Vector3d u_body = Vector3d::UnitZ();  // set from the gravity estimate below
  // Wheel-speed rows (AlignmentFrame::wheel_speed_mps): frames with a speed,
  // and the direction of each v_k from the previous solve (zero: not known
  // yet, no row; a standing frame has rows v_k = 0 regardless).
  std::vector<int> wheel_frames;
  for (int k = 0; k < n; ++k) {
    const AlignmentFrame& f = frames[static_cast<std::size_t>(k)];
    if (std::isfinite(f.wheel_speed_mps) && f.wheel_sigma_mps > 0.0) wheel_frames.push_back(k);
  }
  std::vector<Vector3d> v_dir(static_cast<std::size_t>(n), Vector3d::Zero());
  const auto setVelocityDirections = [&](const VectorXd& sol) {
    for (int k : wheel_frames) {
      const Vector3d v = sol.segment<3>(3 * k);
      v_dir[static_cast<std::size_t>(k)] = v.norm() > 1e-6 ? Vector3d(v.normalized()) : Vector3d::Zero();
    }
  };
  const auto wheelRows = [&](int k) {
    const AlignmentFrame& f = frames[static_cast<std::size_t>(k)];
    if (f.wheel_speed_mps == 0.0) return 3;
    return v_dir[static_cast<std::size_t>(k)].isZero() ? 0 : 1;
  };
  // bias_cols: 0 (free solve), 1 (c along u), 3 (the full bias, for the
  // scale's std only: the horizontal bias is not estimated but its prior
  // uncertainty is, as a considered parameter, in the reported std).
  const auto build = [&](int g_cols, const Eigen::MatrixXd& G_map, const Vector3d& g_fixed, int bias_cols,
                         bool whiten, const std::array<double, 2>& variance_factor, MatrixXd* A, VectorXd* b) {
    const bool with_bias = bias_cols > 0;
    const int cols = 3 * n + g_cols + 1 + bias_cols;
    const int prior_rows = whiten ? bias_cols : 0;
    int wheel_rows = 0;
    for (int k : wheel_frames) wheel_rows += wheelRows(k);
    const int scale_rows = known_scale != nullptr ? 1 : 0;
    A->setZero(6 * (n - 1) + prior_rows + wheel_rows + scale_rows, cols);
    b->setZero(6 * (n - 1) + prior_rows + wheel_rows + scale_rows);
    if (scale_rows > 0) {
      // Unweighted solves: a row far heavier than the unit ones holds the scale.
      const double w = whiten ? 1.0 / known_scale->sigma : 1e4;
      const int r = 6 * (n - 1) + prior_rows + wheel_rows;
      (*A)(r, 3 * n + g_cols) = w;
      (*b)[r] = w * known_scale->scale;
    }
    {
      int r = 6 * (n - 1) + prior_rows;
      for (int k : wheel_frames) {
        const AlignmentFrame& f = frames[static_cast<std::size_t>(k)];
        const double w = whiten ? 1.0 / f.wheel_sigma_mps : 1.0;
        if (f.wheel_speed_mps == 0.0) {
          A->block<3, 3>(r, 3 * k) = w * Matrix3d::Identity();
          r += 3;
        } else if (wheelRows(k) == 1) {
          A->block<1, 3>(r, 3 * k) = w * v_dir[static_cast<std::size_t>(k)].transpose();
          (*b)[r] = w * f.wheel_speed_mps;
          r += 1;
        }
      }
    }
    for (int k = 0; k + 1 < n; ++k) {
      const ImuPreintegration& pre = *frames[static_cast<std::size_t>(k + 1)].preintegration;
      const double dt = pre.dt();
      const Matrix3d& Rk = R[static_cast<std::size_t>(k)];
      const Matrix3d& Rk1 = R[static_cast<std::size_t>(k + 1)];
      const Vector3d dp = frames[static_cast<std::size_t>(k + 1)].T_c0_cam.translation() -
                          frames[static_cast<std::size_t>(k)].T_c0_cam.translation();
      const int r = 6 * k;
      A->block<3, 3>(r, 3 * k) = -Matrix3d::Identity() * dt;
      A->block(r, 3 * n, 3, g_cols) = -0.5 * dt * dt * G_map;
      A->block<3, 1>(r, 3 * n + g_cols) = dp;
      b->segment<3>(r) = Rk * pre.deltas().alpha + (Rk1 - Rk) * p_bc + 0.5 * dt * dt * g_fixed;
      A->block<3, 3>(r + 3, 3 * k) = -Matrix3d::Identity();
      A->block<3, 3>(r + 3, 3 * (k + 1)) = Matrix3d::Identity();
      A->block(r + 3, 3 * n, 3, g_cols) = -dt * G_map;
      b->segment<3>(r + 3) = Rk * pre.deltas().beta + dt * g_fixed;
      if (!with_bias) continue;
      const int c = 3 * n + g_cols + 1;
      const Matrix3d Ja = pre.jacobian().block<3, 3>(kIdxP, kIdxBa);
      const Matrix3d Jb = pre.jacobian().block<3, 3>(kIdxV, kIdxBa);
      if (bias_cols == 1) {
        A->block<3, 1>(r, c) = -Rk * Ja * u_body;
        A->block<3, 1>(r + 3, c) = -Rk * Jb * u_body;
      } else {
        A->block<3, 3>(r, c) = -Rk * Ja;
        A->block<3, 3>(r + 3, c) = -Rk * Jb;
      }
      if (!whiten) continue;
      // Whitening, position and velocity rows apart: their covariance in c0
      // times a variance factor each (position rows carry the SfM
      // translations' errors, velocity rows only its rotations').
      const auto& P = pre.covariance();
      for (int part = 0; part < 2; ++part) {
        const int idx = part == 0 ? kIdxP : kIdxV;
        Matrix3d cov = variance_factor[static_cast<std::size_t>(part)] * Rk * P.block<3, 3>(idx, idx) * Rk.transpose();
        cov.diagonal().array() += 1e-12;
        const Matrix3d L = cov.llt().matrixL();
        const Matrix3d W = L.triangularView<Eigen::Lower>().solve(Matrix3d::Identity());
        A->middleRows(r + 3 * part, 3) = (W * A->middleRows(r + 3 * part, 3)).eval();
        b->segment<3>(r + 3 * part) = (W * b->segment<3>(r + 3 * part)).eval();
      }
    }
    if (with_bias && whiten) {
      const int c = 3 * n + g_cols + 1;
      const int r = 6 * (n - 1);
      for (int j = 0; j < bias_cols; ++j) (*A)(r + j, c + j) = 1.0 / options.accel_bias_sigma;
    }
  };
  MatrixXd A;
  VectorXd b;
  build(3, Matrix3d::Identity(), Vector3d::Zero(), 0, false, {1.0, 1.0}, &A, &b);
  VectorXd x = A.colPivHouseholderQr().solve(b);
  if (!x.allFinite()) return refuse("linear alignment is not finite");
  if (!wheel_frames.empty()) {
    // Again with the wheel rows, linearized at the first solve's velocities.
    setVelocityDirections(x);
    build(3, Matrix3d::Identity(), Vector3d::Zero(), 0, false, {1.0, 1.0}, &A, &b);
    x = A.colPivHouseholderQr().solve(b);
    if (!x.allFinite()) return refuse("linear alignment with wheel speeds is not finite");
  }
  Vector3d g = x.segment<3>(3 * n);
  double s = x[3 * n + 3];
  const double free_norm = g.norm();
  if (!(s > options.min_scale)) {
    std::ostringstream os;
    os << "scale " << s << " <= min_scale " << options.min_scale;
    return refuse(os.str());
  }
  if (std::abs(free_norm - g_norm) > options.max_gravity_error) {
    std::ostringstream os;
    os << "gravity magnitude " << free_norm << " m/s^2 is off the known " << g_norm << " by more than max_gravity_error "
       << options.max_gravity_error;
    return refuse(os.str());
  }
  // Gravity refinement on the sphere of radius g_norm, with the accelerometer
  // bias: g = g_norm n0 + B w, the fixed part on the right-hand side.
  Vector3d dba = Vector3d::Zero();
  const auto setBiasDirection = [&](const Vector3d& n0) {
    u_body.setZero();
    for (int k = 0; k < n; ++k) u_body += R[static_cast<std::size_t>(k)].transpose() * n0;
    u_body.normalize();
  };
  // One solve with gravity on its sphere around the current direction n0:
  // g = g_norm n0 + B w, the accelerometer bias along the body-averaged n0.
  const auto solveOnSphere = [&](const Vector3d& n0, Eigen::Matrix<double, 3, 2>* B) {
    setBiasDirection(n0);
    *B = tangentBasis(n0);
    setVelocityDirections(x);
    build(2, *B, g_norm * n0, 1, false, {1.0, 1.0}, &A, &b);
    x = A.colPivHouseholderQr().solve(b);
  };
  for (int it = 0; it < options.gravity_refinement_iterations; ++it) {
    const Vector3d n0 = g.normalized();
    Eigen::Matrix<double, 3, 2> B;
    solveOnSphere(n0, &B);
    if (!x.allFinite()) return refuse("gravity refinement is not finite");
    g = (g_norm * n0 + B * x.segment<2>(3 * n)).normalized() * g_norm;
    s = x[3 * n + 2];
    dba = x[3 * n + 3] * u_body;
  }
  double scale_std = 0.0;
  {
    // The scale's marginal std: the covariance-weighted model at the final
    // gravity, variance factors of position and velocity rows from the
    // solution's whitened residuals (the pre-integration covariance knows
    // nothing of the SfM poses' errors), then the normal equations of the
    // model with the full bias (see build).
    const Vector3d n0 = g.normalized();
    Eigen::Matrix<double, 3, 2> B;
    solveOnSphere(n0, &B);
    build(2, B, g_norm * n0, 1, true, {1.0, 1.0}, &A, &b);
    const VectorXd res = A * x - b;
    const int imu_rows = 6 * (n - 1);
    const int dof = std::max(1, (imu_rows - (3 * n + 4)) / 2);  // each part's share, split evenly
    std::array<double, 2> variance_factor{1.0, 1.0};            // position rows, velocity rows
    for (int part = 0; part < 2; ++part) {
      double sq = 0.0;
      for (int k = 0; k + 1 < n; ++k) sq += res.segment<3>(6 * k + 3 * part).squaredNorm();
      variance_factor[static_cast<std::size_t>(part)] = std::max(1.0, sq / dof);
    }
    build(2, B, g_norm * n0, 3, true, variance_factor, &A, &b);
    const MatrixXd N = A.transpose() * A;
    const Eigen::LDLT<MatrixXd> ldlt(N);
    VectorXd e = VectorXd::Zero(N.rows());
    e[3 * n + 2] = 1.0;
    scale_std = std::sqrt(std::max(0.0, e.dot(ldlt.solve(e))));
  }
  if (!(s > options.min_scale)) {
    std::ostringstream os;
    os << "refined scale " << s << " <= min_scale " << options.min_scale;
    return refuse(os.str());
  }
  result->relative_scale_std = std::isfinite(scale_std) ? scale_std / s : std::numeric_limits<double>::infinity();
  if (!(std::isfinite(scale_std)) || scale_std > options.max_relative_scale_std * s) {
    std::ostringstream os;
    os << "scale " << s << " is not observable yet: std " << scale_std / s << " of it > max_relative_scale_std "
       << options.max_relative_scale_std;
    return refuse(os.str());
  }
  result->bias_accel = dba;
  result->relative_scale_std = scale_std / s;
  result->scale = s;
  result->gravity_c0 = g;
  result->free_gravity_norm = free_norm;
  result->accel_excitation = excitation;
  result->bias_gyro = frames[1].preintegration->linearizedBiasGyro();
  result->v_c0.clear();
  result->T_c0_body.clear();
  for (int k = 0; k < n; ++k) {
    result->v_c0.push_back(x.segment<3>(3 * k));
    const Vector3d p = s * frames[static_cast<std::size_t>(k)].T_c0_cam.translation() - R[static_cast<std::size_t>(k)] * p_bc;
    result->T_c0_body.push_back(Pose3(Matrix3d(R[static_cast<std::size_t>(k)]), p));
  }
  return Status::Ok();
}

}  // namespace stagvio::estimation
