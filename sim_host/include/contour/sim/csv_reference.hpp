// A user contour from a CSV file into a SampledReference or a CompactReference (host
// side): the library's reader (contour/contour_csv.hpp, whose rules and numbers are the
// controller's own) over a std::istream, with a message that names the line, the column
// and the problem, e.g. "line 17, column qx: not a number ('abc')". See contour_csv.hpp
// for the format and the rules. The report's status index is the line, except for
// capacity_exceeded, whose index is the capacity as everywhere in the library. On error
// the reference is left as it was.
#pragma once

#include <contour/contour_csv.hpp>
#include <contour/reference.hpp>
#include <contour/status.hpp>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <istream>
#include <ostream>
#include <string>
#include <string_view>

namespace contour::sim {

inline constexpr std::string_view csv_reference_header = csv_contour_header;

using CsvReferenceOptions = CsvContourOptions;

struct CsvReferenceReport {
  Status status;
  std::int32_t line = 0;     // 1-based line of the file the error is about; 0 when none
  std::string column;        // the column's header name; empty when the error is not about one
  std::string message;       // "line 17, column qx: not a number ('abc')"; "ok, N samples"
  std::int32_t samples = 0;  // samples read (on success); a file's length when it has too many
  CsvContourResult detail;   // the library's result, with its problem and values
  [[nodiscard]] bool ok() const { return status.ok(); }
};

namespace detail {

// The bytes of a std::istream for the library's reader.
class IstreamSource {
 public:
  explicit IstreamSource(std::istream& in) : in_(in) {}
  [[nodiscard]] std::int32_t read(char* buffer, std::int32_t capacity) {
    in_.read(buffer, capacity);
    const auto got = static_cast<std::int32_t>(in_.gcount());
    return got > 0 || in_.eof() ? got : -1;
  }
  [[nodiscard]] bool rewind() {
    in_.clear();
    in_.seekg(0);
    return static_cast<bool>(in_);
  }

 private:
  std::istream& in_;
};

inline std::string format_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

// What the problem is, in words, with its values.
inline std::string csv_what(const CsvContourResult& r) {
  const std::string header = "'" + std::string(csv_contour_header) + "'";
  const std::string field = r.field;
  const double* v = r.value;
  switch (r.problem) {
    case CsvProblem::empty_file: return "empty file, expected the header " + header;
    case CsvProblem::missing_header: return "missing header, the first line must be " + header;
    case CsvProblem::wrong_header: return "header reads '" + field + "', expected " + header;
    case CsvProblem::header_too_long: return "header has more than 8 columns, expected " + header;
    case CsvProblem::line_too_long: return "longer than " + std::to_string(r.count) + " characters";
    case CsvProblem::column_count:
      return "expected 8 columns (" + std::string(csv_contour_header) + "), found " + std::to_string(r.count);
    case CsvProblem::not_a_number: return "not a number ('" + field + "')";
    case CsvProblem::not_finite: return "not a finite number ('" + field + "')";
    case CsvProblem::beyond_scalar_range: return "value " + format_number(v[0]) + " is out of the range of the scalar type";
    case CsvProblem::quaternion_not_unit:
      return "quaternion (qw, qx, qy, qz) has norm " + format_number(v[0]) + ", not 1 within " + format_number(v[1]);
    case CsvProblem::time_not_increasing:
      return "time " + format_number(v[0]) + " s does not increase (previous " + format_number(v[1]) + " s)";
    case CsvProblem::step_not_uniform:
      return "time step " + format_number(v[0]) + " s differs from the first step " + format_number(v[1]) +
             " s; the samples must be uniformly spaced";
    case CsvProblem::off_grid:
      return "time " + format_number(v[0]) + " s is " + format_number(v[1]) +
             " s off the uniform grid t0 + k dt (dt = " + format_number(v[2]) + " s)";
    case CsvProblem::too_few_rows:
      return "end of file after " + std::to_string(r.count) + " data rows; a reference needs at least 2";
    case CsvProblem::too_many_rows:
      if (r.samples > 0) {
        return std::to_string(r.samples) + " samples, more than " + std::to_string(r.count) +
               ", the capacity of the reference";
      }
      return "more than " + std::to_string(r.count) + " samples, the capacity of the reference";
    case CsvProblem::too_many_codes:
      return "the contour's codes need " + format_number(v[0]) + " bytes (" + format_number(v[1]) +
             " of its " + std::to_string(r.samples) + " samples in blocks whose orientation varies), more than " +
             std::to_string(r.count) + ", the code capacity of the reference";
    case CsvProblem::not_stored: return std::string("internal error: ") + r.status.message();
    default: return csv_problem_name(r.problem);
  }
}

inline CsvReferenceReport csv_report(const CsvContourResult& r) {
  CsvReferenceReport report;
  report.status = r.status;
  report.line = r.line;
  report.column = csv_column_name(r.column);
  report.samples = r.samples;
  report.detail = r;
  if (r.ok()) {
    report.message = "ok, " + std::to_string(r.samples) + " samples";
  } else {
    report.message = (r.line > 0 ? "line " + std::to_string(r.line) : std::string("file")) +
                     (report.column.empty() ? std::string() : ", column " + report.column) + ": " + csv_what(r);
  }
  return report;
}

}  // namespace detail

// Read a contour from `in` into `out` (see the top of this file).
template <typename Reference>
[[nodiscard]] CsvReferenceReport read_csv_reference(std::istream& in, Reference& out,
                                                    const CsvReferenceOptions& options = {}) {
  detail::IstreamSource source(in);
  return detail::csv_report(read_csv_contour(source, out, options));
}

// Read a contour from the file at `path`; invalid_argument (line 0) if it cannot be opened.
template <typename Reference>
[[nodiscard]] CsvReferenceReport load_csv_reference(const std::string& path, Reference& out,
                                                    const CsvReferenceOptions& options = {}) {
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) {
    CsvReferenceReport r;
    r.status = Status(StatusCode::invalid_argument, 0);
    r.message = "file: cannot open '" + path + "'";
    return r;
  }
  return read_csv_reference(in, out, options);
}

// Write `ref`'s samples as a contour file (the header, then t,x,y,z,qw,qx,qy,qz a row
// at 17 significant digits: read_csv_reference gives the samples back to the rounding of
// S); velocities are not written (the reader fits them). False when the stream fails.
template <typename S>
[[nodiscard]] bool write_csv_reference(const ReferenceView<S>& ref, std::ostream& out) {
  out << csv_reference_header << "\n";
  char line[256];
  for (std::int32_t k = 0; k < ref.size(); ++k) {
    const Vec3<S> p = ref.sample_position(k);
    const Quat<S> q = ref.sample_orientation(k);
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", double(ref.time(k)),
                  double(p.x()), double(p.y()), double(p.z()), double(q.w()), double(q.x()), double(q.y()),
                  double(q.z()));
    out << line;
  }
  return bool(out);
}

}  // namespace contour::sim
