#include "stagvio/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "internal/validation.hpp"
#include "stagvio/sim/rng.hpp"

namespace stagvio::sim {

const char* toString(Environment e) {
  switch (e) {
    case Environment::kDay: return "day";
    case Environment::kNight: return "night";
    case Environment::kParking: return "parking";
  }
  return "unknown";
}

const char* toString(DynamicLevel l) {
  switch (l) {
    case DynamicLevel::kNone: return "none";
    case DynamicLevel::kLow: return "low";
    case DynamicLevel::kMid: return "mid";
    case DynamicLevel::kHigh: return "high";
  }
  return "unknown";
}

bool parseEnvironment(const std::string& s, Environment* e) {
  for (Environment c : {Environment::kDay, Environment::kNight, Environment::kParking}) {
    if (s == toString(c)) {
      *e = c;
      return true;
    }
  }
  return false;
}

bool parseDynamicLevel(const std::string& s, DynamicLevel* l) {
  for (DynamicLevel c : {DynamicLevel::kNone, DynamicLevel::kLow, DynamicLevel::kMid, DynamicLevel::kHigh}) {
    if (s == toString(c)) {
      *l = c;
      return true;
    }
  }
  return false;
}

const char* toString(Scenario s) {
  switch (s) {
    case Scenario::kClosePass: return "close_pass";
    case Scenario::kDeparture: return "departure";
    case Scenario::kFollow: return "follow";
    case Scenario::kCrossTraffic: return "cross_traffic";
  }
  return "unknown";
}

bool parseScenario(const std::string& s, Scenario* out) {
  for (Scenario c : {Scenario::kClosePass, Scenario::kDeparture, Scenario::kFollow, Scenario::kCrossTraffic}) {
    if (s == toString(c)) {
      *out = c;
      return true;
    }
  }
  return false;
}

std::vector<double> scenarioEventTimes(const Trajectory& traj, double duration_s) {
  constexpr double kStep = 0.05, kMargin = 4.0, kSpacing = 10.0, kMaxScore = 4.5;
  const auto score = [&](double t) {
    const KinematicState k = traj.at(t);
    return k.p_world.z() + 0.5 * k.v_world.norm();
  };
  // Local minima of the score, best first, then greedily spaced.
  std::vector<std::pair<double, double>> minima;
  for (double t = kMargin; t <= duration_s - kMargin + 1e-9; t += kStep) {
    const double f = score(t);
    if (f < kMaxScore && f <= score(t - kStep) && f < score(t + kStep)) minima.emplace_back(f, t);
  }
  std::sort(minima.begin(), minima.end());
  std::vector<double> times;
  for (const auto& m : minima) {
    bool far = true;
    for (double t : times) far = far && std::abs(t - m.second) >= kSpacing;
    if (far) times.push_back(m.second);
  }
  std::sort(times.begin(), times.end());
  return times;
}

Status SceneOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(duration_s), "SceneOptions", "duration_s", "> 0 s", duration_s);
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (scenarios[i] == scenarios[j]) {
        return Status::InvalidArgument(std::string("SceneOptions.scenarios: ") + toString(scenarios[i]) +
                                       " is given twice");
      }
    }
    if (scenarios[i] == Scenario::kFollow && level == DynamicLevel::kHigh) {
      return Status::InvalidArgument("SceneOptions.scenarios: follow is already part of level high");
    }
  }
  return Status::Ok();
}

namespace {

// Lane layout, lateral offsets from the camera's lane (positive = outward).
constexpr double kOuterLane = 3.4;     // same direction as the camera
constexpr double kOncomingLane = -3.5;
constexpr double kParkingLane = 5.8;
constexpr double kOuterSidewalk = 7.6;
constexpr double kInnerSidewalk = -6.6;

SceneBox placeAlong(const Trajectory& traj, double theta, double offset, const Eigen::Vector3d& half,
                    Material m, double yaw_extra = 0.0) {
  Eigen::Vector2d p, n, tan;
  traj.frameAtPhase(theta, &p, &n, &tan);
  SceneBox b;
  const Eigen::Vector2d c = p + offset * n;
  b.center = Eigen::Vector3d(c.x(), c.y(), half.z());
  b.yaw = std::atan2(tan.y(), tan.x()) + yaw_extra;
  b.half_extents = half;
  b.material = m;
  return b;
}

double localRadius(const Trajectory& traj, double theta) {
  const double a = traj.options().semi_axis_x_m, b = traj.options().semi_axis_y_m;
  return std::hypot(a * std::sin(theta), b * std::cos(theta));
}

// |d/dtheta| of the lane `offset` m outside the road's centre line.
double laneRadius(const Trajectory& traj, double theta, double offset) {
  constexpr double kEps = 1e-4;
  Eigen::Vector2d p0, n0, t0, p1, n1, t1;
  traj.frameAtPhase(theta - kEps, &p0, &n0, &t0);
  traj.frameAtPhase(theta + kEps, &p1, &n1, &t1);
  return ((p1 + offset * n1) - (p0 + offset * n0)).norm() / (2.0 * kEps);
}

// The phase `s` metres along the lane from theta0 (midpoint steps of at most 0.5 m).
double advanceAlongLane(const Trajectory& traj, double theta0, double offset, double s) {
  const int steps = static_cast<int>(std::ceil(s / 0.5));
  const double ds = steps > 0 ? s / steps : 0.0;
  double theta = theta0;
  for (int i = 0; i < steps; ++i) {
    const double mid = theta + 0.5 * ds / laneRadius(traj, theta, offset);
    theta += ds / laneRadius(traj, mid, offset);
  }
  return theta;
}

struct Builder {
  const SceneOptions& opt;
  const Trajectory& traj;
  Rng rng;
  Scene scene;
  int next_id = 1;

  Builder(const SceneOptions& o, const Trajectory& t) : opt(o), traj(t), rng(o.seed, Rng::kScene) {
    scene.environment = o.environment;
  }

  double meanRadius() const { return 0.5 * (traj.options().semi_axis_x_m + traj.options().semi_axis_y_m); }

  void addStatic(SceneBox b) {
    b.uv_offset = {rng.uniform(0.0, 50.0), rng.uniform(0.0, 50.0)};
    if (b.albedo == 1.0f) b.albedo = static_cast<float>(rng.uniform(0.7, 1.1));
    scene.static_boxes.push_back(b);
  }

  void buildingsAlong(double offset_near, double min_h, double max_h, double min_depth, double max_depth,
                      double sign) {
    double theta = rng.uniform(0.0, 0.1);
    while (theta < 2.0 * M_PI) {
      const double r = localRadius(traj, theta);
      const double width = rng.uniform(8.0, 18.0);
      const double depth = rng.uniform(min_depth, max_depth);
      const double height = rng.uniform(min_h, max_h);
      const double mid = theta + 0.5 * width / r;
      SceneBox b = placeAlong(traj, mid, sign * (offset_near + 0.5 * depth),
                              {0.5 * width, 0.5 * depth, 0.5 * height},
                              rng.bernoulli(0.55) ? Material::kWindows : Material::kBrick);
      addStatic(b);
      theta += (width + rng.uniform(1.0, 4.0)) / r;
    }
  }

  void polesAlong(double offset, double spacing_m) {
    double theta = rng.uniform(0.0, 0.2);
    while (theta < 2.0 * M_PI) {
      addStatic(placeAlong(traj, theta, offset, {0.12, 0.12, 2.6}, Material::kPole));
      theta += rng.uniform(0.7, 1.3) * spacing_m / localRadius(traj, theta);
    }
  }

  void parkedCarsAlong(double offset, double probability, double spacing_m) {
    double theta = rng.uniform(0.0, 0.2);
    while (theta < 2.0 * M_PI) {
      if (rng.bernoulli(probability)) {
        SceneBox b = placeAlong(traj, theta, offset, {2.2, 0.9, 0.75}, Material::kCarPaint,
                                rng.bernoulli(0.5) ? 0.0 : M_PI);
        addStatic(b);
      }
      theta += spacing_m / localRadius(traj, theta);
    }
  }

  DynamicObject vehicle(int class_id) {
    DynamicObject o;
    o.id = next_id++;
    o.class_id = class_id;
    o.material = Material::kCarPaint;
    if (class_id == kCocoBus) {
      o.half_extents = {6.0, 1.25, 1.6};
    } else if (class_id == kCocoTruck) {
      o.half_extents = {3.5, 1.25, 1.6};
    } else {
      o.half_extents = {rng.uniform(2.0, 2.4), rng.uniform(0.85, 0.95), rng.uniform(0.7, 0.8)};
    }
    o.uv_offset = {rng.uniform(0.0, 50.0), 0.0};  // textures of objects are laid out by height: no v offset
    o.albedo = static_cast<float>(rng.uniform(0.6, 1.2));
    return o;
  }

  DynamicObject pedestrian() {
    DynamicObject o;
    o.id = next_id++;
    o.class_id = kCocoPerson;
    o.material = Material::kPerson;
    o.half_extents = {0.15, 0.25, rng.uniform(0.8, 0.92)};
    o.uv_offset = {rng.uniform(0.0, 50.0), 0.0};
    o.albedo = static_cast<float>(rng.uniform(0.5, 1.2));
    return o;
  }

  // Cars driving in a lane at speed_mps (negative = oncoming).
  void laneTraffic(int count, int class_id, double offset, double speed_mps) {
    for (int i = 0; i < count; ++i) {
      DynamicObject o = vehicle(class_id);
      o.motion = DynamicObject::Motion::kLane;
      o.lane_offset_m = offset;
      // Spread evenly with jitter; same-lane gaps stay large (see below).
      o.theta0 = 2.0 * M_PI * (i + rng.uniform(0.0, 0.6)) / count;
      o.theta_rate = speed_mps / meanRadius();
      o.reverse = speed_mps < 0.0;
      scene.objects.push_back(o);
    }
  }

  void walkers(int count, double offset) {
    for (int i = 0; i < count; ++i) {
      DynamicObject o = pedestrian();
      o.motion = DynamicObject::Motion::kLane;
      o.lane_offset_m = offset + rng.uniform(-0.6, 0.6);
      o.theta0 = rng.uniform(0.0, 2.0 * M_PI);
      const double speed = rng.uniform(1.0, 1.6) * (rng.bernoulli(0.5) ? 1.0 : -1.0);
      o.theta_rate = speed / meanRadius();
      o.reverse = speed < 0.0;
      scene.objects.push_back(o);
    }
  }

  // Pedestrians crossing the road in front of the camera around t_pass.
  void crossing(int count, double t_pass, double spread_m) {
    const double theta_pass = traj.phase(t_pass);
    for (int i = 0; i < count; ++i) {
      DynamicObject o = pedestrian();
      o.motion = DynamicObject::Motion::kCrossing;
      o.theta0 = theta_pass + rng.uniform(0.0, spread_m) / localRadius(traj, theta_pass);
      o.cross_half_width_m = kOuterSidewalk;
      o.cross_speed_mps = rng.uniform(1.2, 1.6);
      // Reach the outer sidewalk exactly when the camera passes: never in its lane then.
      o.cross_time_offset_s = 2.0 * o.cross_half_width_m / o.cross_speed_mps - t_pass + rng.uniform(-0.4, 0.4);
      scene.objects.push_back(o);
    }
  }

  // An object that drives ahead of the camera, in its lane or beside it,
  // holding `gap_m` during [t0, t1].
  void follower(int class_id, double offset, double gap_m, double t0, double t1) {
    DynamicObject o = vehicle(class_id);
    o.motion = DynamicObject::Motion::kFollow;
    o.lane_offset_m = offset;
    const double r = localRadius(traj, traj.phase(0.5 * (t0 + t1)));
    o.follow_gap_rad = gap_m / r;
    o.follow_start_s = t0;
    o.follow_end_s = t1;
    o.follow_drift = 0.6 / r;  // 0.6 m/s^2 of relative acceleration away from the window
    scene.objects.push_back(o);
  }

  // --- Scenarios (scene.hpp): placed relative to the camera at event time t_e.

  // The camera's ground position and horizontal viewing direction (body x)
  // and speed at t.
  void cameraOnGround(double t, Eigen::Vector2d* pos, Eigen::Vector2d* ahead, double* speed) const {
    const KinematicState k = traj.at(t);
    *pos = k.p_world.head<2>();
    const Eigen::Vector3d fwd = k.q_world_body * Eigen::Vector3d::UnitX();
    *ahead = fwd.head<2>().normalized();
    *speed = k.v_world.head<2>().norm();
  }

  // Opens a side street: drops the static boxes whose footprint reaches
  // into the band of half-width `half_width_m` around the segment of
  // half length `half_length_m` through `origin` along `direction`.
  void carveStreet(const Eigen::Vector2d& origin, const Eigen::Vector2d& direction, double half_width_m,
                   double half_length_m) {
    const Eigen::Vector2d across(-direction.y(), direction.x());
    std::vector<SceneBox> kept;
    for (const SceneBox& b : scene.static_boxes) {
      const Eigen::Vector2d axis(std::cos(b.yaw), std::sin(b.yaw)), side(-axis.y(), axis.x());
      // The footprint's half extent projected on a unit direction d.
      const auto reach = [&](const Eigen::Vector2d& d) {
        return b.half_extents.x() * std::abs(axis.dot(d)) + b.half_extents.y() * std::abs(side.dot(d));
      };
      const Eigen::Vector2d rel = b.center.head<2>() - origin;
      const bool inside = std::abs(rel.dot(across)) < half_width_m + reach(across) &&
                          std::abs(rel.dot(direction)) < half_length_m + reach(direction);
      if (!inside) kept.push_back(b);
    }
    scene.static_boxes.swap(kept);
  }

  DynamicObject straight(int class_id, const Eigen::Vector2d& origin, const Eigen::Vector2d& dir, double speed,
                         double pass_time) {
    DynamicObject o = vehicle(class_id);
    o.motion = DynamicObject::Motion::kStraight;
    o.extent_m = kStreetHalfLength;
    o.line_origin = origin;
    o.line_direction = dir;
    o.speed_mps = speed;
    o.pass_time_s = pass_time;
    return o;
  }

  // A two-lane side street crossing the camera's path `near_m` ahead of it
  // at t_e: the near lane's traffic moves along +side, the far lane's (3.5 m
  // further) along -side.
  struct SideStreet {
    Eigen::Vector2d near_origin, far_origin, side;
  };
  static constexpr double kStreetHalfLength = 30.0;  // m each side of the camera's path
  std::map<double, double> street_end_;               // event time -> far edge of its last street, m ahead
  SideStreet sideStreet(double t_e, double min_near_m, double time_to_line_s) {
    Eigen::Vector2d c, ahead;
    double speed;
    cameraOnGround(t_e, &c, &ahead, &speed);
    double near = std::max(min_near_m, time_to_line_s * speed);
    // A second street at the same event goes beyond the first (lanes 3.5 m, 1.75 m kerb, 4 m block).
    const auto it = street_end_.find(t_e);
    if (it != street_end_.end()) near = std::max(near, it->second + 6.0);
    street_end_[t_e] = near + 3.5 + 1.75;
    SideStreet st;
    st.side = Eigen::Vector2d(-ahead.y(), ahead.x()) * (rng.bernoulli(0.5) ? 1.0 : -1.0);
    st.near_origin = c + near * ahead;
    st.far_origin = c + (near + 3.5) * ahead;
    carveStreet(c + (near + 1.75) * ahead, st.side, 6.0, kStreetHalfLength);
    return st;
  }

  void closePass(double t_e) {
    const SideStreet st = sideStreet(t_e, 4.5, 2.2);
    scene.objects.push_back(straight(kCocoBus, st.near_origin, st.side, 7.0, t_e));
    scene.objects.push_back(straight(kCocoTruck, st.far_origin, -st.side, 7.0, t_e + 0.3));
  }

  void crossTraffic(double t_e) {
    const SideStreet st = sideStreet(t_e, 6.0, 2.5);
    for (int i = 0; i < 8; ++i) {
      const bool near = i % 2 == 0;
      const double pass = t_e - 1.5 + 2.5 * (i + rng.uniform(0.0, 0.8)) / 8.0;
      scene.objects.push_back(straight(kCocoCar, near ? st.near_origin : st.far_origin, near ? st.side : -st.side,
                                       rng.uniform(6.0, 9.0), pass));
    }
  }

  void departure(double t_e) {
    const double theta_cam = traj.phase(t_e);
    const int classes[3] = {kCocoCar, kCocoTruck, kCocoCar};
    const double ahead_m[3] = {14.0, 22.0, 30.0};
    for (int i = 0; i < 3; ++i) {
      DynamicObject o = vehicle(classes[i]);
      o.motion = DynamicObject::Motion::kStopGo;
      o.lane_offset_m = kOuterLane;
      o.theta0 = advanceAlongLane(traj, theta_cam, 0.0, ahead_m[i]);
      o.speed_mps = 9.0;
      o.accel_mps2 = 2.5;
      o.go_s = t_e + (2 - i) * 1.0;  // the queue discharges from its head
      o.extent_m = 60.0;              // then turns off the road, before the next event's queue
      scene.objects.push_back(o);
    }
  }
};

}  // namespace

namespace {
// Distance a kStopGo object has travelled at t.
double stopGoDistance(const DynamicObject& o, double t) {
  const double u = std::max(0.0, t - o.go_s);
  if (!(o.accel_mps2 > 0.0)) return o.speed_mps * u;  // no ramp given: at speed at once
  const double T = o.speed_mps / o.accel_mps2;
  return u < T ? 0.5 * o.accel_mps2 * u * u : 0.5 * o.accel_mps2 * T * T + o.speed_mps * (u - T);
}
}  // namespace

bool DynamicObject::presentAt(double t) const {
  switch (motion) {
    case Motion::kStraight: return std::abs(speed_mps * (t - pass_time_s)) <= extent_m;
    case Motion::kStopGo: return stopGoDistance(*this, t) <= extent_m;
    default: return true;
  }
}

SceneBox DynamicObject::boxAt(double t, const Trajectory& traj) const {
  double theta = theta0, offset = lane_offset_m, yaw_extra = reverse ? M_PI : 0.0;
  switch (motion) {
    case Motion::kLane:
      theta = theta0 + theta_rate * t;
      break;
    case Motion::kFollow: {
      const double before = std::max(0.0, follow_start_s - t), after = std::max(0.0, t - follow_end_s);
      // Capped at the far side of the loop so it never laps round into the camera.
      theta = traj.phase(t) + follow_gap_rad + std::min(2.5, follow_drift * (before * before + after * after));
      break;
    }
    case Motion::kCrossing: {
      const double w = cross_half_width_m;
      double u = std::fmod(cross_speed_mps * (t + cross_time_offset_s), 4.0 * w);
      if (u < 0.0) u += 4.0 * w;
      offset = u < 2.0 * w ? -w + u : 3.0 * w - u;
      yaw_extra = u < 2.0 * w ? -M_PI / 2.0 : M_PI / 2.0;  // facing the way it walks
      break;
    }
    case Motion::kStraight: {
      SceneBox b;
      const Eigen::Vector2d c = line_origin + line_direction * speed_mps * (t - pass_time_s);
      b.center = Eigen::Vector3d(c.x(), c.y(), half_extents.z());
      b.yaw = std::atan2(line_direction.y(), line_direction.x());
      b.half_extents = half_extents;
      b.material = material;
      b.uv_offset = uv_offset;
      b.albedo = albedo;
      return b;
    }
    case Motion::kStopGo:
      // Gone after extent_m (presentAt), so the walk along the lane stays short.
      theta = advanceAlongLane(traj, theta0, offset, std::min(stopGoDistance(*this, t), extent_m));
      break;
  }
  SceneBox b = placeAlong(traj, theta, offset, half_extents, material, yaw_extra);
  b.uv_offset = uv_offset;
  b.albedo = albedo;
  return b;
}

Scene buildScene(const SceneOptions& options, const Trajectory& traj) {
  throwIfError(options.validate());
  Builder b(options, traj);
  const double D = options.duration_s;

  // Static world.
  if (options.environment == Environment::kParking) {
    b.buildingsAlong(18.0, 4.0, 9.0, 8.0, 14.0, +1.0);
    b.parkedCarsAlong(-6.5, 0.8, 5.2);
    b.parkedCarsAlong(-11.5, 0.75, 5.2);
    b.parkedCarsAlong(kParkingLane, 0.5, 6.0);
    b.polesAlong(kOuterSidewalk + 0.8, 14.0);
    b.polesAlong(-9.0, 20.0);
  } else {
    b.buildingsAlong(10.5, 6.0, 24.0, 8.0, 14.0, +1.0);
    b.buildingsAlong(9.5, 6.0, 18.0, 5.0, 8.0, -1.0);
    b.polesAlong(kOuterSidewalk + 0.8, 18.0);
    b.polesAlong(kInnerSidewalk - 0.8, 22.0);
    b.parkedCarsAlong(kParkingLane, 0.25, 6.0);
  }

  // Moving objects by level. Same-direction traffic uses the outer lane, so
  // nothing drives through the camera's lane except the followers, which
  // keep their gap.
  const bool parking = options.environment == Environment::kParking;
  switch (options.level) {
    case DynamicLevel::kNone:
      break;
    case DynamicLevel::kLow:
      b.laneTraffic(2, kCocoCar, kOncomingLane, -7.0);
      b.laneTraffic(1, kCocoCar, kOuterLane, 5.0);
      b.walkers(parking ? 3 : 4, kOuterSidewalk);
      break;
    case DynamicLevel::kMid:
      b.laneTraffic(5, kCocoCar, kOncomingLane, -7.5);
      b.laneTraffic(3, kCocoCar, kOuterLane, 5.5);
      b.walkers(6, kOuterSidewalk);
      b.walkers(4, kInnerSidewalk);
      b.follower(kCocoCar, 0.0, 8.0, 0.3 * D, 0.3 * D + std::min(5.0, 0.3 * D));
      b.crossing(3, 0.7 * D, 4.0);
      break;
    case DynamicLevel::kHigh:
      b.laneTraffic(8, kCocoCar, kOncomingLane, -8.0);
      b.laneTraffic(2, kCocoTruck, kOncomingLane, -7.0);
      b.laneTraffic(4, kCocoCar, kOuterLane, 6.0);
      b.walkers(10, kOuterSidewalk);
      b.walkers(8, kInnerSidewalk);
      // A truck that moves with the camera, close ahead, for several seconds...
      b.follower(kCocoTruck, 0.0, 7.5, 0.15 * D, 0.15 * D + std::min(8.0, 0.4 * D));
      // ...while a bus keeps pace right beside it for part of that time.
      b.follower(kCocoBus, kOuterLane, 2.0, 0.25 * D, 0.25 * D + std::min(5.0, 0.25 * D));
      b.follower(kCocoCar, 0.0, 6.5, 0.7 * D, 0.7 * D + std::min(5.0, 0.2 * D));
      b.crossing(6, 0.55 * D, 6.0);
      b.crossing(4, 0.9 * D, 3.0);
      break;
  }

  const std::vector<double> events =
      options.scenarios.empty() ? std::vector<double>() : scenarioEventTimes(traj, D);
  for (Scenario sc : options.scenarios) {
    if (sc != Scenario::kFollow && events.empty()) {
      throw InvalidArgumentError(std::string("scenario ") + toString(sc) +
                                 ": the trajectory has no event time (the camera never comes below 4.5 m of "
                                 "height + 0.5 s x speed between 4 s after the start and 4 s before the end)");
    }
    switch (sc) {
      case Scenario::kClosePass:
        for (double t : events) b.closePass(t);
        break;
      case Scenario::kCrossTraffic:
        for (double t : events) b.crossTraffic(t);
        break;
      case Scenario::kDeparture:
        for (double t : events) b.departure(t);
        break;
      case Scenario::kFollow:
        b.follower(kCocoTruck, 0.0, 7.5, 0.15 * D, 0.15 * D + std::min(8.0, 0.4 * D));
        b.follower(kCocoBus, kOuterLane, 2.0, 0.25 * D, 0.25 * D + std::min(5.0, 0.25 * D));
        break;
    }
  }
  return b.scene;
}

}  // namespace stagvio::sim
