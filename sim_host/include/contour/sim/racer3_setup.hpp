// The one parameter set of every simulated experiment: the Racer3-class plant
// (racer3_plant.hpp) with its payload, and the paper's C1 joint PID with gravity
// compensation tuned for it. Every controller and both paper cases use exactly these
// numbers; nothing here depends on the case or the controller.
//
// PID tuning. Each axis is treated as a rigid inertia J_i (the nominal link-side inertia
// plus the reflected rotor, racer3_plant.hpp) under a PID of bandwidth w = 2 pi f_c:
//     kp = J w^2,  kd = 2 zeta J w (zeta = 0.8),  ki = kp w / 8,
// so that the closed loop J s^2 + kd s + kp (+ ki / s) has its dominant poles near w.
// The integral is clamped to a quarter of each axis's torque limit (anti-windup). The
// velocity is the encoders' backward difference through a 400 Hz first-order low-pass.
// f_c = 8 Hz (16 Hz on the wrist) is the one number that was calibrated: the PID alone is
// to leave a contouring error of the paper's order on both cases (0.383 mm rms on
// Case 1, 0.553 mm on Case 2, 0.5x to 2x accepted); the figures it gives are in the
// README and in tests/sim. The paper does not state its gains.
#pragma once

#include "contour/dynamics.hpp"
#include "contour/racer3.hpp"
#include "contour/racer3_dynamics.hpp"
#include "contour/servo.hpp"
#include "contour/sim/racer3_plant.hpp"

#include <cmath>

namespace contour::sim::racer3 {

// The payload of every experiment: a 1 kg spindle at the TCP of the 100 mm tool.
template <typename S>
[[nodiscard]] constexpr S payload_kg() {
  return S(1);
}

// The PID bandwidth of every axis, Hz (see the file comment).
template <typename S>
[[nodiscard]] constexpr S pid_bandwidth_hz() {
  return S(8);
}

// The wrist axes (4-6), a tenth of the arm axes' inertia behind stiffer-for-their-load
// gears, run at this multiple of the arm axes' bandwidth, as industrial servo tuning does.
template <typename S>
[[nodiscard]] constexpr S wrist_bandwidth_factor() {
  return S(2);
}

// Nominal joint-side inertia of each axis, kg m^2: the link's (racer3_plant.hpp) plus
// the reflected rotor J_m N^2.
template <typename S>
[[nodiscard]] inline JointVector<S, dof> nominal_axis_inertia() {
  const DriveParameters<S, dof> d = plant_parameters<S>().drive;
  return nominal_link_inertia<S>() + d.rotor_inertia.cwiseProduct(d.gear_ratio).cwiseProduct(d.gear_ratio);
}

// The servo configuration (C1), its encoders matched to the plant's.
template <typename S>
[[nodiscard]] inline ServoConfig<S, dof> servo_config(S bandwidth_hz = pid_bandwidth_hz<S>(),
                                                      std::int32_t ticks_per_sample = 5) {
  const PlantParameters<S, dof> plant = plant_parameters<S>(payload_kg<S>());
  const JointVector<S, dof> j = nominal_axis_inertia<S>();
  const S zeta = S(0.8);
  ServoConfig<S, dof> c;
  for (int i = 0; i < dof; ++i) {
    const S w = S(2) * pi_v<S> * bandwidth_hz * (i >= 3 ? wrist_bandwidth_factor<S>() : S(1));
    c.kp[i] = j[i] * (w * w);
    c.kd[i] = j[i] * (S(2) * zeta * w);
    c.ki[i] = c.kp[i] * (w / S(8));
  }
  c.integrator_limit = plant.drive.torque_limit * S(0.25);
  // 0.1 rad: far above any error of a healthy pass (10 mrad at most, at the start of
  // Case 2), and the range of the compact log's codes (3.1 urad an lsb).
  c.following_error_limit = JointVector<S, dof>::Constant(S(0.1));
  c.encoder = plant.encoder;
  c.tick_period = plant.tick_period;
  c.ticks_per_sample = ticks_per_sample;
  c.velocity_filter_hz = S(400);
  c.gravity_compensation = true;
  // Stuck encoder: 50 ms without a count while the feedback pushes with the axis's
  // Coulomb friction or more (more must move it: a healthy 17-bit encoder then changes
  // by many counts; its noise alone changes the count most ticks).
  c.stuck_encoder_ticks = 250;
  c.stuck_encoder_torque = plant.drive.coulomb_friction;
  return c;
}

}  // namespace contour::sim::racer3
