#pragma once
// Helpers shared by the unit tests.

#include <unistd.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "stagvio/core/camera.hpp"

namespace stagvio::test {

/// A distortion-free pinhole camera of `width` x `height` px with focal
/// length `f` px and the principal point at the image centre.
inline CameraOptions centredPinhole(int width, int height, double f) {
  CameraOptions o;
  o.image_width = width;
  o.image_height = height;
  o.fx = o.fy = f;
  o.cx = width / 2.0;
  o.cy = height / 2.0;
  return o;
}

/// The message of the `E` that `f()` throws, or "" when it throws none.
template <typename E, typename F>
std::string messageOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "";
}

/// A random, corner-rich texture (blurred blobs and rectangles).
inline cv::Mat texturedImage(cv::Size size, unsigned seed = 1) {
  std::mt19937 rng(seed);
  cv::Mat img(size, CV_8UC1, cv::Scalar(100));
  std::uniform_int_distribution<int> ux(0, size.width - 1), uy(0, size.height - 1), ur(3, 14), ug(0, 255);
  const int blobs = size.area() / 300;
  for (int i = 0; i < blobs; ++i) {
    const cv::Point c(ux(rng), uy(rng));
    if (i % 2 == 0) {
      cv::circle(img, c, ur(rng), cv::Scalar(ug(rng)), cv::FILLED, cv::LINE_AA);
    } else {
      cv::rectangle(img, c, c + cv::Point(ur(rng), ur(rng)), cv::Scalar(ug(rng)), cv::FILLED);
    }
  }
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

/// `img` shifted by an integer (dx, dy): out(x, y) = img(x - dx, y - dy).
inline cv::Mat shifted(const cv::Mat& img, int dx, int dy) {
  cv::Mat out(img.size(), img.type(), cv::Scalar(100));
  const cv::Rect src = cv::Rect(-dx, -dy, img.cols, img.rows) & cv::Rect(0, 0, img.cols, img.rows);
  img(src).copyTo(out(cv::Rect(src.x + dx, src.y + dy, src.width, src.height)));
  return out;
}

/// A scratch folder <tmp>/stagvio_<name>_<pid>, removed first (a leftover
/// of an earlier run never leaks in) and created again when `create`.
inline std::filesystem::path freshTempDir(const std::string& name, bool create = true) {
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() / ("stagvio_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  if (create) std::filesystem::create_directories(p);
  return p;
}

}  // namespace stagvio::test

#include <cstdlib>
#include <filesystem>
#include <string>

namespace stagvio::test {

/// The source tree the tests were built from (tests/support/test_paths.cpp:
/// the one file that carries the path, so the others compile identically in
/// any checkout and a compiler cache shares them).
std::string sourceDir();

/// tests/models (the committed tiny ONNX/Darknet models).
inline std::string modelsDir() { return sourceDir() + "/tests/models"; }

/// The shared material (../shared) or "" when absent: STAGVIO_SHARED_DIR, else
/// ${STAGVIO_SOURCE_DIR}/../shared, else the build's source tree/../shared.
inline std::string sharedDir() {
  std::string d;
  if (const char* e = std::getenv("STAGVIO_SHARED_DIR")) {
    d = e;
  } else if (const char* s = std::getenv("STAGVIO_SOURCE_DIR")) {
    d = std::string(s) + "/../shared";
  } else {
    d = sourceDir() + "/../shared";
  }
  return std::filesystem::is_directory(d) ? d : std::string();
}

/// ../shared/data/<sub>, or "" when absent.
inline std::string sharedDataDir(const std::string& sub) {
  const std::string root = sharedDir();
  if (root.empty()) return {};
  const std::string d = root + "/data/" + sub;
  return std::filesystem::is_directory(d) ? d : std::string();
}

}  // namespace stagvio::test
