// Reading typed values from a libFuzzer input, and the failure report of a harness.
// Every harness turns "ok status with a non-finite or out-of-contract output" into a
// crash (std::abort) so libFuzzer records it; crashes, sanitizer reports and hangs are
// failures on their own.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace contour::fuzz {

class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  [[nodiscard]] bool empty() const { return pos_ >= size_; }
  [[nodiscard]] std::size_t remaining() const { return size_ - pos_; }

  [[nodiscard]] std::uint8_t byte() {
    if (pos_ >= size_) return 0;
    return data_[pos_++];
  }

  // A double from 8 raw bytes (NaN, infinities, denormals and huge values included) or,
  // when the selector byte says so, a "reasonable" value scaled into [-scale, scale].
  [[nodiscard]] double real(double scale = 1.0) {
    const std::uint8_t mode = byte();
    if (mode < 64) {
      double v = 0;
      std::uint8_t raw[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      for (std::uint8_t& b : raw) b = byte();
      std::memcpy(&v, raw, sizeof v);
      return v;
    }
    const std::uint16_t x = static_cast<std::uint16_t>(byte() | (byte() << 8));
    return scale * (static_cast<double>(x) / 32767.5 - 1.0);
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

[[noreturn]] inline void fail(const char* harness, const char* what) {
  std::fprintf(stderr, "fuzz %s: %s\n", harness, what);
  std::abort();
}

template <typename V>
[[nodiscard]] bool finite(const V& v) {
  for (int i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v.data()[i])) return false;
  }
  return true;
}

}  // namespace contour::fuzz

// The libFuzzer entry of a harness templated on the scalar: the first byte picks
// double or float, the rest goes to run<S>(Input&).
#define CONTOUR_FUZZ_BOTH_PRECISIONS(run)                                                \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) { \
    contour::fuzz::Input in(data, size);                                               \
    if (in.byte() % 2) {                                                               \
      run<double>(in);                                                                 \
    } else {                                                                           \
      run<float>(in);                                                                  \
    }                                                                                  \
    return 0;                                                                          \
  }
