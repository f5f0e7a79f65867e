// Contouring error estimation (lib/include/contour/contour_error.hpp) on arbitrary
// reference and pose data: NaN, infinities, huge values, repeated points (zero-length
// segments), zero velocities, any sample index and options. Building the reference
// either fails with a status or gives a finalized reference; every estimator then
// either fails or returns finite errors with t* on the reference.
#include <contour/contour_error.hpp>

#include "fuzz_input.hpp"

namespace {

template <typename S>
void run(contour::fuzz::Input& in) {
  static contour::SampledReference<S, 48> ref;
  const double t0 = in.real(10), dt = in.real(0.01);
  if (!ref.reset(S(t0), S(dt)).ok()) return;
  const int n = 2 + in.byte() % 40;
  contour::Vec3<double> last(0.5, 0.0, 0.3);
  for (int k = 0; k < n && !in.empty(); ++k) {
    const std::uint8_t how = in.byte();
    contour::Vec3<double> p = last;
    if (how % 4 != 0) p += contour::Vec3<double>(in.real(1e-3), in.real(1e-3), in.real(1e-3));  // else repeat
    contour::Vec3<S> v(S(in.real(0.5)), S(in.real(0.5)), S(in.real(0.5)));
    if (how % 7 == 0) v.setZero();
    contour::Quat<S> q(S(in.real()), S(in.real()), S(in.real()), S(in.real()));
    if (how % 3 != 0 && q.norm() > S(1e-3) && std::isfinite(q.norm())) q.normalize();
    if (!ref.push_back(p, v, q).ok()) break;
    last = p;
  }
  if (!ref.finalize().ok()) return;
  contour::NewtonCeeOptions<S> o;
  if (in.byte() % 2) {
    o.window = S(in.real(1));
    o.tolerance = S(in.real(1e-3));
    o.step_size = S(in.real(2));
    o.max_iterations = in.byte() % 40 - 5;
    o.arc_min = S(in.real(1e-2));
    o.arc_factor = S(in.real(16));
  }
  for (int trial = 0; trial < 4 && !in.empty(); ++trial) {
    const std::int32_t sample = static_cast<std::int32_t>(in.byte()) - 4;
    const contour::Vec3<S> p(S(0.5 + in.real(5e-3)), S(in.real(5e-3)), S(0.3 + in.real(5e-3)));
    contour::Mat3<S> r = contour::Mat3<S>::Identity();
    if (in.byte() % 5 == 0) r(0, 0) = S(in.real(2));
    contour::ContourError<S> e;
    const int which = in.byte() % 3;
    const contour::Status s = which == 0   ? contour::newton_contour_error(ref, sample, p, r, o, e)
                              : which == 1 ? contour::line_contour_error(ref, sample, p, r, e)
                                           : contour::tracking_error(ref, sample, p, r, e);
    if (!s.ok()) continue;
    if (!contour::fuzz::finite(e.position)) {
      std::fprintf(stderr, "estimator %d sample %d p %g %g %g t* %d %g eps %g %g %g; reference %d samples dt %g:\n",
                   which, sample, double(p.x()), double(p.y()), double(p.z()), e.t_star.segment, double(e.t_star.tau),
                   double(e.position.x()), double(e.position.y()), double(e.position.z()), ref.size(), double(ref.dt()));
      for (std::int32_t k = 0; k < ref.size(); ++k) {
        const contour::Vec3<S> rk = ref.sample_position(k);
        const contour::Vec3<S> v = ref.sample_velocity(k);
        std::fprintf(stderr, "  %d: r %g %g %g v %g %g %g\n", k, double(rk.x()), double(rk.y()), double(rk.z()),
                     double(v.x()), double(v.y()), double(v.z()));
      }
      contour::fuzz::fail("cee", "ok but non-finite eps_p");
    }
    if (!contour::fuzz::finite(e.rotation) || !contour::fuzz::finite(e.angles)) {
      contour::fuzz::fail("cee", "ok but non-finite orientation error");
    }
    if (e.t_star.segment < 0 || e.t_star.segment >= ref.segments() || !(e.t_star.tau >= S(0)) ||
        !(e.t_star.tau <= S(1))) {
      contour::fuzz::fail("cee", "ok but t* off the reference");
    }
  }
}

}  // namespace

CONTOUR_FUZZ_BOTH_PRECISIONS(run)
