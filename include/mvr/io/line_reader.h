// Reads a text file line by line, remembering the line number, so that parse errors can name the
// file, line and field (InputError).
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "mvr/core/error.h"

namespace mvr {

class LineReader {
 public:
  // Throws InputError if the file cannot be opened.
  explicit LineReader(std::string path);

  // Next line (without the newline or a trailing '\r'); false at the end of the file.
  bool Next(std::string* line);
  // Next line that is neither empty nor a comment ('#' first non-blank character).
  bool NextData(std::string* line);
  int line_number() const { return line_number_; }
  const std::string& path() const { return path_; }

  [[noreturn]] void Fail(const std::string& field, const std::string& message) const {
    throw InputError(path_, line_number_, field, message);
  }

  // Token parsers that fail with the field name on a malformed value (for ParseDouble also nan
  // and inf).
  double ParseDouble(const std::string& token, const std::string& field) const;
  int64_t ParseInt(const std::string& token, const std::string& field) const;
  uint64_t ParseUint(const std::string& token, const std::string& field) const;

 private:
  std::string path_;
  std::ifstream in_;
  int line_number_ = 0;
};

}  // namespace mvr
