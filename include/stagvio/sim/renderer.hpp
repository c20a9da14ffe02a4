#pragma once
/// \file sim/renderer.hpp
/// Ray-casting renderer for the simulated world: exact z-buffered
/// visibility through the distorting camera model, procedural mip-mapped
/// textures, simple Lambert lighting, per-environment exposure and sensor
/// noise, and an instance-id image (0 = static, k = moving object id).
///
/// Every pixel casts the ray of its distorted pixel centre (the camera
/// model's unprojection), so geometry and distortion are exact; boxes are
/// culled by their projected screen rectangle.

#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "stagvio/core/box.hpp"
#include "stagvio/core/camera.hpp"
#include "stagvio/sim/rng.hpp"
#include "stagvio/sim/scene.hpp"

namespace stagvio::sim {

/// Visibility of one moving object in a rendered frame.
struct ObjectVisibility {
  int id = 0;
  int class_id = 0;
  int visible_px = 0;     ///< pixels where the object is the nearest surface
  int silhouette_px = 0;  ///< pixels its box covers ignoring occluders (in the image)
  Box visible_box;        ///< bounding box of the visible pixels (empty if none)
  Box amodal_box;         ///< bounding box of the silhouette (empty if none)
  /// 1 - visible / silhouette: the share hidden by other objects (0 when
  /// not in view at all).
  double occlusion() const {
    return silhouette_px > 0 ? 1.0 - static_cast<double>(visible_px) / silhouette_px : 0.0;
  }
};

struct RenderedFrame {
  cv::Mat image;         ///< CV_8UC1
  cv::Mat instance_ids;  ///< CV_16UC1, 0 = static world
  cv::Mat depth;         ///< CV_32FC1, ray length to the hit, m (0 for sky)
  std::vector<ObjectVisibility> objects;  ///< every moving object with silhouette_px > 0
  STAGVIO_EXPORT double dynamicFraction() const;  ///< share of pixels with a non-zero id
};

class STAGVIO_EXPORT Renderer {
 public:
  /// `seed` drives the textures and the per-frame sensor noise.
  Renderer(const CameraOptions& camera, const Scene& scene, const Trajectory& trajectory, std::uint64_t seed);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders the world at time t seconds with the camera at `T_world_cam`.
  /// `frame_index` selects the sensor-noise draw, so frames are independent
  /// of the order they are rendered in; `noise_stream` gives each camera of
  /// a rig its own draws (the textures, i.e. the world, are shared).
  RenderedFrame render(double t, const Pose3& T_world_cam, std::uint64_t frame_index,
                       Rng::Stream noise_stream) const;
  /// cam0's noise stream (Rng::kImage).
  RenderedFrame render(double t, const Pose3& T_world_cam, std::uint64_t frame_index) const;

  const CameraModel& camera() const { return *camera_; }

 private:
  struct Textures;
  std::unique_ptr<CameraModel> camera_;
  const Scene& scene_;
  const Trajectory& trajectory_;
  std::uint64_t seed_;
  std::vector<Eigen::Vector3d> bearings_;  ///< per pixel, camera frame, unit
  std::unique_ptr<Textures> textures_;
};

}  // namespace stagvio::sim
