#include "mvr/stereo/stereo_evaluation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/stereo/stereo_output.h"

namespace mvr {

bool StereoVariantFromName(const std::string& name, const SgmOptions& sgm, StereoVariant* v) {
  v->label = name;
  v->sgm = sgm;
  v->method = StereoMethod::kSgm;
  if (name == "sgm") return true;
  if (name == "sgm-4") {
    v->sgm.num_paths = 4;
    return true;
  }
  if (name == "sgm-8") {
    v->sgm.num_paths = 8;
    return true;
  }
  if (name == "sgm-fill") {
    v->sgm.fill_holes = true;
    return true;
  }
  // The default SGM on a narrower kernel path (identical disparities; for speed figures per path).
  if (name == "sgm-avx2") {
    v->sgm.use_avx512 = false;
    return true;
  }
  if (name == "sgm-scalar") {
    v->sgm.use_simd = false;
    return true;
  }
  return StereoMethodFromName(name, &v->method) && v->method != StereoMethod::kSgm;
}

void StereoEvaluationOptions::Check() const {
  match.Check();
  evaluation.Check();
  MVR_CHECK_OPTION(repetitions >= 1, "repetitions", "must be >= 1");
  for (const StereoVariant& v : variants) {
    if (v.method == StereoMethod::kSgm) v.sgm.Check();
  }
}

namespace {

std::vector<StereoVariant> DefaultVariants(const SgmOptions& sgm) {
  std::vector<StereoVariant> out;
  std::vector<const char*> names = {"sgm-4", "sgm-8", "sgm-fill"};
  // Every narrower kernel path this CPU (and the --isa cap) allows, timed beside the widest.
  if (CpuHasAvx512Popcnt() && sgm.use_avx512) names.push_back("sgm-avx2");
  if (CpuHasAvx2() && sgm.use_simd) names.push_back("sgm-scalar");
  for (const char* name : {"opencv-sgbm", "opencv-sgbm-5dir", "opencv-sgbm-hh", "opencv-bm"}) {
    names.push_back(name);
  }
  for (const char* name : names) {
    StereoVariant v;
    StereoVariantFromName(name, sgm, &v);
    out.push_back(v);
  }
  return out;
}

}  // namespace

std::vector<StereoVariant> StereoVariantsToRun(const StereoEvaluationOptions& options) {
  return options.variants.empty() ? DefaultVariants(options.match.sgm) : options.variants;
}

StereoPairEvaluation EvaluateStereoPair(const BitmapU8& left, const BitmapU8& right,
                                        const BitmapF& truth, const std::string& left_name,
                                        const std::string& right_name,
                                        const std::vector<StereoVariant>& variants,
                                        const StereoEvaluationOptions& options,
                                        std::vector<BitmapF>* disparities) {
  options.Check();
  if (left.width != right.width || left.height != right.height) {
    throw InputError(right_name, 0, "size",
                     "differs from the left image " + left_name + " in size");
  }
  if (truth.width != left.width || truth.height != left.height || truth.channels != 1) {
    throw InputError(left_name, 0, "size", "the true disparity does not match the image in size");
  }
  StereoPairEvaluation pe;
  pe.left = left_name;
  pe.right = right_name;
  pe.width = left.width;
  pe.height = left.height;
  int min_d = options.match.min_disparity, num_d = options.match.num_disparities;
  if (options.range_from_truth) {
    double lo, hi;
    FiniteRange(truth, 0.0, &lo, &hi);
    min_d = static_cast<int>(std::floor(lo)) - 4;
    num_d = (static_cast<int>(std::ceil(hi)) + 4 - min_d + 1 + 15) / 16 * 16;
  }
  // The OpenCV matchers search multiples of 16: give every method that range.
  num_d = (num_d + 15) / 16 * 16;
  pe.min_disparity = min_d;
  pe.num_disparities = num_d;
  const BitmapU8 occlusion = ComputeOcclusionMask(truth, options.evaluation.occlusion);
  if (disparities) disparities->clear();
  for (const StereoVariant& v : variants) {
    StereoMatchOptions o = options.match;
    o.method = v.method;
    o.sgm = v.sgm;
    o.min_disparity = min_d;
    o.num_disparities = num_d;
    StereoMatcher matcher(o);
    StereoVariantResult r;
    r.label = v.label;
    r.method = v.method;
    r.compute_ms = std::numeric_limits<double>::infinity();
    BitmapF d;
    for (int i = 0; i < options.repetitions; ++i) {
      StereoMatchStats st;
      d = matcher.Compute(left, right, &st);
      r.compute_ms = std::min(r.compute_ms, st.compute_ms);
    }
    r.metrics = EvaluateDisparity(d, truth, occlusion, options.evaluation.border);
    LogInfo("eval-stereo: {} {}: bad2 {:.2f}% coverage {:.1f}% {:.1f} ms", left_name, v.label,
            100 * r.metrics.bad2, 100 * r.metrics.coverage, r.compute_ms);
    if (disparities) disparities->push_back(std::move(d));
    pe.results.push_back(r);
  }
  return pe;
}

void AddStereoEvaluationMeans(StereoEvaluation* ev) {
  ev->mean.clear();
  if (ev->pairs.empty()) return;
  const size_t num_variants = ev->pairs.front().results.size();
  for (size_t i = 0; i < num_variants; ++i) {
    StereoVariantResult m;
    m.label = ev->pairs.front().results[i].label;
    m.method = ev->pairs.front().results[i].method;
    const double n = static_cast<double>(ev->pairs.size());
    for (const StereoPairEvaluation& pe : ev->pairs) {
      const StereoVariantResult& r = pe.results[i];
      m.metrics.num_pixels += r.metrics.num_pixels;
      m.metrics.num_valid += r.metrics.num_valid;
      m.metrics.coverage += r.metrics.coverage / n;
      m.metrics.bad1 += r.metrics.bad1 / n;
      m.metrics.bad2 += r.metrics.bad2 / n;
      m.metrics.epe += r.metrics.epe / n;
      m.metrics.epe_median += r.metrics.epe_median / n;
      m.metrics.bad2_all += r.metrics.bad2_all / n;
      m.metrics.coverage_all += r.metrics.coverage_all / n;
      m.compute_ms += r.compute_ms / n;
    }
    ev->mean.push_back(m);
  }
}

namespace {

double ReferenceMs(const std::vector<StereoVariantResult>& results) {
  for (const StereoVariantResult& r : results) {
    if (r.method == StereoMethod::kOpenCvSgbm3Way) return r.compute_ms;
  }
  return 0;
}

void AppendTable(std::string* out, const std::vector<StereoVariantResult>& results) {
  const double ref = ReferenceMs(results);
  *out += fmt::format("  {:<18} {:>7} {:>7} {:>7} {:>8} {:>9} {:>10} {:>9}\n", "method", "bad1%",
                      "bad2%", "EPE", "cover%", "bad2all%", "time ms", "/sgbm3way");
  for (const StereoVariantResult& r : results) {
    const DisparityMetrics& m = r.metrics;
    *out +=
        fmt::format("  {:<18} {:>7.2f} {:>7.2f} {:>7.3f} {:>8.1f} {:>9.2f} {:>10.1f} {:>9}\n",
                    r.label, 100 * m.bad1, 100 * m.bad2, m.epe, 100 * m.coverage, 100 * m.bad2_all,
                    r.compute_ms, ref > 0 ? fmt::format("{:.2f}", r.compute_ms / ref) : "-");
  }
}

nlohmann::json ResultJson(const StereoVariantResult& r, double ref) {
  const DisparityMetrics& m = r.metrics;
  nlohmann::json j = {{"label", r.label},
                      {"method", StereoMethodName(r.method)},
                      {"bad1", m.bad1},
                      {"bad2", m.bad2},
                      {"epe", m.epe},
                      {"epe_median", m.epe_median},
                      {"coverage", m.coverage},
                      {"bad2_all", m.bad2_all},
                      {"coverage_all", m.coverage_all},
                      {"num_pixels", m.num_pixels},
                      {"compute_ms", r.compute_ms}};
  if (ref > 0) j["time_vs_sgbm_3way"] = r.compute_ms / ref;
  return j;
}

}  // namespace

std::string FormatStereoEvaluation(const StereoEvaluation& ev) {
  std::string out = fmt::format(
      "Stereo evaluation: {} pairs, {} threads; bad-k = share of non-occluded pixels off by more "
      "than k px or missing; EPE over pixels with a value\n",
      ev.pairs.size(), ev.num_threads);
  for (const StereoPairEvaluation& pe : ev.pairs) {
    out += fmt::format("{} / {}  ({}x{}, disparities {}..{})\n", pe.left, pe.right, pe.width,
                       pe.height, pe.min_disparity, pe.min_disparity + pe.num_disparities - 1);
    AppendTable(&out, pe.results);
  }
  if (ev.pairs.size() > 1) {
    out += "mean over pairs\n";
    AppendTable(&out, ev.mean);
  }
  return out;
}

std::string StereoEvaluationToJson(const StereoEvaluation& ev) {
  nlohmann::json pairs = nlohmann::json::array();
  for (const StereoPairEvaluation& pe : ev.pairs) {
    nlohmann::json rs = nlohmann::json::array();
    const double ref = ReferenceMs(pe.results);
    for (const StereoVariantResult& r : pe.results) rs.push_back(ResultJson(r, ref));
    pairs.push_back({{"left", pe.left},
                     {"right", pe.right},
                     {"width", pe.width},
                     {"height", pe.height},
                     {"min_disparity", pe.min_disparity},
                     {"num_disparities", pe.num_disparities},
                     {"results", rs}});
  }
  nlohmann::json mean = nlohmann::json::array();
  const double ref = ReferenceMs(ev.mean);
  for (const StereoVariantResult& r : ev.mean) mean.push_back(ResultJson(r, ref));
  const nlohmann::json j = {{"num_threads", ev.num_threads}, {"pairs", pairs}, {"mean", mean}};
  return j.dump(2) + "\n";
}

}  // namespace mvr
