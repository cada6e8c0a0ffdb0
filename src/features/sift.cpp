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
  float peak = 0;      // |DoG| of the candidate sample (before refinement)
};

// Refines an extremum at (x, y) in DoG level i by a quadratic fit in (x, y, s); false if it moves
// off, does not converge, or fails the contrast or edge test. As VLFeat (COLMAP's SIFT) does, the
// sample moves by one pixel in x or y while the fitted offset there exceeds 0.6, but never in
// scale (moving in scale too let points drift to a neighbouring level's fit: on the orbit scene
// repeatability 0.682 against 0.695 this way).
bool Refine(const std::vector<FloatImage>& dog, int num_levels, int x, int y, int i,
            double peak_threshold, double edge_threshold, float* rx, float* ry, float* rs,
            float* contrast) {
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
  if (!(std::abs(c) >= peak_threshold)) return false;
  const float dxx = hess(0, 0), dyy = hess(1, 1), dxy = hess(0, 1);
  const float tr = dxx + dyy, det = dxx * dyy - dxy * dxy;
  const float r = static_cast<float>(edge_threshold);
  if (!(det > 0.f) || !(tr * tr * r < (r + 1.f) * (r + 1.f) * det)) return false;
  *rx = x + delta[0];
  *ry = y + delta[1];
  *rs = i + delta[2];
  *contrast = std::abs(c);
  return true;
}

// Buffers reused across calls on the same thread (no allocation or page faults per image).
struct Scratch {
  FloatImage input, base;
  std::vector<FloatImage> dog;
  std::vector<std::vector<FloatImage>> pyr;  // [octave][Gaussian level 0..S+2]
  std::vector<int> xs;
  GradientMaps grad;
};

// The scale space of one image and its DoG extrema.
struct ScaleSpaceExtrema {
  std::vector<Detection> detections;  // by octave, DoG level, row, column
  std::vector<int> octave_index;      // first_octave + o for each octave built
};

// Builds the Gaussian scale space of gray into scratch->pyr and returns the DoG extrema whose
// sample has |DoG| >= pre_threshold and that Refine keeps at peak_threshold.
ScaleSpaceExtrema DetectExtrema(const BitmapU8& gray, const FeatureOptions& opt,
                                const Kernels& kern, double peak_threshold, float pre_threshold,
                                Scratch* scratch) {
  const int S = opt.octave_resolution;
  const double k = std::pow(2.0, 1.0 / S);
  const double sigma0 = opt.sigma;
  const int threads = std::max(1, opt.num_threads);
  const int num_octaves = opt.num_octaves > 0
                              ? opt.num_octaves
                              : DefaultNumOctaves(gray.width, gray.height, opt.first_octave);
  double cur_sigma = opt.input_sigma;
  FloatImage* base = &scratch->base;
  if (opt.first_octave < 0) {
    ToFloat(gray, &scratch->input);
    Upsample2(scratch->input, &scratch->base);
    cur_sigma *= 2.0;
  } else {
    ToFloat(gray, &scratch->base);
  }
  // Incremental blurs: level j from level j-1.
  std::vector<std::vector<float>> inc_kernels(S + 3);
  std::vector<int> inc_radius(S + 3, 0);
  for (int j = 1; j < S + 3; ++j) {
    const double s_prev = sigma0 * std::pow(k, j - 1);
    const double s_inc = s_prev * std::sqrt(k * k - 1.0);
    inc_kernels[j] = GaussianKernel(s_inc, &inc_radius[j]);
  }

  ScaleSpaceExtrema out;
  std::vector<std::vector<FloatImage>>& pyr = scratch->pyr;
  std::vector<FloatImage>& dog = scratch->dog;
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
    std::vector<int>& xs = scratch->xs;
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
          if (!Refine(dog, S, xs[c], y, i, peak_threshold, opt.edge_threshold, &rx, &ry, &rs,
                      &contrast)) {
            continue;
          }
          Detection d;
          d.octave = o;
          d.level = std::clamp(static_cast<int>(std::lround(rs)), 1, S);
          d.x = rx;
          d.y = ry;
          d.sigma = static_cast<float>(sigma0 * std::pow(2.0, rs / S));
          d.response = contrast;
          d.peak = std::abs(dog[i](xs[c], y));
          out.detections.push_back(d);
        }
      }
    }
    out.octave_index.push_back(opt.first_octave + o);
  }
  return out;
}

bool ByLevel(const Detection& a, const Detection& b) {
  return a.octave != b.octave ? a.octave < b.octave : a.level < b.level;
}

// The detections (indices into e.detections) that extracting at peak_threshold gives: those
// passing its candidate test (|v| >= pre_threshold: the extremum test is v >= thr or v <= -thr,
// the same in floats) and its contrast test, then the budget over detections (orientations come
// on top; trimmed again at the end), sorted by (octave, level) for the gradient maps.
std::vector<int> KeptAtThreshold(const ScaleSpaceExtrema& e, double peak_threshold,
                                 float pre_threshold, int width, int height, int max_features) {
  std::vector<int> passing;
  passing.reserve(e.detections.size());
  for (size_t i = 0; i < e.detections.size(); ++i) {
    const Detection& d = e.detections[i];
    if (d.peak >= pre_threshold && d.response >= peak_threshold) {
      passing.push_back(static_cast<int>(i));
    }
  }
  std::vector<float> x(passing.size()), y(passing.size()), r(passing.size());
  for (size_t i = 0; i < passing.size(); ++i) {
    const Detection& d = e.detections[passing[i]];
    const float f = std::ldexp(1.f, e.octave_index[d.octave]);
    x[i] = d.x * f;
    y[i] = d.y * f;
    r[i] = d.response;
  }
  const std::vector<int> keep = SelectSpread(x, y, r, width, height, max_features);
  std::vector<int> kept;
  kept.reserve(keep.size());
  for (int i : keep) kept.push_back(passing[i]);
  std::stable_sort(kept.begin(), kept.end(),
                   [&](int a, int b) { return ByLevel(e.detections[a], e.detections[b]); });
  return kept;
}

// Orientations (computed once per detection) and descriptors of the detections of a scale space.
class Describer {
 public:
  Describer(const ScaleSpaceExtrema& e, const FeatureOptions& opt, const Kernels& kern,
            Scratch* scratch)
      : e_(e), opt_(opt), kern_(kern), scratch_(*scratch), orientations_(e.detections.size()) {}

  // Keypoints (one per orientation) and raw descriptor histograms (128 per keypoint) of the
  // detections `order` (sorted by octave and level), one (octave, level) gradient map at a
  // time; the orientations of `orient_also` (sorted the same way) come from the same maps. A map
  // is computed only for a level with detections to describe or orient.
  void Describe(const std::vector<int>& order, const std::vector<int>& orient_also,
                std::vector<Keypoint>* keypoints, std::vector<float>* hists) {
    const int S = opt_.octave_resolution;
    const int threads = std::max(1, opt_.num_threads);
    keypoints->clear();
    hists->clear();
    keypoints->reserve(order.size() * 2);
    hists->reserve(order.size() * 2 * 128);
    size_t begin = 0, also = 0;
    for (int o = 0; o < static_cast<int>(e_.octave_index.size()); ++o) {
      for (int level = 1; level <= S; ++level) {
        auto in_group = [&](int d) {
          return e_.detections[d].octave == o && e_.detections[d].level == level;
        };
        size_t end = begin;
        while (end < order.size() && in_group(order[end])) ++end;
        size_t also_end = also;
        bool need_also = false;
        while (also_end < orient_also.size() && in_group(orient_also[also_end])) {
          need_also = need_also || orientations_[orient_also[also_end]].n < 0;
          ++also_end;
        }
        if (end == begin && !need_also) {
          also = also_end;
          continue;
        }
        ComputeGradients(scratch_.pyr[o][level], kern_, &scratch_.grad);
        const GradientView view = scratch_.grad.View();
        const float f = std::ldexp(1.f, e_.octave_index[o]);
        for (; also < also_end; ++also) Orient(orient_also[also], view);
        // Orientations first (serial, cheap), then descriptors (parallel when asked).
        const size_t first_kp = keypoints->size();
        for (size_t i = begin; i < end; ++i) {
          const int d = order[i];
          Orient(d, view);
          const Detection& det = e_.detections[d];
          for (int a = 0; a < orientations_[d].n; ++a) {
            Keypoint kp;
            kp.x = det.x * f + 0.5f;
            kp.y = det.y * f + 0.5f;
            kp.scale = det.sigma * f;
            kp.orientation = orientations_[d].angles[a];
            kp.response = det.response;
            keypoints->push_back(kp);
          }
        }
        hists->resize(keypoints->size() * 128);
        auto describe_range = [&](int64_t i0, int64_t i1) {
          for (int64_t i = i0; i < i1; ++i) {
            const Keypoint& kp = (*keypoints)[i];
            kern_.descriptor_hist(view, (kp.x - 0.5f) / f, (kp.y - 0.5f) / f, kp.scale / f,
                                  kp.orientation, hists->data() + i * 128);
          }
        };
        if (threads > 1) {
          ParallelForRange(first_kp, keypoints->size(), 64, describe_range, threads);
        } else {
          describe_range(first_kp, keypoints->size());
        }
        begin = end;
      }
    }
  }

  // The keypoints the detections give after the budget; their orientations must be known.
  int64_t NumKeypoints(const std::vector<int>& detections) const {
    int64_t n = 0;
    for (int d : detections) n += orientations_[d].n;
    return opt_.max_features > 0 ? std::min<int64_t>(n, opt_.max_features) : n;
  }

 private:
  struct Orientations {
    int n = -1;  // < 0: not computed yet
    float angles[4] = {0.f, 0.f, 0.f, 0.f};
  };

  void Orient(int d, const GradientView& view) {
    Orientations& a = orientations_[d];
    if (a.n >= 0) return;
    const Detection& det = e_.detections[d];
    a.n = opt_.upright ? 1
                       : ComputeOrientations(kern_, view, det.x, det.y, det.sigma,
                                             opt_.max_orientations, a.angles);
  }

  const ScaleSpaceExtrema& e_;
  const FeatureOptions& opt_;
  const Kernels& kern_;
  Scratch& scratch_;
  std::vector<Orientations> orientations_;
};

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

  // The peak thresholds ExtractFeatures tries, highest first: the options' one and, for an image
  // with fewer than min_features keypoints, each half of the one before. The extrema are searched
  // and refined once, at the lowest: a threshold enters only the candidate test (|DoG| of the
  // sample >= 0.8 of it) and the contrast test at the end of Refine, so the detections of a
  // higher threshold are those of the lowest that pass its two tests, in the same order.
  const int num_thresholds = 1 + (opt.min_features > 0 ? opt.max_peak_threshold_halvings : 0);
  std::vector<double> thresholds(num_thresholds, opt.peak_threshold);
  std::vector<float> pre_thresholds(num_thresholds);
  for (int t = 0; t < num_thresholds; ++t) {
    if (t > 0) thresholds[t] = thresholds[t - 1] * 0.5;
    pre_thresholds[t] = static_cast<float>(0.8 * thresholds[t]);
  }
  thread_local Scratch scratch;
  const ScaleSpaceExtrema extrema =
      DetectExtrema(gray, opt, kern, thresholds.back(), pre_thresholds.back(), &scratch);
  std::vector<std::vector<int>> kept(num_thresholds);
  std::vector<char> kept_done(num_thresholds, 0);
  auto kept_at = [&](int t) -> const std::vector<int>& {
    if (!kept_done[t]) {
      kept[t] = KeptAtThreshold(extrema, thresholds[t], pre_thresholds[t], gray.width, gray.height,
                                opt.max_features);
      kept_done[t] = 1;
    }
    return kept[t];
  };
  auto capped = [&](int64_t n) {
    return opt.max_features > 0 ? std::min<int64_t>(n, opt.max_features) : n;
  };

  // The first threshold that may reach min_features: a detection gives at most max_ori
  // keypoints, so thresholds whose bound stays below it are passed over without orientations.
  const int max_ori = opt.upright ? 1 : opt.max_orientations;
  const int last = num_thresholds - 1;
  int chosen = 0;
  while (chosen < last &&
         capped(static_cast<int64_t>(max_ori) * kept_at(chosen).size()) < opt.min_features) {
    ++chosen;
  }
  Describer describer(extrema, opt, kern, &scratch);
  std::vector<Keypoint> keypoints;
  std::vector<float> hists;  // 128 per keypoint
  bool done = false;
  if (chosen == last) {
    describer.Describe(kept_at(last), {}, &keypoints, &hists);
    done = true;
  } else if (capped(static_cast<int64_t>(kept_at(chosen).size())) >= opt.min_features) {
    // Enough detections at one orientation each: most likely this threshold is the one, so it is
    // described at once (one pass, as without min_features).
    describer.Describe(kept_at(chosen), {}, &keypoints, &hists);
    done = describer.NumKeypoints(kept_at(chosen)) >= opt.min_features;
  }
  if (!done) {
    // The orientations of every detection the remaining thresholds keep, from one pass over the
    // gradient maps, decide the threshold; a second pass describes its keypoints only.
    std::vector<char> mark(extrema.detections.size(), 0);
    for (int t = chosen; t <= last; ++t) {
      for (int d : kept_at(t)) mark[d] = 1;
    }
    std::vector<int> to_orient;
    for (size_t d = 0; d < mark.size(); ++d) {
      if (mark[d]) to_orient.push_back(static_cast<int>(d));
    }
    std::stable_sort(to_orient.begin(), to_orient.end(), [&](int a, int b) {
      return ByLevel(extrema.detections[a], extrema.detections[b]);
    });
    describer.Describe({}, to_orient, &keypoints, &hists);
    while (chosen < last && describer.NumKeypoints(kept_at(chosen)) < opt.min_features) ++chosen;
    describer.Describe(kept_at(chosen), {}, &keypoints, &hists);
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
