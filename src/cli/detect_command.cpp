// `stagvio detect`: runs the configured detector over a video, an image folder
// or a EuRoC-layout dataset and writes the detection-replay file
// (docs/simulator.md, "Detection-replay format"), so that heavy detectors can
// run offline.

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "cli_util.hpp"
#include "commands.hpp"
#include "frame_source.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/stage_factory.hpp"

namespace stagvio::cli {

namespace {

namespace fs = std::filesystem;

struct DetectArgs {
  std::string config, out;
  FrameSourceArgs input;
  bool gray = false, quiet = false;
};

std::string fmt(double v, int digits) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

void progressBar(int i, int n, double ms) {
  constexpr int kWidth = 30;
  std::cerr << "\rstagvio detect: [";
  const int filled = n > 0 ? std::min(kWidth, (i * kWidth) / n) : 0;
  for (int k = 0; k < kWidth; ++k) std::cerr << (k < filled ? '=' : (k == filled ? '>' : ' '));
  std::cerr << "] " << i;
  if (n > 0) std::cerr << '/' << n;
  std::cerr << "  " << fmt(ms, 1) << " ms/frame" << std::flush;
}

int runDetect(const DetectArgs& a) {
  requireOneInput(a.input);
  // The output path is checked before the detector runs, so a file in the
  // way is named at once, not as a filesystem error after the detector ran.
  checkOutputFile("--out", a.out);
  for (const std::string* in : {&a.input.images, &a.input.dataset}) {
    if (!in->empty()) refuseInsideInput("--out", a.out, *in);
  }
  const Config config = loadConfig(a.config);
  refuseOutputCollisions({{"--out", a.out}}, {{"--config", a.config}, {"--video", a.input.video}});
  if (config.detector_type == "none") {
    throw ConfigError(a.config + ": key 'stagvio.detector.type': is 'none'; configure a detector to run");
  }
  std::unique_ptr<detection::IDetector> detector = makeDetector(config);
  FrameSource src;
  openFrameSource(a.input, &src);
  int total = src.total();
  if (a.input.max_frames > 0 && (total <= 0 || a.input.max_frames < total)) total = a.input.max_frames;

  const fs::path out_path(a.out);
  std::error_code ec;
  if (out_path.has_parent_path()) fs::create_directories(out_path.parent_path(), ec);
  if (ec) throw IoError("--out: cannot create the folder of '" + a.out + "': " + ec.message());
  StagedFiles staged;  // renamed over --out only when every frame was processed
  std::ofstream out(staged.add(out_path));
  if (!out) throw IoError("--out: cannot write '" + a.out + "'");
  out << "#timestamp [ns],x0 [px],y0 [px],x1 [px],y1 [px],score,class_id\n";

  double total_ms = 0.0;
  int frames = 0, with = 0;
  long detections = 0;
  for (std::size_t i = 0;; ++i) {
    if (a.input.max_frames > 0 && frames >= a.input.max_frames) break;
    ImageFrame f;
    if (!readFrame(src, i, a.gray, &f)) break;
    const auto t0 = std::chrono::steady_clock::now();
    const Detections dets = detector->detect(f);
    total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ++frames;
    with += dets.empty() ? 0 : 1;
    detections += static_cast<long>(dets.size());
    for (const Detection& d : dets) {
      out << f.stamp << ',' << fmt(d.box.left(), 2) << ',' << fmt(d.box.top(), 2) << ',' << fmt(d.box.right(), 2)
          << ',' << fmt(d.box.bottom(), 2) << ',' << fmt(d.score, 4) << ',' << d.class_id << '\n';
    }
    if (!a.quiet && (frames % 10 == 0 || frames == total)) progressBar(frames, total, total_ms / frames);
  }
  if (!a.quiet) std::cerr << '\n';
  out.close();
  if (!out) throw IoError("--out: write failed for '" + a.out + "'");
  if (frames == 0) throw IoError("no frame could be read from the input");
  staged.commit();
  std::cout << "stagvio detect: wrote " << a.out << ": detector=" << detector->name() << " frames=" << frames
            << " detections=" << detections << " (" << fmt(static_cast<double>(detections) / frames, 2)
            << "/frame) frames_with_detections=" << with << " (" << fmt(100.0 * with / frames, 1)
            << "%) mean_ms/frame=" << fmt(total_ms / frames, 2) << '\n';
  return 0;
}

}  // namespace

void registerDetectCommand(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<DetectArgs>();
  CLI::App* cmd = app.add_subcommand(
      "detect", "Run the configured detector over a sequence and write the detection-replay CSV (docs/simulator.md)");
  cmd->add_option("--config", a->config, "Config file whose stagvio.detector section selects the detector")
      ->required()
      ->check(CLI::ExistingFile);
  addFrameSourceOptions(cmd, &a->input);
  cmd->add_option("--out", a->out, "Output detection-replay CSV (replaced if it exists, once every frame is processed)")->required();
  cmd->add_flag("--gray", a->gray, "Convert colour frames to grayscale first (what the pipeline sees)");
  cmd->add_flag("--quiet", a->quiet, "No progress output");
  cmd->callback([a, exit_code] { *exit_code = runDetect(*a); });
}

}  // namespace stagvio::cli
