#pragma once
/// \file estimation/sliding_window/window.hpp
/// The sliding window's state (internal to SlidingWindowEstimator): its
/// frames (pose, velocity, biases, the IMU pre-integration from the previous
/// frame), the landmarks with their observations and inverse depths, and the
/// extrinsic / time-offset parameter blocks every visual factor shares.
/// Observation bookkeeping: adding a frame's features, removing a frame's
/// observations (re-anchoring, dropping orphan landmarks).

#include <algorithm>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "estimation/imu_factor.hpp"
#include "estimation/imu_preintegration.hpp"
#include "estimation/init/closed_form_gate.hpp"
#include "estimation/wheel_speed_factor.hpp"
#include "estimation/pose_parameterization.hpp"
#include "stagvio/core/feature.hpp"
#include "stagvio/core/nav_state.hpp"
#include "stagvio/core/pose.hpp"
#include "stagvio/core/time.hpp"


namespace stagvio::estimation::sw {

struct Frame {
  std::int64_t id = 0;
  Timestamp stamp = 0;  ///< IMU clock: camera stamp + td_capture
  double td_capture = 0.0;  ///< td estimate (s) when the frame arrived (its stamp shift, to the ns)
  double pose[7];
  double speed_bias[9];
  std::unique_ptr<ImuPreintegration> preintegration;  ///< previous frame -> this one (null for the first)
  std::unique_ptr<ImuFactor> imu_factor;
  /// The wheel speed at the frame (sw::attachWheelSpeeds), null without one;
  /// provisional while it is the newest sample held, not interpolated.
  std::unique_ptr<WheelSpeedFactor> wheel_factor;
  bool wheel_provisional = false;

  NavState state() const {
    NavState s;
    s.stamp = stamp;
    s.T_world_body = poseFromArray(pose);
    s.v_world = Eigen::Map<const Eigen::Vector3d>(speed_bias);
    s.bias_accel = Eigen::Map<const Eigen::Vector3d>(speed_bias + 3);
    s.bias_gyro = Eigen::Map<const Eigen::Vector3d>(speed_bias + 6);
    return s;
  }
  void setState(const NavState& s) {
    poseToArray(s.T_world_body, pose);
    Eigen::Map<Eigen::Vector3d> v(speed_bias), ba(speed_bias + 3), bg(speed_bias + 6);
    v = s.v_world;
    ba = s.bias_accel;
    bg = s.bias_gyro;
  }
  Eigen::Vector3d ba() const { return Eigen::Map<const Eigen::Vector3d>(speed_bias + 3); }
  Eigen::Vector3d bg() const { return Eigen::Map<const Eigen::Vector3d>(speed_bias + 6); }
};

struct Observation {
  std::int64_t frame_id;
  Eigen::Vector2d m;  ///< undistorted normalized point
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  ///< normalized-plane velocity, 1/s
  double td_capture = 0.0;                             ///< the frame's td_capture, s
  /// Stereo: the same point seen by cam1 in this frame (undistorted
  /// normalized in cam1), when the front-end matched it.
  bool has_cam1 = false;
  Eigen::Vector2d m_cam1 = Eigen::Vector2d::Zero();
};

struct Landmark {
  std::vector<Observation> obs;  ///< obs[0] is the anchor
  /// The landmark's parameter block: [0] inverse depth in the anchor camera
  /// (1/m); [1], [2] the anchor's normalized point minus its (td-compensated)
  /// observation, estimated with estimate_anchor_bearing, zero otherwise.
  /// The solver sees `state` (size landmarkBlockSize()) or `state[0]` alone.
  double state[3] = {0.0, 0.0, 0.0};
  bool has_depth = false;

  double& invDepth() { return state[0]; }
  double invDepth() const { return state[0]; }
  Eigen::Vector2d anchorOffset() const { return Eigen::Vector2d(state[1], state[2]); }
};

/// A landmark's observations in frames `a` and `b` (null where it has none).
struct ObservationPair {
  const Observation* a = nullptr;
  const Observation* b = nullptr;
};
ObservationPair observationsIn(const Landmark& l, std::int64_t frame_a, std::int64_t frame_b);

/// A feature's image velocity, zero when not finite.
Eigen::Vector2d velocityOf(const Feature& ft);

/// Frames, landmarks and the calibration blocks they share.
struct Window {
  std::deque<std::unique_ptr<Frame>> frames;
  std::map<FeatureId, Landmark> landmarks;
  /// Before initialization: a visual-inertial attempt on these frames found
  /// the scale not observable yet, so the buffer grows in span
  /// (InitializationOptions::max_span_s). Cleared with the window.
  bool vi_needs_span = false;
  /// ... and it has reached max_span_s since: waiting adds no information
  /// (InitializationOptions::full_span_max_relative_scale_std).
  bool vi_span_full = false;
  /// Before initialization: the closed form's consecutive-agreement gate
  /// (ClosedFormInitializerOptions::confirmations). Reset with the window.
  ClosedFormGate closed_form_gate;
  /// Before initialization: the newest frame's stamp at the last
  /// visual-inertial attempt that ran the SfM / alignment (-1: none since
  /// the window was cleared) and its refusal
  /// (InitializationOptions::vi_retry_interval_s).
  Timestamp vi_last_attempt = -1;
  std::string vi_last_refusal;
  std::int64_t next_frame_id = 0;
  double extrinsic[7];
  double td[1] = {0.0};  ///< camera-IMU time offset estimate, s
  /// Valid depth range of a landmark in every observing camera, m.
  double min_depth_m = 0.0;
  double max_depth_m = 0.0;

  /// estimate_anchor_bearing (SlidingWindowEstimatorOptions): the anchor's
  /// normalized point is part of each landmark's state.
  bool anchor_bearing = false;

  /// A stereo rig: features' cam1 observations are kept (Observation::m_cam1)
  /// with the rig's constant cam0-to-cam1 transform. Mono: false.
  bool stereo = false;
  Pose3 T_cam1_cam0;

  Window(double min_depth, double max_depth, bool estimate_anchor_bearing = false)
      : min_depth_m(min_depth), max_depth_m(max_depth), anchor_bearing(estimate_anchor_bearing) {
    poseToArray(Pose3(), extrinsic);
  }

  /// Size of a landmark's parameter block: 3 with the anchor bearing, else 1.
  int landmarkBlockSize() const { return anchor_bearing ? 3 : 1; }

  /// Sets l's state to the point `p_anchor_cam` in its anchor camera:
  /// inverse depth 1/z and, with the anchor bearing, the offset of its
  /// normalized point from the observation (else the point stays on the
  /// observation's ray). Marks l as having depth.
  void setAnchorPoint(Landmark& l, const Eigen::Vector3d& p_anchor_cam) const;

  /// Empties frames and landmarks (frame ids keep counting).
  void clear() {
    frames.clear();
    landmarks.clear();
    vi_needs_span = false;
    vi_span_full = false;
    closed_form_gate.reset();
    vi_last_attempt = -1;
    vi_last_refusal.clear();
  }

  /// A new frame with the next id at `stamp` (td_capture: the current td)
  /// holding `state`; not yet in the window.
  std::unique_ptr<Frame> makeFrame(Timestamp stamp, const NavState& state);

  /// An observation moved to its frame's state instant with the current td
  /// (reprojection_factor.hpp); the raw point unless td moved since capture.
  Eigen::Vector2d point(const Observation& o) const { return o.m - (td[0] - o.td_capture) * o.velocity; }

  /// Index of frame `frame_id` in `frames`, -1 when absent.
  int indexOf(std::int64_t frame_id) const;
  /// The frame `frame_id` (must be in the window).
  Frame& frameOf(std::int64_t frame_id) { return *frames[static_cast<std::size_t>(indexOf(frame_id))]; }
  const Frame& frameOf(std::int64_t frame_id) const {
    return *frames[static_cast<std::size_t>(indexOf(frame_id))];
  }

  Pose3 worldTCam(const Frame& f) const { return poseFromArray(f.pose) * poseFromArray(extrinsic); }

  /// Adds frame f's observations of `features` (non-finite points and
  /// duplicate ids skipped); returns how many continue a landmark.
  int addObservations(const Frame& f, const Features& features);

  /// Depth of `p_anchor_cam` is valid in every observing camera.
  bool depthValid(const Landmark& l, const Eigen::Vector3d& p_anchor_cam) const;

  /// A landmark the solve uses: with depth, and seen twice (two frames, or
  /// both cameras of its anchor frame).
  bool usable(const Landmark& l) const { return l.has_depth && (l.obs.size() >= 2 || l.obs[0].has_cam1); }
  /// Has the views a triangulation needs (usable() but for the depth).
  static bool triangulable(const Landmark& l) { return l.obs.size() >= 2 || (!l.obs.empty() && l.obs[0].has_cam1); }

  /// (m, 1) of the anchor observation, td-compensated, plus the estimated
  /// anchor offset (zero without the anchor bearing).
  Eigen::Vector3d anchorRay(const Landmark& l) const {
    const Eigen::Vector2d m = point(l.obs[0]) + l.anchorOffset();
    return Eigen::Vector3d(m.x(), m.y(), 1.0);
  }

  /// World point of a landmark with depth.
  Eigen::Vector3d worldPoint(const Landmark& l) const;

  /// Removes frame `frame_id`'s observations; features anchored there move
  /// to their next observation (depth carried over), features left without
  /// observation are erased.
  void removeObservationsOf(std::int64_t frame_id);
};

}  // namespace stagvio::estimation::sw
