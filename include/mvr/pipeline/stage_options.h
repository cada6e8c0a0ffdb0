// What the stages declare about their options, for the callers that present them: the per-stage
// tools' command-line flags (tools/), and the generated reference (`mvrecon help-config`).
//
// Each stage declares each of its options once (src/pipeline/option_table.h): config key,
// default, one-line help and check. The same declaration reads the stage's section of a --config
// file, reads the values given on the command line, gives the stage's cache key and the
// reference below. The flag of a key is "--" + the key with '_' replaced by '-' (FlagName), and
// values are spelled as in the config file (e.g. --local-ba new_image).
#pragma once

#include <string>
#include <vector>

namespace mvr {

enum class OptionType { kBool, kInt, kUnsigned, kDouble, kString };
const char* OptionTypeName(OptionType type);  // "bool", "int", "unsigned", "double", "string"

struct OptionInfo {
  std::string section;  // the stage, e.g. "features"
  std::string key;      // e.g. "max_features"
  OptionType type = OptionType::kString;
  std::string default_value;         // as in a config file: 8192, true, "auto"
  std::string help;                  // one line
  std::vector<std::string> choices;  // strings: the values allowed (empty: any, see help)
};

// "--" + key with '_' -> '-': "max_features" -> "--max-features".
std::string FlagName(const std::string& key);

// Every option of every stage of `mvrecon reconstruct`, in stage order, with the stages' defaults.
std::vector<OptionInfo> DescribeStageOptions();
// The options of one stage (OptionError naming the stage when there is no such stage).
std::vector<OptionInfo> DescribeStageOptions(const std::string& stage);
// The reference `mvrecon help-config` prints: per section, key, type, default and help.
std::string FormatOptionReference(const std::vector<OptionInfo>& options);

}  // namespace mvr
