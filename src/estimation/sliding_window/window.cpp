#include "estimation/sliding_window/window.hpp"

#include <algorithm>

namespace stagvio::estimation::sw {

using Eigen::Vector2d;
using Eigen::Vector3d;

ObservationPair observationsIn(const Landmark& l, std::int64_t frame_a, std::int64_t frame_b) {
  ObservationPair r;
  for (const Observation& o : l.obs) {
    if (o.frame_id == frame_a) r.a = &o;
    if (o.frame_id == frame_b) r.b = &o;
  }
  return r;
}

Vector2d velocityOf(const Feature& ft) { return ft.velocity.allFinite() ? ft.velocity : Vector2d::Zero(); }

std::unique_ptr<Frame> Window::makeFrame(Timestamp stamp, const NavState& state) {
  auto f = std::make_unique<Frame>();
  f->id = next_frame_id++;
  f->stamp = stamp;
  f->td_capture = td[0];  // exact: no compensation until td moves
  f->setState(state);
  return f;
}

int Window::indexOf(std::int64_t frame_id) const {
  for (std::size_t k = 0; k < frames.size(); ++k)
    if (frames[k]->id == frame_id) return static_cast<int>(k);
  return -1;
}

int Window::addObservations(const Frame& f, const Features& features) {
  int tracked = 0;
  for (const Feature& ft : features) {
    if (!ft.normalized.allFinite()) continue;
    Observation o{f.id, ft.normalized, velocityOf(ft), f.td_capture};
    if (stereo && ft.cam1 && ft.cam1->normalized.allFinite()) {
      o.has_cam1 = true;
      o.m_cam1 = ft.cam1->normalized;
    }
    auto it = landmarks.find(ft.id);
    if (it == landmarks.end()) {
      Landmark l;
      l.obs.push_back(o);
      landmarks.emplace(ft.id, std::move(l));
    } else {
      if (!it->second.obs.empty() && it->second.obs.back().frame_id == f.id) continue;  // duplicate id
      it->second.obs.push_back(o);
      ++tracked;
    }
  }
  return tracked;
}

bool Window::depthValid(const Landmark& l, const Vector3d& p_anchor_cam) const {
  const int ia = indexOf(l.obs[0].frame_id);
  const Pose3 T_w_ca = worldTCam(*frames[static_cast<std::size_t>(ia)]);
  const Vector3d pw = T_w_ca * p_anchor_cam;
  for (const Observation& o : l.obs) {
    const int k = indexOf(o.frame_id);
    const double z = (worldTCam(*frames[static_cast<std::size_t>(k)]).inverse() * pw).z();
    if (!(z >= min_depth_m && z <= max_depth_m)) return false;
  }
  return true;
}

void Window::setAnchorPoint(Landmark& l, const Vector3d& p_anchor_cam) const {
  l.state[0] = 1.0 / p_anchor_cam.z();
  const Eigen::Vector2d offset =
      anchor_bearing ? Eigen::Vector2d(p_anchor_cam.head<2>() / p_anchor_cam.z() - point(l.obs[0])) : Eigen::Vector2d::Zero();
  l.state[1] = offset.x();
  l.state[2] = offset.y();
  l.has_depth = true;
}

Vector3d Window::worldPoint(const Landmark& l) const {
  const Frame& a = *frames[static_cast<std::size_t>(indexOf(l.obs[0].frame_id))];
  return worldTCam(a) * (anchorRay(l) / l.invDepth());
}

void Window::removeObservationsOf(std::int64_t frame_id) {
  for (auto it = landmarks.begin(); it != landmarks.end();) {
    Landmark& l = it->second;
    const auto pos =
        std::find_if(l.obs.begin(), l.obs.end(), [&](const Observation& o) { return o.frame_id == frame_id; });
    if (pos == l.obs.end()) {
      ++it;
      continue;
    }
    if (pos == l.obs.begin() && l.obs.size() >= 2 && l.has_depth) {
      const Vector3d pw = worldPoint(l);
      const Frame& next = *frames[static_cast<std::size_t>(indexOf(l.obs[1].frame_id))];
      const Vector3d p_next = worldTCam(next).inverse() * pw;
      const double z = p_next.z();
      if (z >= min_depth_m && z <= max_depth_m) {
        l.obs.erase(pos);  // obs[0] is now the next observation
        setAnchorPoint(l, p_next);
        ++it;
        continue;
      } else {
        l.has_depth = false;
      }
    } else if (pos == l.obs.begin()) {
      l.has_depth = false;
    }
    l.obs.erase(pos);
    if (l.obs.empty()) {
      it = landmarks.erase(it);
    } else {
      ++it;
    }
  }
}

}  // namespace stagvio::estimation::sw
