#pragma once
/// \file tracking/prompt_stability.hpp
/// Prompt stability on real video, where there is no ground truth: how
/// steady the prompts of a Track-to-Prompt stage are along their tracks,
/// how fragmented the tracks are, and a reference built from the detections
/// alone against which coverage can be scored (`stagvio prompts`, the
/// benchmark's Table 5; prompt_quality.hpp scores prompts against true boxes).
///
/// Stability (`measurePromptStability`), along each track over every three
/// consecutive frames t-1, t, t+1 in which the track has a counted prompt:
/// - centre jitter: RMS of |c_{t+1} - 2 c_t + c_{t-1}| (px). True walking or
///   driving is close to constant velocity at video rates, so this is mostly
///   detector (or filter) noise; it counts an object's real acceleration too.
/// - relative centre jitter: the same with each sample divided by the box
///   height at t (dimensionless; comparable across object sizes).
/// - size jitter: RMS of |second difference of (ln w, ln h)|, in percent
///   (the same definition as PromptQuality::size_jitter_pct without truth).
/// - fragmentation: distinct tracks and counted prompts per track. Prompts
///   with frame-local ids (raw detections, PassthroughPromptTracker) are
///   chained first: frame to frame, one-to-one, greedily in detection order,
///   each to the unused previous box of highest IoU >= `chain_min_iou`; a
///   missed frame ends the chain.
///
/// Reference (`linkDetections`): the detections linked into object "links"
/// across short gaps (greedy by IoU against each link's last detected box,
/// up to `max_gap` undetected frames), links with fewer than
/// `min_detections` detections dropped as likely false positives, the
/// undetected interior frames filled by linear interpolation. A reference
/// object-frame is one frame of one link. It is built from the detections,
/// so raw detections cover every detected reference frame by construction
/// and miss exactly the gap frames; it cannot see objects the detector never
/// found nor gaps longer than `max_gap`.

#include <vector>

#include "stagvio/core/detection.hpp"
#include "stagvio/core/prompt.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/export.hpp"
#include "stagvio/tracking/prompt_quality.hpp"

namespace stagvio::tracking {

struct STAGVIO_EXPORT PromptStabilityOptions {
  /// Chaining of frame-local ids: a link needs IoU >= this with the previous frame's box, in (0, 1].
  double chain_min_iou = 0.5;
  /// Count tentative prompts (the Pipeline does not segment them).
  bool include_tentative = false;
  Status validate() const;
};

struct PromptStability {
  double center_jitter_px = 0.0;   ///< px, RMS second difference of the box centre along a track
  double center_jitter_rel = 0.0;  ///< the same over the box height at the middle frame
  double size_jitter_pct = 0.0;    ///< %, RMS second difference of (ln w, ln h)
  int samples = 0;                 ///< triples of consecutive frames behind the jitters
  int tracks = 0;                  ///< distinct tracks (ids or chains) with a counted prompt
  double mean_track_length = 0.0;  ///< counted prompts per track, frames
  int prompts = 0;                 ///< counted prompts
};

/// `frames[t]` holds the prompts of frame t (frames consecutive). With
/// `chain_by_iou` the ids are derived by chaining (for frame-local ids),
/// otherwise `Prompt::track_id` is the track. Throws InvalidArgumentError
/// for invalid options.
STAGVIO_EXPORT PromptStability measurePromptStability(const std::vector<Prompts>& frames, bool chain_by_iou,
                                                      const PromptStabilityOptions& options = {});

struct STAGVIO_EXPORT DetectionLinkOptions {
  double min_iou = 0.3;    ///< a detection continues a link whose last box it overlaps at IoU >= this, in (0, 1]
  int max_gap = 3;         ///< undetected frames a link may bridge, >= 0
  int min_detections = 3;  ///< links with fewer detections are dropped, >= 1
  Status validate() const;
};

struct DetectionLinks {
  /// Per frame, the reference objects (object_id = link id, all visible).
  std::vector<std::vector<GroundTruthBox>> frames;
  int links = 0;                   ///< kept links
  int detected_object_frames = 0;  ///< reference object-frames with the link's detection
  int gap_object_frames = 0;       ///< interior frames without it (box interpolated)
};

/// Links the detections of consecutive frames into the reference described
/// above. Throws InvalidArgumentError for invalid options.
STAGVIO_EXPORT DetectionLinks linkDetections(const std::vector<Detections>& frames,
                                             const DetectionLinkOptions& options = {});

}  // namespace stagvio::tracking
