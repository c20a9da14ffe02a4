#pragma once
/// \file eval/evaluation.hpp
/// One call that evaluates an estimate against the ground truth: associate,
/// (optionally) move the ground truth to the estimate's body frame, align,
/// then ATE, RPE and Correct Rate. Definitions: association.hpp,
/// alignment.hpp, metrics.hpp; docs/evaluation.md.

#include <string>
#include <vector>

#include "stagvio/eval/alignment.hpp"
#include "stagvio/eval/association.hpp"
#include "stagvio/eval/metrics.hpp"
#include "stagvio/eval/trajectory.hpp"
#include "stagvio/export.hpp"
#include "stagvio/core/status.hpp"

namespace stagvio::eval {

struct EvalOptions {
  AssociationOptions association;
  AlignmentOptions alignment;
  RpeOptions rpe;
  CorrectRateOptions correct_rate;
  /// Right-multiplied onto every ground-truth pose before anything else:
  /// T_world_estbody = T_world_gtbody * T_gtbody_estbody, for a ground truth
  /// of another body frame (OpenLORIS: base_link vs the camera). Default
  /// identity.
  Pose3 T_gtbody_estbody;
  /// Threshold of ErrorStats::share_above for ATE, m. Default 1 (the paper).
  double share_threshold_m = 1.0;

  /// Validates the nested options and share_threshold_m >= 0; the message
  /// names the field, e.g. "AssociationOptions.max_diff_s: must be > 0 (got -1)".
  STAGVIO_EXPORT Status validate() const;
};

/// Everything measured for one estimate.
struct EvalResult {
  std::string name;              ///< method name (CLI: the file stem)
  std::size_t gt_poses = 0;
  std::size_t est_poses = 0;
  bool matched_by_index = false;
  Similarity3 alignment;         ///< est -> gt world
  /// Paired data, in association order.
  std::vector<Timestamp> stamps;       ///< the estimate's stamps (offset applied)
  std::vector<Pose3> gt;               ///< ground truth (in the estimate's body frame)
  std::vector<Pose3> est_aligned;      ///< aligned estimate
  AbsoluteErrors ate_errors;           ///< per pair
  ErrorStats ate;                      ///< translation ATE stats, m
  ErrorStats aoe;                      ///< orientation error stats, deg
  RelativeErrors rpe_errors;
  ErrorStats rpe_translation;          ///< m
  ErrorStats rpe_rotation;             ///< deg
  CorrectRate correct_rate;
  double gt_path_length_m = 0.0;       ///< along the paired ground truth
  Trajectory est_full_aligned;         ///< every estimated pose, aligned (for plots)
  /// Why the figures may mislead: an alignment that is degenerate (the
  /// estimate barely moves, or moves along a line: the rotation about it is
  /// free) or a Sim3 scale outside [0.5, 2] that the alignment hides.
  std::vector<std::string> warnings;
};

/// Evaluates `est` against `gt`. Throws InvalidArgumentError on invalid
/// options, or when fewer than one pair (three for se3/sim3/posyaw) match.
STAGVIO_EXPORT EvalResult evaluate(const Trajectory& gt, const Trajectory& est, const EvalOptions& options,
                                   const std::string& name = "estimate");

}  // namespace stagvio::eval
