#include <contour/port/console.hpp>
#include <contour/port/semihosting.hpp>

#include <cstring>

namespace contour::port {
namespace {

// Writers append to a caller's buffer and return the new end; every value goes out in
// one semihosting call, so a value is never split across two host writes.
char* append(char* out, const char* text) {
  while (*text != '\0') *out++ = *text++;
  return out;
}

char* append_unsigned(char* out, std::uint32_t value, int min_digits = 1) {
  char digits[10];
  int count = 0;
  do {
    digits[count++] = static_cast<char>('0' + value % 10u);
    value /= 10u;
  } while (value != 0u || count < min_digits);
  while (count > 0) *out++ = digits[--count];
  return out;
}

char* append_hex_digits(char* out, std::uint32_t value) {
  constexpr char hex_digits[] = "0123456789abcdef";
  for (int shift = 28; shift >= 0; shift -= 4) *out++ = hex_digits[(value >> shift) & 0xfu];
  return out;
}

char* append_hex(char* out, std::uint32_t value) { return append_hex_digits(append(out, "0x"), value); }

// Six decimal places in fixed point; approximate by design (see console.hpp).
char* append_decimal(char* out, float value, std::uint32_t bits) {
  constexpr std::uint32_t exponent_mask = 0x7f800000u;
  constexpr std::uint32_t magnitude_mask = 0x7fffffffu;
  if ((bits & magnitude_mask) > exponent_mask) return append(out, "nan");
  if ((bits & 0x80000000u) != 0u) {
    *out++ = '-';
    value = -value;
  }
  if ((bits & magnitude_mask) == exponent_mask) return append(out, "inf");
  // Above 4e9 the integer part would not fit in 32 bits; no check value comes close.
  if (value >= 4.0e9f) return append(out, "large");
  std::uint32_t whole = static_cast<std::uint32_t>(value);
  // value >= 0 here (the sign was written above), so + 0.5 then truncation rounds to
  // nearest; the decimal is approximate by design and lround would pull libm in.
  // NOLINTNEXTLINE(bugprone-incorrect-roundings)
  std::uint32_t micro = static_cast<std::uint32_t>((value - static_cast<float>(whole)) * 1.0e6f + 0.5f);
  if (micro >= 1000000u) {
    ++whole;
    micro -= 1000000u;
  }
  out = append_unsigned(out, whole);
  *out++ = '.';
  return append_unsigned(out, micro, 6);
}

}  // namespace

void write(const char* text) { semihosting_write0(text); }

void write_line(const char* text) {
  write(text);
  write("\n");
}

void write_int(std::int32_t value) {
  char buffer[16];
  char* out = buffer;
  // Negate in unsigned arithmetic so that INT32_MIN does not overflow.
  std::uint32_t magnitude = static_cast<std::uint32_t>(value);
  if (value < 0) {
    *out++ = '-';
    magnitude = 0u - magnitude;
  }
  out = append_unsigned(out, magnitude);
  *out = '\0';
  write(buffer);
}

void write_hex(std::uint32_t value) {
  char buffer[16];
  *append_hex(buffer, value) = '\0';
  write(buffer);
}

void write_float(float value) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);  // the defined way to read a float's bits in C++17
  char buffer[40];  // "0x" 8 digits "(" sign 10 digits "." 6 digits ")" NUL = 31
  char* out = append_hex(buffer, bits);
  *out++ = '(';
  out = append_decimal(out, value, bits);
  *out++ = ')';
  *out = '\0';
  write(buffer);
}

void write_double(double value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  char buffer[24];  // "0x" 16 digits NUL
  char* out = append_hex(buffer, static_cast<std::uint32_t>(bits >> 32u));
  *append_hex_digits(out, static_cast<std::uint32_t>(bits)) = '\0';
  write(buffer);
}

}  // namespace contour::port
