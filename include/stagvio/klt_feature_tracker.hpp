#pragma once
/// \file klt_feature_tracker.hpp
/// `KltFeatureTracker`: pyramidal Lucas-Kanade tracking of sparse features
/// with a forward-backward consistency check.

#include <memory>

#include "stagvio/camera.hpp"
#include "stagvio/feature_tracker.hpp"
#include "stagvio/status.hpp"

namespace stagvio {

struct STAGVIO_EXPORT KltFeatureTrackerOptions {
  int window_size = 21;       ///< LK search window side, px, odd >= 3 (VINS-Mono: 21)
  int max_pyramid_level = 3;  ///< OpenCV maxLevel: 3 -> 4 pyramid images (VINS-Mono: 3), in [0, 8]
  int max_iterations = 30;    ///< LK iterations per level, >= 1
  double epsilon = 0.01;      ///< LK convergence threshold, px, > 0
  /// Track each point back from the new frame and drop it when it does not
  /// return within `forward_backward_threshold_px` of where it started.
  bool forward_backward_check = true;
  double forward_backward_threshold_px = 0.5;  ///< px, > 0
  double border_px = 1.0;  ///< features closer than this to the image edge are dropped, px, >= 0

  Status validate() const;
};

class STAGVIO_EXPORT KltFeatureTracker final : public IFeatureTracker {
 public:
  /// Throws InvalidArgumentError for invalid options or a null camera.
  KltFeatureTracker(const KltFeatureTrackerOptions& options, std::shared_ptr<const CameraModel> camera);

  /// Throws InvalidArgumentError if the image is not CV_8UC1 of the
  /// camera's size.
  const Features& track(const ImageFrame& frame) override;
  void remove(const std::vector<FeatureId>& ids) override;
  void add(const std::vector<cv::Point2f>& pixels) override;
  const Features& features() const override { return features_; }
  void reset() override;
  std::string name() const override { return "klt"; }

 private:
  /// Fills normalized and bearing from pixel; false if it cannot be unprojected.
  bool undistort(Feature* f) const;

  KltFeatureTrackerOptions options_;
  std::shared_ptr<const CameraModel> camera_;
  std::vector<cv::Mat> prev_pyramid_;
  bool has_prev_ = false;
  Timestamp prev_stamp_ = 0;
  Features features_;
  FeatureId next_id_ = 0;
};

}  // namespace stagvio
