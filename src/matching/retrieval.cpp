#include "mvr/matching/retrieval.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "matching/bruteforce_kernels.h"
#include "mvr/core/error.h"
#include "mvr/core/parallel.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

// Nearest centroid of every row of `d` (exact, on the brute-force kernels), in parallel chunks.
std::vector<int> NearestWord(const FeatureDescriptors& d, const FeatureDescriptors& centroids) {
  const int n = static_cast<int>(d.rows());
  std::vector<int> out(n, -1);
  if (n == 0 || centroids.rows() == 0) return out;
  const int dim = static_cast<int>(d.cols());
  ParallelForRange(0, n, 1024, [&](int64_t b, int64_t e) {
    internal::NearestTwo<int32_t> rows, cols;
    internal::NearestTwoU8(d.data() + b * dim, static_cast<int>(e - b), centroids.data(),
                           static_cast<int>(centroids.rows()), dim, internal::BestKernelIsa(),
                           &rows, &cols);
    for (int64_t i = b; i < e; ++i) out[i] = rows.idx[i - b];
  });
  return out;
}

}  // namespace

void RetrievalOptions::Check() const {
  MVR_CHECK_OPTION(num_words >= 0, "retrieval.num_words", "must be >= 0 (0 = automatic)");
  MVR_CHECK_OPTION(max_training_descriptors >= 1, "retrieval.max_training_descriptors",
                   "must be >= 1");
  MVR_CHECK_OPTION(kmeans_iterations >= 1, "retrieval.kmeans_iterations", "must be >= 1");
  MVR_CHECK_OPTION(num_neighbors >= 1, "retrieval.num_neighbors", "must be >= 1");
}

VisualVocabulary VisualVocabulary::Build(const std::vector<const FeatureDescriptors*>& sets,
                                         const RetrievalOptions& options) {
  options.Check();
  Rng rng(options.random_seed);
  int dim = 0;
  size_t total = 0, first = 0;
  for (size_t i = 0; i < sets.size(); ++i) {
    const FeatureDescriptors* s = sets[i];
    if (s->rows() == 0) continue;
    // Descriptors come from files: sets of different lengths (features of different detectors)
    // are bad input, not a bug.
    if (dim != 0 && s->cols() != dim) {
      throw InputError("", 0, "descriptors",
                       "descriptor lengths differ between images: image " + std::to_string(i) +
                           " has " + std::to_string(s->cols()) + ", image " +
                           std::to_string(first) + " has " + std::to_string(dim) +
                           " (features of different detectors?)");
    }
    if (dim == 0) first = i;
    dim = static_cast<int>(s->cols());
    total += s->rows();
  }
  VisualVocabulary vocab;
  if (total == 0) return vocab;
  // An even sample over the images.
  const double keep = std::min(1.0, double(options.max_training_descriptors) / double(total));
  std::vector<const uint8_t*> rows;
  for (const FeatureDescriptors* s : sets) {
    const int n = static_cast<int>(s->rows());
    const int k = static_cast<int>(std::ceil(keep * n));
    std::vector<int> idx;
    rng.SampleIndices(n, std::min(n, k), &idx);
    std::sort(idx.begin(), idx.end());
    for (int i : idx) rows.push_back(s->data() + static_cast<size_t>(i) * dim);
  }
  const int n = static_cast<int>(rows.size());
  FeatureDescriptors sample(n, dim);
  for (int i = 0; i < n; ++i) std::copy_n(rows[i], dim, sample.data() + size_t(i) * dim);
  int k = options.num_words > 0 ? options.num_words : std::clamp(n / 60, 64, 4096);
  k = std::min(k, n);

  std::vector<int> init;
  rng.SampleIndices(n, k, &init);
  FeatureDescriptors centroids(k, dim);
  for (int c = 0; c < k; ++c) centroids.row(c) = sample.row(init[c]);
  std::vector<int> assignment(n, -1);
  Eigen::MatrixXd sums(k, dim);
  std::vector<int> counts(k);
  for (int iter = 0; iter < options.kmeans_iterations; ++iter) {
    const std::vector<int> next = NearestWord(sample, centroids);
    const bool converged = next == assignment;
    assignment = next;
    if (converged) break;
    sums.setZero();
    std::fill(counts.begin(), counts.end(), 0);
    for (int i = 0; i < n; ++i) {
      sums.row(assignment[i]) += sample.row(i).cast<double>();
      ++counts[assignment[i]];
    }
    for (int c = 0; c < k; ++c) {
      if (counts[c] == 0) {
        centroids.row(c) = sample.row(rng.UniformInt(0, n - 1));  // re-seed an empty word
        continue;
      }
      for (int d = 0; d < dim; ++d) {
        centroids(c, d) = static_cast<uint8_t>(std::lround(sums(c, d) / counts[c]));
      }
    }
  }
  vocab.centroids_ = std::move(centroids);
  return vocab;
}

std::vector<int> VisualVocabulary::Assign(const FeatureDescriptors& descriptors) const {
  return NearestWord(descriptors, centroids_);
}

RetrievalResult RetrieveSimilarImages(const std::vector<const FeatureDescriptors*>& sets,
                                      const RetrievalOptions& options) {
  options.Check();
  RetrievalResult result;
  const int num_images = static_cast<int>(sets.size());
  result.neighbors.resize(num_images);
  if (num_images < 2) return result;
  const VisualVocabulary vocab = VisualVocabulary::Build(sets, options);
  const int k = vocab.num_words();
  result.num_words = k;
  if (k == 0) return result;

  // Bag of words per image (sparse, sorted by word), document frequencies.
  std::vector<std::vector<std::pair<int, double>>> bags(num_images);
  std::vector<int> df(k, 0);
  for (int i = 0; i < num_images; ++i) {
    std::vector<int> words = vocab.Assign(*sets[i]);
    std::sort(words.begin(), words.end());
    for (size_t a = 0; a < words.size();) {
      size_t b = a;
      while (b < words.size() && words[b] == words[a]) ++b;
      bags[i].emplace_back(words[a], static_cast<double>(b - a) / words.size());
      ++df[words[a]];
      a = b;
    }
  }
  // TF-IDF weights, unit length; inverted file.
  std::vector<std::vector<std::pair<int, double>>> postings(k);
  for (int i = 0; i < num_images; ++i) {
    double norm2 = 0;
    for (auto& [w, v] : bags[i]) {
      v *= std::log(static_cast<double>(num_images) / df[w]);
      norm2 += v * v;
    }
    const double inv = norm2 > 0 ? 1.0 / std::sqrt(norm2) : 0.0;
    for (auto& [w, v] : bags[i]) {
      v *= inv;
      if (v > 0) postings[w].emplace_back(i, v);
    }
  }
  ParallelFor(0, num_images, [&](int64_t i) {
    std::vector<double> score(num_images, 0.0);
    for (const auto& [w, v] : bags[i]) {
      for (const auto& [j, u] : postings[w]) score[j] += v * u;
    }
    std::vector<int> order;
    for (int j = 0; j < num_images; ++j)
      if (j != i && score[j] > 0) order.push_back(j);
    const size_t keep = std::min<size_t>(order.size(), options.num_neighbors);
    std::partial_sort(order.begin(), order.begin() + keep, order.end(), [&](int a, int b) {
      return score[a] != score[b] ? score[a] > score[b] : a < b;
    });
    for (size_t r = 0; r < keep; ++r) result.neighbors[i].push_back({order[r], score[order[r]]});
  });
  return result;
}

}  // namespace mvr
