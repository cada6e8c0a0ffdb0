#include "mvr/sfm/view_graph_calibration.h"

#include <map>
#include <set>

#include <fmt/format.h>
#include <Eigen/SVD>

#include "mvr/core/logging.h"
#include "mvr/estimators/essential_matrix.h"

namespace mvr {
namespace {

// The essential matrix nearest to M (singular values 1, 1, 0).
Eigen::Matrix3d NearestEssentialMatrix(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * Eigen::Vector3d(1, 1, 0).asDiagonal() * svd.matrixV().transpose();
}

// The relative pose of a pair from its inliers in normalised coordinates: from F with the new
// intrinsics where the pair has one, else by five-point RANSAC; then polished. False if neither
// gives a pose that puts most inliers in front of both cameras.
bool RederivePose(const TwoViewGeometry& g, const Camera& camera1, const Camera& camera2,
                  const std::vector<Eigen::Vector2d>& x1, const std::vector<Eigen::Vector2d>& x2,
                  uint64_t seed, Rigid3d* pose) {
  const double focal = 0.5 * (camera1.MeanFocalLength() + camera2.MeanFocalLength());
  const size_t needed = (x1.size() + 1) / 2;
  bool found = false;
  if (g.config == TwoViewConfig::kUncalibrated && !g.F.isZero()) {
    const Eigen::Matrix3d E = NearestEssentialMatrix(camera2.CalibrationMatrix().transpose() * g.F *
                                                     camera1.CalibrationMatrix());
    found = PoseFromEssentialMatrix(E, x1, x2, pose) >= static_cast<int>(needed);
  }
  if (!found) {
    RansacOptions ro;
    ro.max_error = 4.0 / focal;
    ro.random_seed = seed;
    const RansacReport<Eigen::Matrix3d> r = EstimateEssentialMatrix(x1, x2, ro);
    found = r.success && PoseFromEssentialMatrix(r.model, x1, x2, pose) >= static_cast<int>(needed);
  }
  if (!found) return false;
  RefineRelativePose(x1, x2, pose, 20, 1.0 / focal);
  return true;
}

}  // namespace

std::string ViewGraphCalibrationReport::Brief() const {
  std::string s = fmt::format("{} of {} cameras calibrated from {} fundamental matrices",
                              num_cameras_calibrated, num_cameras_estimated, num_pairs_used);
  for (size_t i = 0; i < cameras.size(); ++i) {
    s += fmt::format("; camera {}: focal {:.1f} px{}", camera_ids[i], cameras[i].focal,
                     cameras[i].reliable ? "" : " not trusted (" + cameras[i].reason + ")");
  }
  if (num_pairs_reposed > 0) s += fmt::format("; {} relative poses re-derived", num_pairs_reposed);
  return s;
}

ViewGraphCalibrationReport CalibrateFromViewGraph(const ViewGraphCalibrationOptions& options,
                                                  Reconstruction* input,
                                                  std::vector<ImagePairMatches>* pairs) {
  options.Check();
  ViewGraphCalibrationReport report;
  std::map<camera_t, int> index;  // cameras to estimate -> FocalCamera index
  std::vector<FocalCamera> cameras;
  for (const auto& [id, camera] : input->Cameras()) {
    if (camera.has_prior_focal_length) continue;
    index[id] = static_cast<int>(cameras.size());
    FocalCamera c;
    c.width = camera.width;
    c.height = camera.height;
    c.principal_point = Eigen::Vector2d(camera.PrincipalPointX(), camera.PrincipalPointY());
    c.initial_focal = camera.MeanFocalLength();
    cameras.push_back(c);
    report.camera_ids.push_back(id);
  }
  if (cameras.empty()) {
    report.all_calibrated = true;
    return report;
  }
  // Fundamental matrices of the pairs between cameras to estimate.
  const auto camera_of = [&](image_t id) { return input->GetImage(id).camera_id; };
  std::vector<FocalPair> focal_pairs;
  for (const ImagePairMatches& p : *pairs) {
    const TwoViewGeometry& g = p.geometry;
    if (g.config != TwoViewConfig::kUncalibrated || g.F.isZero() ||
        g.inlier_matches.size() < static_cast<size_t>(options.min_num_inliers)) {
      continue;
    }
    const auto a = index.find(camera_of(p.image_id1)), b = index.find(camera_of(p.image_id2));
    if (a == index.end() || b == index.end()) continue;
    FocalPair fp;
    fp.camera1 = a->second;
    fp.camera2 = b->second;
    fp.F = g.F;
    focal_pairs.push_back(fp);
  }
  report.num_pairs_used = static_cast<int>(focal_pairs.size());
  const FocalEstimate estimate = EstimateFocalLengths(cameras, focal_pairs, options.focal);
  report.cameras = estimate.cameras;
  std::set<camera_t> changed;
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (estimate.cameras[i].num_pairs > 0) ++report.num_cameras_estimated;
    if (!estimate.cameras[i].reliable) continue;
    ++report.num_cameras_calibrated;
    input->GetCamera(report.camera_ids[i]).SetFocalLength(estimate.cameras[i].focal);
    changed.insert(report.camera_ids[i]);
  }
  report.all_calibrated = report.num_cameras_calibrated == static_cast<int>(cameras.size());
  if (changed.empty()) return report;

  // Relative poses of the pairs that touch a recalibrated camera and whose other camera is
  // calibrated too (recalibrated, given or with a prior).
  const auto calibrated = [&](camera_t id) {
    return changed.count(id) > 0 || input->GetCamera(id).has_prior_focal_length;
  };
  for (size_t k = 0; k < pairs->size(); ++k) {
    ImagePairMatches& p = (*pairs)[k];
    TwoViewGeometry& g = p.geometry;
    if (g.config == TwoViewConfig::kDegenerate || g.config == TwoViewConfig::kUndefined) continue;
    const Image& im1 = input->GetImage(p.image_id1);
    const Image& im2 = input->GetImage(p.image_id2);
    if (!changed.count(im1.camera_id) && !changed.count(im2.camera_id)) continue;
    if (!calibrated(im1.camera_id) || !calibrated(im2.camera_id)) continue;
    const Camera& c1 = input->GetCamera(im1.camera_id);
    const Camera& c2 = input->GetCamera(im2.camera_id);
    std::vector<Eigen::Vector2d> x1, x2;
    for (const FeatureMatch& m : g.inlier_matches) {
      x1.push_back(c1.CamFromImg(im1.points2D.at(m.idx1).xy));
      x2.push_back(c2.CamFromImg(im2.points2D.at(m.idx2).xy));
    }
    if (x1.size() < 8) continue;
    Rigid3d pose;
    if (!RederivePose(g, c1, c2, x1, x2, options.random_seed + k, &pose)) {
      LogDebug("view graph calibration: no pose for pair {} {} with the new intrinsics", im1.name,
               im2.name);
      continue;
    }
    g.cam2_from_cam1 = pose;
    g.E = EssentialMatrixFromPose(pose);
    ++report.num_pairs_reposed;
  }
  return report;
}

}  // namespace mvr
