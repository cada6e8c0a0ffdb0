#include "report_view3d.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include "mvr/io/atomic_file.h"
#include "mvr/pipeline/report.h"

#ifndef MVR_THREEJS_DIR
#define MVR_THREEJS_DIR "/usr/share/javascript/three"
#endif

namespace fs = std::filesystem;

namespace mvr::internal {
namespace {

// Indices 0..n-1 thinned evenly to at most max_count (all of them when n <= max_count): a
// deterministic sample that keeps the spatial spread of a cloud stored in scan order.
std::vector<size_t> EvenSample(size_t n, size_t max_count) {
  std::vector<size_t> out;
  const size_t m = std::min(n, max_count);
  out.reserve(m);
  for (size_t i = 0; i < m; ++i) out.push_back(i * n / m);
  return out;
}

std::string Base64(const void* data, size_t size) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* b = static_cast<const uint8_t*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t v = (uint32_t(b[i]) << 16) | (i + 1 < size ? uint32_t(b[i + 1]) << 8 : 0) |
                       (i + 2 < size ? uint32_t(b[i + 2]) : 0);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < size ? kAlphabet[v & 63] : '=';
  }
  return out;
}

template <typename T>
std::string Base64Of(const std::vector<T>& v) {
  return Base64(v.data(), v.size() * sizeof(T));
}

// Positions relative to `origin` as float32 (little-endian, as every browser's typed arrays on
// the machines we run on), so that large world coordinates keep their precision.
std::vector<float> Relative(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<size_t>& keep, const Eigen::Vector3d& origin) {
  std::vector<float> out;
  out.reserve(3 * keep.size());
  for (size_t i : keep) {
    for (int k = 0; k < 3; ++k) out.push_back(static_cast<float>(points[i][k] - origin[k]));
  }
  return out;
}

std::vector<uint8_t> Rgb(const std::vector<Color>& colors, const std::vector<size_t>& keep) {
  std::vector<uint8_t> out;
  out.reserve(3 * keep.size());
  for (size_t i : keep) {
    const Color c = i < colors.size() ? colors[i] : Color(170, 170, 170);
    out.insert(out.end(), {c[0], c[1], c[2]});
  }
  return out;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// Green (no error) through yellow to red (the largest error of the model).
Color ErrorColor(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double r = t < 0.5 ? 2 * t : 1.0, g = t < 0.5 ? 1.0 : 2 * (1 - t);
  return Color(static_cast<uint8_t>(40 + 200 * r), static_cast<uint8_t>(40 + 160 * g), 40);
}

// Runs in the page: decodes the arrays, builds the three.js scene, renders on every change of
// the orbit controls, and records on <html> what it drew (data-mvr-view3d, -points) so that a
// headless browser can check it.
constexpr const char* kViewScript = R"JS(
(function () {
  var root = document.documentElement;
  var box = document.getElementById('mvr-view3d');
  function bytes(s) {
    var b = atob(s), a = new Uint8Array(b.length);
    for (var i = 0; i < b.length; ++i) a[i] = b.charCodeAt(i);
    return a;
  }
  function f32(s) { return new Float32Array(bytes(s).buffer); }
  function u32(s) { return new Uint32Array(bytes(s).buffer); }
  function rgb(s) {
    var b = bytes(s), c = new Float32Array(b.length);
    for (var i = 0; i < b.length; ++i) c[i] = b[i] / 255;
    return c;
  }
  function geometry(pos, col) {
    var g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(f32(pos), 3));
    g.setAttribute('color', new THREE.BufferAttribute(rgb(col), 3));
    return g;
  }
  try {
    var d = JSON.parse(document.getElementById('mvr-view3d-data').textContent);
    var canvasBox = document.getElementById('mvr-view3d-canvas');
    var w = Math.max(320, Math.min(1040, canvasBox.clientWidth || 1040)), h = 600;
    var renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(w, h);
    canvasBox.appendChild(renderer.domElement);
    var scene = new THREE.Scene();
    scene.background = new THREE.Color(0x20242a);
    var r = d.radius;
    var camera = new THREE.PerspectiveCamera(50, w / h, r * 0.005, r * 200);
    camera.up.set(d.up[0], d.up[1], d.up[2]);
    camera.position.set(d.eye[0], d.eye[1], d.eye[2]);
    var layers = {}, points = 0;
    function add(name, object) { layers[name] = object; scene.add(object); }
    if (d.sparse && d.sparse.n > 0) {
      add('sparse', new THREE.Points(geometry(d.sparse.pos, d.sparse.rgb), new THREE.PointsMaterial(
          {size: 3, sizeAttenuation: false, vertexColors: THREE.VertexColors})));
      points += d.sparse.n;
    }
    if (d.fused && d.fused.n > 0) {
      add('fused', new THREE.Points(geometry(d.fused.pos, d.fused.rgb), new THREE.PointsMaterial(
          {size: 1.5, sizeAttenuation: false, vertexColors: THREE.VertexColors})));
      points += d.fused.n;
    }
    if (d.hull && d.hull.triangles > 0) {
      var g = geometry(d.hull.pos, d.hull.rgb);
      g.setIndex(new THREE.BufferAttribute(u32(d.hull.idx), 1));
      add('hull', new THREE.Mesh(g, new THREE.MeshBasicMaterial({vertexColors: THREE.VertexColors,
          side: THREE.DoubleSide, transparent: true, opacity: 0.55, depthWrite: false})));
    }
    if (d.cameras && d.cameras.n > 0) {
      add('cameras', new THREE.LineSegments(geometry(d.cameras.pos, d.cameras.rgb),
          new THREE.LineBasicMaterial({vertexColors: THREE.VertexColors})));
    }
    var controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.target.set(0, 0, 0);
    controls.screenSpacePanning = true;
    function render() { renderer.render(scene, camera); }
    controls.addEventListener('change', render);
    controls.update();
    var toggles = document.querySelectorAll('#mvr-view3d input[data-layer]');
    for (var i = 0; i < toggles.length; ++i) {
      var layer = layers[toggles[i].getAttribute('data-layer')];
      if (!layer) { toggles[i].parentNode.style.display = 'none'; continue; }
      toggles[i].addEventListener('change', (function (l) {
        return function (e) { l.visible = e.target.checked; render(); };
      })(layer));
    }
    render();
    root.setAttribute('data-mvr-view3d-points', String(points));
    var rc = renderer.domElement.getBoundingClientRect();
    root.setAttribute('data-mvr-view3d-rect', [rc.left + window.scrollX, rc.top + window.scrollY,
        rc.width, rc.height].map(Math.round).join(','));
    root.setAttribute('data-mvr-view3d', 'rendered');
  } catch (e) {
    root.setAttribute('data-mvr-view3d', 'failed');
    box.insertAdjacentHTML('beforeend', '<p class="mvr-note">The 3-D view failed (' +
        String(e).replace(/</g, '&lt;') + '); the pictures below show the model.</p>');
    throw e;
  }
})();
)JS";

// Collects the page's script errors on <html> (data-mvr-js-errors), first in the page so that it
// sees the errors of everything after it.
constexpr const char* kErrorCollector = R"JS(
(function () {
  var errors = [];
  function note(m) {
    errors.push(String(m));
    document.documentElement.setAttribute('data-mvr-js-errors', JSON.stringify(errors));
  }
  window.addEventListener('error', function (e) { note(e.message || e); });
  window.addEventListener('unhandledrejection', function (e) { note(e.reason); });
  var consoleError = console.error;
  console.error = function () {
    note(Array.prototype.join.call(arguments, ' '));
    return consoleError.apply(console, arguments);
  };
})();
)JS";

}  // namespace

PlyData DecimateMesh(const PlyData& mesh, size_t max_triangles) {
  if (mesh.faces.size() <= max_triangles || mesh.vertices.empty()) return mesh;
  Eigen::Vector3f lo = mesh.vertices[0], hi = mesh.vertices[0];
  for (const Eigen::Vector3f& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  // Vertex clustering: the vertices of one grid cell merge into their mean, and the triangles
  // that collapse vanish. A closed surface keeps about twice as many triangles as occupied
  // cells, so the first cell size aims there and grows until the mesh fits.
  const double area_cells = 0.5 * static_cast<double>(max_triangles);
  double cell = std::max(1e-9, static_cast<double>((hi - lo).norm()) / std::sqrt(area_cells));
  for (;;) {
    std::map<std::array<int64_t, 3>, uint32_t> cell_of;
    std::vector<uint32_t> remap(mesh.vertices.size());
    std::vector<Eigen::Vector3d> sum;
    std::vector<Eigen::Vector3d> color_sum;
    std::vector<int> count;
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      const Eigen::Vector3f q = (mesh.vertices[i] - lo) / static_cast<float>(cell);
      const std::array<int64_t, 3> key = {static_cast<int64_t>(q.x()), static_cast<int64_t>(q.y()),
                                          static_cast<int64_t>(q.z())};
      const auto [it, added] = cell_of.emplace(key, static_cast<uint32_t>(sum.size()));
      if (added) {
        sum.emplace_back(Eigen::Vector3d::Zero());
        color_sum.emplace_back(Eigen::Vector3d::Zero());
        count.push_back(0);
      }
      remap[i] = it->second;
      sum[it->second] += mesh.vertices[i].cast<double>();
      if (mesh.HasColors()) color_sum[it->second] += mesh.colors[i].cast<double>();
      ++count[it->second];
    }
    PlyData out;
    for (const Eigen::Vector3i& f : mesh.faces) {
      const Eigen::Vector3i g(remap[f[0]], remap[f[1]], remap[f[2]]);
      if (g[0] != g[1] && g[1] != g[2] && g[0] != g[2]) out.faces.push_back(g);
    }
    if (out.faces.size() > max_triangles) {
      cell *= 1.25;
      continue;
    }
    for (size_t c = 0; c < sum.size(); ++c) {
      out.vertices.push_back((sum[c] / count[c]).cast<float>());
      if (mesh.HasColors()) out.colors.push_back((color_sum[c] / count[c]).cast<uint8_t>());
    }
    return out;
  }
}

std::string ReadableNumber(double value, int decimals) {
  if (!std::isfinite(value)) return fmt::format("{}", value);
  std::string s = fmt::format("{:.{}f}", std::abs(value), decimals);
  const size_t dot = s.find('.');
  const size_t int_end = dot == std::string::npos ? s.size() : dot;
  std::string grouped;
  for (size_t i = 0; i < int_end; ++i) {
    if (i > 0 && (int_end - i) % 3 == 0) grouped += ',';
    grouped += s[i];
  }
  grouped += s.substr(int_end);
  const bool negative = value < 0 && grouped.find_first_not_of("0.,") != std::string::npos;
  return negative ? "-" + grouped : grouped;
}

std::vector<ImageStats> ComputeImageStats(const SparseModelView& view) {
  std::vector<ImageStats> out;
  if (!view.has_model) return out;
  std::map<std::string, const ImagePoseError*> truth;
  if (view.aligned()) {
    for (const ImagePoseError& e : view.comparison.images) truth[e.name] = &e;
  }
  const Reconstruction& est = view.est;
  for (const auto& [id, im] : est.Images()) {
    ImageStats s;
    s.name = im.name;
    s.registered = im.registered;
    s.keypoints = im.points2D.size();
    double sum = 0;
    const Camera& camera = est.GetCamera(im.camera_id);
    for (const Point2D& p : im.points2D) {
      if (!p.HasPoint3D()) continue;
      ++s.observations;
      if (!im.registered) continue;
      const auto it = est.Points3D().find(p.point3D_id);
      if (it == est.Points3D().end()) continue;
      const Eigen::Vector3d in_cam = im.cam_from_world * it->second.xyz;
      if (in_cam.z() <= 0) continue;
      sum += (camera.ImgFromCam(in_cam) - p.xy).norm();
    }
    if (im.registered && s.observations > 0) s.reprojection_error_px = sum / s.observations;
    const auto t = truth.find(im.name);
    if (t != truth.end() && t->second->registered) {
      s.rotation_error_deg = t->second->rotation_error_deg;
      s.center_error_rel = t->second->center_error_rel;
    }
    out.push_back(s);
  }
  std::sort(out.begin(), out.end(),
            [](const ImageStats& a, const ImageStats& b) { return a.name < b.name; });
  if (view.has_gt) {
    for (const auto& [id, im] : view.gt.Images()) {
      if (!im.registered || est.FindImageWithName(im.name)) continue;
      ImageStats s;
      s.name = im.name;
      out.push_back(s);
    }
  }
  return out;
}

View3dScene BuildView3dScene(const SparseModelView& view, const std::vector<ImageStats>& stats,
                             const std::string& fused_ply, const std::string& hull_ply) {
  View3dScene scene;
  // The stage outputs are in the SfM model's frame; the view shows the truth's when aligned.
  const bool aligned = view.aligned();
  const Sim3d gt_from_est = aligned ? view.comparison.gt_from_est : Sim3d();
  const auto to_view = [&](const Eigen::Vector3d& p) { return gt_from_est * p; };
  if (view.has_model) {
    for (const auto& [id, p] : view.est.Points3D()) {
      scene.sparse_points.push_back(to_view(p.xyz));
      scene.sparse_colors.push_back(p.color);
    }
    std::map<std::string, const ImageStats*> by_name;
    for (const ImageStats& s : stats) by_name[s.name] = &s;
    scene.camera_error_label =
        aligned ? "rotation error against the ground truth [deg]" : "mean reprojection error [px]";
    for (const auto& [id, im] : view.est.Images()) {
      if (!im.registered) continue;
      View3dScene::Frustum f;
      f.name = im.name;
      const Rigid3d world_from_cam = im.cam_from_world.Inverse();
      f.world_from_cam = Rigid3d(gt_from_est.rotation * world_from_cam.rotation,
                                 to_view(world_from_cam.translation));
      const Camera& camera = view.est.GetCamera(im.camera_id);
      const Eigen::Vector2d lo = camera.CamFromImg(Eigen::Vector2d(0, 0));
      const Eigen::Vector2d hi = camera.CamFromImg(Eigen::Vector2d(camera.width, camera.height));
      f.half_tangents = 0.5 * (hi - lo).cwiseAbs();
      const auto s = by_name.find(im.name);
      if (s != by_name.end()) {
        f.error = aligned ? s->second->rotation_error_deg : s->second->reprojection_error_px;
      }
      scene.cameras.push_back(f);
    }
  }
  if (!fused_ply.empty() && fs::exists(fused_ply)) {
    const PlyData fused = ReadPly(fused_ply);
    for (const Eigen::Vector3f& v : fused.vertices)
      scene.fused_points.push_back(to_view(v.cast<double>()));
    scene.fused_colors = fused.colors;
  }
  if (!hull_ply.empty() && fs::exists(hull_ply)) {
    scene.hull = ReadPly(hull_ply);
    for (Eigen::Vector3f& v : scene.hull.vertices) v = to_view(v.cast<double>()).cast<float>();
  }
  return scene;
}

const std::string& ThreeJsSource() {
  static const std::string source = [] {
    const char* env = std::getenv("MVR_THREEJS_DIR");
    const fs::path dir = env && *env ? fs::path(env) : fs::path(MVR_THREEJS_DIR);
    const fs::path three = dir / "three.min.js";
    const fs::path orbit = dir / "examples/js/controls/OrbitControls.js";
    if (!fs::exists(three) || !fs::exists(orbit)) return std::string();
    try {
      std::string s = ReadFileToString(three.string()) + "\n;\n" + ReadFileToString(orbit.string());
      // Inlined in a <script> element: "</script" inside would end it early.
      if (s.find("</script") != std::string::npos) return std::string();
      return s;
    } catch (const std::exception&) {
      return std::string();
    }
  }();
  return source;
}

std::string View3dSection(const View3dScene& scene, const View3dLimits& limits) {
  const std::vector<size_t> sparse_keep =
      EvenSample(scene.sparse_points.size(), limits.max_sparse_points);
  const std::vector<size_t> fused_keep =
      EvenSample(scene.fused_points.size(), limits.max_fused_points);
  if (sparse_keep.empty() && fused_keep.empty() && scene.cameras.empty() &&
      scene.hull.faces.empty()) {
    return "";
  }
  std::string s = "<h2>3-D view</h2>\n";
  const std::string& three = ThreeJsSource();
  if (three.empty()) {
    return s +
           "<div id=\"mvr-view3d\" data-state=\"unavailable\"><p class=\"mvr-note\">The "
           "interactive 3-D view needs three.js from Debian's libjs-three (looked for in " +
           HtmlEscape(std::getenv("MVR_THREEJS_DIR") ? std::getenv("MVR_THREEJS_DIR")
                                                     : MVR_THREEJS_DIR) +
           "), which is not installed; the pictures below show the model.</p></div>\n";
  }
  // The frame of the view: centred on the bulk of the model, sized by its 90th-percentile
  // distance (a few far points must not shrink the model to a dot). The sparse points and the
  // cameras set it; the denser outputs only when there is no sparse model.
  std::vector<Eigen::Vector3d> bulk;
  for (size_t i : sparse_keep) bulk.push_back(scene.sparse_points[i]);
  for (const auto& f : scene.cameras) bulk.push_back(f.world_from_cam.translation);
  if (bulk.empty()) {
    for (size_t i : fused_keep) bulk.push_back(scene.fused_points[i]);
    for (const Eigen::Vector3f& v : scene.hull.vertices) bulk.push_back(v.cast<double>());
  }
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    std::vector<double> c;
    for (const Eigen::Vector3d& p : bulk) c.push_back(p[k]);
    center[k] = Percentile(c, 0.5);
  }
  std::vector<double> dist;
  for (const Eigen::Vector3d& p : bulk) dist.push_back((p - center).norm());
  const double radius = std::max(Percentile(dist, 0.9), 1e-6);
  // Up: the mean of the cameras' -y axes (images are mostly taken upright); +z without cameras.
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const auto& f : scene.cameras) up += f.world_from_cam.rotation * -Eigen::Vector3d::UnitY();
  up = up.norm() > 1e-9 ? up.normalized() : Eigen::Vector3d::UnitZ();
  // The eye: behind the first camera, raised, so that the view starts like a photograph of it.
  Eigen::Vector3d side =
      scene.cameras.empty() ? Eigen::Vector3d(up.unitOrthogonal())
                            : Eigen::Vector3d(scene.cameras[0].world_from_cam.translation - center);
  side -= side.dot(up) * up;
  side = side.norm() > 1e-9 ? side.normalized() : Eigen::Vector3d(up.unitOrthogonal());
  // Far enough that every camera is in front of the eye, so that none hides the model.
  double far = 2.2 * radius;
  for (const auto& f : scene.cameras) {
    far = std::max(far, 1.5 * (f.world_from_cam.translation - center).norm());
  }
  const Eigen::Vector3d eye = far * side + 0.5 * far * up;

  nlohmann::json d;
  d["radius"] = radius;
  d["up"] = {up.x(), up.y(), up.z()};
  d["eye"] = {eye.x(), eye.y(), eye.z()};
  if (!sparse_keep.empty()) {
    d["sparse"] = {{"n", sparse_keep.size()},
                   {"pos", Base64Of(Relative(scene.sparse_points, sparse_keep, center))},
                   {"rgb", Base64Of(Rgb(scene.sparse_colors, sparse_keep))}};
  }
  if (!fused_keep.empty()) {
    d["fused"] = {{"n", fused_keep.size()},
                  {"pos", Base64Of(Relative(scene.fused_points, fused_keep, center))},
                  {"rgb", Base64Of(Rgb(scene.fused_colors, fused_keep))}};
  }
  if (!scene.hull.faces.empty()) {
    const PlyData hull = DecimateMesh(scene.hull, limits.max_hull_triangles);
    std::vector<Eigen::Vector3d> vertices;
    for (const Eigen::Vector3f& v : hull.vertices) vertices.push_back(v.cast<double>());
    const std::vector<size_t> all = EvenSample(vertices.size(), vertices.size());
    std::vector<uint32_t> index;
    for (const Eigen::Vector3i& f : hull.faces) {
      for (int k = 0; k < 3; ++k) index.push_back(static_cast<uint32_t>(f[k]));
    }
    d["hull"] = {{"triangles", hull.faces.size()},
                 {"pos", Base64Of(Relative(vertices, all, center))},
                 {"rgb", Base64Of(Rgb(hull.colors, all))},
                 {"idx", Base64Of(index)}};
  }
  double max_error = 0;
  for (const auto& f : scene.cameras) max_error = std::max(max_error, f.error.value_or(0.0));
  if (!scene.cameras.empty()) {
    // Each frustum as 8 segments: apex to the 4 image corners, and the image rectangle.
    const double depth = 0.08 * radius;
    std::vector<float> pos;
    std::vector<uint8_t> rgb;
    for (const auto& f : scene.cameras) {
      const Eigen::Vector3d apex = f.world_from_cam.translation - center;
      const double tx = f.half_tangents.x(), ty = f.half_tangents.y();
      Eigen::Vector3d corner[4];
      const double signs[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      for (int k = 0; k < 4; ++k) {
        corner[k] = apex + f.world_from_cam.rotation *
                               (depth * Eigen::Vector3d(signs[k][0] * tx, signs[k][1] * ty, 1));
      }
      const auto segment = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        for (const Eigen::Vector3d* p : {&a, &b}) {
          for (int k = 0; k < 3; ++k) pos.push_back(static_cast<float>((*p)[k]));
        }
      };
      for (int k = 0; k < 4; ++k) {
        segment(apex, corner[k]);
        segment(corner[k], corner[(k + 1) % 4]);
      }
      const Color c =
          f.error ? ErrorColor(max_error > 0 ? *f.error / max_error : 0) : Color(150, 150, 150);
      for (int k = 0; k < 16; ++k) rgb.insert(rgb.end(), {c[0], c[1], c[2]});
    }
    d["cameras"] = {{"n", scene.cameras.size()}, {"pos", Base64Of(pos)}, {"rgb", Base64Of(rgb)}};
  }
  std::string data = d.dump();
  // The data sits in a <script> element: "</" would end it, and JSON allows "<\/" instead.
  for (size_t at = data.find("</"); at != std::string::npos; at = data.find("</", at + 3)) {
    data.insert(at + 1, "\\");
  }
  s += "<div id=\"mvr-view3d\">\n<p>";
  s += fmt::format(
      "{} of {} sparse points, {} of {} fused points, {} cameras{}. Drag to rotate, scroll to "
      "zoom, right-drag to pan. ",
      ReadableNumber(sparse_keep.size(), 0), ReadableNumber(scene.sparse_points.size(), 0),
      ReadableNumber(fused_keep.size(), 0), ReadableNumber(scene.fused_points.size(), 0),
      scene.cameras.size(),
      scene.hull.faces.empty()
          ? ""
          : fmt::format(", the hull ({} triangles)", ReadableNumber(scene.hull.faces.size(), 0)));
  if (!scene.cameras.empty()) {
    s += fmt::format("Cameras are coloured by their {}: green 0 to red {:.3g}.",
                     HtmlEscape(scene.camera_error_label), max_error);
  }
  s += "</p>\n<p>";
  for (const char* layer : {"sparse", "fused", "hull", "cameras"}) {
    s += fmt::format("<label><input type=\"checkbox\" data-layer=\"{0}\" checked> {0}</label> ",
                     layer);
  }
  s += "</p>\n<div id=\"mvr-view3d-canvas\"></div>\n</div>\n";
  s += "<script type=\"application/json\" id=\"mvr-view3d-data\">" + data + "</script>\n";
  s += "<script>\n" + three + "\n</script>\n<script>" + kViewScript + "</script>\n";
  return s;
}

std::string ImageTable(const std::vector<ImageStats>& stats) {
  if (stats.empty()) return "";
  const auto opt = [](const std::optional<double>& v, double scale, int decimals) {
    return v ? ReadableNumber(*v * scale, decimals) : std::string("&ndash;");
  };
  std::string s =
      "<h2>Images</h2>\n<table class=\"mvr-images\"><tr><th>image</th><th>registered</th>"
      "<th>keypoints</th><th>observations</th><th>reprojection error [px]</th><th>rotation error "
      "[deg]</th><th>centre error [% of extent]</th></tr>\n";
  for (const ImageStats& im : stats) {
    s += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
        HtmlEscape(im.name), im.registered ? "yes" : "<b>no</b>", ReadableNumber(im.keypoints, 0),
        ReadableNumber(im.observations, 0), opt(im.reprojection_error_px, 1, 3),
        opt(im.rotation_error_deg, 1, 4), opt(im.center_error_rel, 100, 4));
  }
  return s + "</table>\n";
}

std::string ModelHistograms(const SparseModelView& view) {
  if (!view.has_model || view.est.NumPoints3D() == 0) return "";
  const Reconstruction& est = view.est;
  std::vector<double> errors;
  std::map<size_t, size_t> track_lengths;
  for (const auto& [id, p] : est.Points3D()) {
    ++track_lengths[p.track.size()];
    for (const TrackElement& t : p.track) {
      const Image& im = est.GetImage(t.image_id);
      if (!im.registered || t.point2D_idx >= im.points2D.size()) continue;
      const Eigen::Vector3d in_cam = im.cam_from_world * p.xyz;
      if (in_cam.z() <= 0) continue;
      errors.push_back(
          (est.GetCamera(im.camera_id).ImgFromCam(in_cam) - im.points2D[t.point2D_idx].xy).norm());
    }
  }
  std::string s = "<h2>Model statistics</h2>\n";
  if (!errors.empty()) {
    // Ten bins up to the 99th percentile, the rest in the last one: one far outlier must not
    // squeeze the others into a single bar.
    const double top = std::max(Percentile(errors, 0.99), 1e-6);
    const int kBins = 10;
    std::vector<double> counts(kBins + 1, 0);
    for (double e : errors) ++counts[std::min(kBins, static_cast<int>(e / top * kBins))];
    std::vector<std::string> labels;
    for (int b = 0; b < kBins; ++b) {
      labels.push_back(fmt::format("{:.2f}-{:.2f} px", top * b / kBins, top * (b + 1) / kBins));
    }
    labels.push_back(fmt::format("> {:.2f} px", top));
    s += SvgBarChart(
        labels, counts,
        fmt::format("Reprojection error of the {} observations", ReadableNumber(errors.size(), 0)),
        "", "#2ca02c");
  }
  std::vector<std::string> labels;
  std::vector<double> counts;
  for (const auto& [length, n] : track_lengths) {
    if (length >= 15) {
      if (labels.empty() || labels.back() != ">= 15 images") {
        labels.push_back(">= 15 images");
        counts.push_back(0);
      }
      counts.back() += n;
      continue;
    }
    labels.push_back(fmt::format("{} images", length));
    counts.push_back(n);
  }
  s += SvgBarChart(
      labels, counts,
      fmt::format("Track length of the {} points", ReadableNumber(est.NumPoints3D(), 0)), "",
      "#9467bd");
  return s;
}

// Keeps the error collector's text in this file with the view it guards.
std::string ErrorCollectorScript() {
  return std::string("<script>") + kErrorCollector + "</script>\n";
}

}  // namespace mvr::internal
