#pragma once
/// \file pipeline/diagnostics.hpp
/// Per-frame record of what every stage did, for logs, plots and tuning.

#include <cstdint>
#include <iosfwd>
#include <string>

#include "stagvio/export.hpp"
#include "stagvio/core/time.hpp"

namespace stagvio {

/// Wall-clock time spent in each stage for one frame, milliseconds.
struct StageTimings {
  double detect_ms = 0.0;
  double prompt_ms = 0.0;
  double encode_ms = 0.0;  ///< 0 on frames that reuse the cached embedding
  double decode_ms = 0.0;
  double refine_ms = 0.0;
  double track_features_ms = 0.0;
  double redistribute_ms = 0.0;
  double stereo_ms = 0.0;  ///< the left-right matcher (0 on mono frames)
  double estimate_ms = 0.0;
  double total_ms = 0.0;

  /// Sums per stage (run totals).
  StageTimings& operator+=(const StageTimings& o) {
    detect_ms += o.detect_ms;
    prompt_ms += o.prompt_ms;
    encode_ms += o.encode_ms;
    decode_ms += o.decode_ms;
    refine_ms += o.refine_ms;
    track_features_ms += o.track_features_ms;
    redistribute_ms += o.redistribute_ms;
    stereo_ms += o.stereo_ms;
    estimate_ms += o.estimate_ms;
    total_ms += o.total_ms;
    return *this;
  }
};

struct FrameDiagnostics {
  Timestamp stamp = 0;
  std::uint64_t seq = 0;
  std::uint64_t frames_missing_before = 0;  ///< seq gap to the previous accepted frame
  int detections = 0;
  int prompts = 0;            ///< all prompts the tracker returned
  int prompts_segmented = 0;  ///< prompts passed to the segmenter
  int prompts_coasting = 0;
  int instance_masks = 0;
  bool encoder_ran = false;
  double mask_coverage_raw = 0.0;      ///< share of dynamic pixels in M_t
  double mask_coverage_refined = 0.0;  ///< share in M_t^ref
  int features_tracked = 0;            ///< survived KLT into this frame
  int features_dropped_by_mask = 0;    ///< Eq. 7
  int features_added = 0;              ///< by the redistributor
  int features_total = 0;              ///< passed to the estimator
  /// The stereo matcher ran on this frame (a stereo pipeline's frame with a
  /// right image). False: the CSV cells features_stereo and stereo_ms are empty.
  bool stereo_matched = false;
  int features_stereo = 0;             ///< of features_total, with a cam1 observation
  std::string estimator_status;
  int estimator_segment = 0;       ///< estimation::EstimatorOutput::segment
  std::string estimator_reason;    ///< estimation::EstimatorOutput::reason ("" when nominal)
  /// estimation::EstimatorOutput::message: why the frame is not tracking
  /// (while initializing: every refusal, e.g. "visual-inertial: scale not
  /// observable ..."), or a degraded / restart note; "" when nominal. The
  /// last CSV column, quoted when it holds a comma or a quote (RFC 4180),
  /// line breaks written as spaces (one line per frame).
  std::string estimator_message;
  /// How sure the estimate is (estimation::StateUncertainty): filled when
  /// the estimator gave a covariance for this frame; the CSV cells
  /// position_std_m, yaw_std_deg, scale_std and observability are empty
  /// otherwise (scale_std also when the window was too short to judge it).
  bool has_uncertainty = false;
  double position_std_m = 0.0;  ///< sqrt(trace) of the position covariance, m
  double yaw_std_deg = 0.0;
  double scale_std = 0.0;       ///< relative; NaN when not judged
  std::string observability;    ///< "good", "weak_scale", "weak_yaw"
  /// Camera-motion hint given to the trackers: "none", "gyro" or "image".
  std::string camera_motion = "none";
  double camera_rotation_deg = 0.0;  ///< angle of the gyro hint's R_cam_prev_cam_cur, deg
  StageTimings timings;

  /// Prompt quality against ground-truth boxes (tracking/prompt_quality.hpp),
  /// filled by hosts that have them (`stagvio run` on simulated data);
  /// the CSV cells are empty when `has_prompt_quality` is false.
  bool has_prompt_quality = false;
  int gt_visible = 0;          ///< visible true objects
  int raw_matched = 0;         ///< of them matched by a raw detection
  double raw_iou = 0.0;        ///< mean IoU of those matches
  int raw_false = 0;           ///< detections matched to no visible object
  int prompt_matched = 0;      ///< visible objects matched by a prompt
  double prompt_iou = 0.0;
  int prompt_false = 0;        ///< prompts matched to no visible object
  int detector_missed = 0;     ///< visible objects no detection matched
  int bridged = 0;             ///< of them, matched by a prompt

  /// The gate against ground-truth instance images (docs/frontend.md, "Gate
  /// quality"), filled by hosts that have them; the CSV cells are empty when false.
  bool has_dynamic_truth = false;
  int features_on_dynamic = 0;  ///< of features_total, on a moving object's pixel (the dynamic leak)
  int dropped_on_static = 0;    ///< of features_dropped_by_mask, on a static pixel (the static loss)
  /// Of features_total, those whose track had an observation on a moving
  /// object's pixel at this or an earlier frame: landmarks in the window
  /// that carry a dynamic observation.
  int dynamic_landmarks = 0;
};

/// One line, key=value pairs, for logs.
STAGVIO_EXPORT std::string toString(const FrameDiagnostics& d);
/// Column names matching `toCsvRow`.
STAGVIO_EXPORT std::string diagnosticsCsvHeader();
STAGVIO_EXPORT std::string toCsvRow(const FrameDiagnostics& d);

}  // namespace stagvio
