// Unit tests of the sliding window's problem (src/estimation/sliding_window/problem.*):
// the solve on a small window of three frames on the simulator's trajectory,
// and the inverse-depth manifold (src/estimation/ceres_adapters.hpp).

#include <gtest/gtest.h>

#include <cmath>

#include "stagvio/core/so3.hpp"

#include "estimation/ceres_adapters.hpp"
#include "estimation/sliding_window/calibration.hpp"
#include "estimation/sliding_window/problem.hpp"
#include "estimation/sliding_window/triangulation.hpp"
#include "estimation/sliding_window/window.hpp"
#include "stagvio/sim/imu_simulator.hpp"
#include "stagvio/sim/trajectory.hpp"

namespace stagvio::estimation::sw {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kT0 = 6.0, kDt = 0.1;

/// Three frames 0.1 s apart on the simulator's trajectory (ideal IMU,
/// camera = body), frames 1 and 2 moved off the truth by a few cm so that
/// the solve has something to do; well-conditioned landmarks 4-9 m ahead of
/// frame 0, triangulated at the true poses.
struct SmallWindow {
  sim::Trajectory traj;
  ImuNoiseOptions noise;
  Window w{0.1, 200.0};
  SlidingWindowEstimatorOptions opt;

  SmallWindow() {
    noise.g_norm = 9.81;
    for (int k = 0; k < 3; ++k) {
      const double t = kT0 + kDt * k;
      const sim::KinematicState s = traj.at(t);
      NavState n;
      n.stamp = fromSeconds(t);
      n.T_world_body = s.T_world_body();
      n.v_world = s.v_world;
      auto f = w.makeFrame(n.stamp, n);
      if (k > 0) {
        const double ta = t - kDt;
        f->preintegration = std::make_unique<ImuPreintegration>(
            noise, sim::ImuSimulator::ideal(traj.at(ta), fromSeconds(ta), 9.81), Vector3d::Zero(), Vector3d::Zero());
        for (int i = 1; i <= 20; ++i) {
          const double ti = ta + kDt * i / 20.0;
          (void)f->preintegration->integrate(sim::ImuSimulator::ideal(traj.at(ti), fromSeconds(ti), 9.81));
        }
        f->imu_factor = std::make_unique<ImuFactor>(f->preintegration.get());
      }
      w.frames.push_back(std::move(f));
    }
    for (int i = 0; i < 12; ++i) {
      const Vector3d pc(-1.5 + 0.27 * i, 0.9 * std::sin(1.7 * i), 4.0 + 0.4 * i);
      addLandmark(100 + i, w.worldTCam(*w.frames[0]) * pc, Vector2d::Zero());
    }
    triangulate(w);
    for (int k = 1; k < 3; ++k) w.frames[static_cast<std::size_t>(k)]->pose[k - 1] += 0.03;
  }

  /// Observations of world point `pw` in every frame, frames 1, 2 moved by `shift` (normalized).
  void addLandmark(FeatureId id, const Vector3d& pw, const Vector2d& shift) {
    for (std::size_t k = 0; k < w.frames.size(); ++k) {
      const Vector3d pc = w.worldTCam(*w.frames[k]).inverse() * pw;
      Feature ft;
      ft.id = id;
      ft.normalized = pc.head<2>() / pc.z() + (k == 0 ? Vector2d::Zero() : Vector2d(shift * static_cast<double>(k)));
      w.addObservations(*w.frames[k], {ft});
    }
  }
};

TEST(SwProblem, AFarPointWhoseStepCrossesInfinityDoesNotStallTheSolve) {
  SmallWindow s;
  // A point 150 m ahead whose later observations moved against the
  // parallax by twice its amount: the least-squares inverse depth is about
  // -1/150, so the Gauss-Newton step takes it through 0 (behind every
  // camera: an invalid candidate). The inverse-depth manifold keeps it in the
  // depth range.
  const Pose3 T_w_c0 = s.w.worldTCam(*s.w.frames[0]);
  const Vector3d pw = T_w_c0 * Vector3d(0.5, -0.2, 150.0);
  // Parallax of the point between frame 0 and frame 1 (its projection
  // minus that of the same ray at infinity), per frame step.
  const Pose3 T_c1_c0 = s.w.worldTCam(*s.w.frames[1]).inverse() * T_w_c0;
  const Vector3d at_150 = T_c1_c0 * Vector3d(0.5, -0.2, 150.0);
  const Vector3d at_inf = T_c1_c0.rotation() * Vector3d(0.5, -0.2, 150.0);
  const Vector2d parallax = at_150.head<2>() / at_150.z() - at_inf.head<2>() / at_inf.z();
  ASSERT_GT(parallax.norm() * 460.0, 0.5);  // px: enough for the step to be large
  s.addLandmark(7, pw, -2.0 * parallax);
  Landmark& far = s.w.landmarks.at(7);
  far.invDepth() = 1.0 / 150.0;
  far.has_depth = true;

  Calibration calib;
  PoseManifold manifold;
  BackendSolverReport report;
  BackendRecoveryStats rstats;
  solve(s.w, calib, nullptr, s.opt, &manifold, &report, &rstats);
  ASSERT_TRUE(report.usable);
  EXPECT_GT(report.iterations, 0);
  // Without InverseDepthManifold every step of this solve is rejected (the
  // candidate has the far point behind the cameras): 0 accepted steps,
  // stalled, and the cost as it was.
  EXPECT_GT(report.successful_steps, 0);
  EXPECT_FALSE(report.stalled);
  EXPECT_EQ(rstats.solves, 1);
  EXPECT_EQ(rstats.solves_stalled, 0);
  EXPECT_LT(report.final_cost, 0.5 * report.initial_cost);
  EXPECT_GE(far.invDepth(), 1.0 / s.opt.max_depth_m);  // at most at the far end of the range
  EXPECT_LT(far.invDepth(), 1.0 / 150.0);               // moved away, as its observations ask
  // The well-conditioned landmarks stay near the truth (2 %: the bad point
  // still pulls a little through its robust loss).
  for (int i = 0; i < 12; ++i) {
    const double depth = 4.0 + 0.4 * i;
    EXPECT_NEAR(1.0 / s.w.landmarks.at(100 + i).invDepth(), depth, 0.02 * depth) << i;
  }
}

TEST(SwProblem, InverseDepthManifoldIsThePlainBlockToFirstOrderAndStaysInRange) {
  const InverseDepthManifold m(1.0 / 200.0, 10.0);
  const double rho = 0.05;
  double J = 0.0;
  ASSERT_TRUE(m.PlusJacobian(&rho, &J));
  const double h = 1e-7;
  double xp = 0.0, xm = 0.0;
  ASSERT_TRUE(m.Plus(&rho, &h, &xp));
  const double mh = -h;
  ASSERT_TRUE(m.Plus(&rho, &mh, &xm));
  EXPECT_NEAR((xp - xm) / (2.0 * h), J, 1e-6);  // d(rho (+) d)/dd at 0
  EXPECT_DOUBLE_EQ(J, 1.0);
  // A step that would take rho through 0, or make the point 20 times nearer,
  // changes its depth by at most a factor 2 (the default max_ratio).
  for (double d : {-0.06, -1.0, -1e3, 0.5, 1e3}) {
    double y = 0.0;
    ASSERT_TRUE(m.Plus(&rho, &d, &y));
    EXPECT_GE(y, 0.5 * rho * (1.0 - 1e-12)) << d;
    EXPECT_LE(y, 2.0 * rho * (1.0 + 1e-12)) << d;
  }
  // ... and stays in the depth range.
  const double near = 8.0, far = 0.006, up = 5.0, down = -0.005;
  double y_near = 0.0, y_far = 0.0;
  ASSERT_TRUE(m.Plus(&near, &up, &y_near));
  ASSERT_TRUE(m.Plus(&far, &down, &y_far));
  EXPECT_DOUBLE_EQ(y_near, 10.0);
  EXPECT_DOUBLE_EQ(y_far, 1.0 / 200.0);
  // A small step is applied as it is, to first order (|d| = 2 % of rho; the
  // rest is exp's d^2 / (2 rho)).
  const double small = 0.001;
  double y_small = 0.0;
  ASSERT_TRUE(m.Plus(&rho, &small, &y_small));
  EXPECT_NEAR(y_small, rho + small, small * small / rho);
  // Minus inverts Plus inside the range.
  const double d = -0.03;
  double y = 0.0, back = 0.0;
  ASSERT_TRUE(m.Plus(&rho, &d, &y));
  ASSERT_TRUE(m.Minus(&y, &rho, &back));
  EXPECT_NEAR(back, d, 1e-12);
  const double bad = -0.01;
  EXPECT_FALSE(m.Plus(&bad, &d, &y));  // not an inverse depth
}

TEST(SwProblem, AnInverseDepthOutsideTheDepthRangeStartsOnItsBound) {
  SmallWindow s;
  s.w.landmarks.at(100).invDepth() = 50.0;  // 2 cm: closer than min_depth_m
  Calibration calib;
  PoseManifold manifold;
  BackendSolverReport report;
  BackendRecoveryStats rstats;
  solve(s.w, calib, nullptr, s.opt, &manifold, &report, &rstats);
  ASSERT_TRUE(report.usable);  // Ceres refuses an infeasible start
  EXPECT_LE(s.w.landmarks.at(100).invDepth(), 1.0 / s.opt.min_depth_m);
}

TEST(SwProblem, TheStillPriorTiesTiltToTheAccelerometerBias) {
  // A frame at rest, tilted 10 deg about x. Perturbations in the prior's
  // tangent (pose: right-perturbed rotation at 3-5; speed/bias: v, b_a, b_g).
  SlidingWindowEstimatorOptions opt;
  EXPECT_TRUE(opt.initialization.still_prior_couples_tilt_and_bias);  // the default
  opt.initialization.still_prior_tilt_sigma_rad = 0.1;  // loose, so that the coupling stands out
  Window w{0.1, 200.0};
  NavState n;
  n.T_world_body = Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(10.0 * M_PI / 180.0, Vector3d::UnitX())), Vector3d(1, 2, 3));
  w.frames.push_back(w.makeFrame(0, n));
  Frame& f = *w.frames.back();
  const double g = 9.81;
  const auto prior = stillPrior(f, opt, g);
  const Eigen::MatrixXd H = prior->jacobian().transpose() * prior->jacobian();
  ASSERT_EQ(H.rows(), 15);
  const auto cost = [&](const Eigen::VectorXd& d) { return d.dot(H * d); };
  const Eigen::Matrix3d R0 = n.T_world_body.rotation().toRotationMatrix();
  const Vector3d gamma = R0.transpose() * Vector3d(0, 0, g);
  // A tilt of 0.01 rad (about body x, horizontal here) alone changes the
  // still specific force by g * 0.01: (0.098 / 0.01)^2 ~ 96.
  Eigen::VectorXd tilt = Eigen::VectorXd::Zero(15);
  tilt.segment<3>(3) = Vector3d(0.01, 0, 0);
  EXPECT_NEAR(cost(tilt), std::pow(g * 0.01 / opt.initialization.still_specific_force_sigma, 2) +
                              std::pow(0.01 / opt.initialization.still_prior_tilt_sigma_rad, 2),
              1e-6 * cost(tilt));
  // The same tilt with the bias that keeps R^T (0, 0, g) + b_a: only the
  // loose tilt and bias rows, two orders of magnitude less.
  Eigen::VectorXd tied = tilt;
  tied.segment<3>(9) = -so3::hat(gamma) * Vector3d(0.01, 0, 0);
  EXPECT_LT(cost(tied), 0.01 * cost(tilt));
  EXPECT_NEAR(cost(tied), std::pow(0.01 / opt.initialization.still_prior_tilt_sigma_rad, 2) +
                              std::pow(g * 0.01 / opt.initial_accel_bias_sigma, 2),
              1e-6);
  // Yaw (about world z, seen from the body) keeps the gauge's tight sigma.
  Eigen::VectorXd yaw = Eigen::VectorXd::Zero(15);
  yaw.segment<3>(3) = 0.01 * (R0.transpose() * Vector3d::UnitZ());
  EXPECT_NEAR(cost(yaw), std::pow(0.01 / opt.initial_rotation_sigma_rad, 2), 1e-9);
  // The uncoupled prior (the default) weighs the tilt alone by initial_rotation_sigma_rad.
  opt.initialization.still_prior_couples_tilt_and_bias = false;
  const auto plain = framePrior(f, opt, 1.0, false);
  const Eigen::MatrixXd Hp = plain->jacobian().transpose() * plain->jacobian();
  EXPECT_NEAR(tilt.dot(Hp * tilt), 1.0, 1e-9);
  // Validation names the fields.
  opt.initialization.still_specific_force_sigma = 0.0;
  EXPECT_NE(opt.validate().message().find("still_specific_force_sigma"), std::string::npos);
  opt.initialization.still_specific_force_sigma = 0.01;
  opt.initialization.still_prior_tilt_sigma_rad = -1.0;
  EXPECT_NE(opt.validate().message().find("still_prior_tilt_sigma_rad"), std::string::npos);
}

}  // namespace
}  // namespace stagvio::estimation::sw
