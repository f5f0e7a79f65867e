// A small benchmark harness for the host tools: time a callable in batches, report the
// median and the worst per-call time, and write all results as one JSON object.
// Figures are medians and maxima over many batches; nothing here asserts a time.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

namespace contour::sim {

struct BenchFigure {
  std::string name;
  double median_ns = 0.0;
  double max_ns = 0.0;
  std::string unit = "call";
};

// Runs `fn(i)` batches x batch_size times (i counts calls, so inputs can vary) and
// returns the median and maximum over batches of (batch time / batch_size).
template <typename Fn>
BenchFigure time_per_call(const std::string& name, int batches, int batch_size, Fn&& fn) {
  using clock = std::chrono::steady_clock;
  std::vector<double> per_call(static_cast<std::size_t>(batches));
  long counter = 0;
  for (int w = 0; w < batch_size * 10; ++w) fn(counter++);  // warm caches and branch predictors
  for (int b = 0; b < batches; ++b) {
    const auto start = clock::now();
    for (int k = 0; k < batch_size; ++k) fn(counter++);
    const auto stop = clock::now();
    per_call[static_cast<std::size_t>(b)] =
        std::chrono::duration<double, std::nano>(stop - start).count() / batch_size;
  }
  std::sort(per_call.begin(), per_call.end());
  BenchFigure f;
  f.name = name;
  f.median_ns = per_call[per_call.size() / 2];
  f.max_ns = per_call.back();
  return f;
}

inline void print_figures(const std::vector<BenchFigure>& figures) {
  std::printf("%-34s %14s %14s\n", "benchmark", "median ns", "max ns");
  for (const BenchFigure& f : figures) {
    std::printf("%-34s %14.1f %14.1f   per %s\n", f.name.c_str(), f.median_ns, f.max_ns, f.unit.c_str());
  }
}

// A count measured on the target (SysTick under QEMU -icount shift=0), as {"counts": n}.
struct TargetCount {
  std::string name;
  long long counts = 0;
  double instructions = 0;  // counts x the target's instructions a count (0: not calibrated)
};

inline bool write_json(const std::string& path, const std::vector<BenchFigure>& figures,
                       const std::vector<TargetCount>& targets = {}) {
  std::FILE* out = std::fopen(path.c_str(), "w");
  if (out == nullptr) return false;
  std::fprintf(out, "{\n");
  for (std::size_t i = 0; i < figures.size(); ++i) {
    std::fprintf(out, "  \"%s\": {\"median_ns\": %.3f, \"max_ns\": %.3f}%s\n", figures[i].name.c_str(),
                 figures[i].median_ns, figures[i].max_ns, i + 1 < figures.size() || !targets.empty() ? "," : "");
  }
  for (std::size_t i = 0; i < targets.size(); ++i) {
    std::fprintf(out, "  \"%s\": {\"counts\": %lld, \"instructions\": %.0f}%s\n", targets[i].name.c_str(),
                 targets[i].counts, targets[i].instructions, i + 1 < targets.size() ? "," : "");
  }
  std::fprintf(out, "}\n");
  return std::fclose(out) == 0;
}

}  // namespace contour::sim
