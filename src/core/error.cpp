#include "mvr/core/error.h"

namespace mvr {
namespace {

std::string FormatInputError(const std::string& file, int line, const std::string& field,
                             const std::string& message) {
  std::string s = file.empty() ? std::string("<input>") : file;
  if (line > 0) s += ":" + std::to_string(line);
  s += ": ";
  if (!field.empty()) s += field + ": ";
  s += message;
  return s;
}

}  // namespace

InputError::InputError(std::string file, int line, std::string field, const std::string& message)
    : Error(FormatInputError(file, line, field, message)),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)) {}

OptionError::OptionError(const std::string& field, const std::string& message)
    : Error("option " + field + ": " + message), field_(field), message_(message) {}

OptionError::OptionError(const std::string& file, const std::string& field,
                         const std::string& message)
    : Error(file + ": option " + field + ": " + message),
      file_(file),
      field_(field),
      message_(message) {}

void ThrowCheckFailure(const char* expr, const char* file, int line, const std::string& message) {
  std::string s = std::string("internal error (a bug in mvrecon): check failed: ") + expr + " at " +
                  file + ":" + std::to_string(line);
  if (!message.empty()) s += ": " + message;
  throw InternalError(s);
}

}  // namespace mvr
