// `stagvio run`: the whole pipeline on a dataset (EuRoC/ASL folder or ROS 1 bag).

#include <chrono>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <sys/resource.h>
#include <unistd.h>

#include "cli_util.hpp"
#include "commands.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "stagvio/pipeline/async_pipeline.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/dataset/dataset.hpp"
#include "stagvio/dataset/rosbag_dataset.hpp"
#include "stagvio/eval/evaluation.hpp"
#include "stagvio/eval/trajectory_io.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "stagvio/pipeline/visualization.hpp"
#include "stagvio/tracking/prompt_quality.hpp"

namespace stagvio::cli {

namespace fs = std::filesystem;

namespace {

struct RunArgs {
  std::string dataset, config, out, mode = "stag", visualize, detections;
  long max_frames = -1;
  bool quiet = false;
  bool init_from_gt = false;
  bool async = false;     // AsyncPipeline: perception, front-end and estimator on three workers
  bool realtime = false;  // replay at the dataset's rate, dropping what cannot be kept up with
  bool no_wheel = false;  // ignore the dataset's wheel speeds
};

// Pipeline or AsyncPipeline behind one face (--async). In async mode the
// output callback runs on the estimator worker; finish() waits for it.
struct Runner {
  std::unique_ptr<Pipeline> sync;
  std::unique_ptr<AsyncPipeline> async;
  void setOutputCallback(OutputCallback cb) { sync ? sync->setOutputCallback(std::move(cb)) : async->setOutputCallback(std::move(cb)); }
  Status onImu(const ImuSample& s) { return sync ? sync->onImu(s) : async->onImu(s); }
  Status onWheelSpeed(const WheelSpeedSample& s) { return sync ? sync->onWheelSpeed(s) : async->onWheelSpeed(s); }
  Status onImage(const ImageFrame& f) { return sync ? sync->onImage(f) : async->onImage(f); }
  void finish() {
    if (!async) return;
    async->stop();
    if (Status s = async->lastError(); !s.ok()) throw Error("async pipeline: " + s.toString());
  }
  PipelineStats stats() const { return sync ? sync->stats() : async->stats(); }
  const estimation::IEstimator& estimator() const { return sync ? sync->estimator() : async->pipeline().estimator(); }
  estimation::IEstimator& estimator() { return sync ? sync->estimator() : async->estimator(); }
  // Nothing in flight (async: every queued input processed), so the stages may be touched.
  void quiesce() {
    if (async) async->flush();
  }
};

std::string tumStamp(Timestamp t) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%lld.%09lld", static_cast<long long>(t / kNanosPerSecond),
                static_cast<long long>(t % kNanosPerSecond));
  return buf;
}

// Resident set size now, MiB (Linux /proc; -1 elsewhere).
double rssMiB() {
  std::ifstream f("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(f >> pages_total >> pages_resident)) return -1.0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// Peak resident set size of the process so far, MiB (ru_maxrss is KiB on Linux).
double peakRssMiB() {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) != 0) return -1.0;
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

// summary.json's prompt_quality fields of one side (docs/prompt_tracker.md).
std::string promptQualityJson(const tracking::PromptQuality& q) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(4) << "{\"mean_iou\": " << q.mean_iou
     << ", \"center_jitter_px\": " << q.jitter_rms_px << ", \"size_jitter_pct\": " << q.size_jitter_pct
     << ", \"miss_rate\": " << q.miss_rate << ", \"false_prompt_rate\": " << q.false_prompt_rate
     << ", \"mean_center_error_px\": " << q.mean_center_error_px << ", \"visible_object_frames\": "
     << q.visible_object_frames << ", \"matched_object_frames\": " << q.matched_object_frames
     << ", \"prompts\": " << q.prompts << ", \"id_switches\": " << q.id_switches << "}";
  return os.str();
}

// The paper's comparisons as one switch (see `stagvio run --help`).
void applyMode(const std::string& mode, Config* c) {
  if (mode == "stag") return;
  if (mode == "no-stabilization") {
    c->prompt_tracker_type = "passthrough";  // raw detections become prompts
  } else if (mode == "no-mask") {
    c->detector_type = "none";  // no prompts, so no masks; ANMS redistribution kept
  } else if (mode == "baseline") {
    c->detector_type = "none";  // no masking at all: VINS-Mono's front-end
    c->mask_refiner_type = "identity";
    c->redistributor_type = "vins";
  } else {
    throw InvalidArgumentError("--mode must be stag, no-stabilization, no-mask or baseline (got '" + mode + "')");
  }
}

class Visualizer {
 public:
  // The target was checked by checkOutputs(); a video goes to a temporary
  // file renamed by commit(), PNGs are each written under a temporary name
  // and renamed (a failing run never leaves a truncated file).
  explicit Visualizer(const std::string& target) : target_(target) {
    const std::string ext = fs::path(target).extension().string();
    video_ = ext == ".avi" || ext == ".mp4";
    std::error_code ec;
    fs::create_directories(video_ ? fs::absolute(target).parent_path() : fs::path(target), ec);
    if (ec) throw IoError("--visualize: cannot create " + target + ": " + ec.message());
    if (video_) video_tmp_ = target + ".partial" + ext;  // OpenCV picks the container by extension
  }
  void write(const cv::Mat& bgr, Timestamp stamp) {
    if (!video_) {
      const fs::path p = fs::path(target_) / (std::to_string(stamp) + ".png");
      const std::string tmp = p.string() + ".partial.png";
      if (!cv::imwrite(tmp, bgr)) throw IoError("--visualize: cannot write " + p.string());
      std::error_code ec;
      fs::rename(tmp, p, ec);
      if (ec) throw IoError("--visualize: cannot write " + p.string() + ": " + ec.message());
      return;
    }
    if (!writer_.isOpened()) {
      const int fourcc = fs::path(target_).extension() == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                                                  : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
      if (!writer_.open(video_tmp_, fourcc, 20.0, bgr.size())) {
        throw IoError("--visualize: OpenCV cannot open a video writer for " + target_ + " (try a folder instead)");
      }
    }
    writer_ << bgr;
  }
  void commit() {
    if (!video_) return;
    writer_.release();
    std::error_code ec;
    fs::rename(video_tmp_, target_, ec);
    if (ec) throw IoError("--visualize: cannot write " + target_ + ": " + ec.message());
    video_tmp_.clear();
  }
  ~Visualizer() {
    if (video_ && !video_tmp_.empty()) {
      writer_.release();
      std::error_code ec;
      fs::remove(video_tmp_, ec);
    }
  }

 private:
  std::string target_;
  bool video_ = false;
  std::string video_tmp_;
  cv::VideoWriter writer_;
};

// Every output path is checked before anything is read or written
// (docs/failure_behaviour.md): a bad --visualize must not cost the results
// already in --out.
void checkOutputs(const RunArgs& a) {
  checkOutputDir("--out", a.out);
  refuseInsideInput("--out", a.out, a.dataset);
  if (!a.visualize.empty()) {
    const std::string ext = fs::path(a.visualize).extension().string();
    if (ext == ".avi" || ext == ".mp4") {
      checkOutputFile("--visualize", a.visualize);
    } else {
      checkOutputDir("--visualize", a.visualize);
    }
    refuseInsideInput("--visualize", a.visualize, a.dataset);
    if (isInside(a.out, a.visualize) || isInside(a.visualize, fs::path(a.out) / "trajectory.tum") ||
        isInside(a.visualize, fs::path(a.out) / "diagnostics.csv") ||
        isInside(a.visualize, fs::path(a.out) / "summary.json")) {
      throw IoError("--visualize: " + a.visualize + " collides with the --out files");
    }
  }
}

int runDataset(const RunArgs& a) {
  const double rss_start = rssMiB();
  checkOutputs(a);
  // The reader by path: a folder is EuRoC/ASL, a .bag a ROS 1 bag (topics from the config).
  std::unique_ptr<dataset::IDataset> ds;
  Config config;
  if (!a.config.empty()) {
    config = loadConfig(a.config);
    ds = dataset::openDataset(a.dataset, dataset::rosbagOptions(config));
  } else {
    if (!fs::is_directory(a.dataset)) {
      throw ConfigError(a.dataset + ": pass --config FILE with the bag's topics (e.g. config/viode.yaml)");
    }
    ds = dataset::openDataset(a.dataset, dataset::rosbagOptions(config));
    if (ds->configPath().empty()) {
      throw ConfigError(a.dataset + " has no config.yaml: pass --config FILE (e.g. config/euroc.yaml)");
    }
    config = loadConfig(ds->configPath());
  }
  if (!a.detections.empty()) {
    config.detector_type = "replay";
    config.replay_detections_file = a.detections;
  } else if (config.detector_type == "replay" && !fs::exists(config.replay_detections_file) &&
             !ds->detectionsPath().empty()) {
    config.replay_detections_file = ds->detectionsPath();  // the dataset's own simulated detections
  }
  // The oracle reads the dataset's own instance images (sim folder, bag segmentation topic).
  std::shared_ptr<segmentation::IInstanceImageSource> instances;
  if ((config.segmenter_type == "oracle" || config.segmenter_type == "sam_like") &&
      !fs::is_directory(config.oracle_instances_dir)) {
    instances = ds->instanceImages();
  }
  applyMode(a.mode, &config);
  Runner pipeline;
  pipeline.sync = std::make_unique<Pipeline>(Pipeline::fromConfig(config, instances));
  if (a.async) {
    AsyncPipelineOptions ao;
    ao.realtime = a.realtime;  // offline: block, never drop (the same outputs as sync)
    pipeline.async = std::make_unique<AsyncPipeline>(std::move(*pipeline.sync), ao);
    pipeline.sync.reset();
  }
  estimation::IEstimator* init_swe = nullptr;  // set from ground truth at the first frame
  if (a.init_from_gt) {
    init_swe = &pipeline.estimator();
    if (!ds->hasGroundTruth()) throw IoError(a.dataset + ": --init-from-gt but the dataset has no ground truth");
  }

  // Ground-truth boxes (simulated folders): prompt quality of every run.
  std::map<Timestamp, std::vector<tracking::GroundTruthBox>> gt_boxes;
  const fs::path gt_boxes_path = fs::path(a.dataset) / "mav0" / "stagvio" / "gt_boxes.csv";
  const bool has_gt_boxes = fs::is_regular_file(gt_boxes_path);
  if (has_gt_boxes) gt_boxes = tracking::readGroundTruthBoxes(gt_boxes_path.string());
  tracking::PromptQualityComparison prompt_quality;

  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) throw IoError("cannot create output folder " + a.out + ": " + ec.message());
  const fs::path out(a.out);
  // A re-run into the same folder replaces the earlier results, but only
  // once this run has succeeded (staged files); say so.
  const bool replaces = fs::exists(out / "trajectory.tum") || fs::exists(out / "diagnostics.csv") ||
                        fs::exists(out / "summary.json");
  if (replaces) {
    std::cerr << "stagvio run: " << a.out
              << " already holds results (trajectory.tum, diagnostics.csv, summary.json); they are replaced "
                 "if this run succeeds\n";
  }
  StagedFiles staged;
  std::ofstream traj_file(staged.add(out / "trajectory.tum")), diag_file(staged.add(out / "diagnostics.csv"));
  // The whole navigation state, for velocity / bias / scale studies (trajectory.tum has the pose only).
  std::ofstream states_file(staged.add(out / "states.csv"));
  const std::string summary_tmp = staged.add(out / "summary.json");
  if (!traj_file || !diag_file || !states_file) throw IoError("cannot write into " + a.out);
  traj_file << "# stagvio " << a.mode << ": t[s] x y z qx qy qz qw (T_world_body)\n";
  states_file << "stamp_ns,p_x,p_y,p_z,q_w,q_x,q_y,q_z,v_x,v_y,v_z,bg_x,bg_y,bg_z,ba_x,ba_y,ba_z,segment\n";
  diag_file << diagnosticsCsvHeader() << '\n';
  std::unique_ptr<Visualizer> vis;
  if (!a.visualize.empty()) vis = std::make_unique<Visualizer>(a.visualize);

  eval::Trajectory estimate;
  std::vector<Eigen::Vector3d> positions;
  bool has_first = false;
  NavState first_tracked;  // the state at initialization
  FrameDiagnostics sums;
  long frames = 0, tracked = 0;
  // Images for the overlays, by seq: in async mode the callback runs later, on a worker.
  std::mutex vis_mutex;
  std::deque<std::pair<std::uint64_t, cv::Mat>> vis_images;
  pipeline.setOutputCallback([&](const PipelineOutput& o) {
    ++frames;
    FrameDiagnostics row = o.diagnostics;
    if (has_gt_boxes) {
      const auto it = gt_boxes.find(o.stamp);
      static const std::vector<tracking::GroundTruthBox> kNone;
      throwIfError(prompt_quality.addFrame(it == gt_boxes.end() ? kNone : it->second, o.detections, o.prompts));
      row.has_prompt_quality = true;
      row.gt_visible = prompt_quality.lastRaw().visible;
      row.raw_matched = prompt_quality.lastRaw().matched;
      row.raw_iou = prompt_quality.lastRaw().mean_iou;
      row.raw_false = prompt_quality.lastRaw().unmatched;
      row.prompt_matched = prompt_quality.lastPrompts().matched;
      row.prompt_iou = prompt_quality.lastPrompts().mean_iou;
      row.prompt_false = prompt_quality.lastPrompts().unmatched;
      row.detector_missed = prompt_quality.lastDetectorMissed();
      row.bridged = prompt_quality.lastBridged();
    }
    diag_file << toCsvRow(row) << '\n';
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
    if (o.estimate.status == estimation::EstimatorStatus::kTracking) {
      ++tracked;
      if (!has_first) {
        first_tracked = o.estimate.state;
        has_first = true;
      }
      const Pose3& T = o.estimate.state.T_world_body;
      const Eigen::Quaterniond& q = T.rotation();
      // The estimate's own stamp: the IMU clock (camera stamp + td), like the ground truth.
      const Timestamp stamp = o.estimate.state.stamp != 0 ? o.estimate.state.stamp : o.stamp;
      traj_file << tumStamp(stamp) << std::setprecision(9) << ' ' << T.translation().x() << ' '
                << T.translation().y() << ' ' << T.translation().z() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z()
                << ' ' << q.w() << '\n';
      const NavState& x = o.estimate.state;
      states_file << stamp << std::setprecision(9) << ',' << T.translation().x() << ',' << T.translation().y() << ','
                  << T.translation().z() << ',' << q.w() << ',' << q.x() << ',' << q.y() << ',' << q.z() << ','
                  << x.v_world.x() << ',' << x.v_world.y() << ',' << x.v_world.z() << ',' << x.bias_gyro.x() << ','
                  << x.bias_gyro.y() << ',' << x.bias_gyro.z() << ',' << x.bias_accel.x() << ',' << x.bias_accel.y()
                  << ',' << x.bias_accel.z() << ',' << o.estimate.segment << '\n';
      estimate.stamps.push_back(stamp);
      estimate.T_world_body.push_back(T);
      positions.push_back(T.translation());
    }
    if (vis) {
      cv::Mat image;
      {
        std::lock_guard<std::mutex> lk(vis_mutex);
        while (!vis_images.empty() && vis_images.front().first < o.seq) vis_images.pop_front();  // dropped frames
        if (!vis_images.empty() && vis_images.front().first == o.seq) image = vis_images.front().second;
      }
      if (!image.empty()) vis->write(drawPipelineOverlay(image, o, positions), o.stamp);
    }
  });

  const std::size_t n = a.max_frames >= 0 ? std::min<std::size_t>(ds->imageCount(), a.max_frames) : ds->imageCount();
  const bool tty = !a.quiet && isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  std::uint64_t imu_rejected = 0, images_missing = 0;
  std::uint64_t realtime_dropped = 0;  // sync --realtime: frames that arrived while the pipeline was busy
  Timestamp previous_stamp = 0;
  // Memory at 10 % / 50 % of the frames: the readers stream, so it must stay flat.
  double rss_p10 = -1.0, rss_p50 = -1.0;
  Timestamp first_stamp = 0, last_stamp = 0;
  bool have_first = false;
  ImuSample pending;
  bool has_pending = ds->nextImu(&pending);
  // An IMU stream without a sample cannot give a VIO estimate (a header-only
  // file used to end in "0 frames tracked", exit 0).
  if (!has_pending) throw IoError(a.dataset + ": the IMU stream has no sample");
  // Wheel speeds (optional): merged with the IMU in time order.
  WheelSpeedSample wheel_pending;
  bool has_wheel = !a.no_wheel && ds->nextWheelSpeed(&wheel_pending);
  std::uint64_t wheel_fed = 0, wheel_rejected = 0;
  for (std::size_t i = 0; i < n; ++i) {
    ImageFrame frame;
    try {
      if (!ds->nextImage(&frame)) break;
    } catch (const IoError& e) {
      // Documented recovery: an unreadable frame is skipped (reported, and
      // the pipeline sees the gap in seq).
      if (++images_missing <= 5) std::cerr << "stagvio run: frame skipped: " << e.what() << '\n';
      continue;
    }
    if (init_swe != nullptr) {
      pipeline.quiesce();  // IMU samples queued before the first frame reach the estimator first
      // Before any IMU sample reaches the estimator.
      throwIfError(init_swe->setInitialState(ds->groundTruthStateAt(frame.stamp + config.td)));
      init_swe = nullptr;
    }
    if (!have_first) first_stamp = frame.stamp;
    have_first = true;
    last_stamp = frame.stamp;
    // IMU up to the image's time in the IMU clock (t_imu = t_cam + td).
    const Timestamp until = frame.stamp + config.td;
    while (has_wheel && wheel_pending.stamp <= until) {
      // Before the IMU samples of the same interval that are later than it.
      while (has_pending && pending.stamp < wheel_pending.stamp) {
        if (Status s = pipeline.onImu(pending); !s.ok()) {
          if (++imu_rejected <= 5) std::cerr << "stagvio run: IMU sample skipped: " << s.message() << '\n';
        }
        has_pending = ds->nextImu(&pending);
      }
      ++wheel_fed;
      if (Status s = pipeline.onWheelSpeed(wheel_pending); !s.ok()) {
        if (++wheel_rejected <= 5) std::cerr << "stagvio run: wheel speed skipped: " << s.message() << '\n';
      }
      has_wheel = ds->nextWheelSpeed(&wheel_pending);
    }
    while (has_pending && pending.stamp <= until) {
      if (Status s = pipeline.onImu(pending); !s.ok()) {
        if (++imu_rejected <= 5) std::cerr << "stagvio run: IMU sample skipped: " << s.message() << '\n';
      }
      has_pending = ds->nextImu(&pending);
    }
    const Timestamp period = previous_stamp != 0 ? frame.stamp - previous_stamp : 0;
    previous_stamp = frame.stamp;
    if (a.realtime) {
      // The camera delivers frame i at start + (t_i - t_0), like a sensor.
      const auto due = start + std::chrono::nanoseconds(frame.stamp - first_stamp);
      std::this_thread::sleep_until(due);
      // Sync: a one-frame camera buffer; the frame is overwritten (dropped)
      // when the next one has arrived before the pipeline got to it. Async
      // mode drops inside AsyncPipeline (AsyncPipelineOptions::realtime).
      if (!a.async && period > 0 && std::chrono::steady_clock::now() > due + std::chrono::nanoseconds(period)) {
        ++realtime_dropped;
        continue;
      }
    }
    if (vis) {
      std::lock_guard<std::mutex> lk(vis_mutex);
      vis_images.emplace_back(frame.seq, frame.image);
    }
    if (Status s = pipeline.onImage(frame); !s.ok()) {
      throw Error("frame " + ds->currentImageName() + ": " + s.toString());
    }
    if (rss_p10 < 0 && (i + 1) * 10 >= n) rss_p10 = rssMiB();
    if (rss_p50 < 0 && (i + 1) * 2 >= n) rss_p50 = rssMiB();
    if (tty && (i % 5 == 0 || i + 1 == n)) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double seq_s = toSeconds(frame.stamp - first_stamp);
      const int bar = static_cast<int>(30.0 * (i + 1) / n);
      std::cerr << "\r[" << std::string(bar, '#') << std::string(30 - bar, '.') << "] " << (i + 1) << '/' << n << "  "
                << std::fixed << std::setprecision(1) << (i + 1) / std::max(el, 1e-9) << " fps  "
                << std::setprecision(2) << seq_s / std::max(el, 1e-9) << "x real time" << std::flush;
    }
  }
  pipeline.finish();  // async: process what is queued, join the workers
  if (tty) std::cerr << '\n';
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (frames == 0) throw Error("no frame was processed");
  const double seq_s = toSeconds(last_stamp - first_stamp);
  const double rss_end = rssMiB();
  const double rss_peak = std::max(peakRssMiB(), rss_end);  // the kernel's high-water mark lags a little

  // Accuracy against the dataset's ground truth, when it has one.
  std::ostringstream ate_json;
  std::string ate_line;
  if (ds->hasGroundTruth() && estimate.stamps.size() >= 3) {
    eval::EvalOptions eo;
    eo.alignment.method = eval::AlignmentMethod::kPosYaw;  // 4-DoF: what VIO can observe
    try {
      // A bad ground-truth file must not lose the run's outputs.
      const eval::Trajectory gt = ds->groundTruth();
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

  // Health: time initializing / tracking / lost (PipelineStats; OpenLORIS's
  // convention) and the sliding-window estimator's restarts.
  const PipelineStats ps = pipeline.stats();
  const double span_s = ps.time_initializing_s + ps.time_tracking_s + ps.time_lost_s;
  const double tracked_fraction = span_s > 0.0 ? ps.time_tracking_s / span_s : (tracked > 0 ? 1.0 : 0.0);
  std::ostringstream health_json;
  health_json << std::fixed << std::setprecision(4) << ", \"time_initializing_s\": " << ps.time_initializing_s << ", \"time_tracking_s\": "
              << ps.time_tracking_s << ", \"time_lost_s\": " << ps.time_lost_s << ", \"segments\": " << ps.segments
              << ", \"tracked_fraction\": " << tracked_fraction;
  std::string restarts_line;
  const estimation::EstimatorReport est_report = pipeline.estimator().report();
  {
    const estimation::BackendRecoveryStats& r = est_report.recovery;
    health_json << ", \"warm_restarts\": " << r.warm_restarts << ", \"cold_restarts\": " << r.cold_restarts
                << ", \"time_imu_only_s\": " << r.time_imu_only_s << ", \"imu_gap_frames\": " << r.imu_gap_frames
                << ", \"max_imu_gap_s\": " << r.max_imu_gap_s << ", \"estimator_imu_rejected\": " << r.imu_rejected
                << ", \"solves_time_limited\": " << r.solves_time_limited << ", \"solves\": " << r.solves
                << ", \"solves_stalled\": " << r.solves_stalled << ", \"wheel_speed_samples\": " << wheel_fed
                << ", \"wheel_speed_rejected\": " << ps.wheel_speed_rejected << ", \"wheel_speed_frames\": " << r.wheel_speed_frames
                << ", \"last_failure\": \""
                << estimation::toString(r.last_failure) << "\"";
    std::ostringstream os;
    os << std::fixed << std::setprecision(2) << ", " << r.warm_restarts << " warm / " << r.cold_restarts
       << " cold restarts, " << r.time_imu_only_s << " s IMU-only";
    if (r.last_failure != estimation::BackendFailure::kNone) os << "; last failure: " << r.last_failure_message;
    restarts_line = os.str();
  }

  // How the sliding-window estimator initialized (docs/initialization.md).
  std::ostringstream init_json;
  std::string init_line;
  {
    const estimation::InitializationReport& r = est_report.initialization;
    std::ostringstream os;
    os << std::fixed << std::setprecision(3);
    if (has_first) {
      const double t_init = toSeconds(first_tracked.stamp - config.td - first_stamp);
      os << "initialized (" << (r.method.empty() ? "?" : r.method) << ") " << t_init << " s after the first frame";
      init_json << std::fixed << std::setprecision(4) << ", \"init_method\": \"" << r.method
                << "\", \"init_time_s\": " << t_init;
      if (r.method == "visual_inertial") {
        // The std says how far to trust the scale until the window has refined it.
        os << ", SfM scale " << r.scale << " (std " << r.relative_scale_std << " of it), |g| free "
           << r.free_gravity_norm;
        init_json << ", \"init_relative_scale_std\": " << r.relative_scale_std;
      }
      init_json << ", \"init_attempts\": " << r.attempts << ", \"init_vi_alignments\": " << r.vi_alignments;
      if (ds->hasGroundTruth()) {
        try {
          // Tilt error: gravity seen from the body, estimate vs ground truth.
          const NavState gt = ds->groundTruthStateAt(first_tracked.stamp);
          const Eigen::Vector3d up_est = first_tracked.T_world_body.rotation().conjugate() * Eigen::Vector3d::UnitZ();
          const Eigen::Vector3d up_gt = gt.T_world_body.rotation().conjugate() * Eigen::Vector3d::UnitZ();
          const double err_deg = std::acos(std::min(1.0, up_est.dot(up_gt))) * 180.0 / 3.14159265358979323846;
          os << ", gravity direction error " << err_deg << " deg, speed " << first_tracked.v_world.norm()
             << " m/s (truth " << gt.v_world.norm() << ")";
          init_json << ", \"init_gravity_error_deg\": " << err_deg << ", \"init_speed_mps\": " << first_tracked.v_world.norm()
                    << ", \"init_speed_truth_mps\": " << gt.v_world.norm();
        } catch (const Error&) {
        }
      }
    } else {
      os << "not initialized: " << r.last_refusal;
      init_json << ", \"init_method\": \"none\"";
    }
    init_line = os.str();
  }

  std::ostringstream pq_json;
  std::string pq_line;
  if (has_gt_boxes) {
    const tracking::PromptQualityComparisonResult r = prompt_quality.result();
    pq_json << ", \"prompt_quality\": {\"raw\": " << promptQualityJson(r.raw)
            << ", \"prompts\": " << promptQualityJson(r.prompts) << ", \"detector_missed\": " << r.detector_missed
            << ", \"bridged\": " << r.bridged << std::fixed << std::setprecision(4)
            << ", \"bridging_rate\": " << r.bridging_rate << "}";
    std::ostringstream os;
    os << std::fixed << std::setprecision(3) << "prompt quality (raw -> prompts): IoU " << r.raw.mean_iou << " -> "
       << r.prompts.mean_iou << ", centre jitter " << r.raw.jitter_rms_px << " -> " << r.prompts.jitter_rms_px
       << " px, size jitter " << r.raw.size_jitter_pct << " -> " << r.prompts.size_jitter_pct << " %, miss rate "
       << r.raw.miss_rate << " -> " << r.prompts.miss_rate << ", false prompts " << r.raw.false_prompt_rate << " -> "
       << r.prompts.false_prompt_rate << "; detector misses bridged " << r.bridging_rate;
    pq_line = os.str();
  }

  const double inv = 1.0 / static_cast<double>(frames);
  // Threads and drops: --async / --realtime (docs/architecture.md, "Threading").
  std::ostringstream threads_json;
  std::uint64_t frames_dropped = realtime_dropped, detector_skipped = 0;
  threads_json << std::fixed << std::setprecision(4) << ", \"async\": " << (a.async ? "true" : "false")
               << ", \"realtime\": " << (a.realtime ? "true" : "false");
  if (pipeline.async) {
    const AsyncStats as = pipeline.async->asyncStats();
    frames_dropped += as.frames_dropped;
    detector_skipped = as.detector_skipped;
    threads_json << ", \"async_queue\": {\"frames_dropped\": " << as.frames_dropped
                 << ", \"detector_skipped\": " << as.detector_skipped << ", \"max_in_flight\": " << as.max_in_flight
                 << ", \"perception_busy_s\": " << as.perception_busy_ms / 1000.0
                 << ", \"frontend_busy_s\": " << as.frontend_busy_ms / 1000.0
                 << ", \"estimator_busy_s\": " << as.estimator_busy_ms / 1000.0
                 << ", \"geometry_busy_s\": " << as.geometry_busy_ms / 1000.0 << "}";
  }
  threads_json << ", \"frames_dropped\": " << frames_dropped << ", \"detector_skipped\": " << detector_skipped;
  const std::size_t duplicates = ds->duplicateImagesSkipped();
  std::ofstream summary(summary_tmp);
  summary << std::fixed << std::setprecision(4) << "{\"mode\": \"" << a.mode << "\", \"frames\": " << frames
          << ", \"frames_tracked\": " << tracked << ", \"frames_missing\": " << images_missing
          << ", \"frames_duplicate_skipped\": " << duplicates << ", \"imu_rejected\": " << imu_rejected << ", \"wall_s\": " << wall << ", \"fps\": " << frames / wall
          << ", \"real_time_factor\": " << seq_s / wall << ", \"mean_ms\": {\"detect\": " << sums.timings.detect_ms * inv
          << ", \"prompt\": " << sums.timings.prompt_ms * inv << ", \"encode\": " << sums.timings.encode_ms * inv
          << ", \"decode\": " << sums.timings.decode_ms * inv << ", \"refine\": " << sums.timings.refine_ms * inv
          << ", \"track_features\": " << sums.timings.track_features_ms * inv
          << ", \"redistribute\": " << sums.timings.redistribute_ms * inv
          << ", \"estimate\": " << sums.timings.estimate_ms * inv << ", \"total\": " << sums.timings.total_ms * inv
          << "}, \"mean_features\": " << sums.features_total * inv
          << ", \"mean_mask_coverage\": " << sums.mask_coverage_refined * inv << health_json.str() << ate_json.str()
          << init_json.str() << threads_json.str() << pq_json.str() << ", \"rss_mib\": {\"start\": " << rss_start << ", \"at_10pct\": " << rss_p10
          << ", \"at_50pct\": " << rss_p50 << ", \"end\": " << rss_end << ", \"peak\": " << rss_peak << "}}\n";
  traj_file.close();
  states_file.close();
  diag_file.close();
  summary.close();
  if (!traj_file || !diag_file || !states_file || !summary) throw IoError("write failed in " + a.out + " (disk full?)");
  if (vis) vis->commit();
  staged.commit({out / "summary.json"});
  std::cout << std::fixed << std::setprecision(2) << "stagvio run: " << frames << " frames (" << tracked
            << " tracked) in " << wall << " s, " << frames / wall << " fps, " << seq_s / wall
            << "x real time; mean " << sums.timings.total_ms * inv << " ms/frame, " << sums.features_total * inv
            << " features, mask " << 100.0 * sums.mask_coverage_refined * inv << "%\n";
  std::cout << std::fixed << std::setprecision(2) << "stagvio run: initializing " << ps.time_initializing_s
            << " s, tracking " << ps.time_tracking_s << " s, lost " << ps.time_lost_s << " s (tracked "
            << 100.0 * tracked_fraction << "% of the time), " << ps.segments << " segment(s)" << restarts_line << '\n';
  if (duplicates > 0) {
    std::cout << "stagvio run: skipped " << duplicates << " image rows with a duplicated timestamp\n";
  }
  if (images_missing + imu_rejected > 0) {
    std::cout << "stagvio run: skipped " << images_missing << " unreadable frames and " << imu_rejected
              << " rejected IMU samples\n";
  }
  if (wheel_fed > 0) {
    // The pipeline's count: in async mode the estimator refuses on its worker.
    std::cout << "stagvio run: wheel speeds: " << wheel_fed << " samples fed, " << ps.wheel_speed_rejected
              << " rejected, " << est_report.recovery.wheel_speed_frames << " frames with a speed factor\n";
    if (est_report.recovery.wheel_speed_frames == 0 && ps.wheel_speed_rejected < wheel_fed) {
      std::cout << "stagvio run: warning: no frame got a wheel speed: samples further apart than "
                   "wheel_speed.max_gap_s, or stamps outside the frames' (IMU clock)\n";
    }
  } else if (a.no_wheel && ds->hasWheelSpeed()) {
    std::cout << "stagvio run: wheel speeds of the dataset ignored (--no-wheel)\n";
  }
  if (a.async || a.realtime) {
    std::cout << "stagvio run: " << (a.async ? "async" : "sync") << (a.realtime ? ", real-time replay" : "") << ": "
              << frames_dropped << " frames dropped, " << detector_skipped << " reused the propagated prompts\n";
  }
  if (!init_line.empty()) std::cout << "stagvio run: " << init_line << '\n';
  if (!ate_line.empty()) std::cout << "stagvio run: " << ate_line << '\n';
  if (!pq_line.empty()) std::cout << "stagvio run: " << pq_line << '\n';
  std::cout << "stagvio run: memory (RSS) " << rss_start << " MiB at start, " << rss_p10 << " at 10 %, " << rss_p50
            << " at 50 %, " << rss_end << " at the end; peak " << rss_peak << " MiB\n";
  std::cout << "stagvio run: wrote " << (out / "trajectory.tum").string() << ", states.csv, diagnostics.csv, summary.json"
            << (replaces ? " (replacing the earlier results)" : "") << '\n';
  return 0;
}

}  // namespace

void registerRunCommand(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand(
      "run", "Run the pipeline on a dataset: an EuRoC/ASL folder (e.g. from stagvio sim) or a ROS 1 .bag");
  cmd->add_option("dataset", a->dataset,
                  "Dataset: a folder containing mav0/ (EuRoC/ASL), or a ROS 1 .bag file (topics from the config's "
                  "stagvio.rosbag section; needs stagvio built with ROS bag support)")
      ->required()
      ->check(CLI::ExistingPath);
  cmd->add_option("--config", a->config, "Config file (default: DATASET/config.yaml; required for a bag)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Output folder: trajectory.tum, states.csv, diagnostics.csv, summary.json. Results already in it are replaced, "
                  "but only when the run succeeds (a failing run leaves them untouched); must not be inside the "
                  "dataset")
      ->required();
  cmd->add_option("--mode", a->mode,
                  "stag: the configured chain; no-stabilization: raw detections as prompts (the paper's ablation); "
                  "no-mask: detector off, ANMS kept (what masking alone buys); "
                  "baseline: no masking and VINS-style redistribution (the paper's VINS-Mono comparison)")
      ->capture_default_str();
  cmd->add_option("--detections", a->detections, "Replay detections from this file (the detection-replay format)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--visualize", a->visualize, "Write overlays: a folder of PNGs, or FILE.avi / FILE.mp4 (not inside the dataset)");
  cmd->add_option("--max-frames", a->max_frames, "Process at most this many frames")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--init-from-gt", a->init_from_gt,
                "Start the sliding-window estimator from the dataset's ground-truth state at the first frame "
                "(for benchmarking; without it the estimator initializes itself, docs/initialization.md)");
  cmd->add_flag("--async", a->async,
                "Asynchronous pipeline: detector, prompt tracker and segmenter on one thread, the front-end and the estimator on "
                "two others (docs/architecture.md, \"Threading\")");
  cmd->add_flag("--realtime", a->realtime,
                "Replay the dataset at its own rate; frames the pipeline cannot keep up with are dropped and counted "
                "(summary.json frames_dropped)");
  cmd->add_flag("--quiet", a->quiet, "No progress bar");
  cmd->add_flag("--no-wheel", a->no_wheel, "Ignore the dataset's wheel speeds (mav0/wheel0), if any");
  cmd->callback([a, exit_code] { *exit_code = runDataset(*a); });
}

}  // namespace stagvio::cli
