// The bytes of a contour (or of any text the library reads at run time) from wherever
// the controller receives them. A port implements this small interface over its link
// (semihosting file I/O under QEMU, port/cortex_m/semihosting_file.hpp; a UART or a
// fieldbus driver on a controller; a std::istream on the host). Like the HAL's, it is a
// static interface: the reader is a template on the source, so there is no call through
// a pointer (the stack audit bounds every call) and no virtual table.
//
//   std::int32_t read(char* buffer, std::int32_t capacity);
//       Writes up to `capacity` bytes to buffer[0 .. capacity-1]; returns how many, 0 at
//       the end of the text, negative when the link failed.
//   bool rewind();
//       Starts the text again from its first byte (a reader that makes several passes
//       calls it before each); false when the source cannot.
//
// No heap, no exceptions: a failure is a return value.
#pragma once

#include <cstdint>
#include <type_traits>
#include <utility>

namespace contour {

template <typename T, typename = void>
struct ByteSourceCheck : std::false_type {};

template <typename T>
struct ByteSourceCheck<T, std::void_t<decltype(std::declval<T&>().read(std::declval<char*>(), std::int32_t{})),
                                     decltype(std::declval<T&>().rewind())>>
    : std::bool_constant<
          std::is_same_v<decltype(std::declval<T&>().read(std::declval<char*>(), std::int32_t{})), std::int32_t> &&
          std::is_same_v<decltype(std::declval<T&>().rewind()), bool>> {};

// For static_assert(is_byte_source_v<T>, "...").
template <typename T>
inline constexpr bool is_byte_source_v = ByteSourceCheck<T>::value;

}  // namespace contour
