#include "stagvio/tracking/prompt_stability.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <utility>

#include "internal/validation.hpp"

namespace stagvio::tracking {

Status PromptStabilityOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(chain_min_iou > 0.0 && chain_min_iou <= 1.0, "PromptStabilityOptions", "chain_min_iou",
                        "in (0, 1]", chain_min_iou);
  return Status::Ok();
}

Status DetectionLinkOptions::validate() const {
  constexpr const char* kOwner = "DetectionLinkOptions";
  STAGVIO_REQUIRE_FIELD(min_iou > 0.0 && min_iou <= 1.0, kOwner, "min_iou", "in (0, 1]", min_iou);
  STAGVIO_REQUIRE_FIELD(max_gap >= 0, kOwner, "max_gap", ">= 0", max_gap);
  STAGVIO_REQUIRE_FIELD(min_detections >= 1, kOwner, "min_detections", ">= 1", min_detections);
  return Status::Ok();
}

PromptStability measurePromptStability(const std::vector<Prompts>& frames, bool chain_by_iou,
                                       const PromptStabilityOptions& options) {
  throwIfError(options.validate());
  std::map<int, std::vector<std::pair<int, Box>>> paths;  // track -> (frame, box), frames ascending
  Prompts prev;
  std::vector<int> prev_ids;
  int next = 0;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    Prompts cur;
    for (const Prompt& p : frames[f])
      if (options.include_tentative || p.status != TrackStatus::kTentative) cur.push_back(p);
    std::vector<int> ids(cur.size(), -1);
    if (chain_by_iou) {
      std::vector<char> taken(prev.size(), 0);
      for (std::size_t i = 0; i < cur.size(); ++i) {
        double best = options.chain_min_iou;
        int arg = -1;
        for (std::size_t k = 0; k < prev.size(); ++k) {
          const double o = iou(cur[i].box, prev[k].box);
          if (!taken[k] && o >= best) best = o, arg = static_cast<int>(k);
        }
        if (arg >= 0) {
          taken[static_cast<std::size_t>(arg)] = 1;
          ids[i] = prev_ids[static_cast<std::size_t>(arg)];
        } else {
          ids[i] = next++;
        }
      }
    } else {
      for (std::size_t i = 0; i < cur.size(); ++i) ids[i] = cur[i].track_id;
    }
    for (std::size_t i = 0; i < cur.size(); ++i) paths[ids[i]].emplace_back(static_cast<int>(f), cur[i].box);
    prev = std::move(cur);
    prev_ids = std::move(ids);
  }
  PromptStability s;
  double sq = 0.0, sq_rel = 0.0, sq_size = 0.0;
  const auto logs = [](const Box& b) { return std::make_pair(std::log(std::max(b.w, 1e-9)), std::log(std::max(b.h, 1e-9))); };
  for (const auto& [id, p] : paths) {
    (void)id;
    ++s.tracks;
    s.prompts += static_cast<int>(p.size());
    for (std::size_t i = 2; i < p.size(); ++i) {
      if (p[i].first != p[i - 1].first + 1 || p[i - 1].first != p[i - 2].first + 1) continue;
      const Box &a = p[i - 2].second, &b = p[i - 1].second, &c = p[i].second;
      const double dx = c.cx - 2.0 * b.cx + a.cx, dy = c.cy - 2.0 * b.cy + a.cy;
      const double d2 = dx * dx + dy * dy;
      sq += d2;
      sq_rel += b.h > 0.0 ? d2 / (b.h * b.h) : 0.0;
      const auto [lwa, lha] = logs(a);
      const auto [lwb, lhb] = logs(b);
      const auto [lwc, lhc] = logs(c);
      const double sw = lwc - 2.0 * lwb + lwa, sh = lhc - 2.0 * lhb + lha;
      sq_size += sw * sw + sh * sh;
      ++s.samples;
    }
  }
  if (s.samples > 0) {
    s.center_jitter_px = std::sqrt(sq / s.samples);
    s.center_jitter_rel = std::sqrt(sq_rel / s.samples);
    s.size_jitter_pct = 100.0 * std::sqrt(sq_size / s.samples);
  }
  if (s.tracks > 0) s.mean_track_length = static_cast<double>(s.prompts) / s.tracks;
  return s;
}

DetectionLinks linkDetections(const std::vector<Detections>& frames, const DetectionLinkOptions& options) {
  throwIfError(options.validate());
  struct Link {
    std::vector<std::pair<int, Box>> seen;  // detected frames, ascending
  };
  std::vector<Link> links;
  std::vector<int> active;  // indices into links that may still continue
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const int t = static_cast<int>(f);
    active.erase(std::remove_if(active.begin(), active.end(),
                                [&](int l) { return links[static_cast<std::size_t>(l)].seen.back().first < t - 1 - options.max_gap; }),
                 active.end());
    // Greedy one-to-one by IoU over all (link, detection) pairs: the best overlaps first.
    std::vector<std::tuple<double, int, int>> pairs;  // (iou, link, detection)
    const Detections& d = frames[f];
    for (int l : active)
      for (std::size_t i = 0; i < d.size(); ++i) {
        const double o = iou(links[static_cast<std::size_t>(l)].seen.back().second, d[i].box);
        if (o >= options.min_iou) pairs.emplace_back(o, l, static_cast<int>(i));
      }
    std::stable_sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) { return std::get<0>(a) > std::get<0>(b); });
    std::vector<char> used_det(d.size(), 0);
    std::map<int, char> used_link;
    for (const auto& [o, l, i] : pairs) {
      (void)o;
      if (used_det[static_cast<std::size_t>(i)] || used_link[l]) continue;
      used_det[static_cast<std::size_t>(i)] = 1;
      used_link[l] = 1;
      links[static_cast<std::size_t>(l)].seen.emplace_back(t, d[static_cast<std::size_t>(i)].box);
    }
    for (std::size_t i = 0; i < d.size(); ++i) {
      if (used_det[i] || !d[i].box.allFinite()) continue;
      links.push_back(Link{{{t, d[i].box}}});
      active.push_back(static_cast<int>(links.size()) - 1);
    }
  }
  DetectionLinks out;
  out.frames.resize(frames.size());
  for (const Link& l : links) {
    if (static_cast<int>(l.seen.size()) < options.min_detections) continue;
    const int id = out.links++;
    for (std::size_t k = 0; k < l.seen.size(); ++k) {
      const auto& [t, b] = l.seen[k];
      out.frames[static_cast<std::size_t>(t)].push_back(GroundTruthBox{id, b, true});
      ++out.detected_object_frames;
      if (k + 1 == l.seen.size()) break;
      const auto& [t1, b1] = l.seen[k + 1];
      for (int g = t + 1; g < t1; ++g) {  // the gap: linear interpolation of centre and size
        const double a = static_cast<double>(g - t) / (t1 - t);
        const Box m{b.cx + a * (b1.cx - b.cx), b.cy + a * (b1.cy - b.cy), b.w + a * (b1.w - b.w), b.h + a * (b1.h - b.h)};
        out.frames[static_cast<std::size_t>(g)].push_back(GroundTruthBox{id, m, true});
        ++out.gap_object_frames;
      }
    }
  }
  return out;
}

}  // namespace stagvio::tracking
