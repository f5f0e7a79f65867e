// Decimal text of numbers for machine-read output (JSON), without printf: newlib's
// printf pulls malloc in. Complements console.hpp, whose floats are bit patterns.
#pragma once

#include <cstdint>

namespace contour::port {

// `value` with 9 significant digits in scientific notation with at least two exponent digits, "-1.23456789e-04", or
// "null" when it is not finite (JSON has no NaN). The digits are those of the value
// rounded to 9 significant digits (computed in double: exact to a unit of the last
// digit for every float input). Writes at most 24 characters and the NUL; returns the
// end (the NUL's position).
char* format_scientific9(char* out, double value);

// The unsigned decimal of `value`; returns the end (NUL written).
char* format_unsigned(char* out, std::uint64_t value);

// Writes them to the console.
void write_scientific9(double value);
void write_unsigned(std::uint64_t value);

}  // namespace contour::port
