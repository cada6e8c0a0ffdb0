#include "mvr/matching/descriptor_matcher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "matching/bruteforce_kernels.h"
#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

using internal::KernelIsa;
using internal::NearestTwo;

FeatureDescriptors RandomDescriptors(Rng* rng, int n, int dim, int max_value = 255) {
  FeatureDescriptors d(n, dim);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < dim; ++k) d(i, k) = static_cast<uint8_t>(rng->UniformInt(0, max_value));
  return d;
}

std::vector<KernelIsa> SupportedIsas() {
  std::vector<KernelIsa> isas = {KernelIsa::kScalar};
  if (CpuHasAvx2()) isas.push_back(KernelIsa::kAvx2);
  if (internal::BestKernelIsa() == KernelIsa::kAvx512Vnni) isas.push_back(KernelIsa::kAvx512Vnni);
  return isas;
}

template <typename T>
void ExpectSame(const NearestTwo<T>& a, const NearestTwo<T>& b, const std::string& what) {
  ASSERT_EQ(a.idx.size(), b.idx.size()) << what;
  for (size_t i = 0; i < a.idx.size(); ++i) {
    ASSERT_EQ(a.idx[i], b.idx[i]) << what << " at " << i;
    ASSERT_EQ(a.d1[i], b.d1[i]) << what << " at " << i;
    ASSERT_EQ(a.d2[i], b.d2[i]) << what << " at " << i;
  }
}

TEST(BruteForceKernels, AllInstructionSetsGiveIdenticalResults) {
  Rng rng(1);
  std::printf("best kernel: %s\n", BruteForceKernelName().c_str());
  const auto isas = SupportedIsas();
  for (int dim : {128, 64, 3, 130, 1}) {
    for (auto [n1, n2] : {std::pair{1, 1}, {1, 2}, {2, 1}, {7, 33}, {100, 257}, {65, 31}}) {
      for (int max_value : {255, 3}) {  // 3: many exact ties
        const FeatureDescriptors a = RandomDescriptors(&rng, n1, dim, max_value);
        const FeatureDescriptors b = RandomDescriptors(&rng, n2, dim, max_value);
        NearestTwo<int32_t> ref_rows, ref_cols;
        internal::NearestTwoU8(a.data(), n1, b.data(), n2, dim, KernelIsa::kScalar, &ref_rows,
                               &ref_cols);
        // The reference is the plain definition.
        for (int i = 0; i < n1; ++i) {
          std::vector<int> d(n2);
          for (int j = 0; j < n2; ++j)
            d[j] = (a.row(i).cast<int>() - b.row(j).cast<int>()).squaredNorm();
          const int best = static_cast<int>(std::min_element(d.begin(), d.end()) - d.begin());
          ASSERT_EQ(ref_rows.idx[i], best);
          ASSERT_EQ(ref_rows.d1[i], d[best]);
          std::sort(d.begin(), d.end());
          ASSERT_EQ(ref_rows.d2[i], n2 > 1 ? d[1] : INT32_MAX);
        }
        for (KernelIsa isa : isas) {
          NearestTwo<int32_t> rows, cols;
          internal::NearestTwoU8(a.data(), n1, b.data(), n2, dim, isa, &rows, &cols);
          const std::string what = std::string(internal::KernelIsaName(isa)) + " dim " +
                                   std::to_string(dim) + " " + std::to_string(n1) + "x" +
                                   std::to_string(n2);
          ExpectSame(ref_rows, rows, what + " rows");
          ExpectSame(ref_cols, cols, what + " cols");
        }
      }
    }
  }
}

TEST(BruteForceKernels, FloatKernelMatchesTheScalarReference) {
  Rng rng(2);
  for (int dim : {128, 5}) {
    for (auto [n1, n2] : {std::pair{1, 1}, {3, 70}, {129, 40}}) {
      // Integer-valued floats: every sum is exact, so the kernels must agree bit for bit.
      FloatDescriptors a = RandomDescriptors(&rng, n1, dim).cast<float>();
      FloatDescriptors b = RandomDescriptors(&rng, n2, dim).cast<float>();
      NearestTwo<float> r0, c0, r1, c1;
      internal::NearestTwoF32(a.data(), n1, b.data(), n2, dim, KernelIsa::kScalar, &r0, &c0);
      internal::NearestTwoF32(a.data(), n1, b.data(), n2, dim, KernelIsa::kAvx2, &r1, &c1);
      ExpectSame(r0, r1, "float rows");
      ExpectSame(c0, c1, "float cols");
    }
  }
}

// Image 2 holds noisy copies of some descriptors of image 1 (shuffled) plus distractors.
struct MatchProblem {
  FeatureDescriptors d1, d2;
  std::vector<int> truth;  // for each row of d1, its copy in d2 or -1
};

MatchProblem MakeMatchProblem(Rng* rng, int n, double share_copied, int noise, int distractors) {
  MatchProblem p;
  p.d1 = RandomDescriptors(rng, n, 128, 60);
  std::vector<int> copied;
  for (int i = 0; i < n; ++i)
    if (rng->Uniform() < share_copied) copied.push_back(i);
  const int n2 = static_cast<int>(copied.size()) + distractors;
  std::vector<int> slot(n2);
  std::iota(slot.begin(), slot.end(), 0);
  std::shuffle(slot.begin(), slot.end(), rng->engine());
  p.d2 = RandomDescriptors(rng, n2, 128, 60);
  p.truth.assign(n, -1);
  for (size_t c = 0; c < copied.size(); ++c) {
    const int i = copied[c], j = slot[c];
    p.truth[i] = j;
    for (int k = 0; k < 128; ++k) {
      p.d2(j, k) = static_cast<uint8_t>(
          std::clamp<int64_t>(p.d1(i, k) + rng->UniformInt(-noise, noise), 0, 255));
    }
  }
  return p;
}

TEST(DescriptorMatcher, RecoversNoisyCopiesAndRejectsDistractors) {
  Rng rng(3);
  const MatchProblem p = MakeMatchProblem(&rng, 1500, 0.6, 12, 800);
  MatcherOptions o;
  o.max_distance = 2.0;
  o.type = MatcherType::kBruteForce;
  const FeatureMatches m = MatchDescriptors(p.d1, p.d2, o);
  int correct = 0, copies = 0;
  for (int t : p.truth) copies += t >= 0;
  for (const FeatureMatch& x : m) correct += p.truth[x.idx1] == static_cast<int>(x.idx2);
  EXPECT_GT(correct, 0.98 * copies);
  EXPECT_GE(correct, static_cast<int>(m.size()) - 2);  // distractors do not pass the ratio test
  EXPECT_TRUE(std::is_sorted(m.begin(), m.end(), [](auto& a, auto& b) { return a.idx1 < b.idx1; }));
  // Mutual: no index of image 2 is used twice.
  std::vector<int> used(p.d2.rows(), 0);
  for (const FeatureMatch& x : m) EXPECT_EQ(used[x.idx2]++, 0);
}

TEST(DescriptorMatcher, RatioTestAndCrossCheckRemoveAmbiguousMatches) {
  // Row 0 of image 1 is equally close to rows 0 and 1 of image 2: no match. Row 1 matches row 2.
  FeatureDescriptors d1(2, 4), d2(3, 4);
  d1 << 10, 10, 10, 10, 100, 100, 100, 100;
  d2 << 12, 10, 10, 10, 8, 10, 10, 10, 101, 100, 100, 100;
  MatcherOptions o;
  o.max_distance = 2.0;
  FeatureMatches m = MatchDescriptors(d1, d2, o);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0], (FeatureMatch{1, 2}));
  // Without the ratio test, row 0 takes row 0 (the smaller index wins the tie).
  o.max_ratio = 1.0;
  m = MatchDescriptors(d1, d2, o);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], (FeatureMatch{0, 0}));
  // The cross check: image 2's row 0 and 1 both prefer row 0 of image 1; only row 0 is mutual.
  o.cross_check = false;
  EXPECT_EQ(MatchDescriptors(d1, d2, o).size(), 2u);
}

TEST(DescriptorMatcher, MaximumDistanceIsScaleFree) {
  FeatureDescriptors d1(1, 2), d2(1, 2);
  d1 << 100, 0;
  d2 << 0, 100;  // orthogonal: normalised distance sqrt(2)
  MatcherOptions o;
  o.max_distance = 1.4;
  EXPECT_TRUE(MatchDescriptors(d1, d2, o).empty());
  o.max_distance = 1.42;
  EXPECT_EQ(MatchDescriptors(d1, d2, o).size(), 1u);
  d1 << 10, 0;
  d2 << 0, 10;
  EXPECT_EQ(MatchDescriptors(d1, d2, o).size(), 1u);
}

TEST(DescriptorMatcher, FlannAgreesWithBruteForce) {
  Rng rng(4);
  const MatchProblem p = MakeMatchProblem(&rng, 3000, 0.5, 10, 1500);
  MatcherOptions o;
  o.max_distance = 2.0;
  o.type = MatcherType::kBruteForce;
  const FeatureMatches exact = MatchDescriptors(p.d1, p.d2, o);
  o.type = MatcherType::kFlann;
  MatcherType used;
  const FeatureMatches approx = MatchDescriptors(p.d1, p.d2, o, nullptr, nullptr, &used);
  EXPECT_EQ(used, MatcherType::kFlann);
  int common = 0;
  for (const FeatureMatch& m : approx) {
    common += std::binary_search(exact.begin(), exact.end(), m,
                                 [](auto& a, auto& b) { return a.idx1 < b.idx1; }) &&
              std::find(exact.begin(), exact.end(), m) != exact.end();
  }
  EXPECT_GT(common, 0.9 * exact.size()) << approx.size() << " vs " << exact.size();
  EXPECT_LE(approx.size(), exact.size() + exact.size() / 50);
}

TEST(DescriptorMatcher, FloatDescriptorsMatchLikeTheirUint8Copies) {
  Rng rng(5);
  const MatchProblem p = MakeMatchProblem(&rng, 500, 0.7, 8, 200);
  MatcherOptions o;
  o.type = MatcherType::kBruteForce;
  const FeatureMatches a = MatchDescriptors(p.d1, p.d2, o);
  const FeatureMatches b = MatchDescriptors(FloatDescriptors(p.d1.cast<float>()),
                                            FloatDescriptors(p.d2.cast<float>()), o);
  EXPECT_EQ(a, b);
}

TEST(DescriptorMatcher, EmptySetsAndOptions) {
  FeatureDescriptors empty(0, 128), one(1, 128);
  one.setConstant(7);
  EXPECT_TRUE(MatchDescriptors(empty, one, MatcherOptions()).empty());
  EXPECT_TRUE(MatchDescriptors(one, empty, MatcherOptions()).empty());
  EXPECT_EQ(MatchDescriptors(one, one, MatcherOptions()).size(), 1u);
  MatcherOptions bad;
  bad.max_ratio = 1.5;
  EXPECT_THROW(MatchDescriptors(one, one, bad), OptionError);
  MatcherType t;
  EXPECT_TRUE(ParseMatcherType("flann", &t));
  EXPECT_EQ(t, MatcherType::kFlann);
  EXPECT_FALSE(ParseMatcherType("nope", &t));
  MatcherOptions o;
  EXPECT_EQ(ResolveMatcherType(o, 2000, 2000), MatcherType::kBruteForce);
  EXPECT_EQ(ResolveMatcherType(o, 40000, 40000), MatcherType::kFlann);
}

}  // namespace
}  // namespace mvr
