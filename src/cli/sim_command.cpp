// `stagvio sim`: writes a simulated dynamic-scene sequence (EuRoC layout).

#include <cstring>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli_util.hpp"
#include "commands.hpp"
#include "stagvio/sim/simulation.hpp"

namespace stagvio::cli {

namespace {

namespace fs = std::filesystem;

struct SimArgs {
  std::string env = "day";
  std::string level = "mid";
  std::string motion = "drive";
  std::vector<std::string> scenarios;
  bool launch_given = false;  // --still/--launch passed: the flight keeps them
  std::string out;
  sim::SimulationOptions options;
  std::uint64_t seed = 1;
  int width = 752, height = 480;
  bool quiet = false;
};

std::uintmax_t folderBytes(const fs::path& dir) {
  std::uintmax_t n = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (it->is_regular_file(ec)) n += it->file_size(ec);
  }
  return n;
}

// A file `stagvio sim` writes, relative to its output folder.
bool isSimFile(const fs::path& rel) {
  const std::string r = rel.generic_string();
  static const char* const kFiles[] = {"config.yaml", "cam1_pinhole.yaml", "mav0/imu0/data.csv", "mav0/imu0/sensor.yaml",
                                       "mav0/state_groundtruth_estimate0/data.csv", "mav0/wheel0/data.csv",
                                       "mav0/stagvio/detections.csv", "mav0/stagvio/frames.csv",
                                       "mav0/stagvio/groundtruth_cam.csv", "mav0/stagvio/gt_boxes.csv"};
  for (const char* f : kFiles) {
    if (r == f) return true;
  }
  for (const char* cam : {"mav0/cam0/", "mav0/cam1/"}) {
    if (r.rfind(cam, 0) != 0) continue;
    const std::string tail = r.substr(std::strlen(cam));
    if (tail == "data.csv" || tail == "sensor.yaml") return true;
    for (const char* dir : {"data/", "instances/"}) {
      if (tail.rfind(dir, 0) == 0) return isStampPng(tail.substr(std::strlen(dir)));
    }
  }
  return false;
}

// --out is replaced as a whole, so it must be new, empty or an earlier
// `stagvio sim` sequence (config.yaml and mav0/ with mav0/stagvio/frames.csv);
// a recorded dataset or any other folder is refused, never overwritten.
void checkSimOut(const std::string& out) {
  checkOutputDir("--out", out);
  const fs::path d = datasetContaining(out);
  std::error_code ec;
  const fs::path self = fs::weakly_canonical(fs::absolute(out), ec);
  if (!d.empty() && d != self) {
    throw IoError("--out: " + out + " is inside the dataset " + d.string() + "; write the sequence elsewhere");
  }
  if (!fs::is_directory(out, ec) || fs::is_empty(out, ec)) return;
  // Every file must be one `stagvio sim` writes: a user's note anywhere in
  // the tree would go with the folder.
  const bool earlier_sim = fs::is_regular_file(fs::path(out) / "mav0" / "stagvio" / "frames.csv", ec);
  std::string other;
  for (auto it = fs::recursive_directory_iterator(out, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const fs::path rel = it->path().lexically_relative(out);
    if (it->is_directory(ec) && !it->is_symlink(ec)) continue;
    if (!it->is_regular_file(ec) || it->is_symlink(ec) || !isSimFile(rel)) {
      other = rel.string();
      break;
    }
  }
  if (!earlier_sim || !other.empty()) {
    throw IoError("--out: " + out + " is not empty and is not an earlier `stagvio sim` sequence" +
                  (other.empty() ? std::string(" (a dataset not written by it)") : " (it holds " + other + ")") +
                  "; it would be replaced as a whole: choose a new or empty folder");
  }
}

int runSim(SimArgs& a) {
  sim::SimulationOptions& o = a.options;
  if (!sim::parseEnvironment(a.env, &o.scene.environment)) {
    throw InvalidArgumentError("--env must be day, night or parking (got '" + a.env + "')");
  }
  if (!sim::parseDynamicLevel(a.level, &o.scene.level)) {
    throw InvalidArgumentError("--level must be none, low, mid or high (got '" + a.level + "')");
  }
  if (!sim::parseMotion(a.motion, &o.trajectory.motion)) {
    throw InvalidArgumentError("--motion must be drive or flight (got '" + a.motion + "')");
  }
  if (o.trajectory.motion == sim::Motion::kFlight) {
    // Slower loop (mean ~3 m/s, 1..5 m/s) and a take-off from rest unless told otherwise.
    o.trajectory.lap_time_s = 85.0;
    if (!a.launch_given) {
      o.trajectory.still_s = 1.0;
      o.trajectory.launch_s = 3.0;
    }
  }
  for (const std::string& name : a.scenarios) {
    sim::Scenario sc;
    if (!sim::parseScenario(name, &sc)) {
      throw InvalidArgumentError("--scenario must be close_pass, departure, follow or cross_traffic (got '" + name +
                                 "')");
    }
    o.scene.scenarios.push_back(sc);
  }
  o.scene.seed = a.seed;
  // Resolution: keep the field of view, scale the intrinsics.
  const double sx = static_cast<double>(a.width) / o.camera.image_width;
  const double sy = static_cast<double>(a.height) / o.camera.image_height;
  o.camera.image_width = a.width;
  o.camera.image_height = a.height;
  o.camera.fx *= sx;
  o.camera.cx *= sx;
  o.camera.fy *= sy;
  o.camera.cy *= sy;
  throwIfError(o.validate());

  checkSimOut(a.out);
  {
    std::error_code ec;
    const fs::path parent = fs::weakly_canonical(fs::absolute(a.out), ec).parent_path();
    if (!ec && fs::is_directory(parent, ec)) sweepStalePartials(parent);
  }
  // Written beside --out and swapped in whole: a failed or interrupted run
  // keeps the earlier sequence, and old images never mix with new ones.
  StagedFolder staged(a.out);
  const InterruptGuard interrupt_guard;
  std::uintmax_t bytes_at_first = 0;
  const auto progress = [&](int i, int n) {
    throwIfInterrupted();
    // The disk check, from what the first frames took (the IMU files are written before them).
    constexpr int kProbe = 4;
    if (i == 0) bytes_at_first = folderBytes(staged.path());
    if (i == kProbe && n > kProbe + 1) {
      const std::uintmax_t now = folderBytes(staged.path());
      const double need = static_cast<double>(now - bytes_at_first) / kProbe * (n - kProbe - 1);
      std::error_code ec;
      const fs::space_info sp = fs::space(staged.path(), ec);
      if (!ec && need > static_cast<double>(sp.available)) {
        std::ostringstream os;
        os << std::setprecision(3) << "--out: the sequence needs about " << (now + need) / (1 << 30)
           << " GiB (measured on its first frames) and " << static_cast<double>(sp.available + now) / (1 << 30)
           << " GiB are free there; shorten --duration, lower --rate or the resolution, or pass --no-images";
        throw IoError(os.str());
      }
    }
    if (!a.quiet && (i % 50 == 0 || i + 1 == n)) std::cerr << "\rstagvio sim: frame " << i + 1 << '/' << n << std::flush;
  };
  sim::SimulationSummary s;
  try {
    s = sim::writeSimulation(o, staged.path().string(), progress);
  } catch (const IoError& e) {
    // Name --out, not the hidden folder it is staged in, and say why when it is a full disk.
    std::string what = e.what();
    const std::string tmp = staged.path().string();
    for (auto at = what.find(tmp); at != std::string::npos; at = what.find(tmp, at)) what.replace(at, tmp.size(), a.out);
    std::error_code ec;
    const fs::space_info sp = fs::space(staged.path(), ec);
    if (!ec && sp.available < (1u << 20)) what += " (the disk is full)";
    throw IoError(what);
  }
  staged.commit();
  if (!a.quiet) std::cerr << '\n';
  std::cout << std::fixed << std::setprecision(3) << "stagvio sim: wrote " << a.out << ": env=" << a.env
            << " level=" << a.level;
  for (const std::string& name : a.scenarios) std::cout << (&name == &a.scenarios.front() ? " scenario=" : ",") << name;
  std::cout << " seed=" << a.seed << " frames=" << s.frames << " imu=" << s.imu_samples
            << " path=" << std::setprecision(1) << s.path_length_m << " m"
            << " dynamic_fraction mean=" << std::setprecision(3) << s.dynamic_fraction_mean
            << " max=" << s.dynamic_fraction_max << " detections=" << s.detections << std::setprecision(1)
            << " render_ms/frame=" << s.render_ms_mean
            << (o.trajectory.motion == sim::Motion::kFlight ? " motion=flight" : "");
  if (o.stereo) std::cout << std::setprecision(3) << " stereo=" << o.stereo_baseline_m;
  std::cout << '\n';
  return 0;
}

}  // namespace

void registerSimCommand(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<SimArgs>();
  sim::SimulationOptions& o = a->options;
  CLI::App* cmd = app.add_subcommand("sim", "Generate a simulated dynamic-scene sequence with ground truth (EuRoC layout)");
  cmd->add_option("--env", a->env, "Environment: day, night or parking")->capture_default_str();
  cmd->add_option("--level", a->level, "Dynamic level: none, low, mid or high")->capture_default_str();
  cmd->add_option("--scenario", a->scenarios,
                  "Dynamic-scene mechanisms on top of the level, comma-separated: close_pass (a bus and a truck "
                  "cross close ahead), departure (a standing queue drives off), follow (vehicles keep the camera's "
                  "pace), cross_traffic (cars cross at an intersection ahead); docs/simulator.md, \"Scenarios\"")
      ->delimiter(',');
  cmd->add_option("--duration", o.scene.duration_s, "Duration, s")->check(finiteRange(0.05, 3600.0))->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed: the output is a pure function of the options and the seed")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output folder: new, empty or an earlier stagvio sim sequence, which is replaced as a whole "
                  "once the new one is complete (a failed or interrupted run keeps it)")->required();
  cmd->add_option("--motion", a->motion,
                  "drive: a car around the block; flight: a VIODE-like multirotor flight over the same road and "
                  "traffic (altitude 2-10 m, yaw turns, 1-5 m/s, +-2 m/s^2; takes off from rest: --still 1 "
                  "--launch 3 unless given)")
      ->capture_default_str();
  cmd->add_option("--still", o.trajectory.still_s,
                  "Seconds at rest at the start pose before driving (a still start for initialization); "
                  "needs --launch > 0")
      ->check(finiteNumber())
      ->capture_default_str()
      ->each([a](const std::string&) { a->launch_given = true; });
  cmd->add_option("--launch", o.trajectory.launch_s,
                  "Seconds of smooth acceleration from rest to the drive's speed (0 = already moving at t = 0)")
      ->check(finiteNumber())
      ->capture_default_str()
      ->each([a](const std::string&) { a->launch_given = true; });
  cmd->add_option("--rate", o.camera_rate_hz, "Camera rate, Hz")->check(finiteRange(1.0, 200.0))->capture_default_str();
  cmd->add_option("--imu-rate", o.imu.rate_hz, "IMU rate, Hz")->check(finiteRange(10.0, 10000.0))->capture_default_str();
  cmd->add_option("--width", a->width, "Image width, px (intrinsics scale with it)")->check(CLI::Range(32, 4096))
      ->capture_default_str();
  cmd->add_option("--height", a->height, "Image height, px")->check(CLI::Range(32, 4096))->capture_default_str();
  cmd->add_option("--gyro-noise", o.imu.gyro_noise_density, "Gyro white noise, rad/s/sqrt(Hz)")->check(finiteNumber())->capture_default_str();
  cmd->add_option("--gyro-walk", o.imu.gyro_random_walk, "Gyro bias random walk, rad/s^2/sqrt(Hz)")->check(finiteNumber())->capture_default_str();
  cmd->add_option("--accel-noise", o.imu.accel_noise_density, "Accel white noise, m/s^2/sqrt(Hz)")->check(finiteNumber())->capture_default_str();
  cmd->add_option("--accel-walk", o.imu.accel_random_walk, "Accel bias random walk, m/s^3/sqrt(Hz)")->check(finiteNumber())->capture_default_str();
  cmd->add_option("--time-offset", o.time_offset_s, "Camera-IMU time offset td, s (t_imu = t_cam + td)")
      ->check(finiteNumber())->capture_default_str();
  cmd->add_option("--det-center-jitter", o.detector.center_jitter, "Detector centre noise, box heights")
      ->check(finiteNumber())->capture_default_str();
  cmd->add_option("--det-size-jitter", o.detector.size_jitter, "Detector log-size noise")->check(finiteNumber())->capture_default_str();
  cmd->add_option("--det-miss-rate", o.detector.miss_rate, "Detector miss rate without occlusion")->check(finiteNumber())->capture_default_str();
  cmd->add_option("--det-occlusion-start", o.detector.occlusion_miss_start, "Occlusion where misses start to rise")
      ->check(finiteNumber())->capture_default_str();
  cmd->add_option("--det-occlusion-full", o.detector.occlusion_miss_full, "Occlusion where everything is missed")
      ->check(finiteNumber())->capture_default_str();
  cmd->add_option("--det-false-positives", o.detector.false_positives_per_frame, "False positives per frame (mean)")
      ->check(finiteNumber())->capture_default_str();
  cmd->add_option("--det-duplicates", o.detector.duplicate_rate, "Duplicate-box rate")->check(finiteNumber())->capture_default_str();
  cmd->add_option("--wheel-sigma", o.wheel_speed_sigma_mps,
                  "Wheel odometry (drive only): > 0 writes mav0/wheel0/data.csv, speed noise std, m/s")
      ->check(finiteRange(0.0, 10.0))->capture_default_str();
  cmd->add_option("--wheel-rate", o.wheel_rate_hz, "Wheel odometry rate, Hz")->check(finiteRange(1.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--wheel-scale-error", o.wheel_scale_error, "Wheel odometry scale error (tyre radius), e.g. 0.01")
      ->check(finiteRange(-0.19, 0.19))->capture_default_str();
  cmd->add_flag("--no-images", [a](std::int64_t) { a->options.write_images = false; },
                "Skip writing images (ground truth, IMU and detections only)");
  CLI::Option* stereo = cmd->add_flag("--stereo", o.stereo,
                                      "Also write a right camera mav0/cam1 (rectified stereo pair with cam0; "
                                      "detections stay cam0's)");
  cmd->add_option("--stereo-baseline", o.stereo_baseline_m, "Stereo baseline, m, in (0, 2] (needs --stereo)")
      ->check(finiteNumber())
      ->capture_default_str()
      ->needs(stereo);
  cmd->add_flag("--quiet", a->quiet, "No progress output");
  cmd->callback([a, exit_code] { *exit_code = runSim(*a); });
}

}  // namespace stagvio::cli
