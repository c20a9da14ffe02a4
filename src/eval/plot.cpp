// PNG plots drawn with OpenCV primitives.
#include "stagvio/eval/plot.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "internal/validation.hpp"

namespace stagvio::eval {

Status PlotOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(width_px >= 200 && width_px <= 8000, "PlotOptions", "width_px", "in [200, 8000]", width_px);
  STAGVIO_REQUIRE_FIELD(height_px >= 200 && height_px <= 8000, "PlotOptions", "height_px", "in [200, 8000]", height_px);
  return Status::Ok();
}

namespace {

const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(225, 225, 225);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// Tableau-like palette (BGR).
cv::Scalar colour(std::size_t i) {
  static const cv::Scalar k[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214},
                                 {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {34, 189, 188}};
  return k[i % (sizeof k / sizeof k[0])];
}

double niceStep(double range, int target_ticks) {
  if (!(range > 0.0)) return 1.0;
  const double raw = range / target_ticks;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0) * mag;
}

std::string tickLabel(double v, double step) {
  std::ostringstream os;
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
  os << std::fixed << std::setprecision(decimals) << (std::fabs(v) < 1e-12 ? 0.0 : v);
  return os.str();
}

// A plotting area with data limits, mapping data to pixels.
class Axes {
 public:
  Axes(cv::Mat* img, double x0, double x1, double y0, double y1, bool equal_scale) : img_(img) {
    if (!(x1 > x0)) { x0 -= 0.5; x1 += 0.5; }
    if (!(y1 > y0)) { y0 -= 0.5; y1 += 0.5; }
    const double padx = 0.04 * (x1 - x0);
    const double pady = 0.04 * (y1 - y0);
    x0_ = x0 - padx; x1_ = x1 + padx; y0_ = y0 - pady; y1_ = y1 + pady;
    area_ = cv::Rect(90, 60, img->cols - 90 - 30, img->rows - 60 - 70);
    if (equal_scale) {
      const double sx = area_.width / (x1_ - x0_);
      const double sy = area_.height / (y1_ - y0_);
      if (sx > sy) {
        const double extra = (area_.width / sy - (x1_ - x0_)) / 2;
        x0_ -= extra; x1_ += extra;
      } else {
        const double extra = (area_.height / sx - (y1_ - y0_)) / 2;
        y0_ -= extra; y1_ += extra;
      }
    }
  }
  cv::Point px(double x, double y) const {
    return {static_cast<int>(std::lround(area_.x + (x - x0_) / (x1_ - x0_) * area_.width)),
            static_cast<int>(std::lround(area_.y + area_.height - (y - y0_) / (y1_ - y0_) * area_.height))};
  }
  void frame(const std::string& title, const std::string& xlabel, const std::string& ylabel,
             bool x_ticks = true) const {
    const double sx = niceStep(x1_ - x0_, 8);
    const double sy = niceStep(y1_ - y0_, 8);
    for (double x = std::ceil(x0_ / sx) * sx; x_ticks && x <= x1_; x += sx) {
      const cv::Point a = px(x, y0_);
      cv::line(*img_, a, px(x, y1_), kGrid, 1);
      cv::putText(*img_, tickLabel(x, sx), {a.x - 12, a.y + 20}, kFont, 0.45, kBlack, 1, cv::LINE_AA);
    }
    for (double y = std::ceil(y0_ / sy) * sy; y <= y1_; y += sy) {
      const cv::Point a = px(x0_, y);
      cv::line(*img_, a, px(x1_, y), kGrid, 1);
      cv::putText(*img_, tickLabel(y, sy), {a.x - 60, a.y + 5}, kFont, 0.45, kBlack, 1, cv::LINE_AA);
    }
    cv::rectangle(*img_, area_, kBlack, 1);
    cv::putText(*img_, title, {area_.x, 35}, kFont, 0.7, kBlack, 2, cv::LINE_AA);
    cv::putText(*img_, xlabel, {area_.x + area_.width / 2 - 40, img_->rows - 20}, kFont, 0.55, kBlack, 1, cv::LINE_AA);
    cv::putText(*img_, ylabel, {10, area_.y - 12}, kFont, 0.55, kBlack, 1, cv::LINE_AA);
  }
  void polyline(const std::vector<cv::Point2d>& pts, const cv::Scalar& c, int thickness, bool dashed) const {
    double carry = 0.0;  // dash phase along the polyline, px
    for (std::size_t i = 1; i < pts.size(); ++i) {
      const cv::Point a = px(pts[i - 1].x, pts[i - 1].y);
      const cv::Point b = px(pts[i].x, pts[i].y);
      if (!dashed) {
        cv::line(*img_, a, b, c, thickness, cv::LINE_AA);
        continue;
      }
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      for (double s = 0.0; s < len;) {
        const double phase = std::fmod(carry + s, 14.0);
        const double seg = std::min(len - s, phase < 8.0 ? 8.0 - phase : 14.0 - phase);
        if (phase < 8.0) {
          const cv::Point2d u((b.x - a.x) / len, (b.y - a.y) / len);
          cv::line(*img_, cv::Point(a) + cv::Point(u * s), cv::Point(a) + cv::Point(u * (s + seg)), c, thickness,
                   cv::LINE_AA);
        }
        s += std::max(seg, 1e-3);
      }
      carry = std::fmod(carry + len, 14.0);
    }
  }
  const cv::Rect& area() const { return area_; }

 private:
  cv::Mat* img_;
  double x0_, x1_, y0_, y1_;
  cv::Rect area_;
};

void legend(cv::Mat* img, const cv::Rect& area, const std::vector<std::pair<std::string, cv::Scalar>>& items,
            const std::vector<bool>& dashed) {
  int w = 0;
  for (const auto& it : items) w = std::max(w, cv::getTextSize(it.first, kFont, 0.5, 1, nullptr).width);
  const cv::Rect box(area.x + area.width - w - 70, area.y + 10, w + 60, 24 * static_cast<int>(items.size()) + 8);
  cv::rectangle(*img, box, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(*img, box, cv::Scalar(160, 160, 160), 1);
  for (std::size_t i = 0; i < items.size(); ++i) {
    const int y = box.y + 18 + 24 * static_cast<int>(i);
    if (dashed[i]) {
      for (int x = box.x + 8; x < box.x + 38; x += 12) cv::line(*img, {x, y - 4}, {x + 7, y - 4}, items[i].second, 2);
    } else {
      cv::line(*img, {box.x + 8, y - 4}, {box.x + 38, y - 4}, items[i].second, 2, cv::LINE_AA);
    }
    cv::putText(*img, items[i].first, {box.x + 46, y}, kFont, 0.5, kBlack, 1, cv::LINE_AA);
  }
}

void save(const std::string& path, const cv::Mat& img) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw IoError(path + ": cannot write PNG (" + e.what() + ")");
  }
  if (!ok) throw IoError(path + ": cannot write PNG");
}

cv::Mat canvas(const PlotOptions& o) {
  throwIfError(o.validate());
  return cv::Mat(o.height_px, o.width_px, CV_8UC3, cv::Scalar(255, 255, 255));
}

}  // namespace

void plotTrajectoriesTopDown(const Trajectory& gt, const std::vector<EvalResult>& results, const std::string& png_path,
                             const PlotOptions& options) {
  cv::Mat img = canvas(options);
  // "Top-down" = the two axes along which the ground truth extends most (x-y
  // for EuRoC / OpenLORIS with z up, x-z for KITTI's camera frame with y down).
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Pose3& p : gt.T_world_body) {
    lo = lo.cwiseMin(p.translation());
    hi = hi.cwiseMax(p.translation());
  }
  const Eigen::Vector3d range = hi - lo;
  int drop = 2;  // the axis with the smallest extent is the "up" axis
  if (gt.size() > 1) {
    if (range.x() <= range.y() && range.x() <= range.z()) drop = 0;
    else if (range.y() <= range.x() && range.y() <= range.z()) drop = 1;
  }
  const int ix = drop == 0 ? 1 : 0;
  const int iy = drop == 2 ? 1 : 2;
  static const char* kAxis[3] = {"x [m]", "y [m]", "z [m]"};
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto extend = [&](const Eigen::Vector3d& p) {
    x0 = std::min(x0, p(ix)); x1 = std::max(x1, p(ix)); y0 = std::min(y0, p(iy)); y1 = std::max(y1, p(iy));
  };
  for (const Pose3& p : gt.T_world_body) extend(p.translation());
  for (const EvalResult& r : results)
    for (const Pose3& p : r.est_full_aligned.T_world_body) extend(p.translation());
  if (!std::isfinite(x0)) { x0 = y0 = -1; x1 = y1 = 1; }
  Axes ax(&img, x0, x1, y0, y1, true);
  ax.frame("Trajectories, top view (aligned)", kAxis[ix], kAxis[iy]);
  auto xy = [ix, iy](const std::vector<Pose3>& poses) {
    std::vector<cv::Point2d> v;
    for (const Pose3& p : poses) v.emplace_back(p.translation()(ix), p.translation()(iy));
    return v;
  };
  std::vector<std::pair<std::string, cv::Scalar>> items{{"ground truth", kBlack}};
  std::vector<bool> dashed{true};
  for (std::size_t i = 0; i < results.size(); ++i) {
    ax.polyline(xy(results[i].est_full_aligned.T_world_body), colour(i), 2, false);
    items.emplace_back(results[i].name, colour(i));
    dashed.push_back(false);
  }
  ax.polyline(xy(gt.T_world_body), kBlack, 2, true);
  legend(&img, ax.area(), items, dashed);
  save(png_path, img);
}

void plotErrorOverTime(const std::vector<EvalResult>& results, const std::string& png_path, const PlotOptions& options) {
  cv::Mat img = canvas(options);
  Timestamp t0 = std::numeric_limits<Timestamp>::max();
  double tmax = 0.0, emax = 0.0;
  for (const EvalResult& r : results)
    if (!r.stamps.empty()) t0 = std::min(t0, r.stamps.front());
  for (const EvalResult& r : results) {
    for (std::size_t k = 0; k < r.stamps.size(); ++k) {
      tmax = std::max(tmax, r.matched_by_index ? static_cast<double>(k) : toSeconds(r.stamps[k] - t0));
      emax = std::max(emax, r.ate_errors.translation_m[k]);
    }
  }
  Axes ax(&img, 0.0, tmax, 0.0, emax, false);
  const bool by_index = !results.empty() && results.front().matched_by_index;
  ax.frame("Absolute trajectory error over time", by_index ? "pose index" : "t - t0 [s]", "ATE [m]");
  std::vector<std::pair<std::string, cv::Scalar>> items;
  for (std::size_t i = 0; i < results.size(); ++i) {
    std::vector<cv::Point2d> pts;
    const EvalResult& r = results[i];
    for (std::size_t k = 0; k < r.stamps.size(); ++k) {
      pts.emplace_back(r.matched_by_index ? static_cast<double>(k) : toSeconds(r.stamps[k] - t0), r.ate_errors.translation_m[k]);
    }
    ax.polyline(pts, colour(i), 2, false);
    items.emplace_back(r.name, colour(i));
  }
  legend(&img, ax.area(), items, std::vector<bool>(items.size(), false));
  save(png_path, img);
}

void plotErrorDistribution(const std::vector<EvalResult>& results, const std::string& png_path,
                           const PlotOptions& options) {
  cv::Mat img = canvas(options);
  double emax = 0.0;
  for (const EvalResult& r : results) emax = std::max(emax, r.ate.max);
  const double n = static_cast<double>(std::max<std::size_t>(results.size(), 1));
  Axes ax(&img, 0.0, n, 0.0, std::isfinite(emax) ? emax : 1.0, false);
  ax.frame("Per-pose ATE distribution (box p25-p75, whiskers p5-p95, x max, <> RMSE)", "method", "ATE [m]", false);
  for (std::size_t i = 0; i < results.size(); ++i) {
    const EvalResult& r = results[i];
    if (r.ate.n == 0) continue;
    const double c = static_cast<double>(i) + 0.5;
    const double hw = 0.2;
    const std::vector<double>& e = r.ate_errors.translation_m;
    const double p5 = percentile(e, 5), p25 = percentile(e, 25), p75 = percentile(e, 75), p95 = percentile(e, 95);
    const cv::Scalar col = colour(i);
    cv::rectangle(img, cv::Rect(ax.px(c - hw, p75), ax.px(c + hw, p25)), col * 0.35 + cv::Scalar(166, 166, 166),
                  cv::FILLED);
    cv::rectangle(img, cv::Rect(ax.px(c - hw, p75), ax.px(c + hw, p25)), col, 2);
    cv::line(img, ax.px(c - hw, r.ate.median), ax.px(c + hw, r.ate.median), kBlack, 2);
    cv::line(img, ax.px(c, p75), ax.px(c, p95), col, 2);
    cv::line(img, ax.px(c, p25), ax.px(c, p5), col, 2);
    cv::line(img, ax.px(c - hw / 2, p95), ax.px(c + hw / 2, p95), col, 2);
    cv::line(img, ax.px(c - hw / 2, p5), ax.px(c + hw / 2, p5), col, 2);
    cv::drawMarker(img, ax.px(c, r.ate.max), col, cv::MARKER_TILTED_CROSS, 12, 2);
    cv::drawMarker(img, ax.px(c, r.ate.rmse), kBlack, cv::MARKER_DIAMOND, 12, 2);
    const cv::Point lp = ax.px(c, 0.0);
    const int tw = cv::getTextSize(r.name, kFont, 0.5, 1, nullptr).width;
    cv::putText(img, r.name, {lp.x - tw / 2, ax.area().y + ax.area().height + 22}, kFont, 0.5, kBlack, 1, cv::LINE_AA);
  }
  save(png_path, img);
}

}  // namespace stagvio::eval
