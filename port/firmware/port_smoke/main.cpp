// Checks the port on the target: .data copied, .bss zeroed, static constructors run,
// FPU enabled, Eigen fixed-size code works, and the console formats values exactly.
// The console lines are compared by the host test (tests/firmware), which cannot be
// done from here: the image can only check what it computes, not what the host sees.
#include <contour/port/console.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace {

namespace console = contour::port;

// volatile: the compiler must not fold these checks away at compile time. The image
// checks .data, .bss and static construction, so these must be mutable globals.
// NOLINTBEGIN(cppcoreguidelines-avoid-non-const-global-variables)
volatile std::uint32_t data_word = 0x12345678u;  // .data
volatile std::uint32_t bss_words[16];            // .bss
volatile std::uint32_t constructed_mark;         // set by a static constructor

struct MarksWhenConstructed {
  MarksWhenConstructed() { constructed_mark = 0xC0FFEEu; }
};
MarksWhenConstructed marks_when_constructed;  // runs from .init_array

int passed = 0;
int failed = 0;
// NOLINTEND(cppcoreguidelines-avoid-non-const-global-variables)

void check(bool ok, const char* what) {
  if (ok) {
    ++passed;
  } else {
    ++failed;
  }
  console::write(ok ? "pass " : "FAIL ");
  console::write_line(what);
}

std::uint32_t bits_of(float value) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

std::uint64_t bits_of(double value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

void check_memory_and_startup() {
  check(data_word == 0x12345678u, ".data copied from flash");
  bool all_zero = true;
  for (const auto& word : bss_words) all_zero = all_zero && word == 0u;
  check(all_zero, ".bss zeroed");
  check(constructed_mark == 0xC0FFEEu, "static constructor ran");
}

void check_fpu() {
  volatile float three = 3.0f;
  volatile float seven = 7.0f;
  volatile float two = 2.0f;
  // Correctly rounded IEEE-754 results, the same on every conforming FPU.
  check(bits_of(three / seven) == 0x3edb6db7u, "3/7 in float is 0x3edb6db7");
  check(bits_of(std::sqrt(two)) == 0x3fb504f3u, "sqrt(2) in float is 0x3fb504f3");
  // In double: the FPU's own instructions on the Cortex-M7 (fpv5-d16), libgcc's on the
  // Cortex-M4F (single precision only); correctly rounded either way.
  volatile double three_d = 3.0;
  volatile double seven_d = 7.0;
  volatile double two_d = 2.0;
  check(bits_of(three_d / seven_d) == 0x3fdb6db6db6db6dbull, "3/7 in double is 0x3fdb6db6db6db6db");
  check(bits_of(std::sqrt(static_cast<double>(two_d))) == 0x3ff6a09e667f3bcdull,
        "sqrt(2) in double is 0x3ff6a09e667f3bcd");
}

void check_eigen() {
  volatile float angle_source = 0.5f;
  const float angle = angle_source;
  const Eigen::Matrix3f rotation =
      Eigen::AngleAxisf(angle, Eigen::Vector3f(1.0f, 2.0f, 2.0f).normalized()).toRotationMatrix();
  const Eigen::Matrix3f should_be_identity = rotation * rotation.transpose();
  check((should_be_identity - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff() < 1e-6f,
        "Eigen: R * R^T = I within 1e-6");
  check(std::abs(rotation.determinant() - 1.0f) < 1e-6f, "Eigen: det R = 1 within 1e-6");
  console::write("rotation");
  for (int i = 0; i < 9; ++i) {
    console::write(" ");
    console::write_float(rotation(i / 3, i % 3));
  }
  console::write("\n");
}

// Fixed values in every format; tests/firmware/CMakeLists.txt expects these lines.
void print_console_samples() {
  console::write("console int");
  for (std::int32_t value : {std::int32_t{0}, std::int32_t{-1}, std::numeric_limits<std::int32_t>::max(),
                             std::numeric_limits<std::int32_t>::min()}) {
    console::write(" ");
    console::write_int(value);
  }
  console::write("\nconsole hex ");
  console::write_hex(0u);
  console::write(" ");
  console::write_hex(0xdeadbeefu);
  console::write("\nconsole float");
  for (float value : {1.0f, -0.5f, 0.0f, -0.0f, 1.0f / 3.0f, 1234567.0f,
                      std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                      std::numeric_limits<float>::quiet_NaN()}) {
    console::write(" ");
    console::write_float(value);
  }
  console::write("\nconsole double");
  for (double value : {1.0, -0.5, 1.0 / 3.0, std::numeric_limits<double>::infinity()}) {
    console::write(" ");
    console::write_double(value);
  }
  console::write("\n");
}

}  // namespace

int main() {
  console::write_line("port_smoke begin");
  check_memory_and_startup();
  check_fpu();
  check_eigen();
  print_console_samples();
  console::write("port_smoke: ");
  console::write_int(passed);
  console::write(" passed, ");
  console::write_int(failed);
  console::write_line(" failed");
  return failed == 0 ? 0 : 1;
}
