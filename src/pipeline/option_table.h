// Internal: a stage declares each of its options here once - config key, default, one-line help
// and check - bound to the field of its Options struct that the option sets. The one table then
// reads the stage's section of a --config file (errors name the file and the field path), reads
// values given on the command line (errors name the flag), produces the options text of the
// stage's cache key, and describes the options for the tools' flags and `mvrecon help-config`
// (stage_options.h). Each stage owns and registers its own options.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "mvr/pipeline/stage_options.h"

namespace mvr::internal {

// The text of a --config file (JSON, comments allowed) as its object of stage sections; a syntax
// error or anything but an object throws InputError naming the file. The sections are read by the
// stages' tables (OptionTable::Read).
nlohmann::json ParseConfigText(const std::string& text, const std::string& file);

// Keeps T of OptionTable::Add deduced from the field alone (so that "auto" sets a std::string).
template <typename T>
struct NonDeduced {
  using type = T;
};

class OptionTable {
 public:
  using Ref = std::variant<int*, int64_t*, uint64_t*, double*, bool*, std::string*>;

  explicit OptionTable(std::string section) : section_(std::move(section)) {}
  const std::string& section() const { return section_; }

  // Declares an option whose default is the field's current value (the library's default: the
  // stage has no reason to differ).
  OptionTable& Add(const std::string& key, Ref ref, const std::string& help);
  // Declares an option with the stage's own default, which is set now. Use it only where the
  // stage deliberately differs from the library, and say why beside it.
  template <typename T>
  OptionTable& Add(const std::string& key, T* field, const typename NonDeduced<T>::type& value,
                   const std::string& help) {
    *field = value;
    return Add(key, Ref(field), help);
  }
  // The values allowed for the last string option declared.
  OptionTable& Choices(std::vector<std::string> choices);
  // A requirement of the last option declared, checked whenever it is read: `ok` looks at the
  // bound field; `requirement` completes "expected ..." in the error.
  OptionTable& Check(std::function<bool()> ok, std::string requirement);

  // Reads `section` of a config file (a JSON object; null = nothing to read). Unknown keys,
  // values of the wrong type or out of the field's range and failed checks throw
  // OptionError(file, "<section>.<key>", ...): a usage error, as a bad flag is.
  void Read(const nlohmann::json& section, const std::string& file) const;
  // Reads values given on the command line as text (key -> text, parsed as the option's type).
  // Unknown keys, malformed or out-of-range values and failed checks throw OptionError naming the
  // flag.
  void ReadText(const std::map<std::string, std::string>& values) const;

  // "name=value;name=value;..." over every option, in declaration order.
  std::string Key() const;
  std::vector<OptionInfo> Describe() const;

 private:
  struct Entry {
    std::string key;
    Ref ref;
    std::string help;
    std::string default_value;  // JSON text, captured when declared
    std::vector<std::string> choices;
    std::vector<std::pair<std::function<bool()>, std::string>> checks;
  };
  const Entry* Find(const std::string& key) const;
  std::string KnownKeys() const;
  // The failed requirement of `e` after it was set ("" when it holds).
  std::string Violation(const Entry& e) const;

  std::string section_;
  std::vector<Entry> entries_;
};

}  // namespace mvr::internal
