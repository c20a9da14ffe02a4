#include "estimation/sliding_window/uncertainty.hpp"

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "estimation/marginal_covariance.hpp"
#include "estimation/reprojection_factor.hpp"
#include "estimation/sliding_window/problem.hpp"

namespace stagvio::estimation::sw {

StateUncertainty uncertaintyFrom(const Eigen::Matrix<double, 15, 15>& cov_body, const Eigen::Matrix3d& R_world_body,
                                 const Eigen::Vector3d& translation, const Eigen::Matrix3d* translation_covariance,
                                 double path_m, const UncertaintyOptions& opt) {
  StateUncertainty u;
  // R Exp(dtheta_body) = Exp(R dtheta_body) R: the world-frame rotation error.
  Eigen::Matrix<double, 15, 15> T = Eigen::Matrix<double, 15, 15>::Identity();
  T.block<3, 3>(3, 3) = R_world_body;
  u.covariance = T * cov_body * T.transpose();
  u.covariance = 0.5 * (u.covariance + u.covariance.transpose());
  const double drift = opt.drift_per_meter * path_m;
  u.covariance.topLeftCorner<3, 3>().diagonal().array() += drift * drift;
  u.path_length_m = path_m;
  u.valid = true;
  u.position_std_m = std::sqrt(std::max(u.covariance.topLeftCorner<3, 3>().trace(), 0.0));
  u.yaw_std_rad = std::sqrt(std::max(u.covariance(5, 5), 0.0));
  u.scale_baseline = translation;
  u.scale_baseline_m = translation.norm();
  u.scale_std = std::numeric_limits<double>::quiet_NaN();
  if (translation_covariance != nullptr && u.scale_baseline_m >= opt.min_scale_baseline_m) {
    const Eigen::Vector3d d = translation / u.scale_baseline_m;
    u.scale_std = std::sqrt(std::max(d.dot(*translation_covariance * d), 0.0)) / u.scale_baseline_m;
  }
  if (std::isfinite(u.scale_std) && u.scale_std > opt.weak_scale_std) {
    u.observability = Observability::kWeakScale;
  } else if (u.yaw_std_rad > opt.weak_yaw_std_rad) {
    u.observability = Observability::kWeakYaw;
  } else {
    u.observability = Observability::kGood;
  }
  return u;
}

Status newestUncertainty(Window& w, const Calibration& calib, const PriorFactor* prior,
                         const SlidingWindowEstimatorOptions& opt, double path_m, StateUncertainty* out) {
  *out = StateUncertainty();
  if (w.frames.empty()) return Status::FailedPrecondition("no frame");
  MarginalCovariance mc;
  for (auto& f : w.frames) {
    mc.declareBlock({f->pose, 7, true});
    mc.declareBlock({f->speed_bias, 9, false});
  }
  mc.declareBlock({w.extrinsic, 7, true});
  if (calib.extrinsic_active) {
    mc.addTerm(calib.extrinsic_prior.get(), {w.extrinsic});
  } else {
    mc.setConstant(w.extrinsic);
  }
  mc.declareBlock({w.td, 1, false});
  if (opt.estimate_td && calib.td_active) {
    mc.addTerm(calib.td_prior.get(), {w.td});
  } else {
    mc.setConstant(w.td);
  }
  if (prior) {
    mc.addTerm(prior, prior->blockPointers());
  } else {
    mc.setConstant(w.frames.front()->pose);
  }
  for (std::size_t k = 1; k < w.frames.size(); ++k) {
    Frame& a = *w.frames[k - 1];
    Frame& b = *w.frames[k];
    if (b.imu_factor) mc.addTerm(b.imu_factor.get(), {a.pose, a.speed_bias, b.pose, b.speed_bias});
  }
  for (auto& f : w.frames)
    if (f->wheel_factor) mc.addTerm(f->wheel_factor.get(), {f->speed_bias});
  const RobustLoss loss = robustLoss(opt);
  const AnchorBearingFactor anchor_factor(sqrtInfo(opt));
  std::vector<std::unique_ptr<Factor>> factors;
  for (auto& [id, l] : w.landmarks) {
    if (!w.usable(l)) continue;
    mc.declareBlock({l.state, w.landmarkBlockSize(), false}, /*local=*/true);
    if (w.anchor_bearing) mc.addTerm(&anchor_factor, {l.state}, loss);
    for (VisualTerm& t : visualTerms(w, opt, l)) {
      factors.push_back(std::move(t.factor));
      mc.addTerm(factors.back().get(), t.blocks, loss);
    }
  }
  Frame& newest = *w.frames.back();
  Frame& oldest = *w.frames.front();
  const bool two = w.frames.size() >= 2 && (prior != nullptr);
  std::vector<const double*> of{newest.pose, newest.speed_bias};
  if (two) of.push_back(oldest.pose);
  Eigen::MatrixXd cov;
  if (Status s = mc.compute(of, &cov); !s.ok()) return s;
  const Eigen::Matrix<double, 15, 15> cov_newest = cov.topLeftCorner<15, 15>();
  const Eigen::Vector3d p_new = Eigen::Map<const Eigen::Vector3d>(newest.pose);
  const Eigen::Vector3d p_old = Eigen::Map<const Eigen::Vector3d>(oldest.pose);
  Eigen::Matrix3d cov_t;
  if (two) {
    cov_t = cov.block<3, 3>(0, 0) + cov.block<3, 3>(15, 15) - cov.block<3, 3>(0, 15) - cov.block<3, 3>(15, 0);
  } else if (w.frames.size() >= 2) {
    cov_t = cov.block<3, 3>(0, 0);  // the oldest pose is the constant gauge
  }
  const bool has_t = w.frames.size() >= 2;
  *out = uncertaintyFrom(cov_newest, poseFromArray(newest.pose).rotation().toRotationMatrix(), p_new - p_old,
                         has_t ? &cov_t : nullptr, path_m, opt.uncertainty);
  out->scale_baseline_start = oldest.stamp;
  return Status::Ok();
}

}  // namespace stagvio::estimation::sw
