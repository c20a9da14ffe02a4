// `stagvio run`: the whole pipeline on a dataset (EuRoC/ASL folder or ROS 1 bag).

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <unistd.h>

#include "cli_util.hpp"
#include "commands.hpp"
#include "run_outputs.hpp"
#include "run_summary.hpp"
#include "stagvio/dataset/dataset.hpp"
#include "stagvio/dataset/replay.hpp"
#include "stagvio/dataset/rosbag_dataset.hpp"
#include "stagvio/detection/replay_detector.hpp"
#include "stagvio/eval/trajectory_io.hpp"
#include "stagvio/pipeline/async_pipeline.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/stage_factory.hpp"

namespace stagvio::cli {

namespace fs = std::filesystem;

namespace {

// The files of a run in --out (staged: replaced only when the run succeeds).
constexpr const char* kRunOutputs[] = {"trajectory.tum", "states.csv", "diagnostics.csv", "summary.json"};

struct RunArgs {
  std::string dataset, config, out, mode = "stag", visualize, detections;
  long max_frames = -1;
  bool quiet = false;
  bool init_from_gt = false;
  bool async = false;     // AsyncPipeline: perception, front-end and estimator on three workers
  bool realtime = false;  // replay at the dataset's rate, dropping what cannot be kept up with
  bool no_wheel = false;  // ignore the dataset's wheel speeds
  bool mono = false;      // run a stereo rig's config on cam0 alone
};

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

// An overlay folder is replaced as a whole, so it must be new, empty or an
// earlier run's overlays (only <stamp>.png files): anything else would be lost.
void checkOverlayFolder(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file() || !isStampPng(e.path().filename().string())) {
      throw IoError("--visualize: " + dir + " holds " + e.path().filename().string() +
                    ", which is not an overlay; the folder is replaced as a whole, so choose a new or empty one");
    }
  }
}

// Every output path is checked before anything is read or written
// (docs/failure_behaviour.md): a bad --visualize must not cost the results
// already in --out.
void checkOutputs(const RunArgs& a) {
  checkOutputDir("--out", a.out);
  refuseInsideInput("--out", a.out, a.dataset);
  refuseInsideDataset("--out", a.out);
  if (!a.visualize.empty()) {
    if (isVideoPath(a.visualize)) {
      checkOutputFile("--visualize", a.visualize);
    } else {
      checkOutputDir("--visualize", a.visualize);
      checkOverlayFolder(a.visualize);
    }
    refuseInsideInput("--visualize", a.visualize, a.dataset);
    refuseInsideDataset("--visualize", a.visualize);
    bool collides = isInside(a.out, a.visualize);
    for (const char* f : kRunOutputs) collides = collides || isInside(a.visualize, fs::path(a.out) / f);
    if (collides) throw IoError("--visualize: " + a.visualize + " collides with the --out files");
  }
  std::vector<NamedPath> outputs;
  for (const char* f : kRunOutputs) outputs.push_back({"--out", (fs::path(a.out) / f).string()});
  refuseOutputCollisions(outputs, {{"--config", a.config}, {"--detections", a.detections}});
}

// The config: --config, or the dataset's own (a simulated folder ships one).
Config loadRunConfig(const RunArgs& a, std::unique_ptr<dataset::IDataset>* ds) {
  Config config;
  if (!a.config.empty()) {
    config = loadConfig(a.config);
    if (a.mono) config.cam1.reset();
    *ds = dataset::openDatasetFor(a.dataset, config);
  } else {
    if (!fs::is_directory(a.dataset)) {
      throw ConfigError(a.dataset + ": pass --config FILE with the bag's topics (e.g. config/viode.yaml)");
    }
    *ds = dataset::openDataset(a.dataset, dataset::rosbagOptions(config));
    if ((*ds)->configPath().empty()) {
      throw ConfigError(a.dataset + " has no config.yaml: pass --config FILE (e.g. config/euroc.yaml)");
    }
    config = loadConfig((*ds)->configPath());
    if (a.mono) config.cam1.reset();
    // The folder's own config is a stereo rig's (stagvio sim --stereo): read cam1 too.
    if (config.cam1) *ds = dataset::openDatasetFor(a.dataset, config);
  }
  if (!a.detections.empty()) {
    // Named as the option, not as the config key it fills.
    if (!fs::is_regular_file(a.detections)) {
      throw IoError("--detections " + a.detections +
                    (fs::exists(a.detections) ? ": not a regular file; detections are read from a file"
                                              : ": no such file"));
    }
    config.detector_type = "replay";
    config.replay_detections_file = a.detections;
  } else if (config.detector_type == "replay" && !fs::exists(config.replay_detections_file) &&
             !(*ds)->detectionsPath().empty()) {
    config.replay_detections_file = (*ds)->detectionsPath();  // the dataset's own simulated detections
  }
  applyMode(a.mode, &config);
  return config;
}

std::unique_ptr<IPipeline> makePipeline(const RunArgs& a, const Config& config, dataset::IDataset& ds) {
  // The oracle reads the dataset's own instance images (sim folder, bag segmentation topic).
  std::shared_ptr<segmentation::IInstanceImageSource> instances;
  if ((config.segmenter_type == "oracle" || config.segmenter_type == "sam_like") &&
      !fs::is_directory(config.oracle_instances_dir)) {
    instances = ds.instanceImages();
  }
  Pipeline sync = Pipeline::fromConfig(config, instances);
  if (!a.async) return std::make_unique<Pipeline>(std::move(sync));
  AsyncPipelineOptions ao;
  ao.realtime = a.realtime;  // offline: block, never drop (the same outputs as sync)
  return std::make_unique<AsyncPipeline>(std::move(sync), ao);
}

int runDataset(const RunArgs& a) {
  RunFacts facts;
  facts.rss_start = rssMiB();
  checkOutputs(a);
  std::unique_ptr<dataset::IDataset> ds;
  const Config config = loadRunConfig(a, &ds);
  {
    // The inputs the config names: its camera files, replay file, instance images.
    std::vector<NamedPath> outputs;
    for (const char* f : kRunOutputs) outputs.push_back({"--out", (fs::path(a.out) / f).string()});
    if (!a.visualize.empty()) outputs.push_back({"--visualize", a.visualize});
    std::vector<NamedPath> inputs;
    for (const std::string& f : config.calibration_files) inputs.push_back({"config's camera file", f});
    if (config.detector_type == "replay") inputs.push_back({"config's replay file", config.replay_detections_file});
    if (config.segmenter_type == "oracle" || config.segmenter_type == "sam_like") {
      inputs.push_back({"config's instances_dir", config.oracle_instances_dir});
    }
    refuseOutputCollisions(outputs, inputs);
  }
  for (const std::string& w : config.warnings) std::cerr << "stagvio run: warning: " << config.source_path << ": " << w << '\n';
  std::unique_ptr<IPipeline> pipeline = makePipeline(a, config, *ds);
  if (a.init_from_gt && !ds->hasGroundTruth()) {
    throw IoError(a.dataset + ": --init-from-gt but the dataset has no ground truth");
  }

  // Everything that can fail on the inputs fails before --out is touched.
  const fs::path gt_boxes_csv = fs::path(a.dataset) / "mav0" / "stagvio" / "gt_boxes.csv";
  std::optional<RunRecorder::GroundTruthBoxes> gt_boxes;
  if (fs::is_regular_file(gt_boxes_csv)) gt_boxes = tracking::readGroundTruthBoxes(gt_boxes_csv.string());

  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) throw IoError("cannot create output folder " + a.out + ": " + ec.message());
  // Two runs into one folder would rename each other's files.
  const FolderLock out_lock("--out", a.out);
  // What a killed earlier run left: its staged files here, its staged overlays beside --visualize.
  int swept = sweepStalePartials(a.out);
  if (!a.visualize.empty()) {
    fs::path v = fs::absolute(a.visualize).lexically_normal();
    if (v.filename().empty()) v = v.parent_path();  // trailing separator
    swept += sweepStalePartials(v.parent_path());
  }
  if (swept > 0) std::cerr << "stagvio run: removed " << swept << " partial outputs of an earlier run that was killed\n";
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
  const std::string traj_tmp = staged.add(out / "trajectory.tum");
  std::ofstream diag_file(staged.add(out / "diagnostics.csv"));
  // The whole navigation state, for velocity / bias / scale studies (trajectory.tum has the pose only).
  std::ofstream states_file(staged.add(out / "states.csv"));
  const std::string summary_tmp = staged.add(out / "summary.json");
  if (!diag_file || !states_file) throw IoError("cannot write into " + a.out);
  const fs::path instances_dir = fs::path(a.dataset) / "mav0" / "cam0" / "instances";
  RunRecorder recorder(&states_file, &diag_file, std::move(gt_boxes),
                       fs::is_directory(instances_dir) ? instances_dir.string() : std::string(), a.visualize);
  pipeline->setOutputCallback([&](const PipelineOutput& o) { recorder.onOutput(o); });
  // On every path, an AsyncPipeline's workers drain into the recorder while
  // it and its streams still exist (they are destroyed after this guard).
  struct FinishOnExit {
    IPipeline& p;
    ~FinishOnExit() {
      try {
        (void)p.finish();
      } catch (...) {  // never throw while the stack unwinds
      }
    }
  } finish_on_exit{*pipeline};

  dataset::ReplayOptions ro;
  ro.td = config.td;
  ro.max_frames = a.max_frames;
  ro.wheel_speeds = !a.no_wheel;
  ro.realtime = a.realtime;
  ro.drop_late_frames = a.realtime && !a.async;  // async mode drops inside AsyncPipeline
  dataset::ReplayCallbacks cb;
  cb.warning = [](const std::string& w) { std::cerr << "stagvio run: " << w << '\n'; };
  if (a.init_from_gt) {
    cb.before_first_frame = [&](const ImageFrame& frame) {
      const Timestamp t = frame.stamp + config.td;
      const NavState s = ds->groundTruthStateAt(t);
      // The first sample at or after t: far after it, the truth does not
      // cover the images' start (and the estimator would wait for it forever).
      constexpr double kMaxGapS = 0.05;
      if (toSeconds(s.stamp - t) > kMaxGapS) {
        std::ostringstream os;
        os << "--init-from-gt: the ground truth has no sample within " << kMaxGapS << " s of the first frame (t = "
           << t << " ns); its first one after it is " << toSeconds(s.stamp - t)
           << " s later: the ground truth does not cover the images' start";
        throw IoError(os.str());
      }
      throwIfError(pipeline->estimator().setInitialState(s));
    };
  }
  cb.before_frame = [&](std::size_t, std::size_t, const ImageFrame& frame) { recorder.keepImage(frame.seq, frame.image); };
  // Ctrl-C stops between frames and unwinds: staged files are removed, earlier results kept.
  const InterruptGuard interrupt_guard;
  const bool tty = !a.quiet && isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  Timestamp first_stamp = -1;
  cb.after_frame = [&](std::size_t i, std::size_t n, const ImageFrame& frame) {
    throwIfInterrupted();
    // Memory at 10 % / 50 % of the frames: the readers stream, so it must stay flat.
    if (facts.rss_p10 < 0 && (i + 1) * 10 >= n) facts.rss_p10 = rssMiB();
    if (facts.rss_p50 < 0 && (i + 1) * 2 >= n) facts.rss_p50 = rssMiB();
    if (first_stamp < 0) first_stamp = frame.stamp;
    if (tty && (i % 5 == 0 || i + 1 == n)) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const int bar = static_cast<int>(30.0 * (i + 1) / n);
      std::cerr << "\r[" << std::string(bar, '#') << std::string(30 - bar, '.') << "] " << (i + 1) << '/' << n << "  "
                << std::fixed << std::setprecision(1) << (i + 1) / std::max(el, 1e-9) << " fps  "
                << std::setprecision(2) << toSeconds(frame.stamp - first_stamp) / std::max(el, 1e-9) << "x real time"
                << std::flush;
    }
  };
  facts.replay = dataset::replay(*ds, *pipeline, ro, cb);
  if (Status s = pipeline->finish(); !s.ok()) throw Error("async pipeline: " + s.toString());
  if (tty) std::cerr << '\n';
  facts.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (recorder.totals().frames == 0) throw Error("no frame was processed");
  facts.rss_end = rssMiB();
  facts.rss_peak = std::max(peakRssMiB(), facts.rss_end);  // the kernel's high-water mark lags a little
  facts.mode = a.mode;
  facts.async = a.async;
  facts.realtime = a.realtime;
  facts.no_wheel = a.no_wheel;
  facts.mono = a.mono;
  facts.td = config.td;
  facts.g_norm = config.imu.g_norm;
  facts.config_warnings = config.warnings;
  facts.stats = pipeline->stats();
  facts.estimator = pipeline->estimator().report();
  if (const auto* ap = dynamic_cast<const AsyncPipeline*>(pipeline.get())) facts.async_stats = ap->asyncStats();
  {
    const auto* ap = dynamic_cast<const AsyncPipeline*>(pipeline.get());
    const Pipeline* core = ap != nullptr ? &ap->pipeline() : dynamic_cast<const Pipeline*>(pipeline.get());
    if (const auto* rd = core ? dynamic_cast<const detection::ReplayDetector*>(&core->detector()) : nullptr) {
      facts.replay_detections = RunFacts::ReplayDetections{config.replay_detections_file, rd->detectionsInFile(),
                                                           rd->framesInFile(), rd->framesAsked(), rd->framesMatched()};
    }
  }
  const RunSummary summary(facts, recorder, *ds);

  eval::TumWriteOptions tum;
  tum.header = "stagvio " + a.mode + ": t[s] x y z qx qy qz qw (T_world_body)";
  tum.precision = 9;
  eval::writeTum(recorder.trajectory(), traj_tmp, tum);
  std::ofstream summary_file(summary_tmp);
  summary_file << summary.json().dump(2) << '\n';
  states_file.close();
  diag_file.close();
  summary_file.close();
  if (!diag_file || !states_file || !summary_file) throw IoError("write failed in " + a.out + " (disk full?)");
  recorder.commitOverlays();
  staged.commit({out / "summary.json"});
  for (const std::string& line : summary.lines()) std::cout << "stagvio run: " << line << '\n';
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
                  "but only when the run succeeds (a failing or interrupted run leaves them untouched); other files in it "
                  "are left alone; must not be inside a dataset; one run at a time (the folder is locked)")
      ->required();
  cmd->add_option("--mode", a->mode,
                  "stag: the configured chain; no-stabilization: raw detections as prompts (the paper's ablation); "
                  "no-mask: detector off, ANMS kept (what masking alone buys); "
                  "baseline: no masking and VINS-style redistribution (the paper's VINS-Mono comparison)")
      ->capture_default_str();
  cmd->add_option("--detections", a->detections, "Replay detections from this file (the detection-replay format)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--visualize", a->visualize, "Write overlays: a folder of PNGs (new, empty or an earlier run's overlays: it is replaced as a whole), "
                  "or FILE.avi / FILE.mp4; never inside a dataset");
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
  cmd->add_flag("--mono", a->mono, "Run a stereo rig's config on cam0 alone (cam1 and its images ignored)");
  cmd->callback([a, exit_code] { *exit_code = runDataset(*a); });
}

}  // namespace stagvio::cli
