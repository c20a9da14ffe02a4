#include "estimation/visual_inertial_initializer.hpp"

#include <cmath>

namespace stagvio::estimation {

using Eigen::AngleAxisd;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

Status VisualInertialInitializerOptions::validate() const {
  if (Status s = sfm.validate(); !s.ok()) return s;
  return alignment.validate();
}

Status initializeVisualInertial(const std::vector<InitializerFrame>& frames, const Pose3& T_body_cam, double g_norm,
                                const VisualInertialInitializerOptions& options, InitializerResult* result) {
  if (Status s = options.validate(); !s.ok()) return s;
  if (result == nullptr) return Status::InvalidArgument("initializeVisualInertial: result is null");
  result->relative_scale_std = 0.0;
  std::vector<SfmFrame> sfm_frames;
  for (const InitializerFrame& f : frames) sfm_frames.push_back({f.stamp, f.observations});
  SfmResult sfm;
  if (Status s = runVisualSfm(sfm_frames, options.sfm, &sfm); !s.ok()) return s;

  std::vector<AlignmentFrame> af;
  for (std::size_t k = 0; k < frames.size(); ++k) af.push_back({sfm.T_ref_cam[k], frames[k].preintegration});
  Vector3d bg;
  if (Status s = estimateGyroBias(af, T_body_cam, &bg); !s.ok()) return s;
  AlignmentResult al;
  if (Status s = alignVisualInertial(af, T_body_cam, g_norm, options.alignment, &al); !s.ok()) {
    result->relative_scale_std = al.relative_scale_std;
    return s;
  }

  // World: gravity along -z, origin and zero yaw at the oldest body frame.
  Matrix3d R_w_c0 = Quaterniond::FromTwoVectors(al.gravity_c0, -Vector3d::UnitZ()).toRotationMatrix();
  const Matrix3d R_w_b0 = R_w_c0 * al.T_c0_body.front().rotationMatrix();
  const double yaw = std::atan2(R_w_b0(1, 0), R_w_b0(0, 0));
  R_w_c0 = AngleAxisd(-yaw, Vector3d::UnitZ()).toRotationMatrix() * R_w_c0;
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

}  // namespace stagvio::estimation
