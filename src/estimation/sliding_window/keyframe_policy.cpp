#include "estimation/sliding_window/keyframe_policy.hpp"

#include <vector>

#include "estimation/sliding_window/problem.hpp"

namespace stagvio::estimation::sw {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

bool secondNewestIsKeyframe(const Window& w, const SlidingWindowEstimatorOptions& opt, int tracked) {
  const auto& window = w.frames;
  if (window.size() < 3 || tracked < opt.min_tracked_features) return true;
  const Frame& a = *window[window.size() - 3];
  const Frame& b = *window[window.size() - 2];
  if (toSeconds(b.stamp - a.stamp) < opt.min_keyframe_interval_s) return false;
  const Matrix3d R_cb_ca = (w.worldTCam(b).rotation().conjugate() * w.worldTCam(a).rotation()).toRotationMatrix();
  double sum = 0.0;
  int n = 0;
  for (const auto& [id, l] : w.landmarks) {
    const auto [oa, ob] = observationsIn(l, a.id, b.id);
    if (oa == nullptr || ob == nullptr) continue;
    const Vector2d ma = w.point(*oa);
    const Vector3d r = R_cb_ca * Vector3d(ma.x(), ma.y(), 1.0);
    if (r.z() <= 1e-6) continue;
    sum += (r.head<2>() / r.z() - w.point(*ob)).norm();
    ++n;
  }
  if (n == 0) return true;
  return sum / n * opt.focal_length_px >= opt.keyframe_parallax_px;
}

void declareAll(Marginalizer& m, Window& w, const Calibration& calib) {
  for (auto& f : w.frames) {
    m.declareBlock({f->pose, 7, true});
    m.declareBlock({f->speed_bias, 9, false});
  }
  m.declareBlock({w.extrinsic, 7, true});
  if (!calib.extrinsic_active) m.setConstant(w.extrinsic);
  m.declareBlock({w.td, 1, false});
  if (!calib.td_active) m.setConstant(w.td);
  for (auto& [id, l] : w.landmarks) m.declareBlock({l.state, w.landmarkBlockSize(), false});
}

void marginalizeOldest(Window& w, const Calibration& calib, const SlidingWindowEstimatorOptions& opt,
                       std::unique_ptr<PriorFactor>* prior, BackendSolverReport* report, std::string* message) {
  auto& window = w.frames;
  Frame& f0 = *window[0];
  Frame& f1 = *window[1];
  Marginalizer m(opt.marginalization_eigen_threshold);
  declareAll(m, w, calib);
  if (*prior && ((*prior)->involves(f0.pose) || (*prior)->involves(f0.speed_bias))) {
    m.addTerm(prior->get(), (*prior)->blockPointers());
  }
  const std::vector<double*> imu_blocks{f0.pose, f0.speed_bias, f1.pose, f1.speed_bias};
  m.addTerm(f1.imu_factor.get(), imu_blocks);
  if (f0.wheel_factor) {
    const std::vector<double*> wheel_blocks{f0.speed_bias};
    m.addTerm(f0.wheel_factor.get(), wheel_blocks);
  }
  std::vector<std::unique_ptr<Factor>> factors;
  const AnchorBearingFactor anchor_factor(sqrtInfo(opt));
  std::vector<FeatureId> marginalized;
  for (auto& [id, l] : w.landmarks) {
    if (!w.usable(l) || l.obs[0].frame_id != f0.id) continue;
    marginalized.push_back(id);
    if (w.anchor_bearing) m.addTerm(&anchor_factor, {l.state}, robustLoss(opt));
    for (VisualTerm& t : visualTerms(w, opt, l)) {
      factors.push_back(std::move(t.factor));
      m.addTerm(factors.back().get(), t.blocks, robustLoss(opt));
    }
    m.marginalize(l.state);
  }
  m.marginalize(f0.pose);
  m.marginalize(f0.speed_bias);
  Status st;
  std::unique_ptr<PriorFactor> next = m.build(&st);
  if (!next) *message = "marginalization failed (" + st.message() + "); prior dropped";
  w.removeObservationsOf(f0.id);
  if (!opt.reanchor_marginalized_landmarks) {
    for (FeatureId id : marginalized) w.landmarks.erase(id);
  }
  *prior = std::move(next);
  window.pop_front();
  window.front()->preintegration.reset();
  window.front()->imu_factor.reset();
  report->marginalized = "oldest";
}

void dropSecondNewest(Window& w, const Calibration& calib, const SlidingWindowEstimatorOptions& opt,
                      std::unique_ptr<PriorFactor>* prior, BackendSolverReport* report) {
  auto& window = w.frames;
  const std::size_t n = window.size();
  Frame& drop = *window[n - 2];
  Frame& newest = *window[n - 1];
  if (*prior && ((*prior)->involves(drop.pose) || (*prior)->involves(drop.speed_bias))) {
    Marginalizer m(opt.marginalization_eigen_threshold);
    declareAll(m, w, calib);
    m.addTerm(prior->get(), (*prior)->blockPointers());
    m.marginalize(drop.pose);
    m.marginalize(drop.speed_bias);
    Status st;
    *prior = m.build(&st);
  }
  // Keep the IMU information: newest's pre-integration now starts at the
  // frame before the dropped one.
  (void)drop.preintegration->append(*newest.preintegration);
  newest.preintegration = std::move(drop.preintegration);
  newest.imu_factor = std::make_unique<ImuFactor>(newest.preintegration.get());
  w.removeObservationsOf(drop.id);
  window.erase(window.end() - 2);
  report->marginalized = "second_newest";
}

}  // namespace stagvio::estimation::sw
