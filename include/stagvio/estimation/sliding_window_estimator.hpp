#pragma once
/// \file estimation/sliding_window_estimator.hpp
/// `SlidingWindowEstimator`: the optimization-based visual-inertial
/// back-end (paper, "Back-End Visual-Inertial Estimation"; the formulation
/// of VINS-Mono, Qin et al. T-RO 2018, Sec. VI) on Ceres.
///
/// State: the window's frames (pose, velocity, biases) and the inverse
/// depths of the features anchored in them. Per frame (addFrame):
/// 1. pre-integrate the IMU since the previous frame (imu_preintegration.hpp;
///    IMU samples are interpolated at the frame stamps; when IMU stops before
///    the frame, the last sample is held) and predict the new frame's state;
/// 2. add the features' observations; decide whether the second-newest
///    frame is a keyframe (VINS-Mono's rule: mean rotation-compensated
///    parallax between it and the third-newest >= keyframe_parallax_px at
///    focal_length_px and the two min_keyframe_interval_s apart, or the new
///    frame tracks fewer than min_tracked_features of the window's features);
/// 3. triangulate features with >= 2 observations from the window's poses
///    (DLT, depth in [min_depth_m, max_depth_m] in every observing camera);
/// 4. solve prior + IMU factors + robust reprojection factors (imu_factor.hpp,
///    reprojection_factor.hpp, marginalization.hpp);
/// 5. drop features whose mean reprojection error exceeds
///    outlier_reprojection_px or whose depth left the valid range;
///    re-propagate pre-integrations whose linearization bias is further than
///    the repropagate_* thresholds from the estimate;
/// 6. once the window holds window_size + 1 frames: marginalize the oldest
///    frame into the prior if the second-newest is a keyframe, else drop the
///    second-newest frame's visual terms and merge its IMU pre-integration
///    into the newest frame's (its IMU information is kept).
///
/// Initialization (docs/initialization.md): while not initialized the
/// frames, with their pre-integrations and observations, accumulate in the
/// window (when it is full the second-newest or the oldest frame is dropped
/// by the keyframe rule, without marginalization). Each frame tries, in
/// order: an external state from `setInitialState` (applied to the first
/// frame at or after its stamp, propagated with the IMU if needed; stamp 0 =
/// the next frame), a still start (IMU still and no visual parallax:
/// gravity-levelled attitude, zero yaw, position and velocity, gyro bias =
/// mean gyro), then the loosely coupled visual-inertial initialization
/// (visual_inertial_initializer.hpp) over the window's frames, as
/// `initialization.mode` allows. The first frame gets a prior with the
/// initial_*_sigma standard deviations, which fixes the gauge (position and
/// yaw) and weighs the initial state. Refusal reasons go to
/// EstimatorOutput::message and lastInitializationReport().
///
/// Calibration (docs/calibration.md): optional online refinement of
/// T_body_cam and of the camera-IMU time offset td, gated on the window's
/// length and rotation excitation, with priors on the configured values.
/// Frame stamps are taken in the camera clock and placed at stamp + td in
/// the IMU clock; the output state's stamp is that IMU-clock stamp.
///
/// Health and recovery (docs/architecture.md, "Failure detection and
/// recovery"): after each solve the newest state is checked (`BackendFailure`:
/// solver failure, non-finite state, speed, bias norms, position and
/// rotation change from the previous frame and from the IMU prediction).
/// - Visual outage: a frame whose features continue fewer than
///   min_visual_features of the window's tracks (none at all during a camera
///   blackout) is solved on the IMU factor chain alone (reason "imu_only"); a
///   gap without frames is bridged by one long pre-integration. After
///   max_imu_only_s without visual support the estimator is lost.
/// - On a failure: a warm restart when possible (the last good state
///   propagated with the IMU to the frame, a fresh window with the prior
///   sigmas scaled by restart_sigma_scale; status kTracking, the output stays
///   continuous), else a cold restart: kLost, the window is cleared and the
///   estimator waits for a new initialization (`initialStateAt`), whose world
///   frame is then aligned in position and yaw to the lost segment's
///   (align_new_segments; gravity fixes roll and pitch).
/// Each restart starts a new trajectory segment (`EstimatorOutput::segment`).

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "stagvio/core/nav_state.hpp"
#include "stagvio/estimation/backend_options.hpp"
#include "stagvio/estimation/estimator.hpp"
#include "stagvio/core/pose.hpp"

namespace stagvio::estimation {

/// Ceres solver settings (VINS-Mono's defaults).
struct STAGVIO_EXPORT BackendSolverOptions {
  enum class LinearSolver { kDenseSchur, kSparseNormalCholesky };
  enum class TrustRegion { kDogleg, kLevenbergMarquardt };
  LinearSolver linear_solver = LinearSolver::kDenseSchur;  ///< YAML "dense_schur" | "sparse_normal_cholesky"
  TrustRegion trust_region = TrustRegion::kDogleg;          ///< YAML "dogleg" | "levenberg_marquardt"
  int max_iterations = 8;                                   ///< per frame, >= 1
  /// A solve also stops when an iteration lowers the cost by less than this
  /// fraction of it (Ceres' function_tolerance), in (0, 1). 1e-6 (Ceres'
  /// default) rarely stops before max_iterations; 1e-4 halves the solve
  /// time but leaves a poorly initialized scale uncorrected longer (worse
  /// ATE on 6 of 7 moving starts: docs/estimator.md, "function_tolerance"),
  /// so it is a real-time choice, not the default.
  double function_tolerance = 1e-6;
  /// Wall-clock budget per solve, s, >= 0. 0 (the default): none, every
  /// solve is bounded by max_iterations only, so a run is a pure function of
  /// its input (offline runs, tests, benchmarks). > 0 is an explicit
  /// real-time choice: a solve it cuts is counted
  /// (BackendSolverReport::time_limited, BackendRecoveryStats::solves_time_limited)
  /// and makes the result depend on the machine's load.
  double max_solver_time_s = 0.0;
  int num_threads = 1;                                      ///< >= 1

  template <class V>
  void visit(V& v) {
    v.choice("linear_solver", linear_solver,
             {{"dense_schur", LinearSolver::kDenseSchur}, {"sparse_normal_cholesky", LinearSolver::kSparseNormalCholesky}},
             "Ceres linear solver");
    v.choice("trust_region", trust_region,
             {{"dogleg", TrustRegion::kDogleg}, {"levenberg_marquardt", TrustRegion::kLevenbergMarquardt}},
             "Ceres trust-region strategy");
    v("max_iterations", max_iterations, "solver iterations per frame", opt::atLeast(1));
    v("max_solver_time_s", max_solver_time_s, "wall-clock budget per solve (0: none, deterministic runs)",
      opt::rule<double>(">= 0 s (0: no wall-clock budget)", [](double t) { return std::isfinite(t) && t >= 0.0; }));
    v("num_threads", num_threads, "Ceres threads", opt::atLeast(1));
    v("function_tolerance", function_tolerance, "stop when an iteration lowers the cost by less than this fraction",
      opt::open(0.0, 1.0));
  }
  Status validate() const;
};

/// Initialization of the sliding-window estimator.
struct STAGVIO_EXPORT InitializationOptions {
  /// kAuto: external state, else still start, else visual-inertial.
  /// kStationary / kVisualInertial: external state, else only that method.
  /// kExternal: only setInitialState. YAML mode: auto | stationary |
  /// visual_inertial | external.
  enum class Mode { kAuto, kStationary, kVisualInertial, kExternal };
  Mode mode = Mode::kAuto;
  /// Still start: the last alignment_samples IMU samples (>= 1) must have an
  /// accel-norm std <= max_alignment_accel_std (m/s^2, > 0) and a gyro std
  /// (per axis, norm) <= max_alignment_gyro_std (rad/s, > 0), and the mean
  /// parallax between the oldest buffered frame and the newest must be <=
  /// max_stationary_parallax_px (px at focal_length_px, > 0).
  /// A quiet IMU is no evidence of rest (constant velocity reads the same)
  /// and neither is a small mean parallax (no common features, far or
  /// co-moving ones): the still start also needs positive visual evidence.
  /// The oldest buffered frame must be at least as old as the IMU still
  /// interval; from the newest frame that opens the interval (not older:
  /// traffic passing in front replaces the features of seconds ago), at
  /// least min_static_features (>= 1) features must be tracked into the
  /// newest frame, being at least min_static_fraction
  /// (in [0, 1]) of the newest frame's features, and the
  /// stationary_parallax_quantile (in (0, 1]) of their image displacements
  /// must be <= max_stationary_parallax_px: at rest every static feature
  /// stays put, whatever its depth, while moving the near ones move.
  /// min_static_fraction is low (0.1) because at rest in dense traffic most
  /// features of the opening frame are masked away and re-detected under
  /// new ids (11-22 % survive 1 s on the benchmark's 2 s still starts at
  /// level high); the parallax test, not the survivors' share, is what
  /// refuses a moving start (docs/initialization.md).
  int alignment_samples = 200;
  double max_alignment_accel_std = 0.3;
  double max_alignment_gyro_std = 0.05;
  double max_stationary_parallax_px = 3.0;
  int min_static_features = 15;
  double min_static_fraction = 0.1;
  double stationary_parallax_quantile = 0.8;
  /// A stereo rig's still start may need only stereo_alignment_samples IMU
  /// samples (in [1, alignment_samples]; 0.25 s at 200 Hz), because its
  /// visual evidence is metric. On mono a quiet IMU and still features over
  /// a short interval are also what constant velocity past far features
  /// looks like; with depths the translation is bounded in metres: of the
  /// features tracked over that interval, those whose cam1 depth in the
  /// newest frame is below still_max_depth_baselines stereo baselines
  /// (> 0; at least min_static_features of them) give |displacement| x
  /// depth, and its stationary_parallax_quantile must be <=
  /// max_still_translation_m (m, > 0). The other checks (IMU std, parallax,
  /// features tracked) are those of the full interval. Too few near stereo
  /// features, or a larger translation: the still start waits for
  /// alignment_samples as on mono. On the real EuRoC V1_01 slice (rotors
  /// spinning up after 0.25 s) it starts at 0.25 s instead of 1.65 s.
  int stereo_alignment_samples = 50;
  double still_max_depth_baselines = 40.0;
  double max_still_translation_m = 0.005;
  /// After a still start, hold the state (zero velocity, the levelled
  /// attitude) while the platform stays still: each frame's IMU interval
  /// mean within max_alignment_accel_std / max_alignment_gyro_std of the
  /// still means and the parallax to the still frame <=
  /// max_stationary_parallax_px (the same quantile over at least
  /// min_static_features features tracked from the still frame; fewer ends
  /// the hold). The window starts when motion is detected.
  bool hold_while_still = true;
  /// The hold's IMU means are over at least this long before the frame (s,
  /// >= 0; the frame interval when longer): a vibrating platform at rest
  /// (rotors spinning up, an idling engine) has a per-frame mean noisy enough
  /// to end the hold (measured on the real EuRoC V1_01 slice: 0.37 m/s^2 off
  /// the still mean over one 50 ms interval, at most 0.21 over 0.1 s).
  double still_hold_window_s = 0.1;
  /// The prior of a still start and of each held still frame. false: every
  /// state component independently (framePrior: tilt initial_rotation_sigma_rad,
  /// accelerometer bias initial_accel_bias_sigma). true (default): the tilt
  /// with its own still_prior_tilt_sigma_rad (rad, > 0) plus three rows that
  /// tie tilt and accelerometer bias together as the still accelerometer
  /// mean does, R^T (0, 0, g) + b_a, with still_specific_force_sigma
  /// (m/s^2, > 0): at rest the accelerometer measures that sum, not its
  /// parts, and an independent bias prior lets the window trade bias for a
  /// spurious horizontal acceleration once the platform moves. Measured on
  /// 18 drives from rest (docs/initialization.md, "Still starts in traffic"):
  /// SE3 ATE lower on 12, <= 0.5 % of the path at level none 5 -> 8 of 9.
  bool still_prior_couples_tilt_and_bias = true;
  double still_prior_tilt_sigma_rad = 0.01;
  double still_specific_force_sigma = 0.01;
  /// Visual-inertial: tried once the window holds this many frames
  /// (>= 3; capped at window_size + 1; VINS-Mono: a full window).
  int min_frames = 11;
  /// Time the buffered frames must span before visual-inertial alignment
  /// is tried, s, >= 0: while shorter, a full buffer is thinned (the frame
  /// in the densest stretch is dropped, its IMU merged) instead of losing
  /// the oldest; once the span is reached the oldest frame is dropped only
  /// when the rest still spans min_span_s (else the buffer is thinned), so
  /// the span, once reached, is kept. The scale and tilt need acceleration
  /// over a long enough interval (1 s of smooth driving leaves them poorly
  /// observable).
  double min_span_s = 2.0;
  /// min_span_s of a stereo rig, s, in [0, max_span_s]: its scale comes from
  /// the stereo depths (VisualInertialInitializerOptions::stereo_scale_*),
  /// and with metric positions a short stretch of IMU fixes gravity and the
  /// velocities, so a moving start needs only the SfM's parallax.
  double stereo_min_span_s = 0.5;
  /// While the alignment refuses because the scale is not observable yet
  /// (VisualInertialAlignmentOptions::max_relative_scale_std), the buffer
  /// keeps its oldest frame and grows in span up to this, s, >= min_span_s
  /// (thinned to window_size + 1 frames): on a constant-speed turn the
  /// scale needs 4-6 s of driving (unit test ScaleOnAConstantSpeedTurn).
  double max_span_s = 6.0;
  /// Once that buffer has spanned max_span_s (it grows no further and slides:
  /// waiting adds little), the alignment accepts a scale std up to this
  /// fraction instead of alignment.max_relative_scale_std (> 0; a value
  /// below it changes nothing) and the window refines the scale while
  /// tracking. On the simulator's drive moving from t = 0 the SfM path's
  /// std stayed at 0.2-1.0 for 60 s: at 0.1 no day drive initialized; at 0.3
  /// they do after 4-6 s with the speed 8-18 % low, and the path-length
  /// ratio over the rest of the drive is 0.93-0.97 (docs/initialization.md).
  double full_span_max_relative_scale_std = 0.3;
  /// After a refused visual-inertial attempt (one that ran the SfM and the
  /// alignment), the next is tried only once the newest frame is this much
  /// later, s, >= 0 (0: every frame). An attempt costs an SfM and a bundle
  /// adjustment over the buffer (tens of ms; hundreds on a long buffer),
  /// while what it lacks (span, parallax, excitation) grows with time, not
  /// per frame: without the wait a platform switched on while moving spends
  /// its whole frame budget on refusals.
  double vi_retry_interval_s = 0.25;
  /// Keyframe rule of the buffer before initialization (mean compensated
  /// parallax, px at focal_length_px, > 0): VINS-Mono's 10, so that the
  /// buffered frames share enough tracks for the SfM, whatever the
  /// tracking window's keyframe_parallax_px (at 20 in the buffer too, a
  /// drive moving from t = 0 among heavy traffic never initialized: too few
  /// points common to the buffer for PnP).
  double buffer_keyframe_parallax_px = 10.0;
  /// After a visual-inertial initialization the first frame's prior fixes
  /// the gauge (position and yaw: initial_position_sigma_m,
  /// initial_rotation_sigma_rad) but only weakly weighs what the alignment
  /// estimated coarsely: roll/pitch (rad, > 0) and velocity (m/s, > 0).
  double vi_prior_tilt_sigma_rad = 0.1;
  double vi_prior_velocity_sigma_mps = 1.0;
  /// Solver iterations of the first, refining solve (>= 1) and how many
  /// such solves (with outlier removal between them, >= 1).
  int vi_refine_iterations = 20;
  int vi_refine_solves = 2;
  /// SfM and alignment thresholds (visual_sfm.hpp, visual_inertial_alignment.hpp).
  estimation::VisualInertialInitializerOptions visual_inertial;

  template <class V>
  void visit(V& v) {
    v.choice("mode", mode,
             {{"auto", Mode::kAuto}, {"stationary", Mode::kStationary}, {"visual_inertial", Mode::kVisualInertial},
              {"external", Mode::kExternal}},
             "external state, else still start, else visual-inertial (auto); or only one of them");
    v("alignment_samples", alignment_samples, "still start: IMU samples that must be still", opt::atLeast(1));
    v("max_alignment_accel_std", max_alignment_accel_std, "still start: accel-norm std limit",
      opt::positive("m/s^2"));
    v("max_alignment_gyro_std", max_alignment_gyro_std, "still start: gyro std limit", opt::positive("rad/s"));
    v("max_stationary_parallax_px", max_stationary_parallax_px, "still start: image displacement limit",
      opt::positive("px"));
    v("min_static_features", min_static_features, "still start: fewest features tracked through the still interval",
      opt::atLeast(1));
    v("min_static_fraction", min_static_fraction, "still start: their smallest share of the newest frame's",
      opt::closed(0.0, 1.0));
    v("stationary_parallax_quantile", stationary_parallax_quantile, "still start: quantile of their displacements",
      opt::leftOpen(0.0, 1.0));
    v("stereo_alignment_samples", stereo_alignment_samples,
      "still start on a stereo rig: IMU samples when near features bound the translation",
      opt::rule<int>("in [1, alignment_samples]", [max = alignment_samples](int n) { return n >= 1 && n <= max; }));
    v("still_max_depth_baselines", still_max_depth_baselines,
      "stereo still start: features nearer than this many baselines bound the translation", opt::positive());
    v("max_still_translation_m", max_still_translation_m, "stereo still start: translation limit over the interval",
      opt::positive("m"));
    v("min_frames", min_frames, "visual-inertial: tried once the window holds this many frames", opt::atLeast(3));
    v("min_span_s", min_span_s, "visual-inertial: time the buffered frames must span", opt::nonNegative("s"));
    v("max_span_s", max_span_s, "visual-inertial: the buffer grows up to this while the scale is unobservable",
      opt::rule<double>(">= min_span_s s", [min = min_span_s](double t) { return std::isfinite(t) && t >= min; }));
    v("stereo_min_span_s", stereo_min_span_s, "visual-inertial on a stereo rig: the buffer's span",
      opt::rule<double>("in [0, max_span_s] s",
                        [max = max_span_s](double t) { return std::isfinite(t) && t >= 0.0 && t <= max; }));
    v("vi_retry_interval_s", vi_retry_interval_s, "visual-inertial: wait after a refused attempt",
      opt::nonNegative("s"));
    v("buffer_keyframe_parallax_px", buffer_keyframe_parallax_px, "keyframe parallax of the initialization buffer",
      opt::positive("px"));
    v("full_span_max_relative_scale_std", full_span_max_relative_scale_std,
      "scale std accepted once the buffer spans max_span_s", opt::positive());
    v("vi_prior_tilt_sigma_rad", vi_prior_tilt_sigma_rad, "prior after a visual-inertial start: roll/pitch",
      opt::positive("rad"));
    v("vi_prior_velocity_sigma_mps", vi_prior_velocity_sigma_mps, "prior after a visual-inertial start: velocity",
      opt::positive("m/s"));
    v("vi_refine_iterations", vi_refine_iterations, "iterations of the first, refining solve", opt::atLeast(1));
    v("vi_refine_solves", vi_refine_solves, "refining solves (outlier removal between them)", opt::atLeast(1));
    v("hold_while_still", hold_while_still, "after a still start, hold the state while still");
    v("still_hold_window_s", still_hold_window_s, "the hold's IMU means are over at least this long",
      opt::nonNegative("s"));
    v("still_prior_couples_tilt_and_bias", still_prior_couples_tilt_and_bias,
      "still prior ties tilt and accelerometer bias (the still specific force)");
    v("still_prior_tilt_sigma_rad", still_prior_tilt_sigma_rad, "still prior: tilt", opt::positive("rad"));
    v("still_specific_force_sigma", still_specific_force_sigma, "still prior: specific force",
      opt::positive("m/s^2"));
    v.inlined(visual_inertial);
  }
  Status validate() const;
};

/// Wheel-odometry speed (IEstimator::addWheelSpeed, core/wheel_speed.hpp;
/// docs/estimator.md, "Wheel speed"). Used only when samples are fed: each
/// frame whose stamp the samples cover gets a speed factor
/// (|v| - s) / sigma_mps (a zero-velocity factor below zero_speed_mps), in
/// the window and in the marginalization prior; the visual-inertial
/// alignment gets a row per frame constraining its speed, so the scale is
/// observable on a steady turn; a still start is refused while the wheels
/// turn. YAML: `sliding_window: { wheel_speed: { KEY: VALUE } }`.
struct STAGVIO_EXPORT WheelSpeedOptions {
  /// Standard deviation of the speed at a frame, m/s, > 0 (the encoder's
  /// noise and its scale error at the speeds driven: 1 % of 5 m/s).
  double sigma_mps = 0.05;
  /// A frame gets the speed interpolated between the samples around its
  /// stamp when they are at most this far apart, or the newest sample's
  /// when that is at most this much older than the frame (replaced once a
  /// later sample brackets it). So wheel rates below 1 / max_gap_s give no
  /// factor at all (`stagvio run` says so). s, > 0.
  double max_gap_s = 0.1;
  /// Below this speed the wheels are taken to stand: the factor holds the
  /// whole velocity at zero (sigma_mps per axis). m/s, >= 0.
  double zero_speed_mps = 0.05;
  /// A still start is refused while the speed at the newest frame exceeds
  /// this (the false still start of a constant-velocity drive). m/s, >= 0.
  double max_still_speed_mps = 0.2;
  /// Speed rows in the visual-inertial alignment (its scale). The
  /// closed-form initializer does not use them.
  bool in_alignment = true;

  template <class V>
  void visit(V& v) {
    v("sigma_mps", sigma_mps, "speed standard deviation at a frame", opt::positive("m/s"));
    v("max_gap_s", max_gap_s, "largest gap between samples interpolated at a frame", opt::positive("s"));
    v("zero_speed_mps", zero_speed_mps, "below: zero-velocity factor", opt::nonNegative("m/s"));
    v("max_still_speed_mps", max_still_speed_mps, "a still start is refused above this speed",
      opt::nonNegative("m/s"));
    v("in_alignment", in_alignment, "speed rows in the visual-inertial alignment");
  }
  Status validate() const;
};

/// The newest state's covariance (EstimatorOutput::uncertainty;
/// docs/estimator.md, "Uncertainty"): the window's information at the
/// solution (prior, IMU, wheel and robust-weighted reprojection terms), the
/// landmarks eliminated, solved for the newest frame and the oldest frame's
/// position; plus a drift term on the position the window cannot see.
/// YAML: `sliding_window: { uncertainty: { KEY: VALUE } }`.
struct STAGVIO_EXPORT UncertaintyOptions {
  /// Compute it on every solved or initialized frame.
  bool enabled = true;
  /// observability is weak_scale above this relative scale std.
  double weak_scale_std = 0.05;
  /// ... weak_yaw above this yaw std, rad (5 deg).
  double weak_yaw_std_rad = 0.0873;
  /// The scale std needs the window to span at least this translation, m
  /// (below: scale_std NaN, the scale not judged).
  double min_scale_baseline_m = 1.0;
  /// Position drift the window's linearization does not account for (its
  /// marginalization gains information along the unobservable directions,
  /// and the tracks' errors are not independent): (drift_per_meter x the
  /// path since the segment's start)^2 is added to each position variance.
  /// 0.001 brings the mean position NEES of the simulator's flights and
  /// wheel drives to 3 (docs/estimator.md, "Uncertainty"). >= 0.
  double drift_per_meter = 0.001;

  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "compute the newest state's covariance");
    v("weak_scale_std", weak_scale_std, "observability weak_scale above this relative scale std", opt::positive());
    v("weak_yaw_std_rad", weak_yaw_std_rad, "observability weak_yaw above this yaw std", opt::positive("rad"));
    v("min_scale_baseline_m", min_scale_baseline_m, "shortest window translation the scale std is judged on",
      opt::positive("m"));
    v("drift_per_meter", drift_per_meter, "position std added per metre travelled (unmodelled drift)",
      opt::nonNegative());
  }
  Status validate() const;
};

struct STAGVIO_EXPORT SlidingWindowEstimatorOptions {
  /// Frames kept before the newest (VINS-Mono's WINDOW_SIZE): the problem
  /// holds window_size + 1 frames. >= 2.
  int window_size = 10;
  /// Keyframe rule: mean compensated parallax threshold, px at
  /// focal_length_px. > 0. VINS-Mono's 10. The initialization buffer has
  /// its own, InitializationOptions::buffer_keyframe_parallax_px.
  double keyframe_parallax_px = 10.0;
  /// Keyframe rule, time: the second-newest frame is not a keyframe while it
  /// is closer than this to the third-newest (the last kept frame), whatever
  /// its parallax, unless tracking is weak (min_tracked_features). Parallax
  /// in px depends on the frame rate and the speed; what the scale needs is
  /// the window's span in seconds: at 0.2 the window_size 10 keyframes span
  /// >= 2 s. On the 20 Hz drive the parallax rule alone makes every other
  /// frame a keyframe (a ~1 s window that observes hardly any scale); 0.2
  /// lowers the mean SE3 ATE of 18 drives from rest by 28-30 % and of 12
  /// moving starts by 33-46 %, though not on every drive (docs/estimator.md,
  /// "A keyframe rule in time").
  /// s, >= 0; 0 = the parallax rule alone (VINS-Mono).
  double min_keyframe_interval_s = 0.2;
  /// Fewer features of the new frame tracked from the window makes the
  /// second-newest a keyframe. >= 0.
  int min_tracked_features = 20;
  /// Virtual focal length converting the px options to the unit plane
  /// (VINS-Mono's FOCAL_LENGTH). px, > 0.
  double focal_length_px = 460.0;
  /// Reprojection standard deviation at focal_length_px; the visual weight is
  /// focal_length_px / visual_sigma_px. px, > 0.
  double visual_sigma_px = 1.5;
  /// Unit plane (VINS-Mono) or unit sphere residual. YAML "unit_plane" | "unit_sphere".
  estimation::ReprojectionResidual residual = estimation::ReprojectionResidual::kUnitPlane;
  /// Robust loss on the whitened reprojection residual (VINS-Mono: Cauchy 1).
  /// YAML loss: "none" | "huber" | "cauchy"; loss_scale > 0 (whitened units).
  estimation::RobustLoss::Type loss = estimation::RobustLoss::Type::kCauchy;
  double loss_scale = 1.0;
  /// Valid triangulated depth range in every observing camera, m;
  /// 0 < min_depth_m < max_depth_m.
  double min_depth_m = 0.1;
  double max_depth_m = 200.0;
  /// After the solve a feature whose mean reprojection error exceeds this
  /// is removed. px at focal_length_px, > 0 (VINS-Mono: 3).
  double outlier_reprojection_px = 3.0;
  /// Landmark parameterization. false (VINS-Mono): one inverse depth along
  /// the anchor observation's ray, so the anchor observation is taken as
  /// exact and all of a landmark's residuals share its noise (their
  /// correlation is ignored: the window counts more visual information
  /// than it has). true: the anchor's normalized point is estimated too
  /// (a 3-parameter block: inverse depth and the point's offset from the
  /// observation) and the anchor observation is a residual like the others,
  /// with the same weight (docs/estimator.md, "The anchor observation").
  bool estimate_anchor_bearing = false;
  /// A landmark marginalized with the oldest frame (all its factors enter
  /// the prior). true (VINS-Mono): it is re-anchored in its next
  /// observation and stays, so its observations in the remaining frames
  /// count in the prior and again in the window. false (Basalt): it leaves
  /// the window; the feature's later observations start a new landmark.
  bool reanchor_marginalized_landmarks = true;
  /// Online camera-IMU calibration (docs/calibration.md); both off by
  /// default. estimate_extrinsic: refine T_body_cam in the window problem
  /// and the marginalization prior (VINS-Mono's estimate_extrinsic 1),
  /// starting from the configured one.
  bool estimate_extrinsic = false;
  /// Prior on the configured T_body_cam while it is refined, standard
  /// deviations: keeps the unobservable directions where they were (> 0).
  double extrinsic_rotation_sigma_rad = 0.1;   ///< rad (about 5.7 deg)
  double extrinsic_translation_sigma_m = 0.02; ///< m
  /// Gating: the calibration blocks stay constant until the window holds at
  /// least calibration_min_frames frames (>= 2) and, for the extrinsic, the
  /// window's rotation excitation (BackendSolverReport::rotation_excitation_rad:
  /// the RMS rotation angle of the window's frames relative to the oldest)
  /// reaches extrinsic_min_excitation_rad (>= 0). Once on, a block stays
  /// estimated until the window is cleared.
  int calibration_min_frames = 10;
  double extrinsic_min_excitation_rad = 0.02;
  /// Camera-IMU time offset td, VINS convention t_imu = t_cam + td (Qin &
  /// Shen, IROS 2018). Frames are placed at stamp + td (the estimate when the
  /// frame arrives); estimate_td refines td with velocity-compensated
  /// reprojection factors (VINS-Mono's estimate_td).
  bool estimate_td = false;
  double td_s = 0.0;        ///< initial (or fixed) td, s, |td_s| <= max_td_s
  double max_td_s = 0.1;    ///< bound on |td|, s, in (0, 0.5]
  double td_sigma_s = 0.05; ///< prior on td_s while estimated, s, > 0
  /// Re-integrate a pre-integration when the bias estimate is this far from
  /// its linearization point: m/s^2 and rad/s, > 0.
  double repropagate_accel_bias = 0.1;
  double repropagate_gyro_bias = 0.01;
  /// Marginalization: eigenvalues below this are dropped. > 0.
  double marginalization_eigen_threshold = 1e-8;
  /// How the estimator starts (see the file comment and docs/initialization.md).
  InitializationOptions initialization;
  /// Prior on the first frame's state, standard deviations (> 0).
  double initial_position_sigma_m = 0.01;
  double initial_rotation_sigma_rad = 0.01;
  double initial_velocity_sigma_mps = 0.1;
  double initial_accel_bias_sigma = 0.2;   ///< m/s^2
  double initial_gyro_bias_sigma = 0.02;   ///< rad/s

  /// Divergence limits (VINS-Mono's failure detection): speed m/s, accel
  /// bias m/s^2, gyro bias rad/s, position change between frames m (> 0).
  /// The frame-to-frame limits are gap-aware: the newest pose may move from
  /// the previous frame's by max(max_frame_jump_m, max_speed_mps * dt) and
  /// turn by max(max_frame_rotation_rad, max_angular_rate_rps * dt).
  double max_speed_mps = 50.0;
  double max_accel_bias = 2.5;
  double max_gyro_bias = 1.0;
  double max_frame_jump_m = 5.0;
  double max_frame_rotation_rad = 0.8727;  ///< rad, > 0 (VINS-Mono: 50 deg)
  double max_angular_rate_rps = 8.727;     ///< rad/s, > 0 (50 deg per frame at 10 Hz)
  /// Largest correction the solve may apply to the newest frame's IMU
  /// prediction (the previous frame's estimate propagated through the
  /// pre-integration): position m, rotation rad (> 0). A larger one means
  /// the visual terms disagree with the IMU (e.g. a moving object filling
  /// the view, a burst of wrong tracks).
  double max_imu_position_deviation_m = 0.5;
  double max_imu_rotation_deviation_rad = 0.05;
  /// Visual outage: a frame whose features continue fewer than this many of
  /// the window's tracks is an IMU-only frame. >= 0.
  int min_visual_features = 10;
  /// IMU faults. A stretch of a frame interval longer than max_imu_gap_s
  /// (s, > 0; a few sample periods) without IMU samples is an IMU gap: the
  /// frame is reported with EstimatorReason::kImuGap and bridged by vision
  /// (a constant-turn gap model in sub-steps of at most max_imu_gap_s, each
  /// carrying imu_gap_accel_sigma m/s^2 and imu_gap_gyro_sigma rad/s instead
  /// of the sensor noise, > 0; the IMU-deviation checks are skipped on it);
  /// without visual support it is kImuGapUnbridged (IMU-only time); before
  /// initialization a gap restarts the buffer.
  /// Samples with a component beyond max_accel_mps2 / max_gyro_rps (the
  /// sensor's range, > 0; default a 16 g / 35 rad/s IMU) are rejected by
  /// addImu (counted in BackendRecoveryStats::imu_rejected): a saturated or
  /// corrupt sample must not move the state.
  double max_imu_gap_s = 0.03;
  double imu_gap_accel_sigma = 6.0;
  double imu_gap_gyro_sigma = 0.5;
  double max_accel_mps2 = 16.0 * 9.80665;
  double max_gyro_rps = 35.0;
  /// Longest time without a frame with visual support (IMU-only frames or no
  /// frames at all) before the estimate is declared lost. s, > 0.
  double max_imu_only_s = 3.0;
  /// Warm restarts allowed in a row (without window_size frames tracked in
  /// between) before a cold restart; 0: every failure is a cold restart.
  int max_warm_restarts = 2;
  /// A warm restart's prior uses the initial_*_sigma values (except the
  /// position's, which holds the gauge) times this. >= 1.
  double restart_sigma_scale = 10.0;
  /// Align a cold-restarted segment's world frame (position, yaw) to the
  /// lost segment's at the restart, so the output trajectory continues.
  bool align_new_segments = true;

  BackendSolverOptions solver;
  WheelSpeedOptions wheel_speed;
  UncertaintyOptions uncertainty;

  template <class V>
  void visit(V& v) {
    v("window_size", window_size, "frames kept before the newest (VINS WINDOW_SIZE)", opt::atLeast(2));
    v("keyframe_parallax_px", keyframe_parallax_px, "keyframe rule: mean compensated parallax", opt::positive("px"));
    v("min_keyframe_interval_s", min_keyframe_interval_s, "keyframe rule: time (0 = parallax alone)",
      opt::nonNegative("s"));
    v("min_tracked_features", min_tracked_features, "fewer tracked makes a keyframe", opt::atLeast(0));
    v("focal_length_px", focal_length_px, "virtual focal length of the px options", opt::positive("px"));
    v("visual_sigma_px", visual_sigma_px, "reprojection standard deviation", opt::positive("px"));
    v.choice("residual", residual,
             {{"unit_plane", ReprojectionResidual::kUnitPlane}, {"unit_sphere", ReprojectionResidual::kUnitSphere}},
             "reprojection residual form");
    v.choice("loss", loss,
             {{"none", RobustLoss::Type::kNone}, {"huber", RobustLoss::Type::kHuber},
              {"cauchy", RobustLoss::Type::kCauchy}},
             "robust loss on the whitened reprojection residual");
    v("loss_scale", loss_scale, "robust loss scale, whitened units", opt::positive());
    v("min_depth_m", min_depth_m, "valid triangulated depth: lower bound", opt::positive("m"));
    v("max_depth_m", max_depth_m, "valid triangulated depth: upper bound",
      opt::rule<double>("> min_depth_m", [min = min_depth_m](double d) { return std::isfinite(d) && d > min; }));
    v("outlier_reprojection_px", outlier_reprojection_px, "features reprojecting worse are removed",
      opt::positive("px"));
    v("estimate_anchor_bearing", estimate_anchor_bearing, "estimate the anchor observation's bearing too");
    v("reanchor_marginalized_landmarks", reanchor_marginalized_landmarks,
      "re-anchor a landmark marginalized with the oldest frame (VINS-Mono)");
    v("estimate_extrinsic", estimate_extrinsic, "refine T_body_cam online (docs/calibration.md)");
    v("extrinsic_rotation_sigma_rad", extrinsic_rotation_sigma_rad, "prior on the configured rotation",
      opt::positive("rad"));
    v("extrinsic_translation_sigma_m", extrinsic_translation_sigma_m, "prior on the configured translation",
      opt::positive("m"));
    v("calibration_min_frames", calibration_min_frames, "calibration waits for this many frames", opt::atLeast(2));
    v("extrinsic_min_excitation_rad", extrinsic_min_excitation_rad, "extrinsic waits for this rotation excitation",
      opt::nonNegative("rad"));
    v("estimate_td", estimate_td, "refine the camera-IMU time offset online");
    v("max_td_s", max_td_s, "bound on |td|", opt::leftOpen(0.0, 0.5, "s"));
    v("td_s", td_s, "initial (or fixed) td, s (the VINS key td sets it too)",
      opt::rule<double>("|td_s| <= max_td_s", [max = max_td_s](double t) { return std::isfinite(t) && std::abs(t) <= max; }));
    v("td_sigma_s", td_sigma_s, "prior on td_s while estimated", opt::positive("s"));
    v("repropagate_accel_bias", repropagate_accel_bias, "re-integrate beyond this accel bias change",
      opt::positive("m/s^2"));
    v("repropagate_gyro_bias", repropagate_gyro_bias, "re-integrate beyond this gyro bias change",
      opt::positive("rad/s"));
    v("marginalization_eigen_threshold", marginalization_eigen_threshold, "marginalization drops eigenvalues below",
      opt::positive());
    v.map("initialization", initialization, "how the estimator starts (docs/initialization.md)");
    v("initial_position_sigma_m", initial_position_sigma_m, "first frame's prior: position", opt::positive("m"));
    v("initial_rotation_sigma_rad", initial_rotation_sigma_rad, "first frame's prior: rotation", opt::positive("rad"));
    v("initial_velocity_sigma_mps", initial_velocity_sigma_mps, "first frame's prior: velocity", opt::positive("m/s"));
    v("initial_accel_bias_sigma", initial_accel_bias_sigma, "first frame's prior: accel bias",
      opt::positive("m/s^2"));
    v("initial_gyro_bias_sigma", initial_gyro_bias_sigma, "first frame's prior: gyro bias", opt::positive("rad/s"));
    v("max_speed_mps", max_speed_mps, "divergence: speed", opt::positive("m/s"));
    v("max_accel_bias", max_accel_bias, "divergence: accel bias norm", opt::positive("m/s^2"));
    v("max_gyro_bias", max_gyro_bias, "divergence: gyro bias norm", opt::positive("rad/s"));
    v("max_frame_jump_m", max_frame_jump_m, "divergence: position change between frames", opt::positive("m"));
    v("max_frame_rotation_rad", max_frame_rotation_rad, "divergence: rotation between frames", opt::positive("rad"));
    v("max_angular_rate_rps", max_angular_rate_rps, "divergence: rotation rate across a gap", opt::positive("rad/s"));
    v("max_imu_position_deviation_m", max_imu_position_deviation_m, "largest correction of the IMU prediction",
      opt::positive("m"));
    v("max_imu_rotation_deviation_rad", max_imu_rotation_deviation_rad, "largest rotation correction of it",
      opt::positive("rad"));
    v("min_visual_features", min_visual_features, "fewer continued tracks: an IMU-only frame", opt::atLeast(0));
    v("max_imu_only_s", max_imu_only_s, "longest time without visual support before lost", opt::positive("s"));
    v("max_imu_gap_s", max_imu_gap_s, "longer without IMU samples is an IMU gap", opt::positive("s"));
    v("imu_gap_accel_sigma", imu_gap_accel_sigma, "IMU gap model: acceleration", opt::positive("m/s^2"));
    v("imu_gap_gyro_sigma", imu_gap_gyro_sigma, "IMU gap model: rotation rate", opt::positive("rad/s"));
    v("max_accel_mps2", max_accel_mps2, "accelerometer range; beyond: sample rejected", opt::positive("m/s^2"));
    v("max_gyro_rps", max_gyro_rps, "gyro range; beyond: sample rejected", opt::positive("rad/s"));
    v("max_warm_restarts", max_warm_restarts, "warm restarts in a row before a cold one", opt::atLeast(0));
    v("restart_sigma_scale", restart_sigma_scale, "a warm restart's prior sigmas times this", opt::atLeast(1.0));
    v("align_new_segments", align_new_segments, "align a cold-restarted segment to the lost one");
    v.map("solver", solver, "Ceres solver settings");
    v.map("wheel_speed", wheel_speed, "wheel-odometry speed factors (docs/estimator.md)");
    v.map("uncertainty", uncertainty, "the newest state's covariance (docs/estimator.md)");
    v.removed("stationary_init", "use 'initialization: { mode: external }'");
    v.removed("alignment_samples", "use 'initialization: { alignment_samples: ... }'");
    v.removed("max_alignment_accel_std", "use 'initialization: { max_alignment_accel_std: ... }'");
    v.removed("first_estimate_jacobians", "first-estimate Jacobians made the ATE 1.2-3.6x worse");
  }
  Status validate() const;
};

/// The health monitor's failure kinds are EstimatorReason values (estimator.hpp).
using BackendFailure = EstimatorReason;

/// What the last addFrame's solve did.
struct BackendSolverReport {
  bool solved = false;
  int iterations = 0;
  double solve_time_s = 0.0;  ///< Ceres' total time, s
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool usable = false;  ///< Ceres reported a usable solution
  std::string termination;
  /// The wall-clock budget (max_solver_time_s > 0) stopped the solve.
  bool time_limited = false;
  /// Iterations whose step Ceres accepted (the cost went down).
  int successful_steps = 0;
  /// Iterated but every step was rejected: the window was left as it was
  /// (BackendRecoveryStats::solves_stalled; docs/estimator.md).
  bool stalled = false;
  int frames = 0;
  int landmarks = 0;           ///< landmarks optimized
  int visual_residuals = 0;
  int outliers_removed = 0;
  int repropagated = 0;        ///< pre-integrations re-integrated after the solve
  /// Wall-clock time of the newest state's covariance (UncertaintyOptions), s.
  double uncertainty_time_s = 0.0;
  bool second_newest_keyframe = false;
  /// "none", "oldest" or "second_newest".
  std::string marginalized = "none";
  /// Calibration (after the solve): whether each block was free, and the
  /// estimates (the configured values while not estimated).
  bool extrinsic_estimated = false;
  bool td_estimated = false;
  double rotation_excitation_rad = 0.0;  ///< see extrinsic_min_excitation_rad
  Pose3 T_body_cam;
  double td_s = 0.0;
  /// Failure detection inputs of the newest frame.
  int tracked_features = 0;                 ///< features continuing a window track
  double imu_position_deviation_m = 0.0;    ///< solved newest position - IMU prediction
  double imu_rotation_deviation_rad = 0.0;  ///< angle(R_predicted^T R_solved)
  BackendFailure failure = BackendFailure::kNone;
};

/// A landmark of the window.
struct BackendLandmark {
  FeatureId id = -1;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  int observations = 0;
  Timestamp anchor_stamp = 0;
};

class STAGVIO_EXPORT SlidingWindowEstimator final : public IEstimator {
 public:
  SlidingWindowEstimator(const SlidingWindowEstimatorOptions& options, const ImuNoiseOptions& imu,
                         const Pose3& T_body_cam);
  /// A stereo rig: `T_body_cam` is cam0's (the features' `normalized`),
  /// `T_body_cam1` cam1's (their `cam1` observations). The rig is rigid:
  /// cam1 moves with cam0 when estimate_extrinsic refines T_body_cam.
  /// Throws InvalidArgumentError for a non-finite extrinsic or a baseline
  /// below 1 mm.
  SlidingWindowEstimator(const SlidingWindowEstimatorOptions& options, const ImuNoiseOptions& imu,
                         const Pose3& T_body_cam, const Pose3& T_body_cam1);
  ~SlidingWindowEstimator() override;
  SlidingWindowEstimator(const SlidingWindowEstimator&) = delete;
  SlidingWindowEstimator& operator=(const SlidingWindowEstimator&) = delete;

  Status addImu(const ImuSample& sample) override;
  EstimatorOutput addFrame(Timestamp stamp, const Features& features) override;
  /// Clears everything, including a pending initial state.
  void reset() override;
  std::string name() const override { return "sliding_window"; }

  /// Initializes from `state` at the first frame with stamp >= state.stamp
  /// (state.stamp 0: the next frame). Replaces any current estimate (the
  /// window is cleared). Returns InvalidArgument for non-finite values.
  Status setInitialState(const NavState& state) override;
  /// Buffers a wheel speed (WheelSpeedOptions). InvalidArgument for a
  /// non-finite or negative speed, OutOfOrder for a stamp not after the
  /// previous sample's (counted in neither stream).
  Status addWheelSpeed(const WheelSpeedSample& sample) override;
  /// lastInitializationReport() and recoveryStats().
  EstimatorReport report() const override;

  /// The window's states, oldest first.
  std::vector<NavState> windowStates() const;
  /// The triangulated landmarks, in the world frame.
  std::vector<BackendLandmark> landmarks() const;
  const BackendSolverReport& lastSolverReport() const;
  const BackendRecoveryStats& recoveryStats() const;
  /// The current / last initialization (attempts, refusal, method, scale...).
  const InitializationReport& lastInitializationReport() const;
  /// The current extrinsic (the configured one unless estimated).
  Pose3 bodyTCam() const;
  /// Constructed for a stereo rig (uses Feature::cam1).
  bool isStereo() const;
  /// The current camera-IMU time offset td (t_imu = t_cam + td), s.
  double timeOffset() const;
  const SlidingWindowEstimatorOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagvio::estimation
