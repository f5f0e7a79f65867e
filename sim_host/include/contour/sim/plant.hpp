// The lumped-model plant: a simulated arm behind the HAL of hal/include/contour/hal/hal.hpp,
// so that the servo runtime cannot tell it from hardware.
//
// Model (per joint i, everything on the joint side in the robot joint convention:
// motor angles and torques divided/multiplied by the gear ratio N_i):
//
//     M(q) q'' + C(q, q') q' + G(q) = tau_t                      (rigid arm, dynamics.hpp)
//     B th''  = u + d - tau_t - f(th')                           (motor side, B = J_m N^2)
//     tau_t   = K (th - q) + D (th' - q')                        (transmission, two masses)
//     f(w)    = b w + F_c tanh(w / w_s)                          (motor-side friction)
//
// th is the motor angle over the gear (theta_m / N), u the commanded torque after the
// drive's clamp to +-torque_limit, d a band-limited random torque disturbance. This is
// Spong's reduced flexible-joint model (M. W. Spong, "Modeling and control of elastic
// joint robots", ASME J. Dyn. Sys. Meas. Control 109, 1987): the rotor's kinetic energy
// is that of its own spin, its gyroscopic coupling with the link motion is neglected.
//
// Friction: the Coulomb term is smooth (tanh with the velocity scale w_s): no stiction,
// no stick-slip, a finite slope F_c / w_s that the integrator can resolve (checked at
// reset: F_c h / (w_s B) <= 1). Friction acts on the motor side only.
//
// Integration: classic fourth-order Runge-Kutta with `substeps` (>= 4) equal steps per
// servo tick, command and disturbance held over the tick (zero-order hold). RK4 and
// not a semi-implicit (symplectic) Euler because the lightly damped transmission modes
// (up to ~800 Hz on the wrist) must be followed, not only kept stable: RK4's phase and
// amplitude errors per step are O((w h)^5) and O((w h)^6) (|R(i y)|^2 = 1 - y^6/72 +
// y^8/576), so at the Racer3's largest w h (0.26 at 4 substeps of 50 us) a mode loses
// 5e-6 of its energy per step through the integrator, against 2.6e-2 through its own
// damping (zeta 0.05); a first-order method would need hundreds of substeps for the
// same. reset() computes the highest undamped frequency of the linearized system
// (rotors, springs and M(q)) and refuses parameters with w_max h >
// max_phase_per_substep (0.5 by default), or a damping rate beyond 1/h. q is summed
// with Kahan compensation (float would otherwise drop sub-ulp increments).
//
// Encoders: on the motor side. latch() samples every axis at the current state:
//     counts = EncoderScale::counts(th + n * rad_per_count),  n ~ N(0, sigma^2) counts
// (quantized, rounded to nearest), with a seeded Gaussian per latch and axis. The
// motor-side encoder sees the transmission deflection, as on the real arm.
//
// Disturbance: per joint a first-order Gauss-Markov torque (white noise through a
// low-pass of bandwidth f_c): d_{k+1} = a d_k + sigma sqrt(1 - a^2) n_k, a = exp(-2 pi
// f_c T), stationary rms sigma, updated once per tick; it acts while the drive applies
// torque (it stands for current-loop ripple, cogging and unmodelled load torques).
//
// Random numbers: xoshiro128+ (Blackman, Vigna 2018) seeded through splitmix64, with
// Box-Muller for the Gaussians: no <random>, 32-bit integer work only (target-friendly).
// The noise and disturbance streams are seeded once, at construction; reset() does not
// rewind them, so every pass meets new noise (construct again with the seed to replay).
//
// Drives: disabled (or dropped out by a fault) means zero motor torque; with
// brake_when_disabled (the default) a holding brake also locks the motor side (th' = 0)
// while disabled, and the link hangs on the transmission spring. No joint end stops.
//
// Fault injection (tests): encoders().force_status(axis, stale | comm_error | fault)
// until clear_faults(); encoders().stick(axis, counts) reads ok with a frozen value;
// drives().force_status(axis, fault | comm_error) drops the drive out (disabled, zero
// torque) and makes enable() fail with drive_fault naming the axis until cleared. A
// non-finite command element faults its axis the same way.
//
// Rules of lib/ apply (the pil image runs this plant on the Cortex-M4F, in float):
// templated on S, fixed sizes, no heap, no exceptions, no virtual functions. In float, counts are
// exact only up to 2^24 (hal.hpp) and th is resolved to ~1e-7 rad: use double on the
// host.
#pragma once

#include "contour/dynamics.hpp"
#include "contour/hal/hal.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace contour::sim {

// ---------------------------------------------------------------------------------
// Deterministic random numbers
// ---------------------------------------------------------------------------------

// splitmix64 (Vigna): expands one 64-bit seed into well-mixed state words.
[[nodiscard]] constexpr std::uint64_t splitmix64(std::uint64_t& x) noexcept {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// xoshiro128+ 1.0 (Blackman, Vigna): 128-bit state, 32-bit output; the top bits are
// used for floating point (its low bits are weak).
class Xoshiro128Plus {
 public:
  explicit Xoshiro128Plus(std::uint64_t seed = 0) noexcept { this->seed(seed); }

  void seed(std::uint64_t seed) noexcept {
    std::uint64_t x = seed;
    const std::uint64_t a = splitmix64(x), b = splitmix64(x);
    s_[0] = static_cast<std::uint32_t>(a);
    s_[1] = static_cast<std::uint32_t>(a >> 32);
    s_[2] = static_cast<std::uint32_t>(b);
    s_[3] = static_cast<std::uint32_t>(b >> 32);
    if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0U) s_[0] = 1U;  // the all-zero state is a fixed point
  }

  [[nodiscard]] std::uint32_t next() noexcept {
    const std::uint32_t result = s_[0] + s_[3];
    const std::uint32_t t = s_[1] << 9;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 11);
    return result;
  }

  // Uniform in (0, 1]: 24 bits for float, 53 bits (two draws) for double.
  template <typename S>
  [[nodiscard]] S uniform() noexcept {
    if constexpr (std::numeric_limits<S>::digits <= 24) {
      return (static_cast<S>(next() >> 8) + S(1)) * S(5.9604644775390625e-8);  // 2^-24
    } else {
      const std::uint64_t hi = next() >> 5, lo = next() >> 6;  // 27 + 26 bits
      return (static_cast<S>((hi << 26) | lo) + S(1)) * S(1.1102230246251565e-16);  // 2^-53
    }
  }

 private:
  [[nodiscard]] static constexpr std::uint32_t rotl(std::uint32_t x, int k) noexcept {
    return (x << k) | (x >> (32 - k));
  }
  std::uint32_t s_[4] = {1U, 0U, 0U, 0U};
};

// Standard normal numbers by the Box-Muller transform (both outputs used).
template <typename S>
class Gaussian {
 public:
  explicit Gaussian(std::uint64_t seed = 0) noexcept : rng_(seed) {}
  void seed(std::uint64_t seed) noexcept {
    rng_.seed(seed);
    has_spare_ = false;
  }
  [[nodiscard]] S next() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const S u1 = rng_.template uniform<S>();  // (0, 1]: the log is finite
    const S u2 = rng_.template uniform<S>();
    const S r = std::sqrt(S(-2) * std::log(u1));
    const S a = S(2) * pi_v<S> * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  Xoshiro128Plus rng_;
  S spare_ = S(0);
  bool has_spare_ = false;
};

// ---------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------

// The drive of each joint; every value joint-side (motor-side values reflected through
// the gear: inertia * N^2, torque * N, viscous coefficient * N^2, angle / N).
template <typename S, int Dof>
struct DriveParameters {
  using Vector = JointVector<S, Dof>;
  Vector gear_ratio = Vector::Constant(S(100));       // N, motor rev per joint rev
  Vector rotor_inertia = Vector::Constant(S(1e-5));   // J_m, kg m^2, MOTOR side (rotor + wave generator)
  Vector stiffness = Vector::Constant(S(1e4));        // K, N m/rad
  Vector damping = Vector::Constant(S(1));            // D, N m s/rad (transmission)
  Vector viscous_friction = Vector::Zero();           // b, N m s/rad
  Vector coulomb_friction = Vector::Zero();           // F_c, N m
  Vector coulomb_velocity = Vector::Constant(S(1e-2));// w_s, rad/s (tanh smoothing)
  Vector torque_limit = Vector::Constant(S(10));      // |u| <= limit, N m
};

template <typename S, int Dof>
struct PlantParameters {
  using Vector = JointVector<S, Dof>;
  RigidBodyModel<S, Dof> arm{};
  DriveParameters<S, Dof> drive{};
  std::array<hal::EncoderScale<S>, Dof> encoder{};  // motor-side encoders
  Vector encoder_noise_counts = Vector::Zero();      // Gaussian sigma, counts
  Vector disturbance_rms = Vector::Zero();           // sigma of d, N m
  S disturbance_bandwidth_hz = S(20);                // f_c of the first-order low-pass
  S tick_period = S(1) / S(5000);                    // s (the 5 kHz servo)
  int substeps = 4;                                  // RK4 steps per tick, >= 4
  S max_phase_per_substep = S(0.5);                  // accepted w_max h, rad
  bool brake_when_disabled = true;
};

// ---------------------------------------------------------------------------------
// The HAL views
// ---------------------------------------------------------------------------------

// Motor-side encoders of every axis (meets hal::is_encoder_v). The plant writes the true
// motor angles; latch() samples them with quantization and noise.
template <typename S, int Dof>
class PlantEncoders {
 public:
  void latch() {
    for (int i = 0; i < Dof; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      const hal::EncoderScale<S>& sc = scale_[k];
      const S noise = sigma_[i] > S(0) ? sigma_[i] * noise_.next() : S(0);
      counts_[k] = sc.counts(truth_[i] + noise * std::abs(sc.radians_per_count()));
    }
    latched_ = true;
    ++latches_;
  }

  [[nodiscard]] hal::AxisStatus read(int axis, std::int32_t& counts) const {
    const std::size_t k = static_cast<std::size_t>(axis);
    if (forced_[k] != hal::AxisStatus::ok) return forced_[k];
    if (stuck_[k]) {
      counts = stuck_value_[k];
      return hal::AxisStatus::ok;
    }
    if (!latched_) return hal::AxisStatus::stale;
    counts = counts_[k];
    return hal::AxisStatus::ok;
  }

  // --- fault injection ---
  // `axis` reads `status` (stale, comm_error, fault; ok clears it) until cleared.
  void force_status(int axis, hal::AxisStatus status) { forced_[static_cast<std::size_t>(axis)] = status; }
  // `axis` reads ok with `counts` from now on, whatever the arm does.
  void stick(int axis, std::int32_t counts) {
    stuck_[static_cast<std::size_t>(axis)] = true;
    stuck_value_[static_cast<std::size_t>(axis)] = counts;
  }
  void clear_faults() {
    forced_.fill(hal::AxisStatus::ok);
    stuck_.fill(false);
  }

  [[nodiscard]] const hal::EncoderScale<S>& scale(int axis) const { return scale_[static_cast<std::size_t>(axis)]; }
  [[nodiscard]] std::uint32_t latches() const { return latches_; }
  // The true motor angle (joint side) the last latch sampled, rad.
  [[nodiscard]] S true_angle(int axis) const { return truth_[axis]; }

 private:
  template <typename, int> friend class LumpedPlant;
  std::array<hal::EncoderScale<S>, Dof> scale_{};
  JointVector<S, Dof> sigma_ = JointVector<S, Dof>::Zero();
  JointVector<S, Dof> truth_ = JointVector<S, Dof>::Zero();
  std::array<std::int32_t, Dof> counts_{};
  std::array<hal::AxisStatus, Dof> forced_{};
  std::array<bool, Dof> stuck_{};
  std::array<std::int32_t, Dof> stuck_value_{};
  Gaussian<S> noise_{};
  bool latched_ = false;
  std::uint32_t latches_ = 0;
};

// Torque-mode joint drives of every axis (meets hal::is_joint_drive_v<., S, Dof>).
template <typename S, int Dof>
class PlantDrives {
 public:
  using Vector = JointVector<S, Dof>;

  [[nodiscard]] Status enable() {
    for (int i = 0; i < Dof; ++i) {
      if (status_[static_cast<std::size_t>(i)] != hal::AxisStatus::ok) {
        drop_out();
        return Status(StatusCode::drive_fault, i);
      }
    }
    if (!enabled_) applied_.setZero();
    enabled_ = true;
    return Status::success();
  }
  void disable() { drop_out(); }
  [[nodiscard]] bool enabled() const { return enabled_; }

  // Clamps each axis to +-torque_limit; ignored while disabled. A non-finite element
  // faults its axis (the drive drops out).
  void command(const Vector& tau) {
    if (!enabled_) return;
    for (int i = 0; i < Dof; ++i) {
      if (!std::isfinite(tau[i])) {
        status_[static_cast<std::size_t>(i)] = hal::AxisStatus::fault;
        drop_out();
        return;
      }
    }
    applied_ = tau.cwiseMax(-limit_).cwiseMin(limit_);
    ++commands_;
  }

  [[nodiscard]] hal::AxisStatus status(int axis) const { return status_[static_cast<std::size_t>(axis)]; }
  [[nodiscard]] const Vector& torque_limit() const { return limit_; }

  // --- fault injection ---
  // `axis` reports `status` (fault or comm_error): the drive drops out (disabled, zero
  // torque) and enable() fails naming the axis until clear_faults().
  void force_status(int axis, hal::AxisStatus status) {
    status_[static_cast<std::size_t>(axis)] = status;
    if (status != hal::AxisStatus::ok) drop_out();
  }
  void clear_faults() { status_.fill(hal::AxisStatus::ok); }

  // The torque the motors apply now (the clamped command; zero while disabled), N m.
  [[nodiscard]] const Vector& applied() const { return applied_; }
  [[nodiscard]] std::uint32_t commands() const { return commands_; }

 private:
  template <typename, int> friend class LumpedPlant;
  void drop_out() {
    enabled_ = false;
    applied_.setZero();
  }
  Vector limit_ = Vector::Constant(S(1));
  Vector applied_ = Vector::Zero();
  std::array<hal::AxisStatus, Dof> status_{};
  bool enabled_ = false;
  std::uint32_t commands_ = 0;
};

// The plant's tick counter (meets hal::is_tick_source_v<., S>): one tick per advance().
template <typename S>
class PlantClock {
 public:
  [[nodiscard]] std::uint32_t ticks() const { return ticks_; }
  [[nodiscard]] S period() const { return period_; }

 private:
  template <typename, int> friend class LumpedPlant;
  std::uint32_t ticks_ = 0;
  S period_ = S(1) / S(5000);
};

// ---------------------------------------------------------------------------------
// The plant
// ---------------------------------------------------------------------------------

template <typename S, int Dof>
class LumpedPlant {
 public:
  using Vector = JointVector<S, Dof>;
  using Parameters = PlantParameters<S, Dof>;

  // Joint-side state, robot convention: link angle and rate, motor angle and rate over
  // the gear (theta_m / N).
  struct State {
    Vector q = Vector::Zero();
    Vector qd = Vector::Zero();
    Vector theta_m = Vector::Zero();
    Vector theta_m_dot = Vector::Zero();
  };

  // Stores the parameters and seeds the noise (stream 1) and disturbance (stream 2)
  // generators from `seed`. Nothing is checked here: reset() validates and must be
  // called before advance().
  LumpedPlant(const Parameters& parameters, std::uint64_t seed) : p_(parameters) {
    encoders_.noise_.seed(seed ^ 0x6E6F697365000001ULL);
    disturbance_rng_.seed(seed ^ 0x6469737475720002ULL);
    clock_.period_ = parameters.tick_period;
  }

  // Validates the parameters and the state, then starts from `state`. The drives end
  // disabled (enable() again; injected faults stay until cleared), the encoders
  // unlatched (stale until the next latch()), the disturbance restarts from a draw of
  // its stationary distribution; the random streams go on, the tick counter too.
  // Errors (nothing changed): non_finite_input (joint) for the state; out_of_range
  // (joint) for a drive, encoder or noise parameter outside its range (inertia,
  // stiffness, ratio, limit, w_s > 0; damping, friction, noise, disturbance >= 0; a
  // Coulomb slope the step cannot resolve); invalid_argument for substeps < 4, a tick
  // period or bandwidth <= 0, a singular M(q), a transmission mode the substep does
  // not resolve (w_max h > max_phase_per_substep, see max_frequency()) or damping
  // too stiff for it (rate h > 1, see mode_bounds()). Both are checked at state.q: the
  // modes move little with q (tests/plant scans the workspace).
  [[nodiscard]] Status reset(const State& state) {
    CONTOUR_TRY(check_vector(state.q));
    CONTOUR_TRY(check_vector(state.qd));
    CONTOUR_TRY(check_vector(state.theta_m));
    CONTOUR_TRY(check_vector(state.theta_m_dot));
    CONTOUR_TRY(check_parameters());
    S w_max = S(0), rate = S(0);
    CONTOUR_TRY(mode_bounds(state.q, w_max, rate));
    if (!(w_max * substep() <= p_.max_phase_per_substep)) return Status(StatusCode::invalid_argument);
    if (!(rate * substep() <= S(1))) return Status(StatusCode::invalid_argument);

    for (int i = 0; i < Dof; ++i) {
      const DriveParameters<S, Dof>& d = p_.drive;
      rotor_[i] = d.rotor_inertia[i] * d.gear_ratio[i] * d.gear_ratio[i];
    }
    x_.q = state.q;
    x_.qd = state.qd;
    x_.delta = state.theta_m - state.q;
    x_.delta_dot = state.theta_m_dot - state.qd;
    q_carry_.setZero();
    encoders_.scale_ = p_.encoder;
    encoders_.sigma_ = p_.encoder_noise_counts;
    encoders_.latched_ = false;
    drives_.limit_ = p_.drive.torque_limit;
    drives_.drop_out();
    const S a = std::exp(S(-2) * pi_v<S> * p_.disturbance_bandwidth_hz * p_.tick_period);
    disturbance_gain_ = a;
    disturbance_drive_ = std::sqrt(std::max(S(0), S(1) - a * a));
    for (int i = 0; i < Dof; ++i) disturbance_[i] = p_.disturbance_rms[i] * disturbance_rng_.next();
    clock_.period_ = p_.tick_period;
    was_braked_ = false;
    braked_ = false;
    ready_ = true;
    publish();
    return Status::success();
  }

  // At rest at q, with the transmission preloaded by the gravity torque (th - q = G/K):
  // the arm stays still while the drives apply G(q) or the brakes hold the motors.
  [[nodiscard]] Status reset_at_rest(const Vector& q) {
    CONTOUR_TRY(check_vector(q));
    CONTOUR_TRY(check_parameters());
    Vector g;
    CONTOUR_TRY(gravity_torque(p_.arm, data_, q, g));
    State s;
    s.q = q;
    s.theta_m = q + g.cwiseQuotient(p_.drive.stiffness);
    return reset(s);
  }

  // One servo tick: update the disturbance, then `substeps` RK4 steps with the drives'
  // torque held. invalid_argument before a successful reset(); a failure of the
  // dynamics (a non-finite state: the simulation blew up) leaves the state as it was
  // at the start of the tick and returns that status.
  [[nodiscard]] Status advance() {
    if (!ready_) return Status(StatusCode::invalid_argument);
    const bool enabled = drives_.enabled();
    Vector u = drives_.applied();
    if (enabled) {
      for (int i = 0; i < Dof; ++i) {
        if (p_.disturbance_rms[i] > S(0)) {
          disturbance_[i] = disturbance_gain_ * disturbance_[i] +
                            disturbance_drive_ * p_.disturbance_rms[i] * disturbance_rng_.next();
        }
      }
      u += disturbance_;
    } else {
      u.setZero();
    }
    braked_ = !enabled && p_.brake_when_disabled;
    Internal x = x_;
    if (braked_) {
      // The brake holds the motor where it is (th' = 0); th is re-imposed after every
      // substep so that rounding of q and th - q cannot walk it.
      if (!was_braked_) held_angle_ = x.q + x.delta;
      x.delta_dot = -x.qd;
    }
    was_braked_ = braked_;
    const S h = substep();
    Vector q_carry = q_carry_;
    for (int n = 0; n < p_.substeps; ++n) {
      Internal k1, k2, k3, k4;
      CONTOUR_TRY(derivative(x, u, k1));
      CONTOUR_TRY(derivative(axpy(x, h / S(2), k1), u, k2));
      CONTOUR_TRY(derivative(axpy(x, h / S(2), k2), u, k3));
      CONTOUR_TRY(derivative(axpy(x, h, k3), u, k4));
      const S w = h / S(6);
      // q by compensated (Kahan) summation: in float a substep's increment of a slow
      // joint is below half an ulp of q and would be lost (the joint would stall).
      const Vector dq = w * (k1.q + S(2) * k2.q + S(2) * k3.q + k4.q) - q_carry;
      const Vector q_new = x.q + dq;
      q_carry = (q_new - x.q) - dq;
      x.q = q_new;
      x.qd += w * (k1.qd + S(2) * k2.qd + S(2) * k3.qd + k4.qd);
      x.delta += w * (k1.delta + S(2) * k2.delta + S(2) * k3.delta + k4.delta);
      x.delta_dot += w * (k1.delta_dot + S(2) * k2.delta_dot + S(2) * k3.delta_dot + k4.delta_dot);
      if (braked_) {
        x.delta = held_angle_ - x.q;
        x.delta_dot = -x.qd;
      }
    }
    int bad = 0;
    if (!all_finite(x.q, &bad) || !all_finite(x.qd, &bad) || !all_finite(x.delta, &bad) ||
        !all_finite(x.delta_dot, &bad)) {
      return Status(StatusCode::non_finite_input, bad);
    }
    x_ = x;
    q_carry_ = q_carry;
    ++clock_.ticks_;
    publish();
    return Status::success();
  }

  // The highest undamped natural frequency, rad/s, of the plant linearized at q (rotors
  // B, springs K, arm inertia M(q); gravity and friction left out): the square root of
  // the largest eigenvalue of K_t x = lambda diag(B, M(q)) x, K_t = [K -K; -K K] on
  // (th, q). Found by power iteration on diag(B, M)^-1 K_t with the Rayleigh quotient
  // (fixed-size vector solves only: no dense eigen solver, whose dynamic-size block code
  // would bring heap references into a firmware link). The estimate approaches lambda_max
  // from below; tests/plant compares it with a dense solver.
  [[nodiscard]] Status max_frequency(const Vector& q, S& omega) {
    S rate = S(0);
    return mode_bounds(q, omega, rate);
  }

  // max_frequency, and the fastest decay rate of the transmission damping alone,
  // max_i D_i (1/B_i + (M^-1)_ii), 1/s (reset() wants it <= 1/h: RK4 is stable on the
  // real axis up to 2.8/h).
  [[nodiscard]] Status mode_bounds(const Vector& q, S& omega, S& damping_rate) {
    CONTOUR_TRY(check_vector(q));
    Eigen::Matrix<S, Dof, Dof> m = Eigen::Matrix<S, Dof, Dof>::Zero();
    CONTOUR_TRY(mass_matrix(p_.arm, data_, q, m));
    Eigen::LLT<Eigen::Matrix<S, Dof, Dof>> llt(m);
    if (llt.info() != Eigen::Success) return Status(StatusCode::invalid_argument);
    Vector b;
    for (int i = 0; i < Dof; ++i) {
      b[i] = p_.drive.rotor_inertia[i] * p_.drive.gear_ratio[i] * p_.drive.gear_ratio[i];
      if (!(b[i] > S(0))) return Status(StatusCode::out_of_range, i);
    }
    const Vector& k = p_.drive.stiffness;
    // Damping rate, with (M^-1)_ii from one solve per unit vector.
    S rate = S(0);
    for (int i = 0; i < Dof; ++i) {
      Vector e = Vector::Unit(i);
      llt.solveInPlace(e);
      rate = std::max(rate, p_.drive.damping[i] * (S(1) / b[i] + e[i]));
    }
    // Power iteration on (th, q) = (vm, vl); the spring force is f = K (vm - vl) on the
    // motor side and -f on the link side.
    Vector vm, vl;
    for (int i = 0; i < Dof; ++i) {
      vm[i] = S(1) + S(0.37) * static_cast<S>(i);
      vl[i] = S(-1) + S(0.21) * static_cast<S>((i * 7) % Dof);
    }
    S lambda = S(0);
    for (int iter = 0; iter < 200; ++iter) {
      const Vector f = k.cwiseProduct(vm - vl);
      // Rayleigh quotient v^T K_t v / v^T diag(B, M) v.
      const S num = (vm - vl).dot(f);
      const S den = vm.dot(b.cwiseProduct(vm)) + vl.dot(m * vl);
      if (!(den > S(0))) return Status(StatusCode::invalid_argument);
      lambda = num / den;
      Vector wl = -f;
      llt.solveInPlace(wl);
      vm = f.cwiseQuotient(b);
      vl = wl;
      const S scale = std::max(vm.cwiseAbs().maxCoeff(), vl.cwiseAbs().maxCoeff());
      if (!(scale > S(0)) || !std::isfinite(scale)) return Status(StatusCode::invalid_argument);
      vm /= scale;
      vl /= scale;
    }
    omega = std::sqrt(std::max(S(0), lambda));
    damping_rate = rate;
    return Status::success();
  }

  // --- HAL views ---
  [[nodiscard]] PlantEncoders<S, Dof>& encoders() { return encoders_; }
  [[nodiscard]] const PlantEncoders<S, Dof>& encoders() const { return encoders_; }
  [[nodiscard]] PlantDrives<S, Dof>& drives() { return drives_; }
  [[nodiscard]] const PlantDrives<S, Dof>& drives() const { return drives_; }
  [[nodiscard]] const PlantClock<S>& clock() const { return clock_; }

  // --- inspection ---
  [[nodiscard]] const State& state() const { return state_; }
  [[nodiscard]] const Parameters& parameters() const { return p_; }
  // Transmission deflection th - q, rad, and torque K (th - q) + D (th' - q'), N m.
  [[nodiscard]] const Vector& deflection() const { return x_.delta; }
  [[nodiscard]] Vector transmission_torque() const {
    return p_.drive.stiffness.cwiseProduct(x_.delta) + p_.drive.damping.cwiseProduct(x_.delta_dot);
  }
  // The disturbance torque of the last tick, N m (held while the drive is disabled).
  [[nodiscard]] const Vector& disturbance() const { return disturbance_; }
  // Reflected rotor inertia B = J_m N^2, kg m^2 (after reset()).
  [[nodiscard]] const Vector& rotor_inertia() const { return rotor_; }
  [[nodiscard]] bool braked() const { return braked_; }
  [[nodiscard]] S substep() const { return p_.tick_period / static_cast<S>(p_.substeps); }
  [[nodiscard]] S time() const { return static_cast<S>(clock_.ticks_) * p_.tick_period; }

 private:
  struct Internal {
    Vector q = Vector::Zero();
    Vector qd = Vector::Zero();
    Vector delta = Vector::Zero();      // th - q
    Vector delta_dot = Vector::Zero();  // th' - q'
  };

  [[nodiscard]] static Internal axpy(const Internal& x, S a, const Internal& k) {
    Internal out;
    out.q = x.q + a * k.q;
    out.qd = x.qd + a * k.qd;
    out.delta = x.delta + a * k.delta;
    out.delta_dot = x.delta_dot + a * k.delta_dot;
    return out;
  }

  // dx/dt of the model at x with motor torque u (incl. disturbance).
  [[nodiscard]] Status derivative(const Internal& x, const Vector& u, Internal& dx) {
    const DriveParameters<S, Dof>& d = p_.drive;
    const Vector tau_t = d.stiffness.cwiseProduct(x.delta) + d.damping.cwiseProduct(x.delta_dot);
    Vector qdd;
    CONTOUR_TRY(forward_dynamics(p_.arm, data_, x.q, x.qd, tau_t, qdd));
    Vector thdd;
    if (braked_) {
      thdd.setZero();
    } else {
      for (int i = 0; i < Dof; ++i) {
        const S w = x.qd[i] + x.delta_dot[i];
        const S friction = d.viscous_friction[i] * w + d.coulomb_friction[i] * std::tanh(w / d.coulomb_velocity[i]);
        thdd[i] = (u[i] - tau_t[i] - friction) / rotor_[i];
      }
    }
    dx.q = x.qd;
    dx.qd = qdd;
    dx.delta = x.delta_dot;
    dx.delta_dot = thdd - qdd;
    return Status::success();
  }

  void publish() {
    state_.q = x_.q;
    state_.qd = x_.qd;
    state_.theta_m = x_.q + x_.delta;
    state_.theta_m_dot = x_.qd + x_.delta_dot;
    encoders_.truth_ = state_.theta_m;
  }

  [[nodiscard]] static Status check_vector(const Vector& v) {
    int bad = 0;
    if (!all_finite(v, &bad)) return Status(StatusCode::non_finite_input, bad);
    return Status::success();
  }

  [[nodiscard]] Status check_parameters() const {
    if (p_.substeps < 4) return Status(StatusCode::invalid_argument);
    if (!(p_.tick_period > S(0)) || !std::isfinite(p_.tick_period)) return Status(StatusCode::invalid_argument);
    if (!(p_.disturbance_bandwidth_hz > S(0)) || !std::isfinite(p_.disturbance_bandwidth_hz)) {
      return Status(StatusCode::invalid_argument);
    }
    if (!(p_.max_phase_per_substep > S(0))) return Status(StatusCode::invalid_argument);
    const DriveParameters<S, Dof>& d = p_.drive;
    const S h = substep();
    for (int i = 0; i < Dof; ++i) {
      const auto positive = [](S v) { return std::isfinite(v) && v > S(0); };
      const auto non_negative = [](S v) { return std::isfinite(v) && v >= S(0); };
      const bool ok = positive(d.gear_ratio[i]) && positive(d.rotor_inertia[i]) && positive(d.stiffness[i]) &&
                      non_negative(d.damping[i]) && non_negative(d.viscous_friction[i]) &&
                      non_negative(d.coulomb_friction[i]) && positive(d.coulomb_velocity[i]) &&
                      positive(d.torque_limit[i]) && p_.encoder[static_cast<std::size_t>(i)].valid() &&
                      non_negative(p_.encoder_noise_counts[i]) && non_negative(p_.disturbance_rms[i]);
      if (!ok) return Status(StatusCode::out_of_range, i);
      // The smooth Coulomb term's slope F_c / w_s on the rotor must be resolved by the
      // step (an explicit method is unstable beyond ~2.8).
      const S b = d.rotor_inertia[i] * d.gear_ratio[i] * d.gear_ratio[i];
      if (!(d.coulomb_friction[i] * h / (d.coulomb_velocity[i] * b) <= S(1))) {
        return Status(StatusCode::out_of_range, i);
      }
    }
    return Status::success();
  }

  Parameters p_;
  DynamicsData<S, Dof> data_{};
  Internal x_{};
  State state_{};
  Vector rotor_ = Vector::Ones();
  Vector disturbance_ = Vector::Zero();
  S disturbance_gain_ = S(0);
  S disturbance_drive_ = S(0);
  Gaussian<S> disturbance_rng_{};
  PlantEncoders<S, Dof> encoders_{};
  PlantDrives<S, Dof> drives_{};
  PlantClock<S> clock_{};
  Vector held_angle_ = Vector::Zero();  // th while the brake holds
  Vector q_carry_ = Vector::Zero();     // the Kahan compensation of q
  bool ready_ = false;
  bool braked_ = false;
  bool was_braked_ = false;
};

static_assert(hal::is_encoder_v<PlantEncoders<double, 6>>, "the plant's encoders meet the HAL");
static_assert(hal::is_joint_drive_v<PlantDrives<double, 6>, double, 6>, "the plant's drives meet the HAL");
static_assert(hal::is_tick_source_v<PlantClock<double>, double>, "the plant's clock meets the HAL");
static_assert(hal::is_encoder_v<PlantEncoders<float, 6>>, "the plant's encoders meet the HAL");
static_assert(hal::is_joint_drive_v<PlantDrives<float, 6>, float, 6>, "the plant's drives meet the HAL");

}  // namespace contour::sim
