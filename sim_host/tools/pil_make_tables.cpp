// pil_make_tables: a HOST program run by the cross build. It samples both paper cases
// exactly as the host experiment does (sim_host/include/contour/sim/experiment.hpp,
// steps 1 and 2, in float): paper::sample_reference() of the double case into a
// SampledReference<float>, and the original joint reference q_d by inverse kinematics
// warm-started along the path. It writes them as constant float tables (C++ source) so
// that the firmware keeps them in flash: a SampledReference of Eigen types in a const
// array would be initialised dynamically and land in RAM.
//
//   pil_make_tables <grid rate Hz> <out.cpp> <out.hpp>
//
// The reference samples are dumped as the raw words of ReferenceSample<float> (40 bytes,
// no padding, identical on x86-64 and the Cortex-M4F, checked by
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
using Reference = contour::SampledReference<float, capacity>;

void put_floats(std::FILE* f, const void* data, std::size_t bytes) {
  const std::size_t count = bytes / sizeof(float);
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < count; ++i) {
    float v = 0;
    std::memcpy(&v, p + i * sizeof(float), sizeof v);
    if (!std::isfinite(v)) v = 0;  // alignment padding of an Eigen member (never read)
    std::fprintf(f, "%s%af,", i % 6 == 0 ? "\n  " : " ", static_cast<double>(v));
  }
}

bool write_case(std::FILE* f, const char* name, const Reference& ref) {
  const std::int32_t n = ref.size();
  const contour::ReferenceStorage<float> tables = ref.storage();
  const auto count = [](std::int32_t c) { return static_cast<std::size_t>(c); };
  // q_d exactly as experiment.hpp builds it.
  const contour::SerialChain<float, 6> model = contour::racer3::model<float>();
  contour::ChainData<float, 6> data;
  std::vector<contour::JointVector<float, 6>> q_d(static_cast<std::size_t>(n));
  const contour::Status s = contour::joint_reference_by_ik(model, data, ref, contour::racer3::contour_seed<float>(),
                                                           contour::IkOptions<float>{},
                                                           contour::Span<contour::JointVector<float, 6>>(q_d.data(), n));
  if (!s.ok()) {
    std::fprintf(stderr, "pil_make_tables: %s: sample %d unreachable: %s\n", name, s.index(), s.message());
    return false;
  }
  std::fprintf(f, "alignas(16) const float %s_samples[] = {", name);
  put_floats(f, tables.samples, sizeof(contour::ReferenceSample<float>) * count(n));
  // One anchor for each block of samples: one more than the blocks of segments when
  // the last sample starts a block of its own (n = 16 m + 1).
  std::fprintf(f, "\n};\nconst float %s_anchors[] = {", name);
  put_floats(f, tables.anchors, sizeof(contour::Vec3<float>) * count(contour::reference_anchor_count(n)));
  std::fprintf(f, "\n};\nconst float %s_bounds[] = {", name);
  put_floats(f, tables.bounds, sizeof(contour::BlockBound<float>) * count(ref.blocks()));
  std::fprintf(f, "\n};\nconst float %s_super_bounds[] = {", name);
  put_floats(f, tables.super_bounds, sizeof(contour::BlockBound<float>) * count(ref.super_blocks()));
  std::fprintf(f, "\n};\nconst float %s_q_d[] = {", name);
  put_floats(f, q_d.data(), sizeof(contour::JointVector<float, 6>) * q_d.size());
  std::fprintf(f, "\n};\n");
  std::fprintf(f,
               "}  // namespace\n\nextern const CaseTable %s_table = {\"%s\", %d, %d, %d, %d, %d, %af, %af, "
               "{%af, %af, %af},\n  %s_samples, %s_anchors, %s_bounds, %s_super_bounds, %s_q_d};\n\nnamespace {\n",
               name, name, n, ref.metric_begin(), ref.metric_end(), ref.blocks(), ref.super_blocks(),
               static_cast<double>(ref.t0()), static_cast<double>(ref.dt()), static_cast<double>(ref.origin().x()),
               static_cast<double>(ref.origin().y()), static_cast<double>(ref.origin().z()), name, name, name, name,
               name);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: pil_make_tables <grid rate Hz> <out.cpp> <out.hpp>\n");
    return 2;
  }
  const double rate = std::atof(argv[1]);
  auto astroid = std::make_unique<Reference>();
  auto ellipse = std::make_unique<Reference>();
  // As detail::load_case() of experiment.hpp: the double case into a float reference.
  contour::Status s = contour::paper::sample_reference(contour::paper::Case2Astroid<double>{}, float(rate), *astroid);
  if (s.ok()) s = contour::paper::sample_reference(contour::paper::Case1Ellipse<double>{}, float(rate), *ellipse);
  if (!s.ok()) {
    std::fprintf(stderr, "pil_make_tables: cannot sample the cases at %g Hz: %s\n", rate, s.message());
    return 1;
  }
  std::FILE* f = std::fopen(argv[2], "w");
  if (f == nullptr) return 1;
  std::fprintf(f, "// Generated by sim_host/tools/pil_make_tables.cpp at a %g Hz grid. Do not edit.\n", rate);
  std::fprintf(f, "#include \"pil_tables.hpp\"\n\nnamespace contour::pil {\nnamespace {\n");
  if (!write_case(f, "astroid", *astroid) || !write_case(f, "ellipse", *ellipse)) return 1;
  std::fprintf(f, "}  // namespace\n}  // namespace contour::pil\n");
  if (std::fclose(f) != 0) return 1;
  std::FILE* h = std::fopen(argv[3], "w");
  if (h == nullptr) return 1;
  std::fprintf(h,
               "// Generated by sim_host/tools/pil_make_tables.cpp. Do not edit.\n#pragma once\n#include <cstdint>\n"
               "namespace contour::pil {\ninline constexpr std::int32_t astroid_samples = %d;\n"
               "inline constexpr std::int32_t ellipse_samples = %d;\ninline constexpr std::int32_t grid_rate_hz = %d;\n"
               "}  // namespace contour::pil\n",
               astroid->size(), ellipse->size(), static_cast<int>(rate));
  return std::fclose(h) == 0 ? 0 : 1;
}
