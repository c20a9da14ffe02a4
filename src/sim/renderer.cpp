#include "stagvio/sim/renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "stagvio/sim/rng.hpp"

namespace stagvio::sim {

double RenderedFrame::dynamicFraction() const {
  if (instance_ids.empty()) return 0.0;
  return static_cast<double>(cv::countNonZero(instance_ids)) / static_cast<double>(instance_ids.total());
}

// ---------------------------------------------------------------------------
// Procedural textures: one tile per material, 512 x 512 texels, values in
// [0, 1], with a mip pyramid for minification.
// ---------------------------------------------------------------------------

namespace {

constexpr int kTile = 512;
constexpr int kMaterials = static_cast<int>(Material::kCount);

/// Texels per metre of each material (tile = kTile / tpm metres).
constexpr std::array<double, kMaterials> kTexelsPerMetre = {48.0, 64.0, 32.0, 48.0, 64.0, 96.0, 64.0};

cv::Mat noise(Rng& rng, int cells, double amplitude) {
  cv::Mat small(cells, cells, CV_32F);
  for (int r = 0; r < cells; ++r)
    for (int c = 0; c < cells; ++c) small.at<float>(r, c) = static_cast<float>(rng.uniform(-amplitude, amplitude));
  cv::Mat big;
  cv::resize(small, big, cv::Size(kTile, kTile), 0, 0, cv::INTER_CUBIC);
  return big;
}

cv::Mat fractalNoise(Rng& rng, double amplitude) {
  return noise(rng, 8, amplitude) + noise(rng, 32, 0.6 * amplitude) + noise(rng, 128, 0.35 * amplitude);
}

void speckles(cv::Mat& img, Rng& rng, int count, int min_r, int max_r, double lo, double hi) {
  for (int i = 0; i < count; ++i) {
    const cv::Point c(rng.uniformInt(0, kTile - 1), rng.uniformInt(0, kTile - 1));
    const double v = rng.uniform(lo, hi);
    if (rng.bernoulli(0.5)) {
      cv::circle(img, c, rng.uniformInt(min_r, max_r), cv::Scalar(v), cv::FILLED, cv::LINE_AA);
    } else {
      const cv::Point d(rng.uniformInt(min_r, 2 * max_r), rng.uniformInt(min_r, max_r));
      cv::rectangle(img, c, c + d, cv::Scalar(v), cv::FILLED);
    }
  }
}

// Row index of height v metres above the bottom of a texture tile.
int rowOf(double v_m, double tpm) { return kTile - 1 - static_cast<int>(std::lround(v_m * tpm)); }

cv::Mat makeTexture(Material m, Rng& rng) {
  const double tpm = kTexelsPerMetre[static_cast<int>(m)];
  cv::Mat t(kTile, kTile, CV_32F);
  switch (m) {
    case Material::kAsphalt: {
      t = 0.38 + fractalNoise(rng, 0.08);
      speckles(t, rng, 900, 1, 4, 0.1, 0.3);     // patches, cracks
      speckles(t, rng, 250, 2, 6, 0.75, 0.95);   // paint marks
      break;
    }
    case Material::kBrick: {
      t.setTo(0.82);  // mortar
      const int bw = static_cast<int>(0.24 * tpm), bh = static_cast<int>(0.075 * tpm);
      for (int row = 0, y = 0; y < kTile; ++row, y += bh + 1) {
        for (int x = (row % 2) * bw / 2 - bw; x < kTile; x += bw + 1) {
          cv::rectangle(t, cv::Rect(x, y, bw, bh), cv::Scalar(rng.uniform(0.35, 0.7)), cv::FILLED);
        }
      }
      t += fractalNoise(rng, 0.05);
      speckles(t, rng, 60, 3, 10, 0.2, 0.9);  // signs, stains
      break;
    }
    case Material::kWindows: {
      t = rng.uniform(0.55, 0.8) + fractalNoise(rng, 0.06);
      const double floor_h = 3.2, bay = 3.0;
      for (double v = 0.9; v + 1.6 < kTile / tpm; v += floor_h) {
        for (double u = 0.8; u + 1.4 < kTile / tpm; u += bay) {
          const cv::Rect r(static_cast<int>(u * tpm), rowOf(v + 1.6, tpm), static_cast<int>(1.4 * tpm),
                           static_cast<int>(1.6 * tpm));
          cv::rectangle(t, r, cv::Scalar(0.92), cv::FILLED);  // frame
          const cv::Rect glass(r.x + 3, r.y + 3, r.width - 6, r.height - 6);
          cv::rectangle(t, glass, cv::Scalar(rng.bernoulli(0.2) ? rng.uniform(0.7, 0.9) : rng.uniform(0.1, 0.3)),
                        cv::FILLED);
          cv::line(t, {glass.x + glass.width / 2, glass.y}, {glass.x + glass.width / 2, glass.y + glass.height},
                   cv::Scalar(0.9), 2);
        }
      }
      break;
    }
    case Material::kConcrete: {
      t = 0.6 + fractalNoise(rng, 0.1);
      speckles(t, rng, 300, 2, 8, 0.3, 0.5);
      break;
    }
    case Material::kCarPaint: {
      t = 0.62 + fractalNoise(rng, 0.03);
      // Windows band, wheels, lights and panel seams at car heights.
      cv::rectangle(t, cv::Point(0, rowOf(1.35, tpm)), cv::Point(kTile - 1, rowOf(0.85, tpm)), cv::Scalar(0.12),
                    cv::FILLED);
      for (int x = 0; x < kTile; x += static_cast<int>(1.1 * tpm)) {
        cv::line(t, {x, rowOf(1.35, tpm)}, {x, rowOf(0.85, tpm)}, cv::Scalar(0.55), 3);  // pillars
        cv::line(t, {x + 20, rowOf(0.8, tpm)}, {x + 20, rowOf(0.25, tpm)}, cv::Scalar(0.35), 1);  // seams
      }
      for (int x = static_cast<int>(0.7 * tpm); x < kTile; x += static_cast<int>(2.6 * tpm)) {
        cv::circle(t, {x, rowOf(0.33, tpm)}, static_cast<int>(0.33 * tpm), cv::Scalar(0.06), cv::FILLED);
        cv::circle(t, {x, rowOf(0.33, tpm)}, static_cast<int>(0.15 * tpm), cv::Scalar(0.5), cv::FILLED);
      }
      speckles(t, rng, 40, 2, 6, 0.85, 1.0);
      break;
    }
    case Material::kPerson: {
      t = 0.5 + fractalNoise(rng, 0.05);
      const double legs = rng.uniform(0.1, 0.4), top = rng.uniform(0.3, 0.9);
      cv::rectangle(t, cv::Point(0, rowOf(0.9, tpm)), cv::Point(kTile - 1, kTile - 1), cv::Scalar(legs), cv::FILLED);
      cv::rectangle(t, cv::Point(0, rowOf(1.5, tpm)), cv::Point(kTile - 1, rowOf(0.9, tpm)), cv::Scalar(top),
                    cv::FILLED);
      cv::rectangle(t, cv::Point(0, rowOf(1.85, tpm)), cv::Point(kTile - 1, rowOf(1.5, tpm)), cv::Scalar(0.7),
                    cv::FILLED);
      for (int x = 0; x < kTile; x += 12) cv::line(t, {x, rowOf(1.5, tpm)}, {x + 6, rowOf(0.9, tpm)}, cv::Scalar(top * 0.6), 2);
      t += fractalNoise(rng, 0.04);
      break;
    }
    case Material::kPole: {
      t = 0.45 + fractalNoise(rng, 0.04);
      for (int y = 0; y < kTile; y += 48) cv::rectangle(t, cv::Rect(0, y, kTile, 8), cv::Scalar(0.85), cv::FILLED);
      break;
    }
    case Material::kCount: break;
  }
  cv::GaussianBlur(t, t, cv::Size(3, 3), 0.7);
  cv::min(cv::max(t, 0.0), 1.0, t);
  return t;
}

}  // namespace

struct Renderer::Textures {
  std::array<std::vector<cv::Mat>, kMaterials> levels;

  explicit Textures(std::uint64_t seed) {
    for (int m = 0; m < kMaterials; ++m) {
      Rng rng(seed, (static_cast<std::uint64_t>(Rng::kScene) << 32) + 100 + static_cast<std::uint64_t>(m));
      levels[m].push_back(makeTexture(static_cast<Material>(m), rng));
      while (levels[m].back().cols > 8) {
        cv::Mat down;
        cv::pyrDown(levels[m].back(), down);
        levels[m].push_back(down);
      }
    }
  }

  // Bilinear, wrapping lookup at (u, v) metres on the level that matches a
  // pixel footprint of `footprint_m` metres.
  float sample(int m, double u, double v, double footprint_m) const {
    const double tpm = kTexelsPerMetre[m];
    const double texels = std::max(1.0, footprint_m * tpm);
    const int level = std::min(static_cast<int>(std::log2(texels)), static_cast<int>(levels[m].size()) - 1);
    const cv::Mat& img = levels[m][level];
    const double scale = tpm / static_cast<double>(1 << level);
    const int n = img.cols;
    double x = u * scale, y = (n - 1) - v * scale;
    x -= n * std::floor(x / n);
    y -= n * std::floor(y / n);
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const double fx = x - x0, fy = y - y0;
    const int x1 = (x0 + 1) % n, y1 = (y0 + 1) % n;
    const float* r0 = img.ptr<float>(y0 % n);
    const float* r1 = img.ptr<float>(y1);
    return static_cast<float>((1 - fy) * ((1 - fx) * r0[x0 % n] + fx * r0[x1]) + fy * ((1 - fx) * r1[x0 % n] + fx * r1[x1]));
  }
};

Renderer::Renderer(const CameraOptions& camera, const Scene& scene, const Trajectory& trajectory,
                   std::uint64_t seed)
    : camera_(makeCamera(camera)), scene_(scene), trajectory_(trajectory), seed_(seed),
      textures_(std::make_unique<Textures>(seed)) {
  // The id image stores object k at value k: ids must be 1..N in order.
  for (std::size_t k = 0; k < scene_.objects.size(); ++k) {
    if (scene_.objects[k].id != static_cast<int>(k) + 1 || k >= 65535) {
      throw InvalidArgumentError("Renderer: scene object " + std::to_string(k) + " has id " +
                                 std::to_string(scene_.objects[k].id) + ", expected " + std::to_string(k + 1));
    }
  }
  const int w = camera_->width(), h = camera_->height();
  bearings_.resize(static_cast<std::size_t>(w) * h);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      Eigen::Vector3d b;
      if (!camera_->unproject(Eigen::Vector2d(u, v), &b)) {
        throw InvalidArgumentError("Renderer: the camera cannot unproject pixel (" + std::to_string(u) + ", " +
                                   std::to_string(v) + "); reduce the distortion");
      }
      bearings_[static_cast<std::size_t>(v) * w + u] = b;
    }
  }
}

Renderer::~Renderer() = default;

namespace {

struct Hit {
  float t = std::numeric_limits<float>::infinity();
  int box = -1;   // -1 sky, -2 ground, else index into the frame's box list
  int face = 0;   // 0..5: -x +x -y +y -z +z
};

struct FrameBox {
  SceneBox box;
  int object_id = 0;  // 0 for static boxes
  int class_id = 0;
  double c, s;        // cos/sin of yaw
  Eigen::Vector3d origin_local;
};

// Screen rectangle covering the part of a box in front of the camera, or
// an empty rect when it is entirely behind. Samples the 12 edges (the
// distortion bends them) and, for edges that cross the near plane, adds the
// crossing point. Directions far outside the field of view, where the
// distortion polynomial is meaningless, extend the rectangle to the edge.
cv::Rect screenRect(const SceneBox& b, const Pose3& T_cam_world, const CameraModel& cam) {
  constexpr double kNear = 0.05, kWide = 1.6;  // m; normalized-plane radius treated as off-screen
  const double W = cam.width(), H = cam.height();
  const double c = std::cos(b.yaw), s = std::sin(b.yaw);
  const Eigen::Vector3d& h = b.half_extents;
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  bool any = false;
  const auto extend = [&](const Eigen::Vector3d& pc) {
    const double nx = pc.x() / pc.z(), ny = pc.y() / pc.z();
    if (std::abs(nx) > kWide || std::abs(ny) > kWide) {
      if (nx > kWide) x1 = W;
      if (nx < -kWide) x0 = 0;
      if (ny > kWide) y1 = H;
      if (ny < -kWide) y0 = 0;
    }
    Eigen::Vector2d px;
    const Eigen::Vector3d clamped(std::clamp(nx, -kWide, kWide), std::clamp(ny, -kWide, kWide), 1.0);
    if (!cam.project(clamped, &px)) return;
    x0 = std::min(x0, px.x());
    y0 = std::min(y0, px.y());
    x1 = std::max(x1, px.x());
    y1 = std::max(y1, px.y());
    any = true;
  };
  const auto toCam = [&](const Eigen::Vector3d& l) {
    const Eigen::Vector3d w(b.center.x() + c * l.x() - s * l.y(), b.center.y() + s * l.x() + c * l.y(),
                            b.center.z() + l.z());
    return T_cam_world * w;
  };
  constexpr int kSteps = 4;
  for (int axis = 0; axis < 3; ++axis) {
    for (int corner = 0; corner < 4; ++corner) {
      const double p = (corner & 1) ? 1.0 : -1.0, q = (corner & 2) ? 1.0 : -1.0;
      Eigen::Vector3d prev;
      for (int k = 0; k <= kSteps; ++k) {
        const double a = -1.0 + 2.0 * k / kSteps;
        Eigen::Vector3d l = axis == 0 ? Eigen::Vector3d(a, p, q) : axis == 1 ? Eigen::Vector3d(p, a, q)
                                                                             : Eigen::Vector3d(p, q, a);
        const Eigen::Vector3d pc = toCam(l.cwiseProduct(h));
        if (pc.z() > kNear) extend(pc);
        if (k > 0 && (pc.z() > kNear) != (prev.z() > kNear)) {
          const double f = (kNear - prev.z()) / (pc.z() - prev.z());
          extend(prev + f * (pc - prev));
        }
        prev = pc;
      }
    }
  }
  if (!any) return {};
  const cv::Rect r(static_cast<int>(std::floor(x0)) - 2, static_cast<int>(std::floor(y0)) - 2,
                   static_cast<int>(std::ceil(x1 - x0)) + 5, static_cast<int>(std::ceil(y1 - y0)) + 5);
  return r & cv::Rect(0, 0, cam.width(), cam.height());
}

// Slab test in the box frame; returns the entry distance (or inf).
inline float intersect(const FrameBox& fb, const Eigen::Vector3d& d, int* face) {
  const Eigen::Vector3d dl(fb.c * d.x() + fb.s * d.y(), -fb.s * d.x() + fb.c * d.y(), d.z());
  const Eigen::Vector3d& o = fb.origin_local;
  const Eigen::Vector3d& h = fb.box.half_extents;
  double tmin = -std::numeric_limits<double>::infinity(), tmax = std::numeric_limits<double>::infinity();
  int f = 0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dl[k]) < 1e-12) {
      if (o[k] < -h[k] || o[k] > h[k]) return std::numeric_limits<float>::infinity();
      continue;
    }
    const double inv = 1.0 / dl[k];
    double t1 = (-h[k] - o[k]) * inv, t2 = (h[k] - o[k]) * inv;
    int f1 = 2 * k;  // entering through the -k face
    if (t1 > t2) {
      std::swap(t1, t2);
      f1 = 2 * k + 1;
    }
    if (t1 > tmin) {
      tmin = t1;
      f = f1;
    }
    tmax = std::min(tmax, t2);
    if (tmin > tmax) return std::numeric_limits<float>::infinity();
  }
  if (tmin <= 1e-3) return std::numeric_limits<float>::infinity();  // camera inside or box behind
  *face = f;
  return static_cast<float>(tmin);
}

}  // namespace

RenderedFrame Renderer::render(double t, const Pose3& T_world_cam, std::uint64_t frame_index) const {
  return render(t, T_world_cam, frame_index, Rng::kImage);
}

RenderedFrame Renderer::render(double t, const Pose3& T_world_cam, std::uint64_t frame_index,
                               Rng::Stream noise_stream) const {
  const int W = camera_->width(), H = camera_->height();
  const Pose3 T_cam_world = T_world_cam.inverse();
  const Eigen::Matrix3d R_wc = T_world_cam.rotationMatrix();
  const Eigen::Vector3d o = T_world_cam.translation();

  // Boxes of this instant: static ones, then the moving objects.
  std::vector<FrameBox> boxes;
  boxes.reserve(scene_.static_boxes.size() + scene_.objects.size());
  const auto add = [&](const SceneBox& b, int id, int cls) {
    FrameBox fb;
    fb.box = b;
    fb.object_id = id;
    fb.class_id = cls;
    fb.c = std::cos(b.yaw);
    fb.s = std::sin(b.yaw);
    const Eigen::Vector3d rel = o - b.center;
    fb.origin_local = {fb.c * rel.x() + fb.s * rel.y(), -fb.s * rel.x() + fb.c * rel.y(), rel.z()};
    boxes.push_back(fb);
  };
  for (const SceneBox& b : scene_.static_boxes) add(b, 0, 0);
  for (const DynamicObject& d : scene_.objects) {
    if (d.presentAt(t)) add(d.boxAt(t, trajectory_), d.id, d.class_id);
  }

  // World ray directions.
  std::vector<Eigen::Vector3d> dirs(bearings_.size());
  for (std::size_t i = 0; i < dirs.size(); ++i) dirs[i] = R_wc * bearings_[i];

  // Geometry pass: ground plane z = 0, then every box inside its screen rect.
  std::vector<Hit> hits(dirs.size());
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    if (dirs[i].z() < -1e-9 && o.z() > 0.0) {
      hits[i].t = static_cast<float>(-o.z() / dirs[i].z());
      hits[i].box = -2;
    }
  }
  RenderedFrame out;
  std::vector<ObjectVisibility> vis(scene_.objects.size() + 1);
  std::vector<std::array<int, 4>> amodal(vis.size(), {W, H, -1, -1});
  const int first_dynamic = static_cast<int>(scene_.static_boxes.size());
  for (int bi = 0; bi < static_cast<int>(boxes.size()); ++bi) {
    const FrameBox& fb = boxes[bi];
    const cv::Rect r = screenRect(fb.box, T_cam_world, *camera_);
    const bool dynamic = bi >= first_dynamic;
    const int k = dynamic ? fb.object_id : 0;  // objects not present at t have no box
    for (int v = r.y; v < r.y + r.height; ++v) {
      for (int u = r.x; u < r.x + r.width; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        int face = 0;
        const float th = intersect(fb, dirs[i], &face);
        if (!std::isfinite(th)) continue;
        if (dynamic) {
          ++vis[k].silhouette_px;
          auto& a = amodal[k];
          a = {std::min(a[0], u), std::min(a[1], v), std::max(a[2], u), std::max(a[3], v)};
        }
        if (th < hits[i].t) hits[i] = {th, bi, face};
      }
    }
  }

  // Shading pass.
  const Environment env = scene_.environment;
  const bool night = env == Environment::kNight;
  const Eigen::Vector3d sun = Eigen::Vector3d(0.4, 0.3, 0.85).normalized();
  const double pixel_angle = 1.0 / camera_->focalLength();
  cv::Mat image(H, W, CV_32F);
  out.instance_ids = cv::Mat::zeros(H, W, CV_16UC1);
  out.depth = cv::Mat::zeros(H, W, CV_32FC1);
  static const Eigen::Vector3d kLocalNormals[6] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
  for (int v = 0; v < H; ++v) {
    float* row = image.ptr<float>(v);
    auto* ids = out.instance_ids.ptr<std::uint16_t>(v);
    float* depth = out.depth.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      const Hit& h = hits[i];
      const Eigen::Vector3d& d = dirs[i];
      if (h.box == -1) {
        // Sky: a featureless gradient with elevation.
        row[u] = night ? 0.05f : static_cast<float>(0.80 + 0.12 * std::clamp(d.z(), 0.0, 1.0));
        continue;
      }
      const Eigen::Vector3d p = o + static_cast<double>(h.t) * d;
      Eigen::Vector3d n;
      double tu, tv;
      int material;
      float albedo = 1.0f;
      if (h.box == -2) {
        n = Eigen::Vector3d::UnitZ();
        tu = p.x();
        tv = p.y();
        material = static_cast<int>(Material::kAsphalt);
      } else {
        const FrameBox& fb = boxes[h.box];
        const Eigen::Vector3d rel = p - fb.box.center;
        const Eigen::Vector3d l(fb.c * rel.x() + fb.s * rel.y(), -fb.s * rel.x() + fb.c * rel.y(), rel.z());
        const Eigen::Vector3d& e = fb.box.half_extents;
        const int axis = h.face / 2;
        const Eigen::Vector3d& nl = kLocalNormals[h.face];
        n = {fb.c * nl.x() - fb.s * nl.y(), fb.s * nl.x() + fb.c * nl.y(), nl.z()};
        if (axis == 0) {
          tu = l.y() + e.y();
          tv = l.z() + e.z();
        } else if (axis == 1) {
          tu = l.x() + e.x();
          tv = l.z() + e.z();
        } else {
          tu = l.x() + e.x();
          tv = l.y() + e.y();
        }
        tu += fb.box.uv_offset.x();
        tv += fb.box.uv_offset.y();
        material = static_cast<int>(fb.box.material);
        albedo = fb.box.albedo;
        if (fb.object_id > 0) ids[u] = static_cast<std::uint16_t>(fb.object_id);
      }
      const double cos_inc = std::max(0.08, std::abs(n.dot(d)));
      const double footprint = static_cast<double>(h.t) * pixel_angle / cos_inc;
      const double tex = textures_->sample(material, tu, tv, footprint);
      const double lambert = 0.45 + 0.55 * std::max(0.0, n.dot(sun));
      double value = tex * albedo * lambert;
      if (night) {
        // Dim, flat street lighting plus the platform's own lights nearby.
        value = 0.03 + 0.16 * value * (1.0 + 2.0 * std::exp(-static_cast<double>(h.t) / 9.0));
      }
      row[u] = static_cast<float>(value);
      depth[u] = h.t;
    }
  }

  // Optics and sensor: slight blur, then noise (per-frame stream).
  cv::GaussianBlur(image, image, cv::Size(3, 3), 0.6);
  Rng noise(seed_, (static_cast<std::uint64_t>(noise_stream) << 32) + frame_index);
  const double sigma = night ? 3.0 : 1.0;  // DN
  out.image.create(H, W, CV_8UC1);
  for (int v = 0; v < H; ++v) {
    const float* src = image.ptr<float>(v);
    unsigned char* dst = out.image.ptr<unsigned char>(v);
    for (int u = 0; u < W; ++u) {
      const double dn = 255.0 * src[u] + sigma * noise.normal();
      dst[u] = static_cast<unsigned char>(std::clamp(std::lround(dn), 0L, 255L));
    }
  }

  // Per-object visibility from the id image.
  std::vector<std::array<int, 4>> vbox(vis.size(), {W, H, -1, -1});
  for (int v = 0; v < H; ++v) {
    const auto* ids = out.instance_ids.ptr<std::uint16_t>(v);
    for (int u = 0; u < W; ++u) {
      if (ids[u] == 0) continue;
      // Object ids are 1..N in scene order, so id k is vis[k].
      const int k = ids[u];
      ++vis[k].visible_px;
      auto& b = vbox[k];
      b = {std::min(b[0], u), std::min(b[1], v), std::max(b[2], u), std::max(b[3], v)};
    }
  }
  for (std::size_t k = 1; k < vis.size(); ++k) {
    if (vis[k].silhouette_px == 0) continue;
    ObjectVisibility ov = vis[k];
    ov.id = scene_.objects[k - 1].id;
    ov.class_id = scene_.objects[k - 1].class_id;
    if (ov.visible_px > 0) {
      const auto& b = vbox[k];
      ov.visible_box = Box::fromCorners(b[0], b[1], b[2] + 1, b[3] + 1);
    }
    const auto& a = amodal[k];
    ov.amodal_box = Box::fromCorners(a[0], a[1], a[2] + 1, a[3] + 1);
    out.objects.push_back(ov);
  }
  return out;
}

}  // namespace stagvio::sim
