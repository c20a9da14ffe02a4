#include "estimation/sliding_window/problem.hpp"

#include <algorithm>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>

#include "stagvio/core/so3.hpp"

namespace stagvio::estimation::sw {

namespace {

std::unique_ptr<ReprojectionFactor> reprojection(const SlidingWindowEstimatorOptions& opt, const Observation& a,
                                                 const Eigen::Vector2d& m_a, const Observation& o,
                                                 const Eigen::Vector2d& m_o) {
  std::unique_ptr<ReprojectionFactor> f;
  if (opt.estimate_td) {
    // A cam1 point moves with its cam0 point's velocity (same instant, nearly the same image motion).
    f = std::make_unique<ReprojectionFactor>(m_a, a.velocity, a.td_capture, m_o, o.velocity, o.td_capture,
                                             opt.residual, sqrtInfo(opt));
  } else {
    f = std::make_unique<ReprojectionFactor>(m_a, m_o, opt.residual, sqrtInfo(opt));
  }
  if (opt.estimate_anchor_bearing) f->estimateAnchorBearing();
  return f;
}

}  // namespace

std::vector<VisualTerm> visualTerms(Window& w, const SlidingWindowEstimatorOptions& opt, Landmark& l) {
  std::vector<VisualTerm> terms;
  const Observation& anchor = l.obs[0];
  Frame& a = w.frameOf(anchor.frame_id);
  for (std::size_t k = 0; k < l.obs.size(); ++k) {
    const Observation& o = l.obs[k];
    Frame& b = w.frameOf(o.frame_id);
    std::vector<double*> blocks{a.pose, b.pose, w.extrinsic, l.state};
    if (opt.estimate_td) blocks.push_back(w.td);
    if (k > 0) terms.push_back({reprojection(opt, anchor, anchor.m, o, o.m), blocks});
    if (!o.has_cam1) continue;
    if (k == 0) {
      auto f = std::make_unique<StereoAnchorFactor>(anchor.m, o.m_cam1, w.T_cam1_cam0, opt.residual, sqrtInfo(opt));
      if (opt.estimate_anchor_bearing) f->estimateAnchorBearing();
      terms.push_back({std::move(f), {l.state}});
    } else {
      std::unique_ptr<ReprojectionFactor> f = reprojection(opt, anchor, anchor.m, o, o.m_cam1);
      f->observeInRigCamera(w.T_cam1_cam0);
      terms.push_back({std::move(f), blocks});
    }
  }
  return terms;
}

namespace {

/// Copies of the window's parameter blocks, contiguous and in the window's
/// order (frames, extrinsic, td, landmarks in id order). Ceres orders the
/// blocks inside an elimination group by address, and the summation order
/// of the Schur complement follows: solving on these copies makes the
/// result independent of where the heap put the frames and landmarks (two
/// estimators in one process, or an asynchronous pipeline's other
/// allocations, give byte-identical results).
class BlockCopies {
 public:
  explicit BlockCopies(std::size_t total) { data_.reserve(total); }  // no reallocation: pointers stay valid
  void add(double* original, int size) {
    const std::size_t off = data_.size();
    data_.insert(data_.end(), original, original + size);
    blocks_.push_back({original, size});
    copy_of_[original] = data_.data() + off;
  }
  double* operator()(double* original) const { return copy_of_.at(original); }
  std::vector<double*> operator()(const std::vector<double*>& originals) const {
    std::vector<double*> v;
    for (double* p : originals) v.push_back((*this)(p));
    return v;
  }
  void writeBack() const {
    const double* src = data_.data();
    for (const auto& [original, size] : blocks_) {
      std::copy(src, src + size, original);
      src += size;
    }
  }

 private:
  std::vector<double> data_;
  std::vector<std::pair<double*, int>> blocks_;
  std::unordered_map<const double*, double*> copy_of_;
};

}  // namespace

void solve(Window& w, const Calibration& calib, PriorFactor* prior, const SlidingWindowEstimatorOptions& opt,
           PoseManifold* pose_manifold, BackendSolverReport* report, BackendRecoveryStats* rstats) {
  const double rho_min = 1.0 / opt.max_depth_m, rho_max = 1.0 / opt.min_depth_m;
  std::size_t n_usable = 0;
  for (auto& [id, l] : w.landmarks) n_usable += w.usable(l);
  const int lm_size = w.landmarkBlockSize();
  BlockCopies x(16 * w.frames.size() + 8 + n_usable * static_cast<std::size_t>(lm_size));
  for (auto& f : w.frames) {
    x.add(f->pose, 7);
    x.add(f->speed_bias, 9);
  }
  x.add(w.extrinsic, 7);
  x.add(w.td, 1);
  for (auto& [id, l] : w.landmarks) {
    if (!w.usable(l)) continue;
    // The solve starts in the valid depth range and InverseDepthManifold
    // keeps it there (a point outside it is an outlier after the solve anyway).
    l.invDepth() = std::clamp(l.invDepth(), rho_min, rho_max);
    x.add(l.state, lm_size);
  }
  double* extrinsic = x(w.extrinsic);
  double* td = x(w.td);
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  // Both outlive the problem (declared before it).
  InverseDepthManifold inv_depth_manifold(rho_min, rho_max);
  AnchoredInverseDepthManifold anchored_manifold(rho_min, rho_max);
  ceres::Manifold* lm_manifold =
      w.anchor_bearing ? static_cast<ceres::Manifold*>(&anchored_manifold) : &inv_depth_manifold;
  const AnchorBearingFactor anchor_factor(sqrtInfo(opt));
  ceres::Problem problem(po);
  std::unique_ptr<ceres::LossFunction> loss(makeCeresLoss(robustLoss(opt)));

  for (auto& f : w.frames) {
    problem.AddParameterBlock(x(f->pose), 7, pose_manifold);
    problem.AddParameterBlock(x(f->speed_bias), 9);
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
    problem.AddResidualBlock(new CeresFactor(prior), nullptr, x(prior->blockPointers()));
  } else {
    problem.SetParameterBlockConstant(x(w.frames.front()->pose));  // gauge
  }
  for (std::size_t k = 1; k < w.frames.size(); ++k) {
    Frame& a = *w.frames[k - 1];
    Frame& b = *w.frames[k];
    const std::vector<double*> blocks{a.pose, a.speed_bias, b.pose, b.speed_bias};
    problem.AddResidualBlock(new CeresFactor(b.imu_factor.get()), nullptr, x(blocks));
  }
  for (auto& f : w.frames) {
    if (!f->wheel_factor) continue;
    const std::vector<double*> blocks{f->speed_bias};
    problem.AddResidualBlock(new CeresFactor(f->wheel_factor.get()), nullptr, x(blocks));
  }
  std::vector<std::unique_ptr<Factor>> factors;
  int n_landmarks = 0;
  for (auto& [id, l] : w.landmarks) {
    if (!w.usable(l)) continue;
    ++n_landmarks;
    problem.AddParameterBlock(x(l.state), lm_size, lm_manifold);
    if (w.anchor_bearing) problem.AddResidualBlock(new CeresFactor(&anchor_factor), loss.get(), x(l.state));
    for (VisualTerm& t : visualTerms(w, opt, l)) {
      factors.push_back(std::move(t.factor));
      problem.AddResidualBlock(new CeresFactor(factors.back().get()), loss.get(), x(t.blocks));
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
    if (w.usable(l)) ordering->AddElementToGroup(x(l.state), 0);
  for (auto& f : w.frames) {
    ordering->AddElementToGroup(x(f->pose), 1);
    ordering->AddElementToGroup(x(f->speed_bias), 1);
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
  x.writeBack();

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
  // Iteration 0 is the start, not a step.
  report->successful_steps = 0;
  for (std::size_t i = 1; i < summary.iterations.size(); ++i)
    report->successful_steps += summary.iterations[i].step_is_successful;
  report->stalled = report->iterations > 0 && report->successful_steps == 0;
  ++rstats->solves;
  rstats->solves_stalled += report->stalled;
  report->frames = static_cast<int>(w.frames.size());
  report->landmarks = n_landmarks;
  report->visual_residuals = static_cast<int>(factors.size());
  w.td[0] = std::clamp(w.td[0], -opt.max_td_s, opt.max_td_s);  // the bounds hold it; defensive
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

std::unique_ptr<PriorFactor> stillPrior(Frame& f, const SlidingWindowEstimatorOptions& opt, double g_norm) {
  using Eigen::Matrix3d;
  using Eigen::Vector3d;
  const InitializationOptions& io = opt.initialization;
  // Rows: position, yaw | tilt, velocity, accel bias, gyro bias (as
  // framePrior), then the still specific force: at rest the accelerometer
  // reads R^T (0, 0, g) + b_a, and its mean over the still interval fixes
  // that sum, not the tilt and the bias apart. With R = R0 Exp(dtheta) the
  // row is [gamma]x dtheta + db_a, gamma = R0^T (0, 0, g).
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(18, 15);
  J.block<3, 3>(0, 0) = Matrix3d::Identity() / opt.initial_position_sigma_m;
  const Matrix3d R0 = poseFromArray(f.pose).rotation().toRotationMatrix();
  const Vector3d u = R0.transpose() * Vector3d::UnitZ();
  const Matrix3d P = u * u.transpose();
  J.block<3, 3>(3, 3) = P / opt.initial_rotation_sigma_rad + (Matrix3d::Identity() - P) / io.still_prior_tilt_sigma_rad;
  J.block<3, 3>(6, 6) = Matrix3d::Identity() / opt.initial_velocity_sigma_mps;
  J.block<3, 3>(9, 9) = Matrix3d::Identity() / opt.initial_accel_bias_sigma;
  J.block<3, 3>(12, 12) = Matrix3d::Identity() / opt.initial_gyro_bias_sigma;
  const Vector3d gamma = R0.transpose() * Vector3d(0.0, 0.0, g_norm);
  J.block<3, 3>(15, 3) = so3::hat(gamma) / io.still_specific_force_sigma;
  J.block<3, 3>(15, 9) = Matrix3d::Identity() / io.still_specific_force_sigma;
  std::vector<ParameterBlockInfo> blocks = {{f.pose, 7, true}, {f.speed_bias, 9, false}};
  std::vector<double> x_lin(f.pose, f.pose + 7);
  x_lin.insert(x_lin.end(), f.speed_bias, f.speed_bias + 9);
  return std::make_unique<PriorFactor>(std::move(blocks), std::move(x_lin), J, Eigen::VectorXd::Zero(18));
}

}  // namespace stagvio::estimation::sw
