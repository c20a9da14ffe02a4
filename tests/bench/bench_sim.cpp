// Simulator speed: one 752x480 frame of each environment at the high level.
#include <benchmark/benchmark.h>

#include "stagvio/sim/simulation.hpp"
#include "stagvio/sim/renderer.hpp"

namespace stagvio::sim {
namespace {

void BM_Sim_RenderFrame(benchmark::State& state) {
  SceneOptions so;
  so.environment = static_cast<Environment>(state.range(0));
  so.level = DynamicLevel::kHigh;
  const Trajectory traj;
  const Scene scene = buildScene(so, traj);
  const Renderer r(defaultSimCamera(), scene, traj, 1);
  double t = 0.0;
  std::uint64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(r.render(t, traj.at(t).T_world_body() * defaultBodyTCam(), i++));
    t += 0.5;
  }
  state.SetLabel(toString(so.environment));
}
BENCHMARK(BM_Sim_RenderFrame)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace stagvio::sim
