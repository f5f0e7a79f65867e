// Inverse kinematics (lib/include/contour/kinematics.hpp) of the Racer3 on arbitrary
// targets, seeds and options: an ok status means a finite solution within the joint
// limits that reaches the target to the stated tolerance; an error leaves the output
// as it was.
#include <contour/racer3.hpp>

#include "fuzz_input.hpp"

namespace {

template <typename S>
void run(contour::fuzz::Input& in) {
  static const contour::SerialChain<S, 6> model = contour::racer3::model<S>();
  static contour::ChainData<S, 6> data;
  contour::Pose<S> target;
  target.position = contour::Vec3<S>(S(in.real(1)), S(in.real(1)), S(in.real(1)));
  const contour::Vec3<S> axis(S(in.real()), S(in.real()), S(in.real()));
  if (in.byte() % 4 != 0 && std::isfinite(axis.norm()) && axis.norm() > S(1e-6)) {
    target.rotation = Eigen::AngleAxis<S>(S(in.real(4)), axis.normalized()).toRotationMatrix();
  } else {
    for (int i = 0; i < 9; ++i) target.rotation.data()[i] = S(in.real(2));
  }
  contour::JointVector<S, 6> seed;
  for (int i = 0; i < 6; ++i) seed[i] = S(in.real(3.2));
  contour::IkOptions<S> options;
  if (in.byte() % 3 == 0) {
    options.max_iterations = in.byte() % 80 - 5;
    options.singular_threshold = S(in.real(1e-2));
  }
  contour::JointVector<S, 6> q = contour::JointVector<S, 6>::Constant(S(7));
  contour::IkReport<S> report;
  const contour::Status s = contour::inverse_kinematics(model, data, target, seed, options, q, &report);
  if (!s.ok()) {
    if (q != contour::JointVector<S, 6>::Constant(S(7))) contour::fuzz::fail("ik", "error but output written");
    return;
  }
  if (!contour::fuzz::finite(q)) contour::fuzz::fail("ik", "ok but a non-finite solution");
  if (!contour::check_joint_limits(model, q).ok()) contour::fuzz::fail("ik", "ok but outside the joint limits");
  if (!contour::forward_kinematics(model, data, q).ok()) contour::fuzz::fail("ik", "ok but FK fails");
  const S tol = std::numeric_limits<S>::digits > 30 ? S(1e-8) : S(1e-4);
  if (!((data.tcp.position - target.position).norm() <= tol)) contour::fuzz::fail("ik", "ok but misses the target");
}

}  // namespace

CONTOUR_FUZZ_BOTH_PRECISIONS(run)
