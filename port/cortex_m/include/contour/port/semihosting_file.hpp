// A file of the debugger's host as a byte source (contour/byte_source.hpp): how an image
// under QEMU (or a debug probe) receives a contour at run time. A drive controller
// implements the same interface over its UART or fieldbus.
#pragma once

#include <contour/byte_source.hpp>

#include <cstdint>

namespace contour::port {

class SemihostingFile {
 public:
  SemihostingFile() = default;
  SemihostingFile(const SemihostingFile&) = delete;
  SemihostingFile& operator=(const SemihostingFile&) = delete;
  SemihostingFile(SemihostingFile&&) = delete;
  SemihostingFile& operator=(SemihostingFile&&) = delete;
  ~SemihostingFile() { close(); }

  // Opens `path` (as the host sees it) for reading; false when the host cannot.
  [[nodiscard]] bool open(const char* path);
  void close();
  [[nodiscard]] bool is_open() const { return handle_ >= 0; }

  [[nodiscard]] std::int32_t read(char* buffer, std::int32_t capacity);
  [[nodiscard]] bool rewind();

 private:
  std::int32_t handle_ = -1;
};

static_assert(is_byte_source_v<SemihostingFile>, "SemihostingFile meets byte_source.hpp");

}  // namespace contour::port
