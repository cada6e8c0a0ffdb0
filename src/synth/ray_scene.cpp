#include "synth/ray_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"

namespace mvr::synth {
namespace {

void EmbreeError(void*, RTCError code, const char* message) {
  LogError("Embree error {}: {}", static_cast<int>(code), message ? message : "");
}

RTCGeometry MakeGeometry(RTCDevice device, const TriangleMesh& mesh) {
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  MVR_CHECK_MSG(geom != nullptr, "rtcNewGeometry failed");
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
  auto* f = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.faces.size()));
  MVR_CHECK_MSG(v != nullptr && f != nullptr, "rtcSetNewGeometryBuffer failed (out of memory?)");
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
    std::memcpy(v + 3 * i, mesh.vertices[i].data(), 3 * sizeof(float));
  for (size_t i = 0; i < mesh.faces.size(); ++i)
    for (int k = 0; k < 3; ++k) f[3 * i + k] = static_cast<unsigned>(mesh.faces[i][k]);
  rtcCommitGeometry(geom);
  return geom;
}

inline void FillRay(RTCRay* ray, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tnear,
                    float tfar) {
  ray->org_x = o.x();
  ray->org_y = o.y();
  ray->org_z = o.z();
  ray->dir_x = d.x();
  ray->dir_y = d.y();
  ray->dir_z = d.z();
  ray->tnear = tnear;
  ray->tfar = tfar;
  ray->time = 0.0f;
  ray->mask = 0xffffffffu;
  ray->id = 0;
  ray->flags = 0;
}

}  // namespace

struct RayScene::Embree {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCScene mask_scene = nullptr;
  ~Embree() {
    if (mask_scene) rtcReleaseScene(mask_scene);
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayScene::RayScene(const SceneDescription& scene) : scene_(scene), embree_(new Embree) {
  Timer timer;
  embree_->device = rtcNewDevice(nullptr);
  MVR_CHECK_MSG(embree_->device != nullptr, "rtcNewDevice failed");
  rtcSetDeviceErrorFunction(embree_->device, EmbreeError, nullptr);
  embree_->scene = rtcNewScene(embree_->device);
  // Medium quality (the default) builds deterministically; only the high-quality builder may
  // give different trees from run to run.
  rtcSetSceneBuildQuality(embree_->scene, RTC_BUILD_QUALITY_MEDIUM);
  bool any_mask = false;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    RTCGeometry geom = MakeGeometry(embree_->device, scene.objects[i].mesh);
    rtcAttachGeometryByID(embree_->scene, geom, static_cast<unsigned>(i));
    rtcReleaseGeometry(geom);
    any_mask = any_mask || scene.objects[i].mask;
  }
  rtcCommitScene(embree_->scene);
  if (any_mask) {
    embree_->mask_scene = rtcNewScene(embree_->device);
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      if (!scene.objects[i].mask) continue;
      RTCGeometry geom = MakeGeometry(embree_->device, scene.objects[i].mesh);
      rtcAttachGeometryByID(embree_->mask_scene, geom, static_cast<unsigned>(i));
      rtcReleaseGeometry(geom);
    }
    rtcCommitScene(embree_->mask_scene);
  }
  const RTCError err = rtcGetDeviceError(embree_->device);
  MVR_CHECK_MSG(err == RTC_ERROR_NONE, "Embree failed to build the scene");
  build_seconds_ = timer.ElapsedSeconds();
}

RayScene::~RayScene() = default;

RayHit RayScene::Intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tnear,
                           float tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  FillRay(&rh.ray, origin, dir, tnear, tfar);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(embree_->scene, &context, &rh);
  RayHit hit;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return hit;
  hit.hit = true;
  hit.t = rh.ray.tfar;
  hit.object = static_cast<int>(rh.hit.geomID);
  hit.prim = static_cast<int>(rh.hit.primID);
  hit.u = rh.hit.u;
  hit.v = rh.hit.v;
  return hit;
}

bool RayScene::Occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tnear,
                        float tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  FillRay(&ray, origin, dir, tnear, tfar);
  rtcOccluded1(embree_->scene, &context, &ray);
  return ray.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
}

bool RayScene::HitsMaskedObject(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir) const {
  if (!embree_->mask_scene) return false;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  FillRay(&ray, origin, dir, 0.0f, std::numeric_limits<float>::infinity());
  rtcOccluded1(embree_->mask_scene, &context, &ray);
  return ray.tfar < 0.0f;
}

namespace {

thread_local std::vector<RTCRayHit> tl_rayhits;
thread_local std::vector<RTCRay> tl_rays;

void OccludedStream(RTCScene scene, const RayQuery* rays, int n, uint8_t* occluded) {
  std::vector<RTCRay>& buf = tl_rays;
  buf.resize(n);
  for (int i = 0; i < n; ++i)
    FillRay(&buf[i], rays[i].origin, rays[i].dir, rays[i].tnear, rays[i].tfar);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcOccluded1M(scene, &context, buf.data(), static_cast<unsigned>(n), sizeof(RTCRay));
  for (int i = 0; i < n; ++i) occluded[i] = buf[i].tfar < 0.0f && rays[i].tfar >= rays[i].tnear;
}

}  // namespace

void RayScene::IntersectMany(const RayQuery* rays, int n, RayHit* hits) const {
  if (n <= 0) return;
  std::vector<RTCRayHit>& buf = tl_rayhits;
  buf.resize(n);
  for (int i = 0; i < n; ++i) {
    FillRay(&buf[i].ray, rays[i].origin, rays[i].dir, rays[i].tnear, rays[i].tfar);
    buf[i].hit.geomID = RTC_INVALID_GEOMETRY_ID;
    buf[i].hit.primID = RTC_INVALID_GEOMETRY_ID;
    buf[i].hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect1M(embree_->scene, &context, buf.data(), static_cast<unsigned>(n), sizeof(RTCRayHit));
  for (int i = 0; i < n; ++i) {
    RayHit& h = hits[i];
    const RTCRayHit& r = buf[i];
    h = RayHit();
    if (r.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
    h.hit = true;
    h.t = r.ray.tfar;
    h.object = static_cast<int>(r.hit.geomID);
    h.prim = static_cast<int>(r.hit.primID);
    h.u = r.hit.u;
    h.v = r.hit.v;
  }
}

void RayScene::OccludedMany(const RayQuery* rays, int n, uint8_t* occluded) const {
  if (n > 0) OccludedStream(embree_->scene, rays, n, occluded);
}

void RayScene::HitsMaskedObjectMany(const RayQuery* rays, int n, uint8_t* hits) const {
  if (n <= 0) return;
  if (!embree_->mask_scene) {
    std::fill(hits, hits + n, 0);
    return;
  }
  OccludedStream(embree_->mask_scene, rays, n, hits);
}

double RayScene::RefineT(const RayHit& hit, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& dir) const {
  const TriangleMesh& m = scene_.objects[hit.object].mesh;
  const Eigen::Vector3i& f = m.faces[hit.prim];
  const Eigen::Vector3d a = m.vertices[f[0]].cast<double>();
  const Eigen::Vector3d b = m.vertices[f[1]].cast<double>();
  const Eigen::Vector3d c = m.vertices[f[2]].cast<double>();
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double denom = n.dot(dir);
  if (std::abs(denom) < 1e-12 * n.norm() * dir.norm()) return hit.t;
  const double t = n.dot(a - origin) / denom;
  // Guard against a wrong triangle (cannot happen for a real hit): keep the float result.
  if (!(std::abs(t - hit.t) <= 1e-3 * (1.0 + std::abs(hit.t)))) return hit.t;
  return t;
}

Eigen::Vector3d RayScene::FaceNormal(int object, int prim) const {
  const TriangleMesh& m = scene_.objects[object].mesh;
  const Eigen::Vector3i& f = m.faces[prim];
  const Eigen::Vector3d a = m.vertices[f[0]].cast<double>();
  const Eigen::Vector3d b = m.vertices[f[1]].cast<double>();
  const Eigen::Vector3d c = m.vertices[f[2]].cast<double>();
  return (b - a).cross(c - a).normalized();
}

}  // namespace mvr::synth
