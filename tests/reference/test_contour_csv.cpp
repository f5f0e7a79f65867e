// The library's CSV contour reader (lib/include/contour/contour_csv.hpp) below the host
// adapter: its numbers against the C library's strtod, its line reading over sources
// that deliver any number of bytes at a time, and a link that fails. The rules
// themselves are tested through the host adapter (test_csv_reference.cpp) and against
// the target (tests/firmware/contour_load_matches_host.cpp).
#include "contour/contour_csv.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>

namespace {

using contour::CsvContourResult;
using contour::CsvProblem;
using contour::DecimalParse;
using contour::SampledReference;
using contour::StatusCode;

DecimalParse parse(const std::string& text, double& out) {
  return contour::parse_decimal(text.data(), text.data() + text.size(), out);
}

// The text of a contour in memory, `chunk` bytes a read; reads fail from byte
// `fail_at` on (never when negative); rewind fails when `can_rewind` is false.
class MemorySource {
 public:
  MemorySource(std::string text, std::int32_t chunk) : text_(std::move(text)), chunk_(chunk) {}
  std::int32_t fail_at = -1;
  bool can_rewind = true;
  int rewinds = 0;

  std::int32_t read(char* buffer, std::int32_t capacity) {
    if (fail_at >= 0 && position_ >= fail_at) return -1;
    const auto left = static_cast<std::int32_t>(text_.size()) - position_;
    const std::int32_t n = std::min({capacity, chunk_, left});
    std::memcpy(buffer, text_.data() + position_, static_cast<std::size_t>(n));
    position_ += n;
    return n;
  }
  bool rewind() {
    ++rewinds;
    position_ = 0;
    return can_rewind;
  }

 private:
  std::string text_;
  std::int32_t chunk_;
  std::int32_t position_ = 0;
};

// A contour of `n` rows at 1 ms: a quarter circle of 50 mm radius, tool z down, with
// CRLF line ends.
std::string contour_text(int n) {
  std::string text = "t,x,y,z,qw,qx,qy,qz\r\n";
  char line[200];
  for (int k = 0; k < n; ++k) {
    const double a = 1.5707963267948966 * k / (n - 1);
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,0.2,0,0,1,0\r\n", k * 1e-3, 0.45 + 0.05 * std::cos(a),
                  0.05 * std::sin(a));
    text += line;
  }
  return text;
}

static_assert(contour::is_byte_source_v<MemorySource>, "MemorySource meets byte_source.hpp");
static_assert(!contour::is_byte_source_v<int>, "an int is no byte source");

}  // namespace

TEST_CASE("parse_decimal reads what strtod reads, to the bit") {
  // Seeded (CONTOUR_SEED, CONTOUR_CASES): the formats a CSV writer prints, over the
  // range where the reader is exact (decimal exponents of the 19-digit significand
  // within +-44).
  const std::uint64_t seed = contour::test::seed();
  MESSAGE("seed ", seed);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> mantissa(1.0, 10.0);
  std::uniform_int_distribution<int> exponent(-25, 40), digits(1, 17), decimals(0, 15);
  int differ = 0;
  const int count = contour::test::cases(200000);
  char text[64];
  for (int i = 0; i < count; ++i) {
    const double v = (i % 2 == 0 ? 1 : -1) * mantissa(rng) * std::pow(10.0, exponent(rng));
    if (i % 3 == 0) {
      std::snprintf(text, sizeof text, "%.17g", v);
    } else if (i % 3 == 1) {
      std::snprintf(text, sizeof text, "%.*e", digits(rng), v);
    } else {
      std::snprintf(text, sizeof text, "%.*f", decimals(rng), std::fmod(v, 1e6));
    }
    double ours = 0;
    const DecimalParse r = parse(text, ours);
    const double theirs = std::strtod(text, nullptr);
    if (r != DecimalParse::ok || ours != theirs) {
      if (++differ <= 5) MESSAGE("seed ", seed, " case ", i, " differs: '", text, "' ours ", ours, " strtod ", theirs);
    }
  }
  CHECK(differ == 0);
}

TEST_CASE("parse_decimal: the grammar") {
  double v = -1;
  CHECK(parse("0", v) == DecimalParse::ok);
  CHECK(v == 0.0);
  CHECK(parse("-0", v) == DecimalParse::ok);
  CHECK(std::signbit(v));
  CHECK((parse("1.", v) == DecimalParse::ok && v == 1.0));
  CHECK((parse(".5", v) == DecimalParse::ok && v == 0.5));
  CHECK((parse("+2.5E+2", v) == DecimalParse::ok && v == 250.0));
  CHECK((parse("0.000000000000000000000000000000000000000000000000012345", v) == DecimalParse::ok &&
         v == std::strtod("1.2345e-50", nullptr)));
  CHECK((parse("0e99999999", v) == DecimalParse::ok && v == 0.0));
  // 25 digits: the first 19 are kept, the rest change the value by < 1e-18 relative.
  CHECK((parse("1234567890123456789012345", v) == DecimalParse::ok &&
         std::abs(v - 1.234567890123456789e24) <= 1e24 * 1e-15));
  for (const char* bad : {".", "-", "e5", "1e", "1e+", "--1", "1.2.3", "0x10", "1,5", " 1", "1 ", "nanx", "1d0"}) {
    INFO(bad);
    CHECK(parse(bad, v) == DecimalParse::malformed);
  }
  CHECK(parse("", v) == DecimalParse::empty);
  for (const char* inf : {"nan", "NaN", "-inf", "+Infinity", "1e309", "-1e400", "1e-400"}) {
    INFO(inf);
    CHECK(parse(inf, v) == DecimalParse::non_finite);
  }
  // Subnormals are finite values.
  CHECK((parse("4.9406564584124654e-324", v) == DecimalParse::ok && v == std::strtod("4.9406564584124654e-324", nullptr)));
}

TEST_CASE_TEMPLATE("read_csv_contour: the same reference whatever the link's chunk size", S, float, double) {
  const std::string text = contour_text(300);
  auto whole = std::make_unique<SampledReference<S, 512>>();
  MemorySource all(text, 1 << 20);
  const CsvContourResult r = contour::read_csv_contour(all, *whole);
  REQUIRE(r.ok());
  CHECK(r.samples == 300);
  CHECK(all.rewinds == 3);  // the three passes
  CHECK(r.t0 == 0.0);
  CHECK(std::abs(r.dt - 1e-3) <= 1e-15);
  for (const std::int32_t chunk : {1, 7, 127, 128, 129}) {
    INFO("chunk ", chunk);
    auto ref = std::make_unique<SampledReference<S, 512>>();
    MemorySource source(text, chunk);
    REQUIRE(contour::read_csv_contour(source, *ref).ok());
    REQUIRE(ref->size() == whole->size());
    bool identical = ref->origin() == whole->origin();
    for (std::int32_t k = 0; k < ref->size(); ++k) {
      identical = identical && ref->relative_sample_position(k) == whole->relative_sample_position(k) &&
                  ref->sample_velocity(k) == whole->sample_velocity(k) &&
                  ref->sample_orientation(k).coeffs() == whole->sample_orientation(k).coeffs();
    }
    CHECK(identical);
  }
}

TEST_CASE("read_csv_contour: a failing link is an error, the reference untouched") {
  const std::string text = contour_text(50);
  auto ref = std::make_unique<SampledReference<double, 64>>();
  REQUIRE(ref->reset(0.0, 0.5).ok());
  SUBCASE("a read fails in the middle of line 11") {
    MemorySource source(text, 16);
    std::size_t end_of_line_10 = 0;
    for (int line = 0; line < 10; ++line) end_of_line_10 = text.find('\n', end_of_line_10) + 1;
    source.fail_at = static_cast<std::int32_t>(end_of_line_10 + 5);
    const CsvContourResult r = contour::read_csv_contour(source, *ref);
    CHECK(r.problem == CsvProblem::cannot_read);
    CHECK(r.status.code() == StatusCode::invalid_argument);
    CHECK(r.line == 11);
  }
  SUBCASE("the source cannot start again") {
    MemorySource source(text, 16);
    source.can_rewind = false;
    const CsvContourResult r = contour::read_csv_contour(source, *ref);
    CHECK(r.problem == CsvProblem::cannot_read);
    CHECK(r.line == 0);
  }
  SUBCASE("a line one character longer than the reader holds") {
    const std::string longest(static_cast<std::size_t>(contour::csv_line_capacity - 1), ' ');
    MemorySource fits(text + longest + "\n", 64);
    CHECK(contour::read_csv_contour(fits, *ref).ok());  // a blank line at the end
    REQUIRE(ref->reset(0.0, 0.5).ok());
    MemorySource too_long(text + longest + " \n", 64);
    const CsvContourResult r = contour::read_csv_contour(too_long, *ref);
    CHECK(r.problem == CsvProblem::line_too_long);
    CHECK(r.line == 52);
    CHECK(r.count == contour::csv_line_capacity - 1);
  }
  CHECK(ref->size() == 0);
  CHECK(ref->dt() == 0.5);
}

TEST_CASE("read_csv_contour: a contour longer than the reference says its length and the capacity") {
  // 64 samples held; files of 65 and 200 data rows, the second with a line too long and
  // a row that is not a number among the rows beyond the capacity (counted, not
  // checked) and blank lines at the end (not counted).
  auto ref = std::make_unique<SampledReference<double, 64>>();
  REQUIRE(ref->reset(0.0, 0.5).ok());
  const std::string just_over = contour_text(65);
  std::string long_file = contour_text(200);
  long_file += std::string(static_cast<std::size_t>(contour::csv_line_capacity) * 2, 'x') + "\n";
  long_file += "abc\n\n  \n";
  for (const auto& file : {std::pair<std::string, int>{just_over, 65}, {long_file, 202}}) {
    const std::string& text = file.first;
    const int rows = file.second;
    for (const std::int32_t chunk : {7, 128}) {
      INFO("rows ", rows, " chunk ", chunk);
      MemorySource source(text, chunk);
      const CsvContourResult r = contour::read_csv_contour(source, *ref);
      CHECK(r.problem == CsvProblem::too_many_rows);
      CHECK(r.status.code() == StatusCode::capacity_exceeded);
      CHECK(r.status.index() == 64);
      CHECK(r.count == 64);
      CHECK(r.line == 66);  // the header, then the 65th row
      CHECK(r.samples == rows);
      CHECK(ref->size() == 0);
    }
  }
  SUBCASE("a source that goes on past the counting budget: the length is unknown (0)") {
    // 64 held: the budget is 15 x 64 + 4096 = 5056 lines beyond the capacity.
    MemorySource source(contour_text(64 + 1 + contour::csv_detail::csv_count_budget(64) + 10), 128);
    const CsvContourResult r = contour::read_csv_contour(source, *ref);
    CHECK(r.problem == CsvProblem::too_many_rows);
    CHECK(r.samples == 0);
    MemorySource within(contour_text(64 + 1 + contour::csv_detail::csv_count_budget(64) - 10), 128);
    CHECK(contour::read_csv_contour(within, *ref).samples == 64 + 1 + contour::csv_detail::csv_count_budget(64) - 10);
  }
  SUBCASE("the link fails while the rest is counted: the length is unknown (0)") {
    MemorySource source(long_file, 16);
    source.fail_at = static_cast<std::int32_t>(long_file.size() - 20);
    const CsvContourResult r = contour::read_csv_contour(source, *ref);
    CHECK(r.problem == CsvProblem::too_many_rows);
    CHECK(r.samples == 0);
  }
}
