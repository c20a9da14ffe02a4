#include "run_summary.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>
#include <sys/resource.h>
#include <unistd.h>

#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "stagvio/eval/evaluation.hpp"

namespace stagvio::cli {

using nlohmann::ordered_json;

double rssMiB() {
  std::ifstream f("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(f >> pages_total >> pages_resident)) return -1.0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double peakRssMiB() {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) != 0) return -1.0;
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is KiB on Linux
}

namespace {

// Figures to 4 decimals: summary.json is read by people too.
double r4(double x) { return std::isfinite(x) ? std::round(x * 1e4) / 1e4 : x; }

// summary.json's prompt_quality fields of one side (docs/prompt_tracker.md).
ordered_json promptQualityJson(const tracking::PromptQuality& q) {
  return ordered_json{{"mean_iou", r4(q.mean_iou)},
                      {"center_jitter_px", r4(q.jitter_rms_px)},
                      {"size_jitter_pct", r4(q.size_jitter_pct)},
                      {"miss_rate", r4(q.miss_rate)},
                      {"false_prompt_rate", r4(q.false_prompt_rate)},
                      {"mean_center_error_px", r4(q.mean_center_error_px)},
                      {"visible_object_frames", q.visible_object_frames},
                      {"matched_object_frames", q.matched_object_frames},
                      {"prompts", q.prompts},
                      {"id_switches", q.id_switches}};
}

template <typename... T>
std::string cat(const T&... parts) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(2);
  (os << ... << parts);
  return os.str();
}

/// summary.json "gate_quality" (docs/frontend.md, "Gate quality"): the
/// dynamic leak and the dynamic landmarks over the run and in its worst
/// second, and the static loss.
void gateQuality(const std::vector<GateSample>& gate, ordered_json* j, std::vector<std::string>* lines) {
  struct Bin {
    long passed = 0, on_dynamic = 0, frames = 0, dynamic_landmarks = 0;
  };
  Bin all;
  long dropped = 0, dropped_on_static = 0;
  std::map<std::int64_t, Bin> seconds;
  for (const GateSample& g : gate) {
    for (Bin* b : {&all, &seconds[(g.stamp - gate.front().stamp) / kNanosPerSecond]}) {
      b->passed += g.passed;
      b->on_dynamic += g.on_dynamic;
      b->dynamic_landmarks += g.dynamic_landmarks;
      ++b->frames;
    }
    dropped += g.dropped;
    dropped_on_static += g.dropped_on_static;
  }
  const auto leak = [](const Bin& b) { return b.passed > 0 ? static_cast<double>(b.on_dynamic) / b.passed : 0.0; };
  const auto landmarks = [](const Bin& b) { return b.frames > 0 ? static_cast<double>(b.dynamic_landmarks) / b.frames : 0.0; };
  double worst_leak = 0.0, worst_landmarks = 0.0;
  for (const auto& [s, b] : seconds) {
    worst_leak = std::max(worst_leak, leak(b));
    worst_landmarks = std::max(worst_landmarks, landmarks(b));
  }
  const double static_loss = dropped > 0 ? static_cast<double>(dropped_on_static) / dropped : 0.0;
  (*j)["gate_quality"] = ordered_json{
      {"frames", all.frames},
      {"dynamic_leak", {{"mean", r4(leak(all))}, {"worst_second", r4(worst_leak)}}},
      {"static_loss", dropped > 0 ? ordered_json(r4(static_loss)) : ordered_json(nullptr)},
      {"dropped_per_frame", r4(all.frames > 0 ? static_cast<double>(dropped) / all.frames : 0.0)},
      {"dynamic_landmarks", {{"mean", r4(landmarks(all))}, {"worst_second", r4(worst_landmarks)}}}};
  lines->push_back(cat("gate (instance images): dynamic leak ", 100.0 * leak(all), "% (worst second ", 100.0 * worst_leak,
                       "%), static loss ", 100.0 * static_loss, "% of ",
                       all.frames > 0 ? static_cast<double>(dropped) / all.frames : 0.0,
                       " dropped features a frame, dynamic landmarks ", landmarks(all), " a frame (worst second ",
                       worst_landmarks, ")"));
}

/// summary.json "imu" and the printed words on the IMU's rate and its
/// coverage of the images: without them a sparse or short IMU stream shows
/// up as a vision problem ("IMU gap", "visual parallax", "0 s IMU-only").
void imuCoverage(const RunFacts& f, ordered_json* j, std::vector<std::string>* lines) {
  const dataset::ReplayResult& r = f.replay;
  const Timestamp img0 = r.first_stamp + f.td, img1 = r.last_stamp + f.td;  // in the IMU clock
  const double span_s = toSeconds(r.last_imu_stamp - r.first_imu_stamp);
  const double rate_hz = r.imu_fed > 1 && span_s > 0.0 ? static_cast<double>(r.imu_fed - 1) / span_s : 0.0;
  const double starts_after_s = toSeconds(r.first_imu_stamp - img0);  // > 0: images without IMU at the start
  const double ends_before_s = toSeconds(img1 - r.last_imu_stamp);    // > 0: ... at the end
  (*j)["imu"] = ordered_json{{"samples", r.imu_fed},
                             {"rate_hz", r4(rate_hz)},
                             {"accel_norm_mean", r4(r.accel_norm_mean)},
                             {"starts_after_first_image_s", r4(starts_after_s)},
                             {"ends_before_last_image_s", r4(ends_before_s)}};
  constexpr double kMinRateHz = 50.0, kSlackS = 0.1;
  const double images_s = toSeconds(img1 - img0);
  lines->push_back(starts_after_s <= kSlackS && ends_before_s <= kSlackS
                       ? cat("IMU: ", r.imu_fed, " samples at ", rate_hz, " Hz, covering every image")
                       : cat("IMU: ", r.imu_fed, " samples at ", rate_hz, " Hz, covering the images from ",
                             std::max(starts_after_s, 0.0), " s to ", images_s - std::max(ends_before_s, 0.0),
                             " s of ", images_s, " s"));
  if (r.imu_fed > 1 && rate_hz < kMinRateHz) {
    lines->push_back(cat("warning: the IMU rate (", rate_hz, " Hz) is below ", kMinRateHz,
                         " Hz: the pre-integration between frames is coarse and sample spacings above max_imu_gap_s "
                         "read as IMU gaps"));
  }
  // Over a run the specific force averages to about g; far from it is not motion.
  constexpr double kMaxAccelNormErr = 2.0;
  if (r.imu_fed > 0 && std::abs(r.accel_norm_mean - f.g_norm) > kMaxAccelNormErr) {
    lines->push_back(cat("warning: the accelerometer's mean norm is ", r.accel_norm_mean, " m/s^2 against g_norm ",
                         f.g_norm, ": check its unit (g instead of m/s^2?), its axes (accel and gyro swapped?) or "
                         "the sensor"));
  }
  if (starts_after_s > kSlackS) {
    lines->push_back(cat("warning: the IMU starts ", starts_after_s, " s after the first image: the frames before it "
                         "have no inertial data (the initialization waits for it)"));
  }
  if (ends_before_s > kSlackS) {
    lines->push_back(cat("warning: the IMU ends ", ends_before_s, " s before the last image: the frames after it "
                         "have no inertial data and are not tracked"));
  }
}

/// The ground truth's pose at `t`, interpolated (false outside it).
bool poseAt(const eval::Trajectory& gt, Timestamp t, Pose3* T) {
  const auto it = std::lower_bound(gt.stamps.begin(), gt.stamps.end(), t);
  if (it == gt.stamps.end()) return false;
  const std::size_t b = static_cast<std::size_t>(it - gt.stamps.begin());
  if (gt.stamps[b] == t) {
    *T = gt.T_world_body[b];
    return true;
  }
  if (b == 0) return false;
  const std::size_t a = b - 1;
  const Timestamp span = gt.stamps[b] - gt.stamps[a];
  if (span <= 0 || toSeconds(span) > 0.1) return false;  // a gap: no truth there
  const double u = static_cast<double>(t - gt.stamps[a]) / static_cast<double>(span);
  const Pose3& A = gt.T_world_body[a];
  const Pose3& B = gt.T_world_body[b];
  *T = Pose3(A.rotation().slerp(u, B.rotation()), (1.0 - u) * A.translation() + u * B.translation());
  return true;
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

/// summary.json "uncertainty" (docs/estimator.md, "Uncertainty"): the
/// reported figures over the frames with a covariance and, against ground
/// truth, their consistency. Each segment's estimate is aligned to the truth
/// at its first such frame by position and yaw (the gauge the estimator's
/// first-frame prior holds); the position NEES e^T P^-1 e is then averaged
/// (3 for a consistent estimator), and each frame's window scale error,
/// |baseline| / |true baseline| - 1, is checked against 3 scale_std.
ordered_json uncertaintyJson(const std::vector<UncertaintySample>& samples, const eval::Trajectory* gt,
                             std::vector<std::string>* lines) {
  if (samples.empty()) return nullptr;
  std::vector<double> pos_std, yaw_std, scale_std;
  long good = 0, weak_scale = 0, weak_yaw = 0;
  for (const UncertaintySample& s : samples) {
    pos_std.push_back(s.position_std_m);
    yaw_std.push_back(s.yaw_std_rad * 180.0 / M_PI);
    if (std::isfinite(s.scale_std)) scale_std.push_back(s.scale_std);
    good += s.observability == estimation::Observability::kGood;
    weak_scale += s.observability == estimation::Observability::kWeakScale;
    weak_yaw += s.observability == estimation::Observability::kWeakYaw;
  }
  const double n = static_cast<double>(samples.size());
  const UncertaintySample& end = samples.back();
  ordered_json j{{"frames", samples.size()},
                 {"position_std_m", {{"mean", r4(mean(pos_std))}, {"end", r4(end.position_std_m)}}},
                 {"yaw_std_deg", {{"mean", r4(mean(yaw_std))}, {"end", r4(end.yaw_std_rad * 180.0 / M_PI)}}},
                 {"scale_std",
                  {{"frames", scale_std.size()},
                   {"mean", scale_std.empty() ? ordered_json(nullptr) : ordered_json(r4(mean(scale_std)))},
                   {"end", std::isfinite(end.scale_std) ? ordered_json(r4(end.scale_std)) : ordered_json(nullptr)}}},
                 {"observability", {{"good", r4(good / n)}, {"weak_scale", r4(weak_scale / n)}, {"weak_yaw", r4(weak_yaw / n)}}}};
  std::string line = cat("uncertainty: position std ", mean(pos_std), " m mean, ", end.position_std_m, " m at the end; yaw std ",
                         end.yaw_std_rad * 180.0 / M_PI, " deg at the end");
  if (!scale_std.empty()) line += cat("; scale std ", 100.0 * mean(scale_std), " % mean");
  line += cat("; observability good ", 100.0 * good / n, " %, weak scale ", 100.0 * weak_scale / n, " %, weak yaw ",
              100.0 * weak_yaw / n, " %");
  lines->push_back(line);
  j["position_nees"] = nullptr;
  j["scale_within_3_std"] = nullptr;
  if (gt == nullptr) return j;
  // Per segment: the position + yaw alignment at its first frame.
  std::vector<double> nees;
  long scale_checked = 0, scale_inside = 0;
  int segment = -1;
  Eigen::Matrix3d R_a = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_a = Eigen::Vector3d::Zero();
  bool aligned = false;
  for (const UncertaintySample& s : samples) {
    Pose3 T_gt;
    if (!poseAt(*gt, s.stamp, &T_gt)) continue;
    if (s.segment != segment || !aligned) {
      segment = s.segment;
      const Eigen::Matrix3d dR = s.q_world_body.toRotationMatrix() * T_gt.rotation().toRotationMatrix().transpose();
      const double yaw = std::atan2(dR(1, 0) - dR(0, 1), dR(0, 0) + dR(1, 1));
      R_a = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      t_a = s.p_world - R_a * T_gt.translation();
      aligned = true;
      continue;  // its error is zero by construction
    }
    const Eigen::Vector3d e = s.p_world - (R_a * T_gt.translation() + t_a);
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(s.position_covariance);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive()) nees.push_back(e.dot(ldlt.solve(e)));
    Pose3 T_gt0;
    if (std::isfinite(s.scale_std) && s.scale_std > 0.0 && poseAt(*gt, s.scale_baseline_start, &T_gt0)) {
      const double true_len = (T_gt.translation() - T_gt0.translation()).norm();
      if (true_len > 0.0) {
        ++scale_checked;
        scale_inside += std::abs(s.scale_baseline.norm() / true_len - 1.0) <= 3.0 * s.scale_std;
      }
    }
  }
  if (!nees.empty()) {
    j["position_nees"] = ordered_json{{"mean", r4(mean(nees))}, {"frames", nees.size()}};
    std::string l = cat("uncertainty vs ground truth: position NEES ", mean(nees), " (3 when consistent) over ",
                        nees.size(), " frames");
    if (scale_checked > 0) {
      const double share = static_cast<double>(scale_inside) / static_cast<double>(scale_checked);
      j["scale_within_3_std"] = r4(share);
      l += cat("; window scale error within 3 std on ", 100.0 * share, " % of ", scale_checked, " frames");
    }
    lines->push_back(l);
  }
  return j;
}

}  // namespace

RunSummary::RunSummary(const RunFacts& f, const RunRecorder& rec, dataset::IDataset& ds) {
  const RunTotals& tot = rec.totals();
  const double inv = 1.0 / static_cast<double>(std::max<long>(tot.frames, 1));
  const double seq_s = toSeconds(f.replay.last_stamp - f.replay.first_stamp);
  const StageTimings& t = tot.sums.timings;
  ordered_json& j = json_;
  j["mode"] = f.mode;
  j["config_warnings"] = f.config_warnings;
  for (const std::string& w : f.config_warnings) lines_.push_back("warning: config: " + w);
  j["frames"] = tot.frames;
  j["frames_tracked"] = tot.tracked;
  j["frames_missing"] = f.replay.frames_missing;
  j["frames_duplicate_skipped"] = ds.duplicateImagesSkipped();
  // A stereo rig's pairing of cam1 with cam0 (null for a mono read).
  const dataset::StereoPairingCounts stereo = ds.stereoCounts();
  if (ds.isStereo()) {
    // The matcher's share of the features it was given, and its time, over the frames it ran on.
    const double matched_share = tot.stereo_frame_features > 0 ? static_cast<double>(tot.sums.features_stereo) /
                                                                   static_cast<double>(tot.stereo_frame_features)
                                                             : 0.0;
    const double matcher_ms = tot.stereo_frames > 0 ? t.stereo_ms / static_cast<double>(tot.stereo_frames) : 0.0;
    j["stereo"] = ordered_json{{"frames", stereo.frames},
                               {"frames_missing_cam1", stereo.frames_missing_cam1},
                               {"cam1_unmatched", stereo.cam1_unmatched},
                               {"frames_matched", tot.stereo_frames},
                               {"features_matched_share", r4(matched_share)},
                               {"matcher_ms", r4(matcher_ms)}};
  } else {
    j["stereo"] = nullptr;
  }
  j["imu_rejected"] = f.replay.imu_rejected;
  imuCoverage(f, &j, &lines_);
  j["wall_s"] = r4(f.wall_s);
  j["fps"] = r4(tot.frames / f.wall_s);
  j["real_time_factor"] = r4(seq_s / f.wall_s);
  j["mean_ms"] = ordered_json{{"detect", r4(t.detect_ms * inv)},         {"prompt", r4(t.prompt_ms * inv)},
                              {"encode", r4(t.encode_ms * inv)},         {"decode", r4(t.decode_ms * inv)},
                              {"refine", r4(t.refine_ms * inv)},         {"track_features", r4(t.track_features_ms * inv)},
                              {"redistribute", r4(t.redistribute_ms * inv)}, {"stereo", r4(t.stereo_ms * inv)},
                              {"estimate", r4(t.estimate_ms * inv)},
                              {"total", r4(t.total_ms * inv)}};
  j["mean_features"] = r4(tot.sums.features_total * inv);
  j["mean_mask_coverage"] = r4(tot.sums.mask_coverage_refined * inv);
  lines_.push_back(cat(tot.frames, " frames (", tot.tracked, " tracked) in ", f.wall_s, " s, ", tot.frames / f.wall_s,
                       " fps, ", seq_s / f.wall_s, "x real time; mean ", t.total_ms * inv, " ms/frame, ",
                       tot.sums.features_total * inv, " features, mask ", 100.0 * tot.sums.mask_coverage_refined * inv,
                       "%"));
  // Ground truth (simulated data): the share of the estimator's features that sit on moving objects.
  if (rec.hasDynamicTruth() && tot.features_with_truth > 0) {
    const double share =
        static_cast<double>(tot.features_on_dynamic) / static_cast<double>(tot.features_with_truth);
    j["dynamic_feature_share"] = r4(share);
    lines_.push_back(cat("features on moving objects (instance images): ", 100.0 * share, "% of those estimated with"));
    gateQuality(rec.gate(), &j, &lines_);
  } else {
    j["dynamic_feature_share"] = nullptr;
    j["gate_quality"] = nullptr;
  }

  // Health: time initializing / tracking / lost (OpenLORIS's convention) and restarts.
  const PipelineStats& ps = f.stats;
  const double span_s = ps.time_initializing_s + ps.time_tracking_s + ps.time_lost_s;
  const double tracked_fraction = span_s > 0.0 ? ps.time_tracking_s / span_s : (tot.tracked > 0 ? 1.0 : 0.0);
  const estimation::BackendRecoveryStats& r = f.estimator.recovery;
  j["time_initializing_s"] = r4(ps.time_initializing_s);
  j["time_tracking_s"] = r4(ps.time_tracking_s);
  j["time_lost_s"] = r4(ps.time_lost_s);
  j["segments"] = ps.segments;
  j["tracked_fraction"] = r4(tracked_fraction);
  j["warm_restarts"] = r.warm_restarts;
  j["cold_restarts"] = r.cold_restarts;
  j["time_imu_only_s"] = r4(r.time_imu_only_s);
  j["imu_gap_frames"] = r.imu_gap_frames;
  j["max_imu_gap_s"] = r4(r.max_imu_gap_s);
  j["estimator_imu_rejected"] = r.imu_rejected;
  j["solves_time_limited"] = r.solves_time_limited;
  j["solves"] = r.solves;
  j["solves_stalled"] = r.solves_stalled;
  j["wheel_speed_samples"] = f.replay.wheel_fed;
  j["wheel_speed_rejected"] = ps.wheel_speed_rejected;
  j["wheel_speed_frames"] = r.wheel_speed_frames;
  j["last_failure"] = estimation::toString(r.last_failure);
  std::string health = cat("initializing ", ps.time_initializing_s, " s, tracking ", ps.time_tracking_s, " s, lost ",
                           ps.time_lost_s, " s (tracked ", 100.0 * tracked_fraction, "% of the time), ", ps.segments,
                           " segment(s), ", r.warm_restarts, " warm / ", r.cold_restarts, " cold restarts, ",
                           r.time_imu_only_s, " s IMU-only");
  if (r.last_failure != estimation::BackendFailure::kNone) health += "; last failure: " + r.last_failure_message;
  lines_.push_back(health);
  if (ds.isStereo()) {
    lines_.push_back(cat("stereo: ", stereo.frames, " frames with a cam1 image, ", stereo.frames_missing_cam1,
                         " without (processed mono), ", stereo.cam1_unmatched, " cam1 images of no frame"));
    if (tot.stereo_frames > 0) {
      lines_.push_back(cat("stereo: ", 100.0 * static_cast<double>(tot.sums.features_stereo) /
                                           static_cast<double>(std::max<long>(tot.stereo_frame_features, 1)),
                           "% of the features matched in cam1 over ", tot.stereo_frames, " frames, matcher ",
                           t.stereo_ms / static_cast<double>(tot.stereo_frames), " ms/frame"));
    }
  }
  if (f.mono) lines_.push_back("run on cam0 alone (--mono): a stereo rig's cam1 is ignored");
  if (ds.duplicateImagesSkipped() > 0) {
    lines_.push_back(cat("skipped ", ds.duplicateImagesSkipped(), " image rows with a duplicated timestamp"));
  }
  if (f.replay.frames_missing + f.replay.imu_rejected > 0) {
    lines_.push_back(cat("skipped ", f.replay.frames_missing, " unreadable frames and ", f.replay.imu_rejected,
                         " rejected IMU samples"));
  }
  if (f.replay.wheel_fed > 0) {
    // The pipeline's count: an AsyncPipeline's estimator refuses on its worker.
    lines_.push_back(cat("wheel speeds: ", f.replay.wheel_fed, " samples fed, ", ps.wheel_speed_rejected, " rejected, ",
                         r.wheel_speed_frames, " frames with a speed factor"));
    if (r.wheel_speed_frames == 0 && ps.wheel_speed_rejected < f.replay.wheel_fed) {
      lines_.push_back(
          "warning: no frame got a wheel speed: samples further apart than wheel_speed.max_gap_s, or stamps outside "
          "the frames' (IMU clock)");
    }
  } else if (f.no_wheel && ds.hasWheelSpeed()) {
    lines_.push_back("wheel speeds of the dataset ignored (--no-wheel)");
  }

  // Accuracy against the dataset's ground truth, when it has one (read
  // once: the ATE and the uncertainty's consistency both use it).
  std::string ate_line;
  const eval::Trajectory& estimate = rec.trajectory();
  std::optional<eval::Trajectory> gt_trajectory;
  std::string gt_error;
  if (ds.hasGroundTruth() && (estimate.stamps.size() >= 3 || !rec.uncertainty().empty())) {
    try {
      gt_trajectory = ds.groundTruth();
    } catch (const Error& e) {
      gt_error = e.what();
    }
  }
  if (ds.hasGroundTruth() && estimate.stamps.size() >= 3) {
    eval::EvalOptions eo;
    eo.alignment.method = eval::AlignmentMethod::kPosYaw;  // 4-DoF: what VIO can observe
    try {
      if (!gt_trajectory) throw IoError(gt_error);
      const eval::EvalResult e = eval::evaluate(*gt_trajectory, estimate, eo, f.mode);
      j["ate_rmse_m"] = r4(e.ate.rmse);
      j["ate_max_m"] = r4(e.ate.max);
      j["ate_poses"] = e.ate.n;
      std::ostringstream os;
      os << std::fixed << std::setprecision(4) << "ATE (posyaw-aligned) RMSE " << e.ate.rmse << " m over " << e.ate.n
         << " poses, max " << e.ate.max << " m";
      ate_line = os.str();
    } catch (const Error& e) {
      ate_line = std::string("ATE not computed: ") + e.what();
    }
  }

  // How sure the estimator said it was, and whether it was right (without
  // usable ground truth the consistency figures are left out; the ATE line
  // says why).
  std::vector<std::string> u_lines;
  j["uncertainty"] = uncertaintyJson(rec.uncertainty(), gt_trajectory ? &*gt_trajectory : nullptr, &u_lines);

  // How the estimator initialized (docs/initialization.md).
  std::string init_line;
  {
    const estimation::InitializationReport& ir = f.estimator.initialization;
    std::ostringstream os;
    os << std::fixed << std::setprecision(3);
    if (tot.has_first) {
      const double t_init = toSeconds(tot.first_tracked.stamp - f.td - f.replay.first_stamp);
      os << "initialized (" << (ir.method.empty() ? "?" : ir.method) << ") " << t_init << " s after the first frame";
      j["init_method"] = ir.method;
      j["init_time_s"] = r4(t_init);
      if (ir.method == "visual_inertial") {
        // The std says how far to trust the scale until the window has refined it.
        os << ", SfM scale " << ir.scale << " (std " << ir.relative_scale_std << " of it), |g| free "
           << ir.free_gravity_norm;
        j["init_relative_scale_std"] = r4(ir.relative_scale_std);
      }
      j["init_attempts"] = ir.attempts;
      j["init_vi_alignments"] = ir.vi_alignments;
      if (ds.hasGroundTruth()) {
        try {
          // Tilt error: gravity seen from the body, estimate vs ground truth.
          const NavState gt = ds.groundTruthStateAt(tot.first_tracked.stamp);
          const Eigen::Vector3d up_est = tot.first_tracked.T_world_body.rotation().conjugate() * Eigen::Vector3d::UnitZ();
          const Eigen::Vector3d up_gt = gt.T_world_body.rotation().conjugate() * Eigen::Vector3d::UnitZ();
          const double err_deg = std::acos(std::min(1.0, up_est.dot(up_gt))) * 180.0 / 3.14159265358979323846;
          os << ", gravity direction error " << err_deg << " deg, speed " << tot.first_tracked.v_world.norm()
             << " m/s (truth " << gt.v_world.norm() << ")";
          j["init_gravity_error_deg"] = r4(err_deg);
          j["init_speed_mps"] = r4(tot.first_tracked.v_world.norm());
          j["init_speed_truth_mps"] = r4(gt.v_world.norm());
        } catch (const Error&) {
          // No ground-truth state at that stamp: the figures are left out.
        }
      }
    } else {
      os << "not initialized: " << ir.last_refusal;
      j["init_method"] = "none";
    }
    init_line = os.str();
  }

  // Threads and drops: --async / --realtime (docs/architecture.md, "Threading").
  std::uint64_t frames_dropped = f.replay.frames_dropped, detector_skipped = 0;
  j["async"] = f.async;
  j["realtime"] = f.realtime;
  if (f.async_stats) {
    const AsyncStats& as = *f.async_stats;
    frames_dropped += as.frames_dropped;
    detector_skipped = as.detector_skipped;
    j["async_queue"] = ordered_json{{"frames_dropped", as.frames_dropped},
                                    {"detector_skipped", as.detector_skipped},
                                    {"max_in_flight", as.max_in_flight},
                                    {"perception_busy_s", r4(as.perception_busy_ms / 1000.0)},
                                    {"frontend_busy_s", r4(as.frontend_busy_ms / 1000.0)},
                                    {"estimator_busy_s", r4(as.estimator_busy_ms / 1000.0)},
                                    {"geometry_busy_s", r4(as.geometry_busy_ms / 1000.0)}};
  }
  // What a replayed detection file gave: an empty file, or one whose
  // stamps no frame has (another sequence's), runs without a word otherwise.
  if (f.replay_detections) {
    const RunFacts::ReplayDetections& rd = *f.replay_detections;
    j["replay_detections"] = ordered_json{{"detections_in_file", rd.detections},
                                          {"stamps_in_file", rd.stamps},
                                          {"frames_asked", rd.frames_asked},
                                          {"frames_matched", rd.frames_matched}};
    lines_.push_back(cat("replayed detections: ", rd.detections, " in ", rd.file, " at ", rd.stamps, " stamps; ",
                         rd.frames_matched, " of ", rd.frames_asked, " frames matched a stamp"));
    if (rd.detections == 0) {
      lines_.push_back("warning: " + rd.file + " holds no detection: every frame ran without one (the right file?)");
    } else if (rd.frames_asked > 0 && rd.frames_matched == 0) {
      lines_.push_back("warning: no frame's stamp is in " + rd.file +
                       " (another sequence's detections, or another clock's?): every frame ran without one");
    }
  } else {
    j["replay_detections"] = nullptr;
  }
  j["frames_dropped"] = frames_dropped;
  j["detector_skipped"] = detector_skipped;
  if (f.async || f.realtime) {
    lines_.push_back(cat(f.async ? "async" : "sync", f.realtime ? ", real-time replay" : "", ": ", frames_dropped,
                         " frames dropped, ", detector_skipped, " reused the propagated prompts"));
  }

  std::string pq_line;
  if (rec.hasPromptQuality()) {
    const tracking::PromptQualityComparisonResult q = rec.promptQuality();
    j["prompt_quality"] = ordered_json{{"raw", promptQualityJson(q.raw)},
                                       {"prompts", promptQualityJson(q.prompts)},
                                       {"detector_missed", q.detector_missed},
                                       {"bridged", q.bridged},
                                       {"bridging_rate", r4(q.bridging_rate)},
                                       {"paired_object_frames", q.paired_object_frames},
                                       {"paired_iou_raw", r4(q.paired_iou_raw)},
                                       {"paired_iou_prompts", r4(q.paired_iou_prompts)},
                                       {"bridged_amodal_iou", r4(q.bridged_iou)},
                                       {"false_prompt_rate", r4(q.prompts.false_prompt_rate)}};
    std::ostringstream os;
    os << std::fixed << std::setprecision(3) << "prompt quality (raw -> prompts): IoU " << q.raw.mean_iou << " -> "
       << q.prompts.mean_iou << ", centre jitter " << q.raw.jitter_rms_px << " -> " << q.prompts.jitter_rms_px
       << " px, size jitter " << q.raw.size_jitter_pct << " -> " << q.prompts.size_jitter_pct << " %, miss rate "
       << q.raw.miss_rate << " -> " << q.prompts.miss_rate << ", false prompts " << q.raw.false_prompt_rate << " -> "
       << q.prompts.false_prompt_rate << "; detector misses bridged " << q.bridging_rate << " (IoU "
       << q.bridged_iou << "); paired IoU " << q.paired_iou_raw << " -> " << q.paired_iou_prompts;
    pq_line = os.str();
  }
  j["rss_mib"] = ordered_json{{"start", r4(f.rss_start)}, {"at_10pct", r4(f.rss_p10)}, {"at_50pct", r4(f.rss_p50)},
                              {"end", r4(f.rss_end)},     {"peak", r4(f.rss_peak)}};
  for (const std::string* l : {&init_line, &ate_line, &pq_line}) {
    if (!l->empty()) lines_.push_back(*l);
  }
  for (std::string& l : u_lines) lines_.push_back(std::move(l));
  lines_.push_back(cat("memory (RSS) ", f.rss_start, " MiB at start, ", f.rss_p10, " at 10 %, ", f.rss_p50,
                       " at 50 %, ", f.rss_end, " at the end; peak ", f.rss_peak, " MiB"));
}

}  // namespace stagvio::cli
