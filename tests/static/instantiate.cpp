// Instantiates the library's class templates for both scalar types, so that
// clang-tidy and cppcheck see the template code with real types (a template that is
// never instantiated is only half checked). Analysed by run_static.sh, never linked.
#include <contour/contour_error.hpp>
#include <contour/dynamics.hpp>
#include <contour/hal/hal.hpp>
#include <contour/joint_reference.hpp>
#include <contour/kinematics.hpp>
#include <contour/learning.hpp>
#include <contour/paper_cases.hpp>
#include <contour/q_filter.hpp>
#include <contour/racer3.hpp>
#include <contour/racer3_dynamics.hpp>
#include <contour/reference.hpp>
#include <contour/rotation.hpp>
#include <contour/servo.hpp>
#include <contour/span.hpp>
#include <contour/status.hpp>
#include <contour/types.hpp>

namespace contour {

// S = float
template class Span<float>;
template class IndexAccumulator<float>;
template class RigidBodyGravity<float, 6>;
template class JointReference<float, 6, 64>;
template class SampledReference<float, 600>;
template class JointIlc<float, 64, 16>;
template class TaskIlc<float, 64, 16>;
template class paper::Case1Ellipse<float>;
template class paper::Case2Astroid<float>;
template class Servo<float, 6, 64, RigidBodyGravity<float, 6>>;

// S = double
template class Span<double>;
template class IndexAccumulator<double>;
template class RigidBodyGravity<double, 6>;
template class JointReference<double, 6, 64>;
template class SampledReference<double, 600>;
template class JointIlc<double, 64, 16>;
template class TaskIlc<double, 64, 16>;
template class paper::Case1Ellipse<double>;
template class paper::Case2Astroid<double>;
template class Servo<double, 6, 64, RigidBodyGravity<double, 6>>;

}  // namespace contour
