#include "mvr/eval/pose_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/estimators/similarity.h"

namespace mvr {
namespace {

double AngleBetweenDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  // atan2 of |a x b| and a.b is accurate near 0 and 180 degrees.
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

}  // namespace

void ModelComparisonOptions::Check() const {
  MVR_CHECK_OPTION(robust_threshold > 0, "robust_threshold", "must be > 0");
  for (double t : auc_thresholds_deg) {
    MVR_CHECK_OPTION(t > 0, "auc_thresholds_deg", "thresholds must be > 0");
  }
}

Statistics Statistics::Of(std::vector<double> v) {
  Statistics s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / v.size();
  const size_t n = v.size();
  s.median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  s.p90 = v[std::min(n - 1, static_cast<size_t>(std::ceil(0.9 * n)) - 1)];
  s.max = v.back();
  return s;
}

std::vector<double> ComputeAuc(std::vector<double> errors, const std::vector<double>& thresholds) {
  // The usual definition (SuperGlue, IMC): recall as a function of the error threshold, linearly
  // interpolated between the sorted errors from (0, 0), integrated by trapezoids up to t and
  // divided by t.
  const size_t n = errors.size();
  if (n == 0) return std::vector<double>(thresholds.size(), 0.0);
  std::sort(errors.begin(), errors.end());
  std::vector<double> e(n + 1, 0.0), r(n + 1, 0.0);
  for (size_t i = 0; i < n; ++i) {
    e[i + 1] = std::max(0.0, errors[i]);
    r[i + 1] = static_cast<double>(i + 1) / n;
  }
  std::vector<double> aucs;
  for (double t : thresholds) {
    const size_t last = std::lower_bound(e.begin(), e.end(), t) - e.begin();  // >= 1 as e[0] = 0
    double area = 0.0;
    for (size_t k = 1; k < last; ++k) area += (e[k] - e[k - 1]) * 0.5 * (r[k] + r[k - 1]);
    area += (t - e[last - 1]) * r[last - 1];
    aucs.push_back(area / t);
  }
  return aucs;
}

ModelComparison CompareModels(const Reconstruction& gt, const Reconstruction& est,
                              const ModelComparisonOptions& options) {
  options.Check();
  ModelComparison c;
  c.auc_thresholds_deg = options.auc_thresholds_deg;

  // Ground-truth images in name order, each with its estimated counterpart (or nullptr).
  std::vector<std::pair<const Image*, const Image*>> pairs;
  for (const auto& [id, image] : gt.Images()) {
    if (!image.registered) continue;
    const Image* e = est.FindImageWithName(image.name);
    pairs.emplace_back(&image, (e && e->registered) ? e : nullptr);
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const auto& a, const auto& b) { return a.first->name < b.first->name; });
  c.num_gt_images = pairs.size();

  std::vector<Eigen::Vector3d> src, dst;
  for (const auto& [g, e] : pairs) {
    if (!e) continue;
    src.push_back(e->ProjectionCenter());
    dst.push_back(g->ProjectionCenter());
  }
  c.num_registered = src.size();
  c.registration_rate =
      c.num_gt_images ? static_cast<double>(c.num_registered) / c.num_gt_images : 0;

  for (size_t i = 0; i < pairs.size(); ++i) {
    for (size_t j = i + 1; j < pairs.size(); ++j) {
      c.extent = std::max(
          c.extent,
          (pairs[i].first->ProjectionCenter() - pairs[j].first->ProjectionCenter()).norm());
    }
  }

  if (options.robust_alignment && c.extent > 0) {
    RansacOptions ro;
    ro.max_error = options.robust_threshold * c.extent;
    ro.random_seed = options.random_seed;
    ro.max_num_trials = 2000;
    const RansacReport<Sim3d> report = EstimateSim3Robust(src, dst, ro);
    c.aligned = report.success;
    c.gt_from_est = report.model;
    c.num_alignment_inliers = report.num_inliers;
  } else {
    c.aligned = EstimateSim3(src, dst, &c.gt_from_est);
    c.num_alignment_inliers = c.aligned ? src.size() : 0;
  }

  std::vector<double> rot, cen, cen_rel;
  for (const auto& [g, e] : pairs) {
    ImagePoseError err;
    err.name = g->name;
    err.registered = e != nullptr;
    if (e && c.aligned) {
      const Rigid3d cam_from_gt = c.gt_from_est.TransformCamFromWorld(e->cam_from_world);
      err.rotation_error_deg =
          RotationDistanceDeg(g->cam_from_world.rotation, cam_from_gt.rotation);
      err.center_error = (c.gt_from_est * e->ProjectionCenter() - g->ProjectionCenter()).norm();
      err.center_error_rel = c.extent > 0 ? err.center_error / c.extent : 0.0;
      rot.push_back(err.rotation_error_deg);
      cen.push_back(err.center_error);
      cen_rel.push_back(err.center_error_rel);
    }
    c.images.push_back(err);
  }
  c.rotation_error_deg = Statistics::Of(rot);
  c.center_error = Statistics::Of(cen);
  c.center_error_rel = Statistics::Of(cen_rel);

  // Relative poses need no alignment (they are gauge-invariant up to scale).
  std::vector<double> pair_errors;
  pair_errors.reserve(pairs.size() * (pairs.size() - (pairs.empty() ? 0 : 1)) / 2);
  for (size_t i = 0; i < pairs.size(); ++i) {
    for (size_t j = i + 1; j < pairs.size(); ++j) {
      const Image* ei = pairs[i].second;
      const Image* ej = pairs[j].second;
      if (!ei || !ej) {
        pair_errors.push_back(std::numeric_limits<double>::infinity());
        continue;
      }
      const Rigid3d gt_rel =
          pairs[j].first->cam_from_world * pairs[i].first->cam_from_world.Inverse();
      const Rigid3d est_rel = ej->cam_from_world * ei->cam_from_world.Inverse();
      const double r = RotationDistanceDeg(gt_rel.rotation, est_rel.rotation);
      double t = 0.0;
      const double gt_norm = gt_rel.translation.norm();
      if (gt_norm > 1e-9 * std::max(1.0, c.extent)) {
        t = est_rel.translation.norm() > 0
                ? AngleBetweenDeg(gt_rel.translation, est_rel.translation)
                : 180.0;
      }
      pair_errors.push_back(std::max(r, t));
    }
  }
  c.auc = ComputeAuc(std::move(pair_errors), c.auc_thresholds_deg);
  return c;
}

std::string FormatModelComparison(const ModelComparison& c, bool per_image) {
  std::string s;
  if (per_image) {
    s += fmt::format("{:<32} {:>10} {:>12} {:>12}\n", "image", "rot [deg]", "centre err",
                     "centre rel");
    for (const ImagePoseError& e : c.images) {
      if (!e.registered) {
        s += fmt::format("{:<32} {:>10}\n", e.name, "not registered");
      } else if (!c.aligned) {
        s += fmt::format("{:<32} {:>10}\n", e.name, "not aligned");
      } else {
        s += fmt::format("{:<32} {:>10.4f} {:>12.5g} {:>11.4f}%\n", e.name, e.rotation_error_deg,
                         e.center_error, 100.0 * e.center_error_rel);
      }
    }
    s += "\n";
  }
  s += fmt::format("registered        {}/{} ({:.1f}%)\n", c.num_registered, c.num_gt_images,
                   100.0 * c.registration_rate);
  s += fmt::format("extent            {:.6g} (diameter of the true camera centres)\n", c.extent);
  if (c.aligned) {
    s += fmt::format("alignment         scale {:.6g}, {} inlier cameras\n", c.gt_from_est.scale,
                     c.num_alignment_inliers);
    s += fmt::format("rotation [deg]    median {:.4f}  mean {:.4f}  max {:.4f}\n",
                     c.rotation_error_deg.median, c.rotation_error_deg.mean,
                     c.rotation_error_deg.max);
    s += fmt::format("centre            median {:.5g}  mean {:.5g}  max {:.5g}\n",
                     c.center_error.median, c.center_error.mean, c.center_error.max);
    s += fmt::format("centre / extent   median {:.4f}%  mean {:.4f}%  max {:.4f}%\n",
                     100 * c.center_error_rel.median, 100 * c.center_error_rel.mean,
                     100 * c.center_error_rel.max);
  } else {
    s += "alignment         failed (fewer than 3 common, non-collinear cameras)\n";
  }
  s += "relative-pose AUC";
  for (size_t i = 0; i < c.auc.size(); ++i) {
    s += fmt::format("  @{:g}deg {:.2f}%", c.auc_thresholds_deg[i], 100.0 * c.auc[i]);
  }
  s += "\n";
  return s;
}

std::string ModelComparisonToJson(const ModelComparison& c) {
  nlohmann::json j;
  auto stats = [](const Statistics& s) {
    return nlohmann::json{
        {"mean", s.mean}, {"median", s.median}, {"p90", s.p90}, {"max", s.max}, {"count", s.count}};
  };
  j["num_gt_images"] = c.num_gt_images;
  j["num_registered"] = c.num_registered;
  j["registration_rate"] = c.registration_rate;
  j["extent"] = c.extent;
  j["aligned"] = c.aligned;
  if (c.aligned) {
    j["alignment"] = {{"scale", c.gt_from_est.scale},
                      {"rotation_wxyz",
                       {c.gt_from_est.rotation.w(), c.gt_from_est.rotation.x(),
                        c.gt_from_est.rotation.y(), c.gt_from_est.rotation.z()}},
                      {"translation",
                       {c.gt_from_est.translation.x(), c.gt_from_est.translation.y(),
                        c.gt_from_est.translation.z()}},
                      {"num_inliers", c.num_alignment_inliers}};
    j["rotation_error_deg"] = stats(c.rotation_error_deg);
    j["center_error"] = stats(c.center_error);
    j["center_error_rel"] = stats(c.center_error_rel);
  }
  nlohmann::json auc = nlohmann::json::object();
  for (size_t i = 0; i < c.auc.size(); ++i)
    auc[fmt::format("{:g}", c.auc_thresholds_deg[i])] = c.auc[i];
  j["relative_pose_auc"] = auc;
  nlohmann::json images = nlohmann::json::array();
  for (const ImagePoseError& e : c.images) {
    nlohmann::json ji{{"name", e.name}, {"registered", e.registered}};
    if (e.registered && c.aligned) {
      ji["rotation_error_deg"] = e.rotation_error_deg;
      ji["center_error"] = e.center_error;
      ji["center_error_rel"] = e.center_error_rel;
    }
    images.push_back(ji);
  }
  j["images"] = images;
  return j.dump(2) + "\n";
}

}  // namespace mvr
