// The newest state's covariance: MarginalCovariance against a dense
// inverse, the figures derived from it, and the estimator's covariance
// against its own errors on synthetic visual-inertial drives.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

#include "estimation/marginal_covariance.hpp"
#include "estimation/pose_parameterization.hpp"
#include "estimation/sliding_window/uncertainty.hpp"
#include "stagvio/core/so3.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "support/backend_noise.hpp"
#include "support/backend_test_scene.hpp"

namespace stagvio::estimation {
namespace {

/// r = A (x - x0) over its blocks' tangents (pose blocks by poseMinus), a
/// linear term whose Hessian is A^T A exactly.
class LinearFactor final : public Factor {
 public:
  LinearFactor(std::vector<ParameterBlockInfo> blocks, Eigen::MatrixXd A)
      : blocks_(std::move(blocks)), A_(std::move(A)) {
    for (const auto& b : blocks_) {
      sizes_.push_back(b.size);
      x0_.emplace_back(b.data, b.data + b.size);
    }
  }
  int residualSize() const override { return static_cast<int>(A_.rows()); }
  const std::vector<int>& parameterSizes() const override { return sizes_; }
  bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    Eigen::VectorXd dx(A_.cols());
    int off = 0;
    for (std::size_t k = 0; k < blocks_.size(); ++k) {
      if (blocks_[k].is_pose) {
        poseMinus(parameters[k], x0_[k].data(), dx.data() + off);
      } else {
        for (int i = 0; i < blocks_[k].size; ++i) dx[off + i] = parameters[k][i] - x0_[k][static_cast<std::size_t>(i)];
      }
      off += blocks_[k].tangentSize();
    }
    Eigen::Map<Eigen::VectorXd>(residuals, A_.rows()) = A_ * dx;
    if (jacobians == nullptr) return true;
    off = 0;
    for (std::size_t k = 0; k < blocks_.size(); ++k) {
      const int t = blocks_[k].tangentSize();
      if (jacobians[k] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[k], A_.rows(),
                                                                                             blocks_[k].size);
        J.setZero();
        J.leftCols(t) = A_.middleCols(off, t);
      }
      off += t;
    }
    return true;
  }

 private:
  std::vector<ParameterBlockInfo> blocks_;
  Eigen::MatrixXd A_;
  std::vector<int> sizes_;
  std::vector<std::vector<double>> x0_;
};

TEST(MarginalCovariance, EqualsTheDenseInverseWithLocalBlocksEliminated) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  auto random = [&](int r, int c) {
    Eigen::MatrixXd M(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) M(i, j) = g(rng);
    return M;
  };
  // Two poses (6), one speed block (9), four 1-dim "landmarks" and one
  // 2-dim one (local); one landmark also shares a term with the speed block.
  double pose_a[7] = {0, 0, 0, 0, 0, 0, 1}, pose_b[7] = {1, 2, 3, 0, 0, 0.3826834, 0.9238795};
  double sb[9] = {};
  double lm[4][1] = {{0.5}, {0.2}, {0.1}, {0.3}};
  double lm2[2] = {0.4, -0.1};
  const ParameterBlockInfo A{pose_a, 7, true}, B{pose_b, 7, true}, V{sb, 9, false};
  std::vector<LinearFactor> factors;
  factors.reserve(12);
  factors.emplace_back(std::vector<ParameterBlockInfo>{A, V}, random(16, 15));  // prior-like
  factors.emplace_back(std::vector<ParameterBlockInfo>{A, B, V}, random(9, 21));
  for (int i = 0; i < 4; ++i) {
    const ParameterBlockInfo L{lm[i], 1, false};
    factors.emplace_back(std::vector<ParameterBlockInfo>{A, B, L}, random(2, 13));
    factors.emplace_back(std::vector<ParameterBlockInfo>{B, L}, random(2, 7));
  }
  const ParameterBlockInfo L2{lm2, 2, false};
  factors.emplace_back(std::vector<ParameterBlockInfo>{V, {lm[0], 1, false}}, random(3, 10));
  factors.emplace_back(std::vector<ParameterBlockInfo>{A, L2}, random(2, 8));
  factors.emplace_back(std::vector<ParameterBlockInfo>{B, L2}, random(2, 8));
  MarginalCovariance mc;
  mc.declareBlock(A);
  mc.declareBlock(B);
  mc.declareBlock(V);
  for (auto& l : lm) mc.declareBlock({l, 1, false}, /*local=*/true);
  mc.declareBlock(L2, /*local=*/true);
  // Dense reference: columns [A 6 | B 6 | V 9 | l0..l3 | lm2 2].
  const int n = 27;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  auto columnOf = [&](const double* p) {
    if (p == pose_a) return 0;
    if (p == pose_b) return 6;
    if (p == sb) return 12;
    for (int i = 0; i < 4; ++i)
      if (p == lm[i]) return 21 + i;
    if (p == lm2) return 25;
    return -1;
  };
  std::vector<std::vector<ParameterBlockInfo>> layouts = {{A, V}, {A, B, V}};
  for (int i = 0; i < 4; ++i) {
    layouts.push_back({A, B, {lm[i], 1, false}});
    layouts.push_back({B, {lm[i], 1, false}});
  }
  layouts.push_back({V, {lm[0], 1, false}});
  layouts.push_back({A, L2});
  layouts.push_back({B, L2});
  for (std::size_t f = 0; f < factors.size(); ++f) {
    std::vector<double*> ptrs;
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(factors[f].residualSize(), n);
    std::vector<std::vector<double>> jac;
    std::vector<double*> jp;
    for (const auto& b : layouts[f]) {
      ptrs.push_back(b.data);
      jac.emplace_back(static_cast<std::size_t>(factors[f].residualSize() * b.size));
    }
    for (auto& j : jac) jp.push_back(j.data());
    std::vector<const double*> cp(ptrs.begin(), ptrs.end());
    Eigen::VectorXd r(factors[f].residualSize());
    ASSERT_TRUE(factors[f].evaluate(cp.data(), r.data(), jp.data()));
    for (std::size_t k = 0; k < layouts[f].size(); ++k) {
      const auto& b = layouts[f][k];
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Jk(jp[k], r.size(), b.size);
      J.middleCols(columnOf(b.data), b.tangentSize()) = Jk.leftCols(b.tangentSize());
    }
    H += J.transpose() * J;
    mc.addTerm(&factors[f], ptrs);
  }
  const Eigen::MatrixXd full = H.inverse();
  Eigen::MatrixXd cov;
  ASSERT_TRUE(mc.compute({pose_b, sb, pose_a}, &cov).ok());
  ASSERT_EQ(cov.rows(), 21);
  Eigen::MatrixXd expected(21, 21);
  const int order[21] = {6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 0, 1, 2, 3, 4, 5};
  for (int i = 0; i < 21; ++i)
    for (int j = 0; j < 21; ++j) expected(i, j) = full(order[i], order[j]);
  EXPECT_LT((cov - expected).norm(), 1e-9 * expected.norm());
}

TEST(MarginalCovariance, AFreeGaugeOrAMisuseIsAnErrorNotANumber) {
  double pose[7] = {0, 0, 0, 0, 0, 0, 1};
  double l1[1] = {0.5}, l2[1] = {0.2};
  const ParameterBlockInfo P{pose, 7, true};
  // Only 3 rows on a 6-dim pose: singular.
  LinearFactor weak({P}, Eigen::MatrixXd::Identity(3, 6));
  MarginalCovariance mc;
  mc.declareBlock(P);
  mc.addTerm(&weak, {pose});
  Eigen::MatrixXd cov;
  const Status s = mc.compute({pose}, &cov);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("not positive definite"), std::string::npos) << s.message();

  LinearFactor both({{l1, 1, false}, {l2, 1, false}}, Eigen::MatrixXd::Identity(2, 2));
  MarginalCovariance two;
  two.declareBlock(P);
  two.declareBlock({l1, 1, false}, true);
  two.declareBlock({l2, 1, false}, true);
  two.addTerm(&both, {l1, l2});
  EXPECT_NE(two.compute({pose}, &cov).message().find("couples two local blocks"), std::string::npos);
  EXPECT_NE(two.compute({l1}, &cov).message().find("local"), std::string::npos);
}

TEST(StateUncertainty, RotationIsReportedAboutWorldAxesAndTheFlagsFollowTheBounds) {
  Eigen::Matrix<double, 15, 15> cov = Eigen::Matrix<double, 15, 15>::Identity() * 1e-6;
  // Body-frame rotation variance only about body x; the body is yawed 90
  // deg, so body x is world y.
  cov(3, 3) = 0.04;
  const Eigen::Matrix3d R = so3::exp(Eigen::Vector3d(0, 0, M_PI / 2)).toRotationMatrix();
  UncertaintyOptions opt;
  Eigen::Matrix3d tcov = Eigen::Matrix3d::Identity() * 1e-4;  // 1 cm per axis
  StateUncertainty u = sw::uncertaintyFrom(cov, R, Eigen::Vector3d(2.0, 0, 0), &tcov, 0.0, opt);
  ASSERT_TRUE(u.valid);
  EXPECT_NEAR(u.covariance(4, 4), 0.04, 1e-12);  // world y
  EXPECT_NEAR(u.covariance(3, 3), 1e-6, 1e-12);
  EXPECT_NEAR(u.yaw_std_rad, 1e-3, 1e-9);
  EXPECT_NEAR(u.scale_std, 0.01 / 2.0, 1e-12);
  EXPECT_NEAR(u.position_std_m, std::sqrt(3e-6), 1e-12);
  EXPECT_EQ(u.observability, Observability::kGood);
  // Yaw uncertain: about body z = world z.
  cov(5, 5) = 0.1;
  u = sw::uncertaintyFrom(cov, R, Eigen::Vector3d(2.0, 0, 0), &tcov, 0.0, opt);
  EXPECT_EQ(u.observability, Observability::kWeakYaw);
  // Scale uncertain too: the scale wins.
  tcov *= 1e4;  // 1 m per axis on a 2 m translation
  u = sw::uncertaintyFrom(cov, R, Eigen::Vector3d(2.0, 0, 0), &tcov, 0.0, opt);
  EXPECT_EQ(u.observability, Observability::kWeakScale);
  // A translation below the bound is not judged.
  u = sw::uncertaintyFrom(cov, R, Eigen::Vector3d(0.5, 0, 0), &tcov, 0.0, opt);
  EXPECT_TRUE(std::isnan(u.scale_std));
  EXPECT_EQ(u.observability, Observability::kWeakYaw);
  EXPECT_STREQ(toString(Observability::kWeakScale), "weak_scale");
  // The drift term: (drift_per_meter x path)^2 on each position variance.
  opt.drift_per_meter = 0.002;
  u = sw::uncertaintyFrom(cov, R, Eigen::Vector3d(2.0, 0, 0), &tcov, 50.0, opt);
  EXPECT_NEAR(u.covariance(2, 2), 1e-6 + 0.01, 1e-12);
  EXPECT_NEAR(u.covariance(0, 1), 0.0, 1e-12);
  EXPECT_EQ(u.path_length_m, 50.0);
}

struct Consistency {
  int frames = 0, valid = 0;
  double mean_nees = 0.0;       ///< position, dimension 3
  double mean_rot_nees = 0.0;   ///< rotation, dimension 3
  double first_std = 0.0, last_std = 0.0;
  double last_path_m = 0.0;  ///< StateUncertainty::path_length_m at the end
  double max_uncertainty_ms = 0.0, mean_uncertainty_ms = 0.0;
};

/// Runs the estimator from the true initial state and scores its position
/// and rotation errors against its own covariance.
Consistency score(const estimation_test::Sequence& seq, const SlidingWindowEstimatorOptions& opt,
                  const ImuNoiseOptions& noise) {
  SlidingWindowEstimator est(opt, noise, seq.T_body_cam);
  EXPECT_TRUE(est.setInitialState(seq.frames.front().truth).ok());
  Consistency c;
  std::size_t k = 0;
  double ms = 0.0;
  for (const auto& f : seq.frames) {
    while (k < seq.imu.size() && seq.imu[k].stamp <= f.stamp) EXPECT_TRUE(est.addImu(seq.imu[k++]).ok());
    const EstimatorOutput out = est.addFrame(f.stamp, f.features);
    ++c.frames;
    if (out.status != EstimatorStatus::kTracking || !out.uncertainty.valid) continue;
    ++c.valid;
    const Eigen::Vector3d e = out.state.T_world_body.translation() - f.truth.T_world_body.translation();
    c.mean_nees += e.dot(out.uncertainty.positionCovariance().ldlt().solve(e));
    const Eigen::Vector3d er =
        so3::log(out.state.T_world_body.rotation() * f.truth.T_world_body.rotation().conjugate());
    c.mean_rot_nees += er.dot(out.uncertainty.covariance.block<3, 3>(3, 3).ldlt().solve(er));
    if (c.valid == 1) c.first_std = out.uncertainty.position_std_m;
    c.last_std = out.uncertainty.position_std_m;
    c.last_path_m = out.uncertainty.path_length_m;
    const double t = 1e3 * est.lastSolverReport().uncertainty_time_s;
    c.max_uncertainty_ms = std::max(c.max_uncertainty_ms, t);
    ms += t;
  }
  if (c.valid > 0) {
    c.mean_nees /= c.valid;
    c.mean_rot_nees /= c.valid;
    c.mean_uncertainty_ms = ms / c.valid;
  }
  return c;
}

TEST(SlidingWindowEstimator, CovarianceGrowsWithTheDriveAndBoundsItsOwnErrors) {
  // The true noise on both sensors and the anchor bearing estimated, so the
  // declared noise is the model's (test_sliding_window_estimator.cpp: with
  // the anchor taken as exact the pixel sigma must be inflated).
  std::vector<double> nees, rot_nees;
  for (unsigned seed : {7u, 8u, 9u}) {
    estimation_test::SceneOptions so;
    so.duration_s = 12.0;
    so.max_features = 100;
    so.pixel_noise_px = 0.5;
    so.imu_noise = true;
    so.seed = seed;
    const estimation_test::Sequence seq = estimation_test::makeSequence(so);
    SlidingWindowEstimatorOptions opt;
    opt.estimate_anchor_bearing = true;
    opt.visual_sigma_px = 0.5;
    opt.uncertainty.drift_per_meter = 0.0;  // the window's own covariance
    opt.solver.max_solver_time_s = 10.0;
    const Consistency c = score(seq, opt, estimation_test::noiseFor(seq, true));
    std::printf("seed %u: %d/%d frames with a covariance, position NEES %.2f, rotation NEES %.2f (dimension 3), "
                "position std %.4f -> %.4f m, covariance %.2f ms mean, %.2f max\n",
                seed, c.valid, c.frames, c.mean_nees, c.mean_rot_nees, c.first_std, c.last_std,
                c.mean_uncertainty_ms, c.max_uncertainty_ms);
    EXPECT_EQ(c.valid, c.frames);
    EXPECT_GT(c.last_std, 3.0 * c.first_std);  // position drifts: its covariance grows
    EXPECT_NEAR(c.last_path_m, seq.path_length_m, 0.02 * seq.path_length_m);
    nees.push_back(c.mean_nees);
    rot_nees.push_back(c.mean_rot_nees);
  }
  const double mean = (nees[0] + nees[1] + nees[2]) / 3.0;
  const double rot = (rot_nees[0] + rot_nees[1] + rot_nees[2]) / 3.0;
  EXPECT_GT(mean, 0.3 * 3.0);
  EXPECT_LT(mean, 3.0 * 3.0);
  EXPECT_LT(rot, 3.0 * 3.0);
}

TEST(SlidingWindowEstimator, UncertaintyCanBeSwitchedOff) {
  estimation_test::SceneOptions so;
  so.duration_s = 2.0;
  so.max_features = 60;
  const estimation_test::Sequence seq = estimation_test::makeSequence(so);
  SlidingWindowEstimatorOptions opt;
  opt.uncertainty.enabled = false;
  const Consistency c = score(seq, opt, estimation_test::noiseFor(seq, false));
  EXPECT_EQ(c.valid, 0);
  opt.uncertainty.enabled = true;
  EXPECT_EQ(score(seq, opt, estimation_test::noiseFor(seq, false)).valid, c.frames);
  opt.uncertainty.weak_scale_std = 0.0;
  EXPECT_NE(opt.validate().message().find("stagvio.estimator.sliding_window.uncertainty.weak_scale_std"),
            std::string::npos)
      << opt.validate().message();
}

}  // namespace
}  // namespace stagvio::estimation
