// A contour from CSV text into a SampledReference or a CompactReference (reference.hpp):
// the rules a file must meet, the same on the host (sim_host's load_csv_reference) and on
// the controller (a file read over a link at run time). No heap: the text comes a line at
// a time from a byte source (byte_source.hpp), which a port implements (semihosting file
// I/O under QEMU; a UART or fieldbus driver on a controller).
//
// Format: the exact header line
//     t,x,y,z,qw,qx,qy,qz
// then one sample a line: time in seconds, TCP position in metres, orientation as a
// unit quaternion (w first). CRLF line ends and a UTF-8 byte-order mark are accepted;
// blank lines only at the end; a line holds at most csv_line_capacity - 1 characters.
// Numbers are read by parse_decimal (decimal.hpp), so both sides get the same bits.
// The reference grid is uniform (t_k = t0 + k dt), so the times must strictly increase
// and be uniformly spaced: each step within time_tolerance * dt of the first step (this
// names the row of a gap or a jitter), and each time within time_tolerance * dt of the
// grid through the first and last times (this names the first row of a slow drift). The
// file holds no velocities: they come from the C2 spline fit of the positions
// (SampledReference::fit_velocities). The whole file is scored (metric range = every
// sample).
//
// The reader makes three passes over the source (the checks of every line; the grid;
// the samples into the reference), so a source must be able to start again
// (its rewind()). Errors never truncate and never leave a partial reference: every
// check runs before the reference is touched, and a file with more samples than the
// reference holds is capacity_exceeded, with the file's length when the rest of it (counted,
// not checked) ends within about 16 times the capacity; so is a file whose codes a
// CompactReference's pool cannot hold (too_many_codes: the bytes it needs, counted in the
// grid pass). A result names the 1-based line of the file, the column and the problem;
// its status index is that line, except for capacity_exceeded, whose index is the
// capacity (of samples, or the code pool's bytes) as everywhere in the library.
#pragma once

#include <contour/byte_source.hpp>
#include <contour/decimal.hpp>
#include <contour/reference.hpp>
#include <contour/rotation.hpp>
#include <contour/status.hpp>

#include <cmath>
#include <cstdint>
#include <limits>

namespace contour {

inline constexpr char csv_contour_header[] = "t,x,y,z,qw,qx,qy,qz";
inline constexpr int csv_contour_columns = 8;
// The reader's line buffer: a line holds at most csv_line_capacity - 1 characters (a
// '\r' before its '\n' counted, the '\n' not), so the buffer keeps the NUL too.
inline constexpr std::int32_t csv_line_capacity = 256;

// The header name of column i (0..7), or "" for any other i.
[[nodiscard]] inline const char* csv_column_name(int i) {
  constexpr const char* names[csv_contour_columns] = {"t", "x", "y", "z", "qw", "qx", "qy", "qz"};
  return i >= 0 && i < csv_contour_columns ? names[i] : "";
}

// What is wrong with a file; the values a result carries for each are said beside it.
enum class CsvProblem : std::uint8_t {
  none,
  bad_option,           // time_tolerance outside (0, 0.5)
  cannot_read,          // the source failed (line 0 when it could not start)
  empty_file,           // line 1
  missing_header,       // the first line is numbers
  wrong_header,         // column: the first one that differs; field: what it reads
  header_too_long,      // more than the 8 columns
  line_too_long,        // count: csv_line_capacity - 1
  blank_line_inside,    // a blank line followed by data
  column_count,         // count: the columns found
  empty_field,          // column
  not_a_number,         // column, field
  not_finite,           // column, field: nan, inf, or beyond double
  beyond_scalar_range,  // column, value[0]: finite in double, not in the scalar type
  quaternion_not_unit,  // column qw; value[0]: the norm, value[1]: the tolerance
  time_not_increasing,  // value[0]: t, value[1]: the previous t
  step_not_uniform,     // value[0]: the step, value[1]: the first step
  off_grid,             // value[0]: t, value[1]: its offset from the grid, value[2]: dt
  too_few_rows,         // count: the data rows (fewer than 2)
  too_many_rows,        // count: the capacity; samples: the data rows of the whole file
                        // (those beyond the capacity counted, not checked; 0, unknown,
                        // when the source failed or went on past about 16 x the capacity)
  too_many_codes,       // a CompactReference whose code pool cannot hold the contour:
                        // line: the first row of the first block that does not fit;
                        // count: the pool's bytes (CodeBytes); value[0]: the bytes the
                        // contour's codes need; value[1]: its samples in blocks whose
                        // orientation varies; samples: the data rows
  not_stored,           // the reference refused a checked sample (status says why)
};

// A short description of the problem, for messages.
[[nodiscard]] inline const char* csv_problem_name(CsvProblem p) {
  switch (p) {
    case CsvProblem::none: return "ok";
    case CsvProblem::bad_option: return "time_tolerance must lie in (0, 0.5)";
    case CsvProblem::cannot_read: return "cannot read the contour";
    case CsvProblem::empty_file: return "empty file";
    case CsvProblem::missing_header: return "missing header";
    case CsvProblem::wrong_header: return "wrong header";
    case CsvProblem::header_too_long: return "header has more than 8 columns";
    case CsvProblem::line_too_long: return "line too long";
    case CsvProblem::blank_line_inside: return "blank line inside the data";
    case CsvProblem::column_count: return "wrong number of columns";
    case CsvProblem::empty_field: return "empty field";
    case CsvProblem::not_a_number: return "not a number";
    case CsvProblem::not_finite: return "not a finite number";
    case CsvProblem::beyond_scalar_range: return "out of the range of the scalar type";
    case CsvProblem::quaternion_not_unit: return "quaternion not unit";
    case CsvProblem::time_not_increasing: return "time does not increase";
    case CsvProblem::step_not_uniform: return "time step not uniform";
    case CsvProblem::off_grid: return "time off the uniform grid";
    case CsvProblem::too_few_rows: return "fewer than 2 data rows";
    case CsvProblem::too_many_rows: return "more samples than the capacity";
    case CsvProblem::too_many_codes: return "more codes than the reference holds";
    case CsvProblem::not_stored: return "sample not stored";
  }
  return "unknown";
}

struct CsvContourOptions {
  // Allowed deviation of each time from the uniform grid, as a fraction of dt. The
  // default passes times printed with 3 or more digits beyond the resolution of dt.
  double time_tolerance = 1e-3;
};

struct CsvContourResult {
  Status status;            // see the top of this file for its index
  CsvProblem problem = CsvProblem::none;
  std::int32_t line = 0;    // 1-based line of the file the result is about; 0 when none
  int column = -1;          // 0..7 (csv_column_name); -1 when the problem is not about one
  std::int32_t count = 0;   // see CsvProblem
  double value[3] = {};     // see CsvProblem
  char field[24] = {};      // the field's text (truncated to 23 characters), NUL-terminated
  std::int32_t samples = 0; // on success: the samples read (too_many_rows: the file's)
  double t0 = 0;            // on success: the grid
  double dt = 0;
  [[nodiscard]] bool ok() const { return status.ok(); }
};

namespace csv_detail {

enum class LineRead : std::uint8_t { line, end, too_long, failed };

// Lines of a byte source through a small buffer of its own.
template <typename Source>
class LineReader {
 public:
  static_assert(is_byte_source_v<Source>, "Source must meet the interface of byte_source.hpp");
  explicit LineReader(Source& source) : source_(source) {}

  [[nodiscard]] bool rewind() {
    begin_ = end_ = 0;
    at_end_ = false;
    return source_.rewind();
  }

  // The next line without its '\n' (and without a '\r' before it) into text, NUL-terminated.
  [[nodiscard]] LineRead next(char (&text)[csv_line_capacity], std::int32_t& length) {
    length = 0;
    bool any = false;
    for (;;) {
      if (begin_ == end_) {
        if (at_end_) break;
        const std::int32_t got = source_.read(buffer_, static_cast<std::int32_t>(sizeof buffer_));
        if (got < 0) return LineRead::failed;
        if (got == 0) {
          at_end_ = true;
          break;
        }
        begin_ = 0;
        end_ = got;
      }
      any = true;
      const char c = buffer_[begin_++];
      if (c == '\n') break;
      if (length == csv_line_capacity - 1) return LineRead::too_long;
      text[length++] = c;
    }
    if (length > 0 && text[length - 1] == '\r') --length;
    text[length] = '\0';
    return any ? LineRead::line : LineRead::end;
  }

 private:
  Source& source_;
  char buffer_[128] = {};
  std::int32_t begin_ = 0;
  std::int32_t end_ = 0;
  bool at_end_ = false;
};

inline CsvContourResult problem(StatusCode code, CsvProblem p, std::int32_t line, int column = -1) {
  CsvContourResult r;
  r.status = Status(code, line);
  r.problem = p;
  r.line = line;
  r.column = column;
  return r;
}

inline void copy_field(CsvContourResult& r, const char* begin, const char* end) {
  std::int32_t n = 0;
  for (const char* c = begin; c != end && n < static_cast<std::int32_t>(sizeof r.field) - 1; ++c) r.field[n++] = *c;
  r.field[n] = '\0';
}

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// Field i's bounds in [text, text + length) (i counted from 0; empty past the last),
// blanks around it trimmed when trim.
inline void field_bounds(const char* text, std::int32_t length, int i, bool trim, const char*& begin,
                         const char*& end) {
  const char* const stop = text + length;
  begin = text;
  for (int k = 0; k < i && begin != stop; ++k) {
    while (begin != stop && *begin != ',') ++begin;
    if (begin != stop) ++begin;
  }
  end = begin;
  while (end != stop && *end != ',') ++end;
  if (trim) {
    while (begin != end && is_blank(*begin)) ++begin;
    while (end != begin && is_blank(*(end - 1))) --end;
  }
}

inline bool is_blank_line(const char* text, std::int32_t length) {
  for (std::int32_t k = 0; k < length; ++k) {
    if (text[k] != ' ' && text[k] != '\t') return false;
  }
  return true;
}

inline CsvContourResult check_header(const char* text, std::int32_t length) {
  const char* begin = nullptr;
  const char* end = nullptr;
  field_bounds(text, length, 0, true, begin, end);
  double first = 0;
  if (parse_decimal(begin, end, first) == DecimalParse::ok) {
    return problem(StatusCode::malformed_input, CsvProblem::missing_header, 1);
  }
  for (int i = 0; i < csv_contour_columns; ++i) {
    field_bounds(text, length, i, false, begin, end);
    const char* name = csv_column_name(i);
    const char* c = begin;
    while (c != end && *name != '\0' && *c == *name) {
      ++c;
      ++name;
    }
    if (c != end || *name != '\0') {
      CsvContourResult r = problem(StatusCode::malformed_input, CsvProblem::wrong_header, 1, i);
      copy_field(r, begin, end);
      return r;
    }
  }
  field_bounds(text, length, csv_contour_columns - 1, false, begin, end);
  if (end != text + length) return problem(StatusCode::malformed_input, CsvProblem::header_too_long, 1);
  return CsvContourResult{};
}

// The 8 numbers of a data row, each finite in S, and its quaternion unit in S.
template <typename S>
CsvContourResult parse_row(const char* text, std::int32_t length, std::int32_t line, double (&values)[8]) {
  std::int32_t fields = 1;
  for (std::int32_t k = 0; k < length; ++k) fields += text[k] == ',' ? 1 : 0;
  if (fields != csv_contour_columns) {
    CsvContourResult r = problem(StatusCode::malformed_input, CsvProblem::column_count, line);
    r.count = fields;
    return r;
  }
  for (int i = 0; i < csv_contour_columns; ++i) {
    const char* begin = nullptr;
    const char* end = nullptr;
    field_bounds(text, length, i, true, begin, end);
    const DecimalParse parsed = parse_decimal(begin, end, values[i]);
    if (parsed != DecimalParse::ok) {
      CsvContourResult r = parsed == DecimalParse::non_finite
                               ? problem(StatusCode::non_finite_input, CsvProblem::not_finite, line, i)
                           : parsed == DecimalParse::empty
                               ? problem(StatusCode::malformed_input, CsvProblem::empty_field, line, i)
                               : problem(StatusCode::malformed_input, CsvProblem::not_a_number, line, i);
      copy_field(r, begin, end);
      return r;
    }
    if (!std::isfinite(static_cast<S>(values[i]))) {
      CsvContourResult r = problem(StatusCode::non_finite_input, CsvProblem::beyond_scalar_range, line, i);
      r.value[0] = values[i];
      return r;
    }
  }
  const Quat<S> q(static_cast<S>(values[4]), static_cast<S>(values[5]), static_cast<S>(values[6]),
                  static_cast<S>(values[7]));
  if (!is_unit(q, unit_quaternion_tolerance<S>())) {
    CsvContourResult r = problem(StatusCode::not_unit_quaternion, CsvProblem::quaternion_not_unit, line, 4);
    r.value[0] = static_cast<double>(q.norm());
    r.value[1] = static_cast<double>(unit_quaternion_tolerance<S>());
    return r;
  }
  return CsvContourResult{};
}

// The times of the rows seen so far (pass 1).
struct TimeCheck {
  std::int32_t rows = 0;
  double first = 0;
  double second = 0;
  double previous = 0;

  CsvContourResult add(double t, std::int32_t line, double tolerance) {
    if (rows > 0 && !(t > previous)) {
      CsvContourResult r = problem(StatusCode::time_not_increasing, CsvProblem::time_not_increasing, line, 0);
      r.value[0] = t;
      r.value[1] = previous;
      return r;
    }
    if (rows >= 2) {
      const double first_step = second - first;
      const double step = t - previous;
      if (std::abs(step - first_step) > tolerance * first_step) {
        CsvContourResult r = problem(StatusCode::out_of_range, CsvProblem::step_not_uniform, line, 0);
        r.value[0] = step;
        r.value[1] = first_step;
        return r;
      }
    }
    if (rows == 0) first = t;
    if (rows == 1) second = t;
    previous = t;
    ++rows;
    return CsvContourResult{};
  }
};

// One pass over the lines: calls row(text, length, line) for every data row, after the
// header and the blank-line rules. Returns the first problem (row's own included) and,
// in last_line, the number of lines.
template <typename Lines, typename Row>
CsvContourResult each_row(Lines& lines, std::int32_t& last_line, Row&& row) {
  char text[csv_line_capacity];
  std::int32_t length = 0;
  std::int32_t line = 0;
  std::int32_t blank_line = 0;  // first blank line after the data began, if any
  for (;;) {
    const LineRead got = lines.next(text, length);
    if (got == LineRead::end) break;
    ++line;
    if (got == LineRead::failed) return problem(StatusCode::invalid_argument, CsvProblem::cannot_read, line);
    if (got == LineRead::too_long) {
      CsvContourResult r = problem(StatusCode::malformed_input, CsvProblem::line_too_long, line);
      r.count = csv_line_capacity - 1;
      return r;
    }
    const char* view = text;
    if (line == 1) {
      constexpr char bom[] = "\xEF\xBB\xBF";
      if (length >= 3 && text[0] == bom[0] && text[1] == bom[1] && text[2] == bom[2]) {
        view += 3;
        length -= 3;
      }
      CsvContourResult header = check_header(view, length);
      if (!header.ok()) return header;
      continue;
    }
    if (is_blank_line(view, length)) {
      if (blank_line == 0) blank_line = line;
      continue;
    }
    if (blank_line != 0) return problem(StatusCode::malformed_input, CsvProblem::blank_line_inside, blank_line);
    CsvContourResult r = row(view, length, line);
    if (!r.ok()) return r;
  }
  last_line = line;
  return CsvContourResult{};
}

// The data rows from where `lines` stands to the end of the source (every line that is
// not blank, whatever it holds; a line too long for the buffer counted once), for the
// length of a contour beyond the capacity. At most `budget` reads of a line (or of
// csv_line_capacity - 1 characters of a long one) are spent, so a source without an end
// (a link that keeps sending, an endless line) stops it too: -1, the length unknown, when
// the budget runs out or the source fails.
template <typename Lines>
std::int32_t count_remaining_rows(Lines& lines, std::int32_t budget) {
  char text[csv_line_capacity];
  std::int32_t length = 0;
  std::int32_t rows = 0;
  bool continued = false;  // the rest of a line that was too long
  for (std::int32_t read = 0; read < budget; ++read) {
    const LineRead got = lines.next(text, length);
    if (got == LineRead::end) return rows;
    if (got == LineRead::failed) return -1;
    if (got == LineRead::too_long) {
      if (!continued) ++rows;
      continued = true;
      continue;
    }
    if (!continued && !is_blank_line(text, length)) ++rows;
    continued = false;
  }
  return -1;
}

// The reads count_remaining_rows may spend on a file beyond `capacity` (>= 0) rows: its
// length is reported up to about 16 times the capacity, and capacity + 1 + the count
// stays an int32.
constexpr std::int32_t csv_count_budget(std::int32_t capacity) {
  const std::int64_t wanted = 15 * static_cast<std::int64_t>(capacity) + 4096;
  const std::int64_t room = std::numeric_limits<std::int32_t>::max() - static_cast<std::int64_t>(capacity) - 1;
  return static_cast<std::int32_t>(wanted < room ? wanted : room);
}

// Pass 1: every line's own rules, the time steps, the capacity.
template <typename S, typename Lines>
CsvContourResult check_lines(Lines& lines, std::int32_t capacity, double tolerance, TimeCheck& times,
                             std::int32_t& last_line) {
  double values[8] = {};
  CsvContourResult r = each_row(lines, last_line, [&](const char* text, std::int32_t length, std::int32_t line) {
    CsvContourResult row = parse_row<S>(text, length, line, values);
    if (!row.ok()) return row;
    if (times.rows == capacity) {
      CsvContourResult full = problem(StatusCode::capacity_exceeded, CsvProblem::too_many_rows, line);
      full.status = Status(StatusCode::capacity_exceeded, capacity);
      full.count = capacity;
      return full;
    }
    return times.add(values[0], line, tolerance);
  });
  if (r.problem == CsvProblem::too_many_rows) {
    const std::int32_t rest = count_remaining_rows(lines, csv_count_budget(capacity));
    r.samples = rest >= 0 ? capacity + 1 + rest : 0;
  }
  if (!r.ok()) return r;
  if (last_line == 0) return problem(StatusCode::empty_input, CsvProblem::empty_file, 1);
  if (times.rows < 2) {
    r = problem(StatusCode::empty_input, CsvProblem::too_few_rows, last_line + 1);
    r.count = times.rows;
  }
  return r;
}

// The orientation of a row as store_rows() gives it to the reference.
template <typename S>
[[nodiscard]] Quat<S> row_orientation(const double (&values)[8]) {
  return Quat<S>(static_cast<S>(values[4]), static_cast<S>(values[5]), static_cast<S>(values[6]),
                 static_cast<S>(values[7]));
}

// What pass 2 counts of a reference's codes: nothing for a SampledReference; for a
// CompactReference (which has a code_capacity) the bytes its codes will take, and the
// line of the first row of the first block beyond code_capacity.
template <typename Reference, typename = void>
struct CodeCheck {
  void add(const double (&)[8], std::int32_t) {}
  [[nodiscard]] CsvContourResult result(std::int32_t) const { return CsvContourResult{}; }
};
template <typename Reference>
struct CodeCheck<Reference, decltype(void(Reference::code_capacity))> {
  using S = typename Reference::scalar;
  CompactCodeCount<S> count;
  std::int32_t block_line = 0;  // the line of the current block's first row
  std::int32_t first_beyond = 0;
  void add(const double (&values)[8], std::int32_t line) {
    if (count.samples() % reference_block_size == 0) block_line = line;
    count.add(row_orientation<S>(values));
    const bool block_done = count.samples() % reference_block_size == 0;
    if (first_beyond == 0 && block_done && count.bytes() > Reference::code_capacity) first_beyond = block_line;
  }
  [[nodiscard]] CsvContourResult result(std::int32_t rows) const {
    if (count.bytes() <= Reference::code_capacity) return CsvContourResult{};
    CsvContourResult r = problem(StatusCode::capacity_exceeded, CsvProblem::too_many_codes,
                                 first_beyond != 0 ? first_beyond : block_line);
    r.status = Status(StatusCode::capacity_exceeded, Reference::code_capacity);
    r.count = Reference::code_capacity;
    r.value[0] = static_cast<double>(count.bytes());
    r.value[1] = static_cast<double>(count.rotating_samples());
    r.samples = rows;
    return r;
  }
};

// Pass 2: every time on the grid t0 + k dt through the first and the last, and what
// `codes` counts of the rows (CodeCheck).
template <typename S, typename Lines, typename Codes>
CsvContourResult check_grid(Lines& lines, double t0, double dt, double tolerance, Codes& codes) {
  double values[8] = {};
  std::int32_t k = 0;
  std::int32_t last_line = 0;
  return each_row(lines, last_line, [&](const char* text, std::int32_t length, std::int32_t line) {
    CsvContourResult row = parse_row<S>(text, length, line, values);
    if (!row.ok()) return row;
    codes.add(values, line);
    const double off = values[0] - (t0 + static_cast<double>(k++) * dt);
    if (std::abs(off) > tolerance * dt) {
      row = problem(StatusCode::out_of_range, CsvProblem::off_grid, line, 0);
      row.value[0] = values[0];
      row.value[1] = off;
      row.value[2] = dt;
    }
    return row;
  });
}

// Pass 3: the samples into the reference, which is reset to the grid first. Every value
// was checked by the passes before; a refusal here (a source that changed between the
// passes, or a broken invariant) empties the reference and says so.
template <typename Reference, typename Lines>
CsvContourResult store_rows(Lines& lines, Reference& out, double t0, double dt, std::int32_t rows) {
  using S = typename Reference::scalar;
  const auto refused = [&](Status s, std::int32_t line) {
    out.reset(S(0), S(1)).ignore();
    CsvContourResult e = problem(s.code(), CsvProblem::not_stored, line);
    e.status = s;
    return e;
  };
  if (!lines.rewind()) return refused(Status(StatusCode::invalid_argument), 0);
  Status s = out.reset(static_cast<S>(t0), static_cast<S>(dt));
  if (!s.ok()) return refused(s, 0);
  double values[8] = {};
  std::int32_t last_line = 0;
  const CsvContourResult r = each_row(lines, last_line, [&](const char* text, std::int32_t length, std::int32_t line) {
    const CsvContourResult row = parse_row<S>(text, length, line, values);
    if (!row.ok()) return refused(row.status, line);
    // The position goes in as double: the reference keeps its digits relative to its origin.
    const Status pushed =
        out.push_back(Vec3<double>(values[1], values[2], values[3]), Vec3<S>::Zero(), row_orientation<S>(values));
    return pushed.ok() ? CsvContourResult{} : refused(pushed, line);
  });
  if (!r.ok()) return refused(r.status, r.line);
  if (out.size() != rows) return refused(Status(StatusCode::malformed_input, out.size()), 0);
  s = out.fit_velocities();
  if (s.ok()) s = out.finalize();
  return s.ok() ? CsvContourResult{} : refused(s, 0);
}

}  // namespace csv_detail

// Checks the contour in `source` (see the top of this file) and, when every rule holds,
// stores it in `out` (reset to the file's grid, velocities fitted, finalized). On a
// problem the checks find, `out` is left as it was; if the source changes between the
// passes (not_stored), `out` is emptied.
template <typename Source, typename Reference>
[[nodiscard]] CsvContourResult read_csv_contour(Source& source, Reference& out,
                                                const CsvContourOptions& options = {}) {
  using namespace csv_detail;
  const double tolerance = options.time_tolerance;
  if (!(tolerance > 0.0 && tolerance < 0.5)) return problem(StatusCode::invalid_argument, CsvProblem::bad_option, 0);
  LineReader<Source> lines(source);
  if (!lines.rewind()) return problem(StatusCode::invalid_argument, CsvProblem::cannot_read, 0);
  TimeCheck times;
  std::int32_t last_line = 0;
  using S = typename Reference::scalar;
  CsvContourResult r = check_lines<S>(lines, Reference::max_samples, tolerance, times, last_line);
  if (!r.ok()) return r;
  const double t0 = times.first;
  const double dt = (times.previous - t0) / static_cast<double>(times.rows - 1);
  if (!lines.rewind()) return problem(StatusCode::invalid_argument, CsvProblem::cannot_read, 0);
  CodeCheck<Reference> codes;
  r = check_grid<S>(lines, t0, dt, tolerance, codes);
  if (!r.ok()) return r;
  r = codes.result(times.rows);
  if (!r.ok()) return r;
  r = store_rows(lines, out, t0, dt, times.rows);
  if (!r.ok()) return r;
  r.samples = times.rows;
  r.t0 = t0;
  r.dt = dt;
  return r;
}

}  // namespace contour
