#include "mvr/stereo/fusion.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"

namespace mvr {

void FusionOptions::Check() const {
  MVR_CHECK_OPTION(voxel_size >= 0, "voxel_size", "must be >= 0");
  MVR_CHECK_OPTION(voxel_pixels > 0, "voxel_pixels", "must be > 0");
  MVR_CHECK_OPTION(min_consistent_views >= 0, "min_consistent_views", "must be >= 0");
  MVR_CHECK_OPTION(depth_tolerance > 0, "depth_tolerance", "must be > 0");
  MVR_CHECK_OPTION(stride >= 1, "stride", "must be >= 1");
}

namespace {

struct Sample {
  Eigen::Vector3d xyz;
  Eigen::Vector3d rgb;
};

// Depth of view v at the projection of a world point, or NaN.
double DepthAt(const FusionView& v, const Eigen::Vector3d& point_in_world, double* z) {
  const Eigen::Vector3d p = v.cam_from_world * point_in_world;
  *z = p.z();
  if (p.z() <= 0) return std::numeric_limits<double>::quiet_NaN();
  const double x = v.calibration.focal * p.x() / p.z() + v.calibration.cx;
  const double y = v.calibration.focal * p.y() / p.z() + v.calibration.cy;
  const int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
  if (ix < 0 || iy < 0 || ix >= v.depth->width || iy >= v.depth->height) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return (*v.depth)(ix, iy);
}

struct VoxelKey {
  int64_t x, y, z;
  bool operator==(const VoxelKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct VoxelHash {
  size_t operator()(const VoxelKey& k) const {
    return static_cast<size_t>(k.x * 73856093ll ^ k.y * 19349663ll ^ k.z * 83492791ll);
  }
};
struct Voxel {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  Eigen::Vector3d rgb = Eigen::Vector3d::Zero();
  int n = 0;
};

}  // namespace

PlyData FuseDepthMaps(const std::vector<FusionView>& views, const FusionOptions& options,
                      FusionSummary* summary_out) {
  options.Check();
  FusionSummary summary;
  // Back-project (and check) the views in parallel; each keeps its own samples.
  std::vector<std::vector<Sample>> per_view(views.size());
  std::vector<double> pixel_sizes(views.size(), 0.0);
  ParallelFor(0, static_cast<int64_t>(views.size()), [&](int64_t vi) {
    const FusionView& v = views[vi];
    MVR_CHECK(v.depth && v.calibration.focal > 0);
    const Rigid3d world_from_cam = v.cam_from_world.Inverse();
    std::vector<double> depths;
    const int s = options.stride;
    for (int y = 0; y < v.depth->height; y += s) {
      for (int x = 0; x < v.depth->width; x += s) {
        const double z = (*v.depth)(x, y);
        if (!std::isfinite(z) || z <= 0) continue;
        depths.push_back(z);
        const Eigen::Vector3d p_cam((x + 0.5 - v.calibration.cx) * z / v.calibration.focal,
                                    (y + 0.5 - v.calibration.cy) * z / v.calibration.focal, z);
        const Eigen::Vector3d p = world_from_cam * p_cam;
        if (options.min_consistent_views > 0) {
          int agree = 0;
          for (size_t j = 0; j < views.size() && agree < options.min_consistent_views; ++j) {
            if (static_cast<int64_t>(j) == vi) continue;
            double zj;
            const double dj = DepthAt(views[j], p, &zj);
            if (std::isfinite(dj) && std::abs(dj - zj) < options.depth_tolerance * zj) ++agree;
          }
          if (agree < options.min_consistent_views) continue;
        }
        Sample sample;
        sample.xyz = p;
        sample.rgb = Eigen::Vector3d(255, 255, 255);
        if (v.colour && !v.colour->empty()) {
          const BitmapU8& c = *v.colour;
          sample.rgb = c.channels >= 3 ? Eigen::Vector3d(c(x, y, 0), c(x, y, 1), c(x, y, 2))
                                       : Eigen::Vector3d::Constant(c(x, y, 0));
        }
        per_view[vi].push_back(sample);
      }
    }
    if (!depths.empty()) {
      std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
      pixel_sizes[vi] = depths[depths.size() / 2] / v.calibration.focal;
    }
  });
  for (const auto& p : per_view) summary.num_consistent_points += p.size();
  for (const FusionView& v : views) {
    for (float z : v.depth->data) summary.num_input_points += std::isfinite(z) && z > 0;
  }
  double voxel = options.voxel_size;
  if (voxel <= 0) {
    std::vector<double> sizes;
    for (double s : pixel_sizes) {
      if (s > 0) sizes.push_back(s);
    }
    if (!sizes.empty()) {
      std::nth_element(sizes.begin(), sizes.begin() + sizes.size() / 2, sizes.end());
      voxel = options.voxel_pixels * options.stride * sizes[sizes.size() / 2];
    }
  }
  summary.voxel_size = voxel;
  PlyData ply;
  if (voxel > 0) {
    std::unordered_map<VoxelKey, Voxel, VoxelHash> grid;
    grid.reserve(summary.num_consistent_points);
    for (const auto& samples : per_view) {
      for (const Sample& s : samples) {
        const VoxelKey key{static_cast<int64_t>(std::floor(s.xyz.x() / voxel)),
                           static_cast<int64_t>(std::floor(s.xyz.y() / voxel)),
                           static_cast<int64_t>(std::floor(s.xyz.z() / voxel))};
        Voxel& cell = grid[key];
        cell.xyz += s.xyz;
        cell.rgb += s.rgb;
        ++cell.n;
      }
    }
    // A deterministic order: sort the cells by key.
    std::vector<std::pair<VoxelKey, Voxel>> cells(grid.begin(), grid.end());
    std::sort(cells.begin(), cells.end(), [](const auto& a, const auto& b) {
      return std::tie(a.first.z, a.first.y, a.first.x) < std::tie(b.first.z, b.first.y, b.first.x);
    });
    for (const auto& [key, cell] : cells) {
      ply.vertices.push_back((cell.xyz / cell.n).cast<float>());
      const Eigen::Vector3d c = (cell.rgb / cell.n).array().round();
      ply.colors.emplace_back(static_cast<uint8_t>(c.x()), static_cast<uint8_t>(c.y()),
                              static_cast<uint8_t>(c.z()));
    }
  }
  summary.num_output_points = ply.vertices.size();
  if (summary_out) *summary_out = summary;
  return ply;
}

}  // namespace mvr
