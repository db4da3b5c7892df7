// Forward kinematics of the embedded default machine through the installed libraries: prints the
// tool position at X = 40, Y = 5, C = 90 (values in the machine's order C, X, Y).
#include <cstdio>
#include <vector>

#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose.hpp"

int main() {
  const toolpose::machine::Machine& m = toolpose::machine::default_machine();
  toolpose::machine::PoseSolver solver(m);
  toolpose::machine::Pose pose;
  const std::vector<double> values = {90, 40, 5};
  solver.solve(values, toolpose::kinematics::EulerOrder::ZYX, pose);
  const auto& p = pose.T_reference_tool.p;
  std::printf("%s %g %g %g\n", m.name.c_str(), p.x(), p.y(), p.z());
  return 0;
}
