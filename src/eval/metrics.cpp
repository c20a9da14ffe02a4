// ATE / RPE / distribution statistics / Correct Rate (definitions: metrics.hpp).
#include "stagvio/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "internal/validation.hpp"

namespace stagvio::eval {

namespace {
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

double sortedPercentile(const std::vector<double>& s, double q) {
  if (s.empty()) return kNaN;
  const double h = q / 100.0 * static_cast<double>(s.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, s.size() - 1);
  return s[lo] + (h - static_cast<double>(lo)) * (s[hi] - s[lo]);
}
}  // namespace

double percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return sortedPercentile(values, q);
}

ErrorStats computeStats(const std::vector<double>& values, double share_threshold) {
  ErrorStats st;
  st.share_threshold = share_threshold;
  st.n = values.size();
  if (values.empty()) {
    st.rmse = st.mean = st.median = st.std = st.min = st.max = st.iqr = st.p95 = st.share_above = kNaN;
    return st;
  }
  const double n = static_cast<double>(values.size());
  double sum = 0.0;
  double sq = 0.0;
  std::size_t above = 0;
  for (double v : values) {
    sum += v;
    sq += v * v;
    if (v > share_threshold) ++above;
  }
  st.mean = sum / n;
  st.rmse = std::sqrt(sq / n);
  double var = 0.0;
  for (double v : values) var += (v - st.mean) * (v - st.mean);
  st.std = std::sqrt(var / n);
  std::vector<double> s = values;
  std::sort(s.begin(), s.end());
  st.min = s.front();
  st.max = s.back();
  st.median = sortedPercentile(s, 50.0);
  st.iqr = sortedPercentile(s, 75.0) - sortedPercentile(s, 25.0);
  st.p95 = sortedPercentile(s, 95.0);
  st.share_above = static_cast<double>(above) / n;
  return st;
}

AbsoluteErrors absoluteErrors(const std::vector<Pose3>& gt, const std::vector<Pose3>& est_aligned) {
  if (gt.size() != est_aligned.size()) throw InvalidArgumentError("absoluteErrors: gt and est sizes differ");
  AbsoluteErrors e;
  e.translation_m.reserve(gt.size());
  e.rotation_deg.reserve(gt.size());
  for (std::size_t i = 0; i < gt.size(); ++i) {
    e.translation_m.push_back(Pose3::translationDistance(gt[i], est_aligned[i]));
    e.rotation_deg.push_back(Pose3::rotationDistance(gt[i], est_aligned[i]) * kRadToDeg);
  }
  return e;
}

Status RpeOptions::validate() const {
  if (unit == RpeDeltaUnit::kFrames) {
    STAGVIO_REQUIRE_FIELD(std::isfinite(delta) && delta >= 1.0 && delta == std::floor(delta), "RpeOptions", "delta",
                          "an integer >= 1 for frames", delta);
  } else {
    STAGVIO_REQUIRE_FIELD(detail::finitePositive(delta), "RpeOptions", "delta", "> 0 m", delta);
  }
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(distance_tolerance_m), "RpeOptions", "distance_tolerance_m", ">= 0",
                        distance_tolerance_m);
  return Status::Ok();
}

RelativeErrors relativeErrors(const std::vector<Pose3>& gt, const std::vector<Pose3>& est, const RpeOptions& options) {
  throwIfError(options.validate());
  if (gt.size() != est.size()) throw InvalidArgumentError("relativeErrors: gt and est sizes differ");
  const std::size_t n = gt.size();
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  if (options.unit == RpeDeltaUnit::kFrames) {
    const std::size_t d = static_cast<std::size_t>(options.delta);
    if (options.all_pairs) {
      for (std::size_t i = 0; i + d < n; ++i) pairs.emplace_back(i, i + d);
    } else {
      for (std::size_t i = 0; i + d < n; i += d) pairs.emplace_back(i, i + d);
    }
  } else if (n > 0) {
    if (options.all_pairs) {
      std::vector<double> dist(n, 0.0);  // accumulated path along the ground truth
      for (std::size_t i = 1; i < n; ++i) dist[i] = dist[i - 1] + Pose3::translationDistance(gt[i - 1], gt[i]);
      for (std::size_t i = 0; i + 1 < n; ++i) {
        std::size_t best = i + 1;
        for (std::size_t j = i + 1; j < n; ++j) {
          if (std::fabs(dist[j] - dist[i] - options.delta) < std::fabs(dist[best] - dist[i] - options.delta)) best = j;
        }
        if (std::fabs(dist[best] - dist[i] - options.delta) <= options.distance_tolerance_m) pairs.emplace_back(i, best);
      }
    } else {
      std::vector<std::size_t> ids;
      double path = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        if (i > 0) path += Pose3::translationDistance(gt[i - 1], gt[i]);
        if (path >= options.delta) {
          ids.push_back(i);
          path = 0.0;
        }
      }
      for (std::size_t k = 1; k < ids.size(); ++k) pairs.emplace_back(ids[k - 1], ids[k]);
    }
  }
  RelativeErrors r;
  for (const auto& [i, j] : pairs) {
    const Pose3 Q = gt[i].inverse() * gt[j];
    const Pose3 P = est[i].inverse() * est[j];
    const Pose3 E = Q.inverse() * P;
    r.translation_m.push_back(E.translation().norm());
    r.rotation_deg.push_back(so3::log(E.rotation()).norm() * kRadToDeg);
    r.first_index.push_back(i);
  }
  return r;
}

Status CorrectRateOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(ate_threshold_m >= 0.0, "CorrectRateOptions", "ate_threshold_m", ">= 0 (inf allowed)",
                        ate_threshold_m);
  STAGVIO_REQUIRE_FIELD(aoe_threshold_deg >= 0.0, "CorrectRateOptions", "aoe_threshold_deg", ">= 0 (inf allowed)",
                        aoe_threshold_deg);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(max_pose_interval_s), "CorrectRateOptions", "max_pose_interval_s",
                        "> 0 s", max_pose_interval_s);
  return Status::Ok();
}

CorrectRate correctRate(const std::vector<Timestamp>& matched_stamps, const std::vector<double>& ate_m,
                        const std::vector<double>& aoe_deg, Timestamp gt_first, Timestamp gt_last,
                        const CorrectRateOptions& options) {
  throwIfError(options.validate());
  if (matched_stamps.size() != ate_m.size() || ate_m.size() != aoe_deg.size()) {
    throw InvalidArgumentError("correctRate: stamps, ATE and AOE sizes differ");
  }
  CorrectRate cr;
  if (matched_stamps.empty()) return cr;
  const Timestamp t_end = std::max(matched_stamps.back(), gt_last);
  const double cap = options.max_pose_interval_s;
  for (std::size_t k = 0; k < matched_stamps.size(); ++k) {
    const Timestamp next = k + 1 < matched_stamps.size() ? matched_stamps[k + 1] : t_end;
    if (next <= matched_stamps[k]) {
      if (k + 1 < matched_stamps.size()) continue;  // duplicate stamp: no time of its own
      break;
    }
    if (ate_m[k] <= options.ate_threshold_m && std::fabs(aoe_deg[k]) <= options.aoe_threshold_deg) {
      cr.correct_time_s += std::min(cap, toSeconds(next - matched_stamps[k]));
      ++cr.correct_poses;
    }
  }
  cr.total_time_s = toSeconds(t_end - gt_first);
  cr.tracking_time_s = toSeconds(t_end - matched_stamps.front());
  cr.cr = cr.total_time_s > 0.0 ? cr.correct_time_s / cr.total_time_s : 0.0;
  cr.cr_tracking = cr.tracking_time_s > 0.0 ? cr.correct_time_s / cr.tracking_time_s : 0.0;
  return cr;
}

}  // namespace stagvio::eval
