#include "sfm_test_scenes.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <unordered_map>

#include "mvr/core/random.h"
#include "mvr/estimators/essential_matrix.h"
#include "mvr/estimators/triangulation.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/feature_file.h"
#include "mvr/sfm/bundle_adjustment.h"

namespace fs = std::filesystem;

namespace mvr::test {
namespace {

// cam_from_world looking along `forward` with the image's y axis pointing along -up.
Rigid3d LookAlong(const Eigen::Vector3d& center, const Eigen::Vector3d& forward,
                  const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(up).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  const Eigen::Quaterniond q = Eigen::Quaterniond(R).normalized();
  return Rigid3d(q, -(q * center));
}

Reconstruction MakeCamerasAndImages(const std::vector<Rigid3d>& poses, double focal, int width,
                                    int height) {
  Reconstruction rec;
  Camera camera = Camera::Create(1, CameraModelId::kSimpleRadial, focal, width, height);
  camera.has_prior_focal_length = true;
  rec.AddCamera(camera);
  for (size_t i = 0; i < poses.size(); ++i) {
    Image image;
    image.image_id = static_cast<image_t>(i + 1);
    image.camera_id = 1;
    char name[32];
    std::snprintf(name, sizeof(name), "%04zu.png", i);
    image.name = name;
    image.cam_from_world = poses[i];
    image.registered = true;
    rec.AddImage(image);
  }
  return rec;
}

// Adds the point with every observation that passes `visible` (exact projections).
template <typename Visible>
void AddPointIfSeen(const Eigen::Vector3d& X, Visible visible, Reconstruction* rec) {
  const Camera& camera = rec->GetCamera(1);
  Track track;
  std::vector<Eigen::Vector2d> obs;
  for (const auto& [id, image] : rec->Images()) {
    const Eigen::Vector3d pc = image.cam_from_world * X;
    if (pc.z() < 0.2 || !visible(image)) continue;
    const Eigen::Vector2d xy = camera.ImgFromCam(pc);
    if (xy.x() < 1 || xy.y() < 1 || xy.x() >= camera.width - 1 || xy.y() >= camera.height - 1) {
      continue;
    }
    track.push_back({id, kInvalidPoint2DIdx});
    obs.push_back(xy);
  }
  if (track.size() < 2) return;
  for (size_t k = 0; k < track.size(); ++k) {
    Image& image = rec->GetImage(track[k].image_id);
    track[k].point2D_idx = static_cast<point2D_t>(image.points2D.size());
    Point2D p;
    p.xy = obs[k];
    image.points2D.push_back(p);
  }
  rec->AddPoint3D(X, std::move(track));
}

}  // namespace

MappingOptions KnownIntrinsics(const Reconstruction& gt, MapperType type) {
  MappingOptions o;
  const Camera& c = gt.Cameras().begin()->second;
  o.camera.model = c.ModelName();
  o.camera.params = c.params;
  o.num_threads = 2;
  o.mapper_type = type;
  return o;
}

Reconstruction MakeOrbitGroundTruth(int num_images, int num_points, double focal, int width,
                                    int height, uint64_t seed) {
  Rng rng(seed);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < num_images; ++i) {
    const double phi = 2.0 * M_PI * i / num_images;
    const Eigen::Vector3d c(5.0 * std::cos(phi), 5.0 * std::sin(phi), rng.Uniform(-0.5, 0.5));
    const Eigen::Vector3d target(rng.Uniform(-0.1, 0.1), rng.Uniform(-0.1, 0.1),
                                 rng.Uniform(-0.1, 0.1));
    poses.push_back(LookAlong(c, target - c, Eigen::Vector3d::UnitZ()));
  }
  Reconstruction rec = MakeCamerasAndImages(poses, focal, width, height);
  const double cos_max = std::cos(75.0 * M_PI / 180.0);
  for (int p = 0; p < num_points; ++p) {
    Eigen::Vector3d d(rng.Normal(), rng.Normal(), rng.Normal());
    d.normalize();
    const double theta = std::acos(d.z()), phi = std::atan2(d.y(), d.x());
    const double r = 1.5 * (1.0 + 0.08 * std::sin(3 * theta) * std::sin(2 * phi));
    const Eigen::Vector3d X = r * d;
    AddPointIfSeen(
        X,
        [&](const Image& image) {
          const Eigen::Vector3d v = (image.ProjectionCenter() - X).normalized();
          return v.dot(d) > cos_max;
        },
        &rec);
  }
  return rec;
}

Reconstruction MakeWalkGroundTruth(int num_images, int num_points, double focal, int width,
                                   int height, uint64_t seed) {
  Rng rng(seed);
  const double radius = 10.0, eye = 1.6;
  std::vector<Rigid3d> poses;
  for (int i = 0; i < num_images; ++i) {
    const double phi = 2.0 * M_PI * i / num_images;
    const Eigen::Vector3d c(radius * std::cos(phi), radius * std::sin(phi),
                            eye + rng.Uniform(-0.05, 0.05));
    const Eigen::Vector3d tangent(-std::sin(phi), std::cos(phi), 0.0);
    // Looking ahead, a little down, with a small random wobble.
    const Eigen::Vector3d forward =
        tangent + Eigen::Vector3d(rng.Uniform(-0.03, 0.03), rng.Uniform(-0.03, 0.03), -0.1);
    poses.push_back(LookAlong(c, forward, Eigen::Vector3d::UnitZ()));
  }
  Reconstruction rec = MakeCamerasAndImages(poses, focal, width, height);
  const double inner = 7.0, outer = 13.0, wall_height = 4.0;
  const double a_inner = 2 * M_PI * inner * wall_height, a_outer = 2 * M_PI * outer * wall_height;
  const double a_floor = M_PI * (outer * outer - inner * inner);
  const double total = a_inner + a_outer + a_floor;
  for (int p = 0; p < num_points; ++p) {
    const double u = rng.Uniform(0, total);
    const double phi = rng.Uniform(0, 2 * M_PI);
    Eigen::Vector3d X, n;
    if (u < a_inner) {
      X = Eigen::Vector3d(inner * std::cos(phi), inner * std::sin(phi),
                          rng.Uniform(0, wall_height));
      n = Eigen::Vector3d(std::cos(phi), std::sin(phi), 0);
    } else if (u < a_inner + a_outer) {
      X = Eigen::Vector3d(outer * std::cos(phi), outer * std::sin(phi),
                          rng.Uniform(0, wall_height));
      n = -Eigen::Vector3d(std::cos(phi), std::sin(phi), 0);
    } else {
      const double r = std::sqrt(rng.Uniform(inner * inner, outer * outer));
      X = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), 0.0);
      n = Eigen::Vector3d::UnitZ();
    }
    AddPointIfSeen(
        X,
        [&](const Image& image) {
          const Eigen::Vector3d v = image.ProjectionCenter() - X;
          const double dist = v.norm();
          return dist < 12.0 && v.dot(n) > 0.25 * dist;
        },
        &rec);
  }
  return rec;
}

SyntheticSfmInput MakeSfmInput(const Reconstruction& gt, const SceneNoiseOptions& o) {
  Rng rng(o.random_seed);
  SyntheticSfmInput input;
  input.gt = gt;
  const double sigma = o.pixel_noise / std::sqrt(2.0);
  std::unordered_map<point3D_t, char> kept;
  if (o.point_keep_ratio < 1.0) {
    for (const auto& [pid, p] : gt.Points3D()) kept[pid] = rng.Uniform() < o.point_keep_ratio;
  }
  // Feature lifetime: per point, the observations (image ids) allowed by max_track_run.
  std::unordered_map<point3D_t, std::vector<image_t>> allowed;
  if (o.max_track_run > 0) {
    for (const auto& [pid, p] : gt.Points3D()) {
      std::vector<image_t> ids;
      for (const TrackElement& el : p.track) ids.push_back(el.image_id);
      std::sort(ids.begin(), ids.end());
      std::vector<image_t>& keep = allowed[pid];
      for (size_t a = 0; a < ids.size();) {
        size_t b = a + 1;
        while (b < ids.size() && ids[b] == ids[b - 1] + 1) ++b;  // [a, b): consecutive images
        const size_t run = b - a;
        const size_t len = std::min<size_t>(run, o.max_track_run);
        const size_t start = a + static_cast<size_t>(rng.UniformInt(0, run - len));
        keep.insert(keep.end(), ids.begin() + start, ids.begin() + start + len);
        a = b;
      }
    }
  }
  auto observation_allowed = [&](point3D_t pid, image_t id) {
    if (o.max_track_run <= 0) return true;
    const std::vector<image_t>& keep = allowed.at(pid);
    return std::binary_search(keep.begin(), keep.end(), id);
  };
  // Per image: the keypoint index of each detected point.
  std::vector<std::unordered_map<point3D_t, point2D_t>> keypoint_of(gt.NumImages() + 1);
  for (const auto& [id, image] : gt.Images()) {
    const Camera& camera = gt.GetCamera(image.camera_id);
    std::vector<Keypoint> kps;
    std::vector<point3D_t> owner;
    for (const Point2D& p : image.points2D) {
      if (!p.HasPoint3D() || rng.Uniform() >= o.detection_rate) continue;
      if (!kept.empty() && !kept.at(p.point3D_id)) continue;
      if (!observation_allowed(p.point3D_id, id)) continue;
      Keypoint kp;
      kp.x = static_cast<float>(p.xy.x() + rng.Normal(0, sigma));
      kp.y = static_cast<float>(p.xy.y() + rng.Normal(0, sigma));
      if (kp.x < 0 || kp.y < 0 || kp.x >= camera.width || kp.y >= camera.height) continue;
      kp.scale = static_cast<float>(rng.Uniform(1.5, 6));
      kp.orientation = static_cast<float>(rng.Uniform(-M_PI, M_PI));
      kp.response = static_cast<float>(rng.Uniform(0, 1));
      kps.push_back(kp);
      owner.push_back(p.point3D_id);
    }
    for (int c = 0; c < o.num_clutter_keypoints; ++c) {
      Keypoint kp;
      kp.x = static_cast<float>(rng.Uniform(0, camera.width));
      kp.y = static_cast<float>(rng.Uniform(0, camera.height));
      kp.scale = 2.f;
      kps.push_back(kp);
      owner.push_back(kInvalidPoint3DId);
    }
    // Shuffle so that keypoint order says nothing.
    std::vector<size_t> perm(kps.size());
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng.engine());
    std::vector<point3D_t> owners(perm.size());
    for (size_t k = 0; k < perm.size(); ++k) owners[k] = owner[perm[k]];
    input.keypoint_points.push_back(std::move(owners));
    FeatureSet f;
    f.detector = "synthetic";
    f.image_width = camera.width;
    f.image_height = camera.height;
    f.keypoints.resize(kps.size());
    for (size_t k = 0; k < perm.size(); ++k) {
      f.keypoints[k] = kps[perm[k]];
      if (owner[perm[k]] != kInvalidPoint3DId) {
        keypoint_of[id][owner[perm[k]]] = static_cast<point2D_t>(k);
      }
    }
    input.features.push_back(std::move(f));
    input.matches.image_names.push_back(image.name);
  }

  const std::vector<image_t> ids = gt.RegImageIds();
  for (size_t a = 0; a < ids.size(); ++a) {
    for (size_t b = a + 1; b < ids.size(); ++b) {
      const image_t i = ids[a], j = ids[b];
      FeatureMatches inliers;
      for (const auto& [pid, k1] : keypoint_of[i]) {
        const auto it = keypoint_of[j].find(pid);
        if (it != keypoint_of[j].end()) inliers.push_back({k1, it->second});
      }
      if (static_cast<int>(inliers.size()) < o.min_pair_matches) continue;
      std::sort(inliers.begin(), inliers.end(),
                [](const FeatureMatch& x, const FeatureMatch& y) { return x.idx1 < y.idx1; });
      FeatureMatches raw = inliers;
      const int n1 = static_cast<int>(input.features[i - 1].keypoints.size());
      const int n2 = static_cast<int>(input.features[j - 1].keypoints.size());
      const int num_outliers = static_cast<int>(std::round(o.outlier_ratio * inliers.size()));
      for (int k = 0; k < num_outliers; ++k) {
        raw.push_back({static_cast<point2D_t>(rng.UniformInt(0, n1 - 1)),
                       static_cast<point2D_t>(rng.UniformInt(0, n2 - 1))});
      }
      std::shuffle(raw.begin(), raw.end(), rng.engine());
      // Verification as the matching stage does it: five-point RANSAC with known intrinsics.
      const Camera& c1 = gt.GetCamera(gt.GetImage(i).camera_id);
      const Camera& c2 = gt.GetCamera(gt.GetImage(j).camera_id);
      std::vector<Eigen::Vector2d> x1, x2;
      for (const FeatureMatch& m : raw) {
        const Keypoint& k1 = input.features[i - 1].keypoints[m.idx1];
        const Keypoint& k2 = input.features[j - 1].keypoints[m.idx2];
        x1.push_back(c1.CamFromImg(Eigen::Vector2d(k1.x, k1.y)));
        x2.push_back(c2.CamFromImg(Eigen::Vector2d(k2.x, k2.y)));
      }
      RansacOptions ro;
      ro.max_error = o.verify_max_error / c1.MeanFocalLength();
      ro.random_seed = o.random_seed + 31 * i + j;
      const RansacReport<Eigen::Matrix3d> r = EstimateEssentialMatrix(x1, x2, ro);
      if (!r.success || r.num_inliers < 15) continue;
      ImagePairMatches pm;
      pm.image_id1 = i;
      pm.image_id2 = j;
      pm.raw_matches = raw;
      TwoViewGeometry& g = pm.geometry;
      g.config = TwoViewConfig::kCalibrated;
      g.E = r.model;
      g.num_raw_matches = static_cast<int>(raw.size());
      std::vector<Eigen::Vector2d> in1, in2;
      for (size_t k = 0; k < raw.size(); ++k) {
        if (!r.inlier_mask[k]) continue;
        g.inlier_matches.push_back(raw[k]);
        in1.push_back(x1[k]);
        in2.push_back(x2[k]);
      }
      PoseFromEssentialMatrix(r.model, in1, in2, &g.cam2_from_cam1);
      std::vector<double> angles;
      const Matrix3x4d P1 = Rigid3d().ToMatrix(), P2 = g.cam2_from_cam1.ToMatrix();
      const size_t stride = std::max<size_t>(1, in1.size() / 200);  // a sample is enough
      for (size_t k = 0; k < in1.size(); k += stride) {
        Eigen::Vector3d X;
        if (TriangulatePointDLT({P1, P2}, {in1[k], in2[k]}, &X)) {
          angles.push_back(
              TriangulationAngle(Eigen::Vector3d::Zero(), g.cam2_from_cam1.Center(), X) * 180.0 /
              M_PI);
        }
      }
      if (!angles.empty()) {
        std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
        g.tri_angle_deg = angles[angles.size() / 2];
      }
      input.matches.pairs.push_back(std::move(pm));
    }
  }
  return input;
}

Reconstruction OracleAdjustment(const SyntheticSfmInput& input) {
  Reconstruction rec;
  for (const auto& [id, camera] : input.gt.Cameras()) rec.AddCamera(camera);
  for (const auto& [id, g] : input.gt.Images()) {
    Image image;
    image.image_id = id;
    image.camera_id = g.camera_id;
    image.name = g.name;
    image.registered = true;
    image.cam_from_world = g.cam_from_world;
    const FeatureSet& f = input.features[id - 1];
    image.points2D.resize(f.keypoints.size());
    for (size_t k = 0; k < f.keypoints.size(); ++k) {
      image.points2D[k].xy = Eigen::Vector2d(f.keypoints[k].x, f.keypoints[k].y);
    }
    rec.AddImage(image);
  }
  std::unordered_map<point3D_t, Track> tracks;
  for (size_t i = 0; i < input.keypoint_points.size(); ++i) {
    for (size_t k = 0; k < input.keypoint_points[i].size(); ++k) {
      const point3D_t pid = input.keypoint_points[i][k];
      if (pid != kInvalidPoint3DId) {
        tracks[pid].push_back({static_cast<image_t>(i + 1), static_cast<point2D_t>(k)});
      }
    }
  }
  for (auto& [pid, track] : tracks) {
    if (track.size() >= 2) rec.AddPoint3D(input.gt.GetPoint3D(pid).xyz, std::move(track));
  }
  BundleAdjustmentOptions o;
  o.max_num_iterations = 100;
  o.function_tolerance = 1e-10;
  BundleAdjustmentConfig c;
  for (image_t id : rec.RegImageIds()) c.images.insert(id);
  c.constant_poses.insert(1);
  c.scale_fixed_image = 2;
  c.scale_reference_image = 1;
  RunBundleAdjustment(o, c, &rec);
  return rec;
}

SyntheticSfmInput ConcatenateInputs(const SyntheticSfmInput& a, const SyntheticSfmInput& b) {
  SyntheticSfmInput out = a;
  const image_t offset = static_cast<image_t>(a.matches.image_names.size());
  camera_t camera_offset = 0;
  for (const auto& [id, c] : out.gt.Cameras()) camera_offset = std::max(camera_offset, id);
  for (const auto& [id, c] : b.gt.Cameras()) {
    Camera camera = c;
    camera.camera_id += camera_offset;
    out.gt.AddCamera(camera);
  }
  for (const auto& [id, g] : b.gt.Images()) {
    Image image;
    image.image_id = id + offset;
    image.camera_id = g.camera_id + camera_offset;
    image.name = "b_" + g.name;
    image.registered = g.registered;
    image.cam_from_world = g.cam_from_world;
    out.gt.AddImage(image);  // poses only: the two scenes have unrelated frames
  }
  for (const std::string& name : b.matches.image_names)
    out.matches.image_names.push_back("b_" + name);
  for (ImagePairMatches p : b.matches.pairs) {
    p.image_id1 += offset;
    p.image_id2 += offset;
    out.matches.pairs.push_back(std::move(p));
  }
  out.features.insert(out.features.end(), b.features.begin(), b.features.end());
  out.keypoint_points.clear();  // point ids would collide; not needed for two-scene tests
  return out;
}

void WriteSfmWorkspace(const SyntheticSfmInput& input, const std::string& workspace) {
  const fs::path ws(workspace);
  for (size_t i = 0; i < input.features.size(); ++i) {
    WriteFeatureFile((ws / "features" / (input.matches.image_names[i] + ".feat")).string(),
                     input.features[i]);
  }
  WriteMatchFile((ws / "matches" / "matches.bin").string(), input.matches);
  fs::create_directories(ws / "gt");
  WriteColmapText((ws / "gt").string(), input.gt);
}

}  // namespace mvr::test
