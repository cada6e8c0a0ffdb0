#include "mvr/matching/synthetic_features.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "mvr/core/error.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

// A SIFT-like descriptor: non-negative, heavy-tailed, unit length.
Eigen::VectorXf RandomUnitDescriptor(Rng* rng) {
  Eigen::VectorXf v(128);
  for (int k = 0; k < 128; ++k) v[k] = static_cast<float>(std::pow(rng->Uniform(), 3.0));
  return v / v.norm();
}

void Quantize(Eigen::VectorXf v, FeatureDescriptors* d, int row) {
  v = v.cwiseMax(0.f);
  const float n = v.norm();
  if (n > 0) v /= n;
  for (int k = 0; k < 128; ++k) {
    (*d)(row, k) = static_cast<uint8_t>(std::min(255.f, std::round(512.f * v[k])));
  }
}

}  // namespace

void SyntheticFeatureOptions::Check() const {
  MVR_CHECK_OPTION(max_view_angle_deg > 0 && max_view_angle_deg <= 180,
                   "synthetic.max_view_angle_deg", "must be in (0, 180]");
  MVR_CHECK_OPTION(descriptor_noise >= 0 && descriptor_noise_per_rad >= 0,
                   "synthetic.descriptor_noise", "must be >= 0");
  MVR_CHECK_OPTION(num_distractors >= 0, "synthetic.num_distractors", "must be >= 0");
  MVR_CHECK_OPTION(keypoint_noise_px >= 0, "synthetic.keypoint_noise_px", "must be >= 0");
  MVR_CHECK_OPTION(repeated_share >= 0 && repeated_share <= 1, "synthetic.repeated_share",
                   "must be in [0, 1]");
}

SyntheticFeatures SynthesizeFeatures(const Reconstruction& model,
                                     const SyntheticFeatureOptions& o) {
  o.Check();
  Rng rng(o.random_seed);
  // Per point: base descriptor and surface normal.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& [id, p] : model.Points3D()) centre += p.xyz;
  if (model.NumPoints3D() > 0) centre /= static_cast<double>(model.NumPoints3D());
  std::unordered_map<point3D_t, Eigen::VectorXf> base;
  std::vector<point3D_t> ids;
  for (const auto& [id, p] : model.Points3D()) {
    ids.push_back(id);
    base[id] = RandomUnitDescriptor(&rng);
  }
  for (point3D_t id : ids) {
    if (ids.size() > 1 && rng.Uniform() < o.repeated_share) {
      const point3D_t other = ids[rng.UniformInt(0, static_cast<int64_t>(ids.size()) - 1)];
      if (other != id) {
        Eigen::VectorXf v = base[other];
        for (int k = 0; k < 128; ++k) v[k] += static_cast<float>(rng.Normal(0, 0.01));
        base[id] = v.cwiseMax(0.f).normalized();
      }
    }
  }
  const double cos_max = std::cos(o.max_view_angle_deg * M_PI / 180.0);

  SyntheticFeatures out;
  for (const auto& [image_id, image] : model.Images()) {
    const Camera& camera = model.GetCamera(image.camera_id);
    const Eigen::Vector3d eye = image.ProjectionCenter();
    struct Item {
      Keypoint kp;
      Eigen::VectorXf desc;
      point3D_t point3D_id;
    };
    std::vector<Item> items;
    for (const Point2D& p2 : image.points2D) {
      if (!p2.HasPoint3D()) continue;
      const Point3D& p3 = model.GetPoint3D(p2.point3D_id);
      Eigen::Vector3d normal = p3.xyz - centre;
      if (normal.norm() < 1e-9) normal = eye - p3.xyz;
      const double c = normal.normalized().dot((eye - p3.xyz).normalized());
      if (c < cos_max) continue;
      const double angle = std::acos(std::clamp(c, -1.0, 1.0));
      const double sigma = o.descriptor_noise + o.descriptor_noise_per_rad * angle;
      Item it;
      it.kp.x = static_cast<float>(p2.xy.x() + o.keypoint_noise_px * rng.Normal());
      it.kp.y = static_cast<float>(p2.xy.y() + o.keypoint_noise_px * rng.Normal());
      it.kp.scale = static_cast<float>(rng.Uniform(1.5, 6));
      it.kp.orientation = static_cast<float>(rng.Uniform(-M_PI, M_PI));
      it.desc = base.at(p2.point3D_id);
      for (int k = 0; k < 128; ++k) it.desc[k] += static_cast<float>(rng.Normal(0, sigma));
      it.point3D_id = p2.point3D_id;
      items.push_back(std::move(it));
    }
    for (int d = 0; d < o.num_distractors; ++d) {
      Item it;
      it.kp.x = static_cast<float>(rng.Uniform(0, camera.width));
      it.kp.y = static_cast<float>(rng.Uniform(0, camera.height));
      it.kp.scale = static_cast<float>(rng.Uniform(1.5, 6));
      it.desc = RandomUnitDescriptor(&rng);
      it.point3D_id = kInvalidPoint3DId;
      items.push_back(std::move(it));
    }
    std::shuffle(items.begin(), items.end(), rng.engine());
    FeatureSet fs;
    fs.detector = "synthetic";
    fs.image_width = camera.width;
    fs.image_height = camera.height;
    fs.descriptors.resize(static_cast<Eigen::Index>(items.size()), 128);
    std::vector<point3D_t> pid;
    for (size_t k = 0; k < items.size(); ++k) {
      fs.keypoints.push_back(items[k].kp);
      Quantize(items[k].desc, &fs.descriptors, static_cast<int>(k));
      pid.push_back(items[k].point3D_id);
    }
    out.names.push_back(image.name);
    out.features.push_back(std::move(fs));
    out.point3D_ids.push_back(std::move(pid));
  }
  return out;
}

FeatureMatches TrueMatches(const SyntheticFeatures& f, int i, int j) {
  std::unordered_map<point3D_t, point2D_t> in_j;
  for (size_t k = 0; k < f.point3D_ids[j].size(); ++k) {
    if (f.point3D_ids[j][k] != kInvalidPoint3DId) in_j[f.point3D_ids[j][k]] = k;
  }
  FeatureMatches out;
  for (size_t k = 0; k < f.point3D_ids[i].size(); ++k) {
    const auto it = in_j.find(f.point3D_ids[i][k]);
    if (f.point3D_ids[i][k] != kInvalidPoint3DId && it != in_j.end()) {
      out.push_back({static_cast<point2D_t>(k), it->second});
    }
  }
  return out;
}

}  // namespace mvr
