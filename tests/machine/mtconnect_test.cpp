// The MTConnect pieces of the machine model: ids from names, the keys, the values of a pose.
#include "toolpose/machine/mtconnect.hpp"

#include <gtest/gtest.h>

#include "toolpose/machine/machine_file.hpp"

namespace toolpose::machine {
namespace {

TEST(MtconnectId, NamesBecomeNcNames) {
  EXPECT_EQ(mtconnect_id("X"), "X");
  EXPECT_EQ(mtconnect_id("X slide|2"), "X_slide_2");
  EXPECT_EQ(mtconnect_id("2nd head"), "_2nd_head");
  EXPECT_EQ(mtconnect_id("\"q\""), "_q_");
  EXPECT_EQ(mtconnect_id(""), "_");
  EXPECT_EQ(mtconnect_id("Ä"), "__");  // two UTF-8 bytes
}

TEST(MtconnectKeys, InOrderAndUnique) {
  const Machine& m = default_machine();
  const MtconnectKeys k = mtconnect_keys(m, nullptr);
  EXPECT_EQ(k.keys, (std::vector<std::string>{"avail", "C_act", "X_act", "Y_act", "tool_pos",
                                              "tool_orient", "feed"}));
  EXPECT_EQ(k.value_of_key[1], 0);
  // Names that map to one id are told apart.
  const Machine odd = parse_machine(R"({"format": "toolpose-machine/1", "name": "n",
    "reference_frame": "base", "tool_frame": "b",
    "joints": [{"name": "X slide", "type": "prismatic", "parent": "base", "child": "a",
                "limits": {"lower": 0, "upper": 1}},
               {"name": "X|slide", "type": "prismatic", "parent": "a", "child": "b",
                "limits": {"lower": 0, "upper": 1}}]})",
                                    "odd.json", ".");
  const MtconnectKeys ko = mtconnect_keys(odd, nullptr);
  EXPECT_EQ(ko.keys[1], "X_slide_act");
  EXPECT_EQ(ko.keys[2], "X_slide_2_act");
}

TEST(MtconnectValues, RoundTripNumbersAndUnavailable) {
  const Machine& m = default_machine();
  PoseSolver solver(m);
  Pose pose;
  const std::vector<double> values = {90, 40, 5};  // C, X, Y
  solver.solve(values, kinematics::EulerOrder::ZYX, pose);
  const MtconnectKeys k = mtconnect_keys(m, nullptr);
  std::vector<std::string> out;
  mtconnect_values(k, pose, {false, false, true}, nullptr, {}, out);
  EXPECT_EQ(out[1], "90.0");
  EXPECT_EQ(out[2], "40.0");
  EXPECT_EQ(out[3], "UNAVAILABLE");    // Y stale
  EXPECT_EQ(out[4], "5.0 -40.0 0.0");  // docs/interface.md: X = 40, Y = 5, C = 90
  // R = [[0, 1, 0], [0, 0, 1], [1, 0, 0]] = Rx(a)·Ry(b)·Rz(c) with a = -90, b = 0, c = -90.
  EXPECT_EQ(out[5], "-90.0 0.0 -90.0");
  EXPECT_EQ(out[6], "UNAVAILABLE");
}

TEST(ShdrValue, NoSeparatorOrLineEndInAValue) {
  EXPECT_EQ(shdr_value("a|b\nc\rd"), "a/b c d");
}

}  // namespace
}  // namespace toolpose::machine
