// The three kinds of failure, kept apart (see README "Errors"):
//  * bad input or options -> an exception derived from mvr::Error, whose message names the file,
//    line and field so a user can act on it;
//  * "could not estimate" (RANSAC found nothing, an image did not register) -> a normal return
//    value (bool, or a Report with success = false), never an exception;
//  * a broken internal invariant -> MVR_CHECK, which throws InternalError (not abort(), so that a
//    host process survives and the message reaches the user).
#pragma once

#include <stdexcept>
#include <string>

namespace mvr {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Malformed or unreadable input. what() reads "FILE:LINE: FIELD: MESSAGE" with the parts that are
// known (line 0 = unknown, empty field = none).
class InputError : public Error {
 public:
  InputError(std::string file, int line, std::string field, const std::string& message);
  InputError(std::string file, const std::string& message) : InputError(file, 0, "", message) {}
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_;
  int line_;
  std::string field_;
};

// An option that fails its Check(): what() reads "option FIELD: MESSAGE", or for an option read
// from a config file "FILE: option FIELD: MESSAGE". Either is a usage error (the same exit code).
class OptionError : public Error {
 public:
  OptionError(const std::string& field, const std::string& message);
  OptionError(const std::string& file, const std::string& field, const std::string& message);
  const std::string& field() const { return field_; }
  const std::string& file() const { return file_; }  // "" when not from a file
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  std::string field_;
  std::string message_;
};

// A broken internal invariant: a bug in mvrecon, not in the input.
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

[[noreturn]] void ThrowCheckFailure(const char* expr, const char* file, int line,
                                    const std::string& message);

}  // namespace mvr

#define MVR_CHECK(cond)                                                              \
  do {                                                                               \
    if (!(cond)) ::mvr::ThrowCheckFailure(#cond, __FILE__, __LINE__, std::string()); \
  } while (0)

#define MVR_CHECK_MSG(cond, msg)                                             \
  do {                                                                       \
    if (!(cond)) ::mvr::ThrowCheckFailure(#cond, __FILE__, __LINE__, (msg)); \
  } while (0)

// Validates one field of an Options struct inside its Check(): throws OptionError naming it.
#define MVR_CHECK_OPTION(cond, field, msg)                 \
  do {                                                     \
    if (!(cond)) throw ::mvr::OptionError((field), (msg)); \
  } while (0)
