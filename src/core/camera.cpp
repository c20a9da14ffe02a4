#include "stagvio/core/camera.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "internal/validation.hpp"

namespace stagvio {

namespace {
constexpr int kMaxUndistortIterations = 30;
// Convergence on the normalized plane; at f = 500 px this is 5e-7 px.
constexpr double kUndistortTolerance = 1e-9;
}  // namespace

namespace {

/// The radial part of the distortion, distorted radius (or angle, for
/// KANNALA_BRANDT) as a function of the undistorted one.
double radialDistortion(const CameraOptions& o, double r) {
  const auto& k = o.distortion;
  if (o.model_type == "KANNALA_BRANDT") {  // theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8)
    const double t2 = r * r;
    return r * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
  }
  const double r2 = r * r;
  return r * (1.0 + r2 * (k[0] + r2 * k[1]));
}

/// Each image corner's distorted radius must come from an undistorted one
/// on a stretch where the distortion is still increasing (no fold), at most
/// 5 x larger or smaller: a distortion that folds the image, or moves its
/// corners by that much, is not a lens but a typo or a wrong unit.
Status checkDistortionPlausible(const CameraOptions& o) {
  const bool kb = o.model_type == "KANNALA_BRANDT";
  double rd_max = 0.0;
  for (const double u : {0.0, static_cast<double>(o.image_width)})
    for (const double v : {0.0, static_cast<double>(o.image_height)}) {
      const double x = (u - o.cx) / o.fx, y = (v - o.cy) / o.fy;
      rd_max = std::max(rd_max, std::hypot(x, y));  // KANNALA_BRANDT: the distorted angle theta_d
    }
  if (rd_max <= 0.0) return Status::Ok();
  // A pinhole's corner at a normalized radius above 10 sees 84 deg off axis:
  // the focal length, not the distortion, is wrong.
  if (!kb && rd_max > 10.0) {
    std::ostringstream os;
    os << "CameraOptions.fx: too short for a pinhole: the image corners lie at a normalized radius of " << rd_max
       << " (over 84 deg off the axis; got fx " << o.fx << ", fy " << o.fy << " for a " << o.image_width << "x"
       << o.image_height << " image)";
    return Status::InvalidArgument(os.str());
  }
  const char* which = kb ? "k1..k4 (distortion)" : "k1, k2 (distortion_parameters)";
  // Walk the undistorted radius up from 0 while the distortion increases.
  const double r_top = kb ? 3.0 : 5.0 * rd_max;
  constexpr int kSteps = 2000;
  double prev = 0.0;
  for (int i = 1; i <= kSteps; ++i) {
    const double r = r_top * i / kSteps;
    const double d = radialDistortion(o, r);
    if (!(d > prev)) {
      std::ostringstream os;
      os << "CameraOptions.distortion[0]: must not fold the image: with " << which
         << " the distortion stops increasing at an undistorted radius of " << r << ", before the image corner's "
         << rd_max << " is reached (got k = " << o.distortion[0] << ", " << o.distortion[1] << ", " << o.distortion[2]
         << ", " << o.distortion[3] << ")";
      return Status::InvalidArgument(os.str());
    }
    if (d >= rd_max) {
      const double ratio = rd_max / r;
      if (ratio > 5.0 || ratio < 0.2) break;
      return Status::Ok();
    }
    prev = d;
  }
  std::ostringstream os;
  os << "CameraOptions.distortion[0]: must move the image corners by less than 5x: with " << which
     << " the corner's distorted radius " << rd_max << " comes from no undistorted radius within 5x of it (got k = "
     << o.distortion[0] << ", " << o.distortion[1] << ", " << o.distortion[2] << ", " << o.distortion[3] << ")";
  return Status::InvalidArgument(os.str());
}

}  // namespace

Status CameraOptions::validate() const {
  constexpr const char* kOwner = "CameraOptions";
  STAGVIO_REQUIRE_FIELD(model_type == "PINHOLE" || model_type == "KANNALA_BRANDT", kOwner, "model_type",
                        "PINHOLE or KANNALA_BRANDT", model_type);
  STAGVIO_REQUIRE_FIELD(image_width >= 16 && image_width <= 16384, kOwner, "image_width",
                        "in [16, 16384] px", image_width);
  STAGVIO_REQUIRE_FIELD(image_height >= 16 && image_height <= 16384, kOwner, "image_height",
                        "in [16, 16384] px", image_height);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(fx), kOwner, "fx", "> 0 px", fx);
  STAGVIO_REQUIRE_FIELD(detail::finitePositive(fy), kOwner, "fy", "> 0 px", fy);
  STAGVIO_REQUIRE_FIELD(std::isfinite(cx), kOwner, "cx", "finite", cx);
  STAGVIO_REQUIRE_FIELD(std::isfinite(cy), kOwner, "cy", "finite", cy);
  for (std::size_t i = 0; i < distortion.size(); ++i) {
    if (!std::isfinite(distortion[i])) {
      const std::string field = "distortion[" + std::to_string(i) + "]";
      return detail::invalidField(kOwner, field.c_str(), "finite", distortion[i]);
    }
  }
  // Plausibility: what no real camera has and what otherwise fails late
  // (a principal point far outside the image broke the prompt tracker's
  // homography 48 frames in) or silently (k1 = 1e6 gave a 1.8 m ATE).
  STAGVIO_REQUIRE_FIELD(cx >= 0.0 && cx <= image_width, kOwner, "cx", "inside the image, [0, image_width] px", cx);
  STAGVIO_REQUIRE_FIELD(cy >= 0.0 && cy <= image_height, kOwner, "cy", "inside the image, [0, image_height] px", cy);
  // Between a 0.6 deg and a 178 deg field of view across the image.
  STAGVIO_REQUIRE_FIELD(fx >= 0.01 * image_width && fx <= 100.0 * image_width, kOwner, "fx",
                        "in [0.01, 100] x image_width px", fx);
  STAGVIO_REQUIRE_FIELD(fy >= 0.01 * image_height && fy <= 100.0 * image_height, kOwner, "fy",
                        "in [0.01, 100] x image_height px", fy);
  STAGVIO_REQUIRE_FIELD(fy >= 0.2 * fx && fy <= 5.0 * fx, kOwner, "fy", "within [0.2, 5] x fx (pixel aspect ratio)", fy);
  if (model_type == "PINHOLE") {
    // Tangential terms of real lenses stay below ~0.01.
    STAGVIO_REQUIRE_FIELD(std::abs(distortion[2]) <= 0.1, kOwner, "distortion[2]", "in [-0.1, 0.1] (tangential p1)",
                          distortion[2]);
    STAGVIO_REQUIRE_FIELD(std::abs(distortion[3]) <= 0.1, kOwner, "distortion[3]", "in [-0.1, 0.1] (tangential p2)",
                          distortion[3]);
  }
  return checkDistortionPlausible(*this);
}

CameraModel::~CameraModel() = default;

bool CameraModel::inImage(const Eigen::Vector2d& pixel, double border) const {
  // Pixel centres run from 0 to width-1; allow up to half a pixel outside.
  return pixel.allFinite() && pixel.x() >= border - 0.5 && pixel.y() >= border - 0.5 &&
         pixel.x() <= width_ - 0.5 - border && pixel.y() <= height_ - 0.5 - border;
}

// ---------------------------------------------------------------------------
// PinholeRadTanCamera
// ---------------------------------------------------------------------------

namespace {
const CameraOptions& checked(const CameraOptions& o, const char* expected_type) {
  throwIfError(o.validate());
  if (o.model_type != expected_type) {
    throw InvalidArgumentError(std::string("CameraOptions.model_type: expected ") + expected_type +
                               ", got " + o.model_type);
  }
  return o;
}
}  // namespace

PinholeRadTanCamera::PinholeRadTanCamera(const CameraOptions& o)
    : CameraModel(checked(o, "PINHOLE").image_width, o.image_height),
      fx_(o.fx), fy_(o.fy), cx_(o.cx), cy_(o.cy),
      k1_(o.distortion[0]), k2_(o.distortion[1]), p1_(o.distortion[2]), p2_(o.distortion[3]) {}

Eigen::Vector2d PinholeRadTanCamera::distort(const Eigen::Vector2d& p) const {
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + k1_ * r2 + k2_ * r2 * r2;
  return {x * radial + 2.0 * p1_ * x * y + p2_ * (r2 + 2.0 * x * x),
          y * radial + p1_ * (r2 + 2.0 * y * y) + 2.0 * p2_ * x * y};
}

bool PinholeRadTanCamera::undistort(const Eigen::Vector2d& xd, Eigen::Vector2d* xy) const {
  Eigen::Vector2d p = xd;  // the distortion is small near the centre: a good start
  for (int it = 0; it < kMaxUndistortIterations; ++it) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + k1_ * r2 + k2_ * r2 * r2;
    const double dradial = k1_ + 2.0 * k2_ * r2;  // d radial / d r2
    Eigen::Matrix2d J;
    J(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * p1_ * y + 6.0 * p2_ * x;
    J(0, 1) = 2.0 * x * y * dradial + 2.0 * p1_ * x + 2.0 * p2_ * y;
    J(1, 0) = J(0, 1);
    J(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * p1_ * y + 2.0 * p2_ * x;
    const Eigen::Vector2d r = distort(p) - xd;
    if (r.norm() < kUndistortTolerance) {
      *xy = p;
      return true;
    }
    const double det = J.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-12) return false;
    p -= J.inverse() * r;
    if (!p.allFinite()) return false;
  }
  if ((distort(p) - xd).norm() < 1e3 * kUndistortTolerance) {
    *xy = p;
    return true;
  }
  return false;
}

bool PinholeRadTanCamera::project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* pixel) const {
  if (!p_cam.allFinite() || p_cam.z() <= 1e-9) return false;
  const Eigen::Vector2d d = distort(p_cam.head<2>() / p_cam.z());
  *pixel = {fx_ * d.x() + cx_, fy_ * d.y() + cy_};
  return pixel->allFinite();
}

bool PinholeRadTanCamera::unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing) const {
  if (!pixel.allFinite()) return false;
  const Eigen::Vector2d xd((pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_);
  Eigen::Vector2d xy;
  if (!undistort(xd, &xy)) return false;
  *bearing = Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
  return true;
}

// ---------------------------------------------------------------------------
// EquidistantCamera
// ---------------------------------------------------------------------------

EquidistantCamera::EquidistantCamera(const CameraOptions& o)
    : CameraModel(checked(o, "KANNALA_BRANDT").image_width, o.image_height),
      fx_(o.fx), fy_(o.fy), cx_(o.cx), cy_(o.cy),
      k1_(o.distortion[0]), k2_(o.distortion[1]), k3_(o.distortion[2]), k4_(o.distortion[3]) {
  // theta_d must increase with theta for the model to be invertible: find the
  // first angle where its derivative stops being positive.
  max_theta_ = M_PI;
  constexpr double kStep = 1e-3;
  for (double t = 0.0; t < M_PI; t += kStep) {
    const double t2 = t * t;
    const double d = 1.0 + t2 * (3.0 * k1_ + t2 * (5.0 * k2_ + t2 * (7.0 * k3_ + t2 * 9.0 * k4_)));
    if (d <= 0.0) {
      max_theta_ = t;
      break;
    }
  }
}

double EquidistantCamera::distortTheta(double t) const {
  const double t2 = t * t;
  return t * (1.0 + t2 * (k1_ + t2 * (k2_ + t2 * (k3_ + t2 * k4_))));
}

bool EquidistantCamera::project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* pixel) const {
  if (!p_cam.allFinite() || p_cam.norm() < 1e-12) return false;
  const double r = p_cam.head<2>().norm();
  const double theta = std::atan2(r, p_cam.z());
  if (theta >= max_theta_) return false;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  if (r > 1e-12) {
    m = (distortTheta(theta) / r) * p_cam.head<2>();
  }
  *pixel = {fx_ * m.x() + cx_, fy_ * m.y() + cy_};
  return pixel->allFinite();
}

bool EquidistantCamera::unproject(const Eigen::Vector2d& pixel, Eigen::Vector3d* bearing) const {
  if (!pixel.allFinite()) return false;
  const Eigen::Vector2d m((pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_);
  const double theta_d = m.norm();
  if (theta_d < 1e-12) {
    *bearing = Eigen::Vector3d::UnitZ();
    return true;
  }
  double theta = std::min(theta_d, max_theta_);
  bool converged = false;
  for (int it = 0; it < kMaxUndistortIterations; ++it) {
    const double t2 = theta * theta;
    const double f = distortTheta(theta) - theta_d;
    if (std::abs(f) < kUndistortTolerance) {
      converged = true;
      break;
    }
    const double df = 1.0 + t2 * (3.0 * k1_ + t2 * (5.0 * k2_ + t2 * (7.0 * k3_ + t2 * 9.0 * k4_)));
    if (df <= 0.0) return false;
    theta = std::clamp(theta - f / df, 0.0, max_theta_);
  }
  if (!converged || theta >= max_theta_) return false;
  const double s = std::sin(theta) / theta_d;
  *bearing = Eigen::Vector3d(s * m.x(), s * m.y(), std::cos(theta));
  return true;
}

std::unique_ptr<CameraModel> makeCamera(const CameraOptions& options) {
  throwIfError(options.validate());
  if (options.model_type == "PINHOLE") return std::make_unique<PinholeRadTanCamera>(options);
  return std::make_unique<EquidistantCamera>(options);
}

}  // namespace stagvio
