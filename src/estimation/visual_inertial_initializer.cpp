#include "estimation/visual_inertial_initializer.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "estimation/init/closed_form_initializer.hpp"
#include "estimation/triangulation.hpp"
#include "internal/validation.hpp"

namespace stagvio::estimation {

using Eigen::AngleAxisd;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

Status VisualInertialInitializerOptions::validate() const {
  return validateOptions(*this, "stagvio.estimator.sliding_window.initialization");
}

Matrix3d worldFromReference(const Vector3d& gravity_ref, const Matrix3d& R_ref_b0) {
  const Matrix3d R_w_ref = Quaterniond::FromTwoVectors(gravity_ref, -Vector3d::UnitZ()).toRotationMatrix();
  const Matrix3d R_w_b0 = R_w_ref * R_ref_b0;
  const double yaw = std::atan2(R_w_b0(1, 0), R_w_b0(0, 0));
  return AngleAxisd(-yaw, Vector3d::UnitZ()).toRotationMatrix() * R_w_ref;
}

namespace {

/// The SfM + alignment path (options and result checked by its only caller).
Status initializeWithSfm(const std::vector<InitializerFrame>& frames, const Pose3& T_body_cam, double g_norm,
                         const VisualInertialInitializerOptions& options, InitializerResult* result,
                         const Pose3* T_cam1_cam0) {
  result->relative_scale_std = 0.0;
  std::vector<SfmFrame> sfm_frames;
  for (const InitializerFrame& f : frames) sfm_frames.push_back({f.stamp, f.observations});
  SfmResult sfm;
  if (Status s = runVisualSfm(sfm_frames, options.sfm, &sfm); !s.ok()) return s;
  std::optional<KnownScale> known;
  if (T_cam1_cam0 != nullptr) {
    known.emplace();
    if (Status s = stereoScale(frames, sfm, *T_cam1_cam0, options, &*known); !s.ok()) return s;
  }

  std::vector<AlignmentFrame> af;
  for (std::size_t k = 0; k < frames.size(); ++k)
    af.push_back({sfm.T_ref_cam[k], frames[k].preintegration, frames[k].wheel_speed_mps, frames[k].wheel_sigma_mps});
  Vector3d bg;
  if (Status s = estimateGyroBias(af, T_body_cam, &bg); !s.ok()) return s;
  AlignmentResult al;
  if (Status s = alignVisualInertial(af, T_body_cam, g_norm, options.alignment, &al, known ? &*known : nullptr);
      !s.ok()) {
    result->relative_scale_std = al.relative_scale_std;
    return s;
  }

  // World: gravity along -z, origin and zero yaw at the oldest body frame.
  const Matrix3d R_w_c0 = worldFromReference(al.gravity_c0, al.T_c0_body.front().rotationMatrix());
  const Vector3d origin = al.T_c0_body.front().translation();

  result->states.clear();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    NavState s;
    s.stamp = frames[k].stamp;
    s.T_world_body = Pose3(Matrix3d(R_w_c0 * al.T_c0_body[k].rotationMatrix()),
                           Vector3d(R_w_c0 * (al.T_c0_body[k].translation() - origin)));
    s.v_world = R_w_c0 * al.v_c0[k];
    s.bias_gyro = al.bias_gyro;
    s.bias_accel = frames.size() > 1 ? Vector3d(frames[1].preintegration->linearizedBiasAccel() + al.bias_accel)
                                     : Vector3d(al.bias_accel);
    result->states.push_back(s);
  }
  result->points_world.clear();
  for (const auto& [id, x] : sfm.points) result->points_world[id] = R_w_c0 * (al.scale * x - origin);
  result->scale = al.scale;
  result->gravity_c0 = al.gravity_c0;
  result->free_gravity_norm = al.free_gravity_norm;
  result->bias_gyro = al.bias_gyro;
  result->sfm_reference_frame = sfm.reference_frame;
  result->sfm_parallax_px = sfm.mean_parallax_px;
  result->accel_excitation = al.accel_excitation;
  result->bias_accel = result->states.empty() ? Vector3d::Zero() : result->states.front().bias_accel;
  result->relative_scale_std = al.relative_scale_std;
  return Status::Ok();
}

}  // namespace

Status stereoScale(const std::vector<InitializerFrame>& frames, const SfmResult& sfm, const Pose3& T_cam1_cam0,
                   const VisualInertialInitializerOptions& options, KnownScale* scale) {
  // Per point-frame q = z_sfm * rho_stereo = 1 / scale. In inverse depth the
  // stereo noise is nearly symmetric (it is the disparity's), and a far
  // point's noisy rho may be <= 0: it is kept, and the points are selected
  // by their SfM depth, so that the selection does not depend on the stereo
  // noise (selecting by stereo depth keeps the points whose noise made them
  // near and biased the scale ~10 % low at 0.5 px).
  const Pose3 T_cam0_cam1 = T_cam1_cam0.inverse();
  const Vector3d c1 = T_cam0_cam1.translation();
  const double max_depth = options.stereo_scale_max_depth_baselines * c1.norm();
  struct Sample {
    double z_sfm, q;
  };
  std::vector<Sample> samples;
  for (std::size_t k = 0; k < frames.size() && k < sfm.T_ref_cam.size(); ++k) {
    const Pose3 T_cam_ref = sfm.T_ref_cam[k].inverse();
    for (const auto& [id, m1] : frames[k].observations_cam1) {
      const auto m0 = frames[k].observations.find(id);
      const auto x = sfm.points.find(id);
      if (m0 == frames[k].observations.end() || x == sfm.points.end()) continue;
      const double z_sfm = (T_cam_ref * x->second).z();
      const double q = z_sfm / stereoDepth(m0->second, m1, T_cam0_cam1);
      if (!(z_sfm > 0.0) || !std::isfinite(q)) continue;
      samples.push_back({z_sfm, q});
    }
  }
  const auto median = [](std::vector<double> v) {
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
  };
  std::vector<double> q;
  if (!samples.empty()) {
    std::vector<double> all;
    for (const Sample& x : samples) all.push_back(x.q);
    const double q0 = median(all);  // a first scale, 1 / q0, to select by metric SfM depth
    if (q0 > 0.0) {
      for (const Sample& x : samples)
        if (x.z_sfm / q0 < max_depth) q.push_back(x.q);
    }
  }
  if (static_cast<int>(q.size()) < options.stereo_scale_min_points) {
    std::ostringstream os;
    os << "stereo scale: " << q.size() << " stereo point-frames nearer than " << max_depth
       << " m < stereo_scale_min_points " << options.stereo_scale_min_points;
    return Status::FailedPrecondition(os.str());
  }
  const double qm = median(q);
  if (!(qm > 0.0)) return Status::FailedPrecondition("stereo scale: the stereo depths put the points behind the rig");
  std::vector<double> dev;
  for (double x : q) dev.push_back(std::abs(x - qm));
  // Std of a median: 1.2533 sigma / sqrt(n), sigma = 1.4826 MAD; floored at
  // 0.5 % (the point-frames of one point are not independent).
  const double rel = 1.2533 * 1.4826 * median(dev) / std::sqrt(static_cast<double>(q.size())) / qm;
  scale->scale = 1.0 / qm;
  scale->sigma = std::max(rel, 0.005) * scale->scale;
  return Status::Ok();
}

Status initializeVisualInertial(const std::vector<InitializerFrame>& frames, const Pose3& T_body_cam, double g_norm,
                                const VisualInertialInitializerOptions& options, InitializerResult* result,
                                const Pose3* T_cam1_cam0) {
  if (Status s = options.validate(); !s.ok()) return s;
  if (result == nullptr) return Status::InvalidArgument("initializeVisualInertial: result is null");
  if (T_cam1_cam0 != nullptr) return initializeWithSfm(frames, T_body_cam, g_norm, options, result, T_cam1_cam0);
  std::vector<Vector3d> bg0(frames.size(), Vector3d::Zero());
  for (std::size_t k = 0; k < frames.size(); ++k)
    if (frames[k].preintegration != nullptr) bg0[k] = frames[k].preintegration->linearizedBiasGyro();
  const Status sfm = initializeWithSfm(frames, T_body_cam, g_norm, options, result, nullptr);
  if (sfm.ok() || !options.closed_form.has_value()) return sfm;
  const double sfm_std = result->relative_scale_std;
  // A refused SfM path may have re-propagated the pre-integrations with a
  // gyro bias from wrong SfM rotations: undo it for the closed form.
  for (std::size_t k = 0; k < frames.size(); ++k) {
    ImuPreintegration* pre = frames[k].preintegration;
    if (pre != nullptr && pre->linearizedBiasGyro() != bg0[k]) pre->repropagate(pre->linearizedBiasAccel(), bg0[k]);
  }
  const Status cf = initializeClosedForm(frames, T_body_cam, g_norm, options, result);
  if (cf.ok()) return cf;
  // Either refusing for observability keeps the buffer growing (the caller
  // tests relative_scale_std).
  result->relative_scale_std = std::max(sfm_std, result->relative_scale_std);
  return Status::FailedPrecondition(sfm.message() + "; " + cf.message());
}

}  // namespace stagvio::estimation
