#pragma once
// Scenes and runs shared by the KLT tracker's unit tests (test_front_end.cpp,
// test_klt_templates.cpp, test_klt_appearance_check.cpp): a 320x240 pinhole
// camera, homography warps of smooth textures, an approaching plane and a
// dark, noisy drifting plane.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "stagvio/frontend/anms_redistributor.hpp"
#include "stagvio/frontend/klt_feature_tracker.hpp"
#include "support/test_util.hpp"

namespace stagvio::frontend::klt_test {

constexpr double kF = 200.0;

inline CameraOptions options320() { return test::centredPinhole(320, 240, kF); }

inline std::shared_ptr<const CameraModel> camera320() { return makeCamera(options320()); }

inline Eigen::Matrix3d intrinsics() {
  Eigen::Matrix3d K;
  K << kF, 0, 160, 0, kF, 120, 0, 0, 1;
  return K;
}

inline cv::Mat toCv(const Eigen::Matrix3d& H) {
  cv::Mat m(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m.at<double>(i, j) = H(i, j);
  return m;
}

inline Eigen::Vector2d apply(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = H * p.homogeneous();
  return q.head<2>() / q.z();
}

/// out(H p) = img(p): the image seen after a motion with homography H.
inline cv::Mat warp(const cv::Mat& img, const Eigen::Matrix3d& H) {
  cv::Mat out;
  cv::warpPerspective(img, out, toCv(H), img.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(100));
  return out;
}

inline std::vector<cv::Point2f> gridPoints(int step, int margin, cv::Size size) {
  std::vector<cv::Point2f> pts;
  for (int y = margin; y < size.height - margin; y += step)
    for (int x = margin; x < size.width - margin; x += step) pts.emplace_back(static_cast<float>(x), static_cast<float>(y));
  return pts;
}

inline std::map<FeatureId, Eigen::Vector2d> byId(const Features& fs) {
  std::map<FeatureId, Eigen::Vector2d> m;
  for (const Feature& f : fs) m[f.id] = f.pixel;
  return m;
}

/// A texture without energy near the Nyquist frequency, so that resampling
/// it through a homography (bilinear) does not itself move the corners.
inline cv::Mat smoothTexture(cv::Size size, unsigned seed) {
  cv::Mat img = test::texturedImage(size, seed);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0);
  return img;
}

/// Mean distance, px, between each feature and the true image of where it
/// started, after `frames` frames approaching a textured plane (a zoom of
/// 2 % per frame about a point off the image centre: the patches grow, as
/// on a forward-moving camera), with new features refined or not.
inline double meanDriftWhileApproaching(int refine_half_px, int frames, bool templates = false,
                                 KltTrackStats* total = nullptr, bool homography = false) {
  const cv::Mat img = smoothTexture({320, 240}, 41);
  KltFeatureTrackerOptions ko;
  ko.ransac = false;  // a pure zoom: the fundamental matrix is degenerate
  if (templates) ko.template_refinement.emplace().homography = homography;
  KltFeatureTracker tracker(ko, camera320());
  tracker.track({0, 0, img});
  AnmsRedistributorOptions ao;
  ao.max_features = 80;
  ao.subpixel_refine_half_px = refine_half_px;
  tracker.add(AnmsRedistributor(ao).propose(img, cv::Mat(), {}));
  const auto start = byId(tracker.features());
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();
  for (int k = 1; k <= frames; ++k) {
    Eigen::Matrix3d step = Eigen::Matrix3d::Identity();
    step(0, 0) = step(1, 1) = 1.02;
    step(0, 2) = -0.02 * 130.0;  // zoom about (130, 110)
    step(1, 2) = -0.02 * 110.0;
    H = step * H;
    tracker.track({k * 50'000'000LL, static_cast<std::uint64_t>(k), warp(img, H)});
    if (total) {
      total->template_refined += tracker.lastStats().template_refined;
      total->template_refused += tracker.lastStats().template_refused;
      total->template_retaken += tracker.lastStats().template_retaken;
    }
  }
  double sum = 0.0;
  int n = 0;
  for (const Feature& f : tracker.features()) {
    sum += (f.pixel - apply(H, start.at(f.id))).norm();
    ++n;
  }
  EXPECT_GT(n, 30) << "too few features survived the approach";
  return n > 0 ? sum / n : 1e9;
}

/// Frame k of a dark, low-contrast plane drifting by (0.6, 0.35) px a frame
/// with fresh sensor noise each frame: the simulator's night (a texture at
/// ~20 % of day's contrast over a 8 DN floor, 3 DN of noise). `clean` holds
/// the drift-free texture, rendered at sub-pixel offsets by warpAffine.
inline cv::Mat darkNoisyFrame(const cv::Mat& clean, int k, double noise_dn) {
  cv::Mat moved;
  const cv::Mat A = (cv::Mat_<double>(2, 3) << 1, 0, 0.6 * k, 0, 1, 0.35 * k);
  cv::warpAffine(clean, moved, A, clean.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  cv::Mat noise(clean.size(), CV_32F);
  cv::RNG rng(1000 + static_cast<std::uint64_t>(k));
  rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_dn);
  cv::Mat out;
  cv::Mat(moved * 0.2 + 8.0 + noise).convertTo(out, CV_8U);  // rounds and saturates
  return out;
}

struct NoisyRun {
  int initial = 0, survivors = 0, lost_appearance = 0;
  double median_error_px = 0.0;
  KltTrackStats last;
};

inline NoisyRun trackDarkNoisy(bool adaptive, int frames, double noise_dn, bool appearance_check = false) {
  cv::Mat clean;
  smoothTexture({320, 240}, 41).convertTo(clean, CV_32F);
  KltFeatureTrackerOptions ko;
  ko.noise_adaptive = adaptive;
  if (appearance_check) ko.appearance_check.emplace();
  KltFeatureTracker t(ko, camera320());
  const cv::Mat first = darkNoisyFrame(clean, 0, noise_dn);
  t.track({0, 0, first});
  t.add(gridPoints(16, 24, {320, 240}));
  const auto start = byId(t.features());
  NoisyRun r;
  r.initial = static_cast<int>(start.size());
  for (int k = 1; k < frames; ++k) {
    t.track({50'000'000LL * k, static_cast<std::uint64_t>(k), darkNoisyFrame(clean, k, noise_dn)});
    r.lost_appearance += t.lastStats().lost_appearance;
  }
  r.last = t.lastStats();
  std::vector<double> err;
  for (const Feature& f : t.features()) {
    const Eigen::Vector2d truth = start.at(f.id) + Eigen::Vector2d(0.6, 0.35) * (frames - 1);
    err.push_back((f.pixel - truth).norm());
  }
  r.survivors = static_cast<int>(err.size());
  std::sort(err.begin(), err.end());
  r.median_error_px = err.empty() ? 1e9 : err[err.size() / 2];
  return r;
}

}  // namespace stagvio::frontend::klt_test
