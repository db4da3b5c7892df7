// libFuzzer: the machine-file loader. Any text loads or fails with one message naming the file;
// a loaded machine computes a pose.
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::machine;
  try {
    const Machine m = parse_machine(std::string_view(reinterpret_cast<const char*>(data), size),
                                    "fuzz.json", "/");
    PoseSolver solver(m);
    Pose pose;
    std::vector<double> values(m.values.size(), 1.0);
    solver.solve(values, toolpose::kinematics::EulerOrder::ZYX, pose);
  } catch (const MachineFileError& e) {
    // The machine file, or a file it names (a URDF, relative to "/") that is at fault.
    const std::string_view what = e.what();
    if (what.substr(0, 9) != "fuzz.json" && what.substr(0, 1) != "/") std::abort();
  }
  return 0;
}
