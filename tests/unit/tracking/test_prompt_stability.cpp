// Prompt stability without ground truth (tracking/prompt_stability.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "stagvio/tracking/passthrough_prompt_tracker.hpp"
#include "stagvio/tracking/prompt_stability.hpp"

namespace stagvio::tracking {
namespace {

Prompt prompt(int id, double cx, double cy, double w, double h, TrackStatus s = TrackStatus::kConfirmed) {
  Prompt p;
  p.track_id = id;
  p.box = Box{cx, cy, w, h};
  p.status = s;
  return p;
}

TEST(PromptStability, ConstantVelocityIsSteadyAndAlternatingNoiseIsMeasured) {
  std::vector<Prompts> smooth, noisy;
  for (int t = 0; t < 20; ++t) {
    smooth.push_back({prompt(7, 100 + 3.0 * t, 50 - 1.0 * t, 40, 80)});
    // +-1 px in x around constant velocity, +-1 % in height: second differences of 4 px and ~4 %.
    const double s = (t % 2 == 0) ? 1.0 : -1.0;
    noisy.push_back({prompt(7, 100 + 3.0 * t + s, 50, 40, 80 * std::exp(0.01 * s))});
  }
  const PromptStability a = measurePromptStability(smooth, false);
  EXPECT_EQ(a.tracks, 1);
  EXPECT_EQ(a.samples, 18);
  EXPECT_NEAR(a.center_jitter_px, 0.0, 1e-9);
  EXPECT_NEAR(a.size_jitter_pct, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(a.mean_track_length, 20.0);
  const PromptStability b = measurePromptStability(noisy, false);
  EXPECT_NEAR(b.center_jitter_px, 4.0, 1e-9);
  EXPECT_NEAR(b.center_jitter_rel, 4.0 / 80.0, 1e-3);
  EXPECT_NEAR(b.size_jitter_pct, 4.0, 1e-6);
}

TEST(PromptStability, FrameLocalIdsAreChainedAndAMissEndsTheChain) {
  // Raw detections through the pass-through (frame-local ids 0, 1): two people, one missed at frame 5.
  PassthroughPromptTracker raw;
  std::vector<Prompts> frames;
  for (int t = 0; t < 10; ++t) {
    Detections d;
    if (t != 5) d.push_back(Detection{Box{100 + 2.0 * t, 100, 30, 60}, 0.9f, 0});
    d.push_back(Detection{Box{300 - 2.0 * t, 120, 30, 60}, 0.9f, 0});
    frames.push_back(raw.update(t * 100'000'000LL, {640, 480}, d));
  }
  const PromptStability chained = measurePromptStability(frames, true);
  EXPECT_EQ(chained.tracks, 3);  // the second person, the first before and after the miss
  EXPECT_EQ(chained.prompts, 19);
  EXPECT_NEAR(chained.center_jitter_px, 0.0, 1e-9);
  // By the frame-local ids instead, id 0 jumps between the people at the miss: jitter appears.
  EXPECT_GT(measurePromptStability(frames, false).center_jitter_px, 10.0);
}

TEST(PromptStability, TentativePromptsAreNotCountedUnlessAsked) {
  std::vector<Prompts> frames;
  for (int t = 0; t < 6; ++t)
    frames.push_back({prompt(1, 10.0 * t, 0, 20, 20, t < 2 ? TrackStatus::kTentative : TrackStatus::kConfirmed)});
  EXPECT_EQ(measurePromptStability(frames, false).prompts, 4);
  PromptStabilityOptions o;
  o.include_tentative = true;
  EXPECT_EQ(measurePromptStability(frames, false, o).prompts, 6);
  o.chain_min_iou = 0.0;
  EXPECT_THROW(measurePromptStability(frames, true, o), InvalidArgumentError);
}

TEST(PromptStability, LinksBridgeShortGapsAndDropFlicker) {
  std::vector<Detections> frames(12);
  for (int t = 0; t < 12; ++t) {
    if (t != 4 && t != 5) frames[t].push_back(Detection{Box{100 + 2.0 * t, 100, 30, 60}, 0.9f, 0});
  }
  frames[3].push_back(Detection{Box{400, 300, 20, 20}, 0.4f, 0});  // a one-frame false positive
  // A second object seen at frames 0-2 and 9-11: the 6-frame gap is longer than max_gap.
  for (int t : {0, 1, 2, 9, 10, 11}) frames[t].push_back(Detection{Box{500, 100, 40, 80}, 0.8f, 0});
  const DetectionLinks l = linkDetections(frames);
  EXPECT_EQ(l.links, 3);
  EXPECT_EQ(l.detected_object_frames, 10 + 6);
  EXPECT_EQ(l.gap_object_frames, 2);
  ASSERT_EQ(l.frames[4].size(), 1u);
  EXPECT_NEAR(l.frames[4][0].box.cx, 108.0, 1e-9);  // interpolated between frames 3 and 6
  EXPECT_TRUE(l.frames[3].size() == 1u);           // the false positive is gone
  DetectionLinkOptions o;
  o.max_gap = 6;
  EXPECT_EQ(linkDetections(frames, o).links, 2);
  o.min_detections = 0;
  try {
    linkDetections(frames, o);
    FAIL() << "expected InvalidArgumentError";
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("min_detections"), std::string::npos);
  }
}

}  // namespace
}  // namespace stagvio::tracking
