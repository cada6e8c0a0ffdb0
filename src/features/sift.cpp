// Our SIFT: scale space, DoG extrema, refinement, orientations and descriptors.
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <Eigen/Core>
#include <Eigen/LU>

#include "features/backends.h"
#include "features/image_ops.h"
#include "features/kernels.h"
#include "features/sift_descriptor.h"
#include "mvr/core/parallel.h"

namespace mvr::features_internal {
namespace {

constexpr int kBorder = 2;  // extrema are searched at least this far from the border
constexpr int kMaxRefineSteps = 5;

struct Detection {
  int octave = 0;      // index into the octave list (0 = first octave)
  int level = 1;       // Gaussian level whose gradients serve orientation and descriptor
  float x = 0, y = 0;  // pixel-index coordinates in the octave
  float sigma = 0;     // blur in octave pixels
  float response = 0;  // |DoG| at the refined extremum
};

// Refines an extremum at (x, y) in DoG level i by a quadratic fit in (x, y, s); false if it moves
// off, does not converge, or fails the contrast or edge test. As VLFeat (COLMAP's SIFT) does, the
// sample moves by one pixel in x or y while the fitted offset there exceeds 0.6, but never in
// scale (moving in scale too let points drift to a neighbouring level's fit: on the orbit scene
// repeatability 0.682 against 0.695 this way).
bool Refine(const std::vector<FloatImage>& dog, int num_levels, int x, int y, int i,
            const FeatureOptions& o, float* rx, float* ry, float* rs, float* contrast) {
  const int w = dog[0].width, h = dog[0].height;
  Eigen::Vector3f delta, grad;
  Eigen::Matrix3f hess;
  int step = 0;
  for (; step < kMaxRefineSteps; ++step) {
    const FloatImage& d0 = dog[i - 1];
    const FloatImage& d1 = dog[i];
    const FloatImage& d2 = dog[i + 1];
    const float v = d1(x, y);
    grad << 0.5f * (d1(x + 1, y) - d1(x - 1, y)), 0.5f * (d1(x, y + 1) - d1(x, y - 1)),
        0.5f * (d2(x, y) - d0(x, y));
    const float dxx = d1(x + 1, y) + d1(x - 1, y) - 2 * v;
    const float dyy = d1(x, y + 1) + d1(x, y - 1) - 2 * v;
    const float dss = d2(x, y) + d0(x, y) - 2 * v;
    const float dxy =
        0.25f * (d1(x + 1, y + 1) - d1(x - 1, y + 1) - d1(x + 1, y - 1) + d1(x - 1, y - 1));
    const float dxs = 0.25f * (d2(x + 1, y) - d2(x - 1, y) - d0(x + 1, y) + d0(x - 1, y));
    const float dys = 0.25f * (d2(x, y + 1) - d2(x, y - 1) - d0(x, y + 1) + d0(x, y - 1));
    hess << dxx, dxy, dxs, dxy, dyy, dys, dxs, dys, dss;
    const float det = hess.determinant();
    if (!(std::abs(det) > 1e-20f)) return false;
    delta = -(hess.inverse() * grad);
    if (std::abs(delta[0]) <= 0.6f && std::abs(delta[1]) <= 0.6f) {
      break;
    }
    // After the last step the point is kept if the offset stays moderate.
    if (step + 1 == kMaxRefineSteps) break;
    if (!(std::abs(delta[0]) < 1e3f && std::abs(delta[1]) < 1e3f && std::abs(delta[2]) < 1e3f)) {
      return false;
    }
    x += delta[0] > 0.6f ? 1 : (delta[0] < -0.6f ? -1 : 0);
    y += delta[1] > 0.6f ? 1 : (delta[1] < -0.6f ? -1 : 0);
    if (i < 1 || i > num_levels || x < kBorder || x >= w - kBorder || y < kBorder ||
        y >= h - kBorder) {
      return false;
    }
  }
  if (!(std::abs(delta[0]) < 1.5f && std::abs(delta[1]) < 1.5f && std::abs(delta[2]) < 1.5f)) {
    return false;
  }
  const FloatImage& d1 = dog[i];
  const float c = d1(x, y) + 0.5f * grad.dot(delta);
  if (!(std::abs(c) >= o.peak_threshold)) return false;
  const float dxx = hess(0, 0), dyy = hess(1, 1), dxy = hess(0, 1);
  const float tr = dxx + dyy, det = dxx * dyy - dxy * dxy;
  const float r = static_cast<float>(o.edge_threshold);
  if (!(det > 0.f) || !(tr * tr * r < (r + 1.f) * (r + 1.f) * det)) return false;
  *rx = x + delta[0];
  *ry = y + delta[1];
  *rs = i + delta[2];
  *contrast = std::abs(c);
  return true;
}

}  // namespace

int DefaultNumOctaves(int width, int height, int first_octave) {
  const double min_side = std::min(width, height) * std::pow(2.0, -first_octave);
  if (!(min_side >= 1.0)) return 1;
  return std::max(1, static_cast<int>(std::lround(std::log2(min_side) - 2.0)) - first_octave);
}

FeatureSet ExtractSift(const BitmapU8& gray, const FeatureOptions& opt) {
  const Kernels& kern = GetKernels(opt.use_simd, opt.use_avx512);
  FeatureSet result;
  result.detector = "sift";
  result.image_width = gray.width;
  result.image_height = gray.height;
  result.descriptors.resize(0, 128);
  if (gray.width < 4 || gray.height < 4) return result;

  const int S = opt.octave_resolution;
  const double k = std::pow(2.0, 1.0 / S);
  const double sigma0 = opt.sigma;
  const int threads = std::max(1, opt.num_threads);
  const int num_octaves = opt.num_octaves > 0
                              ? opt.num_octaves
                              : DefaultNumOctaves(gray.width, gray.height, opt.first_octave);

  // Buffers reused across calls on the same thread (no allocation or page faults per image).
  struct Scratch {
    FloatImage input, base, next_base;
    std::vector<FloatImage> gauss, dog;
    std::vector<std::vector<FloatImage>> kept;  // Gaussian levels 1..S per octave
    std::vector<int> xs;
    GradientMaps grad;
  };
  thread_local Scratch scratch;
  double cur_sigma = opt.input_sigma;
  FloatImage* base = &scratch.base;
  if (opt.first_octave < 0) {
    ToFloat(gray, &scratch.input);
    Upsample2(scratch.input, &scratch.base);
    cur_sigma *= 2.0;
  } else {
    ToFloat(gray, &scratch.base);
  }
  // Incremental blurs: level j from level j-1.
  std::vector<std::vector<float>> inc_kernels(S + 3);
  std::vector<int> inc_radius(S + 3, 0);
  for (int j = 1; j < S + 3; ++j) {
    const double s_prev = sigma0 * std::pow(k, j - 1);
    const double s_inc = s_prev * std::sqrt(k * k - 1.0);
    inc_kernels[j] = GaussianKernel(s_inc, &inc_radius[j]);
  }

  std::vector<Detection> detections;
  std::vector<std::vector<FloatImage>>& pyr = scratch.kept;  // [octave][level 0..S+2]
  std::vector<int> octave_index;                             // first_octave + o
  const float pre_threshold = static_cast<float>(0.8 * opt.peak_threshold);
  std::vector<FloatImage>& dog = scratch.dog;
  dog.resize(S + 2);
  if (pyr.size() < static_cast<size_t>(num_octaves)) pyr.resize(num_octaves);

  for (int o = 0; o < num_octaves; ++o) {
    std::vector<FloatImage>& gauss = pyr[o];
    gauss.resize(S + 3);
    if (o == 0) {
      const double init = std::sqrt(std::max(sigma0 * sigma0 - cur_sigma * cur_sigma, 0.01));
      GaussianBlur(*base, init, kern, &gauss[0], threads);
    } else {
      Downsample2(pyr[o - 1][S], &gauss[0]);
    }
    const int w = gauss[0].width, h = gauss[0].height;
    if (w < 2 * kBorder + 3 || h < 2 * kBorder + 3) break;
    for (int j = 1; j < S + 3; ++j) {
      if (inc_radius[j] == 0) {
        gauss[j] = gauss[j - 1];
        dog[j - 1].Resize(w, h);
        std::fill(dog[j - 1].data.begin(), dog[j - 1].data.end(), 0.f);
      } else {
        SeparableBlur(gauss[j - 1], inc_kernels[j], inc_radius[j], kern, &gauss[j], threads,
                      &gauss[j - 1], &dog[j - 1]);
      }
    }
    std::vector<int>& xs = scratch.xs;
    xs.resize(w);
    const float* rows[9];
    for (int i = 1; i <= S; ++i) {
      for (int y = kBorder; y < h - kBorder; ++y) {
        for (int l = 0; l < 3; ++l) {
          for (int r = 0; r < 3; ++r) rows[3 * l + r] = dog[i - 1 + l].Row(y - 1 + r);
        }
        const int n = kern.extrema_row(rows, kBorder, w - kBorder, pre_threshold, xs.data());
        for (int c = 0; c < n; ++c) {
          float rx, ry, rs, contrast;
          if (!Refine(dog, S, xs[c], y, i, opt, &rx, &ry, &rs, &contrast)) continue;
          Detection d;
          d.octave = o;
          d.level = std::clamp(static_cast<int>(std::lround(rs)), 1, S);
          d.x = rx;
          d.y = ry;
          d.sigma = static_cast<float>(sigma0 * std::pow(2.0, rs / S));
          d.response = contrast;
          detections.push_back(d);
        }
      }
    }
    octave_index.push_back(opt.first_octave + o);
  }

  // Budget over detections (orientations come on top; trimmed again below).
  {
    std::vector<float> x(detections.size()), y(detections.size()), r(detections.size());
    for (size_t i = 0; i < detections.size(); ++i) {
      const float f = std::ldexp(1.f, octave_index[detections[i].octave]);
      x[i] = detections[i].x * f;
      y[i] = detections[i].y * f;
      r[i] = detections[i].response;
    }
    const std::vector<int> keep = SelectSpread(x, y, r, gray.width, gray.height, opt.max_features);
    std::vector<Detection> selected;
    selected.reserve(keep.size());
    for (int i : keep) selected.push_back(detections[i]);
    detections = std::move(selected);
  }
  std::stable_sort(detections.begin(), detections.end(),
                   [](const Detection& a, const Detection& b) {
                     return a.octave != b.octave ? a.octave < b.octave : a.level < b.level;
                   });

  // Orientations and descriptors, one (octave, level) gradient map at a time.
  const int max_ori = opt.upright ? 1 : opt.max_orientations;
  std::vector<Keypoint> keypoints;
  std::vector<float> hists;  // 128 per keypoint
  keypoints.reserve(detections.size() * 2);
  hists.reserve(detections.size() * 2 * 128);
  GradientMaps& grad = scratch.grad;
  size_t begin = 0;
  while (begin < detections.size()) {
    size_t end = begin;
    while (end < detections.size() && detections[end].octave == detections[begin].octave &&
           detections[end].level == detections[begin].level) {
      ++end;
    }
    const Detection& first = detections[begin];
    ComputeGradients(pyr[first.octave][first.level], kern, &grad);
    const GradientView view = grad.View();
    const float f = std::ldexp(1.f, octave_index[first.octave]);
    // Orientations first (serial, cheap), then descriptors (parallel when asked).
    const size_t first_kp = keypoints.size();
    for (size_t d = begin; d < end; ++d) {
      const Detection& det = detections[d];
      float angles[4] = {0.f, 0.f, 0.f, 0.f};
      int n = 1;
      if (!opt.upright)
        n = ComputeOrientations(kern, view, det.x, det.y, det.sigma, max_ori, angles);
      for (int a = 0; a < n; ++a) {
        Keypoint kp;
        kp.x = det.x * f + 0.5f;
        kp.y = det.y * f + 0.5f;
        kp.scale = det.sigma * f;
        kp.orientation = angles[a];
        kp.response = det.response;
        keypoints.push_back(kp);
      }
    }
    hists.resize(keypoints.size() * 128);
    auto describe = [&](int64_t i0, int64_t i1) {
      for (int64_t i = i0; i < i1; ++i) {
        const Keypoint& kp = keypoints[i];
        kern.descriptor_hist(view, (kp.x - 0.5f) / f, (kp.y - 0.5f) / f, kp.scale / f,
                             kp.orientation, hists.data() + i * 128);
      }
    };
    if (threads > 1) {
      ParallelForRange(first_kp, keypoints.size(), 64, describe, threads);
    } else {
      describe(first_kp, keypoints.size());
    }
    begin = end;
  }

  result.keypoints = std::move(keypoints);
  const int n = static_cast<int>(result.keypoints.size());
  result.descriptors.resize(n, 128);
  for (int i = 0; i < n; ++i) {
    kern.finalize_descriptor(hists.data() + static_cast<size_t>(i) * 128, opt.root_sift,
                             result.descriptors.data() + static_cast<size_t>(i) * 128);
  }
  ApplyBudget(opt.max_features, &result);
  return result;
}

}  // namespace mvr::features_internal
