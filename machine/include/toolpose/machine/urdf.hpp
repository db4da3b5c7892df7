#pragma once
/// URDF robot descriptions as machines (docs/interface.md, "URDF"), read with urdfdom: links are
/// frames, joints keep their names and types (revolute, continuous, prismatic, fixed, floating,
/// planar), metres and radians become millimetres and degrees here, at the interface.
///
/// A `mimic` joint follows its master — value = multiplier · master + offset — and takes no
/// value of its own. urdfdom keeps no document order: the joints come in depth-first order from
/// the root link, siblings by joint name (for URDFs named joint1, joint2, ... that is their
/// order), which is the order of the machine's values and of its default CAN layout.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/machine/machine.hpp"

namespace toolpose::machine {

struct UrdfRobot {
  std::string name;
  std::vector<JointDescription> joints;  ///< in interface units (mm, deg)
  std::string root_link;
};

/// Parses URDF text. Throws InputFileError `SOURCE: reason`, the reason urdfdom's own message
/// (which names the element) or ours: `joint 'NAME': ...`.
UrdfRobot parse_urdf(std::string_view xml, const std::string& source_name);

/// Reads and parses a URDF file. Throws InputFileError (also when it cannot be read).
UrdfRobot load_urdf_file(const std::filesystem::path& path);

}  // namespace toolpose::machine
