// Timestamp / index association (definition: association.hpp).
#include "stagvio/eval/association.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "internal/validation.hpp"

namespace stagvio::eval {

Status AssociationOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(max_diff_s), "AssociationOptions", "max_diff_s", "> 0", max_diff_s);
  STAGVIO_REQUIRE_FIELD(std::isfinite(offset_s), "AssociationOptions", "offset_s", "finite", offset_s);
  return Status::Ok();
}

namespace {

// For each stamp of `shorter` (shifted by `shift`), the nearest stamp of `longer`
// within max_diff; one-to-one, keeping the closer pair on a collision.
void matchNearest(const std::vector<Timestamp>& shorter, const std::vector<Timestamp>& longer, Duration shift,
                  Duration max_diff, std::vector<std::size_t>* idx_short, std::vector<std::size_t>* idx_long) {
  std::vector<Duration> diffs;
  for (std::size_t i = 0; i < shorter.size(); ++i) {
    const Timestamp t = shorter[i] + shift;
    auto it = std::lower_bound(longer.begin(), longer.end(), t);
    std::size_t best = longer.size();
    Duration best_d = 0;
    if (it != longer.end()) {
      best = static_cast<std::size_t>(it - longer.begin());
      best_d = *it - t;
    }
    if (it != longer.begin()) {
      const std::size_t j = static_cast<std::size_t>(it - longer.begin()) - 1;
      const Duration d = t - longer[j];
      if (best == longer.size() || d <= best_d) {  // ties go to the earlier stamp (numpy argmin)
        best = j;
        best_d = d;
      }
    }
    if (best == longer.size() || best_d > max_diff) continue;
    if (!idx_long->empty() && idx_long->back() == best) {
      if (best_d < diffs.back()) {
        idx_short->back() = i;
        diffs.back() = best_d;
      }
      continue;
    }
    idx_short->push_back(i);
    idx_long->push_back(best);
    diffs.push_back(best_d);
  }
}

}  // namespace

Association associate(const Trajectory& gt, const Trajectory& est, const AssociationOptions& options) {
  throwIfError(options.validate());
  Association a;
  if (options.by_index || !gt.has_stamps || !est.has_stamps) {
    a.by_index = true;
    const std::size_t n = std::min(gt.size(), est.size());
    for (std::size_t i = 0; i < n; ++i) {
      a.gt_index.push_back(i);
      a.est_index.push_back(i);
    }
    return a;
  }
  const Duration offset = fromSeconds(options.offset_s);
  const Duration max_diff = fromSeconds(options.max_diff_s);
  if (est.size() <= gt.size()) {
    matchNearest(est.stamps, gt.stamps, offset, max_diff, &a.est_index, &a.gt_index);
  } else {
    matchNearest(gt.stamps, est.stamps, -offset, max_diff, &a.gt_index, &a.est_index);
  }
  return a;
}

}  // namespace stagvio::eval
