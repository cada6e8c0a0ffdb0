#include "option_table.h"

#include <cerrno>
#include <cstdlib>
#include <limits>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"

namespace mvr {

const char* OptionTypeName(OptionType type) {
  switch (type) {
    case OptionType::kBool:
      return "bool";
    case OptionType::kInt:
      return "int";
    case OptionType::kUnsigned:
      return "unsigned";
    case OptionType::kDouble:
      return "double";
    case OptionType::kString:
      return "string";
  }
  return "?";
}

std::string FlagName(const std::string& key) {
  std::string flag = "--" + key;
  for (char& c : flag) {
    if (c == '_') c = '-';
  }
  return flag;
}

namespace internal {

nlohmann::json ParseConfigText(const std::string& text, const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text, nullptr, true, /*ignore_comments=*/true);
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range for a number beyond double's range ("1e400").
    throw InputError(file, 0, "", std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object()) throw InputError(file, 0, "", "expected a JSON object of stage sections");
  return j;
}

namespace {

nlohmann::json ValueOf(const OptionTable::Ref& ref) {
  return std::visit([](auto* p) { return nlohmann::json(*p); }, ref);
}

OptionType TypeOf(const OptionTable::Ref& ref) {
  return std::visit(
      [](auto* p) {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, bool>) return OptionType::kBool;
        if constexpr (std::is_same_v<T, std::string>) return OptionType::kString;
        if constexpr (std::is_same_v<T, double>) return OptionType::kDouble;
        if constexpr (std::is_unsigned_v<T>) return OptionType::kUnsigned;
        return OptionType::kInt;
      },
      ref);
}

std::string JoinChoices(const std::vector<std::string>& choices) {
  std::string s;
  for (const std::string& c : choices) s += (s.empty() ? "" : ", ") + c;
  return s;
}

// Text of the command line as the JSON value of the option's type; false (with what was
// expected) when malformed.
bool ParseText(OptionType type, const std::string& text, nlohmann::json* value,
               std::string* expected) {
  switch (type) {
    case OptionType::kBool:
      *expected = "true or false";
      if (text == "true" || text == "false") {
        *value = text == "true";
        return true;
      }
      return false;
    case OptionType::kString:
      *value = text;
      return true;
    case OptionType::kDouble: {
      *expected = "a number";
      double d = 0;
      if (!ParseDouble(text, &d)) return false;
      *value = d;
      return true;
    }
    case OptionType::kInt:
    case OptionType::kUnsigned: {
      *expected = type == OptionType::kInt ? "an integer" : "a non-negative integer";
      if (text.empty()) return false;
      if (type == OptionType::kUnsigned) {
        uint64_t u = 0;
        if (!ParseUint64(text, &u)) return false;
        *value = u;
        return true;
      }
      int64_t v = 0;
      if (!ParseInt64(text, &v)) return false;
      *value = v;
      return true;
    }
  }
  return false;
}

// Sets the field from a JSON value; returns what was expected when the type is wrong ("" when
// set).
std::string Assign(const OptionTable::Ref& ref, const nlohmann::json& v) {
  return std::visit(
      [&](auto* p) -> std::string {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, bool>) {
          if (!v.is_boolean()) return "true or false";
          *p = v.get<bool>();
        } else if constexpr (std::is_same_v<T, std::string>) {
          if (!v.is_string()) return "a string";
          *p = v.get<std::string>();
        } else if constexpr (std::is_same_v<T, double>) {
          if (!v.is_number()) return "a number";
          *p = v.get<double>();
        } else {
          if (!v.is_number_integer()) return "an integer";
          // In range of the field, never wrapped (4294967396 must not become 100 in an int).
          constexpr auto lo = std::numeric_limits<T>::min();
          constexpr auto hi = std::numeric_limits<T>::max();
          const std::string range = "an integer in [" + std::to_string(lo) + ", " +
                                    std::to_string(hi) + "], got " + v.dump();
          if (v.is_number_unsigned()) {
            if (v.get<uint64_t>() > static_cast<uint64_t>(hi)) return range;
          } else {
            const int64_t x = v.get<int64_t>();
            if (x < 0 && std::is_unsigned_v<T>) return range;
            if (!std::is_unsigned_v<T> &&
                (x < static_cast<int64_t>(lo) || x > static_cast<int64_t>(hi))) {
              return range;
            }
          }
          *p = v.get<T>();
        }
        return "";
      },
      ref);
}

}  // namespace

OptionTable& OptionTable::Add(const std::string& key, Ref ref, const std::string& help) {
  MVR_CHECK_MSG(!Find(key), section_ + "." + key + " declared twice");
  entries_.push_back({key, ref, help, ValueOf(ref).dump(), {}, {}});
  return *this;
}

OptionTable& OptionTable::Choices(std::vector<std::string> choices) {
  MVR_CHECK(!entries_.empty() && TypeOf(entries_.back().ref) == OptionType::kString);
  entries_.back().choices = std::move(choices);
  return *this;
}

OptionTable& OptionTable::Check(std::function<bool()> ok, std::string requirement) {
  MVR_CHECK(!entries_.empty());
  entries_.back().checks.emplace_back(std::move(ok), std::move(requirement));
  return *this;
}

const OptionTable::Entry* OptionTable::Find(const std::string& key) const {
  for (const Entry& e : entries_) {
    if (e.key == key) return &e;
  }
  return nullptr;
}

std::string OptionTable::KnownKeys() const {
  std::string names;
  for (const Entry& e : entries_) names += (names.empty() ? "" : ", ") + e.key;
  return names;
}

std::string OptionTable::Violation(const Entry& e) const {
  if (!e.choices.empty()) {
    const std::string& v = *std::get<std::string*>(e.ref);
    bool known = false;
    for (const std::string& c : e.choices) known |= c == v;
    if (!known) return "one of " + JoinChoices(e.choices) + ", got \"" + v + "\"";
  }
  for (const auto& [ok, requirement] : e.checks) {
    if (!ok()) return requirement + ", got " + ValueOf(e.ref).dump();
  }
  return "";
}

void OptionTable::Read(const nlohmann::json& section, const std::string& file) const {
  if (section.is_null()) return;
  if (!section.is_object()) throw OptionError(file, section_, "expected an object");
  for (auto it = section.begin(); it != section.end(); ++it) {
    const std::string field = section_ + "." + it.key();
    const Entry* e = Find(it.key());
    if (!e) throw OptionError(file, field, "unknown option (known: " + KnownKeys() + ")");
    const std::string wrong_type = Assign(e->ref, it.value());
    if (!wrong_type.empty()) throw OptionError(file, field, "expected " + wrong_type);
    const std::string violation = Violation(*e);
    if (!violation.empty()) throw OptionError(file, field, "expected " + violation);
  }
}

void OptionTable::ReadText(const std::map<std::string, std::string>& values) const {
  for (const auto& [key, text] : values) {
    const Entry* e = Find(key);
    if (!e) {
      throw OptionError(FlagName(key),
                        "not an option of the " + section_ + " stage (known: " + KnownKeys() + ")");
    }
    nlohmann::json value;
    std::string expected;
    if (!ParseText(TypeOf(e->ref), text, &value, &expected)) {
      throw OptionError(FlagName(key), "expected " + expected + ", got \"" + text + "\"");
    }
    const std::string wrong_type = Assign(e->ref, value);
    if (!wrong_type.empty()) throw OptionError(FlagName(key), "expected " + wrong_type);
    const std::string violation = Violation(*e);
    if (!violation.empty()) throw OptionError(FlagName(key), "expected " + violation);
  }
}

std::string OptionTable::Key() const {
  std::string key;
  for (const Entry& e : entries_) {
    key += e.key + "=";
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

std::vector<OptionInfo> OptionTable::Describe() const {
  std::vector<OptionInfo> infos;
  for (const Entry& e : entries_) {
    infos.push_back({section_, e.key, TypeOf(e.ref), e.default_value, e.help, e.choices});
  }
  return infos;
}

}  // namespace internal
}  // namespace mvr
