#pragma once
/// \file image_frame.hpp
/// A camera image with its timestamp.

#include <cstdint>
#include <opencv2/core.hpp>

#include "stagvio/time.hpp"

namespace stagvio {

/// One grayscale camera image.
struct ImageFrame {
  Timestamp stamp = 0;   ///< exposure mid-point, ns, in the IMU's clock
  std::uint64_t seq = 0; ///< frame sequence number, increasing by one per camera frame
  cv::Mat image;         ///< CV_8UC1, width x height of the camera model
};

}  // namespace stagvio
