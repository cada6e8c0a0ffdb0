#include "synth/json_reader.h"

#include <cmath>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"

namespace mvr::synth {
namespace {

std::string TypeName(const nlohmann::json* j) {
  if (!j) return "nothing";
  switch (j->type()) {
    case nlohmann::json::value_t::null:
      return "null";
    case nlohmann::json::value_t::object:
      return "an object";
    case nlohmann::json::value_t::array:
      return "an array";
    case nlohmann::json::value_t::string:
      return "a string";
    case nlohmann::json::value_t::boolean:
      return "a boolean";
    default:
      return "a number";
  }
}

std::string FormatNumber(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) return std::to_string(static_cast<int64_t>(v));
  return FormatDouble(v);
}

bool FreeFormKey(const std::string& key) {
  return key == "comment" || StartsWith(key, "_");
}

void CheckUsed(const nlohmann::json& j, const std::string& path, const JsonContext& ctx) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (FreeFormKey(it.key())) continue;
      const std::string child = path.empty() ? it.key() : path + "." + it.key();
      if (ctx.used.count(child) == 0)
        throw InputError(ctx.file, 0, child, "unknown field (misspelt, or not valid here)");
      CheckUsed(it.value(), child, ctx);
    }
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i)
      CheckUsed(j[i], path + "[" + std::to_string(i) + "]", ctx);
  }
}

}  // namespace

std::string JsonValue::ChildPath(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

void JsonValue::Fail(const std::string& message) const {
  throw InputError(ctx_->file, 0, path_.empty() ? std::string("(top level)") : path_, message);
}

JsonValue JsonValue::operator[](const std::string& key) const {
  if (!IsObject()) Fail("expected an object, got " + TypeName(j_));
  const std::string child = ChildPath(key);
  ctx_->used.insert(child);
  auto it = j_->find(key);
  return JsonValue(it == j_->end() || it->is_null() ? nullptr : &*it, child, ctx_);
}

JsonValue JsonValue::At(size_t i) const {
  if (!IsArray()) Fail("expected an array, got " + TypeName(j_));
  if (i >= j_->size()) Fail("index " + std::to_string(i) + " out of range");
  return JsonValue(&(*j_)[i], path_ + "[" + std::to_string(i) + "]", ctx_);
}

size_t JsonValue::Size() const {
  if (!IsArray()) Fail("expected an array, got " + TypeName(j_));
  return j_->size();
}

std::vector<std::string> JsonValue::Keys() const {
  if (!IsObject()) Fail("expected an object, got " + TypeName(j_));
  std::vector<std::string> keys;
  for (auto it = j_->begin(); it != j_->end(); ++it) {
    if (FreeFormKey(it.key())) continue;
    keys.push_back(it.key());
    ctx_->used.insert(ChildPath(it.key()));
  }
  return keys;
}

double JsonValue::Number() const {
  if (!j_) Fail("missing (expected a number)");
  if (!j_->is_number()) Fail("expected a number, got " + TypeName(j_));
  const double v = j_->get<double>();
  if (!std::isfinite(v)) Fail("expected a finite number");
  return v;
}

double JsonValue::Number(double fallback, double lo, double hi) const {
  const double v = Number(fallback);
  if (!(v >= lo && v <= hi))
    Fail("expected a number in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "], got " +
         FormatNumber(v));
  return v;
}

int JsonValue::Int() const {
  const double v = Number();
  if (v != std::floor(v) || std::abs(v) > 2e9) Fail("expected an integer, got " + FormatNumber(v));
  return static_cast<int>(v);
}

int JsonValue::Int(int fallback, int lo, int hi) const {
  const int v = Exists() ? Int() : fallback;
  if (v < lo || v > hi)
    Fail("expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
         std::to_string(v));
  return v;
}

uint64_t JsonValue::Uint64(uint64_t fallback) const {
  if (!j_) return fallback;
  if (!j_->is_number_integer() ||
      (j_->is_number_integer() && !j_->is_number_unsigned() && j_->get<int64_t>() < 0))
    Fail("expected a non-negative integer, got " + TypeName(j_));
  return j_->get<uint64_t>();
}

bool JsonValue::Bool(bool fallback) const {
  if (!j_) return fallback;
  if (!j_->is_boolean()) Fail("expected true or false, got " + TypeName(j_));
  return j_->get<bool>();
}

std::string JsonValue::String() const {
  if (!j_) Fail("missing (expected a string)");
  if (!j_->is_string()) Fail("expected a string, got " + TypeName(j_));
  return j_->get<std::string>();
}

std::vector<double> JsonValue::Numbers() const {
  if (!j_) Fail("missing (expected an array of numbers)");
  if (!j_->is_array()) Fail("expected an array of numbers, got " + TypeName(j_));
  std::vector<double> v;
  for (size_t i = 0; i < j_->size(); ++i) v.push_back(At(i).Number());
  return v;
}

Eigen::Vector2d JsonValue::Vec2() const {
  const std::vector<double> v = Numbers();
  if (v.size() != 2) Fail("expected 2 numbers, got " + std::to_string(v.size()));
  return Eigen::Vector2d(v[0], v[1]);
}

Eigen::Vector3d JsonValue::Vec3() const {
  const std::vector<double> v = Numbers();
  if (v.size() != 3) Fail("expected 3 numbers, got " + std::to_string(v.size()));
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Eigen::Vector3d JsonValue::Color() const {
  if (IsNumber()) {
    const double g = Number();
    if (g < 0) Fail("a colour must not be negative");
    return Eigen::Vector3d::Constant(g);
  }
  if (IsString()) {
    const std::string s = String();
    if (s.size() != 7 || s[0] != '#') Fail("expected a colour \"#rrggbb\", got \"" + s + "\"");
    Eigen::Vector3d c;
    for (int i = 0; i < 3; ++i) {
      int v = 0;
      for (int k = 0; k < 2; ++k) {
        const char ch =
            static_cast<char>(std::tolower(static_cast<unsigned char>(s[1 + 2 * i + k])));
        int d;
        if (ch >= '0' && ch <= '9') {
          d = ch - '0';
        } else if (ch >= 'a' && ch <= 'f') {
          d = 10 + ch - 'a';
        } else {
          Fail("expected a colour \"#rrggbb\", got \"" + s + "\"");
        }
        v = v * 16 + d;
      }
      c[i] = std::pow(v / 255.0, 2.2);
    }
    return c;
  }
  if (!IsArray())
    Fail("expected a colour ([r, g, b], a number or \"#rrggbb\"), got " + TypeName(j_));
  const Eigen::Vector3d c = Vec3();
  if (c.minCoeff() < 0) Fail("a colour must not be negative");
  return c;
}

nlohmann::json ParseJsonText(const std::string& text, const std::string& file) {
  try {
    return nlohmann::json::parse(text, nullptr, true, /*ignore_comments=*/true);
  } catch (const nlohmann::json::parse_error& e) {
    // Line of the byte where parsing stopped.
    int line = 1;
    const size_t end = std::min(text.size(), e.byte > 0 ? e.byte - 1 : 0);
    for (size_t i = 0; i < end; ++i) line += text[i] == '\n';
    std::string what = e.what();
    const size_t pos = what.find("syntax error");
    throw InputError(file, line, "",
                     "invalid JSON: " + (pos != std::string::npos ? what.substr(pos) : what));
  } catch (const nlohmann::json::exception& e) {
    // Not a parse_error: a number beyond double's range ("1e400", out_of_range.406).
    throw InputError(file, 0, "", std::string("invalid JSON: ") + e.what());
  }
}

void CheckAllFieldsUsed(const nlohmann::json& root, const JsonContext& context) {
  CheckUsed(root, "", context);
}

}  // namespace mvr::synth
