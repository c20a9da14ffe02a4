#include "stagvio/pipeline/config.hpp"

#include "stagvio/pipeline/options_reader.hpp"
#include "stagvio/pipeline/stage_registry.hpp"
#include "pipeline/builtin_stages.hpp"

#include <map>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <opencv2/core.hpp>
#include <array>
#include <set>
#include <sstream>

namespace stagvio {


namespace {

// Every stage's YAML name and the Config field holding its type.
const std::pair<const char*, std::string Config::*> kStageTypes[] = {
    {"detector", &Config::detector_type},         {"prompt_tracker", &Config::prompt_tracker_type},
    {"segmenter", &Config::segmenter_type},       {"mask_refiner", &Config::mask_refiner_type},
    {"feature_tracker", &Config::feature_tracker_type}, {"redistributor", &Config::redistributor_type},
    {"estimator", &Config::estimator_type}};


/// A field error of an options struct ("Owner.field: must be ...") as the
/// field and the rest; false for another message.
bool splitFieldError(const Status& st, const std::string& owner, std::string* field, std::string* what) {
  const std::string& m = st.message();
  const std::string prefix = owner + ".";
  const auto colon = m.find(": ");
  if (m.compare(0, prefix.size(), prefix) != 0 || colon == std::string::npos) return false;
  *field = m.substr(prefix.size(), colon - prefix.size());
  *what = m.substr(colon + 2);
  return true;
}

/// An invalid camera is reported at the YAML key it came from
/// (`projection_parameters.fx`, not CameraOptions.fx).
void checkCamera(OptionsReader& r, const CameraOptions& cam) {
  const Status st = cam.validate();
  if (st.ok()) return;
  std::string field, what;
  if (!splitFieldError(st, "CameraOptions", &field, &what)) r.fail("model_type", st.message());
  const bool kb = cam.model_type == "KANNALA_BRANDT";
  static const std::map<std::string, std::pair<const char*, const char*>> kPinhole = {
      {"fx", {"projection_parameters", "fx"}},    {"fy", {"projection_parameters", "fy"}},
      {"cx", {"projection_parameters", "cx"}},    {"cy", {"projection_parameters", "cy"}},
      {"distortion[0]", {"distortion_parameters", "k1"}}, {"distortion[1]", {"distortion_parameters", "k2"}},
      {"distortion[2]", {"distortion_parameters", "p1"}}, {"distortion[3]", {"distortion_parameters", "p2"}}};
  static const std::map<std::string, std::pair<const char*, const char*>> kKannalaBrandt = {
      {"fx", {"projection_parameters", "mu"}},    {"fy", {"projection_parameters", "mv"}},
      {"cx", {"projection_parameters", "u0"}},    {"cy", {"projection_parameters", "v0"}},
      {"distortion[0]", {"projection_parameters", "k2"}}, {"distortion[1]", {"projection_parameters", "k3"}},
      {"distortion[2]", {"projection_parameters", "k4"}}, {"distortion[3]", {"projection_parameters", "k5"}}};
  const auto& keys = kb ? kKannalaBrandt : kPinhole;
  const auto it = keys.find(field);
  if (it == keys.end()) r.fail(field, what);  // model_type, image_width, image_height: top-level keys
  r.child(it->second.first).fail(it->second.second, what);
}

void readCameraIntrinsics(OptionsReader& r, CameraOptions* cam) {
  // A camera is all or nothing: once any camera key is given, a missing image
  // size or projection parameter is an error (the defaults, VIODE's, made a
  // 640x400 sequence's ATE 0.06 -> 0.39 m without a word). A file without
  // any camera key (stage selection only) keeps the defaults.
  const bool camera_given = r.has("model_type") || r.has("image_width") || r.has("image_height") ||
                            r.has("projection_parameters") || r.has("distortion_parameters");
  if (camera_given) {
    for (const char* k : {"image_width", "image_height", "projection_parameters"}) {
      if (!r.has(k)) r.fail(k, "missing: a camera needs image_width, image_height and projection_parameters");
    }
  }
  r.readString("model_type", &cam->model_type);
  r.readInt("image_width", &cam->image_width);
  r.readInt("image_height", &cam->image_height);
  if (cam->model_type == "PINHOLE") {
    OptionsReader d = r.child("distortion_parameters");
    // All or nothing too: a missing k1 read as 0 without a word.
    if (r.has("distortion_parameters")) {
      for (const char* k : {"k1", "k2", "p1", "p2"}) {
        if (!d.has(k)) d.fail(k, "missing: distortion_parameters needs k1, k2, p1 and p2 (0 where the lens has none)");
      }
    }
    d.readDouble("k1", &cam->distortion[0]);
    d.readDouble("k2", &cam->distortion[1]);
    d.readDouble("p1", &cam->distortion[2]);
    d.readDouble("p2", &cam->distortion[3]);
    d.finish();  // k3 (OpenCV's radtan) or a typo would be dropped
    OptionsReader p = r.child("projection_parameters");
    for (const char* k : {"fx", "fy", "cx", "cy"}) {
      if (camera_given && !p.has(k)) p.fail(k, "missing: projection_parameters needs fx, fy, cx and cy");
    }
    p.readDouble("fx", &cam->fx);
    p.readDouble("fy", &cam->fy);
    p.readDouble("cx", &cam->cx);
    p.readDouble("cy", &cam->cy);
    p.finish();
  } else if (cam->model_type == "KANNALA_BRANDT") {
    // VINS (camodocs) names: theta_d = theta + k2 theta^3 + k3 theta^5 + ...
    OptionsReader p = r.child("projection_parameters");
    for (const char* k : {"mu", "mv", "u0", "v0"}) {
      if (camera_given && !p.has(k)) p.fail(k, "missing: KANNALA_BRANDT projection_parameters need mu, mv, u0, v0");
    }
    p.readDouble("k2", &cam->distortion[0]);
    p.readDouble("k3", &cam->distortion[1]);
    p.readDouble("k4", &cam->distortion[2]);
    p.readDouble("k5", &cam->distortion[3]);
    p.readDouble("mu", &cam->fx);
    p.readDouble("mv", &cam->fy);
    p.readDouble("u0", &cam->cx);
    p.readDouble("v0", &cam->cy);
  } else {
    r.fail("model_type", "expected PINHOLE or KANNALA_BRANDT, got '" + cam->model_type + "'");
  }
  checkCamera(r, *cam);
}


// A VINS-Fusion camera file (`cam0_calib: cam0_pinhole.yaml`), relative to
// the config's folder. `required`: the file must give a whole camera (a file
// without any camera key would otherwise leave the defaults in place).
std::string readCameraFile(OptionsReader& top, const char* key, const std::string& base_dir, bool required,
                           CameraOptions* cam) {
  std::string calib;
  top.readString(key, &calib);
  const std::string calib_path = (!calib.empty() && calib[0] == '/') ? calib : base_dir + "/" + calib;
  cv::FileStorage cfs;
  try {
    cfs = openConfigYaml(calib_path, false, calib_path);
  } catch (const ConfigError& e) {
    top.fail(key, e.what());  // the config and its key, then the camera file's own message
  }
  OptionsReader cr(cfs.root(), "", calib_path);
  if (required && !cr.has("image_width") && !cr.has("image_height") && !cr.has("projection_parameters")) {
    cr.fail("projection_parameters", std::string("missing: the camera file of '") + key +
                                         "' needs image_width, image_height and projection_parameters");
  }
  readCameraIntrinsics(cr, cam);
  return calib_path;
}

// VINS-Mono / VINS-Fusion keys stagvio does not read (a near miss of one of
// these is not reported as a typo).
const std::vector<std::string> kOtherVinsKeys = {
    "camera_name", "imu_topic", "image_topic", "image0_topic", "image1_topic", "output_path", "freq", "show_track",
    "fisheye", "fisheye_mask", "imu", "use_imu", "rolling_shutter", "rolling_shutter_tr", "max_solver_time",
    "max_num_iterations", "keyframe_parallax", "save_image", "visualize_imu_forward", "visualize_camera_size",
    "loop_closure", "load_previous_pose_graph", "fast_relocalization", "pose_graph_save_path",
    "pose_graph_result_path", "skip_cnt", "skip_dis", "multiple_thread", "flow_back", "show_TMI",
    "ex_calib_result_path", "model_type", "image_width", "image_height", "distortion_parameters",
    "projection_parameters", "body_T_cam0", "body_T_cam1", "num_of_cam", "cam0_calib", "cam1_calib"};

// Any camera key at the top level: a calibration file, not a stage-only one.
bool cameraGiven(const OptionsReader& top) {
  for (const char* k : {"model_type", "image_width", "image_height", "projection_parameters", "cam0_calib"})
    if (top.has(k)) return true;
  return false;
}

// A camera this far from the IMU is a unit or sign mistake, not a rig.
constexpr double kMaxLeverArmM = 10.0;

void checkLeverArm(OptionsReader& top, const char* key, const Eigen::Vector3d& t) {
  if (t.allFinite() && t.norm() <= kMaxLeverArmM) return;
  std::ostringstream os;
  os << "a camera-IMU lever arm of " << t.norm() << " m (" << t.transpose() << ") is beyond " << kMaxLeverArmM
     << " m: check the unit (metres) and the transform's direction (camera to body)";
  top.fail(key, os.str());
}

// A 4x4 camera-to-body transform (`body_T_cam0`); false when absent.
bool readBodyTransform(OptionsReader& top, const char* key, Pose3* out) {
  cv::Mat m;
  if (!top.readMatrix(key, 4, 4, &m)) return false;
  Eigen::Matrix4d T;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) T(i, j) = m.at<double>(i, j);
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if (!T.allFinite() || !T.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9) ||
      std::abs(R.determinant() - 1.0) > 1e-3 || !(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-3)) {
    top.fail(key, "is not a rigid transform (rotation block and bottom row 0 0 0 1)");
  }
  checkLeverArm(top, key, T.topRightCorner<3, 1>());
  *out = Pose3::fromMatrix(T);
  return true;
}

// VINS-Fusion's stereo keys: num_of_cam (1 or 2, absent = 1), cam1_calib and
// body_T_cam1. VINS-Fusion's own mono configs keep cam1_calib (and
// image1_topic) next to num_of_cam: 1, so with one camera those are ignored;
// a body_T_cam1 there is an error (a stereo rig that says it is mono).
void readSecondCamera(OptionsReader& top, const std::string& base_dir, Config* c) {
  int num_of_cam = 1;
  top.readInt("num_of_cam", &num_of_cam);
  if (num_of_cam != 1 && num_of_cam != 2) {
    top.fail("num_of_cam", "expected 1 (mono) or 2 (stereo), got " + std::to_string(num_of_cam));
  }
  if (num_of_cam == 1) {
    if (top.given("body_T_cam1")) {
      top.fail("body_T_cam1", "given but num_of_cam is 1 (set num_of_cam: 2 for a stereo rig, or remove it)");
    }
    return;
  }
  if (!top.has("cam1_calib")) {
    top.fail("cam1_calib", "missing: num_of_cam: 2 needs cam1's intrinsics (a camera file, relative to this one)");
  }
  if (!top.has("body_T_cam1")) {
    top.fail("body_T_cam1", "missing: num_of_cam: 2 needs cam1's camera-to-body transform (4x4 !!opencv-matrix)");
  }
  SecondCameraConfig cam1;
  c->calibration_files.push_back(readCameraFile(top, "cam1_calib", base_dir, true, &cam1.camera));
  readBodyTransform(top, "body_T_cam1", &cam1.T_body_cam);
  c->cam1 = std::move(cam1);
}

std::string directoryOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

Config parseRoot(const cv::FileNode& root, const std::string& source, const std::string& base_dir) {
  Config c;
  c.source_path = source;
  OptionsReader top(root, "", source);  // VINS keys: lenient, unknown ones ignored
  top.setBaseDir(base_dir);

  // Intrinsics: inline (VINS-Mono) or in a separate file (VINS-Fusion).
  if (top.has("cam0_calib")) {
    c.calibration_files.push_back(readCameraFile(top, "cam0_calib", base_dir, false, &c.camera));
  } else {
    readCameraIntrinsics(top, &c.camera);
    if (c.camera.model_type == "PINHOLE" && cameraGiven(top) && !top.has("distortion_parameters")) {
      c.warnings.push_back("the distortion is not given (distortion_parameters): none is used (k1 = k2 = p1 = p2 = 0)");
    }
  }

  // Extrinsics, camera-to-body.
  cv::Mat m;
  if (readBodyTransform(top, "body_T_cam0", &c.T_body_cam)) {
    // Both forms may be given (stagvio sim writes both), but they must agree.
    Eigen::Matrix3d R = c.T_body_cam.rotationMatrix();
    Eigen::Vector3d t = c.T_body_cam.translation();
    if (top.readMatrix("extrinsicRotation", 3, 3, &m)) {
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R(i, j) = m.at<double>(i, j);
    }
    if (top.readMatrix("extrinsicTranslation", 3, 1, &m)) {
      for (int i = 0; i < 3; ++i) t(i) = m.at<double>(i, 0);
    }
    if (!R.isApprox(c.T_body_cam.rotationMatrix(), 1e-6)) {
      top.fail("extrinsicRotation", "differs from body_T_cam0's rotation: two extrinsics of one camera; keep one");
    }
    if ((t - c.T_body_cam.translation()).norm() > 1e-6) {
      top.fail("extrinsicTranslation", "differs from body_T_cam0's translation: two extrinsics of one camera; keep one");
    }
  } else {
    const bool has_R = top.given("extrinsicRotation"), has_t = top.given("extrinsicTranslation");
    if (has_R != has_t) {
      top.fail(has_R ? "extrinsicTranslation" : "extrinsicRotation",
               "missing: the extrinsic needs both extrinsicRotation and extrinsicTranslation (or body_T_cam0)");
    }
    if (!has_R && cameraGiven(top)) {
      c.warnings.push_back("the camera-IMU extrinsic is not given (body_T_cam0, or extrinsicRotation and "
                           "extrinsicTranslation): identity is used");
    }
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    if (top.readMatrix("extrinsicRotation", 3, 3, &m)) {
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R(i, j) = m.at<double>(i, j);
    }
    if (top.readMatrix("extrinsicTranslation", 3, 1, &m)) {
      for (int i = 0; i < 3; ++i) t(i) = m.at<double>(i, 0);
    }
    if (!R.allFinite() || std::abs(R.determinant() - 1.0) > 1e-3 ||
        !(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-3)) {
      top.fail("extrinsicRotation", "is not a rotation matrix");
    }
    checkLeverArm(top, "extrinsicTranslation", t);
    c.T_body_cam = Pose3(R, t);
  }
  readSecondCamera(top, base_dir, &c);

  {
    // The IMU noise: all or nothing. Some of it missing is a mistake; none
    // of it (a detection-only config) keeps the defaults, said aloud.
    std::vector<std::string> missing;
    for (const char* k : {"acc_n", "gyr_n", "acc_w", "gyr_w", "g_norm"})
      if (!top.given(k)) missing.push_back(k);
    if (!missing.empty() && missing.size() < 5) {
      std::string list;
      for (const std::string& k : missing) list += (list.empty() ? "" : ", ") + k;
      top.fail(missing.front(), "missing: the IMU noise needs acc_n, gyr_n, acc_w, gyr_w and g_norm (missing: " +
                                    list + ")");
    }
    if (missing.size() == 5 && cameraGiven(top)) {
      std::ostringstream os;
      os << "the IMU noise is not given (acc_n, gyr_n, acc_w, gyr_w, g_norm): the defaults " << c.imu.acc_n << ", "
         << c.imu.gyr_n << ", " << c.imu.acc_w << ", " << c.imu.gyr_w << ", " << c.imu.g_norm << " are used";
      c.warnings.push_back(os.str());
    }
  }
  top.readDouble("acc_n", &c.imu.acc_n);
  top.readDouble("gyr_n", &c.imu.gyr_n);
  top.readDouble("acc_w", &c.imu.acc_w);
  top.readDouble("gyr_w", &c.imu.gyr_w);
  top.readDouble("g_norm", &c.imu.g_norm);
  if (const Status st = c.imu.validate(); !st.ok()) {
    // The VINS keys are the fields' names.
    std::string field, what;
    if (splitFieldError(st, "ImuNoiseOptions", &field, &what)) top.fail(field, what);
    top.fail("acc_n", st.message());
  }
  c.strapdown_estimator.gravity = c.imu.g_norm;
  double td_s = 0.0;
  top.readDouble("td", &td_s);
  c.td = fromSeconds(td_s);
  // The same VINS keys drive the sliding-window back-end's calibration
  // (the stagvio section, read later, overrides): estimate_extrinsic 0 keeps
  // the extrinsic fixed, 1 and 2 refine it online (2, VINS's calibration from
  // scratch, is not implemented: refined from the configured value).
  c.sliding_window_estimator.td_s = td_s;
  int vins_estimate = -1;
  top.readInt("estimate_extrinsic", &vins_estimate);
  if (vins_estimate >= 0) c.sliding_window_estimator.estimate_extrinsic = vins_estimate != 0;
  vins_estimate = -1;
  top.readInt("estimate_td", &vins_estimate);
  if (vins_estimate >= 0) c.sliding_window_estimator.estimate_td = vins_estimate != 0;
  top.readInt("max_cnt", &c.vins_redistributor.max_features);
  top.readDouble("min_dist", &c.vins_redistributor.min_distance_px);
  // N_max is the same budget for both redistributors; D_min keeps the
  // paper's own default (VINS's min_dist plays a different role).
  c.anms_redistributor.max_features = c.vins_redistributor.max_features;
  top.readBool("equalize", &c.klt_feature_tracker.clahe);
  top.readDouble("F_threshold", &c.klt_feature_tracker.ransac_threshold_px);

  // The stagvio section: strict.
  OptionsReader s = top.child("stagvio");
  // Every stage: its type, then the map of every registered type of it
  // (stage_registry.hpp; the readers are beside the factories).
  const StageRegistry& registry = StageRegistry::instance();
  for (const auto& [stage, type] : kStageTypes) {
    OptionsReader r = s.child(stage);
    r.readString("type", &(c.*type));
    registry.readOptions(stage, r, &c);
    r.finish();
  }
  {
    OptionsReader r = s.child("pipeline");
    r.read(&c.pipeline);
    r.finish();
  }
  {
    OptionsReader r = s.child("stereo");
    r.read(&c.stereo);
    r.finish();
  }
  s.ignore("rosbag");  // owned by the ROS bag reader: stagvio::dataset::rosbagOptions
  s.finish();
  // The VINS level is lenient (other VINS tools' keys pass), but a key that
  // looks like a typo of a known one is said.
  for (const auto& [key, known] : top.nearMisses(kOtherVinsKeys)) {
    c.warnings.push_back("unknown key '" + key + "' ignored; did you mean '" + known + "'?");
  }

  // Described options name their YAML key ("stagvio.<...>: must be ..."):
  // reported like the reader's errors.
  if (Status st = c.validate(); !st.ok()) {
    const std::string& msg = st.message();
    const auto colon = msg.find(": ");
    if (msg.compare(0, 8, "stagvio.") == 0 && colon != std::string::npos) {
      throw ConfigError(source + ": key '" + msg.substr(0, colon) + "': " + msg.substr(colon + 2));
    }
    throw ConfigError(source + ": " + msg);
  }
  return c;
}

}  // namespace

Status Config::validate() const {
  for (const Status& s : {camera.validate(), imu.validate()}) {
    if (!s.ok()) return s;
  }
  if (Status s = StageRegistry::instance().validate(*this); !s.ok()) return s;
  if (Status s = pipeline.validate(); !s.ok()) return s;
  if (!T_body_cam.allFinite()) return Status::InvalidArgument("Config.T_body_cam: must be finite");
  if (cam1) {
    if (Status s = cam1->camera.validate(); !s.ok()) {
      return Status::InvalidArgument("cam1 (cam1_calib): " + s.message());
    }
    if (!cam1->T_body_cam.allFinite()) {
      return Status::InvalidArgument("Config.cam1.T_body_cam (body_T_cam1): must be finite");
    }
    const double baseline = (T_body_cam.inverse() * cam1->T_body_cam).translation().norm();
    if (!(baseline >= SecondCameraConfig::kMinBaselineM)) {
      std::ostringstream os;
      os << "body_T_cam0, body_T_cam1: the baseline between cam0 and cam1 is " << baseline
         << " m, must be at least 0.001 m (a stereo rig without a baseline observes no depth)";
      return Status::InvalidArgument(os.str());
    }
  }
  if (Status s = stereo.validate(); !s.ok()) return s;
  return Status::Ok();
}

void Config::throwWrongOptionsType(const std::string& key) {
  throw InvalidArgumentError("Config.stage_options['" + key + "']: holds another options type than requested");
}

std::vector<OptionsKeyInfo> describeConfig(const Config& config) {
  const StageRegistry& registry = StageRegistry::instance();
  std::vector<OptionsKeyInfo> out;
  for (const auto& [stage, type] : kStageTypes) {
    std::string names;
    for (const std::string& t : registry.types(stage)) names += (names.empty() ? "" : "|") + t;
    out.push_back({std::string("stagvio.") + stage + ".type", "one of " + names, config.*type,
                   std::string("the ") + stage + " stage's type"});
    for (OptionsKeyInfo& k : registry.describe(stage, config)) out.push_back(std::move(k));
  }
  out.push_back({"stagvio.pipeline", "map", "", "the pipeline's own options"});
  for (OptionsKeyInfo& k : describeOptions(config.pipeline, "stagvio.pipeline")) out.push_back(std::move(k));
  out.push_back({"stagvio.stereo", "map", "", "the left-right matcher of a stereo rig (num_of_cam: 2)"});
  for (OptionsKeyInfo& k : describeOptions(config.stereo, "stagvio.stereo")) out.push_back(std::move(k));
  out.push_back({"stagvio.rosbag", "map", "", "ROS bag input, read by stagvio::dataset::rosbagOptions"});
  return out;
}

Config loadConfig(const std::string& path) {
  cv::FileStorage fs = openConfigYaml(path, false, path);
  Config c = parseRoot(fs.root(), path, directoryOf(path));
  std::ifstream in(path, std::ios::binary);
  c.source_yaml.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return c;
}

Config parseConfig(const std::string& yaml, const std::string& source_name) {
  cv::FileStorage fs = openConfigYaml(yaml, true, source_name);
  Config c = parseRoot(fs.root(), source_name, ".");
  c.source_yaml = yaml;
  return c;
}

}  // namespace stagvio
