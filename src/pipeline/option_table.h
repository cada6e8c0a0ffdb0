// Internal: binds the fields of a stage's Options struct to names, so that one table reads the
// stage's section of a --config file (errors name the file and the field path) and produces the
// options text of the stage's cache key. Each stage owns and registers its own options.
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace mvr::internal {

class OptionTable {
 public:
  using Ref = std::variant<int*, int64_t*, uint64_t*, double*, bool*, std::string*>;

  OptionTable& Bind(const std::string& name, Ref ref) {
    entries_.push_back({name, ref});
    return *this;
  }
  // Reads `section` (a JSON object; null = nothing to read). Unknown keys and values of the
  // wrong type throw InputError(file, 0, "<prefix>.<key>", ...).
  void Read(const nlohmann::json& section, const std::string& file,
            const std::string& prefix) const;
  // "name=value;name=value;..." over every bound field, in binding order.
  std::string Key() const;
  nlohmann::json ToJson() const;

 private:
  struct Entry {
    std::string name;
    Ref ref;
  };
  std::vector<Entry> entries_;
};

}  // namespace mvr::internal
