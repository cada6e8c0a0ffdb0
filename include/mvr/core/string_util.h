#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace mvr {

std::string Trim(std::string_view s);
// Splits on any of the delimiter characters; empty tokens are dropped when skip_empty.
std::vector<std::string> Split(std::string_view s, std::string_view delimiters,
                               bool skip_empty = true);
bool StartsWith(std::string_view s, std::string_view prefix);
bool EndsWith(std::string_view s, std::string_view suffix);
std::string ToLower(std::string_view s);
std::string ToUpper(std::string_view s);
// Strict parses: the whole token must be a number (no trailing characters); false otherwise.
bool ParseDouble(std::string_view token, double* value);
bool ParseInt64(std::string_view token, int64_t* value);
bool ParseUint64(std::string_view token, uint64_t* value);
// Shortest text that reads back to exactly the same double (17 significant digits, like COLMAP).
std::string FormatDouble(double value);

}  // namespace mvr
