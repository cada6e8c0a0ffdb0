// Numerical stability of geometric verification (label stress): outlier ratios 0 to 90%, pixel
// noise 0 to 3 px, general / planar / pure-rotation scenes, tiny baselines, fewer matches than a
// minimal sample. Every run must finish without NaN and with a sensible classification; the table
// of success rates is printed (and checked against lenient floors).
#include <gtest/gtest.h>

#include <map>

#include "../estimators/two_view_test_problem.h"
#include "mvr/core/timer.h"
#include "mvr/estimators/homography_matrix.h"
#include "mvr/matching/two_view_geometry.h"

namespace mvr {
namespace {

using test::MakePixelProblem;
using test::PixelTwoViewProblem;
using test::SceneKind;

enum class Scenario { kGeneralCalibrated, kGeneralUncalibrated, kPlanar, kRotation, kTinyBaseline };
const char* ScenarioName(Scenario s) {
  switch (s) {
    case Scenario::kGeneralCalibrated:
      return "general, known K";
    case Scenario::kGeneralUncalibrated:
      return "general, unknown K";
    case Scenario::kPlanar:
      return "planar, known K";
    case Scenario::kRotation:
      return "pure rotation";
    case Scenario::kTinyBaseline:
      return "tiny baseline";
  }
  return "";
}

Camera CameraFromK(const Eigen::Matrix3d& K) {
  Camera c = Camera::Create(1, CameraModelId::kPinhole, K(0, 0), 640, 480);
  c.params = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
  return c;
}

bool Finite(const TwoViewGeometry& g) {
  return g.F.allFinite() && g.E.allFinite() && g.H.allFinite() &&
         g.cam2_from_cam1.rotation.coeffs().allFinite() &&
         g.cam2_from_cam1.translation.allFinite() && std::isfinite(g.tri_angle_deg);
}

struct Outcome {
  bool finite = true, sensible = false, success = false;
  std::string what;  // the classification found
};

Outcome RunScenario(Scenario sc, const PixelTwoViewProblem& p, uint64_t seed) {
  std::vector<Keypoint> k1, k2;
  FeatureMatches matches;
  for (size_t i = 0; i < p.x1.size(); ++i) {
    Keypoint a, b;
    a.x = static_cast<float>(p.x1[i].x());
    a.y = static_cast<float>(p.x1[i].y());
    b.x = static_cast<float>(p.x2[i].x());
    b.y = static_cast<float>(p.x2[i].y());
    k1.push_back(a);
    k2.push_back(b);
    matches.push_back({static_cast<point2D_t>(i), static_cast<point2D_t>(i)});
  }
  const bool calibrated = sc != Scenario::kGeneralUncalibrated;
  const Camera c1 = calibrated ? CameraFromK(p.K1) : GuessCamera(640, 480);
  const Camera c2 = calibrated ? CameraFromK(p.K2) : GuessCamera(640, 480);
  TwoViewGeometryOptions o;
  o.random_seed = seed;
  const TwoViewGeometry g = EstimateTwoViewGeometry(c1, c2, calibrated, k1, k2, matches, o);
  Outcome out;
  out.finite = Finite(g);
  out.what = std::string(TwoViewConfigName(g.config)) + ", " +
             std::to_string(g.inlier_matches.size()) + " inliers, tri angle " +
             std::to_string(g.tri_angle_deg);
  const double rot = RotationDistanceDeg(g.cam2_from_cam1.rotation, p.cam2_from_cam1.rotation);
  const TwoViewConfig c = g.config;
  const bool degenerate = c == TwoViewConfig::kDegenerate;
  int wrong = 0;
  for (const FeatureMatch& m : g.inlier_matches) wrong += !p.inlier[m.idx1];
  const bool clean = wrong <= 0.05 * g.inlier_matches.size() + 1;
  switch (sc) {
    case Scenario::kGeneralCalibrated:
      out.sensible = degenerate || c == TwoViewConfig::kCalibrated;
      out.success = c == TwoViewConfig::kCalibrated && rot < 2.0 && clean;
      break;
    case Scenario::kGeneralUncalibrated:
      out.sensible = degenerate || c == TwoViewConfig::kUncalibrated;
      out.success = c == TwoViewConfig::kUncalibrated && clean;
      break;
    case Scenario::kPlanar: {
      out.sensible = degenerate || c == TwoViewConfig::kPlanar;
      // Either reading of the twofold ambiguity counts.
      const Eigen::Matrix3d Hn = p.K2.inverse() * test::TrueHomography(p) * p.K1;
      double best = 1e9;
      for (const HomographyDecomposition& d : DecomposeHomographyMatrix(Hn)) {
        best =
            std::min(best, RotationDistanceDeg(g.cam2_from_cam1.rotation, Eigen::Quaterniond(d.R)));
      }
      out.success = c == TwoViewConfig::kPlanar && best < 2.0 && clean;
      break;
    }
    case Scenario::kRotation:
      out.sensible = degenerate || c == TwoViewConfig::kPanoramic;
      out.success = c == TwoViewConfig::kPanoramic && rot < 2.0 && clean;
      break;
    case Scenario::kTinyBaseline:
      // No usable parallax: panoramic, or calibrated with a tiny triangulation angle.
      out.sensible = degenerate || c == TwoViewConfig::kPanoramic ||
                     ((c == TwoViewConfig::kCalibrated || c == TwoViewConfig::kPlanar) &&
                      g.tri_angle_deg < 1.0);
      out.success = out.sensible && !degenerate && rot < 2.0 && clean;
      break;
  }
  return out;
}

PixelTwoViewProblem Make(Scenario sc, Rng* rng, int n, double noise, double outliers) {
  switch (sc) {
    case Scenario::kPlanar:
      return MakePixelProblem(rng, n, SceneKind::kPlanar, noise, outliers, 1.0);
    case Scenario::kRotation:
      return MakePixelProblem(rng, n, SceneKind::kRotation, noise, outliers);
    case Scenario::kTinyBaseline:
      return MakePixelProblem(rng, n, SceneKind::kGeneral, noise, outliers, 0.003);
    default:
      return MakePixelProblem(rng, n, SceneKind::kGeneral, noise, outliers);
  }
}

TEST(TwoViewStress, SweepOfOutliersNoiseAndSceneKinds) {
  const std::vector<double> outliers = {0.0, 0.3, 0.5, 0.7, 0.8, 0.9};
  const std::vector<double> noises = {0.0, 0.5, 1.0, 2.0, 3.0};
  const int kTrials = 12, kMatches = 400;
  Rng rng(7);
  int non_finite = 0, not_sensible = 0, runs = 0, budget_runs = 0, budget_not_sensible = 0;
  std::vector<std::string> failures;
  std::string table = "success rate % (sensible rate %), " + std::to_string(kTrials) +
                      " pairs of " + std::to_string(kMatches) + " matches per cell\n";
  for (Scenario sc : {Scenario::kGeneralCalibrated, Scenario::kGeneralUncalibrated,
                      Scenario::kPlanar, Scenario::kRotation, Scenario::kTinyBaseline}) {
    char line[256];
    std::snprintf(line, sizeof(line), "\n%-19s noise |", ScenarioName(sc));
    table += line;
    for (double o : outliers) {
      std::snprintf(line, sizeof(line), " out %2.0f%%  ", 100 * o);
      table += line;
    }
    table += "\n";
    for (double noise : noises) {
      std::snprintf(line, sizeof(line), "%-19s %5.1f |", "", noise);
      table += line;
      for (double o : outliers) {
        int success = 0, sensible = 0;
        for (int t = 0; t < kTrials; ++t) {
          const PixelTwoViewProblem p = Make(sc, &rng, kMatches, noise, o);
          const Outcome r = RunScenario(sc, p, t);
          ++runs;
          non_finite += !r.finite;
          not_sensible += !r.sensible;
          success += r.success;
          sensible += r.sensible;
          // Noise of 3 px per coordinate is 3/4 of the RANSAC threshold (4 px): many true
          // inliers fall outside it and the classification is a guess. Such runs are shown in the
          // table but kept out of the budget below.
          if (noise < 3.0) {
            ++budget_runs;
            budget_not_sensible += !r.sensible;
          }
          if (!r.sensible && failures.size() < 20) {
            failures.push_back(std::string(ScenarioName(sc)) + ", noise " + std::to_string(noise) +
                               ", outliers " + std::to_string(o) + ": " + r.what);
          }
        }
        std::snprintf(line, sizeof(line), " %3.0f (%3.0f)", 100.0 * success / kTrials,
                      100.0 * sensible / kTrials);
        table += line;
        // Floors: the easy cells must succeed (nearly) always.
        // A tiny baseline (0.3% of the depth) at 1 px noise is close to a pure rotation with
        // noise: one more miss allowed.
        if (o <= 0.5 && noise <= 1.0) {
          const int misses = sc == Scenario::kTinyBaseline && noise >= 1.0 ? 2 : 1;
          EXPECT_GE(success, kTrials - misses)
              << ScenarioName(sc) << " noise " << noise << " outliers " << o;
        }
      }
      table += "\n";
    }
  }
  std::printf("%s\n", table.c_str());
  std::printf("%d runs, %d with a non-finite value, %d without a sensible classification\n", runs,
              non_finite, not_sensible);
  for (const std::string& f : failures) std::printf("  not sensible: %s\n", f.c_str());
  EXPECT_EQ(non_finite, 0);
  // Known hard cases stay: 80% outliers, noise near the threshold, forward motion read as a zoom
  // with unknown intrinsics. They must stay rare.
  std::printf("budget (noise below 3 px): %d of %d runs not sensible\n", budget_not_sensible,
              budget_runs);
  EXPECT_LE(budget_not_sensible, 3 * budget_runs / 100)
      << "more than 3% of the runs with noise below 3 px were not sensible";
}

TEST(TwoViewStress, FewerMatchesThanAMinimalSampleAreDegenerate) {
  Rng rng(8);
  for (int n : {0, 1, 3, 4, 5, 6, 7, 8, 10, 14}) {
    for (Scenario sc : {Scenario::kGeneralCalibrated, Scenario::kGeneralUncalibrated,
                        Scenario::kPlanar, Scenario::kRotation}) {
      const PixelTwoViewProblem p = Make(sc, &rng, n, 0.5, 0.0);
      std::vector<Keypoint> k1(p.x1.size()), k2(p.x1.size());
      FeatureMatches matches;
      for (size_t i = 0; i < p.x1.size(); ++i) {
        k1[i].x = p.x1[i].x(), k1[i].y = p.x1[i].y();
        k2[i].x = p.x2[i].x(), k2[i].y = p.x2[i].y();
        matches.push_back({static_cast<point2D_t>(i), static_cast<point2D_t>(i)});
      }
      TwoViewGeometryOptions o;
      const TwoViewGeometry g =
          EstimateTwoViewGeometry(CameraFromK(p.K1), CameraFromK(p.K2), true, k1, k2, matches, o);
      EXPECT_EQ(g.config, TwoViewConfig::kDegenerate) << n;
      EXPECT_TRUE(Finite(g));
      // Below the minimal samples of F, E and H the estimators themselves must not choke either:
      // the option floor is 8, so ask with that.
      o.min_num_inliers = 8;
      const TwoViewGeometry h =
          EstimateTwoViewGeometry(CameraFromK(p.K1), CameraFromK(p.K2), true, k1, k2, matches, o);
      EXPECT_TRUE(Finite(h));
      if (n < 8) {
        EXPECT_EQ(h.config, TwoViewConfig::kDegenerate);
      }
    }
  }
}

TEST(TwoViewStress, DegenerateInputsDoNotProduceNaN) {
  // Identical points, collinear points, all matches to one point, huge coordinates.
  std::vector<std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>> cases(4);
  Rng rng(9);
  for (int i = 0; i < 100; ++i) {
    cases[0].push_back({{100, 100}, {200, 200}});
    const double t = rng.Uniform(0, 600);
    cases[1].push_back({{t, 0.5 * t + 3}, {t + 5, 0.5 * t - 2}});
    cases[2].push_back({{rng.Uniform(0, 640), rng.Uniform(0, 480)}, {320, 240}});
    cases[3].push_back({{rng.Uniform(-1e7, 1e7), rng.Uniform(-1e7, 1e7)},
                        {rng.Uniform(-1e7, 1e7), rng.Uniform(-1e7, 1e7)}});
  }
  for (const auto& c : cases) {
    std::vector<Keypoint> k1, k2;
    FeatureMatches matches;
    for (size_t i = 0; i < c.size(); ++i) {
      Keypoint a, b;
      a.x = static_cast<float>(c[i].first.x()), a.y = static_cast<float>(c[i].first.y());
      b.x = static_cast<float>(c[i].second.x()), b.y = static_cast<float>(c[i].second.y());
      k1.push_back(a);
      k2.push_back(b);
      matches.push_back({static_cast<point2D_t>(i), static_cast<point2D_t>(i)});
    }
    for (bool calibrated : {true, false}) {
      const Camera cam = GuessCamera(640, 480);
      const TwoViewGeometry g =
          EstimateTwoViewGeometry(cam, cam, calibrated, k1, k2, matches, TwoViewGeometryOptions());
      EXPECT_TRUE(Finite(g));
    }
  }
}

}  // namespace
}  // namespace mvr
