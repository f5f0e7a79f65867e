// The lumped-model plant (sim_host/include/contour/sim/plant.hpp) with the Racer3-class
// parameters (racer3_plant.hpp), in float and double.
//
// Independent references used here:
//  * conservation of energy: E = T(q, q') + V(q) + sum 1/2 B th'^2 + sum 1/2 K (th - q)^2
//    from dynamics.hpp's kinetic/potential energy (tested in tests/dynamics) and the
//    test's own B = J_m N^2; the input work of a zero-order-held torque, sum_k u_k .
//    (th(k+1) - th(k)), is exact;
//  * statics: G(q) from gravity_torque, deflection G/K;
//  * the closed-form response of a damped two-mass axis to a torque step (centre of
//    inertia in uniform acceleration, deflection a damped oscillator);
//  * Eigen's dense generalized eigensolver (double) for the highest transmission mode;
//  * the closed-form frequency sqrt(K (1/B + 1/J)) of one two-mass axis;
//  * the encoder formula of hal.hpp recomputed in long double;
//  * sample statistics of the noise and disturbance streams.
//
// The test cases of the suite "long" simulate seconds to tens of seconds of the plant
// (energy, statics, the noise's statistics): ctest runs them as test_plant_long (label
// sim, the host build), the rest as test_plant (label unit, also under the sanitizers).
//
// Tolerances are stated at each check. Float runs use the same model; its state is
// resolved to ~1e-7 rad, so its bounds are wider where stated.
#include "contour/sim/plant.hpp"
#include "contour/sim/racer3_plant.hpp"

#include "support/alloc_counter.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

using contour::DynamicsData;
using contour::JointVector;
using contour::Status;
using contour::StatusCode;
using contour::Vec3;
using contour::hal::AxisStatus;
using contour::sim::LumpedPlant;
using contour::sim::PlantParameters;
using contour::test::str;

#if !defined(EIGEN_RUNTIME_NO_MALLOC)
#error "test_plant must be built with EIGEN_RUNTIME_NO_MALLOC (see tests/plant/CMakeLists.txt)"
#endif

namespace {

template <typename S> constexpr bool is_double = std::is_same<S, double>::value;
template <typename S> using V6 = JointVector<S, 6>;
template <typename S> using Plant = LumpedPlant<S, 6>;

// The Racer3 parameters with every dissipative and random term off.
template <typename S>
PlantParameters<S, 6> conservative(double payload = 0) {
  PlantParameters<S, 6> p = contour::sim::racer3::plant_parameters<S>(S(payload));
  p.drive.damping.setZero();
  p.drive.viscous_friction.setZero();
  p.drive.coulomb_friction.setZero();
  p.encoder_noise_counts.setZero();
  p.disturbance_rms.setZero();
  p.brake_when_disabled = false;
  return p;
}

template <typename S>
double energy(const PlantParameters<S, 6>& p, const typename Plant<S>::State& x) {
  DynamicsData<S, 6> d;
  S t = S(0), v = S(0);
  REQUIRE(contour::kinetic_energy(p.arm, d, x.q, x.qd, t).ok());
  REQUIRE(contour::potential_energy(p.arm, d, x.q, v).ok());
  double e = double(t) + double(v);
  for (int i = 0; i < 6; ++i) {
    const double b = double(p.drive.rotor_inertia[i]) * double(p.drive.gear_ratio[i]) * double(p.drive.gear_ratio[i]);
    const double defl = double(x.theta_m[i]) - double(x.q[i]);
    e += 0.5 * b * double(x.theta_m_dot[i]) * double(x.theta_m_dot[i]) + 0.5 * double(p.drive.stiffness[i]) * defl * defl;
  }
  return e;
}

template <typename S>
V6<S> gravity(const PlantParameters<S, 6>& p, const V6<S>& q) {
  DynamicsData<S, 6> d;
  V6<S> g;
  REQUIRE(contour::gravity_torque(p.arm, d, q, g).ok());
  return g;
}

template <typename S>
V6<S> some_q(double q1, double q2, double q3, double q4, double q5, double q6) {
  V6<S> q;
  q << S(q1), S(q2), S(q3), S(q4), S(q5), S(q6);
  return q;
}

// Read every axis after a latch; REQUIREs ok.
template <typename S>
std::array<std::int32_t, 6> read_all(Plant<S>& plant) {
  plant.encoders().latch();
  std::array<std::int32_t, 6> c{};
  for (int i = 0; i < 6; ++i) REQUIRE(plant.encoders().read(i, c[static_cast<std::size_t>(i)]) == AxisStatus::ok);
  return c;
}

}  // namespace

static_assert(contour::hal::is_encoder_v<contour::sim::PlantEncoders<double, 6>>);
static_assert(contour::hal::is_joint_drive_v<contour::sim::PlantDrives<float, 6>, float, 6>);
static_assert(contour::hal::is_tick_source_v<contour::sim::PlantClock<float>, float>);

// ---------------------------------------------------------------------------------
// Energy
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("energy: conserved in free motion, and changed by exactly the input work" * doctest::test_suite("long"), S, float, double) {
  // Friction, damping, disturbance and noise off; drives enabled. Start away from
  // equilibrium (random q, q', motor rates and deflections) and run 1 s (5000 ticks).
  const PlantParameters<S, 6> p = conservative<S>(1.5);
  contour::test::Rng rng(0x91);
  const int count = contour::test::cases(3);
  CONTOUR_RANDOM_INFO(rng, count);
  for (int k = 0; k < count; ++k) {
    typename Plant<S>::State x0;
    for (int i = 0; i < 6; ++i) {
      x0.q[i] = rng.uniform<S>(-1.0, 1.0);
      x0.qd[i] = rng.uniform<S>(-1.0, 1.0);
      x0.theta_m_dot[i] = x0.qd[i] + rng.uniform<S>(-0.02, 0.02);
    }
    const V6<S> g = gravity(p, x0.q);
    for (int i = 0; i < 6; ++i) {
      x0.theta_m[i] = x0.q[i] + g[i] / p.drive.stiffness[i] + rng.uniform<S>(-2e-4, 2e-4);
    }
    CAPTURE(k);
    CAPTURE(str(x0.q.transpose()));
    // (a) Free motion: zero torque.
    {
      Plant<S> plant(p, 1);
      REQUIRE(plant.reset(x0).ok());
      REQUIRE(plant.drives().enable().ok());
      plant.drives().command(V6<S>::Zero());
      const double e0 = energy(p, plant.state());
      double worst = 0;
      for (int n = 0; n < 5000; ++n) {
        REQUIRE(plant.advance().ok());
        worst = std::max(worst, std::abs(energy(p, plant.state()) - e0));
      }
      // Scale max(|E0|, 10 J) (E0 ~ 100 J). RK4 at w h <= 0.26 loses ~1e-6 per step of
      // the fast modes' small share of E; double rounding of E itself is ~1e-13.
      // Bounds: double 1e-7, float 1e-4 of the scale (float: the state rounds to ~6e-8
      // rad each substep, a random walk over 2e4 substeps). Measured ~1e-10 and ~7e-6.
      const double scale = std::max(std::abs(e0), 10.0);
      MESSAGE("free motion, 1 s: |E - E0| <= ", worst, " J of E0 = ", e0, " J");
      CHECK(worst <= (is_double<S> ? 1e-7 : 1e-4) * scale);
    }
    // (b) A random piecewise-constant torque (new value every 20 ticks, up to 30 % of
    // each limit): E(t) - E(0) = W(t) = sum_k u_k . (th(k+1) - th(k)).
    {
      Plant<S> plant(p, 2);
      REQUIRE(plant.reset(x0).ok());
      REQUIRE(plant.drives().enable().ok());
      const double e0 = energy(p, plant.state());
      double work = 0, worst = 0, total_abs_work = 0;
      V6<S> u = V6<S>::Zero();
      for (int n = 0; n < 5000; ++n) {
        if (n % 20 == 0) {
          for (int i = 0; i < 6; ++i) u[i] = S(0.3) * p.drive.torque_limit[i] * rng.uniform<S>(-1.0, 1.0);
          plant.drives().command(u);
        }
        const V6<S> th0 = plant.state().theta_m;
        REQUIRE(plant.advance().ok());
        for (int i = 0; i < 6; ++i) {
          const double dw = double(plant.drives().applied()[i]) * (double(plant.state().theta_m[i]) - double(th0[i]));
          work += dw;
          total_abs_work += std::abs(dw);
        }
        worst = std::max(worst, std::abs(energy(p, plant.state()) - e0 - work));
      }
      // Same bounds, on the scale max(|E0|, sum |dW|, 10 J). Measured ~1e-8 and ~7e-6.
      const double scale = std::max({std::abs(e0), total_abs_work, 10.0});
      MESSAGE("forced motion, 1 s: |E - E0 - W| <= ", worst, " J; sum |dW| = ", total_abs_work, " J");
      CHECK(worst <= (is_double<S> ? 1e-7 : 1e-4) * scale);
    }
  }
}

// ---------------------------------------------------------------------------------
// Statics
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("static gravity load: G(q) holds the arm, deflection G/K" * doctest::test_suite("long"), S, float, double) {
  // Full parameters (friction and damping on), disturbance and noise off.
  PlantParameters<S, 6> p = contour::sim::racer3::plant_parameters<S>(S(2));
  p.disturbance_rms.setZero();
  p.encoder_noise_counts.setZero();
  const std::array<V6<S>, 3> poses{some_q<S>(0.3, 1.2, -0.4, 0.5, 0.8, -0.3), some_q<S>(-1.0, 0.4, 0.6, -1.2, -1.0, 2.0),
                                   some_q<S>(2.0, -0.6, -1.2, 2.5, 1.5, 0.7)};
  for (const V6<S>& q : poses) {
    CAPTURE(str(q.transpose()));
    const V6<S> g = gravity(p, q);
    // (a) Driven: reset at rest with the preload, command G(q) every tick for 1 s. The
    // plant's link torque is RNEA's bias at rest, the command the test's gravity_torque
    // (another sweep), the preload K (G/K): all equal to rounding, so any drift is
    // rounding amplified by the unstable equilibrium (gravity pulls away from it,
    // nothing feeds back). Bounds: double 1e-9 rad, float 1e-4 rad. A wrong sign or term
    // anywhere in the plant moves the arm by far more (the control below falls 1e-3 rad
    // in 0.1 s).
    {
      Plant<S> plant(p, 3);
      REQUIRE(plant.reset_at_rest(q).ok());
      // The preload is G/K exactly as the plant reports it.
      for (int i = 0; i < 6; ++i) {
        CHECK(std::abs(plant.deflection()[i] - g[i] / p.drive.stiffness[i]) <=
              S(4) * std::numeric_limits<S>::epsilon() * (S(1) + std::abs(q[i])));
      }
      REQUIRE(plant.drives().enable().ok());
      double drift = 0;
      for (int n = 0; n < 5000; ++n) {
        plant.drives().command(g);
        REQUIRE(plant.advance().ok());
        drift = std::max(drift, double((plant.state().q - q).cwiseAbs().maxCoeff()));
      }
      MESSAGE("held by G(q) for 1 s: drift ", drift, " rad");
      CHECK(drift <= (is_double<S> ? 1e-9 : 1e-4));
      // Control: without the torque (brakes off) the same arm falls at once.
      PlantParameters<S, 6> p_free = p;
      p_free.brake_when_disabled = false;
      Plant<S> falling(p_free, 3);
      REQUIRE(falling.reset_at_rest(q).ok());
      for (int n = 0; n < 500; ++n) REQUIRE(falling.advance().ok());
      CHECK((falling.state().q - q).cwiseAbs().maxCoeff() > S(1e-3));
    }
    // (b) Braked: drives disabled, the brakes hold the motors at th = q (no preload).
    // The links sag on the springs and settle to K (th - q) = G(q_final). With the
    // motors locked the transmission damping meets the whole link inertia (zeta down to
    // 0.004 on the wrist with payload), so it is raised 20-fold here to settle within
    // the 1 s run (the static result does not depend on it): then within 1e-6 (double)
    // / 1e-3 (float) of |G| + 1 N m, link rates below 1e-8 / 1e-4 rad/s.
    {
      PlantParameters<S, 6> pb = p;
      pb.drive.damping *= S(20);
      Plant<S> plant(pb, 4);
      typename Plant<S>::State x;
      x.q = q;
      x.theta_m = q;
      REQUIRE(plant.reset(x).ok());
      for (int n = 0; n < 5000; ++n) REQUIRE(plant.advance().ok());
      CHECK(plant.braked());
      // The motors never moved (th = q + (th - q) recomputed: one rounding).
      CHECK((plant.state().theta_m - q).cwiseAbs().maxCoeff() <= S(4) * std::numeric_limits<S>::epsilon() * S(3));
      const V6<S> g_final = gravity(p, plant.state().q);
      const V6<S> spring = pb.drive.stiffness.cwiseProduct(plant.deflection());
      const S scale = g_final.cwiseAbs().maxCoeff() + S(1);
      const S err = (spring - g_final).cwiseAbs().maxCoeff();
      MESSAGE("braked sag after 1 s: |K (th - q) - G| = ", double(err), " N m; sag ",
              double((plant.state().q - q).cwiseAbs().maxCoeff()), " rad");
      CHECK(err <= (is_double<S> ? S(1e-6) : S(1e-3)) * scale);
      CHECK(plant.state().qd.cwiseAbs().maxCoeff() <= (is_double<S> ? S(1e-8) : S(1e-4)));
    }
  }
}

// ---------------------------------------------------------------------------------
// One axis: step response and frequency against closed forms
// ---------------------------------------------------------------------------------

namespace {

// One link turning about the vertical base z axis (gravity along the axis: no gravity
// torque), DH sign -1 to exercise the robot convention. Link inertia about the joint
// J = Izz + m lc^2 = 0.01 + 2 * 0.15^2 = 0.055 kg m^2.
template <typename S>
PlantParameters<S, 1> single_axis() {
  PlantParameters<S, 1> p;
  contour::DhJoint<S> j;
  j.a = S(0.3);
  j.sign = S(-1);
  j.offset = S(0.2);
  p.arm.chain = contour::SerialChain<S, 1>::make({{j}}, contour::Pose<S>::identity());
  p.arm.links[0].mass = S(2);
  p.arm.links[0].com = Vec3<S>(S(-0.15), S(0), S(0));
  p.arm.links[0].inertia = Vec3<S>(S(0.004), S(0.01), S(0.01)).asDiagonal();
  p.arm.gravity = Vec3<S>(S(0), S(0), S(-9.81));
  p.drive.gear_ratio << S(100);
  p.drive.rotor_inertia << S(0.2e-4);  // B = 0.2 kg m^2
  p.drive.stiffness << S(1e4);
  p.drive.damping << S(2);
  p.drive.viscous_friction << S(0);
  p.drive.coulomb_friction << S(0);
  p.drive.torque_limit << S(50);
  p.encoder[0].counts_per_motor_rev = S(131072);
  p.encoder[0].gear_ratio = S(100);
  p.brake_when_disabled = false;
  return p;
}

}  // namespace

TEST_CASE_TEMPLATE("one axis: torque step against the closed-form two-mass response", S, float, double) {
  // B th'' = u - K dl - D dl',  J q'' = K dl + D dl',  dl = th - q, from rest.
  // Centre of inertia: (B th + J q)/(B + J) = u t^2 / (2 (B + J)).
  // Deflection: dl'' + D mu dl' + K mu dl = u / B, mu = 1/B + 1/J:
  //   dl = dl_ss (1 - e^{-z w t} (cos(wd t) + z / sqrt(1 - z^2) sin(wd t))),
  //   w^2 = K mu, 2 z w = D mu, wd = w sqrt(1 - z^2), dl_ss = u / (B K mu).
  const PlantParameters<S, 1> p = single_axis<S>();
  const double b = 0.2, jl = 0.01 + 2 * 0.15 * 0.15, k = 1e4, dmp = 2, u = 3.0;
  const double mu = 1 / b + 1 / jl, w = std::sqrt(k * mu), z = dmp * mu / (2 * w), wd = w * std::sqrt(1 - z * z);
  const double dl_ss = u / (b * k * mu);
  LumpedPlant<S, 1> plant(p, 5);
  typename LumpedPlant<S, 1>::State x0;
  x0.q << S(0.1);
  x0.theta_m << S(0.1);
  REQUIRE(plant.reset(x0).ok());
  REQUIRE(plant.drives().enable().ok());
  plant.drives().command(JointVector<S, 1>::Constant(S(u)));
  double worst_q = 0, worst_th = 0, worst_dl = 0;
  for (int n = 1; n <= 1000; ++n) {  // 0.2 s: 85 periods of the 425 Hz mode
    REQUIRE(plant.advance().ok());
    const double t = n * 2e-4;
    const double xc = u * t * t / (2 * (b + jl));
    const double dl = dl_ss * (1 - std::exp(-z * w * t) * (std::cos(wd * t) + z / std::sqrt(1 - z * z) * std::sin(wd * t)));
    const double th = 0.1 + xc + jl / (b + jl) * dl;
    const double q = 0.1 + xc - b / (b + jl) * dl;
    worst_q = std::max(worst_q, std::abs(double(plant.state().q[0]) - q));
    worst_th = std::max(worst_th, std::abs(double(plant.state().theta_m[0]) - th));
    worst_dl = std::max(worst_dl, std::abs(double(plant.deflection()[0]) - dl));
  }
  // After 0.2 s the axis has turned 0.24 rad; the deflection peaks at 2 dl_ss = 6e-4 rad.
  // RK4 at w h = 0.13: global error ~1e-6 of the deflection; double bounds 1e-8 rad on the
  // angles, 1e-9 rad on the deflection; float 2e-6 rad / 1e-6 rad (angles of 0.3 rad
  // rounded to 3e-8 on each of 4000 substeps).
  MESSAGE("step: worst |q - q_exact| ", worst_q, ", |th - th_exact| ", worst_th, ", |dl - dl_exact| ", worst_dl,
          " rad (w = ", w, " rad/s, w h = ", w * 5e-5, ")");
  CHECK(worst_q <= (is_double<S> ? 1e-8 : 2e-6));
  CHECK(worst_th <= (is_double<S> ? 1e-8 : 2e-6));
  CHECK(worst_dl <= (is_double<S> ? 1e-9 : 1e-6));
  // The torque limit clamps: a 200 N m command applies 50.
  plant.drives().command(JointVector<S, 1>::Constant(S(200)));
  CHECK(plant.drives().applied()[0] == S(50));
  plant.drives().command(JointVector<S, 1>::Constant(S(-200)));
  CHECK(plant.drives().applied()[0] == S(-50));
  // max_frequency of one axis is the closed-form w.
  S omega = S(0);
  REQUIRE(plant.max_frequency(x0.q, omega).ok());
  CHECK(std::abs(double(omega) - w) <= (is_double<S> ? 1e-9 : 1e-4) * w);
}

TEST_CASE_TEMPLATE("racer3 plant: every transmission mode resolved by the substep", S, float, double) {
  // w_max h <= 0.5 over random configurations, payload 0 (lightest wrist: highest modes)
  // and 3 kg; the figure is reported. max_frequency (power iteration) against Eigen's
  // dense generalized eigensolver in double on [K -K; -K K] x = w^2 diag(B, M(q)) x:
  // within 1e-8 (double) / 1e-4 (float) relative.
  contour::test::Rng rng(0x92);
  const int count = contour::test::cases(40);
  CONTOUR_RANDOM_INFO(rng, count);
  double worst = 0;
  for (const double payload : {0.0, 3.0}) {
    Plant<S> plant(contour::sim::racer3::plant_parameters<S>(S(payload)), 6);
    for (int k = 0; k < count; ++k) {
      V6<S> q;
      for (int i = 0; i < 6; ++i) q[i] = rng.uniform<S>(-2.5, 2.5);
      S w = S(0);
      REQUIRE(plant.max_frequency(q, w).ok());
      {
        const PlantParameters<S, 6>& pp = plant.parameters();
        DynamicsData<S, 6> d;
        Eigen::Matrix<S, 6, 6> mq = Eigen::Matrix<S, 6, 6>::Zero();
        REQUIRE(contour::mass_matrix(pp.arm, d, q, mq).ok());
        Eigen::Matrix<double, 12, 12> kt = Eigen::Matrix<double, 12, 12>::Zero(), mt = kt;
        for (int i = 0; i < 6; ++i) {
          const double ki = double(pp.drive.stiffness[i]);
          kt(i, i) = ki;
          kt(6 + i, 6 + i) = ki;
          kt(i, 6 + i) = -ki;
          kt(6 + i, i) = -ki;
          mt(i, i) = double(pp.drive.rotor_inertia[i]) * double(pp.drive.gear_ratio[i]) * double(pp.drive.gear_ratio[i]);
        }
        mt.bottomRightCorner<6, 6>() = mq.template cast<double>();
        const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> ges(kt, mt, Eigen::EigenvaluesOnly);
        const double w_ref = std::sqrt(ges.eigenvalues()(11));
        CHECK(std::abs(double(w) - w_ref) <= (is_double<S> ? 1e-8 : 1e-4) * w_ref);
      }
      worst = std::max(worst, double(w * plant.substep()));
      CHECK(w * plant.substep() <= S(0.5));
      CHECK(w > S(100));
    }
  }
  MESSAGE("racer3: largest w_max h = ", worst, " rad per substep (", worst / (2 * 3.14159265358979) / 5e-5,
          " Hz at 4 substeps)");
}

// ---------------------------------------------------------------------------------
// Encoders
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("encoders: quantized to within half a count of the motor angle", S, float, double) {
  PlantParameters<S, 6> p = conservative<S>();
  // Non-trivial calibration: offsets and directions of each axis.
  for (int i = 0; i < 6; ++i) {
    p.encoder[static_cast<std::size_t>(i)].offset = S(0.1) * S(i) - S(0.25);
    p.encoder[static_cast<std::size_t>(i)].direction = i % 2 == 0 ? S(1) : S(-1);
  }
  Plant<S> plant(p, 7);
  contour::test::Rng rng(0x93);
  const int count = contour::test::cases(200);
  CONTOUR_RANDOM_INFO(rng, count);
  double worst = 0;
  for (int k = 0; k < count; ++k) {
    typename Plant<S>::State x;
    for (int i = 0; i < 6; ++i) {
      x.q[i] = rng.uniform<S>(-3.0, 3.0);
      x.theta_m[i] = x.q[i] + rng.uniform<S>(-1e-3, 1e-3);
    }
    REQUIRE(plant.reset(x).ok());
    const auto c = read_all(plant);
    for (int i = 0; i < 6; ++i) {
      const auto& e = p.encoder[static_cast<std::size_t>(i)];
      // counts = direction (th - offset) cpr N / (2 pi), in long double from the state.
      const long double ideal = static_cast<long double>(e.direction) *
                                (static_cast<long double>(plant.state().theta_m[i]) - static_cast<long double>(e.offset)) *
                                static_cast<long double>(e.counts_per_motor_rev) * static_cast<long double>(e.gear_ratio) /
                                (2 * 3.141592653589793238462643383279502884L);
      const double diff = double(std::abs(static_cast<long double>(c[static_cast<std::size_t>(i)]) - ideal));
      worst = std::max(worst, diff);
      // Half a count; float: plus the rounding of the product, |ideal| * 4 eps.
      const double slack = is_double<S> ? 1e-6 : 4 * 1.2e-7 * double(std::abs(ideal));
      CHECK(diff <= 0.5 + slack);
      CHECK(std::abs(double(e.joint_radians(c[static_cast<std::size_t>(i)])) - double(plant.state().theta_m[i])) <=
            (0.5 + slack) * double(std::abs(e.radians_per_count())) + (is_double<S> ? 1e-15 : 4e-7));
    }
  }
  MESSAGE("quantization: worst |counts - ideal| = ", worst, " counts");
  // Before the first latch every axis is stale; reading does not sample.
  Plant<S> fresh(p, 7);
  REQUIRE(fresh.reset_at_rest(V6<S>::Zero()).ok());
  std::int32_t c = 12345;
  CHECK(fresh.encoders().read(0, c) == AxisStatus::stale);
  CHECK(c == 12345);
}

TEST_CASE_TEMPLATE("noise and disturbance: seeded, replayable, of the documented size" * doctest::test_suite("long"), S, float, double) {
  PlantParameters<S, 6> p = contour::sim::racer3::plant_parameters<S>();
  p.encoder_noise_counts = V6<S>::Constant(S(3));  // 3 counts: quantization adds only 1/12 count^2
  p.brake_when_disabled = true;                     // motors held still: the noise alone moves the counts
  const V6<S> q0 = some_q<S>(0.2, 0.5, -0.3, 0.4, 0.6, 0.1);
  const auto counts_run = [&](std::uint64_t seed, int n) {
    Plant<S> plant(p, seed);
    REQUIRE(plant.reset_at_rest(q0).ok());
    std::vector<std::int32_t> out;
    for (int k = 0; k < n; ++k) {
      const auto c = read_all(plant);
      out.insert(out.end(), c.begin(), c.end());
    }
    return out;
  };
  const std::vector<std::int32_t> a = counts_run(11, 200), b = counts_run(11, 200), c = counts_run(12, 200);
  CHECK(a == b);
  CHECK(a != c);
  // Statistics of the noise, the motors braked (still): deviation from the noiseless
  // real-valued count over 20000 latches, sigma_total = sqrt(9 + 1/12) = 3.014 counts
  // (noise plus rounding): within 5 % (the standard error is 0.5 %); mean within 0.1
  // count (5 standard errors; float: the count of ~1e6 is exact, th rounds to 0.1 count).
  {
    Plant<S> plant(p, 13);
    REQUIRE(plant.reset_at_rest(q0).ok());
    const auto& e = p.encoder[1];
    // The noiseless real-valued count (offset 0, direction +1), in long double.
    const long double center = static_cast<long double>(plant.state().theta_m[1]) *
                               static_cast<long double>(e.counts_per_motor_rev) *
                               static_cast<long double>(e.gear_ratio) / (2 * 3.141592653589793238462643383279502884L);
    double sum = 0, sum2 = 0;
    const int n = 20000;
    for (int k = 0; k < n; ++k) {
      plant.encoders().latch();
      std::int32_t v = 0;
      REQUIRE(plant.encoders().read(1, v) == AxisStatus::ok);
      const double dv = double(static_cast<long double>(v) - center);
      sum += dv;
      sum2 += dv * dv;
    }
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    MESSAGE("encoder noise: mean ", mean, " counts, sd ", sd, " counts (expected 3.014)");
    CHECK(std::abs(mean) <= 0.1);
    CHECK(std::abs(sd - std::sqrt(9.0 + 1.0 / 12)) <= 0.05 * 3.014);
  }
  // The disturbance: stationary rms = disturbance_rms, lag-1 correlation exp(-2 pi f_c T)
  // (20 Hz, 5 kHz: 0.97518). 20 s of ticks (~1250 correlation times): rms within 10 %,
  // correlation within 0.005. Same seed, same disturbance; another seed, another; a
  // reset does not rewind it (a new pass meets new disturbance).
  {
    const V6<S> g0 = gravity(p, q0);
    const auto disturbance_run = [&](std::uint64_t seed, int n, bool reset_midway) {
      Plant<S> plant(p, seed);
      REQUIRE(plant.reset_at_rest(q0).ok());
      REQUIRE(plant.drives().enable().ok());
      std::vector<double> d;
      for (int k = 0; k < n; ++k) {
        if (reset_midway && k == n / 2) {
          REQUIRE(plant.reset_at_rest(q0).ok());
          REQUIRE(plant.drives().enable().ok());
        }
        plant.drives().command(g0);
        REQUIRE(plant.advance().ok());
        d.push_back(double(plant.disturbance()[0]));
        d.push_back(double(plant.disturbance()[5]));
      }
      return d;
    };
    const std::vector<double> d1 = disturbance_run(21, 300, false), d2 = disturbance_run(21, 300, false),
                              d3 = disturbance_run(22, 300, false);
    CHECK(d1 == d2);
    CHECK(d1 != d3);
    const std::vector<double> r = disturbance_run(23, 600, true);
    const std::vector<double> first(r.begin(), r.begin() + 300), second(r.begin() + 600, r.begin() + 900);
    CHECK(first != second);

    Plant<S> plant(p, 24);
    REQUIRE(plant.reset_at_rest(q0).ok());
    REQUIRE(plant.drives().enable().ok());
    const int n = 100000;
    double s2 = 0, s11 = 0, prev = double(plant.disturbance()[0]);
    for (int k = 0; k < n; ++k) {
      // Keep the arm near q0 with a stiff PD on the link state (only the disturbance
      // matters here; the arm is free to move).
      const V6<S> err = q0 - plant.state().q;
      plant.drives().command(g0 + S(2000) * err - S(40) * plant.state().qd);
      REQUIRE(plant.advance().ok());
      const double d = double(plant.disturbance()[0]);
      s2 += d * d;
      s11 += d * prev;
      prev = d;
    }
    const double rms = std::sqrt(s2 / n), rho = s11 / s2;
    MESSAGE("disturbance axis 1: rms ", rms, " N m (0.4 documented), lag-1 correlation ", rho, " (0.97518)");
    CHECK(std::abs(rms - 0.4) <= 0.04);
    CHECK(std::abs(rho - std::exp(-2 * 3.14159265358979 * 20 / 5000)) <= 0.005);
  }
}

// ---------------------------------------------------------------------------------
// Drives, brakes and fault hooks
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("drives: disabled means no torque, brakes hold, commands clamp", S, float, double) {
  PlantParameters<S, 6> p = contour::sim::racer3::plant_parameters<S>();
  p.disturbance_rms.setZero();
  const V6<S> q0 = some_q<S>(0.2, 0.9, -0.3, 0.4, 0.6, 0.1);
  Plant<S> plant(p, 8);
  REQUIRE(plant.reset_at_rest(q0).ok());
  CHECK_FALSE(plant.drives().enabled());
  // Commands while disabled are ignored.
  plant.drives().command(V6<S>::Constant(S(5)));
  CHECK(plant.drives().applied() == V6<S>::Zero());
  CHECK(plant.drives().torque_limit() == p.drive.torque_limit);
  for (int n = 0; n < 100; ++n) REQUIRE(plant.advance().ok());
  CHECK(plant.braked());
  CHECK(plant.state().theta_m_dot == V6<S>::Zero());
  REQUIRE(plant.drives().enable().ok());
  CHECK(plant.drives().enabled());
  CHECK(plant.drives().applied() == V6<S>::Zero());  // enabling starts from zero torque
  V6<S> big = p.drive.torque_limit * S(3);
  big[2] = -big[2];
  plant.drives().command(big);
  for (int i = 0; i < 6; ++i) {
    CHECK(plant.drives().applied()[i] == (i == 2 ? -p.drive.torque_limit[i] : p.drive.torque_limit[i]));
  }
  plant.drives().disable();
  CHECK_FALSE(plant.drives().enabled());
  CHECK(plant.drives().applied() == V6<S>::Zero());
  // The tick source counts advances, period 1/5000 s.
  CHECK(plant.clock().ticks() == 100U);
  CHECK(plant.clock().period() == S(1) / S(5000));
  REQUIRE(plant.advance().ok());
  CHECK(plant.clock().ticks() == 101U);
}

TEST_CASE_TEMPLATE("fault hooks: every status on every axis", S, float, double) {
  PlantParameters<S, 6> p = contour::sim::racer3::plant_parameters<S>();
  Plant<S> plant(p, 9);
  REQUIRE(plant.reset_at_rest(V6<S>::Zero()).ok());
  plant.encoders().latch();
  for (int axis = 0; axis < 6; ++axis) {
    for (const AxisStatus st : {AxisStatus::stale, AxisStatus::comm_error, AxisStatus::fault}) {
      CAPTURE(axis);
      CAPTURE(contour::hal::name(st));
      plant.encoders().force_status(axis, st);
      plant.encoders().latch();
      for (int other = 0; other < 6; ++other) {
        std::int32_t c = -777;
        const AxisStatus got = plant.encoders().read(other, c);
        if (other == axis) {
          CHECK(got == st);
          CHECK(c == -777);  // untouched unless ok
        } else {
          CHECK(got == AxisStatus::ok);
        }
      }
      plant.encoders().clear_faults();
      std::int32_t c = 0;
      CHECK(plant.encoders().read(axis, c) == AxisStatus::ok);
    }
    // A stuck encoder reads ok with its frozen value while the arm moves.
    plant.encoders().stick(axis, 4242);
    REQUIRE(plant.drives().enable().ok());
    plant.drives().command(V6<S>::Constant(S(5)));
    for (int n = 0; n < 50; ++n) REQUIRE(plant.advance().ok());
    plant.encoders().latch();
    std::int32_t c = 0;
    CHECK(plant.encoders().read(axis, c) == AxisStatus::ok);
    CHECK(c == 4242);
    plant.encoders().clear_faults();
    CHECK(plant.encoders().read(axis, c) == AxisStatus::ok);
    CHECK(c != 4242);

    // Drive faults: the drive drops out and refuses to enable, naming the axis.
    for (const AxisStatus st : {AxisStatus::fault, AxisStatus::comm_error}) {
      REQUIRE(plant.drives().enable().ok());
      plant.drives().command(V6<S>::Constant(S(1)));
      plant.drives().force_status(axis, st);
      CHECK(plant.drives().status(axis) == st);
      CHECK_FALSE(plant.drives().enabled());
      CHECK(plant.drives().applied() == V6<S>::Zero());
      CHECK(plant.drives().enable() == Status(StatusCode::drive_fault, axis));
      CHECK_FALSE(plant.drives().enabled());
      plant.drives().clear_faults();
      CHECK(plant.drives().status(axis) == AxisStatus::ok);
    }
    // A non-finite command faults its axis.
    REQUIRE(plant.drives().enable().ok());
    V6<S> bad = V6<S>::Constant(S(1));
    bad[axis] = std::numeric_limits<S>::quiet_NaN();
    plant.drives().command(bad);
    CHECK(plant.drives().status(axis) == AxisStatus::fault);
    CHECK_FALSE(plant.drives().enabled());
    CHECK(plant.drives().applied() == V6<S>::Zero());
    plant.drives().clear_faults();
    plant.drives().disable();
  }
}

TEST_CASE_TEMPLATE("reset: parameters and state are checked, nothing changed on failure", S, float, double) {
  const PlantParameters<S, 6> good = contour::sim::racer3::plant_parameters<S>();
  {
    Plant<S> plant(good, 1);
    CHECK(plant.advance() == Status(StatusCode::invalid_argument));  // before reset
    typename Plant<S>::State x;
    x.qd[3] = std::numeric_limits<S>::quiet_NaN();
    CHECK(plant.reset(x) == Status(StatusCode::non_finite_input, 3));
    CHECK(plant.advance() == Status(StatusCode::invalid_argument));
  }
  {
    PlantParameters<S, 6> p = good;
    p.substeps = 3;
    Plant<S> plant(p, 1);
    CHECK(plant.reset_at_rest(V6<S>::Zero()) == Status(StatusCode::invalid_argument));
  }
  {
    PlantParameters<S, 6> p = good;
    p.drive.stiffness[2] = S(0);
    Plant<S> plant(p, 1);
    CHECK(plant.reset_at_rest(V6<S>::Zero()) == Status(StatusCode::out_of_range, 2));
  }
  {
    PlantParameters<S, 6> p = good;
    p.encoder[4].direction = S(0.5);
    Plant<S> plant(p, 1);
    CHECK(plant.reset_at_rest(V6<S>::Zero()) == Status(StatusCode::out_of_range, 4));
  }
  {
    // A Coulomb slope too steep for the step on axis 6.
    PlantParameters<S, 6> p = good;
    p.drive.coulomb_velocity[5] = S(1e-6);
    Plant<S> plant(p, 1);
    CHECK(plant.reset_at_rest(V6<S>::Zero()) == Status(StatusCode::out_of_range, 5));
  }
  {
    // A transmission mode the substep cannot resolve: axis 6 a hundred times stiffer
    // (w ~ 8 kHz, w h ~ 2.6).
    PlantParameters<S, 6> p = good;
    p.drive.stiffness[5] *= S(100);
    Plant<S> plant(p, 1);
    CHECK(plant.reset_at_rest(V6<S>::Zero()) == Status(StatusCode::invalid_argument));
    p.substeps = 32;  // w h ~ 0.33: accepted
    Plant<S> finer(p, 1);
    CHECK(finer.reset_at_rest(V6<S>::Zero()).ok());
  }
}

// ---------------------------------------------------------------------------------
// No heap
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("the plant allocates nothing", S, float, double) {
  namespace alloc = contour::test::alloc;
  const PlantParameters<S, 6> p = contour::sim::racer3::plant_parameters<S>(S(1));
  const V6<S> q0 = some_q<S>(0.2, 0.9, -0.3, 0.4, 0.6, 0.1);
  bool all_ok = true;
  double acc = 0;
  alloc::Counts c;
  {
    alloc::Guard guard;
    Eigen::internal::set_is_malloc_allowed(false);
    Plant<S> plant(p, 77);
    all_ok = all_ok && plant.reset_at_rest(q0).ok();
    all_ok = all_ok && plant.drives().enable().ok();
    for (int n = 0; n < 50; ++n) {
      plant.encoders().latch();
      std::int32_t v = 0;
      for (int i = 0; i < 6; ++i) all_ok = all_ok && plant.encoders().read(i, v) == AxisStatus::ok;
      acc += double(v);
      plant.drives().command(V6<S>::Constant(S(n % 7)));
      all_ok = all_ok && plant.advance().ok();
    }
    S w = S(0);
    all_ok = all_ok && plant.max_frequency(q0, w).ok();
    plant.drives().force_status(2, AxisStatus::fault);
    all_ok = all_ok && !plant.drives().enable().ok();
    acc += double(w) + double(plant.state().q.sum());
    Eigen::internal::set_is_malloc_allowed(true);
    c = guard.counts();
  }
  CHECK(c.allocations == 0);
  CHECK(c.releases == 0);
  CHECK(all_ok);
  CHECK(std::isfinite(acc));
}
