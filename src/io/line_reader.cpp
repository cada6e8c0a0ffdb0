#include "mvr/io/line_reader.h"

#include <cmath>

#include "mvr/core/string_util.h"

namespace mvr {

LineReader::LineReader(std::string path) : path_(std::move(path)), in_(path_) {
  if (!in_) throw InputError(path_, "cannot open file");
}

bool LineReader::Next(std::string* line) {
  if (!std::getline(in_, *line)) return false;
  ++line_number_;
  if (!line->empty() && line->back() == '\r') line->pop_back();
  return true;
}

bool LineReader::NextData(std::string* line) {
  while (Next(line)) {
    size_t i = 0;
    while (i < line->size() && ((*line)[i] == ' ' || (*line)[i] == '\t')) ++i;
    if (i == line->size() || (*line)[i] == '#') continue;
    return true;
  }
  return false;
}

double LineReader::ParseDouble(const std::string& token, const std::string& field) const {
  double v;
  if (!mvr::ParseDouble(token, &v)) Fail(field, "expected a number, got '" + token + "'");
  // No text format read through here has a field where nan or inf means something: such a value
  // is damage, and would poison every computation that reaches it.
  if (!std::isfinite(v)) Fail(field, "expected a finite number, got '" + token + "'");
  return v;
}

int64_t LineReader::ParseInt(const std::string& token, const std::string& field) const {
  int64_t v;
  if (!mvr::ParseInt64(token, &v)) Fail(field, "expected an integer, got '" + token + "'");
  return v;
}

uint64_t LineReader::ParseUint(const std::string& token, const std::string& field) const {
  uint64_t v;
  if (!mvr::ParseUint64(token, &v)) {
    Fail(field, "expected a non-negative integer, got '" + token + "'");
  }
  return v;
}

}  // namespace mvr
