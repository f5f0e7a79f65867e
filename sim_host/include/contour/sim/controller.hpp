// The four controllers of the paper's comparison (Section IV-B) as the tools and the pil
// image name them on their command lines and in summary.json. Heap-free: the pil image
// includes it too.
#pragma once

namespace contour::sim {

enum class Controller { pid, joint_ilc, ccilc, newton_ilc };

// Every controller, in the paper's order C1..C4.
inline constexpr Controller all_controllers[] = {Controller::pid, Controller::joint_ilc, Controller::ccilc,
                                                 Controller::newton_ilc};

// The command-line name of each controller.
constexpr const char* controller_name(Controller c) {
  switch (c) {
    case Controller::pid: return "pid";
    case Controller::joint_ilc: return "joint-ilc";
    case Controller::ccilc: return "ccilc";
    case Controller::newton_ilc: return "newton-ilc";
  }
  return "?";
}

// The paper's label of each controller.
constexpr const char* controller_label(Controller c) {
  switch (c) {
    case Controller::pid: return "C1";
    case Controller::joint_ilc: return "C2";
    case Controller::ccilc: return "C3";
    case Controller::newton_ilc: return "C4";
  }
  return "?";
}

}  // namespace contour::sim
