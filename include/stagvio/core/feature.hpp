#pragma once
/// \file core/feature.hpp
/// Tracked point features: the front-end's output, the back-end's input.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

namespace stagvio {

using FeatureId = std::int64_t;

/// Where a feature is seen in one camera.
struct CameraObservation {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();      ///< distorted pixel, px
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero(); ///< undistorted (x/z, y/z) in that camera's frame
  Eigen::Vector3d bearing = Eigen::Vector3d::UnitZ();   ///< unit bearing in that camera's frame
};

/// One feature observation in the current frame.
struct Feature {
  FeatureId id = -1;                                    ///< persistent across frames
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();      ///< distorted pixel, px
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero(); ///< undistorted (x/z, y/z) in the camera frame
  Eigen::Vector3d bearing = Eigen::Vector3d::UnitZ();   ///< unit bearing in the camera frame
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();   ///< normalized-plane velocity, 1/s
  int track_length = 1;                                 ///< frames this id has been observed in
  /// The same point in the second camera of a stereo rig at this frame
  /// (frontend::StereoMatcher), absent for mono or when it was not matched.
  std::optional<CameraObservation> cam1;
};

using Features = std::vector<Feature>;

}  // namespace stagvio
