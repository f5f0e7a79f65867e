// The joint configurations of the firmware forward-kinematics check, shared by the
// image (port/firmware/fk_check) and the host comparison (tests/firmware), so both
// sides evaluate exactly the same inputs. Plain constexpr floats: no Eigen needed.
//
// Robot joint convention (not DH), radians, written in degrees for the reader. The
// conversion is one float multiplication, rounded the same on every IEEE-754 compiler;
// the image echoes the bits it used and the host checks them.
// Joint limits of the Racer3 (deg): J1 +-170, J2 -95..135, J3 -155..90, J4 +-200,
// J5 +-125, J6 +-2700.
#pragma once

namespace contour::fk_check {

constexpr int joint_count = 6;
constexpr int config_count = 12;

constexpr float deg(float degrees) { return degrees * 0.0174532925f; }

struct Config {
  const char* name;
  float q[joint_count];
};

constexpr Config configs[config_count] = {
    {"zero", {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f}},  // also wrist-singular (q5 = 0)
    {"work", {deg(10.0f), deg(20.0f), deg(-30.0f), deg(15.0f), deg(45.0f), deg(-20.0f)}},
    {"lower_limits", {deg(-170.0f), deg(-95.0f), deg(-155.0f), deg(-200.0f), deg(-125.0f), deg(-2700.0f)}},
    {"upper_limits", {deg(170.0f), deg(135.0f), deg(90.0f), deg(200.0f), deg(125.0f), deg(2700.0f)}},
    {"mixed_limits", {deg(-170.0f), deg(135.0f), deg(-155.0f), deg(200.0f), deg(-125.0f), deg(2700.0f)}},
    // q5 = 0 aligns the axes of joints 4 and 6: wrist singular.
    {"wrist_singular", {deg(30.0f), deg(10.0f), deg(-20.0f), deg(40.0f), 0.0f, deg(-40.0f)}},
    {"near_wrist_singular", {deg(30.0f), deg(10.0f), deg(-20.0f), deg(40.0f), 1.0e-3f, deg(-40.0f)}},
    {"near_wrist_singular_neg", {deg(-60.0f), deg(45.0f), deg(10.0f), deg(-90.0f), deg(-0.5f), deg(120.0f)}},
    {"right_angles", {0.0f, deg(90.0f), deg(-90.0f), 0.0f, deg(90.0f), 0.0f}},
    {"irregular", {deg(12.5f), deg(-40.0f), deg(33.0f), deg(77.0f), deg(-60.0f), deg(150.0f)}},
    {"reach_back", {deg(-90.0f), deg(100.0f), deg(-120.0f), deg(-150.0f), deg(100.0f), deg(-1000.0f)}},
    {"small_angles", {1.0e-4f, -2.0e-4f, 3.0e-4f, -4.0e-4f, 5.0e-4f, -6.0e-4f}},
};

}  // namespace contour::fk_check
