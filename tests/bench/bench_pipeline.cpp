// Whole-pipeline throughput, sync vs async: a simulated 752x480
// city drive (day, high dynamic level, 10 s from rest, seed 1: the demo's
// sequence), all frames and IMU in memory, the sequence's own config with
// (a) the replayed simulated detections (the geometry chain's speed) and
// (b) Yolo-Fastest 1.1 from ../shared/models (skipped when absent). Arg 0:
// Pipeline, 1: AsyncPipeline (blocking: every frame processed, so the
// counters compare the same work). Counter fps = frames / wall time.
// BM_Pipeline_ReplayStereo: the same drive with a stereo rig (cam1 rendered,
// the left-right matcher and the stereo back-end), against BM_Pipeline_Replay
// in the same run.
//
//   ./build/tests/bench/stagvio_bench --benchmark_filter=BM_Pipeline
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>

#include "stagvio/dataset/dataset.hpp"
#include "stagvio/dataset/rosbag_dataset.hpp"
#include "stagvio/pipeline/async_pipeline.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "stagvio/sim/simulation.hpp"

namespace stagvio {
namespace {

struct Recorded {
  std::string dir;
  std::vector<ImageFrame> frames;
  std::vector<ImuSample> imu;
};

Recorded record(bool stereo) {
  Recorded out;
  out.dir = (std::filesystem::temp_directory_path() /
             (stereo ? "stagvio_bench_pipeline_seq_stereo" : "stagvio_bench_pipeline_seq"))
                .string();
  sim::SimulationOptions o;
  o.stereo = stereo;
  {
    o.scene.environment = sim::Environment::kDay;
    o.scene.level = sim::DynamicLevel::kHigh;
    o.scene.duration_s = 10.0;
    o.scene.seed = 1;
    o.trajectory.still_s = 2.0;
    o.trajectory.launch_s = 2.0;
    sim::writeSimulation(o, out.dir);
  }
  auto ds = dataset::openDatasetFor(out.dir, loadConfig(out.dir + "/config.yaml"));
  ImageFrame f;
  while (ds->nextImage(&f)) out.frames.push_back(f);
  ImuSample s;
  while (ds->nextImu(&s)) out.imu.push_back(s);
  return out;
}

const Recorded& recorded(bool stereo = false) {
  static const Recorded mono = record(false);
  if (!stereo) return mono;
  static const Recorded st = record(true);
  return st;
}

std::string yoloDir() {
  const char* d = std::getenv("STAGVIO_SHARED_DIR");
  return std::string(d != nullptr ? d : STAGVIO_BENCH_DEFAULT_SHARED_DIR) + "/models/yolo-fastest-1.1";
}

template <typename P>
void feedAll(P& p, const Recorded& r) {
  std::size_t k = 0;
  for (const ImageFrame& f : r.frames) {
    while (k < r.imu.size() && r.imu[k].stamp <= f.stamp) (void)p.onImu(r.imu[k++]);
    (void)p.onImage(f);
  }
}

void pipelineBench(benchmark::State& state, bool yolo, bool stereo = false) {
  const Recorded& r = recorded(stereo);
  Config c = loadConfig(r.dir + "/config.yaml");
  if (yolo) {
    const std::string m = yoloDir();
    if (!std::filesystem::exists(m + "/yolo-fastest-1.1.weights")) {
      state.SkipWithError(("Yolo-Fastest not found in " + m).c_str());
      return;
    }
    c.detector_type = "darknet_yolo";
    c.darknet_yolo_detector.cfg_path = m + "/yolo-fastest-1.1.cfg";
    c.darknet_yolo_detector.weights_path = m + "/yolo-fastest-1.1.weights";
    c.darknet_yolo_detector.postprocess.confidence_threshold = 0.3f;
  } else {
    c.replay_detections_file = r.dir + "/mav0/stagvio/detections.csv";
  }
  const bool async = state.range(0) == 1;
  double frames = 0, seconds = 0, estimate_ms = 0, track_ms = 0, detect_ms = 0, stereo_ms = 0;
  for (auto _ : state) {
    Pipeline p = Pipeline::fromConfig(c);
    auto count = [&](const PipelineOutput& o) {
      frames += 1;
      estimate_ms += o.diagnostics.timings.estimate_ms;
      track_ms += o.diagnostics.timings.track_features_ms;
      detect_ms += o.diagnostics.timings.detect_ms;
      stereo_ms += o.diagnostics.timings.stereo_ms;
    };
    const auto t0 = std::chrono::steady_clock::now();
    if (async) {
      AsyncPipeline ap(std::move(p));
      ap.setOutputCallback(count);
      feedAll(ap, r);
      ap.stop();
    } else {
      p.setOutputCallback(count);
      feedAll(p, r);
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["fps"] = frames / std::max(seconds, 1e-9);
  state.counters["estimate_ms"] = estimate_ms / std::max(frames, 1.0);
  state.counters["track_ms"] = track_ms / std::max(frames, 1.0);
  state.counters["detect_ms"] = detect_ms / std::max(frames, 1.0);
  if (stereo) state.counters["stereo_ms"] = stereo_ms / std::max(frames, 1.0);
  state.SetLabel(std::string(async ? "async" : "sync") + (yolo ? ", Yolo-Fastest" : ", replayed detections") +
                 (stereo ? ", stereo" : ""));
}

void BM_Pipeline_Replay(benchmark::State& state) { pipelineBench(state, false); }
BENCHMARK(BM_Pipeline_Replay)->Arg(0)->Arg(1)->Iterations(2)->Unit(benchmark::kSecond)->UseRealTime();
void BM_Pipeline_ReplayStereo(benchmark::State& state) { pipelineBench(state, false, true); }
BENCHMARK(BM_Pipeline_ReplayStereo)->Arg(0)->Arg(1)->Iterations(2)->Unit(benchmark::kSecond)->UseRealTime();
void BM_Pipeline_YoloFastest(benchmark::State& state) { pipelineBench(state, true); }
BENCHMARK(BM_Pipeline_YoloFastest)->Arg(0)->Arg(1)->Iterations(2)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace stagvio
