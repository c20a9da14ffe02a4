#pragma once
/// \file sim/simulation.hpp
/// Generates a whole simulated sequence on disk in the EuRoC/ASL layout
/// (so that any EuRoC reader can use it) plus stagvio's extras. The output
/// is a pure function of (SimulationOptions, seed): the same inputs give
/// byte-identical files. See docs/simulator.md for the layout and formats.

#include <functional>
#include <string>

#include "stagvio/core/camera.hpp"
#include "stagvio/export.hpp"
#include "stagvio/core/pose.hpp"
#include "stagvio/sim/detector_model.hpp"
#include "stagvio/sim/imu_simulator.hpp"
#include "stagvio/sim/scene.hpp"
#include "stagvio/sim/trajectory.hpp"

namespace stagvio::sim {

/// VIODE's camera-to-body rotation (body x forward, y right, z down; camera
/// z forward, x right, y down) with a small lever arm.
STAGVIO_EXPORT Pose3 defaultBodyTCam();

/// 752x480 pinhole, f = 376 px (VIODE's) with mild barrel distortion.
STAGVIO_EXPORT CameraOptions defaultSimCamera();

struct STAGVIO_EXPORT SimulationOptions {
  SceneOptions scene;  ///< environment, dynamic level, duration, seed
  TrajectoryOptions trajectory;
  CameraOptions camera = defaultSimCamera();
  double camera_rate_hz = 20.0;  ///< Hz, in [1, 200]
  ImuSimOptions imu;
  SimulatedDetectorOptions detector;
  Pose3 T_body_cam = defaultBodyTCam();
  /// Camera clock offset td (VINS convention t_imu = t_cam + td): image
  /// stamps are written as true time - td. s, |td| < 0.1.
  double time_offset_s = 0.0;
  Timestamp start_stamp = 1'600'000'000'000'000'000LL;  ///< ns of t = 0
  bool write_images = true;  ///< false: ground truth, IMU and detections only (fast)
  /// Wheel odometry (drive only): > 0 writes mav0/wheel0/data.csv at
  /// wheel_rate_hz, the true speed |v| plus white noise of this std, m/s,
  /// clipped at 0 (exactly 0 while the vehicle stands), times
  /// (1 + wheel_scale_error) (a tyre-radius error). 0: no wheel file.
  double wheel_speed_sigma_mps = 0.0;
  double wheel_rate_hz = 50.0;      ///< Hz, in [1, 1000]
  double wheel_scale_error = 0.0;   ///< in (-0.2, 0.2)
  /// A second camera, cam1: a rectified stereo pair with cam0, the same
  /// intrinsics, distortion and rotation, stereo_baseline_m to the right of
  /// cam0 along its x axis (EuRoC's convention, T_cam0_cam1 = (+b, 0, 0)).
  /// Writes mav0/cam1 like cam0 (images, instance ids, data.csv with the same
  /// stamps, sensor.yaml) and VINS-Fusion's num_of_cam, body_T_cam0 and
  /// body_T_cam1 into config.yaml. Detections, ground-truth boxes and
  /// frames.csv stay cam0's. Off: mav0/cam1 is removed if present.
  bool stereo = false;
  double stereo_baseline_m = 0.11;  ///< m, in (0, 2] when stereo; EuRoC's is 0.11

  /// cam1-to-body: T_body_cam * (no rotation, (stereo_baseline_m, 0, 0)).
  Pose3 T_body_cam1() const;

  Status validate() const;
};

struct SimulationSummary {
  int frames = 0;
  int imu_samples = 0;
  double path_length_m = 0.0;
  double dynamic_fraction_mean = 0.0;
  double dynamic_fraction_max = 0.0;
  double render_ms_mean = 0.0;  ///< wall-clock, not written to disk
  int detections = 0;
};

/// Per-frame progress: (frame index, frame count).
using SimulationProgress = std::function<void(int, int)>;

/// Writes the sequence into `out_dir` (created if needed; existing files
/// there are overwritten). Throws IoError when a file cannot be written and
/// InvalidArgumentError for invalid options.
STAGVIO_EXPORT SimulationSummary writeSimulation(const SimulationOptions& options, const std::string& out_dir,
                                                 const SimulationProgress& progress = {});

}  // namespace stagvio::sim
