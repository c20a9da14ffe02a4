#pragma once
/// \file estimation/sliding_window/uncertainty.hpp
/// The newest state's covariance (internal to SlidingWindowEstimator;
/// UncertaintyOptions): the window's terms linearized at the solution, the
/// landmarks eliminated, the newest frame's state and the oldest frame's
/// position solved for; the figures of StateUncertainty derived from it.

#include "estimation/marginalization.hpp"
#include "estimation/sliding_window/calibration.hpp"
#include "estimation/sliding_window/window.hpp"
#include "stagvio/estimation/estimator.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"

namespace stagvio::estimation::sw {

/// Fills `out` for the newest frame of `w`, `path_m` along the segment.
/// `prior`: the window's prior, null when the oldest pose is held constant
/// (the gauge). Leaves `out` invalid (and returns the reason) when the
/// covariance cannot be computed.
Status newestUncertainty(Window& w, const Calibration& calib, const PriorFactor* prior,
                         const SlidingWindowEstimatorOptions& opt, double path_m, StateUncertainty* out);

/// The figures of StateUncertainty from the covariance of the newest state
/// in the estimator's tangent ([dp, dtheta_body, dv, db_a, db_g], right
/// perturbation), its rotation R_world_body, the translation from the
/// oldest kept position with the covariance of that translation (null
/// with a single frame), and the path length the drift term grows with.
StateUncertainty uncertaintyFrom(const Eigen::Matrix<double, 15, 15>& cov_body, const Eigen::Matrix3d& R_world_body,
                                 const Eigen::Vector3d& translation, const Eigen::Matrix3d* translation_covariance,
                                 double path_m, const UncertaintyOptions& opt);

}  // namespace stagvio::estimation::sw
