#pragma once
// `stagvio run`'s summary: summary.json and the lines it prints.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "run_outputs.hpp"
#include "stagvio/dataset/dataset.hpp"
#include "stagvio/dataset/replay.hpp"
#include "stagvio/pipeline/async_pipeline.hpp"

namespace stagvio::cli {

/// Resident memory, MiB: now (Linux /proc; -1 elsewhere), and the process's peak.
double rssMiB();
double peakRssMiB();

/// Everything a run's summary reports.
struct RunFacts {
  std::string mode;
  bool async = false, realtime = false, no_wheel = false, mono = false;
  Duration td = 0;
  double g_norm = 9.81;  ///< the config's, m/s^2
  double wall_s = 0.0;
  double rss_start = -1, rss_p10 = -1, rss_p50 = -1, rss_end = -1, rss_peak = -1;
  dataset::ReplayResult replay;
  PipelineStats stats;
  estimation::EstimatorReport estimator;
  std::optional<AsyncStats> async_stats;
  /// A replay detector's file and what of it the frames used.
  struct ReplayDetections {
    std::string file;
    std::size_t detections = 0, stamps = 0, frames_asked = 0, frames_matched = 0;
  };
  std::optional<ReplayDetections> replay_detections;
  std::vector<std::string> config_warnings;  ///< Config::warnings
};

/// summary.json (keys in a fixed order) and the printed lines. Reads the
/// dataset's ground truth for the ATE and the initialization's errors; a bad
/// ground-truth file is reported, it does not fail the run.
class RunSummary {
 public:
  RunSummary(const RunFacts& facts, const RunRecorder& recorder, dataset::IDataset& ds);
  const nlohmann::ordered_json& json() const { return json_; }
  const std::vector<std::string>& lines() const { return lines_; }

 private:
  nlohmann::ordered_json json_;
  std::vector<std::string> lines_;
};

}  // namespace stagvio::cli
