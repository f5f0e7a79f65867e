// Text output for firmware checks, without printf (newlib's printf pulls in malloc).
//
// Floats are written as their exact IEEE-754 bit pattern, so the host can compare the
// target's arithmetic bit for bit; a rounded decimal follows in parentheses for people:
//   1.0f  -> 0x3f800000(1.000000)      -0.5f -> 0xbf000000(-0.500000)
// The decimal is approximate (it is computed in float) and is not meant to be parsed.
// Doubles are written as their bit pattern alone: 1.0 -> 0x3ff0000000000000.
#pragma once

#include <cstdint>

namespace contour::port {

void write(const char* text);
void write_line(const char* text);  // text, then '\n'
void write_int(std::int32_t value);
void write_hex(std::uint32_t value);  // 0x and 8 lower-case hex digits
void write_float(float value);        // bit pattern, then the decimal in parentheses
void write_double(double value);      // bit pattern: 0x and 16 lower-case hex digits

}  // namespace contour::port
