// IMU, reprojection and prior factors: analytic Jacobians against central
// differences on the manifold, the Ceres adapters and pose manifold, and
// marginalization against an explicit Schur complement.

#include <gtest/gtest.h>

#include <random>

#include "estimation/ceres_adapters.hpp"
#include "estimation/imu_factor.hpp"
#include "estimation/imu_preintegration.hpp"
#include "estimation/marginalization.hpp"
#include "estimation/pose_parameterization.hpp"
#include "estimation/reprojection_factor.hpp"
#include "stagvio/sim/imu_simulator.hpp"
#include "stagvio/sim/trajectory.hpp"
#include "stagvio/core/so3.hpp"

namespace stagvio::estimation {
namespace {

using Eigen::MatrixXd;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::VectorXd;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Tangent size of a block of ambient size `n` (7 = pose).
int tangentOf(int n) { return n == 7 ? 6 : n; }

/// Analytic (tangent) Jacobians of `f` at `params`.
std::vector<MatrixXd> analytic(const Factor& f, std::vector<std::vector<double>> params) {
  const int m = f.residualSize();
  std::vector<RowMatrix> J;
  std::vector<double*> jp;
  for (int s : f.parameterSizes()) J.emplace_back(m, s);
  for (auto& j : J) jp.push_back(j.data());
  std::vector<const double*> pp;
  for (auto& p : params) pp.push_back(p.data());
  VectorXd r(m);
  EXPECT_TRUE(f.evaluate(pp.data(), r.data(), jp.data()));
  std::vector<MatrixXd> out;
  for (std::size_t k = 0; k < J.size(); ++k) {
    const int n = f.parameterSizes()[k];
    out.push_back(J[k].leftCols(tangentOf(n)));
    if (n == 7) {
      EXPECT_EQ(J[k].col(6).norm(), 0.0);  // tangent convention
    }
  }
  return out;
}

VectorXd residual(const Factor& f, const std::vector<std::vector<double>>& params) {
  std::vector<const double*> pp;
  for (auto& p : params) pp.push_back(p.data());
  VectorXd r(f.residualSize());
  EXPECT_TRUE(f.evaluate(pp.data(), r.data(), nullptr));
  return r;
}

/// Central differences through the manifold's plus.
std::vector<MatrixXd> numeric(const Factor& f, const std::vector<std::vector<double>>& params, double h) {
  std::vector<MatrixXd> out;
  for (std::size_t k = 0; k < params.size(); ++k) {
    const int n = static_cast<int>(params[k].size());
    const int t = tangentOf(n);
    MatrixXd J(f.residualSize(), t);
    for (int i = 0; i < t; ++i) {
      auto plus = params, minus = params;
      if (n == 7) {
        double d[6] = {0, 0, 0, 0, 0, 0};
        d[i] = h;
        posePlus(params[k].data(), d, plus[k].data());
        d[i] = -h;
        posePlus(params[k].data(), d, minus[k].data());
      } else {
        plus[k][static_cast<std::size_t>(i)] += h;
        minus[k][static_cast<std::size_t>(i)] -= h;
      }
      J.col(i) = (residual(f, plus) - residual(f, minus)) / (2 * h);
    }
    out.push_back(J);
  }
  return out;
}

void expectJacobiansMatch(const Factor& f, const std::vector<std::vector<double>>& params, double h, double rel_tol,
                          const std::string& what) {
  const auto A = analytic(f, params);
  const auto N = numeric(f, params, h);
  for (std::size_t k = 0; k < A.size(); ++k) {
    const double scale = std::max(1.0, A[k].cwiseAbs().maxCoeff());
    EXPECT_LT((A[k] - N[k]).cwiseAbs().maxCoeff(), rel_tol * scale)
        << what << ": block " << k << "\nanalytic\n" << A[k] << "\nnumeric\n" << N[k];
  }
}

std::vector<double> poseVec(const Quaterniond& q, const Vector3d& p) {
  return {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
}

Quaterniond randomRotation(std::mt19937& rng, double angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  return so3::exp(Vector3d(n(rng), n(rng), n(rng)).normalized() * angle);
}

/// A pre-integration over [t0, t0 + dt] of the simulator trajectory.
ImuPreintegration makePreintegration(double t0, double dt, const Vector3d& lin_ba, const Vector3d& lin_bg) {
  sim::Trajectory traj;
  ImuNoiseOptions noise;
  noise.g_norm = 9.81;
  ImuPreintegration pre(noise, sim::ImuSimulator::ideal(traj.at(t0), fromSeconds(t0), 9.81), lin_ba, lin_bg);
  const int n = static_cast<int>(std::lround(dt * 200.0));
  for (int k = 1; k <= n; ++k) {
    const double t = t0 + k / 200.0;
    (void)pre.integrate(sim::ImuSimulator::ideal(traj.at(t), fromSeconds(t), 9.81));
  }
  return pre;
}

TEST(ImuFactor, AnalyticJacobiansMatchNumericAtRandomStates) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const ImuPreintegration pre = makePreintegration(6.0, 0.1, Vector3d(0.02, -0.01, 0.03), Vector3d(0.001, 0.002, -0.001));
  ImuFactor f(&pre);
  // Random states, the last ones with rotations near pi (the Log branch) and
  // large residual rotations.
  const double angles[] = {0.3, 1.5, 3.0, M_PI - 1e-4, M_PI - 1e-7};
  for (double angle : angles) {
    const Quaterniond qi = randomRotation(rng, angle);
    const double rel = angle > 3.0 ? 0.8 : 0.05;
    const Quaterniond qj = qi * pre.deltas().gamma * randomRotation(rng, rel);
    const Vector3d pi(n(rng), n(rng), n(rng)), pj = pi + Vector3d(n(rng), n(rng), n(rng));
    std::vector<double> sbi(9), sbj(9);
    for (auto& x : sbi) x = 0.05 * n(rng);
    for (auto& x : sbj) x = 0.05 * n(rng);
    sbi[0] = 2.0 * n(rng);
    sbj[0] = 2.0 * n(rng);
    expectJacobiansMatch(f, {poseVec(qi, pi), sbi, poseVec(qj, pj), sbj}, 1e-6, 2e-5,
                         "angle " + std::to_string(angle));
  }
}

TEST(ImuFactor, ZeroResidualAtTruthAndWhitened) {
  sim::Trajectory traj;
  const ImuPreintegration pre = makePreintegration(8.0, 0.2, Vector3d::Zero(), Vector3d::Zero());
  ImuFactor f(&pre);
  const sim::KinematicState a = traj.at(8.0), b = traj.at(8.2);
  std::vector<double> sbi(9, 0.0), sbj(9, 0.0);
  for (int k = 0; k < 3; ++k) {
    sbi[static_cast<std::size_t>(k)] = a.v_world[k];
    sbj[static_cast<std::size_t>(k)] = b.v_world[k];
  }
  const std::vector<std::vector<double>> params = {poseVec(a.q_world_body, a.p_world), sbi,
                                                   poseVec(b.q_world_body, b.p_world), sbj};
  std::vector<const double*> pp;
  for (auto& p : params) pp.push_back(p.data());
  EXPECT_LT(f.rawResidual(pp.data()).norm(), 1e-5);
  // Whitening: r^T r == raw^T P^-1 raw for an arbitrary perturbation.
  auto moved = params;
  moved[2][0] += 0.01;
  moved[1][4] += 0.02;
  std::vector<const double*> mp;
  for (auto& p : moved) mp.push_back(p.data());
  const auto raw = f.rawResidual(mp.data());
  Eigen::Matrix<double, 15, 1> r;
  ASSERT_TRUE(f.evaluate(mp.data(), r.data(), nullptr));
  const double expected = raw.dot(pre.covariance().ldlt().solve(raw));
  EXPECT_NEAR(r.squaredNorm(), expected, 1e-6 * expected);
}

struct ReprojectionCase {
  std::vector<std::vector<double>> params;
  Eigen::Vector2d m_i, m_j;
};

ReprojectionCase randomReprojection(std::mt19937& rng, double angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  ReprojectionCase c;
  const Pose3 T_bc(randomRotation(rng, 1.0), Vector3d(0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng)));
  const Pose3 T_wi(randomRotation(rng, angle), Vector3d(n(rng), n(rng), n(rng)));
  const Pose3 T_ci_cj(randomRotation(rng, 0.2), Vector3d(0.5 * n(rng), 0.5 * n(rng), 0.3 * n(rng)));
  const Pose3 T_wj = T_wi * T_bc * T_ci_cj * T_bc.inverse();
  const Vector3d P_ci(0.5 * n(rng), 0.5 * n(rng), 6.0 + n(rng));
  const Vector3d P_cj = T_ci_cj.inverse() * P_ci;
  c.m_i = P_ci.head<2>() / P_ci.z();
  c.m_j = P_cj.head<2>() / P_cj.z() + Eigen::Vector2d(0.01 * n(rng), 0.01 * n(rng));  // not at the optimum
  std::vector<double> pi(7), pj(7), ext(7);
  poseToArray(T_wi, pi.data());
  poseToArray(T_wj, pj.data());
  poseToArray(T_bc, ext.data());
  c.params = {pi, pj, ext, {1.0 / P_ci.z() * (1.0 + 0.1 * n(rng))}};
  return c;
}

TEST(ReprojectionFactor, AnalyticJacobiansMatchNumericUnitPlaneAndSphere) {
  std::mt19937 rng(11);
  for (ReprojectionResidual type : {ReprojectionResidual::kUnitPlane, ReprojectionResidual::kUnitSphere}) {
    for (double angle : {0.1, 2.0, M_PI - 1e-5}) {
      for (int trial = 0; trial < 3; ++trial) {
        const ReprojectionCase c = randomReprojection(rng, angle);
        ReprojectionFactor f(c.m_i, c.m_j, type, 460.0 / 1.5);
        expectJacobiansMatch(f, c.params, 1e-7, 1e-5,
                             std::string(type == ReprojectionResidual::kUnitPlane ? "plane" : "sphere") + " angle " +
                                 std::to_string(angle));
      }
    }
  }
}

TEST(ReprojectionFactor, ZeroAtTruthAndRejectsPointsBehind) {
  std::mt19937 rng(5);
  ReprojectionCase c = randomReprojection(rng, 0.5);
  // Exact observation in j.
  {
    ReprojectionFactor probe(c.m_i, c.m_j, ReprojectionResidual::kUnitPlane, 1.0);
    std::vector<const double*> pp;
    for (auto& p : c.params) pp.push_back(p.data());
    const Vector3d P = probe.pointInCameraJ(pp.data());
    c.m_j = P.head<2>() / P.z();
  }
  for (ReprojectionResidual type : {ReprojectionResidual::kUnitPlane, ReprojectionResidual::kUnitSphere}) {
    ReprojectionFactor f(c.m_i, c.m_j, type, 300.0);
    EXPECT_LT(residual(f, c.params).norm(), 1e-9);
  }
  // Negative inverse depth puts the point behind both cameras.
  auto behind = c.params;
  behind[3][0] = -behind[3][0];
  ReprojectionFactor f(c.m_i, c.m_j, ReprojectionResidual::kUnitPlane, 300.0);
  std::vector<const double*> pp;
  for (auto& p : behind) pp.push_back(p.data());
  Eigen::Vector2d r;
  EXPECT_FALSE(f.evaluate(pp.data(), r.data(), nullptr));
}

TEST(ReprojectionFactor, TimeOffsetJacobiansMatchNumeric) {
  std::mt19937 rng(23);
  std::normal_distribution<double> n(0.0, 1.0);
  for (ReprojectionResidual type : {ReprojectionResidual::kUnitPlane, ReprojectionResidual::kUnitSphere}) {
    for (int trial = 0; trial < 4; ++trial) {
      ReprojectionCase c = randomReprojection(rng, 0.5 + trial);
      const Eigen::Vector2d v_i(0.5 * n(rng), 0.5 * n(rng)), v_j(0.5 * n(rng), 0.5 * n(rng));
      ReprojectionFactor f(c.m_i, v_i, 0.01 * n(rng), c.m_j, v_j, 0.01 * n(rng), type, 460.0 / 1.5);
      ASSERT_TRUE(f.hasTimeOffset());
      ASSERT_EQ(f.parameterSizes().size(), 5u);
      c.params.push_back({0.02 * n(rng)});
      expectJacobiansMatch(f, c.params, 1e-7, 1e-5,
                           std::string(type == ReprojectionResidual::kUnitPlane ? "plane" : "sphere") + " td");
    }
  }
}

TEST(ReprojectionFactor, AnchorBearingJacobiansMatchNumericAndZeroOffsetIsThePlainFactor) {
  std::mt19937 rng(31);
  std::normal_distribution<double> n(0.0, 1.0);
  for (ReprojectionResidual type : {ReprojectionResidual::kUnitPlane, ReprojectionResidual::kUnitSphere}) {
    for (int trial = 0; trial < 4; ++trial) {
      ReprojectionCase c = randomReprojection(rng, 0.3 + trial);
      ReprojectionFactor plain(c.m_i, c.m_j, type, 460.0 / 1.5);
      ReprojectionFactor f(c.m_i, c.m_j, type, 460.0 / 1.5);
      f.estimateAnchorBearing();
      ASSERT_EQ(f.parameterSizes()[3], 3);
      auto params = c.params;
      params[3] = {c.params[3][0], 0.0, 0.0};
      EXPECT_LT((residual(f, params) - residual(plain, c.params)).norm(), 1e-12);
      // An offset moves the anchor's point: the same as the plain factor of the moved observation.
      const Eigen::Vector2d d(0.004 * n(rng), 0.004 * n(rng));
      params[3] = {c.params[3][0], d.x(), d.y()};
      ReprojectionFactor moved(c.m_i + d, c.m_j, type, 460.0 / 1.5);
      EXPECT_LT((residual(f, params) - residual(moved, c.params)).norm(), 1e-9);
      EXPECT_GT((residual(f, params) - residual(plain, c.params)).norm(), 1e-3);
      expectJacobiansMatch(f, params, 1e-7, 1e-5,
                           std::string(type == ReprojectionResidual::kUnitPlane ? "plane" : "sphere") + " anchor");
    }
  }
  // With the time offset too (five blocks).
  ReprojectionCase c = randomReprojection(rng, 0.9);
  ReprojectionFactor ft(c.m_i, Eigen::Vector2d(0.3, -0.2), 0.004, c.m_j, Eigen::Vector2d(-0.1, 0.2), -0.002,
                        ReprojectionResidual::kUnitPlane, 300.0);
  ft.estimateAnchorBearing();
  c.params[3] = {c.params[3][0], 0.002, -0.003};
  c.params.push_back({0.01});
  expectJacobiansMatch(ft, c.params, 1e-7, 1e-5, "plane anchor td");
  // The anchor observation's own residual.
  AnchorBearingFactor a(300.0);
  const std::vector<std::vector<double>> lm{{0.2, 0.003, -0.001}};
  const VectorXd r = residual(a, lm);
  EXPECT_NEAR(r[0], 0.9, 1e-12);
  EXPECT_NEAR(r[1], -0.3, 1e-12);
  expectJacobiansMatch(a, lm, 1e-7, 1e-9, "anchor residual");
}

// A stereo rig: cam1 0.11 m to the right of cam0, slightly rotated.
Pose3 rigCam1FromCam0() {
  const Pose3 T_cam0_cam1(Quaterniond(Eigen::AngleAxisd(0.01, Vector3d(0.2, 1.0, 0.1).normalized())),
                          Vector3d(0.11, 0.002, -0.001));
  return T_cam0_cam1.inverse();
}

TEST(ReprojectionFactor, RigCameraIsZeroAtTruthAndJacobiansMatchNumeric) {
  std::mt19937 rng(41);
  const Pose3 T_c1_c0 = rigCam1FromCam0();
  for (ReprojectionResidual type : {ReprojectionResidual::kUnitPlane, ReprojectionResidual::kUnitSphere}) {
    for (int trial = 0; trial < 4; ++trial) {
      ReprojectionCase c = randomReprojection(rng, 0.4 + trial);
      // The exact point in cam1 of frame j.
      ReprojectionFactor probe(c.m_i, c.m_j, type, 1.0);
      probe.observeInRigCamera(T_c1_c0);
      std::vector<const double*> pp;
      for (auto& p : c.params) pp.push_back(p.data());
      const Vector3d P1 = probe.pointInCameraJ(pp.data());
      ReprojectionFactor plain(c.m_i, c.m_j, type, 1.0);
      const Vector3d P0 = plain.pointInCameraJ(pp.data());
      EXPECT_LT((P1 - T_c1_c0 * P0).norm(), 1e-12);
      const Eigen::Vector2d m1 = P1.head<2>() / P1.z();
      ReprojectionFactor exact(c.m_i, m1, type, 300.0);
      exact.observeInRigCamera(T_c1_c0);
      EXPECT_LT(residual(exact, c.params).norm(), 1e-9);
      // cam0's observation is not cam1's: the rig camera's residual is not the plain one.
      EXPECT_GT((residual(exact, c.params) - residual(ReprojectionFactor(c.m_i, m1, type, 300.0), c.params)).norm(),
                1e-3);
      ReprojectionFactor f(c.m_i, m1 + Eigen::Vector2d(0.003, -0.002), type, 460.0 / 1.5);
      f.observeInRigCamera(T_c1_c0);
      expectJacobiansMatch(f, c.params, 1e-7, 1e-5, "rig camera");
      f.estimateAnchorBearing();
      auto params = c.params;
      params[3] = {c.params[3][0], 0.002, -0.001};
      expectJacobiansMatch(f, params, 1e-7, 1e-5, "rig camera, anchor bearing");
    }
  }
}

TEST(StereoAnchorFactor, ZeroAtTheStereoDepthAndJacobiansMatchNumeric) {
  const Pose3 T_c1_c0 = rigCam1FromCam0();
  for (ReprojectionResidual type : {ReprojectionResidual::kUnitPlane, ReprojectionResidual::kUnitSphere}) {
    for (double depth : {0.8, 4.0, 25.0}) {
      const Vector3d P0(0.3 * depth / 4.0, -0.2, depth);
      const Vector3d P1 = T_c1_c0 * P0;
      const Eigen::Vector2d m0 = P0.head<2>() / P0.z(), m1 = P1.head<2>() / P1.z();
      StereoAnchorFactor f(m0, m1, T_c1_c0, type, 300.0);
      EXPECT_LT(residual(f, {{1.0 / depth}}).norm(), 1e-9) << depth;
      // The baseline makes a wrong depth visible, by more for near points.
      const double off = residual(f, {{1.0 / (1.1 * depth)}}).norm();
      EXPECT_GT(off, depth < 10.0 ? 0.05 : 0.005) << depth;
      expectJacobiansMatch(f, {{1.1 / depth}}, 1e-8, 1e-5, "stereo anchor");
      f.estimateAnchorBearing();
      expectJacobiansMatch(f, {{1.1 / depth, 0.003, -0.002}}, 1e-8, 1e-5, "stereo anchor, bearing");
    }
  }
  // Behind cam1: refused.
  StereoAnchorFactor f(Eigen::Vector2d(0.1, 0.0), Eigen::Vector2d(0.1, 0.0), T_c1_c0, ReprojectionResidual::kUnitPlane,
                       300.0);
  const std::vector<double> rho{-0.5};
  const double* pp[] = {rho.data()};
  Eigen::Vector2d r;
  EXPECT_FALSE(f.evaluate(pp, r.data(), nullptr));
}

TEST(AnchoredInverseDepthManifold, RhoStaysInRangeOffsetsAreEuclidean) {
  AnchoredInverseDepthManifold m(0.005, 10.0);
  const double x[3] = {0.5, 0.01, -0.02};
  const double d[3] = {0.1, 0.003, 0.004};
  double y[3], back[3];
  ASSERT_TRUE(m.Plus(x, d, y));
  EXPECT_NEAR(y[1], 0.013, 1e-15);
  EXPECT_NEAR(y[2], -0.016, 1e-15);
  InverseDepthManifold rho(0.005, 10.0);
  double y0;
  ASSERT_TRUE(rho.Plus(x, d, &y0));
  EXPECT_EQ(y[0], y0);
  ASSERT_TRUE(m.Minus(y, x, back));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], d[i], 1e-12) << i;
  const double far[3] = {0.5, 0.0, 0.0}, huge[3] = {1e6, 0.0, 0.0};
  ASSERT_TRUE(m.Plus(far, huge, y));
  EXPECT_LE(y[0], 10.0);
}

TEST(ReprojectionFactor, TimeOffsetAtCaptureValueEqualsPlainFactorAndCompensatesMotion) {
  std::mt19937 rng(29);
  for (ReprojectionResidual type : {ReprojectionResidual::kUnitPlane, ReprojectionResidual::kUnitSphere}) {
    ReprojectionCase c = randomReprojection(rng, 0.7);
    const Eigen::Vector2d v_i(0.3, -0.2), v_j(-0.4, 0.1);
    const double td_i = 0.004, td_j = -0.003;
    ReprojectionFactor plain(c.m_i, c.m_j, type, 300.0);
    // td equal to both capture values: no compensation.
    ReprojectionFactor same(c.m_i, v_i, 0.01, c.m_j, v_j, 0.01, type, 300.0);
    auto p5 = c.params;
    p5.push_back({0.01});
    EXPECT_LT((residual(plain, c.params) - residual(same, p5)).norm(), 1e-12);
    // Observations taken as if the image were (td - td_k) late: the
    // compensated factor matches the plain factor at the true points (unit
    // plane; the sphere's tangent basis comes from the raw bearing).
    if (type != ReprojectionResidual::kUnitPlane) continue;
    ReprojectionFactor tdf(c.m_i + (0.02 - td_i) * v_i, v_i, td_i, c.m_j + (0.02 - td_j) * v_j, v_j, td_j, type,
                           300.0);
    p5.back() = {0.02};
    EXPECT_LT((residual(plain, c.params) - residual(tdf, p5)).norm(), 1e-9);
  }
}

TEST(RobustLoss, MatchesCeresLosses) {
  for (auto type : {RobustLoss::Type::kHuber, RobustLoss::Type::kCauchy}) {
    RobustLoss l{type, 1.3};
    std::unique_ptr<ceres::LossFunction> c(makeCeresLoss(l));
    for (double s : {0.0, 0.5, 1.69, 4.0, 100.0}) {
      double rho, drho, cr[3];
      l.evaluate(s, &rho, &drho);
      c->Evaluate(s, cr);
      EXPECT_NEAR(rho, cr[0], 1e-12);
      EXPECT_NEAR(drho, cr[1], 1e-12);
    }
  }
  EXPECT_EQ(makeCeresLoss(RobustLoss{}), nullptr);
}

TEST(PoseManifold, PlusMinusRoundTripAndCeresSolveThroughAdapters) {
  std::mt19937 rng(2);
  PoseManifold m;
  std::vector<double> x = poseVec(randomRotation(rng, 2.5), Vector3d(1, 2, 3)), y(7), d(6);
  const double delta[6] = {0.1, -0.2, 0.3, 0.2, -0.1, 0.05};
  ASSERT_TRUE(m.Plus(x.data(), delta, y.data()));
  ASSERT_TRUE(m.Minus(y.data(), x.data(), d.data()));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(d[static_cast<std::size_t>(i)], delta[i], 1e-12);
  EXPECT_NEAR(Eigen::Map<Quaterniond>(y.data() + 3).norm(), 1.0, 1e-12);

  // Two frames of the simulator's trajectory joined by a noise-free IMU
  // factor; frame i and the biases fixed, frame j perturbed: Ceres must
  // bring frame j back to the truth through the adapters and the manifold.
  sim::Trajectory traj;
  const ImuPreintegration pre = makePreintegration(10.0, 0.3, Vector3d::Zero(), Vector3d::Zero());
  ImuFactor f(&pre);
  const sim::KinematicState a = traj.at(10.0), b = traj.at(10.3);
  std::vector<double> pi = poseVec(a.q_world_body, a.p_world), pj = poseVec(b.q_world_body, b.p_world);
  std::vector<double> sbi(9, 0.0), sbj(9, 0.0);
  for (int k = 0; k < 3; ++k) {
    sbi[static_cast<std::size_t>(k)] = a.v_world[k];
    sbj[static_cast<std::size_t>(k)] = b.v_world[k] + 0.3;
  }
  const std::vector<double> pj_true = pj;
  const double kick[6] = {0.2, -0.1, 0.15, 0.05, -0.08, 0.1};
  std::vector<double> pj_start(7);
  posePlus(pj.data(), kick, pj_start.data());
  pj = pj_start;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  problem.AddParameterBlock(pi.data(), 7, &m);
  problem.AddParameterBlock(pj.data(), 7, &m);
  problem.AddResidualBlock(new CeresFactor(&f), nullptr, pi.data(), sbi.data(), pj.data(), sbj.data());
  problem.SetParameterBlockConstant(pi.data());
  problem.SetParameterBlockConstant(sbi.data());
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 20;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  std::vector<double> err(6);
  poseMinus(pj.data(), pj_true.data(), err.data());
  const double err_norm = Eigen::Map<Eigen::Matrix<double, 6, 1>>(err.data()).norm();
  EXPECT_LT(err_norm, 1e-5) << summary.BriefReport();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(sbj[static_cast<std::size_t>(k)], b.v_world[k], 1e-4);
}

TEST(PriorFactor, JacobianMatchesNumericAndResidualIsLinear) {
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> pose = poseVec(randomRotation(rng, 1.0), Vector3d(1, 0, 0)), e(3, 0.5);
  MatrixXd J0 = MatrixXd::Random(9, 9);
  VectorXd r0 = VectorXd::Random(9);
  PriorFactor p({{pose.data(), 7, true}, {e.data(), 3, false}},
                {pose[0], pose[1], pose[2], pose[3], pose[4], pose[5], pose[6], e[0], e[1], e[2]}, J0, r0);
  EXPECT_LT((residual(p, {pose, e}) - r0).norm(), 1e-12);
  // Exact at the linearization point...
  expectJacobiansMatch(p, {pose, e}, 1e-6, 1e-6, "prior at x_lin");
  // ...and, away from it, fixed (first estimates): the rotation columns then
  // differ from the true derivative by O(|dtheta|) only (Jr^-1 ~ I).
  std::vector<double> moved(7);
  const double d[6] = {0.01, 0.02, -0.01, 0.001, -0.002, 0.003};
  posePlus(pose.data(), d, moved.data());
  expectJacobiansMatch(p, {moved, {0.6, 0.4, 0.5}}, 1e-6, 5e-3, "prior moved");
  const auto A = analytic(p, {moved, {0.6, 0.4, 0.5}});
  EXPECT_LT((A[0] - J0.leftCols(6)).norm(), 1e-15);
  EXPECT_LT((A[1] - J0.rightCols(3)).norm(), 1e-15);
}

TEST(Marginalization, PriorInformationIsTheSchurComplementOfTheFullHessian) {
  // Three frames with IMU factors, a prior on frame 0 and landmarks anchored
  // in frame 0 seen by frames 1 and 2; marginalize frame 0 and the
  // landmarks, keep frames 1 and 2.
  sim::Trajectory traj;
  const Pose3 T_bc = Pose3(Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vector3d::UnitY())), Vector3d(0.1, 0, 0));
  std::vector<double> ext(7);
  poseToArray(T_bc, ext.data());
  std::vector<std::vector<double>> poses(3, std::vector<double>(7)), sbs(3, std::vector<double>(9, 0.0));
  std::vector<std::unique_ptr<ImuPreintegration>> pres;
  for (int k = 0; k < 3; ++k) {
    const sim::KinematicState s = traj.at(12.0 + 0.2 * k);
    poseToArray(s.T_world_body(), poses[static_cast<std::size_t>(k)].data());
    for (int i = 0; i < 3; ++i) sbs[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)] = s.v_world[i] + 0.01 * k;
    if (k > 0) pres.push_back(std::make_unique<ImuPreintegration>(makePreintegration(12.0 + 0.2 * (k - 1), 0.2, Vector3d::Zero(), Vector3d::Zero())));
  }
  ImuFactor imu01(pres[0].get()), imu12(pres[1].get());
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> depths;
  std::vector<std::unique_ptr<ReprojectionFactor>> vis;
  std::vector<int> vis_frame, vis_landmark;
  const Pose3 T_w_c0 = poseFromArray(poses[0].data()) * T_bc;
  for (int l = 0; l < 6; ++l) {
    const Vector3d pc(0.8 * n(rng), 0.8 * n(rng), 5.0 + n(rng));
    depths.push_back(1.0 / pc.z());
    for (int k = 1; k < 3; ++k) {
      const Vector3d pck = (poseFromArray(poses[static_cast<std::size_t>(k)].data()) * T_bc).inverse() * (T_w_c0 * pc);
      vis.push_back(std::make_unique<ReprojectionFactor>(pc.head<2>() / pc.z(),
                                                         pck.head<2>() / pck.z() + Eigen::Vector2d(0.002 * n(rng), 0.002 * n(rng)),
                                                         ReprojectionResidual::kUnitPlane, 300.0));
      vis_frame.push_back(k);
      vis_landmark.push_back(l);
    }
  }
  Eigen::VectorXd w = Eigen::VectorXd::Constant(15, 10.0);
  PriorFactor prior0({{poses[0].data(), 7, true}, {sbs[0].data(), 9, false}},
                     [&] {
                       std::vector<double> x(poses[0]);
                       x.insert(x.end(), sbs[0].begin(), sbs[0].end());
                       return x;
                     }(),
                     MatrixXd(w.asDiagonal()), VectorXd::Zero(15));

  Marginalizer m(1e-10);
  for (int k = 0; k < 3; ++k) {
    m.declareBlock({poses[static_cast<std::size_t>(k)].data(), 7, true});
    m.declareBlock({sbs[static_cast<std::size_t>(k)].data(), 9, false});
  }
  m.declareBlock({ext.data(), 7, true});
  m.setConstant(ext.data());
  for (auto& d : depths) m.declareBlock({&d, 1, false});
  m.addTerm(&prior0, {poses[0].data(), sbs[0].data()});
  m.addTerm(&imu01, {poses[0].data(), sbs[0].data(), poses[1].data(), sbs[1].data()});
  m.addTerm(&imu12, {poses[1].data(), sbs[1].data(), poses[2].data(), sbs[2].data()});
  for (std::size_t v = 0; v < vis.size(); ++v) {
    m.addTerm(vis[v].get(), {poses[0].data(), poses[static_cast<std::size_t>(vis_frame[v])].data(), ext.data(),
                             &depths[static_cast<std::size_t>(vis_landmark[v])]});
  }
  m.marginalize(poses[0].data());
  m.marginalize(sbs[0].data());
  for (auto& d : depths) m.marginalize(&d);
  Status st;
  const auto prior = m.build(&st);
  ASSERT_TRUE(prior) << st.message();
  ASSERT_EQ(prior->blocks().size(), 4u);  // frames 1, 2 (pose, speed-bias)

  // Independent computation: stack every residual's Jacobian in the
  // prior's block order (kept) followed by [pose0, sb0, depths].
  std::vector<const double*> order;
  for (const auto& b : prior->blocks()) order.push_back(b.data);
  order.push_back(poses[0].data());
  order.push_back(sbs[0].data());
  for (auto& d : depths) order.push_back(&d);
  auto offsetOf = [&](const double* p, int* size) {
    int off = 0;
    for (const double* q : order) {
      const int s = (q == poses[0].data() || q == poses[1].data() || q == poses[2].data()) ? 6
                    : (q == sbs[0].data() || q == sbs[1].data() || q == sbs[2].data()) ? 9
                                                                                         : 1;
      if (q == p) {
        *size = s;
        return off;
      }
      off += s;
    }
    return -1;
  };
  const int N = 6 * 3 + 9 * 3 + 6 - 0;  // all tangent dims (extrinsic constant)
  MatrixXd H = MatrixXd::Zero(N, N);
  VectorXd g = VectorXd::Zero(N);
  auto accumulate = [&](const Factor& f, const std::vector<double*>& blocks) {
    std::vector<std::vector<double>> vals;
    for (std::size_t k = 0; k < blocks.size(); ++k)
      vals.emplace_back(blocks[k], blocks[k] + f.parameterSizes()[k]);
    const auto J = analytic(f, vals);
    const VectorXd r = residual(f, vals);
    MatrixXd Jfull = MatrixXd::Zero(f.residualSize(), N);
    for (std::size_t k = 0; k < blocks.size(); ++k) {
      if (blocks[k] == ext.data()) continue;
      int s = 0;
      const int off = offsetOf(blocks[k], &s);
      Jfull.middleCols(off, s) = J[k];
    }
    H += Jfull.transpose() * Jfull;
    g += Jfull.transpose() * r;
  };
  accumulate(prior0, {poses[0].data(), sbs[0].data()});
  accumulate(imu01, {poses[0].data(), sbs[0].data(), poses[1].data(), sbs[1].data()});
  accumulate(imu12, {poses[1].data(), sbs[1].data(), poses[2].data(), sbs[2].data()});
  for (std::size_t v = 0; v < vis.size(); ++v) {
    accumulate(*vis[v], {poses[0].data(), poses[static_cast<std::size_t>(vis_frame[v])].data(), ext.data(),
                         &depths[static_cast<std::size_t>(vis_landmark[v])]});
  }
  const int nk = 30, nm = N - nk;
  const MatrixXd Hmm_inv = H.bottomRightCorner(nm, nm).inverse();
  const MatrixXd schur = H.topLeftCorner(nk, nk) - H.topRightCorner(nk, nm) * Hmm_inv * H.bottomLeftCorner(nm, nk);
  const VectorXd gs = g.head(nk) - H.topRightCorner(nk, nm) * Hmm_inv * g.tail(nm);
  const MatrixXd info = prior->information();
  EXPECT_LT((info - schur).norm(), 1e-7 * schur.norm()) << "schur norm " << schur.norm();
  EXPECT_LT((prior->jacobian().transpose() * prior->residualAtLinearization() - gs).norm(),
            1e-7 * std::max(1.0, gs.norm()));
  EXPECT_GT(schur.norm(), 1.0);
  EXPECT_LT((m.lastHessian() - H).norm(), 1e-9 * H.norm());
}

TEST(Marginalization, UndeclaredBlockIsAnError) {
  std::vector<double> a(3, 0.0);
  PriorFactor p({{a.data(), 3, false}}, a, MatrixXd::Identity(3, 3), VectorXd::Zero(3));
  Marginalizer m;
  m.addTerm(&p, {a.data()});
  Status st;
  EXPECT_EQ(m.build(&st), nullptr);
  EXPECT_FALSE(st.ok());
  EXPECT_THROW(Marginalizer(0.0), InvalidArgumentError);
}

}  // namespace
}  // namespace stagvio::estimation
