#include "stagvio/pipeline/diagnostics.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace stagvio {
namespace {

/// RFC 4180 field: quoted (inner quotes doubled) when it holds a comma or a
/// quote, so that the column count stays fixed; a line break becomes a
/// space, so that every frame stays one line for line-based readers.
std::string csvField(const std::string& v) {
  std::string flat = v;
  for (char& c : flat)
    if (c == '\r' || c == '\n') c = ' ';
  if (flat.find_first_of(",\"") == std::string::npos) return flat;
  std::string q = "\"";
  for (const char c : flat) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + '"';
}

}  // namespace

std::string toString(const FrameDiagnostics& d) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1);
  os << "seq=" << d.seq << " det=" << d.detections << " prompts=" << d.prompts << " (coast "
     << d.prompts_coasting << ", seg " << d.prompts_segmented << ") masks=" << d.instance_masks
     << " enc=" << (d.encoder_ran ? 1 : 0) << " cover=" << 100.0 * d.mask_coverage_raw << "%->"
     << 100.0 * d.mask_coverage_refined << "% feat tracked=" << d.features_tracked
     << " masked=" << d.features_dropped_by_mask << " added=" << d.features_added
     << " total=" << d.features_total;
  if (d.stereo_matched) os << " stereo=" << d.features_stereo;
  os << " est=" << d.estimator_status << " seg=" << d.estimator_segment;
  if (!d.estimator_reason.empty()) os << " reason=" << d.estimator_reason;
  if (d.has_uncertainty) os << " std=" << std::setprecision(3) << d.position_std_m << "m " << d.observability << std::setprecision(1);
  if (d.frames_missing_before > 0) os << " missing_before=" << d.frames_missing_before;
  os << std::setprecision(2) << " | ms det=" << d.timings.detect_ms << " prm=" << d.timings.prompt_ms
     << " enc=" << d.timings.encode_ms << " dec=" << d.timings.decode_ms << " ref=" << d.timings.refine_ms
     << " klt=" << d.timings.track_features_ms << " red=" << d.timings.redistribute_ms
     << " est=" << d.timings.estimate_ms;
  if (d.stereo_matched) os << " stereo=" << d.timings.stereo_ms;
  os << " tot=" << d.timings.total_ms;
  return os.str();
}

std::string diagnosticsCsvHeader() {
  return "stamp_ns,seq,frames_missing_before,detections,prompts,prompts_segmented,prompts_coasting,"
         "instance_masks,encoder_ran,mask_coverage_raw,mask_coverage_refined,features_tracked,"
         "features_dropped_by_mask,features_added,features_total,estimator_status,estimator_segment,estimator_reason,detect_ms,prompt_ms,"
         "encode_ms,decode_ms,refine_ms,track_features_ms,redistribute_ms,estimate_ms,total_ms,"
         "camera_motion,camera_rotation_deg,gt_visible,raw_matched,raw_iou,raw_false,prompt_matched,prompt_iou,"
         "prompt_false,detector_missed,bridged,features_on_dynamic,dropped_on_static,dynamic_landmarks,features_stereo,stereo_ms,position_std_m,yaw_std_deg,"
         "scale_std,observability,estimator_message";
}

std::string toCsvRow(const FrameDiagnostics& d) {
  std::ostringstream os;
  os << d.stamp << ',' << d.seq << ',' << d.frames_missing_before << ',' << d.detections << ',' << d.prompts
     << ',' << d.prompts_segmented << ',' << d.prompts_coasting << ',' << d.instance_masks << ','
     << (d.encoder_ran ? 1 : 0) << ',' << std::setprecision(6) << d.mask_coverage_raw << ','
     << d.mask_coverage_refined << ',' << d.features_tracked << ',' << d.features_dropped_by_mask << ','
     << d.features_added << ',' << d.features_total << ',' << d.estimator_status << ','
     << d.estimator_segment << ',' << d.estimator_reason << ','
     << d.timings.detect_ms << ',' << d.timings.prompt_ms << ',' << d.timings.encode_ms << ','
     << d.timings.decode_ms << ',' << d.timings.refine_ms << ',' << d.timings.track_features_ms << ','
     << d.timings.redistribute_ms << ',' << d.timings.estimate_ms << ',' << d.timings.total_ms;
  os << ',' << d.camera_motion << ',' << d.camera_rotation_deg;
  if (d.has_prompt_quality) {
    os << ',' << d.gt_visible << ',' << d.raw_matched << ',' << d.raw_iou << ',' << d.raw_false << ','
       << d.prompt_matched << ',' << d.prompt_iou << ',' << d.prompt_false << ',' << d.detector_missed << ','
       << d.bridged;
  } else {
    os << ",,,,,,,,,";
  }
  os << ',';
  if (d.has_dynamic_truth) {
    os << d.features_on_dynamic << ',' << d.dropped_on_static << ',' << d.dynamic_landmarks;
  } else {
    os << ",,";
  }
  os << ',';
  if (d.stereo_matched) os << d.features_stereo << ',' << d.timings.stereo_ms;
  else os << ',';
  os << ',';
  if (d.has_uncertainty) {
    os << d.position_std_m << ',' << d.yaw_std_deg << ',';
    if (std::isfinite(d.scale_std)) os << d.scale_std;
    os << ',' << d.observability;
  } else {
    os << ",,,";
  }
  os << ',' << csvField(d.estimator_message);
  return os.str();
}

}  // namespace stagvio
