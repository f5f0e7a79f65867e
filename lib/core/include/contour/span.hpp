// A pointer and a count: how algorithms take fixed buffers of any capacity without
// being instantiated once per capacity (the size-erased view of ETL's ivector).
#pragma once

#include <cassert>
#include <cstdint>

namespace contour {

template <typename T>
class Span {
 public:
  constexpr Span() noexcept = default;
  constexpr Span(T* data, std::int32_t size) noexcept : data_(data), size_(data == nullptr ? 0 : size) {}
  template <std::size_t N>
  constexpr Span(T (&array)[N]) noexcept : data_(array), size_(static_cast<std::int32_t>(N)) {}  // NOLINT

  [[nodiscard]] constexpr T* data() const noexcept { return data_; }
  [[nodiscard]] constexpr std::int32_t size() const noexcept { return size_; }
  [[nodiscard]] constexpr bool empty() const noexcept { return size_ == 0; }
  constexpr T& operator[](std::int32_t i) const noexcept {
    assert(i >= 0 && i < size_);
    return data_[i];
  }
  [[nodiscard]] constexpr T* begin() const noexcept { return data_; }
  [[nodiscard]] constexpr T* end() const noexcept { return data_ + size_; }
  [[nodiscard]] constexpr Span first(std::int32_t count) const noexcept {
    return Span(data_, count < size_ ? count : size_);
  }

 private:
  T* data_ = nullptr;
  std::int32_t size_ = 0;
};

}  // namespace contour
