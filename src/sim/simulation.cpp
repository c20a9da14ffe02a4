#include "stagvio/sim/simulation.hpp"

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <utility>

#include "internal/validation.hpp"
#include "stagvio/detection/replay_detector.hpp"
#include "stagvio/sim/renderer.hpp"

namespace stagvio::sim {

namespace fs = std::filesystem;

Pose3 defaultBodyTCam() {
  Eigen::Matrix3d R;
  R << 0, 0, 1,  //
      1, 0, 0,   //
      0, 1, 0;
  return Pose3(R, Eigen::Vector3d(0.08, 0.02, -0.05));
}

CameraOptions defaultSimCamera() {
  CameraOptions c;
  c.image_width = 752;
  c.image_height = 480;
  c.fx = c.fy = 376.0;
  c.cx = 376.0;
  c.cy = 240.0;
  c.distortion = {-0.03, 0.004, 0.0002, -0.0001};
  return c;
}

Status SimulationOptions::validate() const {
  constexpr const char* kOwner = "SimulationOptions";
  for (const Status& s : {scene.validate(), trajectory.validate(), camera.validate(), imu.validate(),
                          detector.validate()}) {
    if (!s.ok()) return s;
  }
  STAGVIO_REQUIRE_FIELD(camera.model_type == "PINHOLE", kOwner, "camera.model_type", "PINHOLE", camera.model_type);
  STAGVIO_REQUIRE_FIELD(camera_rate_hz >= 1.0 && camera_rate_hz <= 200.0, kOwner, "camera_rate_hz", "in [1, 200] Hz",
                        camera_rate_hz);
  STAGVIO_REQUIRE_FIELD(std::isfinite(time_offset_s) && std::abs(time_offset_s) < 0.1, kOwner, "time_offset_s",
                        "in (-0.1, 0.1) s", time_offset_s);
  STAGVIO_REQUIRE_FIELD(T_body_cam.allFinite(), kOwner, "T_body_cam", "finite", "non-finite");
  STAGVIO_REQUIRE_FIELD(start_stamp >= 0, kOwner, "start_stamp", ">= 0 ns", start_stamp);
  STAGVIO_REQUIRE_FIELD(std::isfinite(wheel_speed_sigma_mps) && wheel_speed_sigma_mps >= 0.0, kOwner,
                        "wheel_speed_sigma_mps", ">= 0 m/s", wheel_speed_sigma_mps);
  STAGVIO_REQUIRE_FIELD(wheel_speed_sigma_mps == 0.0 || trajectory.motion == Motion::kDrive, kOwner,
                        "wheel_speed_sigma_mps", "0 unless the motion is drive (a multirotor has no wheels)",
                        wheel_speed_sigma_mps);
  STAGVIO_REQUIRE_FIELD(wheel_rate_hz >= 1.0 && wheel_rate_hz <= 1000.0, kOwner, "wheel_rate_hz", "in [1, 1000] Hz",
                        wheel_rate_hz);
  STAGVIO_REQUIRE_FIELD(std::isfinite(wheel_scale_error) && std::abs(wheel_scale_error) < 0.2, kOwner,
                        "wheel_scale_error", "in (-0.2, 0.2)", wheel_scale_error);
  STAGVIO_REQUIRE_FIELD(!stereo || (std::isfinite(stereo_baseline_m) && stereo_baseline_m > 0.0 &&
                                    stereo_baseline_m <= 2.0),
                        kOwner, "stereo_baseline_m", "in (0, 2] m", stereo_baseline_m);
  return Status::Ok();
}

Pose3 SimulationOptions::T_body_cam1() const {
  return T_body_cam * Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(stereo_baseline_m, 0.0, 0.0));
}

namespace {

// Deterministic text: fixed formats, '.' decimal point whatever the locale.
std::string fmt(double v, int digits = 9) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

std::ofstream openOut(const fs::path& p) {
  std::ofstream f(p, std::ios::binary);
  if (!f) throw IoError("cannot write " + p.string());
  return f;
}

void writeGroundTruthRow(std::ofstream& f, Timestamp stamp, const KinematicState& s, const Eigen::Vector3d& bg,
                         const Eigen::Vector3d& ba) {
  const Eigen::Quaterniond& q = s.q_world_body;
  f << stamp << ',' << fmt(s.p_world.x()) << ',' << fmt(s.p_world.y()) << ',' << fmt(s.p_world.z()) << ','
    << fmt(q.w()) << ',' << fmt(q.x()) << ',' << fmt(q.y()) << ',' << fmt(q.z()) << ',' << fmt(s.v_world.x()) << ','
    << fmt(s.v_world.y()) << ',' << fmt(s.v_world.z()) << ',' << fmt(bg.x()) << ',' << fmt(bg.y()) << ','
    << fmt(bg.z()) << ',' << fmt(ba.x()) << ',' << fmt(ba.y()) << ',' << fmt(ba.z()) << '\n';
}

constexpr const char* kGroundTruthHeader =
    "#timestamp,p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z [],"
    "v_RS_R_x [m s^-1],v_RS_R_y [m s^-1],v_RS_R_z [m s^-1],b_w_RS_S_x [rad s^-1],b_w_RS_S_y [rad s^-1],"
    "b_w_RS_S_z [rad s^-1],b_a_RS_S_x [m s^-2],b_a_RS_S_y [m s^-2],b_a_RS_S_z [m s^-2]\n";

std::string matrixData(const Eigen::Matrix4d& T) {
  std::ostringstream os;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) os << (i + j ? ", " : "") << fmt(T(i, j), 12);
  return os.str();
}

void writeCameraYaml(const SimulationOptions& o, const fs::path& path, const char* comment, const Pose3& T_BS) {
  std::ofstream cam = openOut(path);
  const CameraOptions& c = o.camera;
  cam << "%YAML:1.0\n# Written by stagvio sim (EuRoC sensor.yaml layout).\nsensor_type: camera\n"
      << "comment: " << comment << "\nT_BS:\n  cols: 4\n  rows: 4\n  data: ["
      << matrixData(T_BS.matrix()) << "]\nrate_hz: " << fmt(o.camera_rate_hz, 3) << "\nresolution: ["
      << c.image_width << ", " << c.image_height << "]\ncamera_model: pinhole\nintrinsics: [" << fmt(c.fx, 6) << ", "
      << fmt(c.fy, 6) << ", " << fmt(c.cx, 6) << ", " << fmt(c.cy, 6)
      << "]\ndistortion_model: radial-tangential\ndistortion_coefficients: [" << fmt(c.distortion[0], 9) << ", "
      << fmt(c.distortion[1], 9) << ", " << fmt(c.distortion[2], 9) << ", " << fmt(c.distortion[3], 9) << "]\n";
}

void writeSensorYamls(const SimulationOptions& o, const fs::path& mav0) {
  writeCameraYaml(o, mav0 / "cam0" / "sensor.yaml", "stagvio simulated camera", o.T_body_cam);
  if (o.stereo) {
    writeCameraYaml(o, mav0 / "cam1" / "sensor.yaml", "stagvio simulated camera, right of cam0", o.T_body_cam1());
  }
  std::ofstream imu = openOut(mav0 / "imu0" / "sensor.yaml");
  imu << "%YAML:1.0\n# Written by stagvio sim (EuRoC sensor.yaml layout).\nsensor_type: imu\n"
      << "comment: stagvio simulated IMU\nT_BS:\n  cols: 4\n  rows: 4\n  data: [" << matrixData(Eigen::Matrix4d::Identity())
      << "]\nrate_hz: " << fmt(o.imu.rate_hz, 3) << "\ngyroscope_noise_density: " << o.imu.gyro_noise_density
      << "\ngyroscope_random_walk: " << o.imu.gyro_random_walk
      << "\naccelerometer_noise_density: " << o.imu.accel_noise_density
      << "\naccelerometer_random_walk: " << o.imu.accel_random_walk << '\n';
}

// cam1's intrinsics, next to config.yaml (stereo only).
constexpr const char* kCam1Calib = "cam1_pinhole.yaml";

// A camera's intrinsics in VINS's keys (model_type ... projection_parameters).
void writeVinsCamera(std::ostream& f, const CameraOptions& c, const char* name) {
  f << "model_type: PINHOLE\ncamera_name: " << name << "\nimage_width: " << c.image_width
    << "\nimage_height: " << c.image_height << "\ndistortion_parameters:\n   k1: " << fmt(c.distortion[0])
    << "\n   k2: " << fmt(c.distortion[1]) << "\n   p1: " << fmt(c.distortion[2]) << "\n   p2: "
    << fmt(c.distortion[3]) << "\nprojection_parameters:\n   fx: " << fmt(c.fx, 6) << "\n   fy: " << fmt(c.fy, 6)
    << "\n   cx: " << fmt(c.cx, 6) << "\n   cy: " << fmt(c.cy, 6) << '\n';
}

// VINS-Fusion's camera file of the right camera (config.yaml's cam1_calib):
// the same intrinsics as cam0 (a rectified pair).
void writeCam1Calib(const SimulationOptions& o, const fs::path& path) {
  std::ofstream f = openOut(path);
  f << "%YAML:1.0\n# Written by stagvio sim: the right camera of the stereo rig (config.yaml's cam1_calib).\n";
  writeVinsCamera(f, o.camera, "cam1");
}

// A VINS-style config that loadConfig() and `stagvio run` read as it is.
void writeConfig(const SimulationOptions& o, const fs::path& path) {
  std::ofstream f = openOut(path);
  const CameraOptions& c = o.camera;
  const Eigen::Matrix3d R = o.T_body_cam.rotationMatrix();
  const Eigen::Vector3d& t = o.T_body_cam.translation();
  f << "%YAML:1.0\n# Written by stagvio sim: the true calibration of this sequence.\n"
    << "# environment " << toString(o.scene.environment) << ", dynamic level " << toString(o.scene.level)
    << ", seed " << o.scene.seed;
  for (std::size_t i = 0; i < o.scene.scenarios.size(); ++i) {
    f << (i == 0 ? ", scenarios " : ",") << toString(o.scene.scenarios[i]);
  }
  if (o.trajectory.still_s > 0.0 || o.trajectory.launch_s > 0.0) {
    f << ", still start " << fmt(o.trajectory.still_s, 3) << " s, launch " << fmt(o.trajectory.launch_s, 3) << " s";
  }
  if (o.trajectory.motion != Motion::kDrive) f << ", motion " << toString(o.trajectory.motion);
  f << '\n';
  writeVinsCamera(f, c, "cam0");
  f << "# camera-to-body (IMU) transform, T_body_cam\nextrinsicRotation: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
       "   dt: d\n   data: [";
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) f << (i + j ? ", " : "") << fmt(R(i, j), 12);
  f << "]\nextrinsicTranslation: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [" << fmt(t.x(), 12)
    << ", " << fmt(t.y(), 12) << ", " << fmt(t.z(), 12) << "]\n";
  if (o.stereo) {
    // VINS-Fusion's stereo keys: body_T_cam0 is the same transform as above
    // (loadConfig() prefers it), cam1's intrinsics are in kCam1Calib.
    f << "# stereo rig: cam1 is " << fmt(o.stereo_baseline_m, 3) << " m to the right of cam0 (rectified)\n"
      << "num_of_cam: 2\ncam1_calib: " << kCam1Calib << '\n';
    for (const auto& [key, T] :
         {std::pair<const char*, Pose3>{"body_T_cam0", o.T_body_cam}, {"body_T_cam1", o.T_body_cam1()}}) {
      f << key << ": !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [" << matrixData(T.matrix()) << "]\n";
    }
  }
  f << "# IMU noise as simulated (continuous-time densities)\nacc_n: " << o.imu.accel_noise_density
    << "\ngyr_n: " << o.imu.gyro_noise_density << "\nacc_w: " << o.imu.accel_random_walk
    << "\ngyr_w: " << o.imu.gyro_random_walk << "\ng_norm: " << fmt(o.imu.gravity, 5) << "\ntd: " << fmt(o.time_offset_s)
    << "\nmax_cnt: 150\nmin_dist: 30\n\n"
    << "# The simulated detector's output is replayed; switch segmenter to oracle for ideal masks.\n"
    << "stagvio:\n  detector:\n    type: replay\n    replay: { file: mav0/stagvio/detections.csv }\n"
    << "  segmenter:\n    type: box\n    oracle: { instances_dir: mav0/cam0/instances }\n"
    << "  estimator: { type: sliding_window }\n";
}

}  // namespace

SimulationSummary writeSimulation(const SimulationOptions& options, const std::string& out_dir,
                                  const SimulationProgress& progress) {
  throwIfError(options.validate());
  const fs::path root(out_dir), mav0 = root / "mav0";
  std::error_code ec;
  for (const fs::path& d : {mav0 / "cam0" / "data", mav0 / "cam0" / "instances", mav0 / "imu0",
                            mav0 / "state_groundtruth_estimate0", mav0 / "stagvio"}) {
    fs::create_directories(d, ec);
    if (ec) throw IoError("cannot create " + d.string() + ": " + ec.message());
  }
  // cam1 only for a stereo rig; a stale one from an earlier stereo run into
  // the same folder goes, so that readers do not take the sequence for stereo.
  if (options.stereo) {
    for (const fs::path& d : {mav0 / "cam1" / "data", mav0 / "cam1" / "instances"}) {
      fs::create_directories(d, ec);
      if (ec) throw IoError("cannot create " + d.string() + ": " + ec.message());
    }
  } else {
    for (const fs::path& stale : {mav0 / "cam1", root / kCam1Calib}) {
      if (!fs::exists(stale)) continue;
      fs::remove_all(stale, ec);
      if (ec) throw IoError("cannot remove the stale " + stale.string() + ": " + ec.message());
    }
  }

  const Trajectory traj(options.trajectory);
  const Scene scene = buildScene(options.scene, traj);
  const std::uint64_t seed = options.scene.seed;
  SimulationSummary summary;

  // IMU and ground truth at the IMU rate.
  {
    ImuSimulator imu(options.imu, seed);
    std::ofstream fi = openOut(mav0 / "imu0" / "data.csv");
    std::ofstream fg = openOut(mav0 / "state_groundtruth_estimate0" / "data.csv");
    fi << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
          "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
    fg << kGroundTruthHeader;
    const auto n = static_cast<std::int64_t>(std::floor(options.scene.duration_s * options.imu.rate_hz + 1e-9));
    Eigen::Vector3d last_p = traj.at(0.0).p_world;
    for (std::int64_t k = 0; k <= n; ++k) {
      const double t = static_cast<double>(k) / options.imu.rate_hz;
      const Timestamp stamp = options.start_stamp + fromSeconds(t);
      const KinematicState s = traj.at(t);
      const ImuSample m = imu.measure(s, stamp);
      fi << stamp << ',' << fmt(m.gyro.x()) << ',' << fmt(m.gyro.y()) << ',' << fmt(m.gyro.z()) << ','
         << fmt(m.accel.x()) << ',' << fmt(m.accel.y()) << ',' << fmt(m.accel.z()) << '\n';
      writeGroundTruthRow(fg, stamp, s, imu.gyroBias(), imu.accelBias());
      summary.path_length_m += (s.p_world - last_p).norm();
      last_p = s.p_world;
      ++summary.imu_samples;
    }
    if (!fi || !fg) throw IoError("write failed under " + mav0.string());
  }

  // Wheel speeds (optional), their own noise stream: the other files do not
  // change. A stale file from an earlier run into the same folder goes.
  if (options.wheel_speed_sigma_mps == 0.0 && fs::exists(mav0 / "wheel0" / "data.csv")) {
    if (!fs::remove(mav0 / "wheel0" / "data.csv", ec) || ec) {
      throw IoError("cannot remove the stale " + (mav0 / "wheel0" / "data.csv").string() + ": " + ec.message());
    }
  }
  if (options.wheel_speed_sigma_mps > 0.0) {
    fs::create_directories(mav0 / "wheel0", ec);
    if (ec) throw IoError("cannot create " + (mav0 / "wheel0").string() + ": " + ec.message());
    Rng rng(seed, Rng::kWheel);
    std::ofstream fw = openOut(mav0 / "wheel0" / "data.csv");
    fw << "#timestamp [ns],speed [m s^-1]\n";
    const auto n = static_cast<std::int64_t>(std::floor(options.scene.duration_s * options.wheel_rate_hz + 1e-9));
    for (std::int64_t k = 0; k <= n; ++k) {
      const double t = static_cast<double>(k) / options.wheel_rate_hz;
      const double v = traj.at(t).v_world.norm();
      const double noise = options.wheel_speed_sigma_mps * rng.normal();
      const double speed = v < 1e-6 ? 0.0 : std::max(0.0, (v + noise) * (1.0 + options.wheel_scale_error));
      fw << options.start_stamp + fromSeconds(t) << ',' << fmt(speed) << '\n';
    }
    if (!fw) throw IoError("write failed under " + mav0.string());
  }

  // Camera frames.
  const Renderer renderer(options.camera, scene, traj, seed);
  const SimulatedDetector detector(options.detector, seed);
  std::ofstream fc = openOut(mav0 / "cam0" / "data.csv");
  std::ofstream fgc = openOut(mav0 / "stagvio" / "groundtruth_cam.csv");
  std::ofstream fb = openOut(mav0 / "stagvio" / "gt_boxes.csv");
  std::ofstream fd = openOut(mav0 / "stagvio" / "detections.csv");
  std::ofstream ff = openOut(mav0 / "stagvio" / "frames.csv");
  std::ofstream fc1;
  if (options.stereo) {
    fc1 = openOut(mav0 / "cam1" / "data.csv");
    fc1 << "#timestamp [ns],filename\n";
  }
  const Pose3 T_body_cam1 = options.T_body_cam1();
  fc << "#timestamp [ns],filename\n";
  fgc << kGroundTruthHeader;
  fb << "#timestamp [ns],object_id,class_id,x0 [px],y0 [px],x1 [px],y1 [px],amodal_x0 [px],amodal_y0 [px],"
        "amodal_x1 [px],amodal_y1 [px],visible_px,silhouette_px,occlusion\n";
  fd << detection::replayHeader();
  ff << "#timestamp [ns],dynamic_fraction,objects_in_view,detections\n";
  const int frames = static_cast<int>(std::floor(options.scene.duration_s * options.camera_rate_hz + 1e-9)) + 1;
  const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, 3};
  double render_ms = 0.0, frac_sum = 0.0;
  // Ground truth for the camera stamps needs the bias path; replay the IMU
  // simulator's bias walk to each frame's true time.
  ImuSimulator bias_replay(options.imu, seed);
  std::int64_t imu_k = 0;
  for (int i = 0; i < frames; ++i) {
    const double t = static_cast<double>(i) / options.camera_rate_hz;
    const Timestamp true_stamp = options.start_stamp + fromSeconds(t);
    const Timestamp stamp = true_stamp - fromSeconds(options.time_offset_s);
    const KinematicState s = traj.at(t);
    const Pose3 T_world_cam = s.T_world_body() * options.T_body_cam;
    const auto t0 = std::chrono::steady_clock::now();
    const RenderedFrame r = renderer.render(t, T_world_cam, static_cast<std::uint64_t>(i));
    render_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const Detections dets = detector.detect(static_cast<std::uint64_t>(i), r.objects, r.image.size());

    const std::string name = std::to_string(stamp) + ".png";
    const auto writeImages = [&](const char* cam, const RenderedFrame& frame) {
      if (!cv::imwrite((mav0 / cam / "data" / name).string(), frame.image, png) ||
          !cv::imwrite((mav0 / cam / "instances" / name).string(), frame.instance_ids, png)) {
        throw IoError("cannot write frame " + name + " of " + cam + " under " + mav0.string());
      }
    };
    if (options.write_images) writeImages("cam0", r);
    fc << stamp << ',' << name << '\n';
    // cam1 is rendered only for its images (detections are cam0's), on its own
    // noise stream so that cam0's images are the mono ones.
    if (options.stereo && options.write_images) {
      const auto t1 = std::chrono::steady_clock::now();
      writeImages("cam1", renderer.render(t, s.T_world_body() * T_body_cam1, static_cast<std::uint64_t>(i),
                                          Rng::kImageCam1));
      render_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    }
    if (options.stereo) fc1 << stamp << ',' << name << '\n';
    while (static_cast<double>(imu_k) / options.imu.rate_hz <= t + 1e-12) {
      bias_replay.measure(traj.at(static_cast<double>(imu_k) / options.imu.rate_hz), 0);
      ++imu_k;
    }
    writeGroundTruthRow(fgc, true_stamp, s, bias_replay.gyroBias(), bias_replay.accelBias());
    for (const ObjectVisibility& ov : r.objects) {
      const Box& v = ov.visible_box;
      const Box& a = ov.amodal_box;
      fb << stamp << ',' << ov.id << ',' << ov.class_id << ',' << fmt(v.left(), 1) << ',' << fmt(v.top(), 1) << ','
         << fmt(v.right(), 1) << ',' << fmt(v.bottom(), 1) << ',' << fmt(a.left(), 1) << ',' << fmt(a.top(), 1)
         << ',' << fmt(a.right(), 1) << ',' << fmt(a.bottom(), 1) << ',' << ov.visible_px << ','
         << ov.silhouette_px << ',' << fmt(ov.occlusion(), 4) << '\n';
    }
    detection::writeReplayLines(fd, stamp, dets);
    const double frac = r.dynamicFraction();
    ff << stamp << ',' << fmt(frac, 6) << ',' << r.objects.size() << ',' << dets.size() << '\n';
    frac_sum += frac;
    summary.dynamic_fraction_max = std::max(summary.dynamic_fraction_max, frac);
    summary.detections += static_cast<int>(dets.size());
    ++summary.frames;
    if (progress) progress(i, frames);
  }
  if (!fc || !fb || !fd || !ff || !fgc || (options.stereo && !fc1)) {
    throw IoError("write failed under " + mav0.string());
  }
  summary.dynamic_fraction_mean = frac_sum / frames;
  summary.render_ms_mean = render_ms / frames;

  writeSensorYamls(options, mav0);
  writeConfig(options, root / "config.yaml");
  if (options.stereo) writeCam1Calib(options, root / kCam1Calib);
  return summary;
}

}  // namespace stagvio::sim
