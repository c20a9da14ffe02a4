#include "estimation/sliding_window/calibration.hpp"

#include <cmath>

#include "stagvio/core/so3.hpp"

namespace stagvio::estimation::sw {

using Eigen::Quaterniond;
using Eigen::Vector3d;

double rotationExcitation(const Window& w) {
  if (w.frames.size() < 2) return 0.0;
  double sum = 0.0;
  const Quaterniond q0 = poseFromArray(w.frames.front()->pose).rotation();
  for (std::size_t k = 1; k < w.frames.size(); ++k) {
    sum += so3::log(q0.conjugate() * poseFromArray(w.frames[k]->pose).rotation()).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(w.frames.size() - 1));
}

void Calibration::makePriors(Window& w, const SlidingWindowEstimatorOptions& opt) {
  double* extrinsic = w.extrinsic;
  double* td = w.td;
  Eigen::VectorXd wt(6);
  wt << Vector3d::Constant(1.0 / opt.extrinsic_translation_sigma_m),
      Vector3d::Constant(1.0 / opt.extrinsic_rotation_sigma_rad);
  extrinsic_prior = std::make_unique<PriorFactor>(std::vector<ParameterBlockInfo>{{extrinsic, 7, true}},
                                                  std::vector<double>(extrinsic, extrinsic + 7),
                                                  Eigen::MatrixXd(wt.asDiagonal()), Eigen::VectorXd::Zero(6));
  td_prior = std::make_unique<PriorFactor>(std::vector<ParameterBlockInfo>{{td, 1, false}},
                                           std::vector<double>{opt.td_s},
                                           Eigen::MatrixXd::Constant(1, 1, 1.0 / opt.td_sigma_s),
                                           Eigen::VectorXd::Zero(1));
}

void Calibration::updateGates(const Window& w, const SlidingWindowEstimatorOptions& opt,
                              BackendSolverReport* report) {
  const bool enough_frames = static_cast<int>(w.frames.size()) >= opt.calibration_min_frames;
  report->rotation_excitation_rad = rotationExcitation(w);
  if (opt.estimate_extrinsic && !extrinsic_active && enough_frames &&
      report->rotation_excitation_rad >= opt.extrinsic_min_excitation_rad) {
    extrinsic_active = true;
  }
  if (opt.estimate_td && !td_active && enough_frames) td_active = true;
}

void Calibration::fillReport(const Window& w, BackendSolverReport* report) const {
  report->extrinsic_estimated = extrinsic_active;
  report->td_estimated = td_active;
  report->T_body_cam = poseFromArray(w.extrinsic);
  report->td_s = w.td[0];
}

}  // namespace stagvio::estimation::sw
