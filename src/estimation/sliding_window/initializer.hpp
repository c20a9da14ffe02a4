#pragma once
/// \file estimation/sliding_window/initializer.hpp
/// The sliding window's initialization (internal to SlidingWindowEstimator,
/// docs/initialization.md): the external initial state, the still start
/// (IMU alignment + visual evidence of rest) and its still hold, the
/// pre-initialization frame buffer and the visual-inertial attempt over it.

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "estimation/marginalization.hpp"
#include "estimation/sliding_window/calibration.hpp"
#include "estimation/sliding_window/imu_propagator.hpp"
#include "estimation/sliding_window/window.hpp"
#include "estimation/visual_inertial_initializer.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"


namespace stagvio::estimation::sw {

/// The q-quantile of `v` (non-empty; reordered).
double quantile(std::vector<double>* v, double q);

struct StaticEvidence {
  int common = 0;            ///< features observed in both frames
  int newest = 0;            ///< features observed in the newest frame
  double parallax_px = 0.0;  ///< stationary_parallax_quantile of their displacements, px
};

/// Positive evidence of rest between two buffered frames (a: older).
StaticEvidence staticEvidence(const Window& w, const Frame& a, const Frame& b,
                                             const SlidingWindowEstimatorOptions& opt);

/// Mean (uncompensated) parallax between two frames' common features, px
/// at focal_length_px; 0 without common features.
double bufferParallaxPx(const Window& w, const Frame& a, const Frame& b, double focal_length_px);

/// The still start and the still hold after it.
struct StillStart {
  /// Still hold after a still start (InitializationOptions::hold_while_still).
  bool holding_still = false;
  Eigen::Vector3d still_accel = Eigen::Vector3d::Zero(), still_gyro = Eigen::Vector3d::Zero();
  std::map<FeatureId, Eigen::Vector2d> still_reference;

  /// Still start over the last alignment_samples IMU samples (a stereo
  /// rig: stereo_alignment_samples first, with the metric translation
  /// bound) and the buffered frames; false with `*message` set.
  bool tryStationary(const std::deque<ImuSample>& imu_buffer, const Window& w,
                     const SlidingWindowEstimatorOptions& opt, Timestamp stamp, NavState* state,
                     std::string* message);

  /// Still hold: true when the IMU since `t0` and the features still show
  /// no motion relative to the still start.
  bool stillSince(const std::deque<ImuSample>& imu_buffer, const SlidingWindowEstimatorOptions& opt, Timestamp t0,
                  Timestamp t1, const Features& features) const;
};

/// The initial state at `stamp` from `pending` (setInitialState), propagated
/// with the IMU when needed, or false with `*message` set.
bool initialStateAt(const std::optional<NavState>& pending, const ImuPropagator& imu, Timestamp stamp,
                                   NavState* state, std::string* message);

/// Visual-inertial initialization over the buffered window; on success the
/// window's states and landmark depths are set and `init_report`'s
/// alignment figures filled. False with `*message` set.
bool tryVisualInertial(Window& w, const SlidingWindowEstimatorOptions& opt, double g_norm,
                                      InitializationReport* init_report, std::string* message);

/// Adds a frame to the pre-initialization buffer (state: identity until
/// initialized; pre-integration at zero accel bias and the last gyro bias).
/// Skipped without IMU; an IMU gap restarts the buffer at this frame.
void bufferFrame(Window& w, const ImuPropagator& imu, Timestamp stamp, const Features& features,
                                double* gap_run_s, BackendRecoveryStats* rstats);

/// Thin out the buffer: drop the inner frame whose neighbours are closest
/// in time (its IMU merged into the next frame's).
void thinBuffer(Window& w);

/// Keeps the buffer at window_size + 1 frames: drops the second-newest
/// (IMU merged) when it is not a keyframe, else the oldest.
void slideBuffer(Window& w, const Calibration& calib, const SlidingWindowEstimatorOptions& opt,
                                std::unique_ptr<PriorFactor>* prior, BackendSolverReport* report);

}  // namespace stagvio::estimation::sw
