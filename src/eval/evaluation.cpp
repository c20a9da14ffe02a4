// evaluate(): association, alignment and every metric for one estimate.
#include "stagvio/eval/evaluation.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "internal/validation.hpp"

namespace stagvio::eval {

Status EvalOptions::validate() const {
  if (Status s = association.validate(); !s.ok()) return s;
  if (Status s = alignment.validate(); !s.ok()) return s;
  if (Status s = rpe.validate(); !s.ok()) return s;
  if (Status s = correct_rate.validate(); !s.ok()) return s;
  STAGVIO_REQUIRE_FIELD(T_gtbody_estbody.allFinite(), "EvalOptions", "T_gtbody_estbody", "finite", "non-finite");
  // Pose3 normalizes its quaternion, but a zero one stays zero (and made AOE NaN).
  STAGVIO_REQUIRE_FIELD(std::fabs(T_gtbody_estbody.rotation().norm() - 1.0) < 1e-6, "EvalOptions", "T_gtbody_estbody",
                        "a unit rotation quaternion", T_gtbody_estbody.rotation().norm());
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(share_threshold_m), "EvalOptions", "share_threshold_m", ">= 0 m",
                        share_threshold_m);
  return Status::Ok();
}

namespace {

// Root-mean-square distance from the centroid, and the principal spreads.
Eigen::Vector3d principalSpreads(const Eigen::Matrix3Xd& p) {
  const Eigen::Matrix3Xd c = p.colwise() - p.rowwise().mean();
  const Eigen::Matrix3d cov = c * c.transpose() / static_cast<double>(p.cols());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  return es.eigenvalues().reverse().cwiseMax(0.0).cwiseSqrt();  // largest first
}

std::vector<std::string> alignmentWarnings(const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt,
                                           AlignmentMethod method, const Similarity3& S) {
  std::vector<std::string> w;
  if (method == AlignmentMethod::kNone) return w;
  const Eigen::Vector3d se = principalSpreads(est), sg = principalSpreads(gt);
  const auto fmt = [](double v) {
    std::ostringstream os;
    os << std::setprecision(3) << v;
    return os.str();
  };
  constexpr double kDegenerate = 1e-3;
  if (se.norm() < kDegenerate * sg.norm() || se.norm() < 1e-9) {
    w.push_back("the estimate barely moves (spread " + fmt(se.norm()) + " m against the ground truth's " +
                fmt(sg.norm()) + " m): the alignment is degenerate and the ATE says little");
    return w;
  }
  if (method != AlignmentMethod::kPosYaw && se(1) < kDegenerate * se(0)) {
    w.push_back("the estimate moves along a line (spreads " + fmt(se(0)) + ", " + fmt(se(1)) +
                " m): the rotation about it is not determined, so the aligned orientation errors are arbitrary");
  }
  if (method == AlignmentMethod::kSim3 && (S.scale < 0.5 || S.scale > 2.0)) {
    w.push_back("the Sim3 scale is " + fmt(S.scale) + ": the estimate's scale is off by that factor, which this "
                "alignment hides (compare --align se3)");
  }
  return w;
}

}  // namespace

EvalResult evaluate(const Trajectory& gt, const Trajectory& est, const EvalOptions& options, const std::string& name) {
  throwIfError(options.validate());
  EvalResult r;
  r.name = name;
  r.gt_poses = gt.size();
  r.est_poses = est.size();
  const Association a = associate(gt, est, options.association);
  r.matched_by_index = a.by_index;
  const std::size_t min_pairs = options.alignment.method == AlignmentMethod::kNone ? 1 : 3;
  if (a.size() < min_pairs) {
    throw InvalidArgumentError("evaluate(" + name + "): only " + std::to_string(a.size()) +
                               " poses matched the ground truth (need " + std::to_string(min_pairs) +
                               "); check --max-diff, --offset and the timestamp units");
  }
  const Duration offset = a.by_index ? 0 : fromSeconds(options.association.offset_s);
  Eigen::Matrix3Xd pe(3, static_cast<Eigen::Index>(a.size()));
  Eigen::Matrix3Xd pg(3, static_cast<Eigen::Index>(a.size()));
  std::vector<Pose3> est_paired;
  for (std::size_t k = 0; k < a.size(); ++k) {
    r.gt.push_back(gt.T_world_body[a.gt_index[k]] * options.T_gtbody_estbody);
    est_paired.push_back(est.T_world_body[a.est_index[k]]);
    r.stamps.push_back(est.stamps[a.est_index[k]] + offset);
    pe.col(static_cast<Eigen::Index>(k)) = est_paired.back().translation();
    pg.col(static_cast<Eigen::Index>(k)) = r.gt.back().translation();
  }
  r.alignment = computeAlignment(pe, pg, options.alignment);
  r.warnings = alignmentWarnings(pe, pg, options.alignment.method, r.alignment);
  for (const Pose3& p : est_paired) r.est_aligned.push_back(r.alignment.apply(p));
  r.est_full_aligned.has_stamps = est.has_stamps;
  for (std::size_t i = 0; i < est.size(); ++i) r.est_full_aligned.add(est.stamps[i] + offset, r.alignment.apply(est.T_world_body[i]));

  r.ate_errors = absoluteErrors(r.gt, r.est_aligned);
  r.ate = computeStats(r.ate_errors.translation_m, options.share_threshold_m);
  r.aoe = computeStats(r.ate_errors.rotation_deg, 1.0);
  r.rpe_errors = relativeErrors(r.gt, r.est_aligned, options.rpe);
  r.rpe_translation = computeStats(r.rpe_errors.translation_m, options.share_threshold_m);
  r.rpe_rotation = computeStats(r.rpe_errors.rotation_deg, 1.0);
  for (std::size_t k = 1; k < r.gt.size(); ++k) r.gt_path_length_m += Pose3::translationDistance(r.gt[k - 1], r.gt[k]);
  if (!a.by_index) {
    r.correct_rate = correctRate(r.stamps, r.ate_errors.translation_m, r.ate_errors.rotation_deg, gt.stamps.front(),
                                 gt.stamps.back(), options.correct_rate);
  } else {
    // Without stamps every pose is one "frame": CR is the share of correct frames.
    CorrectRate cr;
    for (std::size_t k = 0; k < r.stamps.size(); ++k) {
      if (r.ate_errors.translation_m[k] <= options.correct_rate.ate_threshold_m &&
          r.ate_errors.rotation_deg[k] <= options.correct_rate.aoe_threshold_deg) {
        ++cr.correct_poses;
      }
    }
    cr.correct_time_s = static_cast<double>(cr.correct_poses);
    cr.total_time_s = static_cast<double>(gt.size());
    cr.tracking_time_s = static_cast<double>(r.stamps.size());
    cr.cr = cr.correct_time_s / cr.total_time_s;
    cr.cr_tracking = cr.correct_time_s / cr.tracking_time_s;
    r.correct_rate = cr;
  }
  return r;
}

}  // namespace stagvio::eval
