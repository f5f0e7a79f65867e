// Decimal text to double without the C library: newlib's strtod allocates (its big
// integers come from malloc), and the host and the target must read a contour file to
// the same bits.
//
// Grammar (what a CSV writer prints): [+-] digits [. digits] [(e|E) [+-] digits], with
// at least one digit before or after the point; "nan", "inf" and "infinity" in any case,
// signed or not, are recognised as non-finite. Hexadecimal floats and blanks are not
// accepted (the caller trims the field).
//
// Rounding: the first 19 significant digits are kept exactly in a 64-bit integer m (the
// rest are dropped, a relative change below 1e-18), and the value m 10^e is formed in
// double-double arithmetic with Dekker's exact product (no FMA needed, so the result
// does not depend on the compiler contracting expressions). For |e| <= 44, 10^|e| is
// exact in double-double and the result is the correctly rounded double except within
// ~1e-30 relative of a halfway point between two doubles, so a number printed with
// %.17g between about 1e-28 and 1e+60 reads back to its own bits. Beyond that range one
// more rounding per factor 1e22 is made (a few units in the last place). A result that
// overflows, or underflows to zero from a non-zero digit string, is reported non-finite
// (out of the range of double).
#pragma once

#include <cstdint>
#include <limits>

namespace contour {

enum class DecimalParse : std::uint8_t {
  ok,
  empty,       // no characters
  malformed,   // not of the grammar above
  non_finite,  // nan, inf, or outside the range of double
};

namespace decimal_detail {

// 10^k for k = 0..22: every one exact in double (5^22 < 2^53).
inline constexpr double exact_powers[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                            1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// a * b = p + e exactly (Dekker, with Veltkamp's split into 26-bit halves).
inline void two_product(double a, double b, double& p, double& e) {
  constexpr double splitter = 134217729.0;  // 2^27 + 1
  p = a * b;
  const double ca = splitter * a, cb = splitter * b;
  const double ah = ca - (ca - a), al = a - ah;
  const double bh = cb - (cb - b), bl = b - bh;
  e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
}

// 10^k = high + low exactly for 0 <= k <= 44 (low = 0 up to 22, else 10^22 10^(k-22)
// by Dekker's product).
inline void power_of_ten(int k, double& high, double& low) {
  if (k <= 22) {
    high = exact_powers[k];
    low = 0;
  } else {
    two_product(exact_powers[22], exact_powers[k - 22], high, low);
  }
}

// (hi + lo) * 10^k for 0 <= k <= 44, rounded once.
inline double scale_up(double hi, double lo, int k) {
  double high = 0, low = 0, p = 0, e = 0;
  power_of_ten(k, high, low);
  two_product(hi, high, p, e);
  return p + (e + (hi * low + lo * high));
}

// (hi + lo) / 10^k for 0 <= k <= 44, rounded once.
inline double scale_down(double hi, double lo, int k) {
  double high = 0, low = 0, p = 0, e = 0;
  power_of_ten(k, high, low);
  const double q1 = hi / high;
  two_product(q1, high, p, e);
  // hi - p is exact: p is within an ulp of hi.
  const double remainder = (((hi - p) - e) - q1 * low) + lo;
  return q1 + remainder / high;
}

inline bool equal_ignoring_case(const char* begin, const char* end, const char* word) {
  for (const char* c = begin; c != end; ++c, ++word) {
    const char lower = (*c >= 'A' && *c <= 'Z') ? static_cast<char>(*c - 'A' + 'a') : *c;
    if (*word == '\0' || lower != *word) return false;
  }
  return *word == '\0';
}

// The digits of [begin, end) after the sign: m (first 19 significant digits) and the
// decimal exponent e of the value m 10^e. False when not of the grammar.
inline bool read_digits(const char* c, const char* end, std::uint64_t& m, long& e) {
  constexpr int kept_digits = 19;
  int kept = 0;
  long dropped = 0;  // digits beyond the kept ones: each one a factor 10
  long fraction = 0;
  bool digits = false;
  bool point = false;
  for (; c != end; ++c) {
    if (*c == '.' && !point) {
      point = true;
      continue;
    }
    if (*c < '0' || *c > '9') break;
    digits = true;
    const auto d = static_cast<std::uint64_t>(*c - '0');
    if (point) ++fraction;
    if (kept == 0 && d == 0) continue;  // leading zeros
    if (kept < kept_digits) {
      m = m * 10 + d;
      ++kept;
    } else {
      ++dropped;
    }
  }
  if (!digits) return false;
  long exponent = 0;
  if (c != end && (*c == 'e' || *c == 'E')) {
    ++c;
    bool negative = false;
    if (c != end && (*c == '+' || *c == '-')) negative = *c++ == '-';
    if (c == end) return false;
    for (; c != end && *c >= '0' && *c <= '9'; ++c) {
      if (exponent < 100000) exponent = exponent * 10 + (*c - '0');  // far beyond any double
    }
    if (negative) exponent = -exponent;
  }
  if (c != end) return false;
  e = exponent - fraction + dropped;
  return true;
}

}  // namespace decimal_detail

// Reads the whole of [begin, end) as a decimal number into out (see the top of this
// file). out is written only on ok.
[[nodiscard]] inline DecimalParse parse_decimal(const char* begin, const char* end, double& out) {
  using namespace decimal_detail;
  if (begin == end) return DecimalParse::empty;
  const char* c = begin;
  const bool negative = *c == '-';
  if (*c == '+' || *c == '-') ++c;
  if (equal_ignoring_case(c, end, "nan") || equal_ignoring_case(c, end, "inf") ||
      equal_ignoring_case(c, end, "infinity")) {
    return DecimalParse::non_finite;
  }
  std::uint64_t m = 0;
  long e = 0;
  if (!read_digits(c, end, m, e)) return DecimalParse::malformed;
  double value = 0;
  if (m != 0) {
    // m = hi + lo exactly: m < 10^19 < 2^64, and |m - hi| <= 2^10.
    const double hi = static_cast<double>(m);
    const double lo = static_cast<double>(static_cast<std::int64_t>(m - static_cast<std::uint64_t>(hi)));
    if (e >= 0) {
      value = scale_up(hi, lo, static_cast<int>(e < 44 ? e : 44));
      for (long k = e - 44; k > 0 && value <= std::numeric_limits<double>::max(); k -= 22) {
        value *= exact_powers[k < 22 ? k : 22];
      }
    } else {
      value = scale_down(hi, lo, static_cast<int>(-e < 44 ? -e : 44));
      for (long k = -e - 44; k > 0 && value != 0; k -= 22) value /= exact_powers[k < 22 ? k : 22];
    }
    if (!(value <= std::numeric_limits<double>::max()) || value == 0) return DecimalParse::non_finite;
  }
  out = negative ? -value : value;
  return DecimalParse::ok;
}

}  // namespace contour
