#include "stagvio/config.hpp"

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <array>
#include <set>
#include <sstream>

namespace stagvio {

namespace {

// Reads typed values out of one cv::FileNode map, remembering which keys were
// used so that `finish()` can reject typos in the strict (stagvio) sections.
class MapReader {
 public:
  MapReader(cv::FileNode node, std::string path, std::string source)
      : node_(std::move(node)), path_(std::move(path)), source_(std::move(source)) {
    if (!node_.empty() && !node_.isNone() && !node_.isMap()) fail("", "expected a map");
  }

  bool has(const char* key) const { return !node_[key].empty() && !node_[key].isNone(); }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    std::string full = path_;
    if (!key.empty()) full += (full.empty() ? "" : ".") + key;
    throw ConfigError(source_ + ": key '" + full + "': " + what);
  }

  void readDouble(const char* key, double* out) {
    used_.insert(key);
    if (!has(key)) return;
    const cv::FileNode n = node_[key];
    if (!n.isReal() && !n.isInt()) fail(key, "expected a number");
    *out = static_cast<double>(n);
  }
  void readFloat(const char* key, float* out) {
    double v = *out;
    readDouble(key, &v);
    *out = static_cast<float>(v);
  }
  void readInt(const char* key, int* out) {
    used_.insert(key);
    if (!has(key)) return;
    const cv::FileNode n = node_[key];
    if (n.isInt()) {
      *out = static_cast<int>(n);
      return;
    }
    if (n.isReal()) {
      const double v = static_cast<double>(n);
      // Range check first: casting a NaN or out-of-range double is UB.
      if (std::isfinite(v) && v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max() &&
          v == std::trunc(v)) {
        *out = static_cast<int>(v);
        return;
      }
    }
    fail(key, "expected an integer");
  }
  void readBool(const char* key, bool* out) {
    used_.insert(key);
    if (!has(key)) return;
    const cv::FileNode n = node_[key];
    if (n.isInt()) {
      const int v = static_cast<int>(n);
      if (v == 0 || v == 1) {
        *out = v == 1;
        return;
      }
    } else if (n.isString()) {
      const std::string s = static_cast<std::string>(n);
      if (s == "true" || s == "True") { *out = true; return; }
      if (s == "false" || s == "False") { *out = false; return; }
    }
    fail(key, "expected true/false or 1/0");
  }
  void readString(const char* key, std::string* out) {
    used_.insert(key);
    if (!has(key)) return;
    const cv::FileNode n = node_[key];
    if (!n.isString()) fail(key, "expected a string");
    *out = static_cast<std::string>(n);
  }
  /// A !!opencv-matrix with the given shape.
  bool readMatrix(const char* key, int rows, int cols, cv::Mat* out) {
    used_.insert(key);
    if (!has(key)) return false;
    cv::Mat m;
    try {
      node_[key] >> m;
    } catch (const cv::Exception&) {
      m.release();
    }
    if (m.empty() || m.rows != rows || m.cols != cols) {
      std::ostringstream os;
      os << "expected a " << rows << 'x' << cols << " !!opencv-matrix";
      fail(key, os.str());
    }
    m.convertTo(*out, CV_64F);
    return true;
  }
  void readIntList(const char* key, std::vector<int>* out) {
    used_.insert(key);
    if (!has(key)) return;
    const cv::FileNode n = node_[key];
    if (!n.isSeq()) fail(key, "expected a list of integers, e.g. [0, 2, 5]");
    std::vector<int> v;
    for (const cv::FileNode& e : n) {
      if (!e.isInt()) fail(key, "expected a list of integers, e.g. [0, 2, 5]");
      v.push_back(static_cast<int>(e));
    }
    *out = std::move(v);
  }
  /// A list of [R, G, B] triples, e.g. [[255, 0, 0], [0, 128, 255]].
  void readColorList(const char* key, std::vector<std::array<int, 3>>* out) {
    used_.insert(key);
    if (!has(key)) return;
    const cv::FileNode n = node_[key];
    const char* what = "expected a list of [R, G, B] triples of integers in [0, 255], e.g. [[255, 0, 0]]";
    if (!n.isSeq()) fail(key, what);
    std::vector<std::array<int, 3>> v;
    for (const cv::FileNode& e : n) {
      if (!e.isSeq() || e.size() != 3) fail(key, what);
      std::array<int, 3> c{};
      for (int i = 0; i < 3; ++i) {
        if (!e[i].isInt() || static_cast<int>(e[i]) < 0 || static_cast<int>(e[i]) > 255) fail(key, what);
        c[i] = static_cast<int>(e[i]);
      }
      v.push_back(c);
    }
    *out = std::move(v);
  }
  void readDouble3(const char* key, std::array<double, 3>* out) {
    used_.insert(key);
    if (!has(key)) return;
    const cv::FileNode n = node_[key];
    if (!n.isSeq() || n.size() != 3) fail(key, "expected a list of 3 numbers");
    for (int i = 0; i < 3; ++i) {
      if (!n[i].isReal() && !n[i].isInt()) fail(key, "expected a list of 3 numbers");
      (*out)[i] = static_cast<double>(n[i]);
    }
  }
  /// A path; relative paths are resolved against `base_dir`.
  void readPath(const char* key, const std::string& base_dir, std::string* out) {
    readString(key, out);
    if (has(key) && !out->empty() && (*out)[0] != '/') *out = base_dir + "/" + *out;
  }
  template <typename Enum>
  void readEnum(const char* key, bool (*parse)(const std::string&, Enum*), const char* choices, Enum* out) {
    std::string text;
    readString(key, &text);
    if (has(key) && !parse(text, out)) fail(key, std::string("expected one of ") + choices + ", got '" + text + "'");
  }
  MapReader child(const char* key) {
    used_.insert(key);
    return MapReader(node_[key], path_.empty() ? key : path_ + "." + key, source_);
  }
  /// Marks keys as known without reading them.
  void ignore(const char* key) { used_.insert(key); }

  /// Throws on any key that was never read.
  void finish() const {
    if (node_.empty() || node_.isNone()) return;
    for (const cv::FileNode& n : node_) {
      const std::string k = n.name();
      if (!used_.count(k)) fail(k, "unknown key");
    }
  }

 private:
  cv::FileNode node_;
  std::string path_;
  std::string source_;
  std::set<std::string> used_;
};

// stagvio.estimator.sliding_window (docs/configuration.md).
void readSlidingWindowOptions(MapReader o, SlidingWindowEstimatorOptions* w) {
  o.readInt("window_size", &w->window_size);
  o.readDouble("keyframe_parallax_px", &w->keyframe_parallax_px);
  o.readInt("min_tracked_features", &w->min_tracked_features);
  o.readDouble("focal_length_px", &w->focal_length_px);
  o.readDouble("visual_sigma_px", &w->visual_sigma_px);
  std::string s;
  o.readString("residual", &s);
  if (s == "unit_plane") w->residual = backend::ReprojectionResidual::kUnitPlane;
  else if (s == "unit_sphere") w->residual = backend::ReprojectionResidual::kUnitSphere;
  else if (!s.empty()) o.fail("residual", "expected unit_plane or unit_sphere (got '" + s + "')");
  s.clear();
  o.readString("loss", &s);
  if (s == "none") w->loss = backend::RobustLoss::Type::kNone;
  else if (s == "huber") w->loss = backend::RobustLoss::Type::kHuber;
  else if (s == "cauchy") w->loss = backend::RobustLoss::Type::kCauchy;
  else if (!s.empty()) o.fail("loss", "expected none, huber or cauchy (got '" + s + "')");
  o.readDouble("loss_scale", &w->loss_scale);
  o.readDouble("min_depth_m", &w->min_depth_m);
  o.readDouble("max_depth_m", &w->max_depth_m);
  o.readDouble("outlier_reprojection_px", &w->outlier_reprojection_px);
  o.readBool("estimate_extrinsic", &w->estimate_extrinsic);
  o.readDouble("extrinsic_rotation_sigma_rad", &w->extrinsic_rotation_sigma_rad);
  o.readDouble("extrinsic_translation_sigma_m", &w->extrinsic_translation_sigma_m);
  o.readInt("calibration_min_frames", &w->calibration_min_frames);
  o.readDouble("extrinsic_min_excitation_rad", &w->extrinsic_min_excitation_rad);
  o.readBool("estimate_td", &w->estimate_td);
  o.readDouble("td_s", &w->td_s);
  o.readDouble("max_td_s", &w->max_td_s);
  o.readDouble("td_sigma_s", &w->td_sigma_s);
  o.readDouble("repropagate_accel_bias", &w->repropagate_accel_bias);
  o.readDouble("repropagate_gyro_bias", &w->repropagate_gyro_bias);
  o.readDouble("marginalization_eigen_threshold", &w->marginalization_eigen_threshold);
  // Pre-InitializationOptions keys, kept working: stationary_init false =
  // mode external; the still-start thresholds moved to initialization.
  bool stationary_init = true;
  o.readBool("stationary_init", &stationary_init);
  if (!stationary_init) w->initialization.mode = InitializationOptions::Mode::kExternal;
  o.readInt("alignment_samples", &w->initialization.alignment_samples);
  o.readDouble("max_alignment_accel_std", &w->initialization.max_alignment_accel_std);
  {
    InitializationOptions* io = &w->initialization;
    MapReader in = o.child("initialization");
    s.clear();
    in.readString("mode", &s);
    if (s == "auto") io->mode = InitializationOptions::Mode::kAuto;
    else if (s == "stationary") io->mode = InitializationOptions::Mode::kStationary;
    else if (s == "visual_inertial") io->mode = InitializationOptions::Mode::kVisualInertial;
    else if (s == "external") io->mode = InitializationOptions::Mode::kExternal;
    else if (!s.empty()) in.fail("mode", "expected auto, stationary, visual_inertial or external (got '" + s + "')");
    in.readInt("alignment_samples", &io->alignment_samples);
    in.readDouble("max_alignment_accel_std", &io->max_alignment_accel_std);
    in.readDouble("max_alignment_gyro_std", &io->max_alignment_gyro_std);
    in.readDouble("max_stationary_parallax_px", &io->max_stationary_parallax_px);
    in.readInt("min_frames", &io->min_frames);
    in.readDouble("min_span_s", &io->min_span_s);
    in.readDouble("vi_prior_tilt_sigma_rad", &io->vi_prior_tilt_sigma_rad);
    in.readDouble("vi_prior_velocity_sigma_mps", &io->vi_prior_velocity_sigma_mps);
    in.readInt("vi_refine_iterations", &io->vi_refine_iterations);
    in.readInt("vi_refine_solves", &io->vi_refine_solves);
    in.readBool("hold_while_still", &io->hold_while_still);
    backend::VisualSfmOptions* sfm = &io->visual_inertial.sfm;
    in.readDouble("min_parallax_px", &sfm->min_parallax_px);
    in.readInt("min_correspondences", &sfm->min_correspondences);
    in.readDouble("ransac_threshold_px", &sfm->ransac_threshold_px);
    in.readInt("min_inliers", &sfm->min_inliers);
    in.readDouble("min_translation_parallax_px", &sfm->min_translation_parallax_px);
    in.readInt("min_pnp_points", &sfm->min_pnp_points);
    in.readDouble("max_sfm_reprojection_px", &sfm->max_reprojection_px);
    in.readInt("ba_iterations", &sfm->ba_iterations);
    in.readDouble("max_ba_rms_px", &sfm->max_ba_rms_px);
    backend::VisualInertialAlignmentOptions* al = &io->visual_inertial.alignment;
    in.readDouble("max_gravity_error", &al->max_gravity_error);
    in.readDouble("min_scale", &al->min_scale);
    in.readDouble("min_accel_excitation", &al->min_accel_excitation);
    in.readInt("gravity_refinement_iterations", &al->gravity_refinement_iterations);
    in.finish();
  }
  o.readDouble("initial_position_sigma_m", &w->initial_position_sigma_m);
  o.readDouble("initial_rotation_sigma_rad", &w->initial_rotation_sigma_rad);
  o.readDouble("initial_velocity_sigma_mps", &w->initial_velocity_sigma_mps);
  o.readDouble("initial_accel_bias_sigma", &w->initial_accel_bias_sigma);
  o.readDouble("initial_gyro_bias_sigma", &w->initial_gyro_bias_sigma);
  o.readDouble("max_speed_mps", &w->max_speed_mps);
  o.readDouble("max_accel_bias", &w->max_accel_bias);
  o.readDouble("max_gyro_bias", &w->max_gyro_bias);
  o.readDouble("max_frame_jump_m", &w->max_frame_jump_m);
  o.readDouble("max_frame_rotation_rad", &w->max_frame_rotation_rad);
  o.readDouble("max_angular_rate_rps", &w->max_angular_rate_rps);
  o.readDouble("max_imu_position_deviation_m", &w->max_imu_position_deviation_m);
  o.readDouble("max_imu_rotation_deviation_rad", &w->max_imu_rotation_deviation_rad);
  o.readInt("min_visual_features", &w->min_visual_features);
  o.readDouble("max_imu_only_s", &w->max_imu_only_s);
  o.readInt("max_warm_restarts", &w->max_warm_restarts);
  o.readDouble("restart_sigma_scale", &w->restart_sigma_scale);
  o.readBool("align_new_segments", &w->align_new_segments);
  MapReader so = o.child("solver");
  s.clear();
  so.readString("linear_solver", &s);
  if (s == "dense_schur") w->solver.linear_solver = BackendSolverOptions::LinearSolver::kDenseSchur;
  else if (s == "sparse_normal_cholesky") w->solver.linear_solver = BackendSolverOptions::LinearSolver::kSparseNormalCholesky;
  else if (!s.empty()) so.fail("linear_solver", "expected dense_schur or sparse_normal_cholesky (got '" + s + "')");
  s.clear();
  so.readString("trust_region", &s);
  if (s == "dogleg") w->solver.trust_region = BackendSolverOptions::TrustRegion::kDogleg;
  else if (s == "levenberg_marquardt") w->solver.trust_region = BackendSolverOptions::TrustRegion::kLevenbergMarquardt;
  else if (!s.empty()) so.fail("trust_region", "expected dogleg or levenberg_marquardt (got '" + s + "')");
  so.readInt("max_iterations", &w->solver.max_iterations);
  so.readDouble("max_solver_time_s", &w->solver.max_solver_time_s);
  so.readInt("num_threads", &w->solver.num_threads);
  so.finish();
  o.finish();
}

void readCameraIntrinsics(MapReader& r, CameraOptions* cam) {
  r.readString("model_type", &cam->model_type);
  r.readInt("image_width", &cam->image_width);
  r.readInt("image_height", &cam->image_height);
  if (cam->model_type == "PINHOLE") {
    MapReader d = r.child("distortion_parameters");
    d.readDouble("k1", &cam->distortion[0]);
    d.readDouble("k2", &cam->distortion[1]);
    d.readDouble("p1", &cam->distortion[2]);
    d.readDouble("p2", &cam->distortion[3]);
    MapReader p = r.child("projection_parameters");
    p.readDouble("fx", &cam->fx);
    p.readDouble("fy", &cam->fy);
    p.readDouble("cx", &cam->cx);
    p.readDouble("cy", &cam->cy);
  } else if (cam->model_type == "KANNALA_BRANDT") {
    // VINS (camodocs) names: theta_d = theta + k2 theta^3 + k3 theta^5 + ...
    MapReader p = r.child("projection_parameters");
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
}

cv::FileStorage openYaml(const std::string& text, bool from_memory, const std::string& source) {
  cv::FileStorage fs;
  try {
    int flags = cv::FileStorage::READ;
    if (from_memory) flags |= cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML;
    fs.open(text, flags);
  } catch (const cv::Exception& e) {
    throw ConfigError(source + ": cannot parse YAML: " + e.err);
  }
  if (!fs.isOpened()) throw ConfigError(source + ": cannot open or parse the file");
  return fs;
}

void readYoloPostprocess(MapReader& r, YoloPostprocessOptions* p) {
  r.readFloat("confidence_threshold", &p->confidence_threshold);
  r.readFloat("nms_iou_threshold", &p->nms_iou_threshold);
  r.readInt("max_detections", &p->max_detections);
  r.readIntList("dynamic_classes", &p->dynamic_classes);
}

std::string directoryOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

Config parseRoot(const cv::FileNode& root, const std::string& source, const std::string& base_dir) {
  Config c;
  c.source_path = source;
  MapReader top(root, "", source);  // VINS keys: lenient, unknown ones ignored

  // Intrinsics: inline (VINS-Mono) or in a separate file (VINS-Fusion).
  if (top.has("cam0_calib")) {
    std::string calib;
    top.readString("cam0_calib", &calib);
    const std::string calib_path = (!calib.empty() && calib[0] == '/') ? calib : base_dir + "/" + calib;
    cv::FileStorage cfs = openYaml(calib_path, false, calib_path);
    MapReader cr(cfs.root(), "", calib_path);
    readCameraIntrinsics(cr, &c.camera);
  } else {
    readCameraIntrinsics(top, &c.camera);
  }

  // Extrinsics, camera-to-body.
  cv::Mat m;
  if (top.readMatrix("body_T_cam0", 4, 4, &m)) {
    Eigen::Matrix4d T;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) T(i, j) = m.at<double>(i, j);
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    if (!T.allFinite() || !T.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9) ||
        std::abs(R.determinant() - 1.0) > 1e-3 || !(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-3)) {
      top.fail("body_T_cam0", "is not a rigid transform (rotation block and bottom row 0 0 0 1)");
    }
    c.T_body_cam = Pose3::fromMatrix(T);
  } else {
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
    c.T_body_cam = Pose3(R, t);
  }

  top.readDouble("acc_n", &c.imu.acc_n);
  top.readDouble("gyr_n", &c.imu.gyr_n);
  top.readDouble("acc_w", &c.imu.acc_w);
  top.readDouble("gyr_w", &c.imu.gyr_w);
  top.readDouble("g_norm", &c.imu.g_norm);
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
  MapReader s = top.child("stagvio");
  {
    MapReader r = s.child("detector");
    r.readString("type", &c.detector_type);
    r.ignore("none");
    MapReader rp = r.child("replay");
    rp.readString("file", &c.replay_detections_file);
    if (!c.replay_detections_file.empty() && c.replay_detections_file[0] != '/') {
      c.replay_detections_file = base_dir + "/" + c.replay_detections_file;
    }
    rp.finish();
    MapReader oy = r.child("onnx_yolo");
    OnnxYoloDetectorOptions& y = c.onnx_yolo_detector;
    oy.readPath("model", base_dir, &y.model_path);
    oy.readInt("input_width", &y.input_width);
    oy.readInt("input_height", &y.input_height);
    oy.readEnum("layout", parseYoloLayout, "auto, yolov8, yolov5, end2end, yolox, rtdetr, darknet", &y.layout);
    oy.readEnum("resize", parseResizeMode, "letterbox, letterbox_top_left, stretch", &y.resize);
    oy.readBool("rgb", &y.rgb);
    oy.readDouble("input_scale", &y.input_scale);
    oy.readDouble("pad_value", &y.pad_value);
    oy.readString("output_name", &y.output_name);
    readYoloPostprocess(oy, &y.postprocess);
    oy.finish();
    MapReader dy = r.child("darknet_yolo");
    DarknetYoloDetectorOptions& d = c.darknet_yolo_detector;
    dy.readPath("cfg", base_dir, &d.cfg_path);
    dy.readPath("weights", base_dir, &d.weights_path);
    dy.readInt("input_width", &d.input_width);
    dy.readInt("input_height", &d.input_height);
    dy.readEnum("resize", parseResizeMode, "letterbox, letterbox_top_left, stretch", &d.resize);
    dy.readBool("rgb", &d.rgb);
    dy.readDouble("input_scale", &d.input_scale);
    dy.readDouble("pad_value", &d.pad_value);
    readYoloPostprocess(dy, &d.postprocess);
    dy.finish();
    r.finish();
  }
  {
    MapReader r = s.child("prompt_tracker");
    r.readString("type", &c.prompt_tracker_type);
    MapReader o = r.child("passthrough");
    o.readFloat("min_score", &c.passthrough_prompt_tracker.min_score);
    o.finish();
    MapReader a = r.child("adaptive_kalman");
    AdaptiveKalmanPromptTrackerOptions& k = c.adaptive_kalman_prompt_tracker;
    a.readDouble("min_iou", &k.min_iou);
    a.readFloat("high_score", &k.high_score);
    a.readFloat("min_score", &k.min_score);
    a.readBool("low_score_round", &k.low_score_round);
    a.readDouble("low_score_min_iou", &k.low_score_min_iou);
    a.readBool("class_aware", &k.class_aware);
    a.readInt("min_hits", &k.min_hits);
    a.readInt("max_age", &k.max_age);
    a.readDouble("accel_std_position", &k.accel_std_position);
    a.readDouble("accel_std_size", &k.accel_std_size);
    a.readDouble("init_velocity_std", &k.init_velocity_std);
    a.readBool("adaptive_noise", &k.adaptive_noise);
    a.readInt("window", &k.window);
    a.readDouble("lambda", &k.lambda);
    a.readDouble("beta", &k.beta);
    a.readDouble("r_min", &k.r_min);
    a.readDouble("r_max", &k.r_max);
    a.readDouble("fixed_r", &k.fixed_r);
    a.readDouble("min_box_size_px", &k.min_box_size_px);
    a.finish();
    r.finish();
  }
  {
    MapReader r = s.child("segmenter");
    r.readString("type", &c.segmenter_type);
    MapReader o = r.child("box");
    o.readDouble("margin_px", &c.box_segmenter.margin_px);
    o.finish();
    MapReader g = r.child("grabcut");
    g.readInt("iterations", &c.grabcut_segmenter.iterations);
    g.readInt("context_px", &c.grabcut_segmenter.context_px);
    g.readInt("min_box_px", &c.grabcut_segmenter.min_box_px);
    g.finish();
    MapReader oc = r.child("oracle");
    oc.readString("instances_dir", &c.oracle_instances_dir);
    if (!c.oracle_instances_dir.empty() && c.oracle_instances_dir[0] != '/') {
      c.oracle_instances_dir = base_dir + "/" + c.oracle_instances_dir;
    }
    oc.readInt("margin_px", &c.oracle_segmenter.margin_px);
    oc.readDouble("min_fill", &c.oracle_segmenter.min_fill);
    oc.finish();
    MapReader sm = r.child("sam_onnx");
    SamOnnxSegmenterOptions& so = c.sam_onnx_segmenter;
    sm.readPath("encoder", base_dir, &so.encoder_path);
    sm.readPath("decoder", base_dir, &so.decoder_path);
    sm.readInt("input_size", &so.input_size);
    sm.readDouble3("pixel_mean", &so.pixel_mean);
    sm.readDouble3("pixel_std", &so.pixel_std);
    sm.readBool("rgb", &so.rgb);
    sm.readFloat("mask_threshold", &so.mask_threshold);
    sm.readBool("padding_point", &so.padding_point);
    sm.readInt("mask_input_size", &so.mask_input_size);
    for (const auto& [key, field] : {std::pair<const char*, std::string*>{"encoder_input", &so.encoder_input},
                                     {"encoder_output", &so.encoder_output},
                                     {"image_embeddings", &so.image_embeddings},
                                     {"point_coords", &so.point_coords},
                                     {"point_labels", &so.point_labels},
                                     {"mask_input", &so.mask_input},
                                     {"has_mask_input", &so.has_mask_input},
                                     {"orig_im_size", &so.orig_im_size},
                                     {"masks", &so.masks},
                                     {"iou_predictions", &so.iou_predictions}}) {
      sm.readString(key, field);
    }
    sm.finish();
    r.finish();
  }
  {
    MapReader r = s.child("mask_refiner");
    r.readString("type", &c.mask_refiner_type);
    r.ignore("identity");
    MapReader o = r.child("morphological");
    MorphologicalMaskRefinerOptions& mr = c.morphological_mask_refiner;
    o.readInt("dilate_size", &mr.dilate_size);
    o.readInt("erode_size", &mr.erode_size);
    o.readBool("scale_with_resolution", &mr.scale_with_resolution);
    o.readInt("reference_width", &mr.reference_width);
    o.readBool("box_relative_dilation", &mr.box_relative_dilation);
    o.readDouble("box_dilation_fraction", &mr.box_dilation_fraction);
    o.readInt("min_dilate_size", &mr.min_dilate_size);
    o.readInt("max_dilate_size", &mr.max_dilate_size);
    o.readInt("coasting_extra_px", &mr.coasting_extra_px);
    o.finish();
    r.finish();
  }
  {
    MapReader r = s.child("feature_tracker");
    r.readString("type", &c.feature_tracker_type);
    MapReader o = r.child("klt");
    KltFeatureTrackerOptions& k = c.klt_feature_tracker;
    o.readInt("window_size", &k.window_size);
    o.readInt("max_pyramid_level", &k.max_pyramid_level);
    o.readInt("max_iterations", &k.max_iterations);
    o.readDouble("epsilon", &k.epsilon);
    o.readBool("forward_backward_check", &k.forward_backward_check);
    o.readDouble("forward_backward_threshold_px", &k.forward_backward_threshold_px);
    o.readDouble("border_px", &k.border_px);
    o.readBool("clahe", &k.clahe);
    o.readDouble("clahe_clip_limit", &k.clahe_clip_limit);
    o.readInt("clahe_tile_grid", &k.clahe_tile_grid);
    o.readBool("ransac", &k.ransac);
    o.readDouble("ransac_threshold_px", &k.ransac_threshold_px);
    o.readDouble("ransac_focal_px", &k.ransac_focal_px);
    o.readDouble("ransac_confidence", &k.ransac_confidence);
    o.readInt("ransac_min_features", &k.ransac_min_features);
    o.readBool("use_rotation_prediction", &k.use_rotation_prediction);
    o.readInt("prediction_pyramid_level", &k.prediction_pyramid_level);
    o.finish();
    r.finish();
  }
  {
    MapReader r = s.child("redistributor");
    r.readString("type", &c.redistributor_type);
    MapReader o = r.child("vins");
    o.readInt("max_features", &c.vins_redistributor.max_features);
    o.readDouble("min_distance_px", &c.vins_redistributor.min_distance_px);
    o.readDouble("quality_level", &c.vins_redistributor.quality_level);
    o.finish();
    MapReader a = r.child("anms");
    AnmsRedistributorOptions& an = c.anms_redistributor;
    a.readInt("max_features", &an.max_features);
    a.readDouble("min_distance_px", &an.min_distance_px);
    a.readInt("fast_threshold", &an.fast_threshold);
    a.readInt("min_fast_threshold", &an.min_fast_threshold);
    a.readBool("harris_score", &an.harris_score);
    a.readInt("max_candidates", &an.max_candidates);
    a.readBool("existing_suppress", &an.existing_suppress);
    a.finish();
    r.finish();
  }
  {
    MapReader r = s.child("estimator");
    r.readString("type", &c.estimator_type);
    MapReader o = r.child("strapdown");
    o.readInt("alignment_samples", &c.strapdown_estimator.alignment_samples);
    o.readDouble("max_alignment_accel_std", &c.strapdown_estimator.max_alignment_accel_std);
    o.finish();
    readSlidingWindowOptions(r.child("sliding_window"), &c.sliding_window_estimator);
    r.finish();
  }
  {
    MapReader r = s.child("pipeline");
    r.readBool("segment_tentative_prompts", &c.pipeline.segment_tentative_prompts);
    r.readInt("encoder_interval", &c.pipeline.encoder.interval);
    r.readBool("adaptive_reencode", &c.pipeline.encoder.adaptive);
    r.readDouble("reencode_threshold", &c.pipeline.encoder.change_threshold);
    r.finish();
  }
  {
    MapReader r = s.child("rosbag");
    RosbagDatasetOptions& b = c.rosbag;
    r.readString("image_topic", &b.image_topic);
    r.readString("imu_topic", &b.imu_topic);
    r.readString("accel_topic", &b.accel_topic);
    r.readString("gyro_topic", &b.gyro_topic);
    r.readString("ground_truth_topic", &b.ground_truth_topic);
    r.readString("segmentation_topic", &b.segmentation_topic);
    // Split accelerometer/gyro topics replace the default combined one.
    if (!r.has("imu_topic") && (!b.accel_topic.empty() || !b.gyro_topic.empty())) b.imu_topic.clear();
    r.readBool("use_header_stamps", &b.use_header_stamps);
    r.readDouble("mono16_scale", &b.mono16_scale);
    r.readColorList("dynamic_colors", &b.dynamic_colors);
    double tol_s = toSeconds(b.segmentation_tolerance);
    r.readDouble("segmentation_tolerance", &tol_s);
    if (!std::isfinite(tol_s) || tol_s < 0.0 || tol_s > 1.0) r.fail("segmentation_tolerance", "expected seconds in [0, 1]");
    b.segmentation_tolerance = fromSeconds(tol_s);
    r.finish();
  }
  s.finish();

  c.pipeline.image_width = c.camera.image_width;
  c.pipeline.image_height = c.camera.image_height;
  if (Status st = c.validate(); !st.ok()) throw ConfigError(source + ": " + st.message());
  return c;
}

}  // namespace

Status Config::validate() const {
  for (const Status& s : {camera.validate(), imu.validate(), passthrough_prompt_tracker.validate(),
                          adaptive_kalman_prompt_tracker.validate(),
                          box_segmenter.validate(), grabcut_segmenter.validate(), oracle_segmenter.validate(),
                          onnx_yolo_detector.validate(), darknet_yolo_detector.validate(), sam_onnx_segmenter.validate(),
                          morphological_mask_refiner.validate(), klt_feature_tracker.validate(), vins_redistributor.validate(),
                          anms_redistributor.validate(),
                          strapdown_estimator.validate(), sliding_window_estimator.validate(),
                          pipeline.validate(), rosbag.validate()}) {
    if (!s.ok()) return s;
  }
  if (!T_body_cam.allFinite()) return Status::InvalidArgument("Config.T_body_cam: must be finite");
  if (pipeline.image_width != camera.image_width || pipeline.image_height != camera.image_height) {
    return Status::InvalidArgument("Config.pipeline.image_width/image_height: must equal the camera's size");
  }
  return Status::Ok();
}

Config loadConfig(const std::string& path) {
  cv::FileStorage fs = openYaml(path, false, path);
  return parseRoot(fs.root(), path, directoryOf(path));
}

Config parseConfig(const std::string& yaml, const std::string& source_name) {
  cv::FileStorage fs = openYaml(yaml, true, source_name);
  return parseRoot(fs.root(), source_name, ".");
}

}  // namespace stagvio
