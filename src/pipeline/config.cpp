#include "stagvio/pipeline/config.hpp"

#include "stagvio/pipeline/options_reader.hpp"
#include "stagvio/pipeline/stage_registry.hpp"
#include "pipeline/builtin_stages.hpp"

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <opencv2/core.hpp>
#include <array>
#include <set>
#include <sstream>

namespace stagvio {

namespace detail {

// stagvio.estimator.sliding_window (docs/configuration.md).
void readSlidingWindowOptions(OptionsReader& o, estimation::SlidingWindowEstimatorOptions* w) {
  o.readInt("window_size", &w->window_size);
  o.readDouble("keyframe_parallax_px", &w->keyframe_parallax_px);
  o.readDouble("min_keyframe_interval_s", &w->min_keyframe_interval_s);
  o.readInt("min_tracked_features", &w->min_tracked_features);
  o.readDouble("focal_length_px", &w->focal_length_px);
  o.readDouble("visual_sigma_px", &w->visual_sigma_px);
  std::string s;
  o.readString("residual", &s);
  if (s == "unit_plane") w->residual = estimation::ReprojectionResidual::kUnitPlane;
  else if (s == "unit_sphere") w->residual = estimation::ReprojectionResidual::kUnitSphere;
  else if (!s.empty()) o.fail("residual", "expected unit_plane or unit_sphere (got '" + s + "')");
  s.clear();
  o.readString("loss", &s);
  if (s == "none") w->loss = estimation::RobustLoss::Type::kNone;
  else if (s == "huber") w->loss = estimation::RobustLoss::Type::kHuber;
  else if (s == "cauchy") w->loss = estimation::RobustLoss::Type::kCauchy;
  else if (!s.empty()) o.fail("loss", "expected none, huber or cauchy (got '" + s + "')");
  o.readDouble("loss_scale", &w->loss_scale);
  o.readDouble("min_depth_m", &w->min_depth_m);
  o.readDouble("max_depth_m", &w->max_depth_m);
  o.readDouble("outlier_reprojection_px", &w->outlier_reprojection_px);
  o.readBool("estimate_anchor_bearing", &w->estimate_anchor_bearing);
  o.readBool("reanchor_marginalized_landmarks", &w->reanchor_marginalized_landmarks);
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
  o.readBool("first_estimate_jacobians", &w->first_estimate_jacobians);
  // Pre-estimation::InitializationOptions keys, kept working: stationary_init false =
  // mode external; the still-start thresholds moved to initialization.
  bool stationary_init = true;
  o.readBool("stationary_init", &stationary_init);
  if (!stationary_init) w->initialization.mode = estimation::InitializationOptions::Mode::kExternal;
  o.readInt("alignment_samples", &w->initialization.alignment_samples);
  o.readDouble("max_alignment_accel_std", &w->initialization.max_alignment_accel_std);
  {
    estimation::InitializationOptions* io = &w->initialization;
    OptionsReader in = o.child("initialization");
    s.clear();
    in.readString("mode", &s);
    if (s == "auto") io->mode = estimation::InitializationOptions::Mode::kAuto;
    else if (s == "stationary") io->mode = estimation::InitializationOptions::Mode::kStationary;
    else if (s == "visual_inertial") io->mode = estimation::InitializationOptions::Mode::kVisualInertial;
    else if (s == "external") io->mode = estimation::InitializationOptions::Mode::kExternal;
    else if (!s.empty()) in.fail("mode", "expected auto, stationary, visual_inertial or external (got '" + s + "')");
    in.readInt("alignment_samples", &io->alignment_samples);
    in.readDouble("max_alignment_accel_std", &io->max_alignment_accel_std);
    in.readDouble("max_alignment_gyro_std", &io->max_alignment_gyro_std);
    in.readDouble("max_stationary_parallax_px", &io->max_stationary_parallax_px);
    in.readInt("min_static_features", &io->min_static_features);
    in.readDouble("min_static_fraction", &io->min_static_fraction);
    in.readDouble("stationary_parallax_quantile", &io->stationary_parallax_quantile);
    in.readInt("min_frames", &io->min_frames);
    in.readDouble("min_span_s", &io->min_span_s);
    in.readDouble("max_span_s", &io->max_span_s);
    in.readDouble("vi_retry_interval_s", &io->vi_retry_interval_s);
    in.readDouble("buffer_keyframe_parallax_px", &io->buffer_keyframe_parallax_px);
    in.readDouble("full_span_max_relative_scale_std", &io->full_span_max_relative_scale_std);
    in.readDouble("vi_prior_tilt_sigma_rad", &io->vi_prior_tilt_sigma_rad);
    in.readDouble("vi_prior_velocity_sigma_mps", &io->vi_prior_velocity_sigma_mps);
    in.readInt("vi_refine_iterations", &io->vi_refine_iterations);
    in.readInt("vi_refine_solves", &io->vi_refine_solves);
    in.readBool("hold_while_still", &io->hold_while_still);
    in.readDouble("still_hold_window_s", &io->still_hold_window_s);
    in.readBool("still_prior_couples_tilt_and_bias", &io->still_prior_couples_tilt_and_bias);
    in.readDouble("still_prior_tilt_sigma_rad", &io->still_prior_tilt_sigma_rad);
    in.readDouble("still_specific_force_sigma", &io->still_specific_force_sigma);
    estimation::VisualSfmOptions* sfm = &io->visual_inertial.sfm;
    in.readDouble("min_parallax_px", &sfm->min_parallax_px);
    in.readInt("min_correspondences", &sfm->min_correspondences);
    in.readDouble("ransac_threshold_px", &sfm->ransac_threshold_px);
    in.readInt("min_inliers", &sfm->min_inliers);
    in.readDouble("min_translation_parallax_px", &sfm->min_translation_parallax_px);
    in.readInt("min_pnp_points", &sfm->min_pnp_points);
    in.readDouble("max_sfm_reprojection_px", &sfm->max_reprojection_px);
    in.readInt("ba_iterations", &sfm->ba_iterations);
    in.readDouble("max_ba_rms_px", &sfm->max_ba_rms_px);
    estimation::VisualInertialAlignmentOptions* al = &io->visual_inertial.alignment;
    in.readDouble("max_gravity_error", &al->max_gravity_error);
    in.readDouble("min_scale", &al->min_scale);
    in.readDouble("min_accel_excitation", &al->min_accel_excitation);
    in.readDouble("accel_bias_sigma", &al->accel_bias_sigma);
    in.readDouble("max_relative_scale_std", &al->max_relative_scale_std);
    in.readInt("gravity_refinement_iterations", &al->gravity_refinement_iterations);
    in.readBool("closed_form", &io->visual_inertial.closed_form);
    in.readDouble("closed_form_outlier_px", &io->visual_inertial.closed_form_outlier_px);
    in.readInt("closed_form_min_features", &io->visual_inertial.closed_form_min_features);
    in.readInt("closed_form_confirmations", &io->visual_inertial.closed_form_confirmations);
    in.readDouble("closed_form_max_scale_change", &io->visual_inertial.closed_form_max_scale_change);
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
  o.readDouble("max_imu_gap_s", &w->max_imu_gap_s);
  o.readDouble("imu_gap_accel_sigma", &w->imu_gap_accel_sigma);
  o.readDouble("imu_gap_gyro_sigma", &w->imu_gap_gyro_sigma);
  o.readDouble("max_accel_mps2", &w->max_accel_mps2);
  o.readDouble("max_gyro_rps", &w->max_gyro_rps);
  o.readInt("max_warm_restarts", &w->max_warm_restarts);
  o.readDouble("restart_sigma_scale", &w->restart_sigma_scale);
  o.readBool("align_new_segments", &w->align_new_segments);
  OptionsReader so = o.child("solver");
  s.clear();
  so.readString("linear_solver", &s);
  if (s == "dense_schur") w->solver.linear_solver = estimation::BackendSolverOptions::LinearSolver::kDenseSchur;
  else if (s == "sparse_normal_cholesky") w->solver.linear_solver = estimation::BackendSolverOptions::LinearSolver::kSparseNormalCholesky;
  else if (!s.empty()) so.fail("linear_solver", "expected dense_schur or sparse_normal_cholesky (got '" + s + "')");
  s.clear();
  so.readString("trust_region", &s);
  if (s == "dogleg") w->solver.trust_region = estimation::BackendSolverOptions::TrustRegion::kDogleg;
  else if (s == "levenberg_marquardt") w->solver.trust_region = estimation::BackendSolverOptions::TrustRegion::kLevenbergMarquardt;
  else if (!s.empty()) so.fail("trust_region", "expected dogleg or levenberg_marquardt (got '" + s + "')");
  so.readInt("max_iterations", &w->solver.max_iterations);
  so.readDouble("max_solver_time_s", &w->solver.max_solver_time_s);
  so.readInt("num_threads", &w->solver.num_threads);
  so.readDouble("function_tolerance", &w->solver.function_tolerance);
  so.finish();
  {
    estimation::WheelSpeedOptions* wo = &w->wheel_speed;
    OptionsReader wr = o.child("wheel_speed");
    wr.readDouble("sigma_mps", &wo->sigma_mps);
    wr.readDouble("max_gap_s", &wo->max_gap_s);
    wr.readDouble("zero_speed_mps", &wo->zero_speed_mps);
    wr.readDouble("max_still_speed_mps", &wo->max_still_speed_mps);
    wr.readBool("in_alignment", &wo->in_alignment);
    wr.finish();
  }
  o.finish();
}

}  // namespace detail

namespace {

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
    d.readDouble("k1", &cam->distortion[0]);
    d.readDouble("k2", &cam->distortion[1]);
    d.readDouble("p1", &cam->distortion[2]);
    d.readDouble("p2", &cam->distortion[3]);
    OptionsReader p = r.child("projection_parameters");
    for (const char* k : {"fx", "fy", "cx", "cy"}) {
      if (camera_given && !p.has(k)) p.fail(k, "missing: projection_parameters needs fx, fy, cx and cy");
    }
    p.readDouble("fx", &cam->fx);
    p.readDouble("fy", &cam->fy);
    p.readDouble("cx", &cam->cx);
    p.readDouble("cy", &cam->cy);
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
    std::string calib;
    top.readString("cam0_calib", &calib);
    const std::string calib_path = (!calib.empty() && calib[0] == '/') ? calib : base_dir + "/" + calib;
    cv::FileStorage cfs = openConfigYaml(calib_path, false, calib_path);
    OptionsReader cr(cfs.root(), "", calib_path);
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
  OptionsReader s = top.child("stagvio");
  // Every stage: its type, then the map of every registered type of it
  // (stage_registry.hpp; the readers are beside the factories).
  const StageRegistry& registry = StageRegistry::instance();
  const std::pair<const char*, std::string Config::*> stage_types[] = {
      {"detector", &Config::detector_type},         {"prompt_tracker", &Config::prompt_tracker_type},
      {"segmenter", &Config::segmenter_type},       {"mask_refiner", &Config::mask_refiner_type},
      {"feature_tracker", &Config::feature_tracker_type}, {"redistributor", &Config::redistributor_type},
      {"estimator", &Config::estimator_type}};
  for (const auto& [stage, type] : stage_types) {
    OptionsReader r = s.child(stage);
    r.readString("type", &(c.*type));
    registry.readOptions(stage, r, &c);
    r.finish();
  }
  {
    OptionsReader r = s.child("pipeline");
    r.readBool("segment_tentative_prompts", &c.pipeline.segment_tentative_prompts);
    r.readInt("encoder_interval", &c.pipeline.encoder.interval);
    r.readBool("adaptive_reencode", &c.pipeline.encoder.adaptive);
    r.readDouble("reencode_threshold", &c.pipeline.encoder.change_threshold);
    r.readBool("gyro_hint", &c.pipeline.gyro_hint);
    r.readBool("image_motion_fallback", &c.pipeline.image_motion_fallback);
    r.finish();
  }
  s.ignore("rosbag");  // owned by the ROS bag reader: stagvio::dataset::rosbagOptions
  s.finish();

  // Name the YAML key the user wrote, not the C++ struct (registered types).
  if (Status st = c.validate(); !st.ok()) throw ConfigError(source + ": " + registry.nameYamlKey(st.message()));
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
  return Status::Ok();
}

void Config::throwWrongOptionsType(const std::string& key) {
  throw InvalidArgumentError("Config.stage_options['" + key + "']: holds another options type than requested");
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
