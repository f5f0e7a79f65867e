// The images' machine-read output: " key value" fields, and a feasibility report's
// fields in the order the host tests parse them (tests/firmware).
#pragma once

#include <contour/feasibility.hpp>
#include <contour/port/console.hpp>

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

}  // namespace contour::firmware
