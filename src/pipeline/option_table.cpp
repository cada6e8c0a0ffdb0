#include "option_table.h"

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"

namespace mvr::internal {

void OptionTable::Read(const nlohmann::json& section, const std::string& file,
                       const std::string& prefix) const {
  if (section.is_null()) return;
  if (!section.is_object()) throw InputError(file, 0, prefix, "expected an object");
  for (auto it = section.begin(); it != section.end(); ++it) {
    const std::string field = prefix + "." + it.key();
    const Entry* entry = nullptr;
    for (const Entry& e : entries_) {
      if (e.name == it.key()) entry = &e;
    }
    if (!entry) {
      std::string names;
      for (const Entry& e : entries_) names += (names.empty() ? "" : ", ") + e.name;
      throw InputError(file, 0, field, "unknown option (known: " + names + ")");
    }
    const nlohmann::json& v = it.value();
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, bool>) {
            if (!v.is_boolean()) throw InputError(file, 0, field, "expected true or false");
            *p = v.get<bool>();
          } else if constexpr (std::is_same_v<T, std::string>) {
            if (!v.is_string()) throw InputError(file, 0, field, "expected a string");
            *p = v.get<std::string>();
          } else if constexpr (std::is_same_v<T, double>) {
            if (!v.is_number()) throw InputError(file, 0, field, "expected a number");
            *p = v.get<double>();
          } else {
            if (!v.is_number_integer()) throw InputError(file, 0, field, "expected an integer");
            if (std::is_unsigned_v<T> && v.get<int64_t>() < 0) {
              throw InputError(file, 0, field, "expected a non-negative integer");
            }
            *p = v.get<T>();
          }
        },
        entry->ref);
  }
}

std::string OptionTable::Key() const {
  std::string key;
  for (const Entry& e : entries_) {
    key += e.name + "=";
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, std::string>) {
            key += *p;
          } else if constexpr (std::is_same_v<T, double>) {
            key += FormatDouble(*p);
          } else {
            key += std::to_string(*p);
          }
        },
        e.ref);
    key += ";";
  }
  return key;
}

nlohmann::json OptionTable::ToJson() const {
  nlohmann::json j = nlohmann::json::object();
  for (const Entry& e : entries_) {
    std::visit([&](auto* p) { j[e.name] = *p; }, e.ref);
  }
  return j;
}

}  // namespace mvr::internal
