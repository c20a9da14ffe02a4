#include "stagvio/estimation/sliding_window_estimator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "estimation/ceres_adapters.hpp"
#include "estimation/sliding_window/calibration.hpp"
#include "estimation/sliding_window/health_monitor.hpp"
#include "estimation/sliding_window/imu_propagator.hpp"
#include "estimation/sliding_window/initializer.hpp"
#include "estimation/sliding_window/keyframe_policy.hpp"
#include "estimation/sliding_window/problem.hpp"
#include "estimation/sliding_window/recovery.hpp"
#include "estimation/sliding_window/triangulation.hpp"
#include "estimation/sliding_window/uncertainty.hpp"
#include "estimation/sliding_window/wheel_speed.hpp"
#include "estimation/sliding_window/window.hpp"
#include "internal/validation.hpp"

namespace stagvio::estimation {

using Eigen::Quaterniond;
using Eigen::Vector3d;
using sw::Failure;
using sw::Frame;
using sw::setReason;

Status BackendSolverOptions::validate() const {
  return validateOptions(*this, "stagvio.estimator.sliding_window.solver");
}

Status SlidingWindowEstimatorOptions::validate() const {
  return validateOptions(*this, "stagvio.estimator.sliding_window");
}

Status InitializationOptions::validate() const {
  return validateOptions(*this, "stagvio.estimator.sliding_window.initialization");
}

Status UncertaintyOptions::validate() const {
  return validateOptions(*this, "stagvio.estimator.sliding_window.uncertainty");
}

Status WheelSpeedOptions::validate() const {
  return validateOptions(*this, "stagvio.estimator.sliding_window.wheel_speed");
}

/// The estimator's state and its orchestration: the components
/// (estimation/sliding_window/*.hpp) hold the window, the IMU, the problem,
/// the keyframe and marginalization policy, the initializers, the health
/// checks and the recovery; this strings them together per frame.
struct SlidingWindowEstimator::Impl {
  SlidingWindowEstimatorOptions opt;
  sw::ImuPropagator imu;  ///< IMU buffer and pre-integration
  Pose3 T_body_cam_configured;
  sw::Window w;           ///< frames, landmarks, extrinsic and td blocks
  sw::Calibration calib;  ///< online calibration priors and gates
  sw::WheelSpeedBuffer wheel;  ///< wheel speeds (addWheelSpeed), while they are needed
  bool has_last_wheel = false;
  Timestamp last_wheel_stamp = 0;

  bool has_last_imu = false;
  ImuSample last_imu;

  std::optional<NavState> pending_initial;
  bool initialized = false;
  std::unique_ptr<PriorFactor> prior;
  BackendSolverReport report;
  InitializationReport init_report;
  sw::StillStart still;  ///< still start and still hold
  std::string message = "waiting for an initial state or a still start";
  PoseManifold pose_manifold;

  // Failure detection and recovery (see the header's "Health and recovery").
  BackendRecoveryStats rstats;
  sw::Recovery rec;        ///< segments, last good state, restart bookkeeping
  double gap_run_s = 0.0;  ///< IMU gap time of the current run of gap frames
  /// The path since the window was (re)started, for the drift term of the
  /// uncertainty (UncertaintyOptions::drift_per_meter).
  struct SegmentPath {
    bool started = false;
    Vector3d last = Vector3d::Zero();
    double length_m = 0.0;
  } path;

  Impl(const SlidingWindowEstimatorOptions& o, const ImuNoiseOptions& n, const Pose3& T_bc)
      : opt(o),
        imu(n, o.max_imu_gap_s, o.imu_gap_accel_sigma, o.imu_gap_gyro_sigma),
        T_body_cam_configured(T_bc),
        w(o.min_depth_m, o.max_depth_m, o.estimate_anchor_bearing) {
    throwIfError(opt.validate());
    throwIfError(imu.noise.validate());
    if (!T_bc.allFinite()) throw InvalidArgumentError("SlidingWindowEstimator: T_body_cam must be finite");
    poseToArray(T_bc, w.extrinsic);
    w.td[0] = opt.td_s;
    // Calibration priors on the configured values (tangent [dp, dtheta]).
    calib.makePriors(w, opt);
  }

  void clearWindow() {
    w.clear();
    path = SegmentPath();
    prior.reset();
    initialized = false;
    // The prior that carried the calibration information is gone: gate again.
    calib.resetGates();
    // Initialization starts over (re-entrant after a loss or a new state).
    init_report = InitializationReport();
    still.holding_still = false;
  }

  void trimImu(Timestamp keep_from) {
    // Keep one sample at or before keep_from for interpolation, and enough
    // for the still-start alignment while not initialized.
    // After a cold restart, also the IMU since the lost segment's last good
    // state, to propagate it for the next segment's alignment.
    if (rec.restart_anchor && toSeconds(keep_from - rec.restart_anchor->stamp) <= opt.max_imu_only_s) {
      keep_from = std::min(keep_from, rec.restart_anchor->stamp);
    }
    const std::size_t min_keep = initialized ? 2 : static_cast<std::size_t>(opt.initialization.alignment_samples) + 1;
    imu.trim(keep_from, min_keep);
  }

  /// Starts the window at a single frame at `stamp` holding `s`, with the
  /// prior `frame_prior` builds for it, and the frame's observations.
  template <typename MakePrior>
  void startWindowAt(Timestamp stamp, const NavState& s, const Features& features, MakePrior frame_prior) {
    auto f = w.makeFrame(stamp, s);
    prior = frame_prior(*f);
    w.frames.push_back(std::move(f));
    w.addObservations(*w.frames.back(), features);
  }

  /// The prior of a still frame (InitializationOptions::still_prior_couples_tilt_and_bias).
  std::unique_ptr<PriorFactor> stillOrFramePrior(Frame& f) const {
    if (opt.initialization.still_prior_couples_tilt_and_bias) return sw::stillPrior(f, opt, imu.noise.g_norm);
    return sw::framePrior(f, opt, 1.0, false);
  }

  /// Restarts the window at the new frame with the held still state.
  void holdStill(Timestamp stamp, const Features& features) {
    NavState s = w.frames.back()->state();
    s.stamp = stamp;
    s.v_world.setZero();
    w.clear();
    startWindowAt(stamp, s, features, [&](Frame& f) { return stillOrFramePrior(f); });
    // Stillness was confirmed by the features too: the hold has visual
    // support, so a long wait does not count as an IMU-only outage.
    rec.last_visual_stamp = stamp;
    trimImu(stamp - fromSeconds(opt.initialization.still_hold_window_s));  // the hold's IMU means look back so far
  }

  /// Handles `failure` detected on the frame at `stamp`: a warm restart
  /// (kTracking) when allowed and the propagated last good state is
  /// plausible, else a cold restart (kLost).
  EstimatorOutput recover(Timestamp stamp, const Features& features, const Failure& failure) {
    EstimatorOutput out;
    setReason(&out, failure.kind);
    report.failure = failure.kind;
    rstats.last_failure = failure.kind;
    rstats.last_failure_message = failure.message;
    NavState s;
    const std::string why_not_warm = rec.whyNotWarm(failure, stamp, imu, opt, &s);
    if (why_not_warm.empty()) {
      clearWindow();
      rec.beginSegment(s, /*explicit_state=*/true, imu, opt, &rstats);  // already in this world frame
      startWindowAt(stamp, s, features,
                    [&](Frame& f) { return sw::framePrior(f, opt, opt.restart_sigma_scale, false); });
      initialized = true;
      ++rec.warm_restarts_in_row;
      ++rstats.warm_restarts;
      trimImu(stamp);
      out.status = EstimatorStatus::kTracking;
      out.state = w.frames.back()->state();
      fillUncertainty(&out);
      out.message = "warm restart after " + failure.message + "; segment " + std::to_string(rec.segment);
      rstats.last_failure_message = out.message;
      return out;
    }
    rec.restart_anchor = rec.last_good;
    clearWindow();
    rec.lost = true;
    rec.warm_restarts_in_row = 0;
    ++rstats.cold_restarts;
    out.status = EstimatorStatus::kLost;
    if (rec.last_good) out.state = *rec.last_good;
    out.state.stamp = rec.last_good ? rec.last_good->stamp : stamp;
    out.message = "lost: " + failure.message + "; " + why_not_warm + "; waiting for a new initialization";
    message = out.message;
    rstats.last_failure_message = out.message;
    return out;
  }

  /// addFrame plus the segment, status and time bookkeeping.
  EstimatorOutput process(Timestamp stamp, const Features& features) {
    const bool advances = !rec.has_accounted || stamp > rec.accounted_stamp;
    EstimatorOutput out = addFrame(stamp, features);
    if (!advances) {
      out.segment = std::max(rec.segment, 0);
      return out;
    }
    if (out.status == EstimatorStatus::kInitializing && rec.lost) {
      out.status = EstimatorStatus::kLost;
      setReason(&out, EstimatorReason::kLost);
    }
    const bool imu_only =
        out.reason_code == EstimatorReason::kImuOnly || out.reason_code == EstimatorReason::kImuGapUnbridged;
    rec.account(stamp, out, imu_only, opt, &rstats);
    out.segment = std::max(rec.segment, 0);
    return out;
  }

  /// Marginalizes the oldest frame when the second-newest is a keyframe,
  /// else drops the second-newest (the window is over window_size frames).
  void slideWindow(bool keyframe) {
    if (keyframe) {
      sw::marginalizeOldest(w, calib, opt, &prior, &report, &message);
    } else {
      sw::dropSecondNewest(w, calib, opt, &prior, &report);
    }
  }

  /// Starts the window at the newest frame from a single state.
  void startFrom(const NavState& initial, Timestamp stamp, const Features& features, const char* method,
                 bool still_start = false) {
    // A new segment: after a loss a still start is aligned to the lost one;
    // an explicit setInitialState is taken as given.
    const NavState s = rec.beginSegment(initial, /*explicit_state=*/pending_initial.has_value(), imu, opt, &rstats);
    const int attempts = init_report.attempts, vi_alignments = init_report.vi_alignments;
    clearWindow();
    init_report.attempts = attempts;
    init_report.vi_alignments = vi_alignments;
    startWindowAt(stamp, s, features, [&](Frame& f) {
      return still_start ? stillOrFramePrior(f) : sw::framePrior(f, opt, 1.0, false);
    });
    pending_initial.reset();
    initialized = true;
    message.clear();
    trimImu(stamp);
    init_report.initialized = true;
    init_report.method = method;
    init_report.last_refusal.clear();
    init_report.stamp = stamp;
    init_report.frames = 1;
    init_report.bias_gyro = s.bias_gyro;
  }

  EstimatorOutput initializingFrame(Timestamp stamp, const Features& features) {
    using Mode = InitializationOptions::Mode;
    const Mode mode = opt.initialization.mode;
    auto& window = w.frames;
    EstimatorOutput out;
    out.state.stamp = stamp;
    out.status = EstimatorStatus::kInitializing;
    if (pending_initial || mode == Mode::kExternal) {
      NavState s;
      if (!sw::initialStateAt(pending_initial, imu, stamp, &s, &message)) {
        out.message = message;
        init_report.last_refusal = message;
        return out;
      }
      startFrom(s, stamp, features, "external");
      out.status = EstimatorStatus::kTracking;
      out.state = window.back()->state();
      fillUncertainty(&out);
      return out;
    }
    if (!window.empty() && stamp <= window.back()->stamp) {
      out.message = "frame stamp is not after the previous frame's; ignored";
      return out;
    }
    const int gap_frames_before = rstats.imu_gap_frames;
    sw::bufferFrame(w, imu, stamp, features, &gap_run_s, &rstats);
    const bool buffer_gap = rstats.imu_gap_frames > gap_frames_before;
    if (window.empty() || window.back()->stamp != stamp) {
      out.message = message = "waiting for IMU samples";
      init_report.last_refusal = message;
      return out;
    }
    ++init_report.attempts;
    std::string reasons;
    if (mode == Mode::kAuto || mode == Mode::kStationary) {
      NavState s;
      attachWheel();
      if (still.tryStationary(imu.imu_buffer, w, opt, stamp, &s, &message)) {
        startFrom(s, stamp, features, "stationary", /*still_start=*/true);
        still.holding_still = opt.initialization.hold_while_still;
        still.still_reference.clear();
        for (const Feature& ft : features)
          if (ft.normalized.allFinite()) still.still_reference[ft.id] = ft.normalized;
        out.status = EstimatorStatus::kTracking;
        out.state = window.back()->state();
        fillUncertainty(&out);
        return out;
      }
      reasons = message;
    }
    if (mode == Mode::kAuto || mode == Mode::kVisualInertial) {
      attachWheel();
      if (sw::tryVisualInertial(w, opt, imu.noise.g_norm, &init_report, &message)) {
        prior = sw::framePrior(*window.front(), opt, 1.0, true);
        initialized = true;
        // Refine the coarse alignment (scale, tilt, velocities, accel bias)
        // with a longer visual-inertial solve over the whole window.
        const BackendSolverOptions solver = opt.solver;
        opt.solver.max_iterations = opt.initialization.vi_refine_iterations;
        if (opt.solver.max_solver_time_s > 0.0) opt.solver.max_solver_time_s = std::max(opt.solver.max_solver_time_s, 1.0);
        for (int k = 0; k < opt.initialization.vi_refine_solves; ++k) {
          sw::triangulate(w);
          solve();
          removeOutliers();
          repropagateIfNeeded();
        }
        opt.solver = solver;
        // The refined newest state must be plausible (a large move since the
        // oldest buffered frame is expected here, so no jump test).
        Failure vf = sw::stateFailure(window.back()->state(), opt);
        if (!vf && !report.usable) {
          vf.kind = BackendFailure::kSolverFailure;
          vf.message = "solver: " + report.termination;
        }
        const std::string reason = vf.message;
        if (!vf) {
          // A new segment; after a loss its world frame is aligned to the
          // lost one at the oldest buffered frame (the gauge prior moves too).
          rec.beginSegment(window.front()->state(), /*explicit_state=*/false, imu, opt, &rstats);
          for (auto& fr : window) fr->setState(rec.toSegmentWorld(fr->state()));
          prior = sw::framePrior(*window.front(), opt, 1.0, true);
          message.clear();
          init_report.initialized = true;
          init_report.method = "visual_inertial";
          init_report.last_refusal.clear();
          init_report.stamp = stamp;
          init_report.frames = static_cast<int>(window.size());
          out.status = EstimatorStatus::kTracking;
          out.state = window.back()->state();
          fillUncertainty(&out);
          if (static_cast<int>(window.size()) > opt.window_size) {
            slideWindow(sw::secondNewestIsKeyframe(w, opt, opt.min_tracked_features));
          }
          trimImu(window.back()->stamp);
          return out;
        }
        clearWindow();
        message = "visual-inertial refused: the first solve diverged (" + reason + ")";
      }
      reasons += (reasons.empty() ? "" : "; ") + message;
    }
    sw::slideBuffer(w, calib, opt, &prior, &report);
    if (buffer_gap) {
      // Named, so a gap during initialization is visible in diagnostics.
      std::ostringstream os;
      os << "IMU gap (" << gap_run_s << " s in a row > max_imu_gap_s " << opt.max_imu_gap_s
         << "): the initialization buffer restarts at this frame; " << reasons;
      reasons = os.str();
      setReason(&out, EstimatorReason::kImuGap);
    }
    out.message = message = reasons;
    init_report.last_refusal = reasons;
    return out;
  }

  /// Wheel factors for the frames the buffer covers now; drops the samples
  /// the window no longer needs.
  void attachWheel() {
    if (wheel.empty()) return;
    sw::attachWheelSpeeds(w, wheel, opt.wheel_speed, &rstats);
    if (!w.frames.empty()) wheel.trimBefore(w.frames.front()->stamp);
  }

  void solve() {
    attachWheel();
    sw::solve(w, calib, prior.get(), opt, &pose_manifold, &report, &rstats);
  }

  void removeOutliers() {
    report.outliers_removed = sw::removeOutliers(w, opt.focal_length_px, opt.outlier_reprojection_px);
  }

  void repropagateIfNeeded() { report.repropagated = sw::repropagateIfNeeded(w, opt); }

  /// out->uncertainty for the window's newest frame (UncertaintyOptions).
  void fillUncertainty(EstimatorOutput* out) {
    if (!opt.uncertainty.enabled) return;
    const auto t0 = std::chrono::steady_clock::now();
    const Vector3d p = Eigen::Map<const Vector3d>(w.frames.back()->pose);
    if (path.started) path.length_m += (p - path.last).norm();
    path.started = true;
    path.last = p;
    (void)sw::newestUncertainty(w, calib, prior.get(), opt, path.length_m, &out->uncertainty);
    report.uncertainty_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  // --------------------------------------------------------------- frame --
  EstimatorOutput addFrame(Timestamp camera_stamp, const Features& features) {
    auto& window = w.frames;
    // The frame's instant in the IMU clock, with the current td estimate
    // (t_imu = t_cam + td); later td changes are absorbed by the
    // velocity-compensated factors, as in Qin & Shen 2018.
    const Duration td_shift = fromSeconds(w.td[0]);
    const Timestamp stamp = camera_stamp + td_shift;
    EstimatorOutput out;
    out.state.stamp = stamp;
    report = BackendSolverReport();
    calib.fillReport(w, &report);
    if (initialized && stamp <= window.back()->stamp) {
      out.status = EstimatorStatus::kTracking;
      out.state = window.back()->state();
      out.message = "frame stamp is not after the previous frame's; ignored";
      return out;
    }
    if (!initialized) return initializingFrame(stamp, features);
    if (still.holding_still) {
      if (still.stillSince(imu.imu_buffer, opt, window.back()->stamp, stamp, features)) {
        holdStill(stamp, features);
        out.status = EstimatorStatus::kTracking;
        out.state = window.back()->state();
        fillUncertainty(&out);
        out.message = "still: state held (zero velocity)";
        return out;
      }
      still.holding_still = false;  // motion: the window starts from the last still frame
    }

    Frame& prev = *window.back();
    const Quaterniond q_prev = poseFromArray(prev.pose).rotation();
    const Vector3d v_prev = prev.state().v_world;
    auto pre = imu.preintegrate(prev.stamp, stamp, prev.ba(), prev.bg(), &q_prev, &v_prev);
    if (!pre) {
      out.status = EstimatorStatus::kTracking;
      out.state = prev.state();
      out.message = "no IMU samples to propagate to this frame; ignored";
      return out;
    }
    auto f = w.makeFrame(stamp, sw::predictState(*pre, prev.state(), stamp));
    const NavState previous = prev.state();
    const NavState predicted = f->state();
    const bool imu_gap = sw::noteImuGap(*pre, &gap_run_s, &rstats);
    f->preintegration = std::move(pre);
    f->imu_factor = std::make_unique<ImuFactor>(f->preintegration.get());
    window.push_back(std::move(f));
    const int tracked = w.addObservations(*window.back(), features);
    const bool keyframe = sw::secondNewestIsKeyframe(w, opt, tracked);
    report.second_newest_keyframe = keyframe;

    sw::triangulate(w);
    calib.updateGates(w, opt, &report);
    solve();
    removeOutliers();
    if (!report.usable && sw::windowFinite(w)) {
      // Typically a point behind a camera at the start (nothing was
      // changed): removeOutliers dropped it, so solve once more.
      const int removed = report.outliers_removed;
      solve();
      removeOutliers();
      report.outliers_removed += removed;
    }
    repropagateIfNeeded();

    report.tracked_features = tracked;
    if (tracked >= opt.min_visual_features) rec.last_visual_stamp = stamp;
    const double imu_only_s = toSeconds(stamp - rec.last_visual_stamp);
    sw::ImuDeviation dev{report.imu_position_deviation_m, report.imu_rotation_deviation_rad};
    Failure failure = sw::divergence(opt, report, window.back()->state(), previous, predicted, imu_gap, &dev);
    report.imu_position_deviation_m = dev.position_m;
    report.imu_rotation_deviation_rad = dev.rotation_rad;
    if (!failure) failure = sw::visualOutage(opt, imu_only_s);
    if (failure) return recover(stamp, features, failure);
    out.status = EstimatorStatus::kTracking;
    out.state = window.back()->state();
    fillUncertainty(&out);
    if (imu_gap) {
      // Without visual support nothing measured the motion over the gap:
      // the state is the gap model's prediction (counted as IMU-only time).
      const bool bridged = tracked >= opt.min_visual_features;
      std::ostringstream os;
      os << "IMU gap in the frame interval (" << sw::frameGapS(*window.back()) << " s without samples > max_imu_gap_s "
         << opt.max_imu_gap_s << ", " << gap_run_s << " s in a row): ";
      if (bridged) {
        os << "bridged by vision";
      } else {
        os << "unbridged (" << tracked << " tracked features < min_visual_features " << opt.min_visual_features
           << "), the gap model's prediction for " << imu_only_s << " s of max_imu_only_s " << opt.max_imu_only_s;
      }
      out.message = os.str();
      setReason(&out, bridged ? EstimatorReason::kImuGap : EstimatorReason::kImuGapUnbridged);
    } else if (tracked < opt.min_visual_features) {
      std::ostringstream os;
      os << "degraded: IMU-only (" << tracked << " tracked features < min_visual_features "
         << opt.min_visual_features << ") for " << imu_only_s << " s of max_imu_only_s " << opt.max_imu_only_s;
      out.message = os.str();
      setReason(&out, EstimatorReason::kImuOnly);
    }

    if (static_cast<int>(window.size()) > opt.window_size) slideWindow(keyframe);
    trimImu(window.back()->stamp);
    return out;
  }
};

SlidingWindowEstimator::SlidingWindowEstimator(const SlidingWindowEstimatorOptions& options,
                                               const ImuNoiseOptions& imu, const Pose3& T_body_cam)
    : impl_(std::make_unique<Impl>(options, imu, T_body_cam)) {}

SlidingWindowEstimator::SlidingWindowEstimator(const SlidingWindowEstimatorOptions& options,
                                               const ImuNoiseOptions& imu, const Pose3& T_body_cam,
                                               const Pose3& T_body_cam1)
    : impl_(std::make_unique<Impl>(options, imu, T_body_cam)) {
  if (!T_body_cam1.allFinite()) throw InvalidArgumentError("SlidingWindowEstimator: T_body_cam1 must be finite");
  const Pose3 T_cam1_cam0 = T_body_cam1.inverse() * T_body_cam;
  if (!(T_cam1_cam0.translation().norm() >= 1e-3)) {
    throw InvalidArgumentError("SlidingWindowEstimator: the stereo baseline |T_body_cam1 - T_body_cam| is below 1 mm");
  }
  impl_->w.stereo = true;
  impl_->w.T_cam1_cam0 = T_cam1_cam0;
}

SlidingWindowEstimator::~SlidingWindowEstimator() = default;

Status SlidingWindowEstimator::addImu(const ImuSample& sample) {
  Impl& d = *impl_;
  Status s = checkImuSample(sample, d.has_last_imu, d.last_imu.stamp);
  if (s.ok() && (sample.accel.cwiseAbs().maxCoeff() > d.opt.max_accel_mps2 ||
                 sample.gyro.cwiseAbs().maxCoeff() > d.opt.max_gyro_rps)) {
    std::ostringstream os;
    os << "IMU sample at t=" << sample.stamp << " ns is beyond the sensor range (|accel| max "
       << sample.accel.cwiseAbs().maxCoeff() << " m/s^2, max_accel_mps2 " << d.opt.max_accel_mps2 << "; |gyro| max "
       << sample.gyro.cwiseAbs().maxCoeff() << " rad/s, max_gyro_rps " << d.opt.max_gyro_rps << "); rejected";
    s = Status::InvalidArgument(os.str());
  }
  if (!s.ok()) {
    ++d.rstats.imu_rejected;
    return s;
  }
  d.imu.imu_buffer.push_back(sample);
  d.last_imu = sample;
  d.has_last_imu = true;
  if (!d.initialized) d.trimImu(d.w.frames.empty() ? sample.stamp : d.w.frames.back()->stamp);
  return Status::Ok();
}

Status SlidingWindowEstimator::addWheelSpeed(const WheelSpeedSample& sample) {
  Impl& d = *impl_;
  if (Status s = checkWheelSpeedSample(sample, d.has_last_wheel, d.last_wheel_stamp); !s.ok()) return s;
  d.wheel.add(sample);
  d.has_last_wheel = true;
  d.last_wheel_stamp = sample.stamp;
  // Keep only what a frame can still use: samples from the oldest frame on
  // (or, without frames, from max_gap_s before this one). Bounded also
  // where no solve runs (a still hold, frames waiting for the IMU).
  d.wheel.trimBefore(d.w.frames.empty() ? sample.stamp - fromSeconds(d.opt.wheel_speed.max_gap_s)
                                        : d.w.frames.front()->stamp);
  return Status::Ok();
}

EstimatorOutput SlidingWindowEstimator::addFrame(Timestamp stamp, const Features& features) {
  return impl_->process(stamp, features);
}

void SlidingWindowEstimator::reset() {
  Impl& d = *impl_;
  d.clearWindow();
  d.imu.imu_buffer.clear();
  d.has_last_imu = false;
  d.wheel.clear();
  d.has_last_wheel = false;
  d.pending_initial.reset();
  d.report = BackendSolverReport();
  d.init_report = InitializationReport();
  poseToArray(d.T_body_cam_configured, d.w.extrinsic);
  d.w.td[0] = d.opt.td_s;
  d.message = "waiting for an initial state or a still start";
  d.rstats = BackendRecoveryStats();
  d.gap_run_s = 0.0;
  d.rec.segment = -1;
  d.rec.last_good.reset();
  d.rec.restart_anchor.reset();
  d.rec.lost = false;
  d.rec.warm_restarts_in_row = 0;
  d.rec.frames_since_restart = 0;
  d.rec.has_accounted = false;
}

Status SlidingWindowEstimator::setInitialState(const NavState& state) {
  if (!state.T_world_body.allFinite() || !state.v_world.allFinite() || !state.bias_accel.allFinite() ||
      !state.bias_gyro.allFinite()) {
    return Status::InvalidArgument("SlidingWindowEstimator::setInitialState: state has a non-finite value");
  }
  impl_->clearWindow();
  impl_->pending_initial = state;
  return Status::Ok();
}

std::vector<NavState> SlidingWindowEstimator::windowStates() const {
  std::vector<NavState> out;
  for (const auto& f : impl_->w.frames) out.push_back(f->state());
  return out;
}

std::vector<BackendLandmark> SlidingWindowEstimator::landmarks() const {
  std::vector<BackendLandmark> out;
  const sw::Window& w = impl_->w;
  for (const auto& [id, l] : w.landmarks) {
    if (!w.usable(l)) continue;
    BackendLandmark b;
    b.id = id;
    b.p_world = w.worldPoint(l);
    b.observations = static_cast<int>(l.obs.size());
    b.anchor_stamp = w.frameOf(l.obs[0].frame_id).stamp;
    out.push_back(b);
  }
  return out;
}

EstimatorReport SlidingWindowEstimator::report() const {
  EstimatorReport r;
  r.initialization = impl_->init_report;
  r.recovery = impl_->rstats;
  return r;
}

const BackendSolverReport& SlidingWindowEstimator::lastSolverReport() const { return impl_->report; }

const BackendRecoveryStats& SlidingWindowEstimator::recoveryStats() const { return impl_->rstats; }
const InitializationReport& SlidingWindowEstimator::lastInitializationReport() const { return impl_->init_report; }

Pose3 SlidingWindowEstimator::bodyTCam() const { return poseFromArray(impl_->w.extrinsic); }

bool SlidingWindowEstimator::isStereo() const { return impl_->w.stereo; }

double SlidingWindowEstimator::timeOffset() const { return impl_->w.td[0]; }

const SlidingWindowEstimatorOptions& SlidingWindowEstimator::options() const { return impl_->opt; }

}  // namespace stagvio::estimation
