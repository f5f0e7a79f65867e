// pil_make_tables: a HOST program run by the cross build. It samples both paper cases
// exactly as the host experiment does (sim_host/include/contour/sim/experiment.hpp,
// steps 1 and 2, in the image's precision S, float or double): paper::sample_reference()
// of the double case into a SampledReference<S>, and the original joint reference q_d
// by inverse kinematics warm-started along the path. It writes them as constant tables
// of S (C++ source) so that the firmware keeps them in flash: a SampledReference of
// Eigen types in a const array would be initialised dynamically and land in RAM.
//
//   pil_make_tables <grid rate Hz> <out.cpp> <out.hpp> [float|double]   (default float)
//
// The reference samples are dumped as the raw words of ReferenceSample<S> (40 bytes in
// float, 80 in double, no padding, identical on x86-64 and the Cortex-M, checked by
// static_asserts in pil_views.hpp), so the firmware's view reads them in place.
#include <contour/kinematics.hpp>
#include <contour/learning.hpp>
#include <contour/paper_cases.hpp>
#include <contour/racer3.hpp>
#include <contour/reference.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace {

constexpr std::int32_t capacity = 60001;
template <class S>
using Reference = contour::SampledReference<S, capacity>;

template <class S>
constexpr const char* type_name() {
  return sizeof(S) == sizeof(float) ? "float" : "double";
}
// A literal of S: hexadecimal, exact; float literals carry the f suffix.
template <class S>
void put_literal(std::FILE* f, double v) {
  if constexpr (sizeof(S) == sizeof(float)) {
    std::fprintf(f, "%af", v);
  } else {
    std::fprintf(f, "%a", v);
  }
}

template <class S>
void put_values(std::FILE* f, const void* data, std::size_t bytes) {
  const std::size_t count = bytes / sizeof(S);
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < count; ++i) {
    S v = 0;
    std::memcpy(&v, p + i * sizeof(S), sizeof v);
    if (!std::isfinite(v)) v = 0;  // alignment padding of an Eigen member (never read)
    std::fputs(i % 6 == 0 ? "\n  " : " ", f);
    put_literal<S>(f, static_cast<double>(v));
    std::fputc(',', f);
  }
}

template <class S>
bool write_case(std::FILE* f, const char* name, const Reference<S>& ref) {
  const std::int32_t n = ref.size();
  const contour::ReferenceStorage<S> tables = ref.storage();
  const auto count = [](std::int32_t c) { return static_cast<std::size_t>(c); };
  const char* type = type_name<S>();
  // q_d exactly as experiment.hpp builds it.
  const contour::SerialChain<S, 6> model = contour::racer3::model<S>();
  contour::ChainData<S, 6> data;
  std::vector<contour::JointVector<S, 6>> q_d(static_cast<std::size_t>(n));
  const contour::Status s = contour::joint_reference_by_ik(model, data, ref, contour::racer3::contour_seed<S>(),
                                                           contour::IkOptions<S>{},
                                                           contour::Span<contour::JointVector<S, 6>>(q_d.data(), n));
  if (!s.ok()) {
    std::fprintf(stderr, "pil_make_tables: %s: sample %d unreachable: %s\n", name, s.index(), s.message());
    return false;
  }
  std::fprintf(f, "alignas(16) const %s %s_samples[] = {", type, name);
  put_values<S>(f, tables.samples, sizeof(contour::ReferenceSample<S>) * count(n));
  // One anchor for each block of samples: one more than the blocks of segments when
  // the last sample starts a block of its own (n = 16 m + 1).
  std::fprintf(f, "\n};\nconst %s %s_anchors[] = {", type, name);
  put_values<S>(f, tables.anchors, sizeof(contour::Vec3<S>) * count(contour::reference_anchor_count(n)));
  std::fprintf(f, "\n};\nconst %s %s_bounds[] = {", type, name);
  put_values<S>(f, tables.bounds, sizeof(contour::BlockBound<S>) * count(ref.blocks()));
  std::fprintf(f, "\n};\nconst %s %s_super_bounds[] = {", type, name);
  put_values<S>(f, tables.super_bounds, sizeof(contour::BlockBound<S>) * count(ref.super_blocks()));
  std::fprintf(f, "\n};\nalignas(16) const %s %s_q_d[] = {", type, name);
  put_values<S>(f, q_d.data(), sizeof(contour::JointVector<S, 6>) * q_d.size());
  std::fprintf(f, "\n};\n");
  std::fprintf(f, "}  // namespace\n\nextern const CaseTable %s_table = {\"%s\", %d, %d, %d, %d, %d, ", name, name, n,
               ref.metric_begin(), ref.metric_end(), ref.blocks(), ref.super_blocks());
  const double numbers[] = {static_cast<double>(ref.t0()), static_cast<double>(ref.dt()),
                            static_cast<double>(ref.origin().x()), static_cast<double>(ref.origin().y()),
                            static_cast<double>(ref.origin().z())};
  for (int i = 0; i < 5; ++i) {
    std::fputs(i == 2 ? "{" : "", f);
    put_literal<S>(f, numbers[i]);
    std::fputs(i == 4 ? "},\n  " : ", ", f);
  }
  std::fprintf(f, "%s_samples, %s_anchors, %s_bounds, %s_super_bounds, %s_q_d};\n\nnamespace {\n", name, name, name,
               name, name);
  return true;
}

template <class S>
int make_tables(double rate, const char* cpp_path, const char* hpp_path) {
  auto astroid = std::make_unique<Reference<S>>();
  auto ellipse = std::make_unique<Reference<S>>();
  // As detail::load_case() of experiment.hpp: the double case into a reference of S.
  contour::Status s = contour::paper::sample_reference(contour::paper::Case2Astroid<double>{}, S(rate), *astroid);
  if (s.ok()) s = contour::paper::sample_reference(contour::paper::Case1Ellipse<double>{}, S(rate), *ellipse);
  if (!s.ok()) {
    std::fprintf(stderr, "pil_make_tables: cannot sample the cases at %g Hz: %s\n", rate, s.message());
    return 1;
  }
  std::FILE* f = std::fopen(cpp_path, "w");
  if (f == nullptr) return 1;
  std::fprintf(f, "// Generated by sim_host/tools/pil_make_tables.cpp at a %g Hz grid, in %s. Do not edit.\n", rate,
               type_name<S>());
  std::fprintf(f, "#include \"pil_tables.hpp\"\n\nnamespace contour::pil {\n");
  std::fprintf(f, "static_assert(sizeof(TableReal) == sizeof(%s), \"the tables are in %s: the board's Real must be\");\n",
               type_name<S>(), type_name<S>());
  std::fprintf(f, "namespace {\n");
  if (!write_case<S>(f, "astroid", *astroid) || !write_case<S>(f, "ellipse", *ellipse)) return 1;
  std::fprintf(f, "}  // namespace\n}  // namespace contour::pil\n");
  if (std::fclose(f) != 0) return 1;
  std::FILE* h = std::fopen(hpp_path, "w");
  if (h == nullptr) return 1;
  std::fprintf(h,
               "// Generated by sim_host/tools/pil_make_tables.cpp. Do not edit.\n#pragma once\n#include <cstdint>\n"
               "namespace contour::pil {\ninline constexpr std::int32_t astroid_samples = %d;\n"
               "inline constexpr std::int32_t ellipse_samples = %d;\ninline constexpr std::int32_t grid_rate_hz = %d;\n"
               "}  // namespace contour::pil\n",
               astroid->size(), ellipse->size(), static_cast<int>(rate));
  return std::fclose(h) == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const bool precision_given = argc == 5;
  if ((argc != 4 && !precision_given) ||
      (precision_given && std::strcmp(argv[4], "float") != 0 && std::strcmp(argv[4], "double") != 0)) {
    std::fprintf(stderr, "usage: pil_make_tables <grid rate Hz> <out.cpp> <out.hpp> [float|double]\n");
    return 2;
  }
  const double rate = std::atof(argv[1]);
  if (precision_given && std::strcmp(argv[4], "double") == 0) return make_tables<double>(rate, argv[2], argv[3]);
  return make_tables<float>(rate, argv[2], argv[3]);
}
