#include "estimation/sliding_window/triangulation.hpp"

#include "estimation/triangulation.hpp"

#include <cmath>
#include <limits>

namespace stagvio::estimation::sw {

using Eigen::Vector2d;
using Eigen::Vector3d;

void triangulate(Window& w) {
  for (auto& [id, l] : w.landmarks) {
    if (l.has_depth || !Window::triangulable(l)) continue;
    const int ia = w.indexOf(l.obs[0].frame_id);
    const Pose3 T_w_ca = w.worldTCam(*w.frames[static_cast<std::size_t>(ia)]);
    int views = 0;
    for (const Observation& o : l.obs) views += 1 + o.has_cam1;
    DltTriangulator dlt(views);
    for (const Observation& o : l.obs) {
      const Pose3 T_ck_ca = w.worldTCam(*w.frames[static_cast<std::size_t>(w.indexOf(o.frame_id))]).inverse() * T_w_ca;
      dlt.add(T_ck_ca.rotationMatrix(), T_ck_ca.translation(), w.point(o));
      if (o.has_cam1) {
        const Pose3 T_c1k_ca = w.T_cam1_cam0 * T_ck_ca;
        dlt.add(T_c1k_ca.rotationMatrix(), T_c1k_ca.translation(), o.m_cam1);
      }
    }
    Vector3d p;
    if (!dlt.solve(&p) || !w.depthValid(l, p)) continue;
    w.setAnchorPoint(l, p);
  }
}

double meanReprojectionPx(const Window& w, const Landmark& l, double focal_length_px) {
  const Pose3 T_w_ca = w.worldTCam(*w.frames[static_cast<std::size_t>(w.indexOf(l.obs[0].frame_id))]);
  const Vector3d pw = T_w_ca * (w.anchorRay(l) / l.invDepth());
  // With the anchor bearing estimated the anchor observation has a residual too.
  double sum = w.anchor_bearing ? l.anchorOffset().norm() : 0.0;
  std::size_t n = w.anchor_bearing ? 1 : 0;
  for (std::size_t k = 0; k < l.obs.size(); ++k) {
    const Observation& o = l.obs[k];
    const Vector3d pc = w.worldTCam(*w.frames[static_cast<std::size_t>(w.indexOf(o.frame_id))]).inverse() * pw;
    if (k > 0) {
      if (pc.z() <= 0.0) return std::numeric_limits<double>::infinity();
      sum += (pc.head<2>() / pc.z() - w.point(o)).norm();
      ++n;
    }
    if (o.has_cam1) {
      const Vector3d p1 = w.T_cam1_cam0 * pc;
      if (p1.z() <= 0.0) return std::numeric_limits<double>::infinity();
      sum += (p1.head<2>() / p1.z() - o.m_cam1).norm();
      ++n;
    }
  }
  return sum / static_cast<double>(n) * focal_length_px;
}

int removeOutliers(Window& w, double focal_length_px, double outlier_reprojection_px) {
  int removed = 0;
  for (auto it = w.landmarks.begin(); it != w.landmarks.end();) {
    Landmark& l = it->second;
    if (!w.usable(l)) {
      ++it;
      continue;
    }
    const bool bad_depth =
        !(l.invDepth() > 0.0) || !std::isfinite(l.invDepth()) || !w.depthValid(l, w.anchorRay(l) / l.invDepth());
    if (bad_depth || meanReprojectionPx(w, l, focal_length_px) > outlier_reprojection_px) {
      it = w.landmarks.erase(it);
      ++removed;
    } else {
      ++it;
    }
  }
  return removed;
}

}  // namespace stagvio::estimation::sw
