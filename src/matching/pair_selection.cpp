#include "mvr/matching/pair_selection.h"

#include <algorithm>
#include <map>
#include <stdexcept>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/core/timer.h"
#include "mvr/io/line_reader.h"

namespace mvr {

const char* PairSelectionModeName(PairSelectionMode mode) {
  switch (mode) {
    case PairSelectionMode::kExhaustive:
      return "exhaustive";
    case PairSelectionMode::kSequential:
      return "sequential";
    case PairSelectionMode::kRetrieval:
      return "retrieval";
    case PairSelectionMode::kFile:
      return "file";
  }
  return "unknown";
}

void PairSelectionOptions::Check() const {
  MVR_CHECK_OPTION(window >= 1, "pairs.window", "must be >= 1");
  MVR_CHECK_OPTION(expand_loops_max_per_image >= 0, "pairs.expand_loops_max_per_image",
                   "must be >= 0");
  MVR_CHECK_OPTION(mode != PairSelectionMode::kFile || !pair_list_path.empty(),
                   "pairs.pair_list_path", "a pair list file is required");
  retrieval.Check();
}

std::vector<ImagePair> ReadImagePairList(const std::string& path,
                                         const std::vector<std::string>& names) {
  std::unordered_map<std::string, image_t> ids;
  for (size_t i = 0; i < names.size(); ++i) ids[names[i]] = static_cast<image_t>(i + 1);
  LineReader reader(path);
  std::string line;
  std::vector<ImagePair> pairs;
  while (reader.NextData(&line)) {
    const std::vector<std::string> tokens = Split(line, " \t");
    if (tokens.size() != 2) {
      reader.Fail("pair", "expected two image names \"NAME1 NAME2\", got " +
                              std::to_string(tokens.size()) + " tokens");
    }
    image_t id[2];
    for (int k = 0; k < 2; ++k) {
      const auto it = ids.find(tokens[k]);
      if (it == ids.end()) {
        reader.Fail(k == 0 ? "NAME1" : "NAME2", "unknown image \"" + tokens[k] + "\"");
      }
      id[k] = it->second;
    }
    if (id[0] == id[1]) reader.Fail("pair", "an image paired with itself: " + tokens[0]);
    pairs.push_back(ImagePair::Ordered(id[0], id[1]));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

std::vector<SelectedPair> SelectImagePairs(const std::vector<std::string>& names,
                                           const std::vector<const FeatureDescriptors*>& features,
                                           const PairSelectionOptions& options,
                                           PairSelectionReport* report_out) {
  options.Check();
  Timer timer;
  PairSelectionReport report;
  report.mode = options.mode;
  const int n = static_cast<int>(names.size());
  report.num_images = n;
  report.num_exhaustive_pairs = n * (n - 1) / 2;
  std::map<ImagePair, SelectedPair> selected;
  auto add = [&](int i, int j, PairSource source, double score) {
    if (i == j) return;
    const ImagePair p = ImagePair::Ordered(i + 1, j + 1);
    auto it = selected.find(p);
    if (it == selected.end()) {
      selected[p] = SelectedPair{p, source, score};
    } else {
      it->second.retrieval_score = std::max(it->second.retrieval_score, score);
    }
  };
  auto add_window = [&]() {
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n && j <= i + options.window; ++j)
        add(i, j, PairSource::kSequential, 0.0);
  };
  // skip_window: the window is matched anyway, so each image's neighbours are taken from the
  // images outside it (where the loop closures are).
  auto add_retrieval = [&](bool skip_window) {
    MVR_CHECK(static_cast<int>(features.size()) == n);
    // One vocabulary needs one descriptor length: name the first image that differs.
    int first = -1;
    for (int i = 0; i < n; ++i) {
      if (features[i]->rows() == 0) continue;
      if (first < 0) {
        first = i;
      } else if (features[i]->cols() != features[first]->cols()) {
        throw InputError(names[i], 0, "descriptors",
                         "descriptor length " + std::to_string(features[i]->cols()) +
                             " differs from " + names[first] + "'s " +
                             std::to_string(features[first]->cols()) +
                             " (features of different detectors?); retrieval needs one length");
      }
    }
    RetrievalOptions ro = options.retrieval;
    if (skip_window) ro.num_neighbors += 2 * options.window;
    const RetrievalResult r = RetrieveSimilarImages(features, ro);
    report.num_words = r.num_words;
    for (int i = 0; i < n; ++i) {
      int kept = 0;
      for (const RetrievalNeighbor& nb : r.neighbors[i]) {
        const bool far = std::abs(nb.image - i) > options.window;
        if (skip_window && !far) continue;
        if (kept++ == options.retrieval.num_neighbors) break;
        add(i, nb.image, far ? PairSource::kLoopCandidate : PairSource::kRetrieval, nb.score);
      }
    }
  };
  switch (options.mode) {
    case PairSelectionMode::kExhaustive:
      for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) add(i, j, PairSource::kExhaustive, 0.0);
      break;
    case PairSelectionMode::kSequential:
      add_window();
      if (options.sequential_add_retrieval) add_retrieval(true);
      break;
    case PairSelectionMode::kRetrieval:
      if (options.retrieval_add_window) add_window();
      add_retrieval(options.retrieval_add_window);
      break;
    case PairSelectionMode::kFile:
      for (const ImagePair& p : ReadImagePairList(options.pair_list_path, names)) {
        add(p.image_id1 - 1, p.image_id2 - 1, PairSource::kFile, 0.0);
      }
      break;
  }
  std::vector<SelectedPair> out;
  for (const auto& [p, s] : selected) {
    out.push_back(s);
    report.num_sequential += s.source == PairSource::kSequential;
    report.num_retrieval += s.source == PairSource::kRetrieval;
    report.num_loop_candidates += s.source == PairSource::kLoopCandidate;
  }
  report.num_pairs = static_cast<int>(out.size());
  report.seconds = timer.ElapsedSeconds();
  if (report_out) *report_out = report;
  return out;
}

// The pairs as one flat array of (id1, id2, source, score) and the report's fields by name.
// nlohmann writes a double with max_digits10 digits: the score reads back to the same bits.
std::string SelectionToText(const std::vector<SelectedPair>& pairs,
                            const PairSelectionReport& report) {
  nlohmann::json flat = nlohmann::json::array();
  for (const SelectedPair& p : pairs) {
    flat.push_back(p.pair.image_id1);
    flat.push_back(p.pair.image_id2);
    flat.push_back(static_cast<int>(p.source));
    flat.push_back(p.retrieval_score);
  }
  const nlohmann::json j = {{"pairs", std::move(flat)},
                            {"mode", static_cast<int>(report.mode)},
                            {"num_images", report.num_images},
                            {"num_pairs", report.num_pairs},
                            {"num_exhaustive_pairs", report.num_exhaustive_pairs},
                            {"num_sequential", report.num_sequential},
                            {"num_retrieval", report.num_retrieval},
                            {"num_loop_candidates", report.num_loop_candidates},
                            {"num_expanded", report.num_expanded},
                            {"num_words", report.num_words},
                            {"seconds", report.seconds}};
  return j.dump();
}

std::vector<SelectedPair> SelectionFromText(const std::string& text, PairSelectionReport* report) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    const nlohmann::json& flat = j.at("pairs");
    if (!flat.is_array() || flat.size() % 4 != 0) throw std::invalid_argument("bad pair array");
    std::vector<SelectedPair> pairs(flat.size() / 4);
    for (size_t i = 0; i < pairs.size(); ++i) {
      pairs[i].pair = ImagePair{flat.at(4 * i).get<image_t>(), flat.at(4 * i + 1).get<image_t>()};
      const int source = flat.at(4 * i + 2).get<int>();
      if (source < 0 || source > static_cast<int>(PairSource::kExpansion)) {
        throw std::invalid_argument("bad pair source " + std::to_string(source));
      }
      pairs[i].source = static_cast<PairSource>(source);
      pairs[i].retrieval_score = flat.at(4 * i + 3).get<double>();
    }
    if (report) {
      const int mode = j.at("mode").get<int>();
      if (mode < 0 || mode > static_cast<int>(PairSelectionMode::kFile)) {
        throw std::invalid_argument("bad selection mode " + std::to_string(mode));
      }
      report->mode = static_cast<PairSelectionMode>(mode);
      report->num_images = j.at("num_images").get<int>();
      report->num_pairs = j.at("num_pairs").get<int>();
      report->num_exhaustive_pairs = j.at("num_exhaustive_pairs").get<int>();
      report->num_sequential = j.at("num_sequential").get<int>();
      report->num_retrieval = j.at("num_retrieval").get<int>();
      report->num_loop_candidates = j.at("num_loop_candidates").get<int>();
      report->num_expanded = j.at("num_expanded").get<int>();
      report->num_words = j.at("num_words").get<int>();
      report->seconds = j.at("seconds").get<double>();
    }
    return pairs;
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("not a pair selection: ") + e.what());
  }
}

}  // namespace mvr
