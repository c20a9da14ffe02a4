#pragma once
/// \file core/image_frame.hpp
/// A camera image with its timestamp.

#include <cstdint>
#include <opencv2/core.hpp>
#include <utility>

#include "stagvio/core/time.hpp"

namespace stagvio {

/// One grayscale camera image.
struct ImageFrame {
  ImageFrame() = default;
  /// `image_cam1` empty: a monocular frame.
  ImageFrame(Timestamp stamp_, std::uint64_t seq_, cv::Mat image_, cv::Mat image_cam1_ = cv::Mat())
      : stamp(stamp_), seq(seq_), image(std::move(image_)), image_cam1(std::move(image_cam1_)) {}

  /// Exposure mid-point, ns, in the camera's clock. The estimator places the
  /// frame at stamp + td in the IMU clock (Config::td, t_imu = t_cam + td);
  /// with td = 0 (the default) the two clocks are the same.
  Timestamp stamp = 0;
  std::uint64_t seq = 0; ///< frame sequence number, increasing by one per camera frame
  cv::Mat image;         ///< CV_8UC1, width x height of the camera model (cam0, the left camera)
  /// The second camera's image of a stereo rig, taken at the same stamp
  /// (CV_8UC1, cam1's size). Empty for a monocular rig, and for a stereo
  /// rig's frame whose right image is missing: that frame is processed as
  /// mono and counted (PipelineStats::stereo_frames_mono).
  cv::Mat image_cam1;

  bool isStereo() const { return !image_cam1.empty(); }
};

}  // namespace stagvio
