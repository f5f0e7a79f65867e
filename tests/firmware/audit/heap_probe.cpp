// An object that reaches for the heap, never linked into an image (the link would fail
// on __wrap_malloc): the audit's nm scan must name these symbols in it
// (tests/firmware/audit/CMakeLists.txt, firmware_audit_heap_scan_finds_heap).
#include <cstdlib>
#include <new>

extern "C" void* contour_audit_heap_probe_malloc(std::size_t n) { return std::malloc(n); }
extern "C" int* contour_audit_heap_probe_new() { return new int(3); }
extern "C" void contour_audit_heap_probe_delete(int* p) { delete p; }
