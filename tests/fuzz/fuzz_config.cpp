// --config files of `mvrecon reconstruct`: the JSON text (ParseConfigText) and its stage sections
// read by option tables (OptionTable::Read). The stages' own tables live in the pipeline library,
// which links every stage; the table here declares one option of every type a stage uses, with
// choices and checks as the stages declare them, so that the reading of each is fuzzed.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "pipeline/option_table.h"

namespace {

struct FuzzOptions {
  int count = 8;
  int64_t big = 1;
  uint64_t seed = 0;
  double ratio = 0.5;
  bool flag = false;
  std::string mode = "auto";
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  const std::string file = "config.json";
  nlohmann::json config;
  try {
    config = mvr::internal::ParseConfigText(std::string(reinterpret_cast<const char*>(data), size),
                                            file);
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, file);
    return 0;
  }
  for (auto it = config.begin(); it != config.end(); ++it) {
    FuzzOptions o;
    mvr::internal::OptionTable table(it.key());
    table.Add("count", &o.count, "an int").Check([&] { return o.count > 0; }, "> 0");
    table.Add("big", &o.big, "an int64");
    table.Add("seed", &o.seed, "an unsigned");
    table.Add("ratio", &o.ratio, "a double").Check([&] { return o.ratio <= 1; }, "<= 1");
    table.Add("flag", &o.flag, "a bool");
    table.Add("mode", &o.mode, "a string").Choices({"auto", "fast", "exact"});
    try {
      table.Read(it.value(), file);
      table.Key();
      table.Describe();
    } catch (const mvr::OptionError& e) {
      ExpectNamesFile(e, file);
    }
  }
  return 0;
}
