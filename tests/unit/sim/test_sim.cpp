#include <gtest/gtest.h>

#include "support/test_util.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stagvio/pipeline/config.hpp"
#include "stagvio/sim/detector_model.hpp"
#include "stagvio/sim/imu_simulator.hpp"
#include "stagvio/sim/renderer.hpp"
#include "stagvio/sim/rng.hpp"
#include "stagvio/sim/simulation.hpp"

namespace stagvio::sim {
namespace {

namespace fs = std::filesystem;

fs::path tempDir(const std::string& name) { return test::freshTempDir("sim_" + name, false); }

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream os;
  os << f.rdbuf();
  return os.str();
}

TEST(Rng, DeterministicPerStreamAndRoughlyNormal) {
  Rng a(42, Rng::kImu), b(42, Rng::kImu), c(42, Rng::kImage), d(43, Rng::kImu);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.next(), b.next());
  EXPECT_NE(Rng(42, Rng::kImu).next(), c.next());
  EXPECT_NE(Rng(42, Rng::kImu).next(), d.next());
  double sum = 0, sum2 = 0;
  const int n = 200000;
  Rng r(7);
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sum += x;
    sum2 += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.01);
  double lam = 0;
  for (int i = 0; i < 20000; ++i) lam += r.poisson(0.5);
  EXPECT_NEAR(lam / 20000, 0.5, 0.02);
}

TEST(Trajectory, DerivativesAreConsistent) {
  const Trajectory traj;
  const double h = 1e-5;
  for (double t : {0.0, 3.3, 17.0, 41.5}) {
    const KinematicState k = traj.at(t), kp = traj.at(t + h), km = traj.at(t - h);
    EXPECT_LT(((kp.p_world - km.p_world) / (2 * h) - k.v_world).norm(), 1e-6) << t;
    EXPECT_LT(((kp.v_world - km.v_world) / (2 * h) - k.a_world).norm(), 1e-5) << t;
    // q(t+h) = q(t) Exp(omega h) to first order.
    const Eigen::Vector3d w = so3::log(km.q_world_body.conjugate() * kp.q_world_body) / (2 * h);
    EXPECT_LT((w - k.omega_body).norm(), 1e-6) << t;
  }
  // A lap is about 240 m at the defaults and speed stays positive.
  double length = 0;
  for (double t = 0; t < 60.0; t += 0.01) length += (traj.at(t + 0.01).p_world - traj.at(t).p_world).norm();
  EXPECT_GT(length, 200.0);
  TrajectoryOptions bad;
  bad.speed_modulation = 0.6;
  EXPECT_NE(bad.validate().message().find("TrajectoryOptions.speed_modulation"), std::string::npos);
}

// Integrates the noise-free IMU of `traj` from t = 0 for `steps` samples at
// 200 Hz. RK4 over the IMU, with IMU values at the half step interpolated
// linearly (exactly what an estimator has): tests the IMU, not the integrator.
KinematicState integrateIdealImu(const Trajectory& traj, int steps) {
  const double rate = 200.0, dt = 1.0 / rate, g = 9.81;
  const auto imuAt = [&](double t) { return ImuSimulator::ideal(traj.at(t), 0, g); };
  KinematicState s0 = traj.at(0.0);
  Eigen::Quaterniond q = s0.q_world_body;
  Eigen::Vector3d p = s0.p_world, v = s0.v_world;
  const Eigen::Vector3d gw(0, 0, -g);
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const ImuSample m0 = imuAt(t), m1 = imuAt(t + dt);
    const ImuSample mh{0, 0.5 * (m0.accel + m1.accel), 0.5 * (m0.gyro + m1.gyro)};
    // Rotation: midpoint of the three gyro samples (Simpson-like).
    const Eigen::Vector3d w = (m0.gyro + 4.0 * mh.gyro + m1.gyro) / 6.0;
    const Eigen::Quaterniond qh = q * so3::exp(0.5 * dt * 0.5 * (m0.gyro + mh.gyro));
    const Eigen::Quaterniond q1 = q * so3::exp(w * dt);
    const Eigen::Vector3d a0 = q * m0.accel + gw, ah = qh * mh.accel + gw, a1 = q1 * m1.accel + gw;
    p += v * dt + dt * dt / 6.0 * (a0 + 2.0 * ah);
    v += dt / 6.0 * (a0 + 4.0 * ah + a1);
    q = q1;
  }
  KinematicState out;
  out.p_world = p;
  out.v_world = v;
  out.q_world_body = q;
  return out;
}

TEST(ImuSimulator, NoiseFreeImuIntegratesBackToTheTrajectory) {
  const Trajectory traj;
  const KinematicState e = integrateIdealImu(traj, 2000);
  const KinematicState s1 = traj.at(10.0);
  std::cout << "[ measured ] noise-free IMU integrated 10 s: position error " << (e.p_world - s1.p_world).norm() * 1000
            << " mm, velocity error " << (e.v_world - s1.v_world).norm() * 1000 << " mm/s\n";
  EXPECT_LT((e.p_world - s1.p_world).norm(), 0.005) << "position error after 10 s";
  EXPECT_LT((e.v_world - s1.v_world).norm(), 0.002);
  EXPECT_LT(so3::log(e.q_world_body.conjugate() * s1.q_world_body).norm(), 1e-4);
}

TrajectoryOptions stillStart(double still_s, double launch_s) {
  TrajectoryOptions o;
  o.still_s = still_s;
  o.launch_s = launch_s;
  return o;
}

TEST(Trajectory, StillStartRestsThenLaunchesSmoothlyIntoTheDrive) {
  const Trajectory plain, traj(stillStart(2.0, 3.0));
  const KinematicState start = plain.at(0.0);
  // At rest at the start pose: zero velocity, acceleration and rate; the
  // accelerometer reads gravity only.
  for (double t : {0.0, 1.0, 2.0}) {
    const KinematicState k = traj.at(t);
    EXPECT_LT((k.p_world - start.p_world).norm(), 1e-12) << t;
    EXPECT_LT(so3::log(k.q_world_body.conjugate() * start.q_world_body).norm(), 1e-12) << t;
    EXPECT_EQ(k.v_world.norm(), 0.0) << t;
    EXPECT_EQ(k.a_world.norm(), 0.0) << t;
    EXPECT_EQ(k.omega_body.norm(), 0.0) << t;
    EXPECT_NEAR(ImuSimulator::ideal(k, 0, 9.81).accel.norm(), 9.81, 1e-12);
  }
  // After the launch it is the plain drive lagging by still + launch / 2.
  for (double t : {5.0, 7.3, 20.0}) {
    const KinematicState k = traj.at(t), d = plain.at(t - 3.5);
    EXPECT_LT((k.p_world - d.p_world).norm(), 1e-9) << t;
    EXPECT_LT((k.v_world - d.v_world).norm(), 1e-9) << t;
    EXPECT_LT((k.a_world - d.a_world).norm(), 1e-9) << t;
    EXPECT_LT((k.omega_body - d.omega_body).norm(), 1e-9) << t;
  }
  // Exact derivatives through the warp, including both ends of the launch.
  const double h = 1e-5;
  for (double t : {2.0 + 2 * h, 2.4, 3.5, 4.6, 5.0 - 2 * h, 5.0 + 2 * h}) {
    const KinematicState k = traj.at(t), kp = traj.at(t + h), km = traj.at(t - h);
    EXPECT_LT(((kp.p_world - km.p_world) / (2 * h) - k.v_world).norm(), 1e-6) << t;
    EXPECT_LT(((kp.v_world - km.v_world) / (2 * h) - k.a_world).norm(), 1e-5) << t;
    const Eigen::Vector3d w = so3::log(km.q_world_body.conjugate() * kp.q_world_body) / (2 * h);
    EXPECT_LT((w - k.omega_body).norm(), 1e-6) << t;
    EXPECT_NEAR(traj.phaseRate(t), (traj.phase(t + h) - traj.phase(t - h)) / (2 * h), 1e-7) << t;
  }
  // Continuous acceleration (C2 position) across the launch ends, and a
  // launch that excites the accelerometer far more than the cruise does.
  for (double t : {2.0, 5.0}) EXPECT_LT((traj.at(t + 1e-6).a_world - traj.at(t - 1e-6).a_world).norm(), 1e-4) << t;
  double peak = 0.0;
  for (double t = 2.0; t <= 5.0; t += 0.01) peak = std::max(peak, traj.at(t).a_world.head<2>().norm());
  std::cout << "[ measured ] launch over 3 s: peak horizontal acceleration " << peak << " m/s^2\n";
  EXPECT_GT(peak, 1.0);
  // Validation.
  EXPECT_TRUE(stillStart(0.0, 2.0).validate().ok());
  EXPECT_NE(stillStart(1.0, 0.0).validate().message().find("TrajectoryOptions.launch_s"), std::string::npos);
  EXPECT_NE(stillStart(-1.0, 1.0).validate().message().find("TrajectoryOptions.still_s"), std::string::npos);
  EXPECT_NE(stillStart(1.0, std::nan("")).validate().message().find("TrajectoryOptions.launch_s"),
            std::string::npos);
  EXPECT_THROW((void)Trajectory(stillStart(1.0, 0.0)), InvalidArgumentError);
}

TEST(ImuSimulator, NoiseFreeImuIntegratesThroughAStillStart) {
  const Trajectory traj(stillStart(1.5, 3.0));
  const KinematicState e = integrateIdealImu(traj, 2000);
  const KinematicState s1 = traj.at(10.0);
  std::cout << "[ measured ] noise-free IMU through a still start, 10 s: position error "
            << (e.p_world - s1.p_world).norm() * 1000 << " mm, velocity error "
            << (e.v_world - s1.v_world).norm() * 1000 << " mm/s\n";
  EXPECT_GT((s1.p_world - traj.at(0.0).p_world).norm(), 10.0) << "it must actually have driven";
  EXPECT_LT((e.p_world - s1.p_world).norm(), 0.005) << "position error after 10 s";
  EXPECT_LT((e.v_world - s1.v_world).norm(), 0.002);
  EXPECT_LT(so3::log(e.q_world_body.conjugate() * s1.q_world_body).norm(), 1e-4);
}

TrajectoryOptions flight(double still_s = 1.0, double launch_s = 3.0) {
  TrajectoryOptions o = stillStart(still_s, launch_s);
  o.motion = Motion::kFlight;
  o.lap_time_s = 85.0;  // what `stagvio sim --motion flight` uses
  return o;
}

TEST(Trajectory, FlightTakesOffFromRestAndHasTheVIODELikeEnvelope) {
  const Trajectory traj(flight());
  const KinematicState start = traj.at(0.0);
  EXPECT_EQ(traj.at(0.5).v_world.norm(), 0.0);
  EXPECT_NEAR(start.p_world.z(), 2.0, 1e-9) << "hovers at 2 m before take-off";
  // Exact derivatives (so the IMU is exact), in the launch and in flight.
  const double h = 1e-5;
  for (double t : {2.0, 3.9, 9.3, 27.0, 61.2}) {
    const KinematicState k = traj.at(t), kp = traj.at(t + h), km = traj.at(t - h);
    EXPECT_LT(((kp.p_world - km.p_world) / (2 * h) - k.v_world).norm(), 1e-6) << t;
    EXPECT_LT(((kp.v_world - km.v_world) / (2 * h) - k.a_world).norm(), 1e-5) << t;
    const Eigen::Vector3d w = so3::log(km.q_world_body.conjugate() * kp.q_world_body) / (2 * h);
    EXPECT_LT((w - k.omega_body).norm(), 1e-6) << t;
  }
  // After the launch: speed 1..5 m/s, altitude 2..10 m, +-2 m/s^2 along the
  // path, yaw off the heading by up to ~0.5 rad.
  double vmin = 1e9, vmax = 0, zmin = 1e9, zmax = 0, along_max = 0, yaw_off_max = 0;
  for (double t = 4.0; t < 90.0; t += 0.02) {
    const KinematicState k = traj.at(t);
    const double v = k.v_world.head<2>().norm();
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
    zmin = std::min(zmin, k.p_world.z());
    zmax = std::max(zmax, k.p_world.z());
    along_max = std::max(along_max, std::abs(k.a_world.head<2>().dot(k.v_world.head<2>()) / v));
    const Eigen::Vector3d fwd = k.q_world_body * Eigen::Vector3d::UnitX();
    const double off = std::remainder(std::atan2(fwd.y(), fwd.x()) - std::atan2(k.v_world.y(), k.v_world.x()),
                                      2.0 * M_PI);
    yaw_off_max = std::max(yaw_off_max, std::abs(off));
  }
  std::cout << "[ measured ] flight: speed " << vmin << ".." << vmax << " m/s, altitude " << zmin << ".." << zmax
            << " m, peak along-track acceleration " << along_max << " m/s^2, yaw off heading " << yaw_off_max
            << " rad\n";
  EXPECT_GT(vmin, 0.8);
  EXPECT_LT(vmax, 5.6);
  EXPECT_LT(zmin, 2.2);
  EXPECT_GT(zmax, 9.8);
  EXPECT_GT(along_max, 1.5);
  EXPECT_LT(along_max, 3.0);
  EXPECT_GT(yaw_off_max, 0.4);
  // The IMU integrates back to the flight.
  const KinematicState e = integrateIdealImu(traj, 2000), s1 = traj.at(10.0);
  EXPECT_LT((e.p_world - s1.p_world).norm(), 0.005);
  Motion m = Motion::kDrive;
  EXPECT_TRUE(parseMotion("flight", &m) && m == Motion::kFlight);
  EXPECT_FALSE(parseMotion("hover", &m));
}

TEST(ImuSimulator, NoiseMatchesTheConfiguredDensities) {
  ImuSimOptions o;
  o.gyro_random_walk = 0.0;
  o.accel_random_walk = 0.0;
  ImuSimulator imu(o, 5);
  const KinematicState still;  // identity attitude, at rest
  double sg = 0, sa = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const ImuSample m = imu.measure(still, k);
    sg += (m.gyro - o.initial_gyro_bias).squaredNorm();
    sa += (m.accel - Eigen::Vector3d(0, 0, o.gravity) - o.initial_accel_bias).squaredNorm();
  }
  EXPECT_NEAR(std::sqrt(sg / (3 * n)), o.gyro_noise_density * std::sqrt(o.rate_hz), 0.02 * o.gyro_noise_density * std::sqrt(o.rate_hz));
  EXPECT_NEAR(std::sqrt(sa / (3 * n)), o.accel_noise_density * std::sqrt(o.rate_hz), 0.02 * o.accel_noise_density * std::sqrt(o.rate_hz));
}

// A scene with one small square plate (object 1) at `target` in the frame of
// the camera T_world_cam, facing it: the camera looks down the world's -z,
// rolled by `roll` about its axis (a square tilted in the image has a
// sub-pixel mask centroid; an upright one snaps to half pixels).
struct PlateView {
  Scene scene;
  Pose3 T_world_cam;
};

PlateView plateInView(const Eigen::Vector3d& target, double half_size, const Trajectory& traj, double roll = 0.0) {
  PlateView view;
  DynamicObject plate;
  plate.id = 1;
  plate.motion = DynamicObject::Motion::kLane;
  plate.half_extents = {half_size, half_size, 0.001};  // thin along z: faces the camera
  view.scene.objects.push_back(plate);
  // Position the plate through the lane parameters: easier to override boxAt's
  // output by putting the camera in the plate's frame instead.
  const SceneBox box = plate.boxAt(0.0, traj);
  const Eigen::Matrix3d R_world_box = Eigen::AngleAxisd(box.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Matrix3d R_wc;
  R_wc << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // camera z = world -z
  R_wc = R_world_box * R_wc * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  view.T_world_cam = Pose3(R_wc, box.center - R_wc * target);
  return view;
}

// Centroid of object `id` in the instance image; its area in *area.
Eigen::Vector2d maskCentroid(const RenderedFrame& f, int id, double* area) {
  const cv::Moments mo = cv::moments(f.instance_ids == id, true);
  *area = mo.m00;
  return {mo.m10 / mo.m00, mo.m01 / mo.m00};
}

// The plate's rendered mask centroid must sit on the projection of its
// centre through the (distorting) camera.
TEST(Renderer, RenderedLandmarkSitsOnItsProjection) {
  const Trajectory traj;
  CameraOptions cam = defaultSimCamera();
  cam.distortion = {-0.08, 0.01, 0.001, -0.0005};  // stronger than the default, to exercise it
  for (const Eigen::Vector3d& target : {Eigen::Vector3d(0, 0, 8), Eigen::Vector3d(-3.5, 2.0, 7), Eigen::Vector3d(4.0, -2.2, 9)}) {
    const PlateView view = plateInView(target, 0.12, traj);
    const Renderer r(cam, view.scene, traj, 1);
    double area = 0.0;
    const Eigen::Vector2d centroid = maskCentroid(r.render(0.0, view.T_world_cam, 0), 1, &area);
    ASSERT_GT(area, 30.0) << target.transpose();
    Eigen::Vector2d expected;
    ASSERT_TRUE(r.camera().project(target, &expected));
    std::cout << "[ measured ] landmark at " << target.transpose() << ": |centroid - projection| = "
              << (centroid - expected).norm() << " px\n";
    EXPECT_LT((centroid - expected).norm(), 0.25) << "target " << target.transpose() << " centroid "
                                                  << centroid.transpose() << " expected " << expected.transpose();
  }
}

// cam1 of the simulated stereo rig (T_body_cam1) sees a plate at depth Z in
// cam0's frame on the same row, shifted left by the rectified disparity
// f b / Z (a pinhole, so that the prediction is exact).
TEST(Renderer, StereoPairSeesALandmarkAtTheDisparityOfTheBaseline) {
  const Trajectory traj;
  SimulationOptions o;
  o.stereo = true;
  o.camera.distortion = {0.0, 0.0, 0.0, 0.0};
  for (const double b : {0.11, 0.3}) {
    o.stereo_baseline_m = b;
    for (const Eigen::Vector3d& target :
         {Eigen::Vector3d(0, 0, 4), Eigen::Vector3d(1.5, -0.8, 8), Eigen::Vector3d(-2.0, 1.0, 15)}) {
      const PlateView view = plateInView(target, 0.04 * target.z(), traj, 0.5);  // about 30 px wide
      const Pose3 T_world_body = view.T_world_cam * o.T_body_cam.inverse();
      const Renderer stereo(o.camera, view.scene, traj, 1);
      double area0 = 0.0, area1 = 0.0;
      const Eigen::Vector2d c0 = maskCentroid(stereo.render(0.0, T_world_body * o.T_body_cam, 0), 1, &area0);
      const Eigen::Vector2d c1 =
          maskCentroid(stereo.render(0.0, T_world_body * o.T_body_cam1(), 0, Rng::kImageCam1), 1, &area1);
      ASSERT_GT(area0, 60.0) << target.transpose();
      ASSERT_GT(area1, 60.0) << target.transpose();
      const double predicted = o.camera.fx * b / target.z();
      std::cout << "[ measured ] baseline " << b << " m, Z " << target.z() << " m: disparity " << c0.x() - c1.x()
                << " px (f b / Z = " << predicted << "), row shift " << c0.y() - c1.y() << " px\n";
      EXPECT_NEAR(c0.x() - c1.x(), predicted, 0.1) << "baseline " << b << " target " << target.transpose();
      EXPECT_NEAR(c0.y(), c1.y(), 0.1) << "baseline " << b << " target " << target.transpose();
    }
  }
}

TEST(Renderer, RejectsScenesWithOutOfOrderIds) {
  const Trajectory traj;
  Scene scene;
  DynamicObject o;
  o.id = 3;
  scene.objects.push_back(o);
  EXPECT_THROW(Renderer(defaultSimCamera(), scene, traj, 1), InvalidArgumentError);
}

SimulationOptions tinyOptions(std::uint64_t seed) {
  SimulationOptions o;
  o.scene.seed = seed;
  o.scene.duration_s = 0.3;
  o.scene.level = DynamicLevel::kHigh;
  o.camera.image_width = 188;
  o.camera.image_height = 120;
  o.camera.fx = o.camera.fy = 94.0;
  o.camera.cx = 94.0;
  o.camera.cy = 60.0;
  return o;
}

TEST(Simulation, SameSeedGivesIdenticalFilesAndAnotherSeedDiffers) {
  const fs::path a = tempDir("a"), b = tempDir("b"), c = tempDir("c");
  const SimulationSummary sa = writeSimulation(tinyOptions(9), a.string());
  writeSimulation(tinyOptions(9), b.string());
  writeSimulation(tinyOptions(10), c.string());
  EXPECT_EQ(sa.frames, 7);
  EXPECT_EQ(sa.imu_samples, 61);
  int compared = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    ASSERT_TRUE(fs::exists(b / rel)) << rel;
    EXPECT_EQ(slurp(e.path()), slurp(b / rel)) << rel;
    ++compared;
  }
  EXPECT_GT(compared, 20);
  EXPECT_NE(slurp(a / "mav0/imu0/data.csv"), slurp(c / "mav0/imu0/data.csv"));
  const std::string first = "mav0/cam0/data/1600000000000000000.png";
  EXPECT_NE(slurp(a / first), slurp(c / first));
  // The written config is the true calibration and loads as it is.
  const Config cfg = loadConfig((a / "config.yaml").string());
  EXPECT_EQ(cfg.camera.image_width, 188);
  EXPECT_NEAR(cfg.camera.distortion[0], tinyOptions(9).camera.distortion[0], 1e-9);
  EXPECT_LT(Pose3::translationDistance(cfg.T_body_cam, defaultBodyTCam()), 1e-9);
  EXPECT_LT(Pose3::rotationDistance(cfg.T_body_cam, defaultBodyTCam()), 1e-9);
  for (const fs::path& p : {a, b, c}) fs::remove_all(p);
}

TEST(Simulation, TimeOffsetShiftsImageStampsOnly) {
  SimulationOptions o = tinyOptions(3);
  o.time_offset_s = 0.005;
  o.write_images = false;
  const fs::path d = tempDir("td");
  writeSimulation(o, d.string());
  std::ifstream f(d / "mav0/cam0/data.csv");
  std::string header, line;
  std::getline(f, header);
  std::getline(f, line);
  EXPECT_EQ(line.substr(0, line.find(',')), std::to_string(o.start_stamp - 5'000'000));
  EXPECT_EQ(loadConfig((d / "config.yaml").string()).td, 5'000'000);
  fs::remove_all(d);
}

TEST(Simulation, WheelSpeedsFollowTheTrueSpeedWithTheirNoiseAndChangeNothingElse) {
  SimulationOptions o = tinyOptions(4);
  o.write_images = false;
  o.scene.duration_s = 4.0;
  const fs::path plain = tempDir("nowheel"), wheel = tempDir("wheel");
  writeSimulation(o, plain.string());
  EXPECT_FALSE(fs::exists(plain / "mav0/wheel0/data.csv"));
  o.wheel_speed_sigma_mps = 0.05;
  o.wheel_scale_error = 0.01;
  writeSimulation(o, wheel.string());
  int compared = 0;
  for (const auto& e : fs::recursive_directory_iterator(plain)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), plain);
    EXPECT_EQ(slurp(e.path()), slurp(wheel / rel)) << rel << " changed with the wheel speeds";
    ++compared;
  }
  EXPECT_GT(compared, 5);
  const Trajectory traj(o.trajectory);
  std::ifstream f(wheel / "mav0/wheel0/data.csv");
  std::string line;
  std::getline(f, line);  // header
  int n = 0;
  double sum = 0.0, sq = 0.0;
  while (std::getline(f, line)) {
    const Timestamp t = std::stoll(line.substr(0, line.find(',')));
    const double speed = std::stod(line.substr(line.find(',') + 1));
    const double truth = traj.at(toSeconds(t - o.start_stamp)).v_world.norm() * 1.01;
    sum += speed - truth;
    sq += (speed - truth) * (speed - truth);
    ++n;
  }
  EXPECT_EQ(n, 201);  // 50 Hz over 4 s, both ends
  const double mean = sum / n, sd = std::sqrt(sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.02);
  EXPECT_NEAR(sd, 0.05 * 1.01, 0.01);
  // A later run without wheel speeds into the same folder leaves no stale file.
  o.wheel_speed_sigma_mps = 0.0;
  writeSimulation(o, wheel.string());
  EXPECT_FALSE(fs::exists(wheel / "mav0/wheel0/data.csv"));
  o.wheel_speed_sigma_mps = 0.05;
  o.trajectory.motion = Motion::kFlight;
  EXPECT_NE(o.validate().message().find("wheel_speed_sigma_mps"), std::string::npos) << o.validate().message();
  for (const fs::path& p : {plain, wheel}) fs::remove_all(p);
}

TEST(Simulation, InvalidOptionsNameTheField) {
  SimulationOptions o;
  o.camera_rate_hz = 0.0;
  EXPECT_NE(o.validate().message().find("SimulationOptions.camera_rate_hz"), std::string::npos);
  o = SimulationOptions();
  o.detector.occlusion_miss_full = 0.1;
  EXPECT_NE(o.validate().message().find("SimulatedDetectorOptions.occlusion_miss_full"), std::string::npos);
  EXPECT_THROW(writeSimulation(o, "/tmp/never"), InvalidArgumentError);
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream is(text);
  for (std::string line; std::getline(is, line);) out.push_back(line);
  return out;
}

Eigen::Matrix4d yamlMatrix(const fs::path& file, const std::string& key) {
  cv::FileStorage fs(file.string(), cv::FileStorage::READ);
  const cv::FileNode n = fs[key];
  Eigen::Matrix4d T = Eigen::Matrix4d::Zero();
  if (n.isMap() && n["data"].size() == 16) {
    for (int i = 0; i < 16; ++i) T(i / 4, i % 4) = static_cast<double>(n["data"][i]);
  }
  return T;
}

std::set<int> instanceIds(const fs::path& dir) {
  std::set<int> ids;
  for (const auto& e : fs::directory_iterator(dir)) {
    const cv::Mat m = cv::imread(e.path().string(), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(m.type(), CV_16UC1) << e.path();
    for (auto it = m.begin<std::uint16_t>(); it != m.end<std::uint16_t>(); ++it) {
      if (*it != 0) ids.insert(*it);
    }
  }
  return ids;
}

TEST(Simulation, StereoLeavesCam0AsInMonoAndWritesCam1WithTheSameStamps) {
  const fs::path mono = tempDir("mono"), stereo = tempDir("stereo");
  SimulationOptions o = tinyOptions(9);
  writeSimulation(o, mono.string());
  EXPECT_FALSE(fs::exists(mono / "mav0/cam1"));
  o.stereo = true;
  writeSimulation(o, stereo.string());

  // Every mono file is unchanged, cam0's images included; config.yaml only gains lines.
  int compared = 0;
  for (const auto& e : fs::recursive_directory_iterator(mono)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), mono);
    if (rel == "config.yaml") continue;
    EXPECT_EQ(slurp(e.path()), slurp(stereo / rel)) << rel << " changed with --stereo";
    ++compared;
  }
  EXPECT_GT(compared, 20);
  const std::vector<std::string> mono_cfg = lines(slurp(mono / "config.yaml"));
  const std::vector<std::string> stereo_cfg = lines(slurp(stereo / "config.yaml"));
  std::size_t k = 0;
  for (const std::string& line : stereo_cfg) k += k < mono_cfg.size() && line == mono_cfg[k];
  EXPECT_EQ(k, mono_cfg.size()) << "config.yaml lost or reordered mono lines with --stereo";
  EXPECT_GT(stereo_cfg.size(), mono_cfg.size());

  // cam1: the same stamps and file names, its own images, the same instance ids.
  EXPECT_EQ(slurp(stereo / "mav0/cam1/data.csv"), slurp(stereo / "mav0/cam0/data.csv"));
  int frames = 0, differ = 0;
  for (const auto& e : fs::directory_iterator(stereo / "mav0/cam0/data")) {
    const fs::path name = e.path().filename();
    ASSERT_TRUE(fs::exists(stereo / "mav0/cam1/data" / name)) << name;
    ASSERT_TRUE(fs::exists(stereo / "mav0/cam1/instances" / name)) << name;
    differ += slurp(e.path()) != slurp(stereo / "mav0/cam1/data" / name);
    ++frames;
  }
  EXPECT_EQ(frames, 7);
  EXPECT_EQ(differ, frames) << "cam1 must be rendered from its own pose";
  // Objects at the image borders may be in one camera only; here cam0 sees
  // one more (id 31) at its right edge.
  const std::set<int> ids0 = instanceIds(stereo / "mav0/cam0/instances");
  const std::set<int> ids1 = instanceIds(stereo / "mav0/cam1/instances");
  EXPECT_GT(ids1.size(), 3u);
  EXPECT_TRUE(std::includes(ids0.begin(), ids0.end(), ids1.begin(), ids1.end()))
      << "cam1 has instance ids cam0 never shows";

  // Calibration: T_BS of cam1 is T_body_cam1, b to the right of cam0; same intrinsics.
  const Eigen::Matrix4d T_BS1 = yamlMatrix(stereo / "mav0/cam1/sensor.yaml", "T_BS");
  EXPECT_LT((T_BS1 - o.T_body_cam1().matrix()).cwiseAbs().maxCoeff(), 1e-9) << T_BS1;
  const Eigen::Matrix4d T_cam0_cam1 = o.T_body_cam.matrix().inverse() * T_BS1;
  EXPECT_LT((T_cam0_cam1.topRightCorner<3, 1>() - Eigen::Vector3d(0.11, 0, 0)).norm(), 1e-9) << T_cam0_cam1;
  EXPECT_LT((T_cam0_cam1.topLeftCorner<3, 3>() - Eigen::Matrix3d::Identity()).norm(), 1e-9) << T_cam0_cam1;
  const std::vector<std::string> yaml0 = lines(slurp(stereo / "mav0/cam0/sensor.yaml"));
  const std::vector<std::string> yaml1 = lines(slurp(stereo / "mav0/cam1/sensor.yaml"));
  ASSERT_EQ(yaml0.size(), yaml1.size());
  for (std::size_t i = 0; i < yaml0.size(); ++i) {
    if (yaml0[i].rfind("comment:", 0) == 0 || yaml0[i].rfind("  data:", 0) == 0) continue;
    EXPECT_EQ(yaml0[i], yaml1[i]) << "cam1's sensor.yaml differs from cam0's beyond T_BS";
  }
  EXPECT_LT((yamlMatrix(stereo / "config.yaml", "body_T_cam1") - o.T_body_cam1().matrix()).cwiseAbs().maxCoeff(),
            1e-9);
  EXPECT_LT((yamlMatrix(stereo / "config.yaml", "body_T_cam0") - o.T_body_cam.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(static_cast<int>(cv::FileStorage((stereo / "config.yaml").string(), cv::FileStorage::READ)["num_of_cam"]),
            2);
  const Config cfg = loadConfig((stereo / "config.yaml").string());
  EXPECT_LT(Pose3::translationDistance(cfg.T_body_cam, o.T_body_cam), 1e-9);
  EXPECT_LT(Pose3::rotationDistance(cfg.T_body_cam, o.T_body_cam), 1e-9);

  // --no-images skips cam1's images too; a mono run into the folder removes cam1.
  o.write_images = false;
  const fs::path quick = tempDir("stereo_no_images");
  writeSimulation(o, quick.string());
  EXPECT_EQ(slurp(quick / "mav0/cam1/data.csv"), slurp(stereo / "mav0/cam1/data.csv"));
  EXPECT_TRUE(fs::is_empty(quick / "mav0/cam1/data"));
  EXPECT_TRUE(fs::is_empty(quick / "mav0/cam1/instances"));
  o.stereo = false;
  writeSimulation(o, quick.string());
  EXPECT_FALSE(fs::exists(quick / "mav0/cam1"));
  for (const fs::path& p : {mono, stereo, quick}) fs::remove_all(p);
}

TEST(Simulation, BadStereoBaselineNamesTheField) {
  SimulationOptions o;
  o.stereo_baseline_m = 0.0;
  EXPECT_TRUE(o.validate().ok()) << "the baseline matters only with stereo";
  o.stereo = true;
  for (const double b : {0.0, -0.11, 2.5, std::nan("")}) {
    o.stereo_baseline_m = b;
    EXPECT_NE(o.validate().message().find("SimulationOptions.stereo_baseline_m: must be in (0, 2] m"),
              std::string::npos)
        << b << ": " << o.validate().message();
  }
  EXPECT_THROW(writeSimulation(o, "/tmp/never"), InvalidArgumentError);
  o.stereo_baseline_m = 2.0;
  EXPECT_TRUE(o.validate().ok()) << o.validate().message();
}

// --- Detector model -------------------------------------------------------

ObjectVisibility visibleObject(double occlusion) {
  ObjectVisibility v;
  v.id = 1;
  v.class_id = kCocoCar;
  v.silhouette_px = 20000;
  v.visible_px = static_cast<int>(20000 * (1.0 - occlusion));
  v.visible_box = Box{300, 240, 100, 200};
  v.amodal_box = v.visible_box;
  return v;
}

TEST(SimulatedDetector, JitterAndMissRateMatchTheOptions) {
  SimulatedDetectorOptions o;
  o.duplicate_rate = 0.0;
  o.false_positives_per_frame = 0.0;
  const SimulatedDetector det(o, 11);
  const int n = 6000;
  int found = 0;
  double scx = 0, slogh = 0;
  for (int i = 0; i < n; ++i) {
    const Detections d = det.detect(i, {visibleObject(0.0)}, {752, 480});
    if (d.empty()) continue;
    ++found;
    scx += std::pow((d[0].box.cx - 300.0) / 200.0, 2);
    slogh += std::pow(std::log(d[0].box.h / 200.0), 2);
  }
  EXPECT_NEAR(1.0 - static_cast<double>(found) / n, o.miss_rate, 0.01);
  EXPECT_NEAR(std::sqrt(scx / found), o.center_jitter, 0.1 * o.center_jitter);
  EXPECT_NEAR(std::sqrt(slogh / found), o.size_jitter, 0.1 * o.size_jitter);
}

TEST(SimulatedDetector, MissesGrowWithOcclusionAndBoxesShrinkToTheVisiblePart) {
  SimulatedDetectorOptions o;
  o.false_positives_per_frame = 0.0;
  o.duplicate_rate = 0.0;
  const SimulatedDetector det(o, 12);
  for (double occ : {0.1, 0.45, 0.6, 0.75, 0.95}) {
    int found = 0;
    const int n = 4000;
    for (int i = 0; i < n; ++i) found += det.detect(i, {visibleObject(occ)}, {752, 480}).empty() ? 0 : 1;
    EXPECT_NEAR(1.0 - static_cast<double>(found) / n, o.missProbability(occ), 0.025) << occ;
  }
  EXPECT_DOUBLE_EQ(o.missProbability(0.95), 1.0);
  // The reported box follows the visible box, not the full silhouette.
  ObjectVisibility half = visibleObject(0.2);
  half.amodal_box = Box{300, 240, 200, 200};
  double mean_w = 0;
  int found = 0;
  for (int i = 0; i < 500; ++i) {
    const Detections d = det.detect(i, {half}, {752, 480});
    if (!d.empty()) {
      mean_w += d[0].box.w;
      ++found;
    }
  }
  EXPECT_NEAR(mean_w / found, 100.0, 5.0);
  // Too few visible pixels: never detected.
  ObjectVisibility tiny = visibleObject(0.0);
  tiny.visible_px = o.min_visible_px - 1;
  for (int i = 0; i < 200; ++i) EXPECT_TRUE(det.detect(i, {tiny}, {752, 480}).empty());
}

TEST(SimulatedDetector, FalsePositiveAndDuplicateRatesMatch) {
  SimulatedDetectorOptions o;
  o.false_positives_per_frame = 0.2;
  o.duplicate_rate = 0.1;
  o.miss_rate = 0.0;
  const SimulatedDetector det(o, 13);
  const int n = 8000;
  int fp = 0, total_with_object = 0;
  for (int i = 0; i < n; ++i) {
    fp += static_cast<int>(det.detect(i, {}, {752, 480}).size());
    total_with_object += static_cast<int>(det.detect(i + n, {visibleObject(0.0)}, {752, 480}).size());
  }
  EXPECT_NEAR(static_cast<double>(fp) / n, 0.2, 0.02);
  // Each frame: 1 true detection + 0.1 duplicates + 0.2 false positives.
  EXPECT_NEAR(static_cast<double>(total_with_object) / n, 1.3, 0.04);
}

// --- Dynamic levels ---------------------------------------------------------

// The simulator's camera at a quarter of its resolution.
CameraOptions quarterCamera() {
  CameraOptions cam = defaultSimCamera();
  cam.image_width = 188;
  cam.image_height = 120;
  cam.fx = cam.fy = 94.0;
  cam.cx = 94.0;
  cam.cy = 60.0;
  return cam;
}

double meanDynamicFraction(DynamicLevel level, double* max_fraction) {
  SceneOptions so;
  so.level = level;
  so.duration_s = 60.0;
  so.seed = 1;
  const Trajectory traj;
  const Scene scene = buildScene(so, traj);
  const Renderer r(quarterCamera(), scene, traj, 1);
  double sum = 0;
  *max_fraction = 0;
  int n = 0;
  for (double t = 0; t <= 60.0; t += 0.5, ++n) {
    const double f = r.render(t, traj.at(t).T_world_body() * defaultBodyTCam(), n).dynamicFraction();
    sum += f;
    *max_fraction = std::max(*max_fraction, f);
  }
  return sum / n;
}

TEST(Scene, DynamicFractionIsZeroAtNoneAndOrderedByLevel) {
  double mx_none, mx_low, mx_mid, mx_high;
  const double none = meanDynamicFraction(DynamicLevel::kNone, &mx_none);
  const double low = meanDynamicFraction(DynamicLevel::kLow, &mx_low);
  const double mid = meanDynamicFraction(DynamicLevel::kMid, &mx_mid);
  const double high = meanDynamicFraction(DynamicLevel::kHigh, &mx_high);
  std::cout << "[ measured ] dynamic fraction mean/max at 188x120, every 0.5 s of 60 s: none " << none << "/" << mx_none
            << " low " << low << "/" << mx_low << " mid " << mid << "/" << mx_mid << " high " << high << "/" << mx_high
            << "\n";
  EXPECT_EQ(none, 0.0);
  EXPECT_EQ(mx_none, 0.0);
  EXPECT_LT(none, low);
  EXPECT_LT(low, mid);
  EXPECT_LT(mid, high);
  EXPECT_GT(mx_high, 0.4) << "high must cover well over 40% of the view at its peaks";
}

// A 40 s flight's scene with one scenario on level none.
SceneOptions flightScenario(Scenario s) {
  SceneOptions so;
  so.level = DynamicLevel::kNone;
  so.duration_s = 40.0;
  so.scenarios = {s};
  return so;
}

// Closest approach of any moving object to the camera platform over [0, D].
double closestApproach(const Scene& scene, const Trajectory& traj, double D) {
  double closest = 1e9;
  for (double t = 0; t < D; t += 0.05) {
    const Eigen::Vector3d cam = traj.at(t).p_world;
    for (const DynamicObject& o : scene.objects) {
      if (!o.presentAt(t)) continue;
      const SceneBox b = o.boxAt(t, traj);
      const Eigen::Vector3d rel = cam - b.center;
      const double c = std::cos(b.yaw), s = std::sin(b.yaw);
      const Eigen::Vector3d local(c * rel.x() + s * rel.y(), -s * rel.x() + c * rel.y(), rel.z());
      closest = std::min(closest, (local.cwiseAbs() - b.half_extents).cwiseMax(0.0).norm());
    }
  }
  return closest;
}

TEST(Scene, ParsesNamesAndKeepsTheCameraLaneClearOfTraffic) {
  Environment e;
  DynamicLevel l;
  EXPECT_TRUE(parseEnvironment("night", &e));
  EXPECT_EQ(e, Environment::kNight);
  EXPECT_FALSE(parseEnvironment("dusk", &e));
  EXPECT_TRUE(parseDynamicLevel("high", &l));
  EXPECT_FALSE(parseDynamicLevel("extreme", &l));
  // No moving object ever gets within 1 m of the camera platform, also when
  // it starts from rest (followers must follow the warped motion).
  for (const TrajectoryOptions& to : {TrajectoryOptions(), stillStart(3.0, 3.0)}) {
    const Trajectory traj(to);
    SceneOptions so;
    so.level = DynamicLevel::kHigh;
    EXPECT_GT(closestApproach(buildScene(so, traj), traj, 60.0), 1.0) << "still_s " << to.still_s;
  }
}

// --- Scenarios ----------------------------------------------------------------

// The flight `stagvio sim --motion flight` flies (its lap and take-off).
TrajectoryOptions flightOptions() {
  TrajectoryOptions to;
  to.motion = Motion::kFlight;
  to.lap_time_s = 85.0;
  to.still_s = 1.0;
  to.launch_s = 3.0;
  return to;
}

// Peak share of moving pixels at 188x120 in [t0, t1].
double peakDynamicFraction(const Scene& scene, const Trajectory& traj, double t0, double t1) {
  const Renderer r(quarterCamera(), scene, traj, 1);
  double peak = 0.0;
  int n = 0;
  for (double t = t0; t <= t1; t += 0.1, ++n) {
    peak = std::max(peak, r.render(t, traj.at(t).T_world_body() * defaultBodyTCam(), n).dynamicFraction());
  }
  return peak;
}

TEST(Scene, ScenarioEventTimesAreLowSlowAndSpaced) {
  for (const TrajectoryOptions& to : {flightOptions(), TrajectoryOptions(), stillStart(3.0, 3.0)}) {
    const Trajectory traj(to);
    const std::vector<double> times = scenarioEventTimes(traj, 40.0);
    std::cout << "[ measured ] event times of a 40 s " << toString(to.motion) << " (still " << to.still_s << " s):";
    for (double t : times) std::cout << ' ' << t;
    std::cout << "\n";
    ASSERT_FALSE(times.empty()) << toString(to.motion);
    for (std::size_t i = 0; i < times.size(); ++i) {
      const KinematicState k = traj.at(times[i]);
      EXPECT_LT(k.p_world.z() + 0.5 * k.v_world.norm(), 4.5) << toString(to.motion) << " t " << times[i];
      EXPECT_GE(times[i], 4.0);
      EXPECT_LE(times[i], 36.0);
      if (i > 0) {
        EXPECT_GE(times[i] - times[i - 1], 10.0);
      }
    }
  }
  // Shorter than the two 4 s margins: no events, and a timed scenario is an error.
  const Trajectory flight(flightOptions());
  EXPECT_TRUE(scenarioEventTimes(flight, 7.9).empty());
  SceneOptions so;
  so.duration_s = 7.9;
  so.scenarios = {Scenario::kClosePass};
  EXPECT_THROW(buildScene(so, flight), InvalidArgumentError);
  so.scenarios = {Scenario::kFollow};  // not timed by events
  EXPECT_NO_THROW(buildScene(so, flight));
  // A platform that never comes below 4.5 m has none either.
  TrajectoryOptions high = TrajectoryOptions();
  high.height_m = 6.0;
  EXPECT_TRUE(scenarioEventTimes(Trajectory(high), 40.0).empty());
}

TEST(Scene, ScenarioListsAreChecked) {
  SceneOptions so;
  so.scenarios = {Scenario::kDeparture, Scenario::kDeparture};
  EXPECT_NE(so.validate().message().find("departure is given twice"), std::string::npos) << so.validate().message();
  so.scenarios = {Scenario::kFollow};
  so.level = DynamicLevel::kHigh;
  EXPECT_NE(so.validate().message().find("follow is already part of level high"), std::string::npos);
  so.level = DynamicLevel::kMid;
  EXPECT_TRUE(so.validate().ok());
}

TEST(Scene, ScenariosAddToTheLevelAndKeepClearOfTheCamera) {
  Scenario sc;
  EXPECT_TRUE(parseScenario("cross_traffic", &sc));
  EXPECT_EQ(sc, Scenario::kCrossTraffic);
  EXPECT_FALSE(parseScenario("stampede", &sc));
  for (const TrajectoryOptions& to : {flightOptions(), TrajectoryOptions()}) {
    const Trajectory traj(to);
    SceneOptions base;
    base.level = DynamicLevel::kLow;
    base.duration_s = 40.0;
    const Scene level_only = buildScene(base, traj);
    for (Scenario s : {Scenario::kClosePass, Scenario::kDeparture, Scenario::kFollow, Scenario::kCrossTraffic}) {
      SceneOptions so = base;
      so.scenarios = {s};
      const Scene scene = buildScene(so, traj);
      const std::string what = std::string(toString(to.motion)) + " " + toString(s);
      // The level's own traffic comes first and is unchanged.
      ASSERT_GT(scene.objects.size(), level_only.objects.size()) << what;
      for (std::size_t i = 0; i < level_only.objects.size(); ++i) {
        EXPECT_EQ(scene.objects[i].id, level_only.objects[i].id);
        EXPECT_EQ(scene.objects[i].boxAt(7.0, traj).center, level_only.objects[i].boxAt(7.0, traj).center) << what;
      }
      for (std::size_t i = 0; i < scene.objects.size(); ++i) EXPECT_EQ(scene.objects[i].id, static_cast<int>(i) + 1);
      EXPECT_GT(closestApproach(scene, traj, 40.0), 1.0) << what;
    }
  }
}

TEST(Scene, ClosePassFillsMostOfTheViewOnAFlight) {
  const Trajectory traj(flightOptions());
  SceneOptions so;
  so.level = DynamicLevel::kNone;
  so.duration_s = 40.0;
  so.scenarios = {Scenario::kClosePass};
  const Scene scene = buildScene(so, traj);
  const std::vector<double> times = scenarioEventTimes(traj, 40.0);
  ASSERT_FALSE(times.empty());
  const Renderer renderer(quarterCamera(), scene, traj, 1);
  for (std::size_t e = 0; e < times.size(); ++e) {
    const double t = times[e];
    const double peak = peakDynamicFraction(scene, traj, t - 1.0, t + 2.0);
    std::cout << "[ measured ] close_pass at t=" << t << " s: peak dynamic fraction " << peak << "\n";
    EXPECT_GT(peak, 0.5) << "t " << t;
    // The visible objects are this event's bus and truck, under their own ids
    // (objects off their street are not rendered and must not shift the ids).
    const RenderedFrame f = renderer.render(t, traj.at(t).T_world_body() * defaultBodyTCam(), 0);
    bool bus = false;
    for (const ObjectVisibility& v : f.objects) {
      EXPECT_TRUE(v.id == static_cast<int>(2 * e + 1) || v.id == static_cast<int>(2 * e + 2)) << "t " << t << " id " << v.id;
      bus = bus || (v.id == static_cast<int>(2 * e + 1) && v.class_id == kCocoBus && v.visible_px > 0);
    }
    EXPECT_TRUE(bus) << "t " << t;
  }
  // The side street is open within 30 m of the camera's path (no static box
  // centre in it), and the buildings beyond stay.
  SceneOptions plain = so;
  plain.scenarios.clear();
  const Scene without = buildScene(plain, traj);
  EXPECT_LT(scene.static_boxes.size(), without.static_boxes.size());
  const DynamicObject& bus = scene.objects.front();
  ASSERT_EQ(bus.motion, DynamicObject::Motion::kStraight);
  const Eigen::Vector2d along = bus.line_direction, across(-along.y(), along.x());
  int beyond_kept = 0, beyond = 0;
  for (const SceneBox& b : scene.static_boxes) {
    const Eigen::Vector2d rel = b.center.head<2>() - bus.line_origin;
    if (std::abs(rel.dot(along)) < 30.0) {
      EXPECT_GT(std::abs(rel.dot(across) - 1.75), 6.0) << "a box left in the street at " << b.center.transpose();
    }
  }
  for (const SceneBox& b : without.static_boxes) {
    const Eigen::Vector2d rel = b.center.head<2>() - bus.line_origin;
    if (std::abs(rel.dot(along)) > 45.0 && std::abs(rel.dot(across)) < 8.0) {
      ++beyond;
      for (const SceneBox& k : scene.static_boxes) beyond_kept += k.center == b.center;
    }
  }
  EXPECT_GT(beyond, 0) << "the street's line meets the block again further on";
  EXPECT_EQ(beyond_kept, beyond) << "boxes far along the street's line are not part of it";
  // Off its street the bus is gone.
  EXPECT_TRUE(bus.presentAt(bus.pass_time_s + 4.0));
  EXPECT_FALSE(bus.presentAt(bus.pass_time_s + 4.5));
}

TEST(Scene, FollowersKeepTheCameraPaceThroughTheirWindow) {
  const Trajectory traj(flightOptions());
  const Scene scene = buildScene(flightScenario(Scenario::kFollow), traj);
  ASSERT_EQ(scene.objects.size(), 2u);
  for (const DynamicObject& o : scene.objects) {
    ASSERT_EQ(o.motion, DynamicObject::Motion::kFollow);
    // Inside the window the gap to the camera holds (its phase gap is fixed;
    // the metres vary 20 % with the loop's curvature); outside it grows.
    const auto gap = [&](double t) { return (o.boxAt(t, traj).center - traj.at(t).p_world).head<2>().norm(); };
    const double mid = 0.5 * (o.follow_start_s + o.follow_end_s);
    EXPECT_NEAR(gap(o.follow_start_s), gap(mid), 0.2 * gap(mid));
    EXPECT_NEAR(gap(o.follow_end_s), gap(mid), 0.2 * gap(mid));
    EXPECT_GT(gap(o.follow_end_s + 8.0), gap(mid) + 5.0);
  }
}

TEST(Scene, CrossTrafficPassesAheadAroundEachEvent) {
  const Trajectory traj(flightOptions());
  const Scene scene = buildScene(flightScenario(Scenario::kCrossTraffic), traj);
  const std::vector<double> times = scenarioEventTimes(traj, 40.0);
  ASSERT_EQ(scene.objects.size(), 8 * times.size());
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const DynamicObject& o = scene.objects[i];
    const double t_e = times[i / 8];
    ASSERT_EQ(o.motion, DynamicObject::Motion::kStraight);
    EXPECT_GE(o.pass_time_s, t_e - 1.5);
    EXPECT_LE(o.pass_time_s, t_e + 1.0);
    EXPECT_GE(o.speed_mps, 6.0);
    EXPECT_LE(o.speed_mps, 9.0);
    // At its pass time the car is in front of the camera, on its line of sight.
    const KinematicState k = traj.at(t_e);
    const Eigen::Vector2d ahead = (k.q_world_body * Eigen::Vector3d::UnitX()).head<2>().normalized();
    const Eigen::Vector2d rel = o.boxAt(o.pass_time_s, traj).center.head<2>() - k.p_world.head<2>();
    EXPECT_GT(rel.dot(ahead), 5.9);
    EXPECT_LT(std::abs(rel.dot(Eigen::Vector2d(-ahead.y(), ahead.x()))), 1e-6);
  }
  for (double t : times) EXPECT_GT(peakDynamicFraction(scene, traj, t - 1.5, t + 1.5), 0.15) << "t " << t;
}

TEST(Scene, DepartingQueueStandsThenDrivesOffAtItsSpeed) {
  const Trajectory traj(flightOptions());
  const Scene scene = buildScene(flightScenario(Scenario::kDeparture), traj);
  const std::vector<double> times = scenarioEventTimes(traj, 40.0);
  ASSERT_EQ(scene.objects.size(), 3 * times.size());
  for (const DynamicObject& o : scene.objects) {
    ASSERT_EQ(o.motion, DynamicObject::Motion::kStopGo);
    EXPECT_EQ((o.boxAt(0.0, traj).center - o.boxAt(o.go_s, traj).center).norm(), 0.0) << "stands until go_s";
    // Accelerates at accel_mps2 (distance after 1 s) and reaches speed_mps along its lane.
    const double moved_1s = (o.boxAt(o.go_s + 1.0, traj).center - o.boxAt(o.go_s, traj).center).norm();
    EXPECT_NEAR(moved_1s, 0.5 * o.accel_mps2, 0.02);
    const double t_cruise = o.go_s + o.speed_mps / o.accel_mps2 + 1.0;
    const double v = (o.boxAt(t_cruise + 0.5, traj).center - o.boxAt(t_cruise, traj).center).norm() / 0.5;
    EXPECT_NEAR(v, o.speed_mps, 0.05);
    // It turns off the road after 60 m, well before the next event's queue.
    EXPECT_TRUE(o.presentAt(t_cruise + 0.5));
    EXPECT_FALSE(o.presentAt(o.go_s + o.speed_mps / o.accel_mps2 + 60.0 / o.speed_mps));
  }
}

}  // namespace
}  // namespace stagvio::sim
