// The CSV contour reader (sim_host/include/contour/sim/csv_reference.hpp) on arbitrary
// text: it returns an error, or a finalized reference whose every sample is finite with
// unit quaternions and strictly increasing times.
#include <contour/sim/csv_reference.hpp>

#include "fuzz_input.hpp"

#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static contour::SampledReference<double, 64> ref;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  const contour::sim::CsvReferenceReport r = contour::sim::read_csv_reference(in, ref);
  if (!r.ok()) {
    if (r.message.empty()) contour::fuzz::fail("csv", "error without a message");
    return 0;
  }
  if (!ref.finalized() || ref.size() < 2 || ref.size() > 64) contour::fuzz::fail("csv", "ok but bad size");
  if (!(ref.dt() > 0) || !std::isfinite(ref.dt())) contour::fuzz::fail("csv", "ok but bad dt");
  for (std::int32_t k = 0; k < ref.size(); ++k) {
    if (!contour::fuzz::finite(ref.sample_position(k)) || !contour::fuzz::finite(ref.sample_velocity(k)) ||
        !contour::fuzz::finite(ref.sample_orientation(k).coeffs())) {
      contour::fuzz::fail("csv", "ok but a non-finite sample");
    }
    if (std::abs(ref.sample_orientation(k).norm() - 1.0) > 1e-6) contour::fuzz::fail("csv", "ok but a non-unit quaternion");
  }
  return 0;
}
