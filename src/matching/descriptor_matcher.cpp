#include "mvr/matching/descriptor_matcher.h"

#include <flann/flann.hpp>

#include <algorithm>
#include <climits>
#include <cmath>

#include "matching/bruteforce_kernels.h"
#include "mvr/core/error.h"

namespace mvr {
namespace {

using internal::NearestTwo;

template <typename T>
bool PassRatio(T d1, T d2, double max_ratio) {
  if (max_ratio >= 1.0 || d2 == std::numeric_limits<T>::max()) return true;
  return static_cast<double>(d1) < max_ratio * max_ratio * static_cast<double>(d2);
}

template <typename Row>
double Norm(const Row& row) {
  return row.template cast<double>().norm();
}

// Applies the ratio test, the maximum distance and the mutual check to the nearest two of both
// directions.
template <typename T, typename Desc>
FeatureMatches SelectMatches(const NearestTwo<T>& rows, const NearestTwo<T>& cols, const Desc& d1,
                             const Desc& d2, const MatcherOptions& o) {
  FeatureMatches matches;
  const int n1 = static_cast<int>(rows.idx.size());
  const bool check_distance = o.max_distance < 2.0;
  const double max_d2 = o.max_distance * o.max_distance;
  for (int i = 0; i < n1; ++i) {
    const int j = rows.idx[i];
    if (j < 0) continue;
    if (!PassRatio(rows.d1[i], rows.d2[i], o.max_ratio)) continue;
    if (o.cross_check) {
      if (cols.idx[j] != i || !PassRatio(cols.d1[j], cols.d2[j], o.max_ratio)) continue;
    }
    if (check_distance) {
      const double na = Norm(d1.row(i)), nb = Norm(d2.row(j));
      if (!(na > 0 && nb > 0)) continue;
      if (static_cast<double>(rows.d1[i]) > max_d2 * na * nb) continue;
    }
    matches.push_back({static_cast<point2D_t>(i), static_cast<point2D_t>(j)});
  }
  return matches;
}

}  // namespace

const char* MatcherTypeName(MatcherType type) {
  switch (type) {
    case MatcherType::kAuto:
      return "auto";
    case MatcherType::kBruteForce:
      return "bruteforce";
    case MatcherType::kFlann:
      return "flann";
  }
  return "unknown";
}

bool ParseMatcherType(const std::string& name, MatcherType* type) {
  for (MatcherType t : {MatcherType::kAuto, MatcherType::kBruteForce, MatcherType::kFlann}) {
    if (name == MatcherTypeName(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

void MatcherOptions::Check() const {
  MVR_CHECK_OPTION(max_ratio > 0 && max_ratio <= 1, "matcher.max_ratio", "must be in (0, 1]");
  MVR_CHECK_OPTION(max_distance > 0, "matcher.max_distance", "must be > 0");
  MVR_CHECK_OPTION(flann_min_product >= 0, "matcher.flann_min_product", "must be >= 0");
  MVR_CHECK_OPTION(flann_num_trees >= 1 && flann_num_trees <= 64, "matcher.flann_num_trees",
                   "must be in [1, 64]");
  MVR_CHECK_OPTION(flann_num_checks >= 1, "matcher.flann_num_checks", "must be >= 1");
}

MatcherType ResolveMatcherType(const MatcherOptions& options, int n1, int n2) {
  if (options.type != MatcherType::kAuto) return options.type;
  return static_cast<double>(n1) * static_cast<double>(n2) > options.flann_min_product
             ? MatcherType::kFlann
             : MatcherType::kBruteForce;
}

std::string BruteForceKernelName() {
  return internal::KernelIsaName(internal::BestKernelIsa());
}

struct FlannDescriptorIndex::Impl {
  FeatureDescriptors data;  // FLANN keeps a pointer: the index owns its copy
  std::unique_ptr<flann::Index<flann::L2<unsigned char>>> index;
};

FlannDescriptorIndex::FlannDescriptorIndex(const FeatureDescriptors& descriptors,
                                           const MatcherOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->data = descriptors;
  if (impl_->data.rows() == 0 || impl_->data.cols() == 0) return;
  flann::Matrix<unsigned char> m(impl_->data.data(), impl_->data.rows(), impl_->data.cols());
  impl_->index = std::make_unique<flann::Index<flann::L2<unsigned char>>>(
      m, flann::KDTreeIndexParams(options.flann_num_trees));
  impl_->index->buildIndex();
}

FlannDescriptorIndex::~FlannDescriptorIndex() = default;

int FlannDescriptorIndex::size() const {
  return static_cast<int>(impl_->data.rows());
}
int FlannDescriptorIndex::dim() const {
  return static_cast<int>(impl_->data.cols());
}

void FlannDescriptorIndex::NearestTwo(const FeatureDescriptors& queries, int num_checks,
                                      int32_t* idx, int32_t* d1, int32_t* d2) const {
  const int nq = static_cast<int>(queries.rows());
  for (int i = 0; i < nq; ++i) {
    idx[i] = -1;
    d1[i] = d2[i] = INT32_MAX;
  }
  if (nq == 0 || !impl_->index) return;
  MVR_CHECK(queries.cols() == impl_->data.cols());
  const int knn = std::min(2, size());
  std::vector<int> indices(static_cast<size_t>(nq) * knn);
  std::vector<float> dists(static_cast<size_t>(nq) * knn);
  // FLANN takes non-const pointers but does not write the queries.
  flann::Matrix<unsigned char> q(const_cast<unsigned char*>(queries.data()), nq, queries.cols());
  flann::Matrix<int> mi(indices.data(), nq, knn);
  flann::Matrix<float> md(dists.data(), nq, knn);
  flann::SearchParams params(num_checks);
  params.cores = 1;
  impl_->index->knnSearch(q, mi, md, knn, params);
  for (int i = 0; i < nq; ++i) {
    const int j = indices[static_cast<size_t>(i) * knn];
    if (j < 0 || j >= size()) continue;
    idx[i] = j;
    // Squared L2 of uint8 vectors is an integer, exact in float up to 2^24.
    d1[i] = static_cast<int32_t>(std::lround(dists[static_cast<size_t>(i) * knn]));
    if (knn == 2 && indices[static_cast<size_t>(i) * knn + 1] >= 0) {
      d2[i] = static_cast<int32_t>(std::lround(dists[static_cast<size_t>(i) * knn + 1]));
    }
  }
}

FeatureMatches MatchDescriptors(const FeatureDescriptors& d1, const FeatureDescriptors& d2,
                                const MatcherOptions& options, const FlannDescriptorIndex* index1,
                                const FlannDescriptorIndex* index2, MatcherType* used) {
  options.Check();
  const int n1 = static_cast<int>(d1.rows()), n2 = static_cast<int>(d2.rows());
  const MatcherType type = ResolveMatcherType(options, n1, n2);
  if (used) *used = type;
  if (n1 == 0 || n2 == 0) return {};
  MVR_CHECK_MSG(d1.cols() == d2.cols(), "descriptor lengths differ between the two images");
  NearestTwo<int32_t> rows, cols;
  if (type == MatcherType::kFlann) {
    std::unique_ptr<FlannDescriptorIndex> own1, own2;
    if (!index2) index2 = (own2 = std::make_unique<FlannDescriptorIndex>(d2, options)).get();
    rows.Reset(n1);
    index2->NearestTwo(d1, options.flann_num_checks, rows.idx.data(), rows.d1.data(),
                       rows.d2.data());
    cols.Reset(n2);
    if (options.cross_check) {
      if (!index1) index1 = (own1 = std::make_unique<FlannDescriptorIndex>(d1, options)).get();
      index1->NearestTwo(d2, options.flann_num_checks, cols.idx.data(), cols.d1.data(),
                         cols.d2.data());
    }
  } else {
    internal::NearestTwoU8(d1.data(), n1, d2.data(), n2, static_cast<int>(d1.cols()),
                           internal::BestKernelIsa(), &rows, &cols);
  }
  return SelectMatches(rows, cols, d1, d2, options);
}

FeatureMatches MatchDescriptors(const FloatDescriptors& d1, const FloatDescriptors& d2,
                                const MatcherOptions& options) {
  options.Check();
  const int n1 = static_cast<int>(d1.rows()), n2 = static_cast<int>(d2.rows());
  if (n1 == 0 || n2 == 0) return {};
  MVR_CHECK_MSG(d1.cols() == d2.cols(), "descriptor lengths differ between the two images");
  NearestTwo<float> rows, cols;
  internal::NearestTwoF32(d1.data(), n1, d2.data(), n2, static_cast<int>(d1.cols()),
                          internal::BestKernelIsa(), &rows, &cols);
  return SelectMatches(rows, cols, d1, d2, options);
}

}  // namespace mvr
