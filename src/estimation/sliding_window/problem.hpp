#pragma once
/// \file estimation/sliding_window/problem.hpp
/// The window's Ceres problem (internal to SlidingWindowEstimator): prior +
/// IMU factors + robust reprojection factors over the frames, landmarks and
/// calibration blocks, and the solve with the configured solver.

#include <memory>
#include <vector>

#include "estimation/ceres_adapters.hpp"
#include "estimation/marginalization.hpp"
#include "estimation/reprojection_factor.hpp"
#include "estimation/sliding_window/calibration.hpp"
#include "estimation/sliding_window/window.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"


namespace stagvio::estimation::sw {

/// Square-root information of a reprojection residual (normalized plane).
inline double sqrtInfo(const SlidingWindowEstimatorOptions& opt) { return opt.focal_length_px / opt.visual_sigma_px; }

inline RobustLoss robustLoss(const SlidingWindowEstimatorOptions& opt) {
  RobustLoss l;
  l.type = opt.loss;
  l.scale = opt.loss_scale;
  return l;
}

/// A visual factor of a landmark and the blocks it acts on.
struct VisualTerm {
  std::unique_ptr<Factor> factor;
  std::vector<double*> blocks;
};

/// Every visual term of the usable landmark `l`: the reprojection of each
/// observation after the anchor (l.obs[0]) in cam0 and, on a stereo rig,
/// of every cam1 observation (the anchor frame's own by StereoAnchorFactor,
/// the others' by the rig-camera ReprojectionFactor). The anchor-bearing
/// factor (estimate_anchor_bearing) is not among them.
std::vector<VisualTerm> visualTerms(Window& w, const SlidingWindowEstimatorOptions& opt, Landmark& l);

/// Builds and solves the window's problem; fills `report` (solve figures,
/// calibration) and counts a time-limited solve in `rstats`. `prior`: the
/// marginalization / initial prior, null to fix the oldest pose (gauge).
void solve(Window& w, const Calibration& calib, PriorFactor* prior,
                          const SlidingWindowEstimatorOptions& opt, PoseManifold* pose_manifold,
                          BackendSolverReport* report, BackendRecoveryStats* rstats);


/// Re-propagates the pre-integrations whose linearization biases are further
/// than the repropagate_* thresholds from the estimate; returns how many.
int repropagateIfNeeded(Window& w, const SlidingWindowEstimatorOptions& opt);


/// A prior on frame f's pose and speed/biases at their current values with
/// the initial_*_sigma standard deviations, all but the position's scaled by
/// `sigma_scale` (a warm restart's restart_sigma_scale, else 1). `gauge_only`
/// (after a visual-inertial initialization): roll/pitch and velocity only
/// weakly weighed, position and yaw fixed as usual.
std::unique_ptr<PriorFactor> framePrior(Frame& f, const SlidingWindowEstimatorOptions& opt,
                                                       double sigma_scale, bool gauge_only);

/// The prior of a still start and of every held still frame: framePrior's
/// position, yaw, velocity and bias rows, the tilt with its own sigma
/// (InitializationOptions::still_prior_tilt_sigma_rad), and three rows tying
/// tilt and accelerometer bias together as the still accelerometer mean does
/// (still_specific_force_sigma). `g_norm`: gravity, m/s^2.
std::unique_ptr<PriorFactor> stillPrior(Frame& f, const SlidingWindowEstimatorOptions& opt,
                                                       double g_norm);

}  // namespace stagvio::estimation::sw
