#include <contour/port/semihosting.hpp>
#include <contour/port/semihosting_file.hpp>

namespace contour::port {

bool SemihostingFile::open(const char* path) {
  close();
  handle_ = semihosting_open_read(path);
  return handle_ >= 0;
}

void SemihostingFile::close() {
  if (handle_ >= 0) semihosting_close(handle_);
  handle_ = -1;
}

std::int32_t SemihostingFile::read(char* buffer, std::int32_t capacity) {
  return handle_ >= 0 ? semihosting_read(handle_, buffer, capacity) : -1;
}

bool SemihostingFile::rewind() { return handle_ >= 0 && semihosting_seek(handle_, 0); }

}  // namespace contour::port
