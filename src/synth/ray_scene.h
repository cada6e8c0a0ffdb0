// The scene's triangles in Embree BVHs: closest-hit and occlusion queries (internal to synth; the
// Embree types stay in ray_scene.cpp).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>

#include <Eigen/Core>

#include "mvr/synth/scene.h"

namespace mvr::synth {

struct RayHit {
  bool hit = false;
  float t = std::numeric_limits<float>::infinity();  // in units of the ray direction's length
  int object = -1;                                   // index into SceneDescription::objects
  int prim = -1;                                     // face index in the object's mesh
  float u = 0.0f, v = 0.0f;  // barycentrics: point = (1 - u - v) v0 + u v1 + v v2
};

struct RayQuery {
  Eigen::Vector3f origin;
  Eigen::Vector3f dir;
  float tnear = 0.0f;
  float tfar = std::numeric_limits<float>::infinity();  // tfar < tnear: inactive (no query)
};

class RayScene {
 public:
  explicit RayScene(const SceneDescription& scene);  // keeps a reference to the scene
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  RayHit Intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tnear = 0.0f,
                   float tfar = std::numeric_limits<float>::infinity()) const;
  // True if any triangle lies on the ray between tnear and tfar.
  bool Occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tnear,
                float tfar) const;
  // Many rays at once through Embree's stream interface (faster for coherent rays, e.g. the
  // samples of a tile); results are the same as ray by ray.
  void IntersectMany(const RayQuery* rays, int n, RayHit* hits) const;
  void OccludedMany(const RayQuery* rays, int n, uint8_t* occluded) const;
  // Masked objects only (all false without masked objects).
  void HitsMaskedObjectMany(const RayQuery* rays, int n, uint8_t* hits) const;

  // True if the ray meets a masked object (other objects ignored); false without masked objects.
  bool HitsMaskedObject(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir) const;

  // The hit recomputed in double precision: the ray parameter t (for the same, unnormalised
  // direction) of the intersection with the plane of the hit triangle. Returns the float t if
  // the ray is (nearly) parallel to the plane.
  double RefineT(const RayHit& hit, const Eigen::Vector3d& origin,
                 const Eigen::Vector3d& dir) const;
  // Unit geometric normal of a face (counter-clockwise orientation).
  Eigen::Vector3d FaceNormal(int object, int prim) const;

  const SceneDescription& scene() const { return scene_; }
  double build_seconds() const { return build_seconds_; }

 private:
  struct Embree;
  const SceneDescription& scene_;
  std::unique_ptr<Embree> embree_;
  double build_seconds_ = 0.0;
};

}  // namespace mvr::synth
