// The zero-phase Q filter (lib/include/contour/q_filter.hpp) on arbitrary filter
// parameters and signals: make_q_filter fails or gives a stable biquad; filtering fails
// and leaves the data untouched, or gives finite output from finite input.
#include <contour/q_filter.hpp>

#include "fuzz_input.hpp"

#include <array>

namespace {

template <typename S>
void run(contour::fuzz::Input& in) {
  const double cutoff = in.real(200), zeta = in.real(2), rate = in.real(10000);
  const contour::Result<contour::Biquad<S>> q = contour::make_q_filter(S(cutoff), S(zeta), S(rate));
  if (!q.ok()) return;
  // Jury's stability conditions on z^2 + a1 z + a2, in the filter's own parameters
  // (d = 1 + a1 + a2 is kept exactly; recomputing it from a1 would round it away).
  const S d = q.value().d, a2 = q.value().a2;
  if (!(std::abs(a2) < S(1)) || !(d > S(0)) || !(S(2) + S(2) * a2 - d > S(0))) {
    contour::fuzz::fail("q_filter", "ok but an unstable filter");
  }
  using V = Eigen::Matrix<S, 2, 1>;
  static std::array<V, 300> data;
  static std::array<V, 300> before;
  static std::array<V, 64> pad;
  const std::int32_t n = in.byte() + 1;
  const std::int32_t p = in.byte() % 64 + 1;
  for (std::int32_t k = 0; k < n; ++k) data[std::size_t(k)] = V(S(in.real(1e3)), S(in.real(1)));
  before = data;
  const contour::Status s = contour::zero_phase_filter<S, 2>(q.value(), contour::Span<V>(data.data(), n),
                                                             contour::Span<V>(pad.data(), p));
  if (!s.ok()) {
    for (std::int32_t k = 0; k < n; ++k) {
      const V& a = data[std::size_t(k)];
      const V& b = before[std::size_t(k)];
      if (std::memcmp(a.data(), b.data(), sizeof(V)) != 0) contour::fuzz::fail("q_filter", "error but data written");
    }
    return;
  }
  for (std::int32_t k = 0; k < n; ++k) {
    if (!contour::fuzz::finite(data[std::size_t(k)])) contour::fuzz::fail("q_filter", "ok but non-finite output");
  }
}

}  // namespace

CONTOUR_FUZZ_BOTH_PRECISIONS(run)
