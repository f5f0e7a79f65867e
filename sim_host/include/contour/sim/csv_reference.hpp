// A user contour from a CSV file into a SampledReference (host side).
//
// Format: the exact header line
//     t,x,y,z,qw,qx,qy,qz
// then one sample a line: time in seconds, TCP position in metres, orientation as a
// unit quaternion (w first). CRLF line ends and a UTF-8 byte-order mark are accepted;
// blank lines only at the end. The reference grid is uniform (t_k = t0 + k dt), so the
// times must strictly increase and be uniformly spaced: each step within
// time_tolerance * dt of the first step (this names the row of a gap or a jitter), and
// each time within time_tolerance * dt of the grid through the first and last times
// (this names the first row of a slow drift). The file holds no velocities: they come
// from the C2 spline fit of the positions (SampledReference::fit_velocities). The whole
// file is scored (metric range = every sample).
//
// Errors never truncate: a file with more samples than the reference holds is
// capacity_exceeded. The report names the 1-based line of the file and the column, e.g.
// "line 17, column qx: not a number ('abc')". Its status index is that line, except for
// capacity_exceeded, whose index is the capacity as everywhere in the library. On error
// the reference is left as it was (every check runs before it is touched).
#pragma once

#include <contour/reference.hpp>
#include <contour/rotation.hpp>
#include <contour/sim/text.hpp>
#include <contour/status.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <istream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace contour::sim {

inline constexpr std::string_view csv_reference_header = "t,x,y,z,qw,qx,qy,qz";
inline constexpr std::array<const char*, 8> csv_reference_columns = {"t", "x", "y", "z", "qw", "qx", "qy", "qz"};

struct CsvReferenceOptions {
  // Allowed deviation of each time from the uniform grid, as a fraction of dt. The
  // default passes times printed with 3 or more digits beyond the resolution of dt.
  double time_tolerance = 1e-3;
};

struct CsvReferenceReport {
  Status status;
  std::int32_t line = 0;     // 1-based line of the file the error is about; 0 when none
  std::string column;        // the column's header name; empty when the error is not about one
  std::string message;       // "line 17, column qx: not a number ('abc')"; "ok, N samples"
  std::int32_t samples = 0;  // samples read (on success)
  [[nodiscard]] bool ok() const { return status.ok(); }
};

namespace detail {

struct CsvRow {
  std::array<double, 8> values{};
  std::int32_t line = 0;
};

inline CsvReferenceReport csv_error(StatusCode code, std::int32_t line, std::string column, const std::string& what,
                                    std::int32_t index) {
  CsvReferenceReport r;
  r.status = Status(code, index);
  r.line = line;
  r.column = std::move(column);
  r.message = (line > 0 ? "line " + std::to_string(line) : std::string("file")) +
              (r.column.empty() ? std::string() : ", column " + r.column) + ": " + what;
  return r;
}
inline CsvReferenceReport csv_error(StatusCode code, std::int32_t line, std::string column, const std::string& what) {
  return csv_error(code, line, std::move(column), what, line);
}

// The i-th comma-separated field of line (i counted from 0; empty past the last), for
// messages.
inline std::string_view csv_field(std::string_view line, int i) {
  std::size_t begin = 0;
  for (int k = 0; k < i; ++k) {
    const std::size_t comma = line.find(',', begin);
    if (comma == std::string_view::npos) return std::string_view();
    begin = comma + 1;
  }
  const std::size_t end = line.find(',', begin);
  return line.substr(begin, end == std::string_view::npos ? std::string_view::npos : end - begin);
}

inline std::string format_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

inline CsvReferenceReport check_header(std::string_view line) {
  if (line == csv_reference_header) return CsvReferenceReport{};
  int count = 0;
  double values[8];
  if (parse_numbers(line, ',', values, 8, count).ok()) {
    return csv_error(StatusCode::malformed_input, 1, "",
                     "missing header, the first line must be '" + std::string(csv_reference_header) + "'");
  }
  for (int i = 0; i < 8; ++i) {
    const std::string_view field = csv_field(line, i);
    if (field != csv_reference_columns[static_cast<std::size_t>(i)]) {
      return csv_error(StatusCode::malformed_input, 1, csv_reference_columns[static_cast<std::size_t>(i)],
                       "header reads '" + std::string(field) + "', expected '" + std::string(csv_reference_header) +
                           "'");
    }
  }
  return csv_error(StatusCode::malformed_input, 1, "",
                   "header has more than 8 columns, expected '" + std::string(csv_reference_header) + "'");
}

// Parse and check every row (everything but the capacity's use) into rows. S sets
// the quaternion tolerance and the range of representable values.
template <typename S>
CsvReferenceReport read_csv_rows(std::istream& in, std::int32_t capacity, const CsvReferenceOptions& options,
                                 std::vector<CsvRow>& rows) {
  if (!(options.time_tolerance > 0.0 && options.time_tolerance < 0.5)) {
    return csv_error(StatusCode::invalid_argument, 0, "", "time_tolerance must lie in (0, 0.5)");
  }
  std::string text;
  std::int32_t line = 0;
  std::int32_t blank_line = 0;  // first blank line after the data began, if any
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::string_view view(text);
    if (line == 1) {
      if (view.substr(0, 3) == "\xEF\xBB\xBF") view.remove_prefix(3);
      const CsvReferenceReport header = check_header(view);
      if (!header.ok()) return header;
      continue;
    }
    if (view.find_first_not_of(" \t") == std::string_view::npos) {
      if (blank_line == 0) blank_line = line;
      continue;
    }
    if (blank_line != 0) return csv_error(StatusCode::malformed_input, blank_line, "", "blank line inside the data");
    std::int32_t fields = 1;
    for (const char c : view) fields += c == ',' ? 1 : 0;
    if (fields != 8) {
      return csv_error(StatusCode::malformed_input, line, "",
                       "expected 8 columns (" + std::string(csv_reference_header) + "), found " +
                           std::to_string(fields));
    }
    if (static_cast<std::int32_t>(rows.size()) == capacity) {
      return csv_error(StatusCode::capacity_exceeded, line, "",
                       "more than " + std::to_string(capacity) + " samples, the capacity of the reference", capacity);
    }
    CsvRow row;
    row.line = line;
    int count = 0;
    const Status parsed = parse_numbers(view, ',', row.values.data(), 8, count);
    if (!parsed.ok()) {
      const int i = parsed.index();
      const std::string field(csv_field(view, i));
      const std::string what = parsed.code() == StatusCode::non_finite_input
                                   ? "not a finite number ('" + field + "')"
                               : field.find_first_not_of(" \t") == std::string::npos ? std::string("empty field")
                                                                                     : "not a number ('" + field + "')";
      return csv_error(parsed.code(), line, csv_reference_columns[static_cast<std::size_t>(i)], what);
    }
    for (int i = 0; i < 8; ++i) {
      if (!std::isfinite(static_cast<S>(row.values[static_cast<std::size_t>(i)]))) {
        return csv_error(StatusCode::non_finite_input, line, csv_reference_columns[static_cast<std::size_t>(i)],
                         "value " + format_number(row.values[static_cast<std::size_t>(i)]) +
                             " is out of the range of the scalar type");
      }
    }
    const Quat<S> q(static_cast<S>(row.values[4]), static_cast<S>(row.values[5]), static_cast<S>(row.values[6]),
                    static_cast<S>(row.values[7]));
    if (!is_unit(q, unit_quaternion_tolerance<S>())) {
      return csv_error(StatusCode::not_unit_quaternion, line, "qw",
                       "quaternion (qw, qx, qy, qz) has norm " + format_number(static_cast<double>(q.norm())) +
                           ", not 1 within " + format_number(static_cast<double>(unit_quaternion_tolerance<S>())));
    }
    if (!rows.empty()) {
      const double t = row.values[0], previous = rows.back().values[0];
      if (!(t > previous)) {
        return csv_error(StatusCode::time_not_increasing, line, "t",
                         "time " + format_number(t) + " s does not increase (previous " + format_number(previous) +
                             " s)");
      }
      if (rows.size() >= 2) {
        const double first_step = rows[1].values[0] - rows[0].values[0];
        const double step = t - previous;
        if (std::abs(step - first_step) > options.time_tolerance * first_step) {
          return csv_error(StatusCode::out_of_range, line, "t",
                           "time step " + format_number(step) + " s differs from the first step " +
                               format_number(first_step) + " s; the samples must be uniformly spaced");
        }
      }
    }
    rows.push_back(row);
  }
  if (line == 0) {
    return csv_error(StatusCode::empty_input, 1, "",
                     "empty file, expected the header '" + std::string(csv_reference_header) + "'");
  }
  if (rows.size() < 2) {
    return csv_error(StatusCode::empty_input, line + 1, "",
                     "end of file after " + std::to_string(rows.size()) +
                         " data rows; a reference needs at least 2");
  }
  const double t0 = rows.front().values[0];
  const double dt = (rows.back().values[0] - t0) / static_cast<double>(rows.size() - 1);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const double off = rows[k].values[0] - (t0 + static_cast<double>(k) * dt);
    if (std::abs(off) > options.time_tolerance * dt) {
      return csv_error(StatusCode::out_of_range, rows[k].line, "t",
                       "time " + format_number(rows[k].values[0]) + " s is " + format_number(off) +
                           " s off the uniform grid t0 + k dt (dt = " + format_number(dt) + " s)");
    }
  }
  CsvReferenceReport ok;
  ok.samples = static_cast<std::int32_t>(rows.size());
  ok.message = "ok, " + std::to_string(rows.size()) + " samples";
  return ok;
}

}  // namespace detail

// Read a contour from `in` into `out` (see the top of this file).
template <typename S, std::int32_t N>
[[nodiscard]] CsvReferenceReport read_csv_reference(std::istream& in, SampledReference<S, N>& out,
                                                    const CsvReferenceOptions& options = {}) {
  std::vector<detail::CsvRow> rows;
  CsvReferenceReport report = detail::read_csv_rows<S>(in, N, options, rows);
  if (!report.ok()) return report;
  const double t0 = rows.front().values[0];
  const double dt = (rows.back().values[0] - t0) / static_cast<double>(rows.size() - 1);
  // Every value was checked above; a failure below is a broken invariant of this
  // reader, reported (with an emptied reference) rather than asserted.
  const auto fail = [&](Status s, std::int32_t line) {
    out.reset(S(0), S(1)).ignore();
    return detail::csv_error(s.code(), line, "", std::string("internal error: ") + s.message());
  };
  Status s = out.reset(static_cast<S>(t0), static_cast<S>(dt));
  if (!s.ok()) return fail(s, rows.front().line);
  for (const detail::CsvRow& row : rows) {
    const auto& v = row.values;
    // The position goes in as double: the reference keeps its digits relative to its origin.
    s = out.push_back(Vec3<double>(v[1], v[2], v[3]), Vec3<S>::Zero(),
                      Quat<S>(static_cast<S>(v[4]), static_cast<S>(v[5]), static_cast<S>(v[6]), static_cast<S>(v[7])));
    if (!s.ok()) return fail(s, row.line);
  }
  s = out.fit_velocities();
  if (s.ok()) s = out.finalize();
  if (!s.ok()) return fail(s, 0);
  return report;
}

// Read a contour from the file at `path`; invalid_argument (line 0) if it cannot be opened.
template <typename S, std::int32_t N>
[[nodiscard]] CsvReferenceReport load_csv_reference(const std::string& path, SampledReference<S, N>& out,
                                                    const CsvReferenceOptions& options = {}) {
  std::ifstream in(path);
  if (!in.is_open()) return detail::csv_error(StatusCode::invalid_argument, 0, "", "cannot open '" + path + "'");
  return read_csv_reference(in, out, options);
}

}  // namespace contour::sim
