// End to end on synthetic features with known correspondences: pair selection, matching,
// verification and classification.
#include "mvr/matching/matching.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "mvr/core/error.h"
#include "mvr/estimators/essential_matrix.h"
#include "mvr/io/feature_file.h"
#include "mvr/matching/pair_selection.h"
#include "mvr/matching/retrieval.h"
#include "mvr/matching/synthetic_features.h"
#include "mvr/synth/random_model.h"
#include "test_support.h"

namespace mvr {
namespace {

struct Scene {
  Reconstruction model;
  SyntheticFeatures features;
};

Scene MakeScene(int num_images, int num_points, uint64_t seed, double keypoint_noise = 0.5) {
  RandomModelOptions ro;
  ro.num_images = num_images;
  ro.num_points3D = num_points;
  ro.camera_model = CameraModelId::kSimplePinhole;
  ro.random_seed = seed;
  Scene s;
  s.model = SynthesizeRandomModel(ro);
  SyntheticFeatureOptions fo;
  fo.keypoint_noise_px = keypoint_noise;
  fo.random_seed = seed;
  s.features = SynthesizeFeatures(s.model, fo);
  return s;
}

struct Score {
  size_t correct = 0, wrong = 0, true_total = 0;
};

Score ScoreMatches(const Scene& s, const MatchSet& m) {
  Score sc;
  for (const ImagePairMatches& p : m.pairs) {
    const FeatureMatches truth = TrueMatches(s.features, p.image_id1 - 1, p.image_id2 - 1);
    sc.true_total += p.geometry.config == TwoViewConfig::kDegenerate ? 0 : truth.size();
    for (const FeatureMatch& x : p.geometry.inlier_matches) {
      const bool ok = std::find(truth.begin(), truth.end(), x) != truth.end();
      (ok ? sc.correct : sc.wrong)++;
    }
  }
  return sc;
}

TEST(Matching, ExhaustiveOnASyntheticRingIsPreciseAndFindsTheOverlappingPairs) {
  const Scene s = MakeScene(12, 1500, 1);
  MatchingOptions o;
  o.cameras = {s.model.GetCamera(1)};
  o.show_progress = false;
  MatchingSummary summary;
  const MatchSet m = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  std::printf("%s", summary.ToText().c_str());
  EXPECT_EQ(summary.num_pairs_failed, 0);
  EXPECT_EQ(m.pairs.size(), 66u);
  const Score sc = ScoreMatches(s, m);
  const double precision = double(sc.correct) / (sc.correct + sc.wrong);
  const double recall = double(sc.correct) / sc.true_total;
  std::printf("precision %.4f recall %.4f (%zu correct, %zu wrong)\n", precision, recall,
              sc.correct, sc.wrong);
  EXPECT_GT(precision, 0.99);
  EXPECT_GT(recall, 0.7);
  // Every pair with a good share of common points is verified, with a good relative pose.
  for (const ImagePairMatches& p : m.pairs) {
    const size_t common = TrueMatches(s.features, p.image_id1 - 1, p.image_id2 - 1).size();
    const Image& a = s.model.GetImage(p.image_id1);
    const Image& b = s.model.GetImage(p.image_id2);
    if (common >= 100) {
      EXPECT_EQ(p.geometry.config, TwoViewConfig::kCalibrated)
          << a.name << " " << b.name << " common " << common;
      // Against the oracle: the Sampson least-squares pose on the true correspondences.
      const Rigid3d truth = b.cam_from_world * a.cam_from_world.Inverse();
      const Camera& cam = s.model.GetCamera(1);
      std::vector<Eigen::Vector2d> n1, n2;
      for (const FeatureMatch& x : TrueMatches(s.features, p.image_id1 - 1, p.image_id2 - 1)) {
        const Keypoint& k1 = s.features.features[p.image_id1 - 1].keypoints[x.idx1];
        const Keypoint& k2 = s.features.features[p.image_id2 - 1].keypoints[x.idx2];
        n1.push_back(cam.CamFromImg(Eigen::Vector2d(k1.x, k1.y)));
        n2.push_back(cam.CamFromImg(Eigen::Vector2d(k2.x, k2.y)));
      }
      Rigid3d oracle(truth.rotation, truth.translation.normalized());
      ASSERT_TRUE(RefineRelativePose(n1, n2, &oracle, 50));
      EXPECT_LT(RotationDistanceDeg(p.geometry.cam2_from_cam1.rotation, truth.rotation),
                2.5 * RotationDistanceDeg(oracle.rotation, truth.rotation) + 0.15);
    }
    if (common == 0) {
      EXPECT_EQ(p.geometry.config, TwoViewConfig::kDegenerate);
    }
  }
}

TEST(Matching, GuidedMatchingKeepsThePrecisionAndRecallOfTheBruteForce) {
  const Scene s = MakeScene(10, 6000, 4);
  for (const bool calibrated : {true, false}) {
    MatchingOptions o;
    if (calibrated) o.cameras = {s.model.GetCamera(1)};
    o.show_progress = false;
    MatchingSummary full_summary, guided_summary;
    const MatchSet full = MatchFeatureSets(s.features.names, s.features.features, o, &full_summary);
    // The brute force's ratio, so that the counts compare (the default is stricter).
    o.guided_prescreen_features = 600;
    o.guided_max_ratio = o.matcher.max_ratio;
    ASSERT_GT(s.features.features[0].keypoints.size(), 1200u);
    const MatchSet guided =
        MatchFeatureSets(s.features.names, s.features.features, o, &guided_summary);
    std::printf("%s%s", full_summary.ToText().c_str(), guided_summary.ToText().c_str());
    EXPECT_EQ(guided_summary.num_pairs_prescreened, 45);
    EXPECT_GT(guided_summary.num_pairs_guided, 10);
    EXPECT_GT(guided_summary.num_pairs_prescreen_failed, 0);
    // The prescreen drops weak pairs (here those with fewer than ~250 common points).
    EXPECT_GE(guided_summary.num_pairs_verified * 10, full_summary.num_pairs_verified * 6);
    const Score a = ScoreMatches(s, full), b = ScoreMatches(s, guided);
    const double pa = double(a.correct) / (a.correct + a.wrong);
    const double pb = double(b.correct) / (b.correct + b.wrong);
    std::printf("%s: brute force %zu correct, %zu wrong; guided %zu correct, %zu wrong\n",
                calibrated ? "E" : "F", a.correct, a.wrong, b.correct, b.wrong);
    EXPECT_GT(pb, 0.99);
    EXPECT_GT(pb, pa - 0.005);
    EXPECT_GT(static_cast<double>(b.correct), 0.8 * static_cast<double>(a.correct));
    // With the global check, every putative guided match is one the brute force makes too.
    std::map<std::pair<image_t, image_t>, const ImagePairMatches*> full_of;
    for (const ImagePairMatches& p : full.pairs) full_of[{p.image_id1, p.image_id2}] = &p;
    size_t checked = 0;
    for (const ImagePairMatches& p : guided.pairs) {
      const ImagePairMatches* f = full_of.at({p.image_id1, p.image_id2});
      std::set<std::pair<point2D_t, point2D_t>> bf;
      for (const FeatureMatch& m : f->raw_matches) bf.insert({m.idx1, m.idx2});
      // Not guided: the full brute force, or a pair the prescreen settled (its matches are
      // those of the strongest features only).
      if (p.raw_matches.size() == f->raw_matches.size() ||
          p.geometry.config == TwoViewConfig::kDegenerate) {
        continue;
      }
      for (const FeatureMatch& m : p.raw_matches) {
        EXPECT_TRUE(bf.count({m.idx1, m.idx2})) << m.idx1 << " " << m.idx2;
        ++checked;
      }
    }
    EXPECT_GT(checked, 200u);
    // Pairs with many common points verify either way; pairs with none never do.
    for (const ImagePairMatches& p : guided.pairs) {
      const size_t common = TrueMatches(s.features, p.image_id1 - 1, p.image_id2 - 1).size();
      if (common >= 300) {
        EXPECT_NE(p.geometry.config, TwoViewConfig::kDegenerate) << common;
      }
      if (common == 0) {
        EXPECT_EQ(p.geometry.config, TwoViewConfig::kDegenerate);
      }
    }
  }
}

// With a strict minimum of inliers some images keep fewer than k verified pairs; those images'
// other pairs are verified again at the lenient minimum, and only theirs.
TEST(Matching, PairsOfWeaklyConnectedImagesAreVerifiedAgainAtALowerMinimum) {
  const Scene s = MakeScene(12, 1500, 1);
  MatchingOptions o;
  o.cameras = {s.model.GetCamera(1)};
  o.show_progress = false;
  o.verification.min_num_inliers = 15;
  const MatchSet lenient = MatchFeatureSets(s.features.names, s.features.features, o);
  std::vector<size_t> inliers;
  for (const ImagePairMatches& p : lenient.pairs) {
    if (p.geometry.config != TwoViewConfig::kDegenerate) {
      inliers.push_back(p.geometry.inlier_matches.size());
    }
  }
  ASSERT_GT(inliers.size(), 10u);
  std::sort(inliers.begin(), inliers.end());
  o.verification.min_num_inliers = static_cast<int>(inliers[inliers.size() / 2]);
  const MatchSet strict = MatchFeatureSets(s.features.names, s.features.features, o);
  const int k = 4;
  std::map<image_t, int> strict_pairs;
  for (const ImagePairMatches& p : strict.pairs) {
    if (p.geometry.config == TwoViewConfig::kDegenerate) continue;
    ++strict_pairs[p.image_id1];
    ++strict_pairs[p.image_id2];
  }
  o.weak_image_min_pairs = k;
  o.weak_image_min_num_inliers = 15;
  MatchingSummary summary;
  const MatchSet weak = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  ASSERT_EQ(weak.pairs.size(), strict.pairs.size());
  int num_weak_images = 0;
  for (const auto& [id, n] : strict_pairs) num_weak_images += n < k;
  for (image_t id = 1; id <= 12; ++id) num_weak_images += strict_pairs.count(id) == 0;
  ASSERT_GT(num_weak_images, 0);
  int again = 0;
  for (size_t p = 0; p < weak.pairs.size(); ++p) {
    const ImagePairMatches& w = weak.pairs[p];
    ASSERT_EQ(w.image_id1, lenient.pairs[p].image_id1);
    ASSERT_EQ(w.image_id2, strict.pairs[p].image_id2);
    const bool touches_weak = strict_pairs[w.image_id1] < k || strict_pairs[w.image_id2] < k;
    const ImagePairMatches& expected = touches_weak ? lenient.pairs[p] : strict.pairs[p];
    EXPECT_EQ(w.geometry.config, expected.geometry.config) << w.image_id1 << " " << w.image_id2;
    EXPECT_EQ(w.geometry.inlier_matches.size(), expected.geometry.inlier_matches.size());
    again += w.geometry.config != strict.pairs[p].geometry.config;
  }
  EXPECT_GT(again, 0);
  EXPECT_EQ(summary.num_pairs_weak_image_verified, again);
}

TEST(Matching, DeterministicAndIndependentOfTheThreadCount) {
  const Scene s = MakeScene(6, 800, 2);
  MatchingOptions o;
  o.show_progress = false;
  o.num_threads = 1;
  const MatchSet a = MatchFeatureSets(s.features.names, s.features.features, o);
  o.num_threads = 2;
  const MatchSet b = MatchFeatureSets(s.features.names, s.features.features, o);
  ASSERT_EQ(a.pairs.size(), b.pairs.size());
  for (size_t i = 0; i < a.pairs.size(); ++i) {
    EXPECT_EQ(a.pairs[i].raw_matches, b.pairs[i].raw_matches);
    EXPECT_EQ(a.pairs[i].geometry.inlier_matches, b.pairs[i].geometry.inlier_matches);
    EXPECT_EQ(a.pairs[i].geometry.F, b.pairs[i].geometry.F);
    EXPECT_EQ(a.pairs[i].geometry.config, b.pairs[i].geometry.config);
  }
}

TEST(Matching, OneGivenCameraForImagesOfTwoSizesIsRefusedByName) {
  const Scene s = MakeScene(5, 300, 3);
  MatchingOptions o;
  o.show_progress = false;
  o.cameras = {s.model.GetCamera(1)};
  o.cameras[0].width = o.cameras[0].height = 0;  // the size from the features
  std::vector<FeatureSet> features = s.features.features;
  features[3].image_width /= 2;
  features[3].image_height /= 2;
  try {
    MatchFeatureSets(s.features.names, features, o);
    FAIL() << "one camera's intrinsics were used for two image sizes";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "matching.cameras");
    EXPECT_NE(std::string(e.what()).find(s.features.names[3] + " is "), std::string::npos)
        << e.what();
  }
}

TEST(Matching, UnknownIntrinsicsVerifyWithTheFundamentalMatrix) {
  const Scene s = MakeScene(5, 800, 3);
  MatchingOptions o;
  o.show_progress = false;
  MatchingSummary summary;
  const MatchSet m = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  EXPECT_FALSE(summary.calibrated);
  int uncalibrated = 0;
  for (const auto& p : m.pairs) {
    uncalibrated += p.geometry.config == TwoViewConfig::kUncalibrated;
    EXPECT_NE(p.geometry.config, TwoViewConfig::kCalibrated);
  }
  EXPECT_GT(uncalibrated, 4);
  const Score sc = ScoreMatches(s, m);
  EXPECT_GT(double(sc.correct) / (sc.correct + sc.wrong), 0.99);
}

TEST(Matching, ABadPairIsReportedAndTheRunGoesOn) {
  Scene s = MakeScene(4, 600, 4);
  // Image 2's descriptors have the wrong length: its pairs fail, the others are matched.
  s.features.features[2].descriptors = FeatureDescriptors::Constant(
      static_cast<Eigen::Index>(s.features.features[2].keypoints.size()), 64, 3);
  MatchingOptions o;
  o.show_progress = false;
  MatchingSummary summary;
  const MatchSet m = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  EXPECT_EQ(summary.num_pairs_failed, 3);
  EXPECT_EQ(m.pairs.size(), 3u);
  ASSERT_EQ(summary.warnings.size(), 3u);
  EXPECT_NE(summary.warnings[0].find("descriptor length"), std::string::npos);
}

// Pairs proposed by loop expansion fail like the others: reported with their own names (the
// message once took the names from the first round's list, out of its range).
TEST(Matching, AFailedPairOfTheLoopExpansionIsReportedByItsNames) {
  Scene s = MakeScene(24, 1500, 5);
  const int bad = 12;  // one descriptor more than keypoints: every pair with it fails
  s.features.features[bad].keypoints.pop_back();
  MatchingOptions o;
  o.show_progress = false;
  o.cameras = {s.model.GetCamera(1)};
  o.pairs.mode = PairSelectionMode::kRetrieval;
  o.pairs.retrieval.num_neighbors = 5;
  o.pairs.expand_loops = true;
  o.pairs.window = 2;
  MatchingSummary summary;
  const MatchSet m = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  EXPECT_GT(summary.pair_selection.num_expanded, 0);
  EXPECT_GT(summary.num_pairs_failed, 0);
  ASSERT_EQ(summary.warnings.size(), static_cast<size_t>(summary.num_pairs_failed));
  for (const std::string& w : summary.warnings) {
    EXPECT_NE(w.find(s.features.names[bad]), std::string::npos) << w;
  }
  for (const auto& p : m.pairs) {
    EXPECT_TRUE(p.image_id1 != bad + 1 && p.image_id2 != bad + 1);
  }
}

TEST(Matching, SequentialAndRetrievalSelectFewerPairs) {
  const Scene s = MakeScene(24, 1500, 5);
  MatchingOptions o;
  o.show_progress = false;
  o.cameras = {s.model.GetCamera(1)};
  o.pairs.mode = PairSelectionMode::kSequential;
  o.pairs.window = 3;
  o.pairs.sequential_add_retrieval = false;
  MatchingSummary summary;
  MatchSet m = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  EXPECT_EQ(m.pairs.size(), 21u + 22u + 23u);
  // Retrieval: each image's most similar images share points with it.
  o.pairs.mode = PairSelectionMode::kRetrieval;
  o.pairs.retrieval.num_neighbors = 5;
  o.pairs.expand_loops = false;
  m = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  std::printf("%s", summary.ToText().c_str());
  EXPECT_LE(m.pairs.size(), 24u * 5u);
  EXPECT_GE(m.pairs.size(), 24u * 5u / 2);
  int verified = 0;
  for (const auto& p : m.pairs) verified += p.geometry.config != TwoViewConfig::kDegenerate;
  EXPECT_GT(verified, 0.9 * m.pairs.size());
  // The ring closes: the first and the last image are neighbours.
  bool loop = false;
  for (const auto& p : m.pairs) loop |= p.image_id1 == 1 && p.image_id2 == 24;
  EXPECT_TRUE(loop);
  EXPECT_GT(summary.pair_selection.num_loop_candidates, 0);
  // Loop expansion: from the retrieved pairs, every pair farther apart than the window that
  // shares many points is reached.
  o.pairs.expand_loops = true;
  o.pairs.window = 2;
  m = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  std::printf("%s", summary.ToText().c_str());
  EXPECT_GT(summary.pair_selection.num_expanded, 0);
  EXPECT_EQ(summary.pair_selection.num_pairs, static_cast<int>(m.pairs.size()));
  std::set<ImagePair> tested;
  for (const auto& p : m.pairs) tested.insert({p.image_id1, p.image_id2});
  int strong = 0, found = 0;
  for (int i = 0; i < 24; ++i) {
    for (int j = i + 1; j < 24; ++j) {
      if (j - i <= o.pairs.window || TrueMatches(s.features, i, j).size() < 150) continue;
      ++strong;
      found += tested.count({static_cast<image_t>(i + 1), static_cast<image_t>(j + 1)});
    }
  }
  EXPECT_EQ(found, strong);
  EXPECT_LT(m.pairs.size(), 276u);

  // With a limit, each image takes part in at most that many expansion pairs (the pairs beyond
  // those of the run without expansion), and the expansion still adds some.
  const size_t unlimited = m.pairs.size();
  o.pairs.expand_loops = false;
  std::set<ImagePair> first_round;
  for (const auto& p : MatchFeatureSets(s.features.names, s.features.features, o, &summary).pairs)
    first_round.insert({p.image_id1, p.image_id2});
  o.pairs.expand_loops = true;
  o.pairs.expand_loops_max_per_image = 3;
  m = MatchFeatureSets(s.features.names, s.features.features, o, &summary);
  std::vector<int> per_image(25, 0);
  int expanded = 0;
  for (const auto& p : m.pairs) {
    if (first_round.count({p.image_id1, p.image_id2})) continue;
    ++expanded;
    ++per_image[p.image_id1];
    ++per_image[p.image_id2];
  }
  EXPECT_EQ(expanded, summary.pair_selection.num_expanded);
  EXPECT_GT(expanded, 0);
  EXPECT_LT(m.pairs.size(), unlimited);
  for (int i = 1; i <= 24; ++i) EXPECT_LE(per_image[i], 3) << "image " << i;
}

// What a distributed run does: one process selects, the others match the selection they read
// from its text. The text gives back every pair, source and score to the bit, and the report;
// matching from it is matching from the selection itself.
TEST(Matching, ASelectionSentAsTextIsTheSelectionAndMatchesTheSame) {
  const Scene s = MakeScene(16, 1000, 9);
  MatchingOptions o;
  o.show_progress = false;
  o.cameras = {s.model.GetCamera(1)};
  o.pairs.mode = PairSelectionMode::kRetrieval;
  o.pairs.retrieval.num_neighbors = 4;
  std::vector<const FeatureDescriptors*> descriptors;
  for (const FeatureSet& f : s.features.features) descriptors.push_back(&f.descriptors);
  PairSelectionReport report;
  const std::vector<SelectedPair> selected =
      SelectImagePairs(s.features.names, descriptors, o.pairs, &report);
  ASSERT_FALSE(selected.empty());
  PairSelectionReport read;
  const std::vector<SelectedPair> back =
      SelectionFromText(SelectionToText(selected, report), &read);
  ASSERT_EQ(back.size(), selected.size());
  int scored = 0;
  for (size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].pair, selected[i].pair);
    EXPECT_EQ(back[i].source, selected[i].source);
    EXPECT_EQ(std::memcmp(&back[i].retrieval_score, &selected[i].retrieval_score, sizeof(double)),
              0)
        << i;
    scored += selected[i].retrieval_score != 0.0;
  }
  EXPECT_GT(scored, 0);
  EXPECT_EQ(read.mode, report.mode);
  EXPECT_EQ(read.num_pairs, report.num_pairs);
  EXPECT_EQ(read.num_retrieval, report.num_retrieval);
  EXPECT_EQ(read.num_loop_candidates, report.num_loop_candidates);
  EXPECT_EQ(read.num_words, report.num_words);
  EXPECT_EQ(read.seconds, report.seconds);
  EXPECT_THROW(SelectionFromText("{\"pairs\": [1, 2, 3]}", nullptr), std::invalid_argument);
  EXPECT_THROW(SelectionFromText("not json", nullptr), std::invalid_argument);

  MatchingSummary here_summary, sent_summary;
  const MatchSet here = MatchFeatureSets(s.features.names, s.features.features, o, &here_summary);
  int selections = 0;
  MatchingRunners runners;
  runners.select = [&](const SelectPairsHere&, PairSelectionReport* r) {
    ++selections;
    return SelectionFromText(SelectionToText(selected, report), r);
  };
  const MatchSet sent =
      MatchFeatureSets(s.features.names, s.features.features, o, &sent_summary, runners);
  EXPECT_EQ(selections, 1);
  ASSERT_EQ(sent.pairs.size(), here.pairs.size());
  for (size_t i = 0; i < here.pairs.size(); ++i) {
    EXPECT_EQ(sent.pairs[i].image_id1, here.pairs[i].image_id1);
    EXPECT_EQ(sent.pairs[i].image_id2, here.pairs[i].image_id2);
    EXPECT_EQ(sent.pairs[i].geometry.inlier_matches.size(),
              here.pairs[i].geometry.inlier_matches.size());
  }
  EXPECT_EQ(sent_summary.pair_selection.num_pairs, here_summary.pair_selection.num_pairs);
  EXPECT_EQ(sent_summary.pair_selection.num_expanded, here_summary.pair_selection.num_expanded);
  // The runner's list is the one matched: half of it, half the pairs.
  runners.select = [&](const SelectPairsHere& select_here, PairSelectionReport* r) {
    std::vector<SelectedPair> all = select_here(r);
    all.resize(all.size() / 2);
    return all;
  };
  o.pairs.expand_loops = false;
  const MatchSet half =
      MatchFeatureSets(s.features.names, s.features.features, o, &sent_summary, runners);
  EXPECT_EQ(half.pairs.size(), selected.size() / 2);
}

TEST(Matching, RetrievalOverDescriptorsOfDifferentLengthsNamesTheImage) {
  std::vector<FeatureDescriptors> sets(3);
  sets[0] = FeatureDescriptors::Constant(10, 128, 7);
  sets[1] = FeatureDescriptors::Constant(10, 128, 9);
  sets[2] = FeatureDescriptors::Constant(10, 64, 9);  // another detector's features
  const std::vector<const FeatureDescriptors*> ptrs = {&sets[0], &sets[1], &sets[2]};
  PairSelectionOptions o;
  o.mode = PairSelectionMode::kRetrieval;
  try {
    SelectImagePairs({"a.png", "b.png", "c.png"}, ptrs, o, nullptr);
    ADD_FAILURE() << "descriptors of different lengths were accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("c.png: descriptors: descriptor length 64 differs from "
                                         "a.png's 128"),
              std::string::npos)
        << e.what();
  }
  // The vocabulary alone says which sets differ.
  try {
    RetrieveSimilarImages(ptrs, RetrievalOptions());
    ADD_FAILURE() << "descriptors of different lengths were accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("image 2 has 64, image 0 has 128"), std::string::npos)
        << e.what();
  }
}

TEST(Matching, PairListFileNamesTheBadLine) {
  test::TempDir dir;
  const std::vector<std::string> names = {"a.png", "b.png", "c.png"};
  {
    std::ofstream f(dir.File("pairs.txt"));
    f << "# comment\na.png b.png\n\nc.png a.png\nb.png a.png\n";
  }
  const std::vector<ImagePair> pairs = ReadImagePairList(dir.File("pairs.txt"), names);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], (ImagePair{1, 2}));
  EXPECT_EQ(pairs[1], (ImagePair{1, 3}));
  {
    std::ofstream f(dir.File("bad.txt"));
    f << "a.png b.png\na.png d.png\n";
  }
  try {
    ReadImagePairList(dir.File("bad.txt"), names);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(e.field(), "NAME2");
    EXPECT_NE(std::string(e.what()).find("d.png"), std::string::npos);
  }
  {
    std::ofstream f(dir.File("bad2.txt"));
    f << "a.png\n";
  }
  EXPECT_THROW(ReadImagePairList(dir.File("bad2.txt"), names), InputError);
  {
    std::ofstream f(dir.File("bad3.txt"));
    f << "a.png a.png\n";
  }
  EXPECT_THROW(ReadImagePairList(dir.File("bad3.txt"), names), InputError);
}

}  // namespace
}  // namespace mvr
