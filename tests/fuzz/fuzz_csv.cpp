// The CSV contour reader (sim_host/include/contour/sim/csv_reference.hpp) on arbitrary
// text: it returns an error, or a finalized reference whose every sample is finite with
// unit quaternions and strictly increasing times. The same text into a float reference
// and into the float CompactReference (16-bit codes) gives the same verdict (except where
// a float overflows), and where both accept it the same samples to the codes' half lsb
// (plus the anchor's rounding).
#include <contour/sim/csv_reference.hpp>

#include "fuzz_input.hpp"

#include <sstream>
#include <string>

namespace {

template <typename Reference>
void check_accepted(const Reference& ref) {
  if (!ref.finalized() || ref.size() < 2 || ref.size() > 64) contour::fuzz::fail("csv", "ok but bad size");
  if (!(ref.dt() > 0) || !std::isfinite(ref.dt())) contour::fuzz::fail("csv", "ok but bad dt");
  for (std::int32_t k = 0; k < ref.size(); ++k) {
    if (!contour::fuzz::finite(ref.sample_position(k)) || !contour::fuzz::finite(ref.sample_velocity(k)) ||
        !contour::fuzz::finite(ref.sample_orientation(k).coeffs())) {
      contour::fuzz::fail("csv", "ok but a non-finite sample");
    }
    if (std::abs(double(ref.sample_orientation(k).norm()) - 1.0) > 1e-6) {
      contour::fuzz::fail("csv", "ok but a non-unit quaternion");
    }
  }
}

template <typename Reference>
contour::sim::CsvReferenceReport read(const std::uint8_t* data, std::size_t size, Reference& ref) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  return contour::sim::read_csv_reference(in, ref);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static contour::SampledReference<double, 64> ref;
  static contour::SampledReference<float, 64> full;
  static contour::CompactReference<float, 64> compact;
  const contour::sim::CsvReferenceReport r = read(data, size, ref);
  if (!r.ok() && r.message.empty()) contour::fuzz::fail("csv", "error without a message");
  if (r.ok()) check_accepted(ref);
  const contour::sim::CsvReferenceReport rf = read(data, size, full);
  const contour::sim::CsvReferenceReport rc = read(data, size, compact);
  // The reader's checks are the same for both; only where a float overflows (positions
  // near 3e38 m, whose offsets or block anchors leave float, or a velocity the compact
  // reference's positions predict beyond float on a tiny time step) may the two storages
  // refuse at different places.
  const bool overflow = rf.status.code() == contour::StatusCode::non_finite_input ||
                        rc.status.code() == contour::StatusCode::non_finite_input;
  if (!overflow && (rf.status != rc.status || rf.line != rc.line)) {
    contour::fuzz::fail("csv", "the compact reference's verdict differs");
  }
  if (!rf.ok() || !rc.ok()) return 0;
  check_accepted(full);
  check_accepted(compact);
  for (std::int32_t k = 0; k < full.size(); ++k) {
    const float lsb = compact.code_block(k / contour::reference_block_size).position_lsb;
    const contour::Vec3<float> d = compact.relative_sample_position(k) - full.relative_sample_position(k);
    const float magnitude = full.relative_sample_position(k).cwiseAbs().maxCoeff();
    if (!(d.cwiseAbs().maxCoeff() <= 0.5f * lsb + 4 * std::numeric_limits<float>::epsilon() * magnitude)) {
      contour::fuzz::fail("csv", "a compact sample beyond half its lsb");
    }
  }
  return 0;
}
