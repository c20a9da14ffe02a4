// Back-end speed: per-frame cost of estimation::SlidingWindowEstimator::addFrame
// (pre-integration, triangulation, Ceres solve, marginalization, the newest
// state's covariance) on a
// synthetic sequence, window 10, up to 150 features, 20 Hz camera, default
// solver options (dogleg, dense Schur, 8 iterations, no wall-clock budget).
//
// Machines differ and this one is shared: every figure is also given as a
// ratio to a fixed reference workload timed in the same benchmark (a dense
// 300 x 300 Cholesky factorization, the median of 15), so that runs on
// different machines or under different load compare. *_cpu_* figures are
// the thread's CPU time (less sensitive to other processes than wall time).

#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <map>
#include <vector>

#include "support/backend_noise.hpp"
#include "support/backend_test_scene.hpp"
#include "estimation/imu_preintegration.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"

namespace {

using namespace stagvio;

const estimation_test::Sequence& sequence(int features) {
  static std::map<int, estimation_test::Sequence> cache;
  auto it = cache.find(features);
  if (it == cache.end()) {
    estimation_test::SceneOptions so;
    so.duration_s = 10.0;
    so.camera_rate_hz = 20.0;
    so.max_features = features;
    so.pixel_noise_px = 0.5;
    so.imu_noise = true;
    it = cache.emplace(features, estimation_test::makeSequence(so)).first;
  }
  return it->second;
}

double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

/// The reference workload: LLT of a fixed 300 x 300 SPD matrix (entries
/// from a fixed integer generator, so every machine factors the same
/// matrix). Median wall and thread-CPU ms of 15 factorizations.
struct Reference {
  double wall_ms = 0.0, cpu_ms = 0.0;
};
Reference referenceWorkload() {
  constexpr int n = 300;
  Eigen::MatrixXd M(n, n);
  std::uint32_t x = 12345u;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      x = x * 1664525u + 1013904223u;  // LCG (Numerical Recipes)
      M(i, j) = static_cast<double>(x >> 8) / static_cast<double>(1u << 24) - 0.5;
    }
  const Eigen::MatrixXd A = M.transpose() * M + n * Eigen::MatrixXd::Identity(n, n);
  std::vector<double> wall, cpu;
  for (int k = 0; k < 15; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = threadCpuMs();
    Eigen::LLT<Eigen::MatrixXd> llt(A);
    benchmark::DoNotOptimize(llt.matrixLLT().data());
    cpu.push_back(threadCpuMs() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return {median(wall), median(cpu)};
}

void BM_Backend_ReferenceWorkload(benchmark::State& state) {
  Reference r;
  for (auto _ : state) r = referenceWorkload();
  state.counters["ref_ms"] = r.wall_ms;
  state.counters["ref_cpu_ms"] = r.cpu_ms;
}
BENCHMARK(BM_Backend_ReferenceWorkload)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_Backend_SlidingWindowFrame(benchmark::State& state) {
  const estimation_test::Sequence& seq = sequence(static_cast<int>(state.range(0)));
  const ImuNoiseOptions noise = estimation_test::noiseFor(seq);
  std::vector<double> frame_ms, frame_cpu_ms, solve_ms, iterations, uncertainty_ms;
  int stalled = 0;  // solves that rejected every step (BackendSolverReport::stalled)
  // The reference before and after the frames (the load may change).
  const Reference ref_before = referenceWorkload();
  for (auto _ : state) {
    estimation::SlidingWindowEstimatorOptions options;
    // Second argument k > 0: solver.function_tolerance 10^-k instead of the
    // default 1e-4 (k = 6: Ceres' default).
    if (state.range(1) > 0) options.solver.function_tolerance = std::pow(10.0, -static_cast<double>(state.range(1)));
    estimation::SlidingWindowEstimator est(options, noise, seq.T_body_cam);
    (void)est.setInitialState(seq.frames.front().truth);
    std::size_t k = 0;
    for (std::size_t f = 0; f < seq.frames.size(); ++f) {
      while (k < seq.imu.size() && seq.imu[k].stamp <= seq.frames[f].stamp) (void)est.addImu(seq.imu[k++]);
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = threadCpuMs();
      const estimation::EstimatorOutput out = est.addFrame(seq.frames[f].stamp, seq.frames[f].features);
      const double c1 = threadCpuMs();
      const auto t1 = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(out);
      if (f >= 20) {  // window full
        frame_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        frame_cpu_ms.push_back(c1 - c0);
        solve_ms.push_back(1e3 * est.lastSolverReport().solve_time_s);
        uncertainty_ms.push_back(1e3 * est.lastSolverReport().uncertainty_time_s);
        iterations.push_back(est.lastSolverReport().iterations);
        stalled += est.lastSolverReport().stalled;
      }
    }
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  auto p95 = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(0.95 * static_cast<double>(v.size() - 1))];
  };
  state.counters["frame_ms_mean"] = mean(frame_ms);
  state.counters["frame_ms_p95"] = p95(frame_ms);
  state.counters["solve_ms_mean"] = mean(solve_ms);
  state.counters["solve_ms_p95"] = p95(solve_ms);
  state.counters["frames"] = static_cast<double>(seq.frames.size());
  // The newest state's covariance (UncertaintyOptions), part of frame_ms.
  state.counters["uncertainty_ms_mean"] = mean(uncertainty_ms);
  state.counters["uncertainty_share"] = frame_ms.empty() ? 0.0 : mean(uncertainty_ms) / mean(frame_ms);
  state.counters["frame_cpu_ms_mean"] = mean(frame_cpu_ms);
  state.counters["iterations_mean"] = mean(iterations);
  state.counters["stalled_share"] = iterations.empty() ? 0.0 : stalled / static_cast<double>(iterations.size());
  const Reference ref_after = referenceWorkload();
  const double ref_ms = 0.5 * (ref_before.wall_ms + ref_after.wall_ms);
  const double ref_cpu_ms = 0.5 * (ref_before.cpu_ms + ref_after.cpu_ms);
  state.counters["ref_ms"] = ref_ms;
  state.counters["solve_per_ref"] = ref_ms > 0.0 ? mean(solve_ms) / ref_ms : 0.0;
  state.counters["frame_per_ref"] = ref_ms > 0.0 ? mean(frame_ms) / ref_ms : 0.0;
  state.counters["frame_cpu_per_ref"] = ref_cpu_ms > 0.0 ? mean(frame_cpu_ms) / ref_cpu_ms : 0.0;
}
BENCHMARK(BM_Backend_SlidingWindowFrame)
    ->Args({150, 0})
    ->Args({60, 0})
    ->Args({150, 6})
    ->Args({150, 4})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

void BM_Backend_Preintegrate200Samples(benchmark::State& state) {
  const estimation_test::Sequence& seq = sequence(60);
  ImuNoiseOptions noise;
  for (auto _ : state) {
    estimation::ImuPreintegration pre(noise, seq.imu[0], Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    for (std::size_t k = 1; k <= 200; ++k) (void)pre.integrate(seq.imu[k]);
    benchmark::DoNotOptimize(pre.deltas());
  }
}
BENCHMARK(BM_Backend_Preintegrate200Samples)->Unit(benchmark::kMicrosecond);

}  // namespace
