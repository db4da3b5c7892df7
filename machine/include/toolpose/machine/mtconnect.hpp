#pragma once
/// MTConnect (docs/interface.md, "MTConnect"): the device document an agent loads as its
/// Devices.xml, generated from the machine model, and the SHDR values of a pose. Pure: strings
/// out, no sockets (the adapter is in service/).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/machine/drive_monitor.hpp"
#include "toolpose/machine/machine.hpp"
#include "toolpose/machine/pose.hpp"

namespace toolpose::machine {

/// An XML id and SHDR key from a name: characters outside [A-Za-z0-9_] become `_`, and a name
/// that does not start with a letter or `_` gets a `_` in front (an XML NCName).
std::string mtconnect_id(std::string_view name);

/// The SHDR keys = DataItem ids, in the order they are sent: `avail`, `<value>_act` per movable
/// joint value with a unit (mm or deg; made unique when two names map to one id), `tool_pos`,
/// `tool_orient`, `feed`, on a machine with tools `tool_number`, then `<value>_drive` per value
/// from a CANopen node.
struct MtconnectKeys {
  std::vector<std::string> keys;
  std::vector<int> value_of_key;  ///< per key: the Machine::values index, −1 for the others
  std::vector<bool> drive_key;    ///< per key: a `<value>_drive` key
  /// per key: the tool's place (position, orientation, feed), known only while every axis is
  /// fresh
  std::vector<bool> tool_place_key;
};
MtconnectKeys mtconnect_keys(const Machine& m, const DriveLayout* drives);

/// The MTConnectDevices 2.5 document: one Device (`name` the machine's, `uuid`), `avail`; Axes
/// with a Linear (POSITION, MILLIMETER) or Rotary (ANGLE, DEGREE) component per value; a
/// Controller/Path with tool_pos, tool_orient, feed (and TOOL_NUMBER on a machine with tools);
/// the kinematic chain as Motion elements
/// (PRISMATIC, REVOLUTE, CONTINUOUS in the axis components, FIXED in the Device's Configuration)
/// relative to a MACHINE coordinate system at the machine's root frame. `creation_time` is ISO
/// 8601 UTC.
std::string mtconnect_devices_xml(const Machine& m, const DriveLayout* drives,
                                  std::string_view uuid, std::string_view creation_time);

/// The value of every key for a pose (same order as mtconnect_keys): numbers in shortest
/// round-trip form (`x y z` for tool_pos, Euler XYZ `a b c` in degrees for tool_orient),
/// `UNAVAILABLE` for a stale axis and for feed (poses carry no velocity yet); `avail` is left to
/// the caller. `drives`: per node, the states at the pose (empty when not CANopen).
/// `tool_number`: the pose's active tool (`UNAVAILABLE` when none is known yet).
void mtconnect_values(const MtconnectKeys& keys, const Pose& pose, const std::vector<bool>& stale,
                      const DriveLayout* layout, const std::vector<DriveSample>& drives,
                      std::vector<std::string>& out, std::int32_t tool_number = 0);

/// A value as SHDR carries it: `|` (the separator) and line ends cannot appear in one, so they
/// become `\|`-free stand-ins: `|` → `/`, CR and LF → space.
std::string shdr_value(std::string_view value);

}  // namespace toolpose::machine
