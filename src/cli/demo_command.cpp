// `stagvio demo`: runs the full stage chain on a short generated sequence
// and prints per-stage diagnostics for every frame.

#include <fstream>
#include <iomanip>
#include <iostream>
#include <random>

#include "cli_util.hpp"
#include "commands.hpp"
#include "demo_sequence.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/stage_factory.hpp"

namespace stagvio::cli {

namespace {

// Stands in for a real detector: reports the sequence's true boxes with
// Gaussian jitter on centre and size, as a CPU detector would.
class JitteredTruthDetector final : public detection::IDetector {
 public:
  JitteredTruthDetector(double jitter_px, std::uint32_t seed) : jitter_px_(jitter_px), rng_(seed) {}
  void setTruth(Detections truth) { truth_ = std::move(truth); }
  Detections detect(const ImageFrame& /*frame*/) override {
    std::normal_distribution<double> n(0.0, jitter_px_);
    Detections out = truth_;
    for (Detection& d : out) {
      d.box.cx += n(rng_);
      d.box.cy += n(rng_);
      d.box.w = std::max(1.0, d.box.w + n(rng_));
      d.box.h = std::max(1.0, d.box.h + n(rng_));
    }
    return out;
  }
  std::string name() const override { return "demo_truth"; }

 private:
  double jitter_px_;
  std::mt19937 rng_;
  Detections truth_;
};

struct DemoArgs {
  int frames = 60;
  std::uint32_t seed = 7;
  double jitter_px = 4.0;
  std::string config_path;
  std::string csv_path;
  bool quiet = false;
};

int runDemo(const DemoArgs& args) {
  DemoSequenceOptions so;
  so.frames = args.frames;
  so.seed = args.seed;
  const DemoSequence seq(so);

  Config config = args.config_path.empty() ? Config() : loadConfig(args.config_path);
  config.camera = seq.camera();
  if (Status s = config.validate(); !s.ok()) throw ConfigError(s.message());

  PipelineStages stages = makeStages(config);
  auto detector = std::make_unique<JitteredTruthDetector>(args.jitter_px, args.seed + 1);
  JitteredTruthDetector* det = detector.get();
  stages.detector = std::move(detector);  // swap in the demo's detector
  Pipeline pipeline(config.camera, config.pipeline, std::move(stages));

  std::ofstream csv;
  StagedFiles staged;  // renamed into place at the end: a hard link is replaced, not written through
  if (!args.csv_path.empty()) {
    checkOutputFile("--csv", args.csv_path);
    std::vector<NamedPath> inputs = {{"--config", args.config_path}};
    if (config.detector_type == "replay") inputs.push_back({"config's replay file", config.replay_detections_file});
    for (const std::string& f : config.calibration_files) inputs.push_back({"config's camera file", f});
    refuseOutputCollisions({{"--csv", args.csv_path}}, inputs);
    csv.open(staged.add(args.csv_path));
    if (!csv) throw IoError("cannot write " + args.csv_path);
    csv << diagnosticsCsvHeader() << '\n';
  }
  FrameDiagnostics sum;
  int n = 0;
  pipeline.setOutputCallback([&](const PipelineOutput& out) {
    const FrameDiagnostics& d = out.diagnostics;
    if (!args.quiet) std::cout << toString(d) << '\n';
    if (csv) csv << toCsvRow(d) << '\n';
    ++n;
    sum.detections += d.detections;
    sum.features_total += d.features_total;
    sum.features_dropped_by_mask += d.features_dropped_by_mask;
    sum.features_added += d.features_added;
    sum.mask_coverage_refined += d.mask_coverage_refined;
    sum.timings.total_ms += d.timings.total_ms;
  });

  std::cout << "stagvio demo: " << seq.size() << " generated frames (752x480, 20 Hz) with moving boxes; stages: "
            << pipeline.detector().name() << " -> " << pipeline.promptTracker().name() << " -> "
            << pipeline.segmenter().name() << " -> " << pipeline.maskRefiner().name() << " -> "
            << pipeline.featureTracker().name() << " + " << pipeline.redistributor().name()
            << " -> " << pipeline.estimator().name() << '\n';
  for (int i = 0; i < seq.size(); ++i) {
    DemoFrame f = seq.frame(i);
    for (const ImuSample& s : f.imu) {
      if (Status st = pipeline.onImu(s); !st.ok()) {
        std::cerr << "stagvio demo: IMU rejected: " << st.toString() << '\n';
        return 1;
      }
    }
    det->setTruth(f.truth);
    if (Status st = pipeline.onImage(f.frame); !st.ok()) {
      std::cerr << "stagvio demo: frame rejected: " << st.toString() << '\n';
      return 1;
    }
  }
  if (n == 0) {
    std::cerr << "stagvio demo: no frame was processed\n";
    return 1;
  }
  const double inv = 1.0 / n;
  std::cout << std::fixed << std::setprecision(2) << "summary: frames=" << n
            << " mean detections=" << sum.detections * inv
            << " mean refined mask coverage=" << 100.0 * sum.mask_coverage_refined * inv << "%"
            << " mean features=" << sum.features_total * inv
            << " dropped by mask=" << sum.features_dropped_by_mask
            << " added=" << sum.features_added << " mean total ms/frame=" << sum.timings.total_ms * inv << '\n';
  const PipelineStats& st = pipeline.stats();
  std::cout << "inputs: images accepted=" << st.images_accepted << " rejected=" << st.images_rejected
            << " failed=" << st.images_failed << " imu accepted=" << st.imu_accepted
            << " rejected=" << st.imu_rejected << '\n';
  if (csv.is_open()) {
    csv.close();
    if (!csv) throw IoError("--csv: cannot write " + args.csv_path + " (disk full?)");
    staged.commit();
  }
  return 0;
}

}  // namespace

void registerDemoCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand("demo", "Run the pipeline on a short generated sequence and print diagnostics");
  cmd->add_option("--frames", args->frames, "Number of frames")->check(CLI::Range(2, 100000));
  cmd->add_option("--seed", args->seed, "Random seed of the generated scene");
  cmd->add_option("--jitter", args->jitter_px, "Std-dev of the simulated detector's box noise, px")
      ->check(finiteRange(0.0, 100.0));
  cmd->add_option("--config", args->config_path, "Config file (stage selection; the camera is the demo's)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--csv", args->csv_path, "Write per-frame diagnostics to this CSV file");
  cmd->add_flag("--quiet", args->quiet, "Print only the summary");
  cmd->callback([args, exit_code] { *exit_code = runDemo(*args); });
}

}  // namespace stagvio::cli
