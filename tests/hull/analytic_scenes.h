// Analytic test scenes for the hull tests: cameras on a sphere looking at the origin, silhouettes
// rendered exactly by casting each pixel's ray against the shape, and closed meshes of the shapes.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/core/camera.h"
#include "mvr/core/reconstruction.h"
#include "mvr/hull/visual_hull.h"
#include "mvr/io/ply.h"

namespace mvr::test {

// The number of object (non-zero) pixels of a mask.
inline size_t CountObject(const BitmapU8& mask) {
  size_t n = 0;
  for (uint8_t v : mask.data) n += v != 0;
  return n;
}

// A camera at `center` looking at the origin (x right, y down, z forward).
inline Rigid3d LookAtOrigin(const Eigen::Vector3d& center) {
  const Eigen::Vector3d z = (-center).normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(z.dot(up)) > 0.99) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = z.cross(up).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  return Rigid3d(Eigen::Quaterniond(R), -(R * center));
}

// n camera centres spread over a sphere of radius `distance` (Fibonacci lattice).
inline std::vector<Eigen::Vector3d> SphereCameraCenters(int n, double distance) {
  std::vector<Eigen::Vector3d> c;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * i;
    c.push_back(distance * Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z));
  }
  return c;
}

// Ray (origin, unit direction) -> does it hit the shape (at t > 0)?
using RayHit = std::function<bool(const Eigen::Vector3d&, const Eigen::Vector3d&)>;

inline RayHit SphereShape(double radius) {
  return [radius](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    const double b = o.dot(d), c = o.squaredNorm() - radius * radius;
    const double disc = b * b - c;
    return disc >= 0 && (-b + std::sqrt(disc)) > 0;
  };
}

// Parameter interval of a ray inside an axis-aligned box (empty if t1 < t0).
inline void RayBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo,
                   const Eigen::Vector3d& hi, double* t0, double* t1) {
  *t0 = -1e300;
  *t1 = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-300) {
      if (o[a] < lo[a] || o[a] > hi[a]) {
        *t0 = 1;
        *t1 = 0;
        return;
      }
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    *t0 = std::max(*t0, ta);
    *t1 = std::min(*t1, tb);
  }
}

// The box [-1, 1]^3 with a square pit [-0.5, 0.5]^2 x [0.2, 1] dug into its top face: a concavity
// that no silhouette can reveal (from every direction the rim hides the pit or the outline is the
// box's).
inline const Eigen::Vector3d kPitLo(-0.5, -0.5, 0.2);
inline const Eigen::Vector3d kPitHi(0.5, 0.5, 1.0);
inline RayHit PittedBoxShape() {
  return [](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    double a0, a1, b0, b1;
    RayBox(o, d, Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1), &a0, &a1);
    a0 = std::max(a0, 0.0);
    if (a1 < a0) return false;
    // The pit, extended above the top so that it is open.
    RayBox(o, d, kPitLo, Eigen::Vector3d(0.5, 0.5, 2.0), &b0, &b1);
    if (b1 < b0) return true;
    return a0 < b0 || a1 > b1;  // part of [a0, a1] outside [b0, b1]
  };
}

// A torus around the z axis (major radius R, minor radius r), by sphere tracing its distance
// function; rays that graze the surface and exhaust the steps count as hits when they came
// within 1e-6 of it.
inline double TorusDistance(const Eigen::Vector3d& p, double R, double r) {
  const double q = std::hypot(p.x(), p.y()) - R;
  return std::hypot(q, p.z()) - r;
}
inline RayHit TorusShape(double R, double r) {
  return [R, r](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    double t = 0, closest = 1e300;
    for (int i = 0; i < 5000; ++i) {
      const double dist = TorusDistance(o + t * d, R, r);
      if (dist < 1e-8) return true;
      closest = std::min(closest, dist);
      t += dist;
      if (t > 100) return false;
    }
    return closest < 1e-6;
  };
}

inline bool InsidePittedBox(const Eigen::Vector3d& p) {
  const bool in_box = (p.array().abs() <= 1).all();
  const bool in_pit = (p.array() >= kPitLo.array()).all() && (p.array() <= kPitHi.array()).all();
  return in_box && !in_pit;
}

// The silhouette of the shape seen by a camera: a pixel is object if the ray through its centre
// hits the shape.
inline BitmapU8 RenderSilhouette(const Camera& camera, const Rigid3d& cam_from_world,
                                 const RayHit& hit) {
  BitmapU8 mask(camera.width, camera.height, 1, 0);
  const Eigen::Vector3d center = cam_from_world.Center();
  const Eigen::Matrix3d world_from_cam = cam_from_world.rotation.conjugate().toRotationMatrix();
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const Eigen::Vector2d n = camera.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
      const Eigen::Vector3d d = (world_from_cam * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
      mask(x, y) = hit(center, d) ? 255 : 0;
    }
  }
  return mask;
}

// Views of a shape from n cameras on a sphere of radius `distance`.
inline std::vector<HullView> MakeViews(int n, double distance, const RayHit& shape,
                                       const Camera& camera) {
  std::vector<HullView> views;
  const auto centers = SphereCameraCenters(n, distance);
  for (int i = 0; i < n; ++i) {
    HullView v;
    v.name = "view" + std::to_string(i) + ".png";
    v.camera = camera;
    v.cam_from_world = LookAtOrigin(centers[i]);
    v.silhouette = RenderSilhouette(camera, v.cam_from_world, shape);
    views.push_back(std::move(v));
  }
  return views;
}

// A unit-free icosphere (subdivided icosahedron pushed onto the sphere), outward oriented.
inline PlyData Icosphere(double radius, int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      mid[key] = static_cast<int>(v.size()) - 1;
      return static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> nf;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      nf.push_back({tri[0], a, c});
      nf.push_back({tri[1], b, a});
      nf.push_back({tri[2], c, b});
      nf.push_back({a, b, c});
    }
    f = nf;
  }
  PlyData m;
  for (const auto& p : v) m.vertices.push_back((radius * p).cast<float>());
  m.faces = f;
  return m;
}

// Closed, outward-oriented mesh of an axis-aligned box.
inline PlyData BoxMesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  PlyData m;
  for (int k = 0; k < 8; ++k)
    m.vertices.push_back(Eigen::Vector3f((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(),
                                         (k & 4) ? hi.z() : lo.z()));
  // Two triangles per face, counter-clockwise seen from outside.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.push_back({q[0], q[1], q[2]});
    m.faces.push_back({q[0], q[2], q[3]});
  }
  return m;
}

}  // namespace mvr::test
