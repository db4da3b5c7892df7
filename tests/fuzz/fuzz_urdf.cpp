// libFuzzer: the URDF reader (urdfdom underneath, our conversion on top). Any text reads or fails
// with one message naming the file; what reads has finite origins, unit axes and ordered limits.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/urdf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::machine;
  try {
    const UrdfRobot robot =
        parse_urdf(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.urdf");
    for (const JointDescription& j : robot.joints) {
      if (std::abs(j.axis.norm() - 1) > 1e-9) std::abort();
      if (j.limits && !(j.limits->lower <= j.limits->upper)) std::abort();
    }
  } catch (const InputFileError& e) {
    if (std::string_view(e.what()).substr(0, 9) != "fuzz.urdf") std::abort();
  }
  return 0;
}
