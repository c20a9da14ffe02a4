#include "frontend/affine_template.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>

namespace stagvio::frontend::klt {

bool sampleBilinear(const cv::Mat& image, double x, double y, double* value) {
  if (!(x >= 0.0 && y >= 0.0 && x <= image.cols - 1.0 && y <= image.rows - 1.0)) return false;
  const int x0 = std::min(static_cast<int>(x), image.cols - 2);
  const int y0 = std::min(static_cast<int>(y), image.rows - 2);
  const double ax = x - x0, ay = y - y0;
  const unsigned char* r0 = image.ptr<unsigned char>(y0) + x0;
  const unsigned char* r1 = image.ptr<unsigned char>(y0 + 1) + x0;
  *value = (1.0 - ay) * ((1.0 - ax) * r0[0] + ax * r0[1]) + ay * ((1.0 - ax) * r1[0] + ax * r1[1]);
  return true;
}

namespace {

// Mean and standard deviation; false for a flat patch.
bool moments(const std::vector<double>& v, double* mean, double* stddev) {
  double s = 0.0, s2 = 0.0;
  for (double x : v) s += x;
  *mean = s / static_cast<double>(v.size());
  for (double x : v) s2 += (x - *mean) * (x - *mean);
  *stddev = std::sqrt(s2 / static_cast<double>(v.size()));
  return *stddev > 1.0;  // grey levels: below one level of contrast nothing can be aligned
}

}  // namespace

bool AffineTemplate::capture(const cv::Mat& image, const Eigen::Vector2d& centre, int half) {
  valid_ = false;
  half_ = half;
  const int n = 2 * half + 1, m = n + 2;  // one extra ring for central differences
  std::vector<double> raw(static_cast<std::size_t>(m * m));
  for (int r = 0; r < m; ++r) {
    for (int c = 0; c < m; ++c) {
      if (!sampleBilinear(image, centre.x() + c - half - 1, centre.y() + r - half - 1,
                          &raw[static_cast<std::size_t>(r * m + c)]))
        return false;
    }
  }
  std::vector<double> inner(static_cast<std::size_t>(n * n));
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) inner[static_cast<std::size_t>(r * n + c)] = raw[static_cast<std::size_t>((r + 1) * m + c + 1)];
  double mean = 0.0, sd = 0.0;
  if (!moments(inner, &mean, &sd)) return false;
  values_.assign(inner.size(), 0.0f);
  sd_.resize(n * n, 6);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const std::size_t k = static_cast<std::size_t>(r * n + c);
      values_[k] = static_cast<float>((inner[k] - mean) / sd);
      const auto at = [&](int rr, int cc) { return raw[static_cast<std::size_t>(rr * m + cc)]; };
      const double gx = 0.5 * (at(r + 1, c + 2) - at(r + 1, c)) / sd;
      const double gy = 0.5 * (at(r + 2, c + 1) - at(r, c + 1)) / sd;
      const double x = c - half, y = r - half;
      // dW/dp at p = 0 for W(x; p) = [[1 + p0, p2], [p1, 1 + p3]] x + (p4, p5).
      sd_.row(static_cast<Eigen::Index>(k)) << gx * x, gy * x, gx * y, gy * y, gx, gy;
    }
  }
  const Eigen::Matrix<double, 6, 6> H = sd_.transpose() * sd_;
  Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(H);
  // A corner constrains all six parameters; an edge or a flat patch does not.
  if (lu.rank() < 6 || !(lu.rcond() > 1e-9)) return false;
  H_inv_ = lu.inverse();
  // Intensities were divided by sd, so one grey level of noise is 1 / sd.
  const Eigen::Matrix2d cov_t = H_inv_.bottomRightCorner<2, 2>();
  const double lmax = 0.5 * (cov_t.trace() + std::sqrt(std::pow(cov_t(0, 0) - cov_t(1, 1), 2) + 4.0 * cov_t(0, 1) * cov_t(0, 1)));
  position_std_px_ = std::sqrt(std::max(lmax, 0.0)) / sd;
  valid_ = true;
  return true;
}

AffineTemplate::Result AffineTemplate::align(const cv::Mat& image, const Eigen::Matrix2d& A0,
                                             const Eigen::Vector2d& centre0, int max_iterations,
                                             double epsilon_px) const {
  Result res;
  res.A = A0;
  res.centre = centre0;
  if (!valid_) return res;
  const int n = 2 * half_ + 1;
  std::vector<double> warped(static_cast<std::size_t>(n * n));
  bool converged = false;
  double mean = 0.0, sd = 0.0;
  const auto sample = [&]() {
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c) {
        const Eigen::Vector2d y = res.A * Eigen::Vector2d(c - half_, r - half_) + res.centre;
        if (!sampleBilinear(image, y.x(), y.y(), &warped[static_cast<std::size_t>(r * n + c)])) return false;
      }
    }
    return moments(warped, &mean, &sd);
  };
  for (int it = 0; it < max_iterations; ++it) {
    res.iterations = it + 1;
    if (!sample()) return res;
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    for (int k = 0; k < n * n; ++k) {
      const double e = (warped[static_cast<std::size_t>(k)] - mean) / sd - values_[static_cast<std::size_t>(k)];
      b += sd_.row(k).transpose() * e;
    }
    const Eigen::Matrix<double, 6, 1> dp = H_inv_ * b;
    // Inverse composition: W <- W o W(dp)^-1.
    Eigen::Matrix2d dA;
    dA << 1.0 + dp(0), dp(2), dp(1), 1.0 + dp(3);
    if (!(std::abs(dA.determinant()) > 1e-6)) return res;
    const Eigen::Matrix2d dA_inv = dA.inverse();
    const Eigen::Vector2d dt_inv = -dA_inv * dp.tail<2>();
    const Eigen::Vector2d centre = res.A * dt_inv + res.centre;
    res.A = res.A * dA_inv;
    const double step = (centre - res.centre).norm();
    res.centre = centre;
    if (!std::isfinite(step)) return res;
    if (step < epsilon_px) {
      converged = true;
      break;
    }
  }
  if (!converged || !sample()) return res;
  double dot = 0.0;
  for (int k = 0; k < n * n; ++k)
    dot += (warped[static_cast<std::size_t>(k)] - mean) / sd * values_[static_cast<std::size_t>(k)];
  res.zncc = dot / static_cast<double>(n * n);
  const Eigen::Vector2d sv = Eigen::JacobiSVD<Eigen::Matrix2d>(res.A).singularValues();
  res.ok = sv(1) > 0.25 && sv(0) < 4.0 && res.A.determinant() > 0.0;
  return res;
}

}  // namespace stagvio::frontend::klt
