#pragma once
// A tiny simulated sequence on disk for the dataset tests.

#include <string>

#include "stagvio/sim/simulation.hpp"

namespace stagvio::test {

/// Writes a 0.5 s, highly dynamic, 188x120 simulated sequence (EuRoC/ASL
/// layout with config, detections and ground truth) into `dir`; `stereo`
/// adds the right camera mav0/cam1 (stagvio sim --stereo).
inline void writeTinySequence(const std::string& dir, bool stereo = false) {
  sim::SimulationOptions o;
  o.scene.duration_s = 0.5;
  o.scene.level = sim::DynamicLevel::kHigh;
  o.camera.image_width = 188;
  o.camera.image_height = 120;
  o.camera.fx = o.camera.fy = 94.0;
  o.camera.cx = 94.0;
  o.camera.cy = 60.0;
  o.stereo = stereo;
  sim::writeSimulation(o, dir);
}

}  // namespace stagvio::test
