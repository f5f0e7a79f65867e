#include <contour/port/console.hpp>
#include <contour/port/number_text.hpp>

#include <cmath>

namespace contour::port {

char* format_unsigned(char* out, std::uint64_t value) {
  char digits[20];
  int count = 0;
  do {
    digits[count++] = static_cast<char>('0' + static_cast<int>(value % 10u));
    value /= 10u;
  } while (value != 0u);
  while (count > 0) *out++ = digits[--count];
  *out = '\0';
  return out;
}

char* format_scientific9(char* out, double value) {
  if (!std::isfinite(value)) {
    const char* text = "null";
    while (*text != '\0') *out++ = *text++;
    *out = '\0';
    return out;
  }
  if (std::signbit(value)) {
    *out++ = '-';
    value = -value;
  }
  int exponent = 0;
  std::uint64_t mantissa = 0;  // 9 digits, 100000000 .. 999999999
  if (value > 0.0) {
    exponent = static_cast<int>(std::floor(std::log10(value)));
    // value / 10^exponent in [1, 10), then 8 more digits; one correction step covers
    // log10's rounding at powers of ten.
    for (int attempt = 0; attempt < 3; ++attempt) {
      const double scaled = value * std::pow(10.0, 8 - exponent);
      mantissa = static_cast<std::uint64_t>(std::llround(scaled));
      if (mantissa >= 1000000000u) {
        ++exponent;
      } else if (mantissa < 100000000u) {
        --exponent;
      } else {
        break;
      }
    }
  }
  char digits[24];
  format_unsigned(digits, mantissa);
  if (value == 0.0) {
    for (int i = 0; i < 9; ++i) digits[i] = '0';
  }
  *out++ = digits[0];
  *out++ = '.';
  for (int i = 1; i < 9; ++i) *out++ = digits[i];
  *out++ = 'e';
  *out++ = exponent < 0 ? '-' : '+';
  const int magnitude = exponent < 0 ? -exponent : exponent;
  if (magnitude >= 100) *out++ = static_cast<char>('0' + magnitude / 100 % 10);
  *out++ = static_cast<char>('0' + magnitude / 10 % 10);
  *out++ = static_cast<char>('0' + magnitude % 10);
  *out = '\0';
  return out;
}

void write_scientific9(double value) {
  char buffer[32];
  format_scientific9(buffer, value);
  write(buffer);
}

void write_unsigned(std::uint64_t value) {
  char buffer[24];
  format_unsigned(buffer, value);
  write(buffer);
}

}  // namespace contour::port
