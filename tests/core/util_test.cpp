#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <set>

#include "mvr/core/error.h"
#include "mvr/core/hash.h"
#include "mvr/core/parallel.h"
#include "mvr/core/progress.h"
#include "mvr/core/random.h"
#include "mvr/core/string_util.h"

namespace mvr {
namespace {

TEST(StringUtil, StrictNumberParsing) {
  double d;
  int64_t i;
  uint64_t u;
  EXPECT_TRUE(ParseDouble("1.5e-3", &d));
  EXPECT_EQ(d, 1.5e-3);
  EXPECT_FALSE(ParseDouble("1.5x", &d));
  EXPECT_FALSE(ParseDouble("", &d));
  EXPECT_TRUE(ParseInt64("-42", &i));
  EXPECT_EQ(i, -42);
  EXPECT_FALSE(ParseInt64("4.2", &i));
  EXPECT_FALSE(ParseUint64("-1", &u));
  EXPECT_TRUE(ParseUint64("18446744073709551615", &u));
}

TEST(StringUtil, FormatDoubleRoundTripsExactly) {
  Rng rng(1);
  for (int k = 0; k < 1000; ++k) {
    const double v = rng.Normal() * std::pow(10.0, rng.UniformInt(-30, 30));
    double back;
    ASSERT_TRUE(ParseDouble(FormatDouble(v), &back));
    ASSERT_EQ(back, v);
  }
}

TEST(StringUtil, SplitAndTrim) {
  EXPECT_EQ(Split("a, b,,c", ", "), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(Split("a,,b", ",", false), (std::vector<std::string>{"a", "", "b"}));
  EXPECT_EQ(Trim("  x y \t"), "x y");
}

TEST(Rng, SameSeedSameSequence) {
  Rng a(42), b(42), c(43);
  std::vector<int> sa, sb, sc;
  a.SampleIndices(100, 8, &sa);
  b.SampleIndices(100, 8, &sb);
  c.SampleIndices(100, 8, &sc);
  EXPECT_EQ(sa, sb);
  EXPECT_NE(sa, sc);
  EXPECT_EQ(std::set<int>(sa.begin(), sa.end()).size(), 8u);
  std::vector<int> all;
  a.SampleIndices(5, 5, &all);
  EXPECT_EQ(std::set<int>(all.begin(), all.end()), (std::set<int>{0, 1, 2, 3, 4}));
}

TEST(SortedSample, BoundedDistinctAscendingAndSeeded) {
  EXPECT_EQ(SortedSample(4, 10, 1), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_TRUE(SortedSample(0, 10, 1).empty());
  EXPECT_TRUE(SortedSample(10, 0, 1).empty());
  for (const int n : {201, 6000}) {
    const std::vector<int> s = SortedSample(n, 200, 7);
    ASSERT_EQ(s.size(), 200u);
    EXPECT_TRUE(std::is_sorted(s.begin(), s.end()));
    EXPECT_EQ(std::set<int>(s.begin(), s.end()).size(), 200u);
    EXPECT_GE(s.front(), 0);
    EXPECT_LT(s.back(), n);
    EXPECT_EQ(SortedSample(n, 200, 7), s);
    EXPECT_NE(SortedSample(n, 200, 8), s);
  }
  // Spread over the whole range, not its start: the sample of 6,000 reaches past 5,000.
  EXPECT_GT(SortedSample(6000, 200, 7).back(), 5000);
}

TEST(Hasher, DistinguishesFieldBoundaries) {
  EXPECT_NE(Hasher().Add("ab").Add("c").Digest(), Hasher().Add("a").Add("bc").Digest());
  EXPECT_EQ(Hasher().Add("abc").HexDigest(), Hasher().Add("abc").HexDigest());
  EXPECT_EQ(Hasher().Add("abc").HexDigest().size(), 16u);
}

// The stamps' content digest: the same for any split of the bytes into Add calls and for the
// file of those bytes; a flipped bit, one byte less or one zero byte more changes it.
TEST(ContentHasher, StreamsAndDetectsSmallChanges) {
  std::string data;
  for (int i = 0; i < 1000; ++i) data.push_back(static_cast<char>((i * 131 + 7) % 256));
  const uint64_t whole = ContentHasher().Add(data.data(), data.size()).Digest();
  for (size_t split : {size_t{0}, size_t{1}, size_t{31}, size_t{32}, size_t{33}, size_t{999}}) {
    ContentHasher h;
    h.Add(data.data(), split).Add(data.data() + split, data.size() - split);
    EXPECT_EQ(h.Digest(), whole) << split;
  }
  std::set<uint64_t> digests;
  for (size_t n = 0; n <= 70; ++n) digests.insert(ContentHasher().Add(data.data(), n).Digest());
  EXPECT_EQ(digests.size(), 71u);  // every length of a prefix differs
  std::string zero_more = data + '\0';
  EXPECT_NE(ContentHasher().Add(zero_more.data(), zero_more.size()).Digest(), whole);
  for (size_t at : {size_t{0}, size_t{500}, size_t{999}}) {
    std::string flipped = data;
    flipped[at] ^= 0x10;
    EXPECT_NE(ContentHasher().Add(flipped.data(), flipped.size()).Digest(), whole) << at;
  }
  const std::string path = ::testing::TempDir() + "/content_hash_test.bin";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fwrite(data.data(), 1, data.size(), f);
    std::fclose(f);
  }
  const FileDigest d = DigestFile(path);
  EXPECT_EQ(d.size, data.size());
  EXPECT_EQ(d.hash, whole);
  std::remove(path.c_str());
  EXPECT_THROW(DigestFile(path), InputError);
}

TEST(Parallel, VisitsEveryItemOnceAndPropagatesExceptions) {
  std::vector<std::atomic<int>> hits(1000);
  ParallelFor(
      0, 1000, [&](int64_t i) { hits[i]++; }, 2);
  for (auto& h : hits) EXPECT_EQ(h.load(), 1);
  std::atomic<int64_t> sum{0};
  ParallelForRange(
      0, 1000, 64,
      [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) sum += i;
      },
      2);
  EXPECT_EQ(sum.load(), 999 * 1000 / 2);
  EXPECT_THROW(ParallelFor(
                   0, 10,
                   [](int64_t i) {
                     if (i == 5) throw Error("boom");
                   },
                   2),
               Error);
}

TEST(Parallel, ThreadCountsBeyondTheMachineAreCapped) {
  const int all = ResolveNumThreads(0);
  EXPECT_GE(all, 1);
  EXPECT_EQ(ResolveNumThreads(100000), all);
  EXPECT_EQ(ResolveNumThreads(1), 1);
  std::atomic<int> n{0};
  ParallelFor(
      0, 100, [&](int64_t) { ++n; }, 100000);
  EXPECT_EQ(n.load(), 100);
}

TEST(Progress, CountsFromManyThreads) {
  Progress progress("test", 500);
  ParallelFor(
      0, 500, [&](int64_t) { progress.Advance(); }, 2);
  EXPECT_EQ(progress.count(), 500u);
  progress.Done();
}

TEST(Errors, InputErrorNamesFileLineAndField) {
  const InputError e("a/cameras.txt", 7, "PARAMS", "bad value");
  EXPECT_STREQ(e.what(), "a/cameras.txt:7: PARAMS: bad value");
  EXPECT_EQ(e.line(), 7);
  const OptionError o("max_features", "must be > 0");
  EXPECT_STREQ(o.what(), "option max_features: must be > 0");
  const OptionError f("c.json", "features.max_features", "must be > 0");
  EXPECT_STREQ(f.what(), "c.json: option features.max_features: must be > 0");
  EXPECT_EQ(f.file(), "c.json");
  EXPECT_EQ(f.message(), "must be > 0");
  try {
    MVR_CHECK(1 == 2);
    FAIL();
  } catch (const InternalError& ie) {
    EXPECT_NE(std::string(ie.what()).find("1 == 2"), std::string::npos);
  }
}

}  // namespace
}  // namespace mvr
