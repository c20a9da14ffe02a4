#include "stagvio/sim/detector_model.hpp"

#include <algorithm>
#include <cmath>

#include "internal/validation.hpp"
#include "stagvio/sim/rng.hpp"

namespace stagvio::sim {

Status SimulatedDetectorOptions::validate() const {
  constexpr const char* kOwner = "SimulatedDetectorOptions";
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(center_jitter), kOwner, "center_jitter", ">= 0", center_jitter);
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(size_jitter), kOwner, "size_jitter", ">= 0", size_jitter);
  STAGVIO_REQUIRE_FIELD(miss_rate >= 0.0 && miss_rate <= 1.0, kOwner, "miss_rate", "in [0, 1]", miss_rate);
  STAGVIO_REQUIRE_FIELD(occlusion_miss_start >= 0.0 && occlusion_miss_start < 1.0, kOwner, "occlusion_miss_start",
                        "in [0, 1)", occlusion_miss_start);
  STAGVIO_REQUIRE_FIELD(occlusion_miss_full > occlusion_miss_start && occlusion_miss_full <= 1.0, kOwner,
                        "occlusion_miss_full", "in (occlusion_miss_start, 1]", occlusion_miss_full);
  STAGVIO_REQUIRE_FIELD(min_visible_px >= 1, kOwner, "min_visible_px", ">= 1", min_visible_px);
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(false_positives_per_frame) && false_positives_per_frame < 50.0,
                        kOwner, "false_positives_per_frame", "in [0, 50)", false_positives_per_frame);
  STAGVIO_REQUIRE_FIELD(duplicate_rate >= 0.0 && duplicate_rate <= 1.0, kOwner, "duplicate_rate", "in [0, 1]",
                        duplicate_rate);
  STAGVIO_REQUIRE_FIELD(detail::finiteNonNegative(score_noise), kOwner, "score_noise", ">= 0", score_noise);
  return Status::Ok();
}

double SimulatedDetectorOptions::missProbability(double occlusion) const {
  if (occlusion <= occlusion_miss_start) return miss_rate;
  const double x = std::min(1.0, (occlusion - occlusion_miss_start) / (occlusion_miss_full - occlusion_miss_start));
  return miss_rate + (1.0 - miss_rate) * x;
}

SimulatedDetector::SimulatedDetector(const SimulatedDetectorOptions& options, std::uint64_t seed)
    : options_(options), seed_(seed) {
  throwIfError(options_.validate());
}

Detections SimulatedDetector::detect(std::uint64_t frame_index, const std::vector<ObjectVisibility>& objects,
                                     const cv::Size& size) const {
  Rng rng(seed_, (static_cast<std::uint64_t>(Rng::kDetector) << 32) + frame_index);
  const SimulatedDetectorOptions& o = options_;
  Detections out;
  const auto clipped = [&](Box b) { return clipToImage(b, size.width, size.height); };
  for (const ObjectVisibility& ov : objects) {
    // Fixed number of draws per object keeps the streams aligned whatever happens.
    const double u_miss = rng.uniform();
    const double n_cx = rng.normal(), n_cy = rng.normal(), n_w = rng.normal(), n_h = rng.normal();
    const double n_score = rng.normal();
    const double u_dup = rng.uniform();
    const double d_cx = rng.normal(), d_cy = rng.normal(), d_s = rng.normal();
    if (ov.visible_px < o.min_visible_px) continue;
    if (u_miss < o.missProbability(ov.occlusion())) continue;
    const Box& v = ov.visible_box;
    Detection d;
    d.class_id = ov.class_id;
    d.box.cx = v.cx + o.center_jitter * v.h * n_cx;
    d.box.cy = v.cy + o.center_jitter * v.h * n_cy;
    d.box.w = v.w * std::exp(o.size_jitter * n_w);
    d.box.h = v.h * std::exp(o.size_jitter * n_h);
    d.box = clipped(d.box);
    d.score = static_cast<float>(std::clamp(0.92 - 0.5 * ov.occlusion() + o.score_noise * n_score, 0.05, 0.99));
    if (d.box.area() <= 0.0) continue;
    out.push_back(d);
    if (u_dup < o.duplicate_rate) {
      Detection dup = d;
      dup.box.cx += 0.15 * d.box.w * d_cx;
      dup.box.cy += 0.15 * d.box.h * d_cy;
      dup.box.w *= std::exp(0.15 * d_s);
      dup.box.h *= std::exp(0.15 * d_s);
      dup.box = clipped(dup.box);
      dup.score = 0.6f * d.score;
      if (dup.box.area() > 0.0) out.push_back(dup);
    }
  }
  const int fps = rng.poisson(o.false_positives_per_frame);
  for (int i = 0; i < fps; ++i) {
    const double w = rng.uniform(20.0, 160.0), h = rng.uniform(20.0, 160.0);
    Detection d;
    d.box = clipped(Box{rng.uniform(0.0, size.width), rng.uniform(0.0, size.height), w, h});
    d.score = static_cast<float>(rng.uniform(0.3, 0.55));
    d.class_id = rng.bernoulli(0.5) ? kCocoPerson : kCocoCar;
    if (d.box.area() > 0.0) out.push_back(d);
  }
  return out;
}

}  // namespace stagvio::sim
