// The feasibility check (lib/include/contour/feasibility.hpp) in float on the target,
// on the joint references of feasibility_cases.hpp with the Racer3's motion limits.
// tests/firmware/feasibility_matches_host.cpp runs this image in QEMU and checks that
// the host refuses the same sample of each case for the same joint and check.
//
// Output, one line per case:
//   feasibility_check begin <case count>
//   case <i> <name> status <code> sample <k> joint <j> check <c> value <float> overload <n>
//   feasibility_check end
// (code: the StatusCode as a number, check: the FeasibilityCheck as a number, value: the
// refused value as console::write_float prints it, its bits then the decimal.)
#include "feasibility_cases.hpp"
#include "report_fields.hpp"

#include <contour/port/console.hpp>

#include <cstdint>

namespace {

namespace console = contour::port;
namespace cases = contour::feasibility_check;
constexpr int dof = cases::joint_count;
using Vector = cases::Vector;

// NOLINTBEGIN(cppcoreguidelines-avoid-non-const-global-variables): the workspaces live in .bss by design
const contour::SerialChain<float, dof> chain = contour::racer3::model<float>();
const contour::RigidBodyModel<float, dof> body = contour::racer3::rigid_body_model<float>(3.0f);
contour::ChainData<float, dof> chain_data;
contour::DynamicsData<float, dof> dynamics_data;
Vector q_d[cases::max_samples];
// NOLINTEND(cppcoreguidelines-avoid-non-const-global-variables)

void run_case(int i) {
  const cases::Case& c = cases::cases[i];
  const contour::FeasibilityReport<float> r = cases::check_case(c, chain, body, chain_data, dynamics_data, q_d);
  console::write("case ");
  console::write_int(i);
  console::write(" ");
  console::write(c.name);
  contour::firmware::write_feasibility_fields(r);
  console::write("\n");
}

}  // namespace

int main() {
  console::write("feasibility_check begin ");
  console::write_int(cases::case_count);
  console::write("\n");
  for (int i = 0; i < cases::case_count; ++i) run_case(i);
  console::write_line("feasibility_check end");
  return 0;
}
