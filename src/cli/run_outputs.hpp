#pragma once
// `stagvio run`'s per-frame outputs: diagnostics.csv, states.csv, the
// trajectory, prompt quality against the simulator's boxes, and overlays.

#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <opencv2/videoio.hpp>
#include <string>
#include <unordered_set>
#include <vector>

#include "stagvio/core/nav_state.hpp"
#include "stagvio/estimation/estimator.hpp"
#include "stagvio/eval/trajectory.hpp"
#include "stagvio/pipeline/pipeline_interface.hpp"
#include "stagvio/tracking/prompt_quality.hpp"

namespace stagvio::cli {

class StagedFolder;

/// Overlays as a folder of PNGs or one video (FILE.avi / FILE.mp4), written
/// under a temporary name (a hidden sibling folder, FILE.partial-<pid>.avi)
/// and swapped in by commit(): a failing or interrupted run leaves earlier
/// overlays as they were, and old overlays are never mixed with new ones.
class Visualizer {
 public:
  explicit Visualizer(const std::string& target);
  ~Visualizer();
  void write(const cv::Mat& bgr, Timestamp stamp);
  /// Swaps the overlays into place; a video is first read back and its
  /// frames counted (OpenCV's writers do not report a full disk).
  void commit();

 private:
  std::string target_;
  bool video_ = false;
  std::unique_ptr<StagedFolder> folder_;
  std::string video_tmp_;
  long video_frames_ = 0;
  cv::VideoWriter writer_;
};

/// The estimate and its uncertainty at a tracked frame with a covariance
/// (summary.json "uncertainty").
struct UncertaintySample {
  Timestamp stamp = 0;  ///< the estimate's (IMU clock)
  int segment = 0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Zero();
  double position_std_m = 0.0, yaw_std_rad = 0.0, scale_std = 0.0;
  Eigen::Vector3d scale_baseline = Eigen::Vector3d::Zero();
  Timestamp scale_baseline_start = 0;
  estimation::Observability observability = estimation::Observability::kUnknown;
};

/// One frame's gate against the instance images (summary.json "gate_quality").
struct GateSample {
  Timestamp stamp = 0;
  int passed = 0, on_dynamic = 0, dropped = 0, dropped_on_static = 0, dynamic_landmarks = 0;
};

/// Sums over the processed frames, for summary.json.
struct RunTotals {
  long frames = 0, tracked = 0;
  FrameDiagnostics sums;  ///< timings, features and mask coverage summed
  long features_with_truth = 0, features_on_dynamic = 0;  ///< frames with instance images
  long stereo_frames = 0;  ///< frames the stereo matcher ran on (sums.features_stereo, timings.stereo_ms over them)
  long stereo_frame_features = 0;  ///< their features_total
  bool has_first = false;
  NavState first_tracked;  ///< the state at initialization
};

/// The output callback's work. Not thread-safe but for `keepImage`, which
/// the replaying thread may call while an AsyncPipeline's worker runs
/// `onOutput`.
class RunRecorder {
 public:
  using GroundTruthBoxes = std::map<Timestamp, std::vector<tracking::GroundTruthBox>>;
  /// `states` and `diagnostics` are open streams (staged files); `gt_boxes`
  /// the simulator's boxes (none: no prompt quality); `instances_dir` the
  /// simulator's instance images (<stamp>.png, 16-bit ids, 0 = static) or
  /// "" (no features_on_dynamic); `visualize` an overlay target or "".
  RunRecorder(std::ostream* states, std::ostream* diagnostics, std::optional<GroundTruthBoxes> gt_boxes,
              std::string instances_dir, const std::string& visualize);
  void onOutput(const PipelineOutput& o);
  /// The image of frame `seq`, for its overlay (no-op without --visualize).
  void keepImage(std::uint64_t seq, const cv::Mat& image);
  void commitOverlays();

  const RunTotals& totals() const { return totals_; }
  const eval::Trajectory& trajectory() const { return trajectory_; }
  const std::vector<UncertaintySample>& uncertainty() const { return uncertainty_; }
  const std::vector<GateSample>& gate() const { return gate_; }
  bool hasPromptQuality() const { return has_gt_boxes_; }
  bool hasDynamicTruth() const { return !instances_dir_.empty(); }
  tracking::PromptQualityComparisonResult promptQuality() const { return prompt_quality_.result(); }

 private:
  std::ostream* states_;
  std::ostream* diagnostics_;
  RunTotals totals_;
  eval::Trajectory trajectory_;
  std::vector<UncertaintySample> uncertainty_;
  std::vector<GateSample> gate_;
  std::unordered_set<FeatureId> leaked_tracks_;  ///< ids ever passed on a moving object's pixel
  std::vector<Eigen::Vector3d> positions_;
  bool has_gt_boxes_ = false;
  GroundTruthBoxes gt_boxes_;
  std::string instances_dir_;
  tracking::PromptQualityComparison prompt_quality_;
  std::unique_ptr<Visualizer> vis_;
  std::mutex vis_mutex_;
  std::deque<std::pair<std::uint64_t, cv::Mat>> vis_images_;
};

}  // namespace stagvio::cli
