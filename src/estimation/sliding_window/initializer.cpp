#include "estimation/sliding_window/initializer.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "estimation/sliding_window/health_monitor.hpp"
#include "estimation/sliding_window/keyframe_policy.hpp"
#include "estimation/static_alignment.hpp"
#include "estimation/triangulation.hpp"
#include "estimation/visual_inertial_initializer.hpp"

namespace stagvio::estimation::sw {

using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

double quantile(std::vector<double>* v, double q) {
  const std::size_t k =
      std::min(v->size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v->size()))) - 1);
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(k), v->end());
  return (*v)[k];
}

StaticEvidence staticEvidence(const Window& w, const Frame& a, const Frame& b,
                              const SlidingWindowEstimatorOptions& opt) {
  StaticEvidence e;
  std::vector<double> d;
  for (const auto& [id, l] : w.landmarks) {
    const auto [oa, ob] = observationsIn(l, a.id, b.id);
    if (ob == nullptr) continue;
    ++e.newest;
    if (oa == nullptr) continue;
    d.push_back((oa->m - ob->m).norm() * opt.focal_length_px);
  }
  e.common = static_cast<int>(d.size());
  if (!d.empty()) e.parallax_px = quantile(&d, opt.initialization.stationary_parallax_quantile);
  return e;
}

double bufferParallaxPx(const Window& w, const Frame& a, const Frame& b, double focal_length_px) {
  double sum = 0.0;
  int n = 0;
  for (const auto& [id, l] : w.landmarks) {
    const auto [oa, ob] = observationsIn(l, a.id, b.id);
    if (oa == nullptr || ob == nullptr) continue;
    sum += (oa->m - ob->m).norm();
    ++n;
  }
  return n > 0 ? sum / n * focal_length_px : 0.0;
}

namespace {

/// The camera's translation between frames a and b (a: older) from the
/// features whose cam1 depth z in b is below max_depth_m: without rotation
/// (at rest there is none; a rotation only inflates the figure) a point's
/// normalized displacement times z is m_b t_z - t_xy, linear in t; solved by
/// least squares, so that per-feature noise averages out.
struct MetricEvidence {
  int near = 0;  ///< features with a usable cam1 depth
  double translation_m = 0.0;
};
MetricEvidence metricEvidence(const Window& w, const Frame& a, const Frame& b, double max_depth_m) {
  const Pose3 T_cam0_cam1 = w.T_cam1_cam0.inverse();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  Vector3d g = Vector3d::Zero();
  MetricEvidence e;
  for (const auto& [id, l] : w.landmarks) {
    const auto [oa, ob] = observationsIn(l, a.id, b.id);
    if (oa == nullptr || ob == nullptr || !ob->has_cam1) continue;
    const double z = stereoDepth(ob->m, ob->m_cam1, T_cam0_cam1);
    if (!(z > 0.0) || z > max_depth_m) continue;
    Eigen::Matrix<double, 2, 3> J;
    J << -1.0, 0.0, ob->m.x(), 0.0, -1.0, ob->m.y();
    H += J.transpose() * J;
    g += J.transpose() * ((ob->m - oa->m) * z);
    ++e.near;
  }
  if (e.near >= 3) e.translation_m = H.ldlt().solve(g).norm();
  return e;
}

/// The still-start test over the last n IMU samples; on success `*stats`
/// holds their means. `metric`: the stereo rig's translation bound too.
bool stillOver(const std::deque<ImuSample>& imu_buffer, const Window& w, const SlidingWindowEstimatorOptions& opt,
               Timestamp stamp, std::size_t n, bool metric, StaticImuStats* stats, std::string* message) {
  const InitializationOptions& io = opt.initialization;
  const auto& window = w.frames;
  std::vector<const ImuSample*> s;
  for (const ImuSample& x : imu_buffer)
    if (x.stamp <= stamp) s.push_back(&x);
  if (s.size() < n) {
    std::ostringstream os;
    os << "still start: " << s.size() << " of " << n << " IMU samples";
    *message = os.str();
    return false;
  }
  if (window.size() < 2) {
    *message = "still start: waiting for a second frame to check the parallax";
    return false;
  }
  s.erase(s.begin(), s.end() - static_cast<std::ptrdiff_t>(n));
  // The wheels say the body moves: at constant velocity the IMU is as quiet
  // as at rest, so its evidence alone must not start still. Frames of the
  // IMU's still interval only (a vehicle that drove, then stopped, may).
  for (const auto& f : window) {
    if (f->stamp < s.front()->stamp || !f->wheel_factor) continue;
    if (f->wheel_factor->speed() > opt.wheel_speed.max_still_speed_mps) {
      std::ostringstream os;
      os << "still start: wheel speed " << f->wheel_factor->speed() << " m/s > max_still_speed_mps "
         << opt.wheel_speed.max_still_speed_mps << " during the still interval";
      *message = os.str();
      return false;
    }
  }
  *stats = staticImuStats(s);  // shared with StrapdownEstimator
  std::ostringstream os;
  if (stats->mean_accel.norm() < 1e-3) {
    // No specific force at all: not a platform at rest, a sensor reading zeros.
    os << "still start refused: the accelerometer reads " << stats->mean_accel.norm()
       << " m/s^2 (gravity is missing: a dead sensor or an IMU stream of zeros?)";
  } else if (stats->accel_norm_std > io.max_alignment_accel_std) {
    os << "still start refused: platform moving (accel norm std " << stats->accel_norm_std << " > "
       << io.max_alignment_accel_std << " m/s^2)";
  } else if (stats->gyro_std > io.max_alignment_gyro_std) {
    os << "still start refused: platform rotating (gyro std " << stats->gyro_std << " > " << io.max_alignment_gyro_std
       << " rad/s)";
  } else if (window.front()->stamp > s.front()->stamp) {
    // The visual evidence must cover the IMU's still interval.
    os << "still start: the buffered frames do not yet cover the IMU still interval";
  } else {
    // Evidence over the still interval, from the newest frame that opens it:
    // the buffer may be seconds older, and features seen that long ago are
    // mostly gone when traffic passes in front (masked, then re-detected
    // under new ids), though the platform has not moved.
    const Frame* ref = window.front().get();
    for (const auto& f : window)
      if (f->stamp <= s.front()->stamp) ref = f.get();
    const StaticEvidence e = staticEvidence(w, *ref, *window.back(), opt);
    if (e.common < io.min_static_features || e.common < io.min_static_fraction * static_cast<double>(e.newest)) {
      os << "still start refused: no visual evidence of rest (" << e.common << " of " << e.newest
         << " features tracked over the still interval; min_static_features " << io.min_static_features
         << ", min_static_fraction " << io.min_static_fraction << ")";
    } else if (e.parallax_px > io.max_stationary_parallax_px) {
      os << "still start refused: visual parallax " << e.parallax_px << " px (quantile "
         << io.stationary_parallax_quantile << ") > max_stationary_parallax_px " << io.max_stationary_parallax_px;
    } else if (metric) {
      const double max_depth = io.still_max_depth_baselines * w.T_cam1_cam0.translation().norm();
      const MetricEvidence m = metricEvidence(w, *ref, *window.back(), max_depth);
      if (m.near < io.min_static_features) {
        os << m.near << " features with a cam1 depth below " << max_depth << " m (min_static_features "
           << io.min_static_features << ")";
      } else if (!(m.translation_m <= io.max_still_translation_m)) {
        os << "translation " << m.translation_m << " m > max_still_translation_m " << io.max_still_translation_m;
      }
    }
  }
  *message = os.str();
  return message->empty();
}

}  // namespace

bool StillStart::tryStationary(const std::deque<ImuSample>& imu_buffer, const Window& w,
                               const SlidingWindowEstimatorOptions& opt, Timestamp stamp, NavState* state,
                               std::string* message) {
  const InitializationOptions& io = opt.initialization;
  StaticImuStats stats;
  bool still = false;
  if (w.stereo && io.stereo_alignment_samples < io.alignment_samples) {
    std::string metric_message;
    still = stillOver(imu_buffer, w, opt, stamp, static_cast<std::size_t>(io.stereo_alignment_samples), true, &stats,
                      &metric_message);
    if (!still) {
      still = stillOver(imu_buffer, w, opt, stamp, static_cast<std::size_t>(io.alignment_samples), false, &stats,
                        message);
      if (!still) {
        *message += " (stereo over " + std::to_string(io.stereo_alignment_samples) + " samples: " + metric_message + ")";
      }
    }
  } else {
    still = stillOver(imu_buffer, w, opt, stamp, static_cast<std::size_t>(io.alignment_samples), false, &stats, message);
  }
  if (!still) return false;
  *state = levelledState(stamp, stats);
  still_accel = stats.mean_accel;
  still_gyro = stats.mean_gyro;
  return true;
}

bool StillStart::stillSince(const std::deque<ImuSample>& imu_buffer, const SlidingWindowEstimatorOptions& opt,
                            Timestamp t0, Timestamp t1, const Features& features) const {
  const InitializationOptions& io = opt.initialization;
  Vector3d acc = Vector3d::Zero(), gyro = Vector3d::Zero();
  int n = 0;
  t0 = std::min(t0, t1 - fromSeconds(io.still_hold_window_s));  // vibration at rest averages out
  for (const ImuSample& x : imu_buffer) {
    if (x.stamp <= t0 || x.stamp > t1) continue;
    acc += x.accel;
    gyro += x.gyro;
    ++n;
  }
  if (n == 0) return false;
  if ((acc / n - still_accel).norm() > io.max_alignment_accel_std) return false;
  if ((gyro / n - still_gyro).norm() > io.max_alignment_gyro_std) return false;
  std::vector<double> d;
  for (const Feature& ft : features) {
    auto it = still_reference.find(ft.id);
    if (it == still_reference.end() || !ft.normalized.allFinite()) continue;
    d.push_back((ft.normalized - it->second).norm() * opt.focal_length_px);
  }
  // No (or too few) features seen since the still frame is no evidence of rest.
  if (static_cast<int>(d.size()) < io.min_static_features) return false;
  return quantile(&d, io.stationary_parallax_quantile) <= io.max_stationary_parallax_px;
}

bool initialStateAt(const std::optional<NavState>& pending, const ImuPropagator& imu, Timestamp stamp,
                    NavState* state, std::string* message) {
  if (pending) {
    NavState s = *pending;
    if (s.stamp == 0 || s.stamp == stamp) {
      s.stamp = stamp;
      *state = s;
      return true;
    }
    if (s.stamp > stamp) {
      *message = "waiting for the frame at the initial state's stamp";
      return false;
    }
    auto pre = imu.preintegrate(s.stamp, stamp, s.bias_accel, s.bias_gyro);
    if (!pre) {
      *message = "waiting for IMU samples to propagate the initial state";
      return false;
    }
    *state = predictState(*pre, s, stamp);
    return true;
  }
  *message = "waiting for setInitialState (initialization mode external)";
  return false;
}

namespace {

/// A stereo rig's buffer holds the right-camera views a stereo
/// initialization needs (stereo_scale_min_points); without them (the right
/// camera dark, unmatched or not delivered) it initializes as mono would:
/// min_span_s, and the scale from the IMU.
bool stereoBuffer(const Window& w, const SlidingWindowEstimatorOptions& opt) {
  if (!w.stereo) return false;
  int n = 0;
  const int needed = opt.initialization.visual_inertial.stereo_scale_min_points;
  for (const auto& [id, l] : w.landmarks)
    for (const Observation& o : l.obs)
      if (o.has_cam1 && ++n >= needed) return true;
  return false;
}

/// The span the visual-inertial attempt needs (stereo: stereo_min_span_s).
double minSpanS(const Window& w, const SlidingWindowEstimatorOptions& opt) {
  return stereoBuffer(w, opt) ? opt.initialization.stereo_min_span_s : opt.initialization.min_span_s;
}

/// The SfM / alignment over the buffered window (tryVisualInertial's
/// expensive part).
bool alignWindow(Window& w, const SlidingWindowEstimatorOptions& opt, double g_norm,
                 InitializationReport* init_report, std::string* message) {
  auto& window = w.frames;
  auto& landmarks = w.landmarks;
  std::vector<InitializerFrame> frames(window.size());
  for (std::size_t k = 0; k < window.size(); ++k) {
    frames[k].stamp = window[k]->stamp;
    frames[k].preintegration = window[k]->preintegration.get();
    if (opt.wheel_speed.in_alignment && window[k]->wheel_factor) {
      // A standing frame (below zero_speed_mps) is v = 0 in the alignment too.
      frames[k].wheel_speed_mps = window[k]->wheel_factor->zeroVelocity() ? 0.0 : window[k]->wheel_factor->speed();
      frames[k].wheel_sigma_mps = opt.wheel_speed.sigma_mps;
    }
  }
  for (const auto& [id, l] : landmarks) {
    for (const Observation& o : l.obs) {
      InitializerFrame& f = frames[static_cast<std::size_t>(w.indexOf(o.frame_id))];
      f.observations[id] = o.m;
      if (o.has_cam1) f.observations_cam1[id] = o.m_cam1;
    }
  }
  InitializerResult r;
  VisualInertialInitializerOptions vio = opt.initialization.visual_inertial;
  vio.sfm.focal_length_px = opt.focal_length_px;  // one virtual focal for every px threshold
  if (w.vi_span_full) {
    vio.alignment.max_relative_scale_std =
        std::max(vio.alignment.max_relative_scale_std, opt.initialization.full_span_max_relative_scale_std);
  }
  const Status st =
      initializeVisualInertial(frames, poseFromArray(w.extrinsic), g_norm, vio, &r,
                               stereoBuffer(w, opt) ? &w.T_cam1_cam0 : nullptr);
  // Sticky until the window is cleared: a later SfM refusal says nothing
  // about the scale, and the span must keep growing.
  if (r.relative_scale_std > vio.alignment.max_relative_scale_std) w.vi_needs_span = true;
  if (!st.ok()) {
    w.closed_form_gate.reset();
    *message = "visual-inertial refused: " + st.message();
    return false;
  }
  if (r.sfm_reference_frame < 0 &&
      !w.closed_form_gate.confirm(r.states, vio.closed_form.value_or(ClosedFormInitializerOptions{}), message))
    return false;
  for (std::size_t k = 0; k < window.size(); ++k) window[k]->setState(r.states[k]);
  for (std::size_t k = 1; k < window.size(); ++k) window[k]->imu_factor->refreshInformation();
  for (auto& [id, l] : landmarks) {
    l.has_depth = false;
    auto it = r.points_world.find(id);
    if (it == r.points_world.end() || l.obs.size() < 2) continue;
    const Frame& a = w.frameOf(l.obs[0].frame_id);
    const Vector3d pa = w.worldTCam(a).inverse() * it->second;
    if (!w.depthValid(l, pa)) continue;
    w.setAnchorPoint(l, pa);
  }
  static_cast<VisualInertialFigures&>(*init_report) = r;
  return true;
}

}  // namespace

bool tryVisualInertial(Window& w, const SlidingWindowEstimatorOptions& opt, double g_norm,
                       InitializationReport* init_report, std::string* message) {
  auto& window = w.frames;
  const int needed = std::min(opt.initialization.min_frames, opt.window_size + 1);
  if (static_cast<int>(window.size()) < needed) {
    std::ostringstream os;
    os << "visual-inertial: " << window.size() << " of " << needed << " frames buffered";
    *message = os.str();
    return false;
  }
  const double span = toSeconds(window.back()->stamp - window.front()->stamp);
  if (span < minSpanS(w, opt)) {
    std::ostringstream os;
    os << "visual-inertial: buffered frames span " << span << " s < " << (stereoBuffer(w, opt) ? "stereo_min_span_s " : "min_span_s ")
       << minSpanS(w, opt);
    *message = os.str();
    return false;
  }
  // A refused attempt costs an SfM and a bundle adjustment over the buffer,
  // and its evidence (span, parallax, excitation) grows with time, not per
  // frame: retry only vi_retry_interval_s after the last one.
  if (w.vi_last_attempt >= 0 &&
      toSeconds(window.back()->stamp - w.vi_last_attempt) < opt.initialization.vi_retry_interval_s) {
    std::ostringstream os;
    os << w.vi_last_refusal << " (retried vi_retry_interval_s " << opt.initialization.vi_retry_interval_s
       << " s after it)";
    *message = os.str();
    return false;
  }
  w.vi_last_attempt = window.back()->stamp;
  ++init_report->vi_alignments;
  if (alignWindow(w, opt, g_norm, init_report, message)) return true;
  w.vi_last_refusal = *message;
  return false;
}

void bufferFrame(Window& w, const ImuPropagator& imu, Timestamp stamp, const Features& features, double* gap_run_s,
                 BackendRecoveryStats* rstats) {
  auto& window = w.frames;
  NavState s;
  s.stamp = stamp;
  auto f = w.makeFrame(stamp, s);
  if (!window.empty()) {
    const Frame& prev = *window.back();
    const Vector3d bg = prev.preintegration ? prev.preintegration->linearizedBiasGyro() : Vector3d::Zero();
    f->preintegration = imu.preintegrate(prev.stamp, stamp, Vector3d::Zero(), bg);
    if (!f->preintegration) return;  // no IMU yet: the frame is skipped
    if (noteImuGap(*f->preintegration, gap_run_s, rstats)) {
      // An IMU gap: the buffered motion is not measured; start over here.
      w.clear();
      f->preintegration.reset();
    } else {
      f->imu_factor = std::make_unique<ImuFactor>(f->preintegration.get());
    }
  }
  window.push_back(std::move(f));
  w.addObservations(*window.back(), features);
}

void thinBuffer(Window& w) {
  auto& window = w.frames;
  std::size_t best = 1;
  for (std::size_t k = 2; k + 1 < window.size(); ++k) {
    if (window[k + 1]->stamp - window[k - 1]->stamp < window[best + 1]->stamp - window[best - 1]->stamp) best = k;
  }
  Frame& drop = *window[best];
  Frame& next = *window[best + 1];
  (void)drop.preintegration->append(*next.preintegration);
  next.preintegration = std::move(drop.preintegration);
  next.imu_factor = std::make_unique<ImuFactor>(next.preintegration.get());
  w.removeObservationsOf(drop.id);
  window.erase(window.begin() + static_cast<std::ptrdiff_t>(best));
}

void slideBuffer(Window& w, const Calibration& calib, const SlidingWindowEstimatorOptions& opt,
                 std::unique_ptr<PriorFactor>* prior, BackendSolverReport* report) {
  auto& window = w.frames;
  if (static_cast<int>(window.size()) <= opt.window_size) return;
  if (toSeconds(window.back()->stamp - window.front()->stamp) < minSpanS(w, opt) && window.size() >= 3) {
    thinBuffer(w);
    return;
  }
  const bool keyframe = bufferParallaxPx(w, *window[window.size() - 3], *window[window.size() - 2],
                                         opt.focal_length_px) >= opt.initialization.buffer_keyframe_parallax_px;
  // Dropping the oldest must not take the span back below min_span_s: the
  // visual-inertial attempt needs it, and a buffer that falls back below
  // it on every keyframe never reaches it at an attempt.
  const bool keeps_span = toSeconds(window.back()->stamp - window[1]->stamp) >= minSpanS(w, opt);
  // ... nor, while the scale is not observable yet, below max_span_s.
  const bool grow =
      w.vi_needs_span && toSeconds(window.back()->stamp - window.front()->stamp) < opt.initialization.max_span_s;
  if (w.vi_needs_span && !grow) w.vi_span_full = true;
  if (keyframe && (!keeps_span || grow)) {
    thinBuffer(w);
    return;
  }
  // Never beyond max_span_s: without keyframes (few static features) the
  // second-newest is dropped each time and the oldest stayed for good (a
  // 20 s buffer whose long pre-integrations no attempt could align).
  const bool too_long = toSeconds(window.back()->stamp - window.front()->stamp) > opt.initialization.max_span_s;
  if (keyframe || (too_long && keeps_span)) {
    w.removeObservationsOf(window.front()->id);
    window.pop_front();
    window.front()->preintegration.reset();
    window.front()->imu_factor.reset();
  } else {
    dropSecondNewest(w, calib, opt, prior, report);
  }
}

}  // namespace stagvio::estimation::sw
