#include "stagvio/config.hpp"

#include <opencv2/core.hpp>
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
      if (v == static_cast<double>(static_cast<int>(v))) {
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
  o.readDouble("repropagate_accel_bias", &w->repropagate_accel_bias);
  o.readDouble("repropagate_gyro_bias", &w->repropagate_gyro_bias);
  o.readDouble("marginalization_eigen_threshold", &w->marginalization_eigen_threshold);
  o.readBool("stationary_init", &w->stationary_init);
  o.readInt("alignment_samples", &w->alignment_samples);
  o.readDouble("max_alignment_accel_std", &w->max_alignment_accel_std);
  o.readDouble("initial_position_sigma_m", &w->initial_position_sigma_m);
  o.readDouble("initial_rotation_sigma_rad", &w->initial_rotation_sigma_rad);
  o.readDouble("initial_velocity_sigma_mps", &w->initial_velocity_sigma_mps);
  o.readDouble("initial_accel_bias_sigma", &w->initial_accel_bias_sigma);
  o.readDouble("initial_gyro_bias_sigma", &w->initial_gyro_bias_sigma);
  o.readDouble("max_speed_mps", &w->max_speed_mps);
  o.readDouble("max_accel_bias", &w->max_accel_bias);
  o.readDouble("max_gyro_bias", &w->max_gyro_bias);
  o.readDouble("max_frame_jump_m", &w->max_frame_jump_m);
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
  top.readInt("max_cnt", &c.vins_redistributor.max_features);
  top.readDouble("min_dist", &c.vins_redistributor.min_distance_px);

  // The stagvio section: strict.
  MapReader s = top.child("stagvio");
  {
    MapReader r = s.child("detector");
    r.readString("type", &c.detector_type);
    r.ignore("none");
    r.finish();
  }
  {
    MapReader r = s.child("prompt_tracker");
    r.readString("type", &c.prompt_tracker_type);
    MapReader o = r.child("passthrough");
    o.readFloat("min_score", &c.passthrough_prompt_tracker.min_score);
    o.finish();
    r.finish();
  }
  {
    MapReader r = s.child("segmenter");
    r.readString("type", &c.segmenter_type);
    MapReader o = r.child("box");
    o.readDouble("margin_px", &c.box_segmenter.margin_px);
    o.finish();
    r.finish();
  }
  {
    MapReader r = s.child("mask_refiner");
    r.readString("type", &c.mask_refiner_type);
    r.ignore("identity");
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
                          box_segmenter.validate(), klt_feature_tracker.validate(), vins_redistributor.validate(),
                          strapdown_estimator.validate(), sliding_window_estimator.validate(),
                          pipeline.validate()}) {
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
