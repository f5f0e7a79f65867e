// The algorithms never touch the heap (lib/ is meant for a Cortex-M4F without one).
//
// Two independent guards are armed around each workload:
//  * the counting global allocator of tests/support/alloc_counter.cpp, which replaces
//    operator new/delete (every form) and interposes malloc & co. in this executable,
//    so any heap call from any code (Eigen, libstdc++, the library) is counted;
//  * Eigen's own check (this target is built with EIGEN_RUNTIME_NO_MALLOC):
//    set_is_malloc_allowed(false) turns any Eigen heap allocation into an assertion
//    failure (assertions are on in every host build).
// No doctest macro runs inside a guarded region (doctest itself allocates); results
// are kept and checked afterwards, which also keeps the work from being optimized out.
#include "contour/racer3.hpp"

#include "support/alloc_counter.hpp"
#include "support/no_heap_region.hpp"

#include <doctest/doctest.h>

#include <Eigen/Core>

#include <cmath>
#include <cstdlib>
#include <limits>

#if !defined(EIGEN_RUNTIME_NO_MALLOC)
#error "test_no_heap must be built with EIGEN_RUNTIME_NO_MALLOC (see tests/CMakeLists.txt)"
#endif

namespace {

namespace alloc = contour::test::alloc;
using contour::Mat3;
using contour::Pose;
using contour::Quat;
using contour::Status;
using contour::StatusCode;
using contour::Vec3;

using contour::test::NoHeapRegion;

// Escapes a pointer so the allocation it came from cannot be elided.
void* volatile sink = nullptr;

template <typename S>
void add(S& acc, const S& v) {
  acc += v;
}
template <typename Derived>
void add(typename Derived::Scalar& acc, const Eigen::MatrixBase<Derived>& m) {
  acc += m.sum();
}

}  // namespace

TEST_CASE("control: the counting allocator counts heap use inside the region only") {
  alloc::Counts c;
  {
    NoHeapRegion region;
    int* p = new int(42);
    sink = p;
    delete p;
    c = region.counts();
  }
  CHECK(c.allocations == 1);
  CHECK(c.releases == 1);

  struct alignas(64) Wide {
    char bytes[64];
  };
  {
    NoHeapRegion region;
    Wide* w = new Wide;  // the aligned operator new
    sink = w;
    delete w;
    int* a = new int[3];
    sink = a;
    delete[] a;
    c = region.counts();
  }
  CHECK(c.allocations == 2);
  CHECK(c.releases == 2);

  if (alloc::counts_c_allocator()) {
    {
      NoHeapRegion region;
      void* m = std::malloc(24);
      sink = m;
      m = std::realloc(m, 48);  // one allocation and one release
      sink = m;
      std::free(m);
      c = region.counts();
    }
    CHECK(c.allocations == 2);
    CHECK(c.releases == 2);
  }

  // Eigen's dynamic-size storage (std::malloc underneath) is counted too when the C
  // allocator is interposed. Eigen's own check is left off here: with it on this
  // would be an assertion failure.
  if (alloc::counts_c_allocator()) {
    double total = 0;
    {
      alloc::Guard guard;
      Eigen::VectorXd v = Eigen::VectorXd::Ones(100);
      total = v.sum();
      c = guard.counts();
    }
    CHECK(total == 100.0);
    CHECK(c.allocations >= 1);
  }

  // Outside any region nothing is counted, and a new region starts from zero.
  int* q = new int(1);
  sink = q;
  delete q;
  {
    NoHeapRegion region;
    c = region.counts();
  }
  CHECK(c.allocations == 0);
  CHECK(c.releases == 0);
}

TEST_CASE_TEMPLATE("rotations and slerp allocate nothing", S, float, double) {
  const Vec3<S> angles(S(0.3), S(-0.4), S(2.0));
  const Vec3<S> lock_angles(S(0.3), contour::pi_v<S> / S(2), S(2.0));
  const Vec3<S> w(S(0.2), S(-0.5), S(0.7));
  const Vec3<S> tiny(S(1e-9), S(0), S(0));
  const Vec3<S> half_turn(contour::pi_v<S>, S(0), S(0));
  S acc = S(0);
  bool unit = false;
  alloc::Counts c;
  {
    NoHeapRegion region;
    add(acc, contour::rotation_x(S(0.1)));
    add(acc, contour::rotation_y(S(0.2)));
    add(acc, contour::rotation_z(S(0.3)));
    const Mat3<S> r = contour::rotation_from_xyz_angles(angles);
    add(acc, r);
    add(acc, contour::xyz_angles_from_rotation(r));
    add(acc, contour::xyz_angles_from_rotation(contour::rotation_from_xyz_angles(lock_angles)));
    const Quat<S> q1 = contour::quaternion_from_rotation(r);
    add(acc, q1.coeffs());
    unit = contour::is_unit(q1, contour::unit_quaternion_tolerance<S>());
    const Quat<S> q2 = contour::quaternion_exp(w);
    add(acc, q2.coeffs());
    add(acc, contour::quaternion_exp(tiny).coeffs());
    add(acc, contour::quaternion_log(q2));
    add(acc, contour::so3_exp(w));
    add(acc, contour::so3_exp(tiny));
    add(acc, contour::so3_log(r));
    add(acc, contour::so3_log(contour::so3_exp(half_turn)));
    add(acc, contour::slerp(q1, q2, S(0.25)).coeffs());
    add(acc, contour::slerp(q1, Quat<S>(-q2.coeffs()), S(0.75)).coeffs());
    add(acc, contour::orientation_error(r, contour::so3_exp(w)));
    c = region.counts();
  }
  CHECK(c.allocations == 0);
  CHECK(c.releases == 0);
  CHECK(std::isfinite(acc));
  CHECK(unit);
}

TEST_CASE_TEMPLATE("kinematics and inverse kinematics allocate nothing", S, float, double) {
  using Q = contour::JointVector<S, 6>;
  Q q;
  q << S(0.3), S(0.4), S(-0.6), S(0.7), S(0.9), S(-0.2);
  Q nan_q = q;
  nan_q[3] = std::numeric_limits<S>::quiet_NaN();
  const Q seed = q + Q::Constant(S(0.05));
  Pose<S> far;
  far.position = Vec3<S>(S(2), S(0), S(0.5));
  contour::IkOptions<S> bad_options;
  bad_options.max_step = S(0);

  S acc = S(0);
  Status s_fk, s_fkj, s_ik, s_far, s_limit, s_nan, s_bad, s_lim_check;
  contour::IkReport<S> report;
  alloc::Counts c;
  {
    NoHeapRegion region;
    // Building the models (std::array rows, precomputed trig) is heap-free too.
    const contour::SerialChain<S, 6> model = contour::racer3::model<S>();
    const contour::SerialChain<S, 6> bare = contour::racer3::flange_model<S>();
    contour::ChainData<S, 6> data;
    s_fk = contour::forward_kinematics(bare, data, q);
    add(acc, data.tcp.position);
    s_fkj = contour::forward_kinematics_jacobian(model, data, q);
    add(acc, data.jacobian);
    const Pose<S> target = data.tcp;
    add(acc, contour::manipulability(data.jacobian));
    add(acc, contour::min_singular_value(data.jacobian));
    add(acc, contour::pose_error(target, data.flange));
    s_lim_check = contour::check_joint_limits(model, q);

    const contour::IkOptions<S> options;
    Q q_out = Q::Zero();
    s_ik = contour::inverse_kinematics(model, data, target, seed, options, q_out, &report);
    add(acc, q_out);
    // The failure paths: not converged / singular (computes min_singular_value), joint
    // limit, non-finite seed, invalid options.
    Q q_far = Q::Zero();
    s_far = contour::inverse_kinematics(model, data, far, seed, options, q_far);
    Q q_limit = q;
    q_limit[4] = S(2.3);  // 132 deg, beyond 125
    (void)contour::forward_kinematics(model, data, q_limit).ok();
    const Pose<S> limit_target = data.tcp;
    s_limit = contour::inverse_kinematics(model, data, limit_target, q_limit, options, q_far);
    s_nan = contour::inverse_kinematics(model, data, target, nan_q, options, q_far);
    s_bad = contour::inverse_kinematics(model, data, target, seed, bad_options, q_far);
    c = region.counts();
  }
  CHECK(c.allocations == 0);
  CHECK(c.releases == 0);
  CHECK(std::isfinite(acc));
  // The workload did what it was meant to (so the paths above were really taken).
  CHECK(s_fk.ok());
  CHECK(s_fkj.ok());
  CHECK(s_lim_check.ok());
  CHECK(s_ik.ok());
  CHECK(report.iterations > 0);
  CHECK((s_far.code() == StatusCode::ik_not_converged || s_far.code() == StatusCode::ik_singular));
  CHECK(s_limit == Status(StatusCode::ik_joint_limit, 4));
  CHECK(s_nan == Status(StatusCode::non_finite_input, 3));
  CHECK(s_bad == Status(StatusCode::invalid_argument));
}
