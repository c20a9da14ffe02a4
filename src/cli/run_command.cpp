// `stagvio run`: the whole pipeline on a dataset folder.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <unistd.h>

#include "commands.hpp"
#include "stagvio/backend/sliding_window_estimator.hpp"
#include "stagvio/config.hpp"
#include "stagvio/dataset/euroc_dataset.hpp"
#include "stagvio/eval/evaluation.hpp"
#include "stagvio/eval/trajectory_io.hpp"
#include "stagvio/stage_factory.hpp"
#include "stagvio/visualization.hpp"

namespace stagvio::cli {

namespace fs = std::filesystem;

namespace {

struct RunArgs {
  std::string dataset, config, out, mode = "stag", visualize, detections;
  long max_frames = -1;
  bool quiet = false;
  bool init_from_gt = false;
};

std::string tumStamp(Timestamp t) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%lld.%09lld", static_cast<long long>(t / kNanosPerSecond),
                static_cast<long long>(t % kNanosPerSecond));
  return buf;
}

// The ground-truth state (EuRoC columns: p, q wxyz, v, b_w, b_a) of the first
// row at or after `stamp`.
NavState groundTruthStateAt(const std::string& path, Timestamp stamp) {
  std::ifstream f(path);
  if (!f) throw IoError("cannot read " + path);
  std::string line;
  std::size_t n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::vector<double> v;
    std::istringstream is(line);
    std::string field;
    Timestamp t = 0;
    bool first = true;
    try {
      while (std::getline(is, field, ',')) {
        if (first) {
          t = static_cast<Timestamp>(std::stoll(field));
          first = false;
        } else {
          v.push_back(std::stod(field));
        }
      }
    } catch (const std::exception&) {
      throw IoError(path + ":" + std::to_string(n) + ": bad number '" + field + "'");
    }
    if (v.size() < 16) throw IoError(path + ":" + std::to_string(n) + ": expected 17 EuRoC ground-truth columns");
    if (t < stamp) continue;
    NavState s;
    s.stamp = t;
    s.T_world_body = Pose3(Eigen::Quaterniond(v[3], v[4], v[5], v[6]), Eigen::Vector3d(v[0], v[1], v[2]));
    s.v_world = Eigen::Vector3d(v[7], v[8], v[9]);
    s.bias_gyro = Eigen::Vector3d(v[10], v[11], v[12]);
    s.bias_accel = Eigen::Vector3d(v[13], v[14], v[15]);
    return s;
  }
  throw IoError(path + ": no ground truth at or after t=" + std::to_string(stamp) + " ns");
}

// The paper's comparisons as one switch (see `stagvio run --help`).
void applyMode(const std::string& mode, Config* c) {
  if (mode == "stag") return;
  if (mode == "no-stabilization") {
    c->prompt_tracker_type = "passthrough";  // raw detections become prompts
  } else if (mode == "baseline") {
    c->detector_type = "none";  // no masking at all: VINS-Mono's front-end
    c->mask_refiner_type = "identity";
    c->redistributor_type = "vins";
  } else {
    throw InvalidArgumentError("--mode must be stag, no-stabilization or baseline (got '" + mode + "')");
  }
}

class Visualizer {
 public:
  explicit Visualizer(const std::string& target) : target_(target) {
    const std::string ext = fs::path(target).extension().string();
    video_ = ext == ".avi" || ext == ".mp4";
    if (!video_) {
      std::error_code ec;
      fs::create_directories(target, ec);
      if (ec) throw IoError("--visualize: cannot create " + target + ": " + ec.message());
    }
  }
  void write(const cv::Mat& bgr, Timestamp stamp) {
    if (!video_) {
      const std::string p = (fs::path(target_) / (std::to_string(stamp) + ".png")).string();
      if (!cv::imwrite(p, bgr)) throw IoError("--visualize: cannot write " + p);
      return;
    }
    if (!writer_.isOpened()) {
      const int fourcc = fs::path(target_).extension() == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                                                  : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
      if (!writer_.open(target_, fourcc, 20.0, bgr.size())) {
        throw IoError("--visualize: OpenCV cannot open a video writer for " + target_ + " (try a folder instead)");
      }
    }
    writer_ << bgr;
  }

 private:
  std::string target_;
  bool video_ = false;
  cv::VideoWriter writer_;
};

int runDataset(const RunArgs& a) {
  EurocDataset ds(a.dataset);
  const std::string config_path = a.config.empty() ? ds.configPath() : a.config;
  if (config_path.empty()) {
    throw ConfigError(a.dataset + " has no config.yaml: pass --config FILE (e.g. config/euroc.yaml)");
  }
  Config config = loadConfig(config_path);
  if (!a.detections.empty()) {
    config.detector_type = "replay";
    config.replay_detections_file = a.detections;
  } else if (config.detector_type == "replay" && !fs::exists(config.replay_detections_file) &&
             !ds.detectionsPath().empty()) {
    config.replay_detections_file = ds.detectionsPath();  // the dataset's own simulated detections
  }
  if (config.segmenter_type == "oracle" && !fs::is_directory(config.oracle_instances_dir) &&
      !ds.instancesDir().empty()) {
    config.oracle_instances_dir = ds.instancesDir();
  }
  applyMode(a.mode, &config);
  Pipeline pipeline = Pipeline::fromConfig(config);
  if (a.init_from_gt) {
    auto* swe = dynamic_cast<SlidingWindowEstimator*>(pipeline.stages().estimator.get());
    if (swe == nullptr) throw InvalidArgumentError("--init-from-gt needs estimator type sliding_window");
    if (ds.groundTruthPath().empty()) throw IoError(a.dataset + ": --init-from-gt but the dataset has no ground truth");
    throwIfError(swe->setInitialState(groundTruthStateAt(ds.groundTruthPath(), ds.imageEntry(0).stamp + config.td)));
  }

  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) throw IoError("cannot create output folder " + a.out + ": " + ec.message());
  const fs::path out(a.out);
  std::ofstream traj_file(out / "trajectory.tum"), diag_file(out / "diagnostics.csv");
  if (!traj_file || !diag_file) throw IoError("cannot write into " + a.out);
  traj_file << "# stagvio " << a.mode << ": t[s] x y z qx qy qz qw (T_world_body)\n";
  diag_file << diagnosticsCsvHeader() << '\n';
  std::unique_ptr<Visualizer> vis;
  if (!a.visualize.empty()) vis = std::make_unique<Visualizer>(a.visualize);

  eval::Trajectory estimate;
  std::vector<Eigen::Vector3d> positions;
  bool has_first = false;
  NavState first_tracked;  // the state at initialization
  FrameDiagnostics sums;
  long frames = 0, tracked = 0;
  cv::Mat current_image;
  pipeline.setOutputCallback([&](const PipelineOutput& o) {
    ++frames;
    diag_file << toCsvRow(o.diagnostics) << '\n';
    const StageTimings& t = o.diagnostics.timings;
    sums.timings.detect_ms += t.detect_ms;
    sums.timings.prompt_ms += t.prompt_ms;
    sums.timings.encode_ms += t.encode_ms;
    sums.timings.decode_ms += t.decode_ms;
    sums.timings.refine_ms += t.refine_ms;
    sums.timings.track_features_ms += t.track_features_ms;
    sums.timings.redistribute_ms += t.redistribute_ms;
    sums.timings.estimate_ms += t.estimate_ms;
    sums.timings.total_ms += t.total_ms;
    sums.features_total += o.diagnostics.features_total;
    sums.mask_coverage_refined += o.diagnostics.mask_coverage_refined;
    if (o.estimate.status == EstimatorStatus::kTracking) {
      ++tracked;
      if (!has_first) {
        first_tracked = o.estimate.state;
        has_first = true;
      }
      const Pose3& T = o.estimate.state.T_world_body;
      const Eigen::Quaterniond& q = T.rotation();
      traj_file << tumStamp(o.stamp) << std::setprecision(9) << ' ' << T.translation().x() << ' '
                << T.translation().y() << ' ' << T.translation().z() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z()
                << ' ' << q.w() << '\n';
      estimate.stamps.push_back(o.stamp);
      estimate.T_world_body.push_back(T);
      positions.push_back(T.translation());
    }
    if (vis) vis->write(drawPipelineOverlay(current_image, o, positions), o.stamp);
  });

  const std::size_t n = a.max_frames >= 0 ? std::min<std::size_t>(ds.imageCount(), a.max_frames) : ds.imageCount();
  const bool tty = !a.quiet && isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  std::uint64_t imu_rejected = 0, images_missing = 0;
  ImuSample pending;
  bool has_pending = ds.nextImu(&pending);
  for (std::size_t i = 0; i < n; ++i) {
    const EurocImageEntry& entry = ds.imageEntry(i);
    // IMU up to the image's time in the IMU clock (t_imu = t_cam + td).
    const Timestamp until = entry.stamp + config.td;
    while (has_pending && pending.stamp <= until) {
      if (Status s = pipeline.onImu(pending); !s.ok()) {
        if (++imu_rejected <= 5) std::cerr << "stagvio run: IMU sample skipped: " << s.message() << '\n';
      }
      has_pending = ds.nextImu(&pending);
    }
    ImageFrame frame;
    try {
      frame = ds.loadImage(i);
    } catch (const IoError& e) {
      // Documented recovery: a missing frame is skipped (reported, and the
      // pipeline sees the gap in seq).
      if (++images_missing <= 5) std::cerr << "stagvio run: frame skipped: " << e.what() << '\n';
      continue;
    }
    current_image = frame.image;
    if (Status s = pipeline.onImage(frame); !s.ok()) {
      throw Error("frame " + entry.path + ": " + s.toString());
    }
    if (tty && (i % 5 == 0 || i + 1 == n)) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double seq_s = toSeconds(entry.stamp - ds.imageEntry(0).stamp);
      const int bar = static_cast<int>(30.0 * (i + 1) / n);
      std::cerr << "\r[" << std::string(bar, '#') << std::string(30 - bar, '.') << "] " << (i + 1) << '/' << n << "  "
                << std::fixed << std::setprecision(1) << (i + 1) / std::max(el, 1e-9) << " fps  "
                << std::setprecision(2) << seq_s / std::max(el, 1e-9) << "x real time" << std::flush;
    }
  }
  if (tty) std::cerr << '\n';
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (frames == 0) throw Error("no frame was processed");
  const double seq_s = toSeconds(ds.imageEntry(n - 1).stamp - ds.imageEntry(0).stamp);

  // Accuracy against the dataset's ground truth, when it has one.
  std::ostringstream ate_json;
  std::string ate_line;
  const std::string gt_path = ds.groundTruthPath();
  if (!gt_path.empty() && estimate.stamps.size() >= 3) {
    eval::EvalOptions eo;
    eo.alignment.method = eval::AlignmentMethod::kPosYaw;  // 4-DoF: what VIO can observe
    try {
      // A bad ground-truth file must not lose the run's outputs.
      const eval::Trajectory gt = eval::readTrajectory(gt_path);
      const eval::EvalResult r = eval::evaluate(gt, estimate, eo, a.mode);
      std::ostringstream os;
      os << std::fixed << std::setprecision(4) << "ATE (posyaw-aligned) RMSE " << r.ate.rmse << " m over "
         << r.ate.n << " poses, max " << r.ate.max << " m";
      ate_line = os.str();
      ate_json << ", \"ate_rmse_m\": " << r.ate.rmse << ", \"ate_max_m\": " << r.ate.max << ", \"ate_poses\": " << r.ate.n;
    } catch (const Error& e) {
      ate_line = std::string("ATE not computed: ") + e.what();
    }
  }

  // How the sliding-window estimator initialized (docs/initialization.md).
  std::ostringstream init_json;
  std::string init_line;
  if (const auto* swe = dynamic_cast<const SlidingWindowEstimator*>(pipeline.stages().estimator.get())) {
    const InitializationReport& r = swe->lastInitializationReport();
    std::ostringstream os;
    os << std::fixed << std::setprecision(3);
    if (has_first) {
      const double t_init = toSeconds(first_tracked.stamp - ds.imageEntry(0).stamp);
      os << "initialized (" << (r.method.empty() ? "?" : r.method) << ") " << t_init << " s after the first frame";
      init_json << std::fixed << std::setprecision(4) << ", \"init_method\": \"" << r.method
                << "\", \"init_time_s\": " << t_init;
      if (r.method == "visual_inertial") os << ", SfM scale " << r.scale << ", |g| free " << r.free_gravity_norm;
      if (!gt_path.empty()) {
        try {
          // Tilt error: gravity seen from the body, estimate vs ground truth.
          const NavState gt = groundTruthStateAt(gt_path, first_tracked.stamp + config.td);
          const Eigen::Vector3d up_est = first_tracked.T_world_body.rotation().conjugate() * Eigen::Vector3d::UnitZ();
          const Eigen::Vector3d up_gt = gt.T_world_body.rotation().conjugate() * Eigen::Vector3d::UnitZ();
          const double err_deg = std::acos(std::min(1.0, up_est.dot(up_gt))) * 180.0 / 3.14159265358979323846;
          os << ", gravity direction error " << err_deg << " deg, speed " << first_tracked.v_world.norm()
             << " m/s (truth " << gt.v_world.norm() << ")";
          init_json << ", \"init_gravity_error_deg\": " << err_deg;
        } catch (const Error&) {
        }
      }
    } else {
      os << "not initialized: " << r.last_refusal;
      init_json << ", \"init_method\": \"none\"";
    }
    init_line = os.str();
  }

  const double inv = 1.0 / static_cast<double>(frames);
  std::ofstream summary(out / "summary.json");
  summary << std::fixed << std::setprecision(4) << "{\"mode\": \"" << a.mode << "\", \"frames\": " << frames
          << ", \"frames_tracked\": " << tracked << ", \"frames_missing\": " << images_missing
          << ", \"imu_rejected\": " << imu_rejected << ", \"wall_s\": " << wall << ", \"fps\": " << frames / wall
          << ", \"real_time_factor\": " << seq_s / wall << ", \"mean_ms\": {\"detect\": " << sums.timings.detect_ms * inv
          << ", \"prompt\": " << sums.timings.prompt_ms * inv << ", \"encode\": " << sums.timings.encode_ms * inv
          << ", \"decode\": " << sums.timings.decode_ms * inv << ", \"refine\": " << sums.timings.refine_ms * inv
          << ", \"track_features\": " << sums.timings.track_features_ms * inv
          << ", \"redistribute\": " << sums.timings.redistribute_ms * inv
          << ", \"estimate\": " << sums.timings.estimate_ms * inv << ", \"total\": " << sums.timings.total_ms * inv
          << "}, \"mean_features\": " << sums.features_total * inv
          << ", \"mean_mask_coverage\": " << sums.mask_coverage_refined * inv << ate_json.str() << init_json.str()
          << "}\n";
  std::cout << std::fixed << std::setprecision(2) << "stagvio run: " << frames << " frames (" << tracked
            << " tracked) in " << wall << " s, " << frames / wall << " fps, " << seq_s / wall
            << "x real time; mean " << sums.timings.total_ms * inv << " ms/frame, " << sums.features_total * inv
            << " features, mask " << 100.0 * sums.mask_coverage_refined * inv << "%\n";
  if (images_missing + imu_rejected > 0) {
    std::cout << "stagvio run: skipped " << images_missing << " unreadable frames and " << imu_rejected
              << " rejected IMU samples\n";
  }
  if (!init_line.empty()) std::cout << "stagvio run: " << init_line << '\n';
  if (!ate_line.empty()) std::cout << "stagvio run: " << ate_line << '\n';
  std::cout << "stagvio run: wrote " << (out / "trajectory.tum").string() << ", diagnostics.csv, summary.json\n";
  return 0;
}

}  // namespace

void registerRunCommand(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run", "Run the pipeline on a dataset (EuRoC/ASL folder, e.g. from stagvio sim)");
  cmd->add_option("dataset", a->dataset, "Dataset folder (contains mav0/)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--config", a->config, "Config file (default: DATASET/config.yaml)")->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Output folder: trajectory.tum, diagnostics.csv, summary.json")->required();
  cmd->add_option("--mode", a->mode,
                  "stag: the configured chain; no-stabilization: raw detections as prompts (the paper's ablation); "
                  "baseline: no masking and VINS-style redistribution (the paper's VINS-Mono comparison)")
      ->capture_default_str();
  cmd->add_option("--detections", a->detections, "Replay detections from this file (the detection-replay format)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--visualize", a->visualize, "Write overlays: a folder of PNGs, or FILE.avi / FILE.mp4");
  cmd->add_option("--max-frames", a->max_frames, "Process at most this many frames")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--init-from-gt", a->init_from_gt,
                "Start the sliding-window estimator from the dataset's ground-truth state at the first frame "
                "(for benchmarking; without it the estimator initializes itself, docs/initialization.md)");
  cmd->add_flag("--quiet", a->quiet, "No progress bar");
  cmd->callback([a, exit_code] { *exit_code = runDataset(*a); });
}

}  // namespace stagvio::cli
