#include "stagvio/tracking/prompt_quality.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <utility>
#include <fstream>
#include <set>
#include <sstream>

#include "internal/validation.hpp"
#include "tracking/hungarian.hpp"

namespace stagvio::tracking {

Status PromptQualityOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(min_iou > 0.0 && min_iou <= 1.0, "PromptQualityOptions", "min_iou", "in (0, 1]", min_iou);
  return Status::Ok();
}

PromptQualityAccumulator::PromptQualityAccumulator(const PromptQualityOptions& options) : options_(options) {
  throwIfError(options_.validate());
}

Status PromptQualityAccumulator::addFrame(const std::vector<GroundTruthBox>& truth, const Prompts& prompts) {
  std::set<int> ids;
  std::vector<const GroundTruthBox*> objects;
  for (const GroundTruthBox& g : truth) {
    if (!ids.insert(g.object_id).second) {
      return Status::InvalidArgument("PromptQualityAccumulator::addFrame: object_id " + std::to_string(g.object_id) +
                                     " repeats in frame " + std::to_string(frame_));
    }
    if (!g.box.allFinite()) {
      return Status::InvalidArgument("PromptQualityAccumulator::addFrame: box of object_id " +
                                     std::to_string(g.object_id) + " is not finite");
    }
    if (g.visible) objects.push_back(&g);
  }
  std::vector<const Prompt*> used;
  for (const Prompt& p : prompts) {
    if (!p.box.allFinite()) {
      return Status::InvalidArgument("PromptQualityAccumulator::addFrame: a prompt box is not finite (track_id " +
                                     std::to_string(p.track_id) + ")");
    }
    if (p.status == TrackStatus::kTentative && !options_.include_tentative) continue;
    used.push_back(&p);
  }
  Eigen::MatrixXd cost(static_cast<Eigen::Index>(objects.size()), static_cast<Eigen::Index>(used.size()));
  for (std::size_t i = 0; i < objects.size(); ++i)
    for (std::size_t k = 0; k < used.size(); ++k)
      cost(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = 1.0 - iou(objects[i]->box, used[k]->box);
  const Assignment a = solveGatedAssignment(cost, 1.0 - options_.min_iou + 1e-12);

  q_.visible_object_frames += static_cast<int>(objects.size());
  q_.unmatched_prompts += static_cast<int>(used.size()) - a.pairs;
  q_.prompts += static_cast<int>(used.size());
  last_ = PromptFrameQuality{};
  last_.visible = static_cast<int>(objects.size());
  last_.prompts = static_cast<int>(used.size());
  last_.unmatched = static_cast<int>(used.size()) - a.pairs;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const int k = a.row_to_col[i];
    if (k < 0) continue;
    const Box& g = objects[i]->box;
    const Prompt& p = *used[static_cast<std::size_t>(k)];
    const double ex = p.box.cx - g.cx, ey = p.box.cy - g.cy;
    // Log-size error; boxes of zero size cannot match (IoU 0), the guard
    // only keeps degenerate input finite.
    const double lw = std::log(std::max(p.box.w, 1e-9) / std::max(g.w, 1e-9));
    const double lh = std::log(std::max(p.box.h, 1e-9) / std::max(g.h, 1e-9));
    ++q_.matched_object_frames;
    const double o = iou(g, p.box);
    iou_sum_ += o;
    ++last_.matched;
    last_.mean_iou += o;
    last_.matched_object_ids.push_back(objects[i]->object_id);
    last_.matched_ious.push_back(o);
    center_sum_ += std::hypot(ex, ey);

    ObjectHistory* hist = nullptr;
    for (auto& [id, h] : history_)
      if (id == objects[i]->object_id) hist = &h;
    if (!hist) {
      history_.emplace_back(objects[i]->object_id, ObjectHistory{});
      hist = &history_.back().second;
    }
    if (hist->last_frame >= 0 && hist->last_track_id != p.track_id) ++q_.id_switches;
    hist->run = (hist->last_frame == frame_ - 1) ? hist->run + 1 : 1;
    if (hist->run >= 3) {
      const double jx = ex - 2.0 * hist->ex1 + hist->ex2, jy = ey - 2.0 * hist->ey1 + hist->ey2;
      jitter_sq_sum_ += jx * jx + jy * jy;
      const double sw = lw - 2.0 * hist->lw1 + hist->lw2, sh = lh - 2.0 * hist->lh1 + hist->lh2;
      size_jitter_sq_sum_ += sw * sw + sh * sh;
      ++q_.jitter_samples;
    }
    hist->ex2 = hist->ex1;
    hist->ey2 = hist->ey1;
    hist->ex1 = ex;
    hist->ey1 = ey;
    hist->lw2 = hist->lw1;
    hist->lh2 = hist->lh1;
    hist->lw1 = lw;
    hist->lh1 = lh;
    hist->last_frame = frame_;
    hist->last_track_id = p.track_id;
  }
  if (last_.matched > 0) last_.mean_iou /= last_.matched;
  {
    std::vector<std::pair<int, double>> byId;
    for (std::size_t m = 0; m < last_.matched_object_ids.size(); ++m) {
      byId.emplace_back(last_.matched_object_ids[m], last_.matched_ious[m]);
    }
    std::sort(byId.begin(), byId.end());
    for (std::size_t m = 0; m < byId.size(); ++m) {
      last_.matched_object_ids[m] = byId[m].first;
      last_.matched_ious[m] = byId[m].second;
    }
  }
  ++frame_;
  return Status::Ok();
}

PromptQuality PromptQualityAccumulator::result() const {
  PromptQuality q = q_;
  if (q.matched_object_frames > 0) {
    q.mean_iou = iou_sum_ / q.matched_object_frames;
    q.mean_center_error_px = center_sum_ / q.matched_object_frames;
  }
  if (q.jitter_samples > 0) {
    q.jitter_rms_px = std::sqrt(jitter_sq_sum_ / q.jitter_samples);
    q.size_jitter_pct = 100.0 * std::sqrt(size_jitter_sq_sum_ / q.jitter_samples);
  }
  if (q.visible_object_frames > 0) {
    q.availability = static_cast<double>(q.matched_object_frames) / q.visible_object_frames;
    q.miss_rate = 1.0 - q.availability;
  }
  if (q.prompts > 0) q.false_prompt_rate = static_cast<double>(q.unmatched_prompts) / q.prompts;
  return q;
}

Prompts detectionsAsPrompts(const Detections& detections) {
  Prompts out;
  out.reserve(detections.size());
  for (std::size_t i = 0; i < detections.size(); ++i) {
    Prompt p;
    p.track_id = static_cast<int>(i);
    p.box = detections[i].box;
    p.status = TrackStatus::kConfirmed;
    p.class_id = detections[i].class_id;
    p.score = detections[i].score;
    out.push_back(p);
  }
  return out;
}

PromptQualityComparison::PromptQualityComparison(const PromptQualityOptions& options)
    : raw_(options), prompts_(options) {}

Status PromptQualityComparison::addFrame(const std::vector<GroundTruthBox>& truth, const Detections& detections,
                                         const Prompts& prompts) {
  // Check both before changing either, so a bad frame changes nothing.
  PromptQualityAccumulator raw_try = raw_;
  if (Status s = raw_try.addFrame(truth, detectionsAsPrompts(detections)); !s.ok()) return s;
  PromptQualityAccumulator prompts_try = prompts_;
  if (Status s = prompts_try.addFrame(truth, prompts); !s.ok()) return s;
  raw_ = std::move(raw_try);
  prompts_ = std::move(prompts_try);
  const std::vector<int>& r = raw_.lastFrame().matched_object_ids;
  const std::vector<int>& p = prompts_.lastFrame().matched_object_ids;
  const auto iouOf = [](const PromptFrameQuality& f, int id) {
    const auto it = std::lower_bound(f.matched_object_ids.begin(), f.matched_object_ids.end(), id);
    return f.matched_ious[static_cast<std::size_t>(it - f.matched_object_ids.begin())];
  };
  last_missed_ = last_bridged_ = 0;
  for (const GroundTruthBox& g : truth) {
    if (!g.visible) continue;
    const bool by_raw = std::binary_search(r.begin(), r.end(), g.object_id);
    const bool by_prompt = std::binary_search(p.begin(), p.end(), g.object_id);
    if (by_raw && by_prompt) {
      ++paired_;
      paired_raw_sum_ += iouOf(raw_.lastFrame(), g.object_id);
      paired_prompt_sum_ += iouOf(prompts_.lastFrame(), g.object_id);
    }
    if (by_raw) continue;
    ++last_missed_;
    if (by_prompt) {
      ++last_bridged_;
      bridged_iou_sum_ += iouOf(prompts_.lastFrame(), g.object_id);
    }
  }
  missed_ += last_missed_;
  bridged_ += last_bridged_;
  return Status::Ok();
}

PromptQualityComparisonResult PromptQualityComparison::result() const {
  PromptQualityComparisonResult out;
  out.raw = raw_.result();
  out.prompts = prompts_.result();
  out.detector_missed = missed_;
  out.bridged = bridged_;
  if (missed_ > 0) out.bridging_rate = static_cast<double>(bridged_) / missed_;
  out.paired_object_frames = paired_;
  if (paired_ > 0) {
    out.paired_iou_raw = paired_raw_sum_ / paired_;
    out.paired_iou_prompts = paired_prompt_sum_ / paired_;
  }
  if (bridged_ > 0) out.bridged_iou = bridged_iou_sum_ / bridged_;
  return out;
}

Status GroundTruthBoxesOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(min_visible_fraction >= 0.0 && min_visible_fraction <= 1.0, "GroundTruthBoxesOptions",
                        "min_visible_fraction", "in [0, 1]", min_visible_fraction);
  STAGVIO_REQUIRE_FIELD(min_visible_px >= 0, "GroundTruthBoxesOptions", "min_visible_px", ">= 0 px", min_visible_px);
  return Status::Ok();
}

std::map<Timestamp, std::vector<GroundTruthBox>> readGroundTruthBoxes(const std::string& path,
                                                                      const GroundTruthBoxesOptions& options) {
  throwIfError(options.validate());
  std::ifstream f(path);
  if (!f) throw IoError("readGroundTruthBoxes: cannot open " + path);
  std::map<Timestamp, std::vector<GroundTruthBox>> out;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    // stamp, object_id, class_id, x0, y0, x1, y1, ax0, ay0, ax1, ay1, visible_px, silhouette_px, occlusion
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    double v[14];
    bool ok = cells.size() == 14;
    for (std::size_t i = 0; ok && i < 14; ++i) {
      char* end = nullptr;
      v[i] = std::strtod(cells[i].c_str(), &end);
      ok = end != cells[i].c_str() && std::isfinite(v[i]);
    }
    if (!ok) {
      throw IoError("readGroundTruthBoxes: " + path + ":" + std::to_string(n) +
                    ": expected 14 numbers (docs/simulator.md, gt_boxes.csv)");
    }
    GroundTruthBox g;
    g.object_id = static_cast<int>(v[1]);
    g.box = Box::fromCorners(v[7], v[8], v[9], v[10]);
    g.visible = v[11] >= options.min_visible_px && 1.0 - v[13] >= options.min_visible_fraction;
    // The stamp as an integer: a double would round 1.6e18 ns to 256 ns.
    char* end = nullptr;
    const long long stamp = std::strtoll(cells[0].c_str(), &end, 10);
    out[static_cast<Timestamp>(stamp)].push_back(g);
  }
  return out;
}

PromptQuality evaluatePromptQuality(const std::vector<std::vector<GroundTruthBox>>& truth,
                                    const std::vector<Prompts>& prompts, const PromptQualityOptions& options) {
  if (truth.size() != prompts.size()) {
    std::ostringstream os;
    os << "evaluatePromptQuality: truth and prompts must have the same number of frames (got " << truth.size()
       << " and " << prompts.size() << ')';
    throw InvalidArgumentError(os.str());
  }
  PromptQualityAccumulator acc(options);
  for (std::size_t i = 0; i < truth.size(); ++i) throwIfError(acc.addFrame(truth[i], prompts[i]));
  return acc.result();
}

}  // namespace stagvio::tracking
