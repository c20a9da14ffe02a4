#include "estimation/sliding_window/problem.hpp"

#include <algorithm>
#include <memory>
#include <string>

namespace stagvio::estimation::sw {

std::unique_ptr<ReprojectionFactor> visualFactor(const SlidingWindowEstimatorOptions& opt, const Landmark& l,
                                                 const Observation& o) {
  if (opt.estimate_td) {
    const Observation& a = l.obs[0];
    return std::make_unique<ReprojectionFactor>(a.m, a.velocity, a.td_capture, o.m, o.velocity, o.td_capture,
                                                opt.residual, sqrtInfo(opt));
  }
  return std::make_unique<ReprojectionFactor>(l.obs[0].m, o.m, opt.residual, sqrtInfo(opt));
}

std::vector<double*> visualBlocks(Window& w, Frame& a, Frame& b, Landmark& l, bool estimate_td) {
  std::vector<double*> v{a.pose, b.pose, w.extrinsic, &l.inv_depth};
  if (estimate_td) v.push_back(w.td);
  return v;
}

void solve(Window& w, const Calibration& calib, PriorFactor* prior, const SlidingWindowEstimatorOptions& opt,
           PoseManifold* pose_manifold, BackendSolverReport* report, BackendRecoveryStats* rstats) {
  double* extrinsic = w.extrinsic;
  double* td = w.td;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  InverseDepthManifold inv_depth_manifold;  // outlives the problem (declared before it)
  ceres::Problem problem(po);
  std::unique_ptr<ceres::LossFunction> loss(makeCeresLoss(robustLoss(opt)));

  for (auto& f : w.frames) {
    problem.AddParameterBlock(f->pose, 7, pose_manifold);
    problem.AddParameterBlock(f->speed_bias, 9);
  }
  problem.AddParameterBlock(extrinsic, 7, pose_manifold);
  if (calib.extrinsic_active) {
    problem.AddResidualBlock(new CeresFactor(calib.extrinsic_prior.get()), nullptr, extrinsic);
  } else {
    problem.SetParameterBlockConstant(extrinsic);
  }
  if (opt.estimate_td) {
    problem.AddParameterBlock(td, 1);
    if (calib.td_active) {
      problem.AddResidualBlock(new CeresFactor(calib.td_prior.get()), nullptr, td);
      problem.SetParameterLowerBound(td, 0, -opt.max_td_s);
      problem.SetParameterUpperBound(td, 0, opt.max_td_s);
    } else {
      problem.SetParameterBlockConstant(td);
    }
  }
  if (prior) {
    problem.AddResidualBlock(new CeresFactor(prior), nullptr, prior->blockPointers());
  } else {
    problem.SetParameterBlockConstant(w.frames.front()->pose);  // gauge
  }
  for (std::size_t k = 1; k < w.frames.size(); ++k) {
    Frame& a = *w.frames[k - 1];
    Frame& b = *w.frames[k];
    problem.AddResidualBlock(new CeresFactor(b.imu_factor.get()), nullptr, a.pose, a.speed_bias, b.pose,
                             b.speed_bias);
  }
  std::vector<std::unique_ptr<ReprojectionFactor>> factors;
  int n_landmarks = 0;
  for (auto& [id, l] : w.landmarks) {
    if (!w.usable(l)) continue;
    Frame& a = w.frameOf(l.obs[0].frame_id);
    ++n_landmarks;
    // rho > 0 through every step (InverseDepthManifold: without it, 40 % of
    // the frames of stagvio_bench's 150-feature sequence spent all their
    // iterations retrying one far point's invalid step); the solve starts
    // inside the valid depth range (a point outside it is an outlier
    // after the solve anyway).
    l.inv_depth = std::clamp(l.inv_depth, 1.0 / opt.max_depth_m, 1.0 / opt.min_depth_m);
    problem.AddParameterBlock(&l.inv_depth, 1, &inv_depth_manifold);
    for (std::size_t k = 1; k < l.obs.size(); ++k) {
      Frame& b = w.frameOf(l.obs[k].frame_id);
      factors.push_back(visualFactor(opt, l, l.obs[k]));
      problem.AddResidualBlock(new CeresFactor(factors.back().get()), loss.get(),
                               visualBlocks(w, a, b, l, opt.estimate_td));
    }
  }

  ceres::Solver::Options so;
  // Schur ordering: the inverse depths are eliminated, everything else is
  // the reduced camera system. Left to itself Ceres picks an independent set
  // that also takes speed/bias blocks (lower degree than most landmarks):
  // mixed e-block sizes force its generic <dynamic> Schur eliminator, while
  // landmarks alone (rows of 2) get the <2, dynamic, dynamic> one.
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (auto& [id, l] : w.landmarks)
    if (w.usable(l)) ordering->AddElementToGroup(&l.inv_depth, 0);
  for (auto& f : w.frames) {
    ordering->AddElementToGroup(f->pose, 1);
    ordering->AddElementToGroup(f->speed_bias, 1);
  }
  ordering->AddElementToGroup(extrinsic, 1);
  if (opt.estimate_td) ordering->AddElementToGroup(td, 1);
  if (opt.solver.linear_solver == BackendSolverOptions::LinearSolver::kDenseSchur) so.linear_solver_ordering = ordering;
  so.linear_solver_type = opt.solver.linear_solver == BackendSolverOptions::LinearSolver::kDenseSchur
                              ? ceres::DENSE_SCHUR
                              : ceres::SPARSE_NORMAL_CHOLESKY;
  so.trust_region_strategy_type = opt.solver.trust_region == BackendSolverOptions::TrustRegion::kDogleg
                                      ? ceres::DOGLEG
                                      : ceres::LEVENBERG_MARQUARDT;
  so.max_num_iterations = opt.solver.max_iterations;
  so.function_tolerance = opt.solver.function_tolerance;
  // No wall-clock budget unless one is configured (determinism, see the option).
  if (opt.solver.max_solver_time_s > 0.0) so.max_solver_time_in_seconds = opt.solver.max_solver_time_s;
  so.num_threads = opt.solver.num_threads;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  report->solved = true;
  report->iterations = static_cast<int>(summary.iterations.size()) - 1;
  report->solve_time_s = summary.total_time_in_seconds;
  report->initial_cost = summary.initial_cost;
  report->final_cost = summary.final_cost;
  report->usable = summary.IsSolutionUsable();
  report->termination = ceres::TerminationTypeToString(summary.termination_type);
  // Ceres ends a time-limited solve with NO_CONVERGENCE and this message.
  report->time_limited =
      opt.solver.max_solver_time_s > 0.0 && summary.message.find("Maximum solver time") != std::string::npos;
  rstats->solves_time_limited += report->time_limited;
  report->frames = static_cast<int>(w.frames.size());
  report->landmarks = n_landmarks;
  report->visual_residuals = static_cast<int>(factors.size());
  td[0] = std::clamp(td[0], -opt.max_td_s, opt.max_td_s);  // the bounds hold it; defensive
  calib.fillReport(w, report);
}

int repropagateIfNeeded(Window& w, const SlidingWindowEstimatorOptions& opt) {
  int n = 0;
  for (std::size_t k = 1; k < w.frames.size(); ++k) {
    Frame& a = *w.frames[k - 1];
    Frame& b = *w.frames[k];
    ImuPreintegration& pre = *b.preintegration;
    if ((a.ba() - pre.linearizedBiasAccel()).norm() > opt.repropagate_accel_bias ||
        (a.bg() - pre.linearizedBiasGyro()).norm() > opt.repropagate_gyro_bias) {
      pre.repropagate(a.ba(), a.bg());
      b.imu_factor->refreshInformation();
      ++n;
    }
  }
  return n;
}

std::unique_ptr<PriorFactor> framePrior(Frame& f, const SlidingWindowEstimatorOptions& opt, double sigma_scale,
                                        bool gauge_only) {
  using Eigen::Matrix3d;
  using Eigen::Vector3d;
  const double scale = sigma_scale;  // 1 * sigma == sigma exactly: the unscaled prior's figures
  Eigen::VectorXd w(15);
  w << Vector3d::Constant(1.0 / opt.initial_position_sigma_m),
      Vector3d::Constant(1.0 / (scale * opt.initial_rotation_sigma_rad)),
      Vector3d::Constant(1.0 / (scale * opt.initial_velocity_sigma_mps)),
      Vector3d::Constant(1.0 / (scale * opt.initial_accel_bias_sigma)),
      Vector3d::Constant(1.0 / (scale * opt.initial_gyro_bias_sigma));
  Eigen::MatrixXd sqrt_info = w.asDiagonal();
  if (gauge_only) {
    // The rotation is perturbed in the body frame: split it into yaw
    // (about world z seen from the body) and tilt.
    const Vector3d u = poseFromArray(f.pose).rotation().conjugate() * Vector3d::UnitZ();
    const Matrix3d P = u * u.transpose();
    sqrt_info.block<3, 3>(3, 3) = P / opt.initial_rotation_sigma_rad +
                                  (Matrix3d::Identity() - P) / opt.initialization.vi_prior_tilt_sigma_rad;
    sqrt_info.block<3, 3>(6, 6) = Matrix3d::Identity() / opt.initialization.vi_prior_velocity_sigma_mps;
  }
  std::vector<ParameterBlockInfo> blocks = {{f.pose, 7, true}, {f.speed_bias, 9, false}};
  std::vector<double> x_lin(f.pose, f.pose + 7);
  x_lin.insert(x_lin.end(), f.speed_bias, f.speed_bias + 9);
  return std::make_unique<PriorFactor>(std::move(blocks), std::move(x_lin), sqrt_info, Eigen::VectorXd::Zero(15));
}

}  // namespace stagvio::estimation::sw
