// Typed access to a parsed JSON document with error messages that name the file and the field
// path ("objects[2].material.shininess: expected a number"), and a check that every field of the
// document was read (a misspelt field is an error, not silently ignored). Internal to synth.
#pragma once

#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace mvr::synth {

struct JsonContext {
  std::string file;
  std::set<std::string> used;  // paths of the object fields that were looked up
};

class JsonValue {
 public:
  JsonValue(const nlohmann::json* value, std::string path, JsonContext* context)
      : j_(value), path_(std::move(path)), ctx_(context) {}

  bool Exists() const { return j_ != nullptr; }
  // Fails with "missing (what)" unless the value exists; returns itself.
  const JsonValue& Required(const std::string& what) const {
    if (!j_) Fail("missing (" + what + ")");
    return *this;
  }
  bool IsObject() const { return j_ && j_->is_object(); }
  bool IsArray() const { return j_ && j_->is_array(); }
  bool IsString() const { return j_ && j_->is_string(); }
  bool IsNumber() const { return j_ && j_->is_number(); }
  const std::string& path() const { return path_; }

  // Field `key` of an object (fails if this is not an object); a missing field gives a value for
  // which Exists() is false.
  JsonValue operator[](const std::string& key) const;
  // Element i of an array.
  JsonValue At(size_t i) const;
  size_t Size() const;                    // array length (fails if not an array)
  std::vector<std::string> Keys() const;  // object keys in document order (marks them used)

  double Number() const;  // required
  double Number(double fallback) const { return Exists() ? Number() : fallback; }
  // A number in [lo, hi]; fails naming the range otherwise.
  double Number(double fallback, double lo, double hi) const;
  int Int() const;
  int Int(int fallback, int lo, int hi) const;
  uint64_t Uint64(uint64_t fallback) const;
  bool Bool(bool fallback) const;
  std::string String() const;
  std::string String(const std::string& fallback) const { return Exists() ? String() : fallback; }
  Eigen::Vector2d Vec2() const;
  Eigen::Vector2d Vec2(const Eigen::Vector2d& fallback) const {
    return Exists() ? Vec2() : fallback;
  }
  Eigen::Vector3d Vec3() const;
  Eigen::Vector3d Vec3(const Eigen::Vector3d& fallback) const {
    return Exists() ? Vec3() : fallback;
  }
  // A colour: [r, g, b] linear in [0, 1], a single number (grey), or "#rrggbb" (sRGB, decoded
  // with gamma 2.2).
  Eigen::Vector3d Color() const;
  Eigen::Vector3d Color(const Eigen::Vector3d& fallback) const {
    return Exists() ? Color() : fallback;
  }
  std::vector<double> Numbers() const;  // array of numbers

  [[noreturn]] void Fail(const std::string& message) const;

 private:
  std::string ChildPath(const std::string& key) const;
  const nlohmann::json* j_;
  std::string path_;
  JsonContext* ctx_;
};

// Parses text (comments allowed); a syntax error throws InputError with the line number.
nlohmann::json ParseJsonText(const std::string& text, const std::string& file);
// Throws InputError for the first object field (in document order) that was never looked up.
// Fields named "comment" or starting with "_" are free-form and always allowed.
void CheckAllFieldsUsed(const nlohmann::json& root, const JsonContext& context);

}  // namespace mvr::synth
