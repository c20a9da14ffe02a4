// Umeyama SE(3)/Sim(3) and position+yaw alignment (definitions: alignment.hpp).
#include "stagvio/eval/alignment.hpp"

#include <Eigen/SVD>
#include <cmath>

#include "internal/validation.hpp"

namespace stagvio::eval {

const char* toString(AlignmentMethod method) {
  switch (method) {
    case AlignmentMethod::kNone: return "none";
    case AlignmentMethod::kSE3: return "se3";
    case AlignmentMethod::kSim3: return "sim3";
    case AlignmentMethod::kPosYaw: return "posyaw";
  }
  return "?";
}

bool parseAlignmentMethod(const std::string& name, AlignmentMethod* method) {
  for (AlignmentMethod m : {AlignmentMethod::kNone, AlignmentMethod::kSE3, AlignmentMethod::kSim3,
                            AlignmentMethod::kPosYaw}) {
    if (name == toString(m)) {
      *method = m;
      return true;
    }
  }
  return false;
}

Status AlignmentOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(first_n >= 0, "AlignmentOptions", "first_n", ">= 0 (0 = all pairs)", first_n);
  return Status::Ok();
}

namespace {
void checkSizes(const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt) {
  if (est.cols() != gt.cols() || est.cols() == 0) {
    throw InvalidArgumentError("alignment: need the same non-zero number of est and gt positions (got " +
                               std::to_string(est.cols()) + " and " + std::to_string(gt.cols()) + ")");
  }
}
}  // namespace

Similarity3 umeyamaAlignment(const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt, bool with_scale) {
  checkSizes(est, gt);
  const double n = static_cast<double>(est.cols());
  const Eigen::Vector3d mu_est = est.rowwise().mean();
  const Eigen::Vector3d mu_gt = gt.rowwise().mean();
  const Eigen::Matrix3Xd a = est.colwise() - mu_est;
  const Eigen::Matrix3Xd b = gt.colwise() - mu_gt;
  const double sigma2_est = a.squaredNorm() / n;
  const Eigen::Matrix3d C = b * a.transpose() / n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d W = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) W(2, 2) = -1.0;
  Similarity3 s;
  s.R = svd.matrixU() * W * svd.matrixV().transpose();
  s.scale = (with_scale && sigma2_est > 0.0) ? (svd.singularValues().asDiagonal() * W).trace() / sigma2_est : 1.0;
  s.t = mu_gt - s.scale * s.R * mu_est;
  return s;
}

Similarity3 positionYawAlignment(const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt) {
  checkSizes(est, gt);
  const Eigen::Vector3d mu_est = est.rowwise().mean();
  const Eigen::Vector3d mu_gt = gt.rowwise().mean();
  double sin_sum = 0.0;
  double cos_sum = 0.0;
  for (Eigen::Index i = 0; i < est.cols(); ++i) {
    const Eigen::Vector3d a = est.col(i) - mu_est;
    const Eigen::Vector3d b = gt.col(i) - mu_gt;
    sin_sum += a.x() * b.y() - a.y() * b.x();
    cos_sum += a.x() * b.x() + a.y() * b.y();
  }
  const double yaw = std::atan2(sin_sum, cos_sum);
  Similarity3 s;
  s.R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  s.t = mu_gt - s.R * mu_est;
  return s;
}

Similarity3 computeAlignment(const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt, const AlignmentOptions& options) {
  throwIfError(options.validate());
  checkSizes(est, gt);
  const Eigen::Index n = (options.first_n > 0 && options.first_n < est.cols()) ? options.first_n : est.cols();
  const Eigen::Matrix3Xd e = est.leftCols(n);
  const Eigen::Matrix3Xd g = gt.leftCols(n);
  switch (options.method) {
    case AlignmentMethod::kNone: return Similarity3{};
    case AlignmentMethod::kSE3: return umeyamaAlignment(e, g, false);
    case AlignmentMethod::kSim3: return umeyamaAlignment(e, g, true);
    case AlignmentMethod::kPosYaw: return positionYawAlignment(e, g);
  }
  return Similarity3{};
}

}  // namespace stagvio::eval
