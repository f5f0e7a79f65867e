// Strict parsing of numbers from text lines, shared by the host tools.
#pragma once

#include <contour/status.hpp>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string_view>

namespace contour::sim {

// Splits `line` at `separator` (or at runs of blanks when separator is ' ') and parses
// each field as a finite double. On success `count` is the number of fields. Errors
// name the 0-based field: malformed_input (not a number, or more than `capacity`
// fields; index = capacity then) or non_finite_input (nan, inf, overflow).
[[nodiscard]] inline Status parse_numbers(std::string_view line, char separator, double* out,
                                          int capacity, int& count) {
  count = 0;
  std::size_t pos = 0;
  const auto is_blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (true) {
    if (separator == ' ') {
      while (pos < line.size() && is_blank(line[pos])) ++pos;
      if (pos == line.size()) return Status::success();
    }
    std::size_t end = pos;
    if (separator == ' ') {
      while (end < line.size() && !is_blank(line[end])) ++end;
    } else {
      end = line.find(separator, pos);
      if (end == std::string_view::npos) end = line.size();
    }
    std::string_view field = line.substr(pos, end - pos);
    while (!field.empty() && is_blank(field.front())) field.remove_prefix(1);
    while (!field.empty() && is_blank(field.back())) field.remove_suffix(1);
    if (count == capacity) return Status(StatusCode::malformed_input, capacity);
    char buffer[64];
    if (field.empty() || field.size() >= sizeof buffer) return Status(StatusCode::malformed_input, count);
    field.copy(buffer, field.size());
    buffer[field.size()] = '\0';
    char* parsed_end = nullptr;
    errno = 0;
    const double value = std::strtod(buffer, &parsed_end);
    if (parsed_end != buffer + field.size()) return Status(StatusCode::malformed_input, count);
    if (!std::isfinite(value) || errno == ERANGE) return Status(StatusCode::non_finite_input, count);
    out[count++] = value;
    if (end >= line.size()) return Status::success();
    pos = end + 1;
  }
}

}  // namespace contour::sim
