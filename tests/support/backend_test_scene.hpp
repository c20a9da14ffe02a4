#pragma once
// Synthetic visual-inertial sequences for the back-end tests and benchmarks:
// the simulator's analytic trajectory and IMU, and feature tracks made by
// projecting a fixed random landmark field through the ground-truth camera
// poses (no images), so the back-end is tested in isolation.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "stagvio/core/feature.hpp"
#include "stagvio/core/imu.hpp"
#include "stagvio/core/nav_state.hpp"
#include "stagvio/sim/imu_simulator.hpp"
#include "stagvio/sim/simulation.hpp"
#include "stagvio/sim/trajectory.hpp"

namespace stagvio::estimation_test {

struct SceneOptions {
  double duration_s = 10.0;
  double camera_rate_hz = 10.0;
  double imu_rate_hz = 200.0;
  int max_features = 150;
  int landmarks = 4000;
  double pixel_noise_px = 0.0;  ///< Gaussian std on the observed pixels
  bool imu_noise = false;       ///< simulator noise and biases (else ideal IMU)
  unsigned seed = 7;
  double focal_px = 376.0;
  int width = 752, height = 480;
  bool stationary = false;      ///< platform at rest at the trajectory's start pose
  /// stationary: the depth range of the wall in front of the camera, m.
  double wall_near_m = 6.0, wall_far_m = 16.0;
  /// stationary: drift from the start pose at this constant world velocity
  /// (m/s) instead of resting: the IMU reads exactly as at rest.
  Eigen::Vector3d creep_velocity = Eigen::Vector3d::Zero();
  /// Camera clock offset td (VINS convention t_imu = t_cam + td): the
  /// frames' stamps are true time - td (truth.stamp stays the true time).
  double time_offset_s = 0.0;
  /// At rest for the first still_s seconds, then a smooth start (speed
  /// ramped up over ramp_s seconds, C1 in the speed) into the drive.
  double still_s = 0.0;
  double ramp_s = 2.0;
  sim::TrajectoryOptions trajectory;  ///< the drive (default: the simulator's)
  /// > 0: a rectified stereo rig, cam1 this far along cam0's x axis, m; the
  /// features get cam1 observations where cam1 sees the point (0: mono).
  double stereo_baseline_m = 0.0;
};

/// A livelier drive than the default (lap 20 s, strong speed modulation):
/// enough acceleration within ~1 s for the visual-inertial scale.
inline sim::TrajectoryOptions dynamicDrive() {
  sim::TrajectoryOptions t;
  t.lap_time_s = 20.0;
  t.speed_modulation = 0.4;
  return t;
}

/// Trajectory time tau(t) of the still-then-drive warp and its first two
/// derivatives: tau = 0 while still, tau' = 3u^2 - 2u^3 on the ramp, then 1.
inline void warpTime(double t, double still_s, double ramp_s, double* tau, double* d1, double* d2) {
  if (t <= still_s) {
    *tau = *d1 = *d2 = 0.0;
  } else if (t < still_s + ramp_s) {
    const double u = (t - still_s) / ramp_s;
    *tau = ramp_s * (u * u * u - 0.5 * u * u * u * u);
    *d1 = 3.0 * u * u - 2.0 * u * u * u;
    *d2 = 6.0 * u * (1.0 - u) / ramp_s;
  } else {
    *tau = 0.5 * ramp_s + (t - still_s - ramp_s);
    *d1 = 1.0;
    *d2 = 0.0;
  }
}

struct Frame {
  Timestamp stamp = 0;
  NavState truth;
  Features features;
};

struct Sequence {
  std::vector<ImuSample> imu;
  std::vector<Frame> frames;
  Pose3 T_body_cam;
  Pose3 T_body_cam1;  ///< stereo only
  Timestamp start_stamp = 0;  ///< true time of the trajectory's t = 0
  sim::TrajectoryOptions trajectory_options;
  double path_length_m = 0.0;
  sim::ImuSimOptions imu_options;
};

inline Sequence makeSequence(const SceneOptions& o) {
  Sequence seq;
  sim::Trajectory traj(o.trajectory);
  seq.trajectory_options = o.trajectory;
  seq.T_body_cam = sim::defaultBodyTCam();
  seq.T_body_cam1 = seq.T_body_cam * Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(o.stereo_baseline_m, 0, 0));
  auto state_at = [&](double t) {
    if (o.still_s > 0.0 && !o.stationary) {
      double tau, d1, d2;
      warpTime(t, o.still_s, o.ramp_s, &tau, &d1, &d2);
      sim::KinematicState k = traj.at(tau);
      const Eigen::Vector3d v = k.v_world;
      k.v_world = v * d1;
      k.a_world = k.a_world * d1 * d1 + v * d2;
      k.omega_body *= d1;
      return k;
    }
    sim::KinematicState k = traj.at(o.stationary ? 0.0 : t);
    if (o.stationary) {
      k.p_world += o.creep_velocity * t;
      k.v_world = o.creep_velocity;
      k.a_world.setZero();
      k.omega_body.setZero();
    }
    return k;
  };
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);

  // Landmarks on both sides of the road along the first part of the loop.
  std::vector<Eigen::Vector3d> points;
  const double theta_end = traj.phase(o.duration_s) + 0.6;
  for (int i = 0; i < o.landmarks; ++i) {
    const double theta = traj.phase(0.0) - 0.2 + uni(rng) * (theta_end - traj.phase(0.0) + 0.2);
    Eigen::Vector2d pt, normal, tangent;
    traj.frameAtPhase(theta, &pt, &normal, &tangent);
    const double side = uni(rng) < 0.5 ? -1.0 : 1.0;
    const double offset = 5.0 + 12.0 * uni(rng);
    const Eigen::Vector2d xy = pt + side * offset * normal;
    points.emplace_back(xy.x(), xy.y(), 0.2 + 8.0 * uni(rng));
  }
  if (o.stationary) {  // a wall in front of the camera
    const sim::KinematicState k = state_at(0.0);
    const Pose3 T_wc = k.T_world_body() * seq.T_body_cam;
    points.clear();
    for (int i = 0; i < o.landmarks; ++i) {
      const Eigen::Vector3d pc((uni(rng) - 0.5) * 16.0, (uni(rng) - 0.5) * 10.0,
                               o.wall_near_m + (o.wall_far_m - o.wall_near_m) * uni(rng));
      points.push_back(T_wc * pc);
    }
  }

  seq.imu_options.rate_hz = o.imu_rate_hz;
  sim::ImuSimulator imu_sim(seq.imu_options, o.seed);
  const Timestamp t0 = 1'000'000'000LL;
  seq.start_stamp = t0;
  const int n_imu = static_cast<int>(o.duration_s * o.imu_rate_hz) + 1;
  std::vector<Eigen::Vector3d> ba(static_cast<std::size_t>(n_imu)), bg(static_cast<std::size_t>(n_imu));
  for (int k = 0; k < n_imu; ++k) {
    const double t = k / o.imu_rate_hz;
    const Timestamp stamp = t0 + fromSeconds(t);
    const sim::KinematicState ks = state_at(t);
    seq.imu.push_back(o.imu_noise ? imu_sim.measure(ks, stamp) : sim::ImuSimulator::ideal(ks, stamp, seq.imu_options.gravity));
    ba[static_cast<std::size_t>(k)] = o.imu_noise ? imu_sim.accelBias() : Eigen::Vector3d::Zero();
    bg[static_cast<std::size_t>(k)] = o.imu_noise ? imu_sim.gyroBias() : Eigen::Vector3d::Zero();
  }

  std::map<int, FeatureId> tracked;  // landmark index -> feature id
  FeatureId next_id = 0;
  std::map<FeatureId, int> lengths;
  // Features' velocity as the KLT tracker computes it: backward difference
  // of the normalized point over the frame interval, zero for a new feature.
  std::map<FeatureId, Eigen::Vector2d> last_normalized;
  std::map<FeatureId, Eigen::Vector2d> this_normalized;
  const double frame_dt = 1.0 / o.camera_rate_hz;
  const int n_frames = static_cast<int>(o.duration_s * o.camera_rate_hz) + 1;
  Eigen::Vector3d last_p = Eigen::Vector3d::Zero();
  for (int f = 0; f < n_frames; ++f) {
    const double t = f / o.camera_rate_hz;
    const int imu_index = static_cast<int>(std::lround(t * o.imu_rate_hz));
    Frame fr;
    fr.stamp = t0 + fromSeconds(t) - fromSeconds(o.time_offset_s);
    const sim::KinematicState ks = state_at(t);
    fr.truth.stamp = t0 + fromSeconds(t);
    fr.truth.T_world_body = ks.T_world_body();
    fr.truth.v_world = ks.v_world;
    fr.truth.bias_accel = ba[static_cast<std::size_t>(std::min(imu_index, n_imu - 1))];
    fr.truth.bias_gyro = bg[static_cast<std::size_t>(std::min(imu_index, n_imu - 1))];
    if (f > 0) seq.path_length_m += (ks.p_world - last_p).norm();
    last_p = ks.p_world;
    const Pose3 T_cw = (ks.T_world_body() * seq.T_body_cam).inverse();
    const Pose3 T_c1w = (ks.T_world_body() * seq.T_body_cam1).inverse();
    auto projectInto = [&](const Pose3& T, int i, Eigen::Vector2d* px) {
      const Eigen::Vector3d pc = T * points[static_cast<std::size_t>(i)];
      if (pc.z() < 1.0 || pc.z() > 60.0) return false;
      *px = Eigen::Vector2d(o.focal_px * pc.x() / pc.z() + (o.width - 1) / 2.0,
                            o.focal_px * pc.y() / pc.z() + (o.height - 1) / 2.0);
      return px->x() >= 0 && px->y() >= 0 && px->x() <= o.width - 1 && px->y() <= o.height - 1;
    };
    auto project = [&](int i, Eigen::Vector2d* px) { return projectInto(T_cw, i, px); };
    std::map<int, FeatureId> next;
    auto emit = [&](int i, FeatureId id, const Eigen::Vector2d& px_true) {
      Feature ft;
      ft.id = id;
      ft.pixel = px_true + o.pixel_noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
      ft.normalized = Eigen::Vector2d((ft.pixel.x() - (o.width - 1) / 2.0) / o.focal_px,
                                      (ft.pixel.y() - (o.height - 1) / 2.0) / o.focal_px);
      ft.bearing = Eigen::Vector3d(ft.normalized.x(), ft.normalized.y(), 1.0).normalized();
      ft.track_length = ++lengths[id];
      Eigen::Vector2d px1;
      if (o.stereo_baseline_m > 0.0 && projectInto(T_c1w, i, &px1)) {
        CameraObservation c1;
        c1.pixel = px1 + o.pixel_noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
        c1.normalized = Eigen::Vector2d((c1.pixel.x() - (o.width - 1) / 2.0) / o.focal_px,
                                        (c1.pixel.y() - (o.height - 1) / 2.0) / o.focal_px);
        c1.bearing = Eigen::Vector3d(c1.normalized.x(), c1.normalized.y(), 1.0).normalized();
        ft.cam1 = c1;
      }
      const auto last = last_normalized.find(id);
      ft.velocity = last == last_normalized.end() ? Eigen::Vector2d::Zero()
                                                  : Eigen::Vector2d((ft.normalized - last->second) / frame_dt);
      this_normalized[id] = ft.normalized;
      fr.features.push_back(ft);
      next[i] = id;
    };
    for (const auto& [i, id] : tracked) {
      Eigen::Vector2d px;
      if (project(i, &px) && static_cast<int>(fr.features.size()) < o.max_features) emit(i, id, px);
    }
    // New features, in a random order, until max_features.
    std::vector<int> order(points.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::shuffle(order.begin(), order.end(), rng);
    for (int i : order) {
      if (static_cast<int>(fr.features.size()) >= o.max_features) break;
      if (next.count(i)) continue;
      Eigen::Vector2d px;
      if (project(i, &px)) emit(i, next_id++, px);
    }
    tracked = next;
    last_normalized.swap(this_normalized);
    this_normalized.clear();
    seq.frames.push_back(std::move(fr));
  }
  return seq;
}

}  // namespace stagvio::estimation_test
