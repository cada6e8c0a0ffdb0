#include "synth/view_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"
#include "synth/noise.h"

namespace mvr::synth {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kTile = 16;

struct WorldLight {
  LightType type;
  Eigen::Vector3f radiance;  // colour * intensity
  Eigen::Vector3f to_light;  // directional: unit vector towards the light
  Eigen::Vector3f position;  // point
  float radius;              // point: emitter radius
  float cone_tan;            // directional: tan of the half angle of the source
  Eigen::Vector3f e1, e2;    // directional: basis perpendicular to to_light
  bool shadows;
};

// Everything a tile needs about the view.
struct ViewContext {
  const SceneDescription* scene;
  const RayScene* rays;
  const std::vector<CompiledMaterial>* materials;
  const std::vector<Eigen::Matrix<float, 3, 4>>* object_from_world;
  const std::vector<float>* local_scale;
  const ViewRenderer* renderer;
  Eigen::Matrix3f world_from_cam_f;
  Eigen::Matrix3d world_from_cam;
  Eigen::Vector3f center_f;
  Eigen::Vector3d center;
  std::vector<WorldLight> lights;
  Eigen::Vector3f background_top, background_bottom;
  float inv_focal;
  float gain;  // exposure times this view's exposure jitter
  float inv_gamma;
  float read_noise, shot_noise;
  float vignetting, inv_corner_r2;
  float cx, cy;
  int spp;
  int grid;  // samples form a grid x grid when spp is a square, else a Latin hypercube
  bool jitter;
  uint64_t seed;
  int view_index;
  bool has_masks;
  float scene_scale;  // for ray offsets
};

inline Eigen::Vector3f Background(const ViewContext& c, const Eigen::Vector3f& dir) {
  const float z = dir.z() / dir.norm();
  const float t = 0.5f + 0.5f * z;
  return c.background_bottom + t * (c.background_top - c.background_bottom);
}

// Uniform point in the unit disk (rejection sampling: no trigonometry).
inline void Disk(StreamRng& rng, float* a, float* b) {
  for (int i = 0; i < 64; ++i) {
    *a = 2.0f * rng.UniformF() - 1.0f;
    *b = 2.0f * rng.UniformF() - 1.0f;
    if (*a * *a + *b * *b <= 1.0f) return;
  }
  *a = *b = 0.0f;
}

// What shading needs about the surface seen by one sample.
struct Surface {
  Eigen::Vector3f p, ng, ns, view, albedo;
  const CompiledMaterial* material = nullptr;  // nullptr: the ray missed (background)
};

Surface SetUpSurface(const ViewContext& c, const Eigen::Vector3f& dir, const RayHit& hit) {
  Surface s;
  if (!hit.hit) {
    s.albedo = Background(c, dir);
    return s;
  }
  const TriangleMesh& mesh = c.scene->objects[hit.object].mesh;
  const Eigen::Vector3i& f = mesh.faces[hit.prim];
  const Eigen::Vector3f& v0 = mesh.vertices[f[0]];
  const Eigen::Vector3f& v1 = mesh.vertices[f[1]];
  const Eigen::Vector3f& v2 = mesh.vertices[f[2]];
  const float w0 = 1.0f - hit.u - hit.v;
  s.p = w0 * v0 + hit.u * v1 + hit.v * v2;
  s.view = -dir.normalized();  // towards the camera
  Eigen::Vector3f ng = (v1 - v0).cross(v2 - v0);
  const float ng_len = ng.norm();
  ng = ng_len > 0 ? Eigen::Vector3f(ng / ng_len) : s.view;
  const bool back = ng.dot(s.view) < 0.0f;  // surfaces are two-sided
  if (back) ng = -ng;
  Eigen::Vector3f ns = ng;
  const size_t k = 3 * static_cast<size_t>(hit.prim);
  if (mesh.HasNormals()) {
    ns = w0 * mesh.corner_normals[k] + hit.u * mesh.corner_normals[k + 1] +
         hit.v * mesh.corner_normals[k + 2];
    const float len = ns.norm();
    ns = len > 0 ? Eigen::Vector3f(ns / len) : ng;
    if (back) ns = -ns;
    if (ns.dot(s.view) < 0.0f) ns = ng;  // interpolated normal turned away at a silhouette
  }
  Eigen::Vector2f uv = Eigen::Vector2f::Zero();
  if (mesh.HasUvs())
    uv = w0 * mesh.corner_uvs[k] + hit.u * mesh.corner_uvs[k + 1] + hit.v * mesh.corner_uvs[k + 2];
  const Eigen::Matrix<float, 3, 4>& ofw = (*c.object_from_world)[hit.object];
  const Eigen::Vector3f p_local = ofw.leftCols<3>() * s.p + ofw.col(3);
  // Size of the pixel on the surface: depth / focal, stretched by the slant.
  const float cos_view = std::max(std::abs(ng.dot(s.view)), 0.2f);
  const float footprint = hit.t * c.inv_focal / cos_view * (*c.local_scale)[hit.object];
  s.material = &(*c.materials)[hit.object];
  s.albedo = s.material->texture.Albedo(p_local, uv, footprint);
  s.ng = ng;
  s.ns = ns;
  return s;
}

// Direction towards the light (unit), distance (+inf for directional) and irradiance factor.
inline void LightSample(const WorldLight& light, const Eigen::Vector3f& p, StreamRng& rng,
                        Eigen::Vector3f* l, float* dist, float* falloff) {
  if (light.type == LightType::kDirectional) {
    *l = light.to_light;
    if (light.cone_tan > 0.0f) {
      float a, b;
      Disk(rng, &a, &b);
      *l = (*l + light.cone_tan * (a * light.e1 + b * light.e2)).normalized();
    }
    *dist = kInf;
    *falloff = 1.0f;
    return;
  }
  Eigen::Vector3f pos = light.position;
  if (light.radius > 0.0f) {
    float a, b;
    Disk(rng, &a, &b);
    const float z = 2.0f * rng.UniformF() - 1.0f;
    pos +=
        light.radius * Eigen::Vector3f(a, b, z * std::sqrt(std::max(0.0f, 1.0f - a * a - b * b)));
  }
  *l = pos - p;
  const float d2 = l->squaredNorm();
  *dist = std::sqrt(d2);
  *l /= *dist;
  *falloff = 1.0f / std::max(d2, 1e-6f);
}

// Per-thread scratch buffers of a tile.
struct TileBuffers {
  std::vector<RayQuery> queries;
  std::vector<RayHit> hits;
  std::vector<Surface> surfaces;
  std::vector<Eigen::Vector3f> radiance;
  std::vector<RayQuery> shadow_queries;
  std::vector<uint8_t> occluded, mask_hits;
  std::vector<Eigen::Vector3f> light_dirs;
  std::vector<float> light_weights;
  std::vector<StreamRng> rngs;
};
thread_local TileBuffers tl_tile;

// Inverting the distortion for the samples of one pixel: the camera model's CamFromImg, solved
// by a chord (simplified Newton) iteration that starts from the pixel centre's solution moved by
// the inverse Jacobian there, and keeps that inverse Jacobian. The samples are within half a
// pixel of the centre, so each step gains about four digits; the iteration stops when the
// residual is below 1e-10 in normalised coordinates (~1e-7 pixels), falling back to the model's
// own Newton iteration if it does not get there.
template <typename Model>
struct PixelUndistorter {
  Eigen::Vector2d centre;  // normalised coordinates of the pixel centre
  double inv_jac[4] = {1, 0, 0, 1};

  PixelUndistorter(const double* params, const Eigen::Vector2d& uv_centre) : centre(uv_centre) {
    if constexpr (Model::kNumExtraParams > 0) {
      double du, dv, J[4];
      Model::DistortionJacobian(params + Model::kExtraIdx, centre.x(), centre.y(), &du, &dv, J,
                                nullptr);
      const double a = 1.0 + J[0], b = J[1], c = J[2], d = 1.0 + J[3];
      const double det = a * d - b * c;
      if (std::abs(det) > 1e-12) {
        inv_jac[0] = d / det;
        inv_jac[1] = -b / det;
        inv_jac[2] = -c / det;
        inv_jac[3] = a / det;
      }
    }
  }

  // (x, y): pixel position inside the pixel whose centre this is.
  void Undistort(const double* params, double x, double y, double* u, double* v) const {
    if constexpr (Model::kNumExtraParams == 0) {
      Model::CamFromImg(params, x, y, u, v);
    } else {
      const double ud = (x - params[Model::kCx]) / params[Model::kFx];
      const double vd = (y - params[Model::kCy]) / params[Model::kFy];
      const double ud_c = (std::floor(x) + 0.5 - params[Model::kCx]) / params[Model::kFx];
      const double vd_c = (std::floor(y) + 0.5 - params[Model::kCy]) / params[Model::kFy];
      const double* extra = params + Model::kExtraIdx;
      double cu = centre.x() + inv_jac[0] * (ud - ud_c) + inv_jac[1] * (vd - vd_c);
      double cv = centre.y() + inv_jac[2] * (ud - ud_c) + inv_jac[3] * (vd - vd_c);
      for (int iter = 0; iter < 8; ++iter) {
        double du, dv;
        Model::Distortion(extra, cu, cv, &du, &dv);
        const double ru = cu + du - ud, rv = cv + dv - vd;
        if (ru * ru + rv * rv < 1e-20 * (1.0 + cu * cu + cv * cv)) {
          *u = cu;
          *v = cv;
          return;
        }
        cu -= inv_jac[0] * ru + inv_jac[1] * rv;
        cv -= inv_jac[2] * ru + inv_jac[3] * rv;
      }
      Model::CamFromImg(params, x, y, u, v);
    }
  }
};

template <typename Model>
void RenderTile(const ViewContext& c, const double* params, int x0, int y0, int x1, int y1,
                RenderedView* out) {
  const Camera& cam = c.scene->camera;
  const int width = cam.width;
  const int tw = x1 - x0, th = y1 - y0, npx = tw * th;
  const int spp = c.spp;
  // Rays of the tile: the pixel centres first (depth, mask, and the only sample when spp == 1),
  // then the samples, pixel after pixel. Each pixel has its own random stream.
  const int nsamples = spp == 1 ? 0 : npx * spp;
  TileBuffers& b = tl_tile;
  b.queries.resize(npx + nsamples);
  b.hits.resize(npx + nsamples);
  b.rngs.clear();
  for (int j = 0; j < th; ++j) {
    for (int i = 0; i < tw; ++i) {
      const int x = x0 + i, y = y0 + j, k = j * tw + i;
      const Eigen::Vector2d& uvc = c.renderer->PixelCentreRay(x, y);
      b.queries[k].origin = c.center_f;
      b.queries[k].dir = (c.world_from_cam * Eigen::Vector3d(uvc.x(), uvc.y(), 1.0)).cast<float>();
      b.queries[k].tnear = 0.0f;
      b.queries[k].tfar = kInf;
      const uint64_t pixel = static_cast<uint64_t>(y) * width + x;
      b.rngs.emplace_back(StreamKey(c.seed, static_cast<uint64_t>(c.view_index), pixel, 0x5a3b));
      if (spp == 1) continue;
      StreamRng& rng = b.rngs.back();
      const PixelUndistorter<Model> undistorter(params, uvc);
      float sx[64], sy[64];
      const int n = std::min(spp, 64);
      for (int base = 0; base < spp; base += n) {
        const int m = std::min(n, spp - base);
        if (c.grid > 0) {
          for (int s = 0; s < m; ++s) {
            const int id = base + s;
            const float jx = c.jitter ? rng.UniformF() : 0.5f;
            const float jy = c.jitter ? rng.UniformF() : 0.5f;
            sx[s] = (static_cast<float>(id % c.grid) + jx) / c.grid;
            sy[s] = (static_cast<float>(id / c.grid) + jy) / c.grid;
          }
        } else {
          // Latin hypercube: stratified in x and in y, the y strata shuffled.
          for (int s = 0; s < m; ++s) {
            sx[s] = (s + (c.jitter ? rng.UniformF() : 0.5f)) / m;
            sy[s] = (s + (c.jitter ? rng.UniformF() : 0.5f)) / m;
          }
          for (int s = m - 1; s > 0; --s) {
            const int r = static_cast<int>(rng.Next() % static_cast<uint64_t>(s + 1));
            std::swap(sy[s], sy[r]);
          }
        }
        for (int s = 0; s < m; ++s) {
          double un, vn;
          undistorter.Undistort(params, x + static_cast<double>(sx[s]),
                                y + static_cast<double>(sy[s]), &un, &vn);
          RayQuery& q = b.queries[npx + k * spp + base + s];
          q.origin = c.center_f;
          q.dir = c.world_from_cam_f *
                  Eigen::Vector3f(static_cast<float>(un), static_cast<float>(vn), 1.0f);
          q.tnear = 0.0f;
          q.tfar = kInf;
        }
      }
    }
  }
  c.rays->IntersectMany(b.queries.data(), npx + nsamples, b.hits.data());

  // Ground truth of the pixel centres.
  for (int k = 0; k < npx; ++k) {
    const int x = x0 + k % tw, y = y0 + k / tw;
    const RayHit& h = b.hits[k];
    out->depth(x, y) =
        h.hit ? static_cast<float>(c.rays->RefineT(h, c.center, b.queries[k].dir.cast<double>()))
              : kInf;
  }
  if (c.has_masks) {
    b.mask_hits.resize(npx);
    c.rays->HitsMaskedObjectMany(b.queries.data(), npx, b.mask_hits.data());
    for (int k = 0; k < npx; ++k) out->mask(x0 + k % tw, y0 + k / tw) = b.mask_hits[k] ? 255 : 0;
  }

  // Shading: surfaces, then one stream of shadow rays per light.
  const int first = spp == 1 ? 0 : npx;
  const int ns = spp == 1 ? npx : nsamples;
  auto pixel_of = [&](int s) { return spp == 1 ? s : s / spp; };
  b.surfaces.resize(ns);
  b.radiance.assign(ns, Eigen::Vector3f::Zero());
  for (int s = 0; s < ns; ++s) {
    b.surfaces[s] = SetUpSurface(c, b.queries[first + s].dir, b.hits[first + s]);
    if (!b.surfaces[s].material) b.radiance[s] = b.surfaces[s].albedo;  // background
  }
  const float offset = 2e-4f * c.scene_scale;
  b.shadow_queries.resize(ns);
  b.occluded.resize(ns);
  b.light_dirs.resize(ns);
  b.light_weights.resize(ns);
  for (const WorldLight& light : c.lights) {
    if (light.type == LightType::kAmbient) {
      for (int s = 0; s < ns; ++s)
        if (b.surfaces[s].material)
          b.radiance[s] += b.surfaces[s].albedo.cwiseProduct(light.radiance);
      continue;
    }
    for (int s = 0; s < ns; ++s) {
      const Surface& sf = b.surfaces[s];
      RayQuery& q = b.shadow_queries[s];
      q.tnear = 1.0f;
      q.tfar = 0.0f;  // inactive unless lit
      b.light_weights[s] = 0.0f;
      if (!sf.material) continue;
      Eigen::Vector3f l;
      float dist, falloff;
      LightSample(light, sf.p, b.rngs[pixel_of(s)], &l, &dist, &falloff);
      const float ndotl = sf.ns.dot(l);
      if (ndotl <= 0.0f || sf.ng.dot(l) <= 0.0f) continue;
      b.light_dirs[s] = l;
      b.light_weights[s] = falloff;
      if (light.shadows) {
        q.origin = sf.p + offset * sf.ng;
        q.dir = l;
        q.tnear = 0.0f;
        q.tfar = dist == kInf ? kInf : dist * (1.0f - 1e-4f);
      }
    }
    if (light.shadows) {
      c.rays->OccludedMany(b.shadow_queries.data(), ns, b.occluded.data());
    } else {
      std::fill(b.occluded.begin(), b.occluded.end(), 0);
    }
    for (int s = 0; s < ns; ++s) {
      if (b.light_weights[s] == 0.0f || b.occluded[s]) continue;
      const Surface& sf = b.surfaces[s];
      const Eigen::Vector3f& l = b.light_dirs[s];
      Eigen::Vector3f contribution = sf.albedo * sf.ns.dot(l);
      if (sf.material->has_specular) {
        const Eigen::Vector3f h = (l + sf.view).normalized();
        const float ndoth = std::max(0.0f, sf.ns.dot(h));
        contribution += sf.material->specular * std::pow(ndoth, sf.material->shininess);
      }
      b.radiance[s] += b.light_weights[s] * contribution.cwiseProduct(light.radiance);
    }
  }

  // Image formation: box filter, gain, vignetting, gamma, noise, 8 bits.
  for (int k = 0; k < npx; ++k) {
    const int x = x0 + k % tw, y = y0 + k / tw;
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    if (spp == 1) {
      sum = b.radiance[k];
    } else {
      for (int s = 0; s < spp; ++s) sum += b.radiance[k * spp + s];
      sum /= static_cast<float>(spp);
    }
    float gain = c.gain;
    if (c.vignetting > 0.0f) {
      const float dx = x + 0.5f - c.cx, dy = y + 0.5f - c.cy;
      gain *= 1.0f - c.vignetting * (dx * dx + dy * dy) * c.inv_corner_r2;
    }
    const uint64_t pixel = static_cast<uint64_t>(y) * width + x;
    StreamRng noise(StreamKey(c.seed, static_cast<uint64_t>(c.view_index), pixel, 0x6e6f697365));
    uint8_t* rgb = &out->image(x, y, 0);
    for (int ch = 0; ch < 3; ++ch) {
      const float linear = std::min(1.0f, std::max(0.0f, sum[ch] * gain));
      float value = 255.0f * std::pow(linear, c.inv_gamma);
      if (c.read_noise > 0.0f || c.shot_noise > 0.0f) {
        const float sigma =
            std::sqrt(c.read_noise * c.read_noise + c.shot_noise * c.shot_noise * linear);
        value += sigma * static_cast<float>(noise.Normal());
      }
      rgb[ch] = static_cast<uint8_t>(std::min(255.0f, std::max(0.0f, std::round(value))));
    }
  }
}

}  // namespace

ViewRenderer::ViewRenderer(const SceneDescription& scene, const RayScene& rays)
    : scene_(scene), rays_(rays) {
  for (const SceneObject& o : scene.objects) {
    materials_.emplace_back(o.material);
    object_from_world_.push_back(o.object_from_world.matrix().topRows<3>().cast<float>());
    local_scale_.push_back(
        static_cast<float>(std::cbrt(std::abs(o.object_from_world.linear().determinant()))));
  }
  const Camera& cam = scene.camera;
  centre_rays_.resize(static_cast<size_t>(cam.width) * cam.height);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x)
      centre_rays_[static_cast<size_t>(y) * cam.width + x] =
          cam.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
  }
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(cam.width, 0), Eigen::Vector2d(0, cam.height),
        Eigen::Vector2d(cam.width, cam.height)}) {
    max_radius_ = std::max(max_radius_, cam.CamFromImg(corner).norm());
  }
}

RenderedView ViewRenderer::Render(const Rigid3d& cam_from_world, const Rigid3d& world_from_lights,
                                  int view_index, uint64_t seed, int samples_per_pixel,
                                  int num_threads) const {
  const Camera& cam = scene_.camera;
  const RenderSettings& rs = scene_.render;
  ViewContext c;
  c.scene = &scene_;
  c.rays = &rays_;
  c.materials = &materials_;
  c.object_from_world = &object_from_world_;
  c.local_scale = &local_scale_;
  c.renderer = this;
  c.world_from_cam = cam_from_world.rotation.conjugate().toRotationMatrix();
  c.world_from_cam_f = c.world_from_cam.cast<float>();
  c.center = cam_from_world.Center();
  c.center_f = c.center.cast<float>();
  for (const LightDesc& l : scene_.lights) {
    WorldLight w;
    w.type = l.type;
    w.radiance = (l.color * l.intensity).cast<float>();
    w.to_light = (world_from_lights.rotation * -l.direction).normalized().cast<float>();
    w.position = (world_from_lights * l.position).cast<float>();
    w.radius = static_cast<float>(l.radius);
    w.cone_tan = static_cast<float>(std::tan(0.5 * l.angle_deg * 3.14159265358979 / 180.0));
    Eigen::Vector3f any =
        std::abs(w.to_light.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
    w.e1 = w.to_light.cross(any).normalized();
    w.e2 = w.to_light.cross(w.e1);
    w.shadows = l.shadows;
    c.lights.push_back(w);
  }
  c.background_top = rs.background_top.cast<float>();
  c.background_bottom = rs.background_bottom.cast<float>();
  c.inv_focal = static_cast<float>(1.0 / cam.MeanFocalLength());
  StreamRng view_rng(StreamKey(seed, static_cast<uint64_t>(view_index), 0x65787070ull));
  const double jitter_gain = 1.0 + rs.exposure_jitter * view_rng.Normal();
  c.gain = static_cast<float>(rs.exposure * std::max(0.1, jitter_gain));
  c.inv_gamma = static_cast<float>(1.0 / rs.gamma);
  c.read_noise = static_cast<float>(rs.read_noise);
  c.shot_noise = static_cast<float>(rs.shot_noise);
  c.vignetting = static_cast<float>(rs.vignetting);
  c.cx = static_cast<float>(cam.PrincipalPointX());
  c.cy = static_cast<float>(cam.PrincipalPointY());
  const float corner_x = std::max(c.cx, cam.width - c.cx),
              corner_y = std::max(c.cy, cam.height - c.cy);
  c.inv_corner_r2 = 1.0f / (corner_x * corner_x + corner_y * corner_y);
  c.spp = samples_per_pixel > 0 ? samples_per_pixel : rs.samples_per_pixel;
  const int g = static_cast<int>(std::lround(std::sqrt(static_cast<double>(c.spp))));
  c.grid = g * g == c.spp ? g : 0;
  c.jitter = rs.jitter;
  c.seed = seed;
  c.view_index = view_index;
  c.has_masks = scene_.HasMasks();
  float scale = 1.0f;
  for (const SceneObject& o : scene_.objects) {
    const Eigen::AlignedBox3d box = o.mesh.BoundingBox();
    scale = std::max(scale, static_cast<float>(box.max().cwiseAbs().maxCoeff()));
    scale = std::max(scale, static_cast<float>(box.min().cwiseAbs().maxCoeff()));
  }
  c.scene_scale = std::min(scale, 1000.0f) / 10.0f;

  RenderedView out;
  out.image = BitmapU8(cam.width, cam.height, 3);
  out.depth = BitmapF(cam.width, cam.height, 1, kInf);
  if (c.has_masks) out.mask = BitmapU8(cam.width, cam.height, 1, 0);
  const int tiles_x = (cam.width + kTile - 1) / kTile;
  const int tiles_y = (cam.height + kTile - 1) / kTile;
  const double* params = cam.params.data();
  ParallelForRange(
      0, static_cast<int64_t>(tiles_x) * tiles_y, 1,
      [&](int64_t begin, int64_t end) {
        for (int64_t t = begin; t < end; ++t) {
          const int tx = static_cast<int>(t % tiles_x), ty = static_cast<int>(t / tiles_x);
          const int x0 = tx * kTile, y0 = ty * kTile;
          const int x1 = std::min(cam.width, x0 + kTile), y1 = std::min(cam.height, y0 + kTile);
          VisitCameraModel(cam.model_id, [&](auto model) {
            RenderTile<decltype(model)>(c, params, x0, y0, x1, y1, &out);
          });
        }
      },
      num_threads);
  return out;
}

}  // namespace mvr::synth
