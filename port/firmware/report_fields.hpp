// The images' machine-read output: " key value" fields, and a feasibility report's
// fields in the order the host tests parse them (tests/firmware).
#pragma once

#include <contour/contour_csv.hpp>
#include <contour/feasibility.hpp>
#include <contour/port/console.hpp>
#include <contour/status.hpp>

#include <cstdint>

namespace contour::firmware {

inline void write_field(const char* key, std::int32_t value) {
  port::write(" ");
  port::write(key);
  port::write(" ");
  port::write_int(value);
}

// " status <code> sample <k> joint <j> check <c> value <float> overload <n>"
inline void write_feasibility_fields(const FeasibilityReport<float>& r) {
  write_field("status", static_cast<std::int32_t>(r.status.code()));
  write_field("sample", r.sample);
  write_field("joint", r.joint);
  write_field("check", static_cast<std::int32_t>(r.check));
  port::write(" value ");
  port::write_float(r.value);
  write_field("overload", r.torque_overload_samples);
}

// A Status as "<message>" or "<message> (index k)".
inline void write_status(const Status& s) {
  port::write(s.message());
  if (s.index() != Status::no_index) {
    port::write(" (index ");
    port::write_int(s.index());
    port::write(")");
  }
}

// The reader's verdict: "ok, N samples", or "line L, column C: <problem> ('<field>')
// (<count>)" with the parts that apply ("(<M> samples, capacity <N>)" for a file longer
// than the reference, "(<B> bytes of codes, <R> of <M> samples turning; capacity <C>
// bytes)" for one whose codes do not fit).
inline void write_csv_message(const CsvContourResult& r) {
  if (r.ok()) {
    port::write("ok, ");
    port::write_int(r.samples);
    port::write(" samples");
    return;
  }
  if (r.line > 0) {
    port::write("line ");
    port::write_int(r.line);
  } else {
    port::write("file");
  }
  if (r.column >= 0) {
    port::write(", column ");
    port::write(csv_column_name(r.column));
  }
  port::write(": ");
  port::write(csv_problem_name(r.problem));
  if (r.field[0] != '\0') {
    port::write(" ('");
    port::write(r.field);
    port::write("')");
  }
  if (r.problem == CsvProblem::too_many_codes) {
    port::write(" (");
    port::write_int(static_cast<std::int32_t>(r.value[0]));
    port::write(" bytes of codes, ");
    port::write_int(static_cast<std::int32_t>(r.value[1]));
    port::write(" of ");
    port::write_int(r.samples);
    port::write(" samples turning; capacity ");
    port::write_int(r.count);
    port::write(" bytes)");
  } else if (r.problem == CsvProblem::too_many_rows && r.samples > 0) {
    port::write(" (");
    port::write_int(r.samples);
    port::write(" samples, capacity ");
    port::write_int(r.count);
    port::write(")");
  } else if (r.count > 0) {
    port::write(" (");
    port::write_int(r.count);
    port::write(")");
  }
}

}  // namespace contour::firmware
