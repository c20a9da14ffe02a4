#pragma once
/// \file sim/scene.hpp
/// The simulated world: a ground plane, static boxes (buildings, poles,
/// parked cars) and moving objects (cars, trucks, buses, pedestrians) laid
/// out along the camera's road loop. A pure function of (SceneOptions, seed).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "stagvio/export.hpp"
#include "stagvio/sim/trajectory.hpp"
#include "stagvio/core/status.hpp"

namespace stagvio::sim {

enum class Environment { kDay, kNight, kParking };
enum class DynamicLevel { kNone, kLow, kMid, kHigh };

/// A dynamic-scene mechanism placed on top of the level's traffic, alone or
/// with others (docs/simulator.md, "Scenarios"). Each one is timed at the
/// trajectory's *event times*: the local minima of camera height + 0.5 s x
/// speed below 4.5 m, at least 10 s apart and 4 s from either end of the
/// sequence, so that the camera is low and slow when it happens.
enum class Scenario {
  /// A bus, then a truck, cross the camera's path on a side street close
  /// ahead (max(4.5 m, 2.2 s x speed)) at 7 m/s: moving pixels are the
  /// majority of the view for 1-2 s.
  kClosePass,
  /// A queue of three vehicles stands in the lane beside the camera's from
  /// the start, 14-30 m ahead of the camera at t_e, so their features become
  /// long-lived landmarks, and drives off from its head (2.5 m/s^2 to 9 m/s)
  /// over [t_e, t_e + 2 s], turning off the road 60 m later.
  kDeparture,
  /// A truck 7.5 m ahead in the camera's lane and a bus beside it keep the
  /// camera's pace for 8 and 5 s (the followers of level `high`, alone; an
  /// error on level `high`, which has them).
  kFollow,
  /// Cross traffic at an intersection max(6 m, 2.5 s x speed) ahead (beyond
  /// close_pass's street when both are asked for): eight cars from both
  /// sides at 6-9 m/s over [t_e - 1.5 s, t_e + 1 s].
  kCrossTraffic,
};

STAGVIO_EXPORT const char* toString(Environment e);
STAGVIO_EXPORT const char* toString(DynamicLevel l);
/// "day" | "night" | "parking"; false for anything else.
STAGVIO_EXPORT bool parseEnvironment(const std::string& s, Environment* e);
/// "none" | "low" | "mid" | "high"; false for anything else.
STAGVIO_EXPORT bool parseDynamicLevel(const std::string& s, DynamicLevel* l);
STAGVIO_EXPORT const char* toString(Scenario s);
/// "close_pass" | "departure" | "follow" | "cross_traffic"; false for anything else.
STAGVIO_EXPORT bool parseScenario(const std::string& s, Scenario* out);

/// Surface materials; each has a procedural texture in the renderer.
enum class Material : int { kAsphalt = 0, kBrick, kWindows, kConcrete, kCarPaint, kPerson, kPole, kCount };

/// An upright box: centre, heading about world z, half extents (along its
/// own x = length, y = width, z = height), m.
struct SceneBox {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double yaw = 0.0;
  Eigen::Vector3d half_extents = Eigen::Vector3d::Constant(0.5);
  Material material = Material::kConcrete;
  Eigen::Vector2d uv_offset = Eigen::Vector2d::Zero();  ///< texture offset, m, so copies differ
  float albedo = 1.0f;                                  ///< brightness multiplier
};

/// COCO class ids used for the moving objects.
enum CocoClass : int { kCocoPerson = 0, kCocoCar = 2, kCocoBus = 5, kCocoTruck = 7 };

/// A moving object. Its box at time t follows one of three motions along
/// the road loop (path parameter theta, lateral offset from the camera's
/// lane, positive outward):
/// - kLane: theta(t) = theta0 + rate t at a fixed offset (cars, walkers);
/// - kFollow: theta(t) = camera theta(t) + gap(t): holds `follow_gap_rad`
///   during [follow_start_s, follow_end_s] and drifts away quadratically
///   outside it, so the object moves *with* the camera for that window;
/// - kCrossing: stands at theta0 and walks across the road, back and forth
///   between offsets +-cross_half_width_m at cross_speed_mps;
/// - kStraight: drives a straight line on the ground (a side street),
///   centre = line_origin + line_direction * speed_mps * (t - pass_time_s);
/// - kStopGo: stands at theta0 (lane_offset_m) until go_s, then accelerates
///   at accel_mps2 to speed_mps along the road (the direction of increasing
///   theta; both measured along its lane).
struct DynamicObject {
  enum class Motion { kLane, kFollow, kCrossing, kStraight, kStopGo };
  int id = 0;  ///< instance id in the rendered id image, >= 1
  int class_id = kCocoCar;
  Motion motion = Motion::kLane;
  Eigen::Vector3d half_extents = Eigen::Vector3d(2.2, 0.9, 0.75);
  Material material = Material::kCarPaint;
  Eigen::Vector2d uv_offset = Eigen::Vector2d::Zero();
  float albedo = 1.0f;
  double lane_offset_m = 0.0;
  double theta0 = 0.0;       ///< rad
  double theta_rate = 0.0;   ///< rad/s (kLane)
  bool reverse = false;      ///< faces against the direction of increasing theta
  double follow_gap_rad = 0.2;
  double follow_start_s = 0.0, follow_end_s = 0.0;
  double follow_drift = 0.02;  ///< rad/s^2 of gap change outside the window
  double cross_half_width_m = 7.0, cross_speed_mps = 1.4, cross_time_offset_s = 0.0;
  Eigen::Vector2d line_origin = Eigen::Vector2d::Zero();     ///< kStraight, world m
  Eigen::Vector2d line_direction = Eigen::Vector2d::UnitX(); ///< kStraight, unit
  double pass_time_s = 0.0;                                   ///< kStraight
  double speed_mps = 0.0;                                     ///< kStraight, kStopGo
  double go_s = 0.0, accel_mps2 = 2.5;                        ///< kStopGo, accel_mps2 > 0
  /// kStraight: the side street's half length, m (the object exists while
  /// within it); kStopGo: the distance after which it turns off the road, m.
  double extent_m = 30.0;

  /// The object's box at time t.
  STAGVIO_EXPORT SceneBox boxAt(double t, const Trajectory& trajectory) const;
  /// False while a kStraight object is off its side street or after a
  /// kStopGo object has turned off the road (extent_m); the renderer skips it.
  STAGVIO_EXPORT bool presentAt(double t) const;
};

struct STAGVIO_EXPORT SceneOptions {
  Environment environment = Environment::kDay;
  DynamicLevel level = DynamicLevel::kMid;
  double duration_s = 60.0;  ///< events (following objects, crossings) are placed inside it, s, > 0
  std::uint64_t seed = 1;
  /// Mechanisms added on top of the level (any level, `none` included),
  /// each at most once; empty: the level's traffic only. A timed scenario
  /// (all but kFollow) on a trajectory without event times is an error.
  std::vector<Scenario> scenarios;
  Status validate() const;
};

/// The times the scenarios happen at (see Scenario), s, in increasing order.
STAGVIO_EXPORT std::vector<double> scenarioEventTimes(const Trajectory& trajectory, double duration_s);

struct Scene {
  Environment environment = Environment::kDay;
  std::vector<SceneBox> static_boxes;
  std::vector<DynamicObject> objects;
};

/// Lays out the world for `options` along `trajectory`.
STAGVIO_EXPORT Scene buildScene(const SceneOptions& options, const Trajectory& trajectory);

}  // namespace stagvio::sim
