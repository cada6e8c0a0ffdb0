#include "mvr/pipeline/stress.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/core/random.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/matching/matching.h"
#include "mvr/matching/synthetic_features.h"
#include "mvr/matching/two_view_geometry.h"
#include "mvr/sfm/mapping.h"
#include "mvr/sfm/synthetic_view_graph.h"
#include "mvr/synth/random_model.h"

namespace mvr {
namespace {

enum class TwoViewCase { kGeneral, kPlanar, kRotation, kTinyBaseline };

const char* CaseName(TwoViewCase c) {
  switch (c) {
    case TwoViewCase::kGeneral:
      return "general";
    case TwoViewCase::kPlanar:
      return "planar";
    case TwoViewCase::kRotation:
      return "pure rotation";
    case TwoViewCase::kTinyBaseline:
      return "tiny baseline";
  }
  return "?";
}

struct TwoViewProblem {
  Camera camera;
  std::vector<Keypoint> k1, k2;
  FeatureMatches matches;
  Rigid3d cam2_from_cam1;
};

Eigen::Vector3d RandomUnit(Rng* rng) {
  Eigen::Vector3d v(rng->Normal(), rng->Normal(), rng->Normal());
  return v.normalized();
}

// Two 640x480 views (f = 500 px) of n points at depths 4-8, a share of the second view's
// keypoints replaced by random positions, Gaussian noise on both.
TwoViewProblem MakeTwoView(TwoViewCase c, double noise, double outliers, int n, Rng* rng) {
  TwoViewProblem p;
  p.camera.camera_id = 1;
  p.camera.model_id = CameraModelId::kPinhole;
  p.camera.width = 640;
  p.camera.height = 480;
  p.camera.params = {500, 500, 320, 240};
  const Eigen::Quaterniond R(Eigen::AngleAxisd(10.0 * M_PI / 180.0, RandomUnit(rng)));
  Eigen::Vector3d center2 = Eigen::Vector3d::Zero();
  if (c == TwoViewCase::kGeneral || c == TwoViewCase::kPlanar) center2 = 0.8 * RandomUnit(rng);
  if (c == TwoViewCase::kTinyBaseline) center2 = 0.018 * RandomUnit(rng);  // 0.3% of the depth
  p.cam2_from_cam1 = Rigid3d(R, -(R * center2));
  const Eigen::Vector3d plane_normal =
      (Eigen::Vector3d(0, 0, 1) + 0.3 * RandomUnit(rng)).normalized();
  int guard = 0;
  while (static_cast<int>(p.k1.size()) < n && ++guard < 100 * n) {
    const Eigen::Vector2d px(rng->Uniform(0, 640), rng->Uniform(0, 480));
    const Eigen::Vector3d ray = p.camera.CamFromImg(px).homogeneous().normalized();
    double depth = rng->Uniform(4, 8);
    if (c == TwoViewCase::kPlanar) {
      // The plane n . X = 6 (distance 6 from the first camera).
      const double d = plane_normal.dot(ray);
      if (d < 0.2) continue;
      depth = 6.0 / d;
    }
    const Eigen::Vector3d X = depth * ray;
    const Eigen::Vector3d X2 = p.cam2_from_cam1 * X;
    if (X2.z() <= 0.1) continue;
    const Eigen::Vector2d px2 = p.camera.ImgFromCam(X2);
    if (px2.x() < 0 || px2.y() < 0 || px2.x() >= 640 || px2.y() >= 480) continue;
    Keypoint a, b;
    a.x = static_cast<float>(px.x() + rng->Normal(0, noise));
    a.y = static_cast<float>(px.y() + rng->Normal(0, noise));
    const bool outlier = rng->Uniform() < outliers;
    b.x = static_cast<float>(outlier ? rng->Uniform(0, 640) : px2.x() + rng->Normal(0, noise));
    b.y = static_cast<float>(outlier ? rng->Uniform(0, 480) : px2.y() + rng->Normal(0, noise));
    const point2D_t i = static_cast<point2D_t>(p.k1.size());
    p.k1.push_back(a);
    p.k2.push_back(b);
    p.matches.push_back({i, i});
  }
  return p;
}

bool Finite(const Eigen::Matrix3d& M) {
  return M.allFinite();
}
bool Finite(const Rigid3d& T) {
  return T.rotation.coeffs().allFinite() && T.translation.allFinite();
}

void RunTwoViewCell(TwoViewCase c, double noise, double outliers, const StressOptions& o, Rng* rng,
                    StressCell* cell) {
  TwoViewGeometryOptions vo;
  for (int t = 0; t < cell->trials; ++t) {
    const TwoViewProblem p = MakeTwoView(c, noise, outliers, 400, rng);
    vo.random_seed = o.seed + static_cast<uint64_t>(t);
    const TwoViewGeometry g =
        EstimateTwoViewGeometry(p.camera, p.camera, true, p.k1, p.k2, p.matches, vo);
    const TwoViewConfig k = g.config;
    const bool degenerate = k == TwoViewConfig::kDegenerate;
    if (!degenerate && !(Finite(g.F) && Finite(g.E) && Finite(g.H) && Finite(g.cam2_from_cam1) &&
                         std::isfinite(g.tri_angle_deg))) {
      ++cell->non_finite;
      continue;
    }
    const double rot =
        degenerate ? 180.0
                   : RotationDistanceDeg(g.cam2_from_cam1.rotation, p.cam2_from_cam1.rotation);
    bool sensible = degenerate, success = false;
    switch (c) {
      case TwoViewCase::kGeneral:
        sensible |= k == TwoViewConfig::kCalibrated;
        success = k == TwoViewConfig::kCalibrated && rot < 2.0;
        break;
      case TwoViewCase::kPlanar:
        // A plane seen from two views has two valid poses (resolved only by a third view): a
        // planar reading counts as success whichever it reports; a calibrated one must be right.
        sensible |= k == TwoViewConfig::kPlanar || k == TwoViewConfig::kCalibrated;
        success = k == TwoViewConfig::kPlanar || (k == TwoViewConfig::kCalibrated && rot < 2.0);
        break;
      case TwoViewCase::kRotation:
        sensible |= k == TwoViewConfig::kPanoramic;
        success = k == TwoViewConfig::kPanoramic && rot < 2.0;
        break;
      case TwoViewCase::kTinyBaseline:
        sensible |= k == TwoViewConfig::kPanoramic ||
                    ((k == TwoViewConfig::kCalibrated || k == TwoViewConfig::kPlanar) &&
                     g.tri_angle_deg < 1.0);
        success = sensible && !degenerate && rot < 2.0;
        break;
    }
    cell->sensible += sensible;
    cell->successes += success;
    if (success) cell->worst_rotation_error_deg = std::max(cell->worst_rotation_error_deg, rot);
  }
}

// The sparse chain on a random model: synthetic features, matching and verification with the
// true intrinsics, mapping; success = every image registered in one model, median rotation error
// below 0.5 deg and median centre error below 1% of the extent.
void RunChainCell(const RandomModelOptions& model_options, const StressOptions& o,
                  StressCell* cell) {
  for (int t = 0; t < cell->trials; ++t) {
    RandomModelOptions mo = model_options;
    mo.random_seed = o.seed * 1000 + static_cast<uint64_t>(t);
    const Reconstruction gt = SynthesizeRandomModel(mo);
    SyntheticFeatureOptions fo;
    fo.random_seed = mo.random_seed;
    fo.keypoint_noise_px = 0.5;
    const SyntheticFeatures f = SynthesizeFeatures(gt, fo);
    MatchingOptions m;
    const Camera& camera = gt.Cameras().begin()->second;
    m.cameras = {camera};
    m.num_threads = o.num_threads;
    m.show_progress = false;
    m.keep_raw_matches = false;
    m.verification.random_seed = mo.random_seed;
    const MatchSet matches = MatchFeatureSets(f.names, f.features, m);
    MappingOptions map;
    map.camera.model = camera.ModelName();
    map.camera.params = camera.params;
    map.num_threads = o.num_threads;
    map.mapper.random_seed = mo.random_seed;
    MappingResult r;
    try {
      r = RunMapping(matches, f.features, map);
    } catch (const Error& e) {
      LogDebug("stress {}: {}", cell->name, e.what());
      continue;
    }
    if (r.models.empty()) continue;
    bool finite = true;
    for (const Reconstruction& model : r.models) {
      for (const auto& [id, im] : model.Images()) {
        if (im.registered && !Finite(im.cam_from_world)) finite = false;
      }
      for (const auto& [id, pt] : model.Points3D()) {
        if (!pt.xyz.allFinite()) finite = false;
      }
    }
    if (!finite) {
      ++cell->non_finite;
      continue;
    }
    // The synthetic feature names are the model's image names.
    const ModelComparison c = CompareModels(gt, r.models[0]);
    const bool ok = c.aligned && c.num_registered == gt.NumRegImages() &&
                    c.rotation_error_deg.median < 0.5 && c.center_error_rel.median < 0.01;
    cell->successes += ok;
    cell->sensible += ok;
    if (ok) {
      cell->worst_rotation_error_deg =
          std::max(cell->worst_rotation_error_deg, c.rotation_error_deg.max);
    }
  }
}

double MedianOf(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Rotation averaging on a random 30-view graph: success when every image keeps a rotation and
// the median error stays below the pair noise (averaging must help) or 0.1 deg.
void RunRotationCell(double noise_deg, double outliers, Rng* rng, StressCell* cell) {
  for (int t = 0; t < cell->trials; ++t) {
    SyntheticViewGraphOptions go;
    go.num_images = 30;
    go.ring_degree = 4;
    go.rotation_noise_deg = noise_deg;
    go.outlier_ratio = outliers;
    go.seed = rng->engine()();
    const SyntheticViewGraph g = MakeSyntheticViewGraph(go);
    const RotationAveragingResult r = AverageRotations(g.pairs, {}, 1);
    bool finite = true;
    for (const auto& [id, q] : r.cam_from_world) finite = finite && q.coeffs().allFinite();
    if (!finite) {
      ++cell->non_finite;
      continue;
    }
    const std::vector<double> e = RotationErrorsDeg(g.cam_from_world, r.cam_from_world);
    const double median = MedianOf(e);
    if (r.cam_from_world.size() == g.cam_from_world.size() && median <= std::max(0.1, noise_deg)) {
      ++cell->successes;
      cell->worst_rotation_error_deg = std::max(cell->worst_rotation_error_deg, median);
    }
  }
}

// Global positioning from rays through rotations with noise and outlier rays: success when the
// median direction error between camera centres stays below 1 deg + the rotation noise.
void RunPositioningCell(double noise_deg, double outliers, Rng* rng, StressCell* cell) {
  for (int t = 0; t < cell->trials; ++t) {
    SyntheticViewGraphOptions go;
    go.num_images = 12;
    go.num_points = 300;
    go.ray_outlier_ratio = outliers;
    go.seed = rng->engine()();
    SyntheticViewGraph g = MakeSyntheticViewGraph(go);
    // Rotation noise enters as a rotation error of each camera's rays.
    std::map<image_t, Eigen::Quaterniond> error;
    for (const auto& [id, q] : g.cam_from_world) {
      const Eigen::Vector3d axis =
          Eigen::Vector3d(rng->Uniform(-1, 1), rng->Uniform(-1, 1), rng->Uniform(-1, 1))
              .normalized();
      error[id] = Eigen::Quaterniond(Eigen::AngleAxisd(noise_deg * M_PI / 180, axis));
    }
    for (PositioningRay& ray : g.rays) ray.direction = error[ray.image_id] * ray.direction;
    const PositioningResult r =
        PositionCamerasAndPoints(g.rays, g.points.size(), {}, rng->engine()(), 1);
    bool finite = r.success;
    for (const auto& [id, c] : r.centers) finite = finite && c.allFinite();
    if (!finite) {
      cell->non_finite += !r.success ? 0 : 1;
      continue;
    }
    const double median = MedianOf(CenterDirectionErrorsDeg(g.centers, r.centers));
    if (median <= 1.0 + noise_deg) {
      ++cell->successes;
      cell->worst_rotation_error_deg = std::max(cell->worst_rotation_error_deg, median);
    }
  }
}

// One cell per (noise, outlier share), noise major: named by name(noise, outliers), easy by
// easy(noise, outliers), run by run(noise, outliers, cell).
template <typename Name, typename Easy, typename Run>
void SweepNoiseAndOutliers(const char* sweep, int trials, const std::vector<double>& noises,
                           const std::vector<double>& outliers, Name name, Easy easy, Run run,
                           Progress* progress, std::vector<StressCell>* cells) {
  for (double noise : noises) {
    for (double out : outliers) {
      StressCell cell;
      cell.sweep = sweep;
      cell.name = name(noise, out);
      cell.trials = trials;
      cell.easy = easy(noise, out);
      run(noise, out, &cell);
      cells->push_back(cell);
      progress->Advance();
    }
  }
}

}  // namespace

void StressOptions::Check() const {
  MVR_CHECK_OPTION(trials >= 1, "trials", "must be >= 1");
}

StressReport RunStress(const StressOptions& o) {
  o.Check();
  StressReport report;
  const std::vector<double> noises =
      o.quick ? std::vector<double>{0.5, 2.0} : std::vector<double>{0.0, 0.5, 1.0, 2.0, 3.0};
  const std::vector<double> outliers =
      o.quick ? std::vector<double>{0.0, 0.5} : std::vector<double>{0.0, 0.3, 0.5, 0.7, 0.8};
  const std::vector<double> scales =
      o.quick ? std::vector<double>{1e-3, 1e6} : std::vector<double>{1e-3, 1e-1, 1, 1e3, 1e6};
  const std::vector<double> focals =
      o.quick ? std::vector<double>{60, 20000} : std::vector<double>{60, 200, 500, 2000, 20000};
  const std::vector<double> rotation_noises =
      o.quick ? std::vector<double>{1.0, 5.0} : std::vector<double>{0.0, 1.0, 2.0, 5.0};
  const std::vector<double> pair_outliers =
      o.quick ? std::vector<double>{0.0, 0.4} : std::vector<double>{0.0, 0.1, 0.2, 0.3, 0.4};
  const size_t total = 4 * noises.size() * outliers.size() + scales.size() + focals.size() +
                       2 * rotation_noises.size() * pair_outliers.size();
  Progress progress("stress", total);
  Rng rng(o.seed);
  for (TwoViewCase c : {TwoViewCase::kGeneral, TwoViewCase::kPlanar, TwoViewCase::kRotation,
                        TwoViewCase::kTinyBaseline}) {
    SweepNoiseAndOutliers(
        "two-view", o.trials, noises, outliers,
        [&](double noise, double out) {
          return fmt::format("{}, noise {:g} px, outliers {:.0f}%", CaseName(c), noise, 100 * out);
        },
        [](double noise, double out) { return noise <= 1.0 && out <= 0.5; },
        [&](double noise, double out, StressCell* cell) {
          RunTwoViewCell(c, noise, out, o, &rng, cell);
        },
        &progress, &report.cells);
  }
  RandomModelOptions base;
  base.num_images = 12;
  base.num_points3D = 1500;
  base.camera_model = CameraModelId::kPinhole;
  for (double s : scales) {
    StressCell cell;
    cell.sweep = "scale";
    cell.name = fmt::format("coordinates x {:g}", s);
    cell.trials = std::max(1, o.trials / 2);
    cell.easy = true;
    RandomModelOptions mo = base;
    mo.ring_radius *= s;
    mo.ring_height_jitter *= s;
    mo.points_half_extent *= s;
    RunChainCell(mo, o, &cell);
    report.cells.push_back(cell);
    progress.Advance();
  }
  for (double f : focals) {
    StressCell cell;
    cell.sweep = "focal";
    cell.name = fmt::format("focal {:g} px at 640x480", f);
    cell.trials = std::max(1, o.trials / 2);
    cell.easy = f >= 200 && f <= 2000;
    RandomModelOptions mo = base;
    mo.focal = f;
    // Points fill the narrow views too: the cube shrinks with the field of view.
    mo.points_half_extent = std::min(1.5, 1.2 * mo.ring_radius * 320.0 / f);
    RunChainCell(mo, o, &cell);
    report.cells.push_back(cell);
    progress.Advance();
  }
  // The global mapper's steps: rotation averaging over outlier pairs and rotation noise, and
  // positioning over outlier rays and the rotation noise that reaches it.
  auto global_easy = [](double noise, double out) { return noise <= 2.0 && out <= 0.3; };
  SweepNoiseAndOutliers(
      "rotation-averaging", o.trials, rotation_noises, pair_outliers,
      [](double noise, double out) {
        return fmt::format("noise {:g} deg, outlier pairs {:.0f}%", noise, 100 * out);
      },
      global_easy,
      [&](double noise, double out, StressCell* cell) { RunRotationCell(noise, out, &rng, cell); },
      &progress, &report.cells);
  SweepNoiseAndOutliers(
      "positioning", std::max(1, o.trials / 2), rotation_noises, pair_outliers,
      [](double noise, double out) {
        return fmt::format("rotation noise {:g} deg, outlier rays {:.0f}%", noise, 100 * out);
      },
      global_easy,
      [&](double noise, double out, StressCell* cell) {
        RunPositioningCell(noise, out, &rng, cell);
      },
      &progress, &report.cells);
  for (const StressCell& c : report.cells) report.total_non_finite += c.non_finite;
  return report;
}

std::string FormatStressReport(const StressReport& r) {
  std::string s = fmt::format("{:<10} {:<44} {:>8} {:>9} {:>9} {:>6} {:>10}\n", "sweep", "case",
                              "success", "sensible", "non-fin.", "easy", "worst rot");
  for (const StressCell& c : r.cells) {
    s += fmt::format("{:<10} {:<44} {:>4}/{:<3} {:>5}/{:<3} {:>9} {:>6} {:>10.3f}\n", c.sweep,
                     c.name, c.successes, c.trials, c.sensible, c.trials, c.non_finite,
                     c.easy ? "yes" : "", c.worst_rotation_error_deg);
  }
  s += fmt::format("non-finite outputs: {}\n", r.total_non_finite);
  return s;
}

std::string StressReportToJson(const StressReport& r) {
  nlohmann::json j;
  j["total_non_finite"] = r.total_non_finite;
  j["cells"] = nlohmann::json::array();
  for (const StressCell& c : r.cells) {
    j["cells"].push_back({{"sweep", c.sweep},
                          {"case", c.name},
                          {"trials", c.trials},
                          {"successes", c.successes},
                          {"sensible", c.sensible},
                          {"non_finite", c.non_finite},
                          {"easy", c.easy},
                          {"worst_rotation_error_deg", c.worst_rotation_error_deg}});
  }
  return j.dump(2) + "\n";
}

}  // namespace mvr
