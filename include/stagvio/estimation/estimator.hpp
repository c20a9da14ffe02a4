#pragma once
/// \file estimation/estimator.hpp
/// Back-end: fuses IMU samples and static feature tracks into the
/// navigation state.

#include <string>

#include "stagvio/export.hpp"
#include "stagvio/core/feature.hpp"
#include "stagvio/core/imu.hpp"
#include "stagvio/core/nav_state.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/core/wheel_speed.hpp"

namespace stagvio::estimation {

/// Health of the estimate.
enum class EstimatorStatus {
  kInitializing,  ///< not enough data yet; `state` is not meaningful
  kTracking,      ///< `state` is a valid estimate
  kLost,          ///< tracking failed; the estimator is re-initializing
                  ///< (`state` is the last good estimate, or not meaningful)
};

STAGVIO_EXPORT const char* toString(EstimatorStatus status);

/// Why a frame is degraded, restarted or lost (kNone: nominal). The
/// failure kinds (kTooFewFeatures .. kImuRotationDeviation) are the health
/// monitor's; kImuOnly, kImuGap, kImuGapUnbridged and kLost describe frames that are not a
/// failure of their own.
enum class EstimatorReason {
  kNone,
  kTooFewFeatures,         ///< no visual support for max_imu_only_s
  kSolverFailure,          ///< solution not usable or cost not finite
  kNonFinite,              ///< state not finite
  kSpeed,                  ///< > max_speed_mps
  kAccelBias,              ///< > max_accel_bias
  kGyroBias,               ///< > max_gyro_bias
  kPositionJump,           ///< from the previous frame
  kRotationJump,           ///< from the previous frame
  kImuPositionDeviation,   ///< from the IMU prediction
  kImuRotationDeviation,   ///< from the IMU prediction
  kImuOnly,                ///< tracked on the IMU alone (visual outage)
  kImuGap,                 ///< the IMU has a gap in this frame's interval (bridged by vision)
  kLost,                   ///< waiting for a new initialization after a loss
  kImuGapUnbridged,        ///< an IMU gap without visual support: the state is the gap model's prediction
};
/// Snake-case token ("none", "too_few_features", "imu_gap", ...), the form
/// written to diagnostics.csv and summary.json.
STAGVIO_EXPORT const char* toString(EstimatorReason reason);

/// How well the data constrain the newest state (StateUncertainty).
enum class Observability {
  kUnknown,    ///< no covariance on this frame (StateUncertainty::valid false)
  kGood,       ///< within every bound the estimator documents
  kWeakScale,  ///< the relative scale std is above the estimator's bound
  kWeakYaw,    ///< the yaw std is above the bound (the scale is within its own)
};
/// Snake-case token ("unknown", "good", "weak_scale", "weak_yaw").
STAGVIO_EXPORT const char* toString(Observability observability);

/// How sure the estimator is of the newest state: its marginal covariance
/// given everything the estimator keeps (window and prior), and figures
/// derived from it. An estimator that computes none leaves `valid` false.
struct StateUncertainty {
  bool valid = false;
  /// Covariance of the error of the newest state, 15 x 15, in the order
  /// [dp, dtheta, dv, db_a, db_g]: p_world = p^ + dp, R_world_body =
  /// Exp(dtheta) R^ (dtheta about the world axes, as nav_msgs/Odometry's
  /// pose covariance), v_world = v^ + dv, biases additive. Units m, rad,
  /// m/s, m/s^2, rad/s. The world frame's position and yaw are held by the
  /// first frame's prior, so position and yaw variances grow with the
  /// distance and time since it (an estimator documents what it adds to
  /// its own information, e.g. a drift term).
  Eigen::Matrix<double, 15, 15> covariance = Eigen::Matrix<double, 15, 15>::Zero();
  Eigen::Matrix<double, 6, 6> poseCovariance() const { return covariance.topLeftCorner<6, 6>(); }
  Eigen::Matrix3d positionCovariance() const { return covariance.topLeftCorner<3, 3>(); }
  Eigen::Matrix3d velocityCovariance() const { return covariance.block<3, 3>(6, 6); }
  /// sqrt(trace) of the position covariance, m.
  double position_std_m = 0.0;
  /// Path length since the segment's first frame, m (what a drift term
  /// grows with).
  double path_length_m = 0.0;
  /// Std of the rotation about the world's vertical, rad.
  double yaw_std_rad = 0.0;
  /// Relative std of the metric scale: of the translation from the oldest
  /// state the estimator keeps to the newest, along that translation,
  /// divided by its length (0.01: the scale is known to 1 %). NaN when the
  /// translation is too short to tell (scale_baseline_m below the
  /// estimator's bound).
  double scale_std = 0.0;
  /// That translation (world frame, m), its length, and the stamp of the
  /// state it starts from (so a host with ground truth can check it).
  Eigen::Vector3d scale_baseline = Eigen::Vector3d::Zero();
  double scale_baseline_m = 0.0;
  Timestamp scale_baseline_start = 0;
  Observability observability = Observability::kUnknown;
};

struct EstimatorOutput {
  EstimatorStatus status = EstimatorStatus::kInitializing;
  NavState state;       ///< at the frame's stamp
  std::string message;  ///< why it is not tracking, when it is not (or a degraded/restart note)
  /// Trajectory segment: 0 for the first initialization, incremented at each
  /// restart (an estimator that never restarts keeps 0). Poses of one
  /// segment are consistent; an estimator documents how segments join.
  int segment = 0;
  /// Why the frame is degraded, restarted or lost; kNone when nominal.
  EstimatorReason reason_code = EstimatorReason::kNone;
  /// toString(reason_code), "" for kNone (the token for CSV/JSON).
  std::string reason;
  /// How sure the estimate is (valid on the frames the estimator solved or
  /// initialized, when it computes one).
  StateUncertainty uncertainty;
};

/// What the initialization did (IEstimator::report()).
/// What a visual-inertial initialization found (the initializer's result
/// and InitializationReport share it).
struct VisualInertialFigures {
  /// Metric scale of the SfM (1 for the closed form), gravity in the SfM
  /// reference camera frame and the magnitude of its unconstrained estimate.
  double scale = 0.0;
  Eigen::Vector3d gravity_c0 = Eigen::Vector3d::Zero();
  double free_gravity_norm = 0.0;
  double sfm_parallax_px = 0.0;
  /// The scale's marginal std / scale at acceptance, and the accelerometer
  /// bias estimated with the alignment (m/s^2, its component along gravity;
  /// docs/initialization.md).
  double relative_scale_std = 0.0;
  Eigen::Vector3d bias_accel = Eigen::Vector3d::Zero();
  /// Gyro bias found, rad/s (also by the still start).
  Eigen::Vector3d bias_gyro = Eigen::Vector3d::Zero();
};

/// How the estimator initialized. The VisualInertialFigures are set by a
/// visual-inertial initialization; of them the still start sets bias_gyro.
struct InitializationReport : VisualInertialFigures {
  bool initialized = false;
  /// "", "external", "stationary" or "visual_inertial".
  std::string method;
  /// Frames on which an initialization was attempted since the last
  /// (re)start of the initialization (reset, setInitialState, a loss).
  int attempts = 0;
  /// Of them, visual-inertial attempts that ran the SfM / alignment (the
  /// others were refused before it, or waited for
  /// InitializationOptions::vi_retry_interval_s after a refusal).
  int vi_alignments = 0;
  /// The last refusal, "" after a success.
  std::string last_refusal;
  Timestamp stamp = 0;  ///< frame at which it succeeded
  int frames = 0;       ///< window frames initialized
};

/// Failure and recovery bookkeeping since construction (or reset()). Times
/// follow OpenLORIS-Scene's convention: the interval from a frame to the
/// next processed one counts with the first frame's status.
struct BackendRecoveryStats {
  int segments = 0;          ///< segments started (the first initialization included)
  int warm_restarts = 0;
  int cold_restarts = 0;     ///< losses (kLost)
  int imu_only_frames = 0;   ///< tracked without visual support
  int imu_gap_frames = 0;    ///< frames whose IMU interval had a gap (EstimatorReason::kImuGap)
  int imu_rejected = 0;      ///< samples refused by addImu (out of range, order, non-finite)
  int wheel_speed_frames = 0;  ///< frames that got a wheel-speed factor (addWheelSpeed)
  /// Solves cut by the wall-clock budget (BackendSolverOptions::max_solver_time_s
  /// > 0 only); every cut one makes the run depend on the machine's load.
  int solves_time_limited = 0;
  int solves = 0;  ///< sliding-window solves (Ceres runs)
  /// Solves that iterated but had every step rejected (BackendSolverReport::stalled).
  int solves_stalled = 0;
  double time_initializing_s = 0.0;  ///< before the first initialization, s
  double time_tracking_s = 0.0;      ///< IMU-only frames included, s
  double time_imu_only_s = 0.0;      ///< part of time_tracking_s, s
  double time_lost_s = 0.0;          ///< from a loss to the next initialization, s
  double max_imu_gap_s = 0.0;        ///< longest IMU gap seen in a frame interval, s
  EstimatorReason last_failure = EstimatorReason::kNone;
  std::string last_failure_message;
};

/// What a host may show of an estimator (IEstimator::report()).
struct EstimatorReport {
  InitializationReport initialization;
  BackendRecoveryStats recovery;
};

/// Contract:
/// - `addImu` receives samples in strictly increasing stamp order with
///   finite values (the Pipeline checks this before forwarding); it returns
///   a non-OK status, and ignores the sample, otherwise.
/// - `addFrame` is called with the features of a frame whose stamp is after
///   every earlier frame; IMU samples up to at least that stamp should have
///   been added (an estimator extrapolates or waits as it documents).
class STAGVIO_EXPORT IEstimator {
 public:
  virtual ~IEstimator();
  virtual Status addImu(const ImuSample& sample) = 0;
  virtual EstimatorOutput addFrame(Timestamp stamp, const Features& features) = 0;
  virtual void reset() = 0;
  virtual std::string name() const = 0;
  /// Starts (or restarts) from `state` at the first frame with stamp >=
  /// state.stamp (0: the next frame). InvalidArgument for non-finite values;
  /// the default (an estimator that cannot take one) FailedPrecondition.
  virtual Status setInitialState(const NavState& state);
  /// An optional wheel-odometry speed (core/wheel_speed.hpp), stamps in the
  /// IMU clock, strictly increasing and checked as the Pipeline does. An
  /// estimator that uses it documents how; the default (one that cannot)
  /// returns FailedPrecondition naming the estimator, so a host never feeds
  /// a sensor that is silently dropped.
  virtual Status addWheelSpeed(const WheelSpeedSample& sample);
  /// Initialization and health since construction or reset() (the default:
  /// an empty report).
  virtual EstimatorReport report() const;
};

}  // namespace stagvio::estimation
