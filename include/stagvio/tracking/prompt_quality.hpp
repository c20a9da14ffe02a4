#pragma once
/// \file tracking/prompt_quality.hpp
/// Prompt-quality metrics of a Track-to-Prompt stage against ground-truth
/// object boxes: how well, how steadily and how often the objects are
/// prompted. Used by the tests and benchmarks of the prompt trackers.
///
/// Per frame, the prompts are matched one-to-one to the visible ground-truth
/// objects by a global assignment on 1 - IoU (hungarian.hpp) gated at
/// `min_iou`. Over the sequence:
/// - availability: matched / visible object-frames. Frames where the
///   detector missed a visible object count, so a tracker that bridges
///   misses scores higher than raw detections.
/// - mean IoU and mean centre error (px) over the matched object-frames.
/// - jitter: RMS over objects and frames of the norm of the second
///   difference of the centre error e_t = c_prompt,t - c_gt,t, i.e.
///   |e_{t+1} - 2 e_t + e_{t-1}| (px), over every three consecutive frames
///   in which the object was matched. It equals the second difference of
///   the prompt centre when the true motion has constant velocity and, unlike
///   it, does not count the object's own acceleration as jitter.
/// - id switches: times the matched prompt's track id differs from the one
///   matched to the same object in the object's previous matched frame
///   (meaningless for trackers with frame-local ids, e.g. passthrough).
/// - unmatched prompts: prompts matched to no visible object (false
///   prompts, or coasting beyond the object's visibility).
/// - size jitter: RMS over the same triples of the norm of the second
///   difference of the log-size error (ln w_prompt - ln w_gt,
///   ln h_prompt - ln h_gt), in percent (a box whose size wobbles by +-1 %
///   against the truth from frame to frame scores about 4 %).
/// - miss rate: 1 - availability (visible object-frames with no prompt).
/// - false-prompt rate: unmatched prompts / counted prompts.
///
/// `PromptQualityComparison` scores raw detections and prompts on the same
/// frames and counts the object-frames the detector missed that a prompt
/// still covered (the bridging rate).

#include <map>
#include <string>
#include <vector>

#include "stagvio/core/box.hpp"
#include "stagvio/core/detection.hpp"
#include "stagvio/core/time.hpp"
#include "stagvio/export.hpp"
#include "stagvio/core/prompt.hpp"
#include "stagvio/core/status.hpp"

namespace stagvio::tracking {

/// One ground-truth object in one frame.
struct GroundTruthBox {
  int object_id = -1;    ///< stable across frames
  Box box;               ///< the box prompts are scored against, px
  bool visible = true;   ///< counted in availability; invisible objects are ignored
};

struct STAGVIO_EXPORT PromptQualityOptions {
  double min_iou = 0.1;             ///< a prompt matches an object only at IoU >= this, in (0, 1]
  bool include_tentative = false;   ///< count tentative prompts (the Pipeline does not segment them)
  Status validate() const;
};

struct PromptQuality {
  double mean_iou = 0.0;             ///< over matched object-frames
  double mean_center_error_px = 0.0; ///< px, over matched object-frames
  double jitter_rms_px = 0.0;        ///< px, RMS second difference of the centre error
  double availability = 0.0;         ///< matched / visible object-frames, in [0, 1]
  double size_jitter_pct = 0.0;      ///< %, RMS second difference of the log-size error
  double miss_rate = 0.0;            ///< 1 - availability, in [0, 1]
  double false_prompt_rate = 0.0;    ///< unmatched / counted prompts, in [0, 1]
  int visible_object_frames = 0;
  int matched_object_frames = 0;
  int jitter_samples = 0;
  int id_switches = 0;
  int unmatched_prompts = 0;
  int prompts = 0;                   ///< prompts counted (tentative ones only with include_tentative)
};

/// One frame's share of the metrics, for per-frame logs.
struct PromptFrameQuality {
  int visible = 0;    ///< visible objects
  int matched = 0;    ///< of them matched by a prompt
  int prompts = 0;    ///< counted prompts
  int unmatched = 0;  ///< counted prompts matched to no visible object
  double mean_iou = 0.0;  ///< over the matched objects (0 when none)
  std::vector<int> matched_object_ids;  ///< ascending
  std::vector<double> matched_ious;     ///< IoU of each, in the order of matched_object_ids
};

/// Accumulates frames one at a time (frames must be added in order and
/// consecutively: the jitter uses neighbouring frames).
class STAGVIO_EXPORT PromptQualityAccumulator {
 public:
  /// Throws InvalidArgumentError for invalid options.
  explicit PromptQualityAccumulator(const PromptQualityOptions& options = {});
  /// Returns a non-OK Status (and changes nothing) if a ground-truth object
  /// id repeats within the frame or a box is not finite.
  Status addFrame(const std::vector<GroundTruthBox>& truth, const Prompts& prompts);
  PromptQuality result() const;
  /// The last frame added (empty before the first).
  const PromptFrameQuality& lastFrame() const { return last_; }

 private:
  struct ObjectHistory {
    int last_frame = -1;          ///< frame index of the last match
    double ex1 = 0, ey1 = 0;      ///< error at last_frame
    double ex2 = 0, ey2 = 0;      ///< error at the match before (valid if run >= 2)
    double lw1 = 0, lh1 = 0, lw2 = 0, lh2 = 0;  ///< log-size errors, the same frames
    int run = 0;                  ///< consecutive matched frames ending at last_frame
    int last_track_id = -1;
  };
  PromptQualityOptions options_;
  std::vector<std::pair<int, ObjectHistory>> history_;  ///< small: by object id
  int frame_ = 0;
  double iou_sum_ = 0.0, center_sum_ = 0.0, jitter_sq_sum_ = 0.0, size_jitter_sq_sum_ = 0.0;
  PromptQuality q_;
  PromptFrameQuality last_;
};

/// Raw detections and prompts scored side by side on the same frames.
struct PromptQualityComparisonResult {
  PromptQuality raw;      ///< the detections, each a confirmed prompt
  PromptQuality prompts;  ///< the tracker's prompts
  int detector_missed = 0;   ///< visible object-frames no detection matched
  int bridged = 0;           ///< of them, matched by a prompt
  double bridging_rate = 0.0;  ///< bridged / detector_missed, in [0, 1] (0 when nothing was missed)
  /// Paired accuracy: over the object-frames matched by a detection AND a
  /// prompt, the mean IoU of each (the two means above are over different
  /// object-frames: prompts also cover bridged, mostly hidden objects).
  int paired_object_frames = 0;
  double paired_iou_raw = 0.0;
  double paired_iou_prompts = 0.0;
  /// Mean IoU of the prompts on the bridged object-frames, against the
  /// amodal box (0 when none): what bridging costs in accuracy.
  double bridged_iou = 0.0;
};

class STAGVIO_EXPORT PromptQualityComparison {
 public:
  explicit PromptQualityComparison(const PromptQualityOptions& options = {});
  /// Scores one frame; a non-OK Status (nothing changed) for bad truth or boxes.
  Status addFrame(const std::vector<GroundTruthBox>& truth, const Detections& detections, const Prompts& prompts);
  PromptQualityComparisonResult result() const;
  const PromptFrameQuality& lastRaw() const { return raw_.lastFrame(); }
  const PromptFrameQuality& lastPrompts() const { return prompts_.lastFrame(); }
  /// Object-frames missed by the detector in the last frame, and bridged.
  int lastDetectorMissed() const { return last_missed_; }
  int lastBridged() const { return last_bridged_; }

 private:
  PromptQualityAccumulator raw_, prompts_;
  int missed_ = 0, bridged_ = 0, last_missed_ = 0, last_bridged_ = 0;
  int paired_ = 0;
  double paired_raw_sum_ = 0.0, paired_prompt_sum_ = 0.0, bridged_iou_sum_ = 0.0;
};

/// Detections as the prompts of the "w/o stabilization" ablation: each a
/// confirmed prompt with a frame-local id (its index).
STAGVIO_EXPORT Prompts detectionsAsPrompts(const Detections& detections);

struct STAGVIO_EXPORT GroundTruthBoxesOptions {
  /// An object counts as visible when at least this share of its silhouette
  /// is visible (1 - occlusion), in [0, 1].
  double min_visible_fraction = 0.2;
  /// ... and at least this many pixels of it are (the simulated detector's
  /// min_visible_px: smaller objects are never detected), px, >= 0.
  int min_visible_px = 150;
  Status validate() const;
};

/// Reads the simulator's `mav0/stagvio/gt_boxes.csv` (docs/simulator.md):
/// per stamp (ns), the objects with their amodal box (clipped to the image
/// by the simulator) and `visible` from the options. Throws IoError for an
/// unreadable file or a malformed line (naming the line).
STAGVIO_EXPORT std::map<Timestamp, std::vector<GroundTruthBox>> readGroundTruthBoxes(
    const std::string& path, const GroundTruthBoxesOptions& options = {});

/// Convenience: all frames at once (`truth` and `prompts` of equal length).
/// Throws InvalidArgumentError for mismatched lengths or bad frames.
STAGVIO_EXPORT PromptQuality evaluatePromptQuality(const std::vector<std::vector<GroundTruthBox>>& truth,
                                                   const std::vector<Prompts>& prompts,
                                                   const PromptQualityOptions& options = {});

}  // namespace stagvio::tracking
