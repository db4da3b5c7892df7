#include "toolpose/machine/mtconnect.hpp"

#include <algorithm>
#include <map>
#include <set>

#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/euler.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::machine {

namespace kin = toolpose::kinematics;

std::string mtconnect_id(std::string_view name) {
  std::string id;
  for (char c : name) {
    const bool ok =
        (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
    id += ok ? c : '_';
  }
  if (id.empty() || (id[0] >= '0' && id[0] <= '9')) id.insert(id.begin(), '_');
  return id;
}

namespace {

// The id of each value, unique among themselves and the fixed keys.
std::vector<std::string> value_ids(const Machine& m) {
  std::vector<std::string> ids;
  std::map<std::string, int> used = {
      {"avail", 1}, {"tool_pos", 1}, {"tool_orient", 1}, {"feed", 1}};
  for (const JointValue& v : m.values) {
    std::string id = mtconnect_id(v.name);
    for (int n = 2; used.count(id + "_act") || used.count(id); ++n) {
      id = mtconnect_id(v.name) + "_" + std::to_string(n);
    }
    used[id] = 1;
    used[id + "_act"] = 1;
    ids.push_back(id);
  }
  return ids;
}

void append_escaped(std::string& out, std::string_view s) {
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
}

std::string numbers(std::initializer_list<double> v) {
  std::string out;
  for (double x : v) {
    if (!out.empty()) out += ' ';
    append_number(out, x + 0.0);
  }
  return out;
}

std::string vec3(const Eigen::Vector3d& v) {
  return numbers({v.x(), v.y(), v.z()});
}

// Fixed-axis roll, pitch, yaw in degrees of a rotation (R = Rz(yaw)·Ry(pitch)·Rx(roll)).
Eigen::Vector3d rpy_deg(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d zyx = kin::matrix_to_euler(kin::EulerOrder::ZYX, R);
  return {kin::rad_to_deg(zyx.z()), kin::rad_to_deg(zyx.y()), kin::rad_to_deg(zyx.x())};
}

const char* motion_type(kin::JointType t) {
  switch (t) {
    case kin::JointType::prismatic:
      return "PRISMATIC";
    case kin::JointType::revolute:
      return "REVOLUTE";
    case kin::JointType::continuous:
      return "CONTINUOUS";
    case kin::JointType::fixed:
      return "FIXED";
    default:
      return nullptr;  // multi-value joints and screws: no single MTConnect motion
  }
}

}  // namespace

MtconnectKeys mtconnect_keys(const Machine& m, const DriveLayout* drives) {
  MtconnectKeys k;
  auto add = [&](std::string key, int value, bool drive, bool tool_place = false) {
    k.keys.push_back(std::move(key));
    k.value_of_key.push_back(value);
    k.drive_key.push_back(drive);
    k.tool_place_key.push_back(tool_place);
  };
  add("avail", -1, false);
  const std::vector<std::string> ids = value_ids(m);
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    if (m.values[i].unit.empty()) continue;  // quaternion components: no MTConnect axis
    add(ids[i] + "_act", static_cast<int>(i), false);
  }
  add("tool_pos", -1, false, true);
  add("tool_orient", -1, false, true);
  add("feed", -1, false, true);
  if (m.tools) add("tool_number", -1, false);  // docs/interface.md, "Tools"
  if (drives) {
    for (std::size_t i = 0; i < m.values.size(); ++i) {
      if (drives->node_of_value[i] >= 0) add(ids[i] + "_drive", static_cast<int>(i), true);
    }
  }
  return k;
}

namespace {

// The device document of one machine (mtconnect_devices_xml): each joint a Motion, each value an
// axis, the tool's pose on the controller's Path.
class DevicesDocument {
 public:
  DevicesDocument(const Machine& m, const DriveLayout* drives)
      : m_(m), model_(m.model), drives_(drives), ids_(value_ids(m)) {
    name_motions();
    // The tip frame of a machine's tools moves with the active tool, not with an axis: a FIXED
    // Motion at the mount frame, described as the tip of the tool TOOL_NUMBER names.
    tip_ = m.tools ? model_.find_frame(m.tools->tip_frame).value_or(-1) : -1;
  }

  std::string xml(std::string_view uuid, std::string_view creation_time) const {
    std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    x += "<MTConnectDevices xmlns=\"urn:mtconnect.org:MTConnectDevices:2.5\" "
         "xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
         "xsi:schemaLocation=\"urn:mtconnect.org:MTConnectDevices:2.5 "
         "http://schemas.mtconnect.org/schemas/MTConnectDevices_2.5.xsd\">\n";
    x += "  <Header creationTime=\"" + std::string(creation_time) +
         "\" sender=\"toolpose\" instanceId=\"1\" version=\"2.5.0.0\" assetBufferSize=\"1024\" "
         "assetCount=\"0\" bufferSize=\"131072\" deviceModelChangeTime=\"" +
         std::string(creation_time) + "\"/>\n";
    device(x, uuid);
    x += "      </Configuration>\n      <DataItems>\n"
         "        <DataItem id=\"avail\" type=\"AVAILABILITY\" category=\"EVENT\"/>\n"
         "      </DataItems>\n      <Components>\n        <Axes id=\"axes\">\n"
         "          <Components>\n";
    for (std::size_t i = 0; i < m_.values.size(); ++i) axis(x, i);
    x += "          </Components>\n        </Axes>\n";
    controller(x);
    x += "      </Components>\n    </Device>\n  </Devices>\n</MTConnectDevices>\n";
    return x;
  }

 private:
  // Each joint's Motion id. Every id in the document is unique: the Motions' are made so against
  // the others.
  void name_motions() {
    std::set<std::string> used = {"device", "machine_cs", "avail",       "axes", "controller",
                                  "path",   "tool_pos",   "tool_orient", "feed", "tool_number"};
    for (const std::string& id : ids_) used.insert({id + "_axis", id + "_act", id + "_drive"});
    motion_id_.resize(static_cast<std::size_t>(model_.frame_count()));
    for (int f = 1; f < model_.frame_count(); ++f) {
      std::string id = mtconnect_id(model_.joint_name(f)) + "_motion";
      for (int n = 2; used.count(id); ++n) {
        id = mtconnect_id(model_.joint_name(f)) + "_motion_" + std::to_string(n);
      }
      used.insert(id);
      motion_id_[static_cast<std::size_t>(f)] = id;
    }
  }

  // Frame f's Motion, with the Transformation relative to the Motion before it: the parent
  // joint's constant tip (DH joints have one) times this joint's origin.
  std::string motion(int f, const char* indent) const {
    const kin::Model& model = model_;
    const int tip = tip_;
    const std::vector<std::string>& motion_id = motion_id_;
    const kin::Joint& j = model.joint(f);
    const char* type = f == tip ? "FIXED" : motion_type(j.type);
    if (!type) return std::string();
    kin::Transform T = j.origin;
    int parent = model.parent(f);
    // The Motion before it: the nearest ancestor joint that has one.
    while (parent > 0 && !motion_type(model.joint(parent).type)) parent = model.parent(parent);
    if (model.parent(f) > 0 && model.joint(model.parent(f)).has_tip) {
      T = model.joint(model.parent(f)).tip * T;
    }
    std::string x = indent;
    x += "<Motion id=\"" + motion_id[static_cast<std::size_t>(f)] + "\" type=\"" + type +
         "\" actuation=\"" + (j.type == kin::JointType::fixed || f == tip ? "NONE" : "DIRECT") +
         "\" coordinateSystemIdRef=\"machine_cs\"";
    if (parent > 0) x += " parentIdRef=\"" + motion_id[static_cast<std::size_t>(parent)] + "\"";
    x += ">\n";
    x += indent;
    x += "  <Description>joint ";
    append_escaped(x, model.joint_name(f));
    x += ": ";
    append_escaped(x, model.frame_name(model.parent(f)));
    x += " to ";
    append_escaped(x, model.frame_name(f));
    if (f == tip)
      x += " (the active tool's tip, offset per the tool table; TOOL_NUMBER says which)";
    x += "</Description>\n";
    x += indent;
    x += "  <Transformation><Translation>" + vec3(T.p) + "</Translation><Rotation>" +
         vec3(rpy_deg(T.R)) + "</Rotation></Transformation>\n";
    if (j.type != kin::JointType::fixed && f != tip) {
      x += indent;
      x += "  <Axis>" + vec3(j.axis) + "</Axis>\n";
    }
    x += indent;
    x += "</Motion>\n";
    return x;
  }

  // The Device element up to its Configuration's fixed Motions.
  void device(std::string& x, std::string_view uuid) const {
    x += "  <Devices>\n    <Device id=\"device\" name=\"";
    append_escaped(x, m_.name);
    x += "\" uuid=\"";
    append_escaped(x, uuid);
    x += "\">\n      <Description manufacturer=\"toolpose\">";
    append_escaped(x, m_.name);
    x += ": the tool (frame ";
    append_escaped(x, m_.tool_frame);
    x += ") relative to ";
    append_escaped(x, m_.reference_frame);
    x += ", from toolpose</Description>\n";
    x += "      <Configuration>\n        <CoordinateSystems>\n"
         "          <CoordinateSystem id=\"machine_cs\" type=\"MACHINE\" name=\"";
    append_escaped(x, model_.frame_name(0));
    x += "\"/>\n        </CoordinateSystems>\n";
    for (int f = 1; f < model_.frame_count(); ++f) {
      if (model_.joint(f).type == kin::JointType::fixed || f == tip_) x += motion(f, "        ");
    }
  }

  // Value i as a Linear or Rotary axis (none for a quaternion component).
  void axis(std::string& x, std::size_t i) const {
    const JointValue& v = m_.values[i];
    if (v.unit.empty()) return;
    const bool linear = v.unit == "mm";
    const int f = v.frame;
    // The Motion goes with the joint's first value only.
    const bool first_value = model_.value_offset(f) == v.q_index;
    x += std::string("            <") + (linear ? "Linear" : "Rotary") + " id=\"" + ids_[i] +
         "_axis\" name=\"";
    append_escaped(x, v.name);
    x += "\">\n";
    const std::string m_xml = first_value ? motion(f, "                ") : std::string();
    if (!m_xml.empty()) {
      x += "              <Configuration>\n" + m_xml + "              </Configuration>\n";
    }
    x += "              <DataItems>\n";
    x += "                <DataItem id=\"" + ids_[i] + "_act\" type=\"" +
         (linear ? "POSITION" : "ANGLE") + "\" subType=\"ACTUAL\" category=\"SAMPLE\" units=\"" +
         (linear ? "MILLIMETER" : "DEGREE") + "\"/>\n";
    if (drives_ && drives_->node_of_value[i] >= 0) {
      x += "                <DataItem id=\"" + ids_[i] +
           "_drive\" type=\"MESSAGE\" category=\"EVENT\" name=\"cia402_state\"/>\n";
    }
    x += "              </DataItems>\n            </";
    x += linear ? "Linear" : "Rotary";
    x += ">\n";
  }

  // The controller's Path: the tool's position, orientation and feed, and its number.
  void controller(std::string& x) const {
    x += "        <Controller id=\"controller\">\n          <Components>\n"
         "            <Path id=\"path\">\n              <DataItems>\n"
         "                <DataItem id=\"tool_pos\" type=\"PATH_POSITION\" subType=\"ACTUAL\" "
         "category=\"SAMPLE\" units=\"MILLIMETER_3D\" coordinateSystem=\"WORK\"/>\n"
         "                <DataItem id=\"tool_orient\" type=\"ORIENTATION\" subType=\"ACTUAL\" "
         "category=\"SAMPLE\" units=\"DEGREE_3D\"/>\n"
         "                <DataItem id=\"feed\" type=\"PATH_FEEDRATE\" subType=\"ACTUAL\" "
         "category=\"SAMPLE\" units=\"MILLIMETER/SECOND\"/>\n";
    if (m_.tools) {
      x += "                <DataItem id=\"tool_number\" type=\"TOOL_NUMBER\" "
           "category=\"EVENT\"/>\n";
    }
    x += "              </DataItems>\n            </Path>\n          </Components>\n"
         "        </Controller>\n";
  }

  const Machine& m_;
  const kin::Model& model_;
  const DriveLayout* drives_;
  const std::vector<std::string> ids_;
  std::vector<std::string> motion_id_;
  int tip_ = -1;
};

}  // namespace

std::string mtconnect_devices_xml(const Machine& m, const DriveLayout* drives,
                                  std::string_view uuid, std::string_view creation_time) {
  return DevicesDocument(m, drives).xml(uuid, creation_time);
}

void mtconnect_values(const MtconnectKeys& keys, const Pose& pose, const std::vector<bool>& stale,
                      const DriveLayout* layout, const std::vector<DriveSample>& drives,
                      std::vector<std::string>& out, std::int32_t tool_number) {
  out.resize(keys.keys.size());
  const Eigen::Vector3d xyz = kin::matrix_to_euler(kin::EulerOrder::XYZ, pose.T_reference_tool.R);
  for (std::size_t k = 0; k < keys.keys.size(); ++k) {
    std::string& v = out[k];
    v.clear();
    const int value = keys.value_of_key[k];
    if (keys.drive_key[k]) {
      const int node = layout ? layout->node_of_value[static_cast<std::size_t>(value)] : -1;
      const DriveSample* d = node >= 0 && static_cast<std::size_t>(node) < drives.size()
                                 ? &drives[static_cast<std::size_t>(node)]
                                 : nullptr;
      if (d && d->has_statusword) {
        v = can::cia402_state_name(can::cia402_state(d->statusword));
      } else {
        v = "UNAVAILABLE";
      }
    } else if (value >= 0) {
      if (stale[static_cast<std::size_t>(value)]) {
        v = "UNAVAILABLE";
      } else {
        append_number(v, pose.values[static_cast<std::size_t>(value)] + 0.0);
      }
    } else if (keys.keys[k] == "tool_pos") {
      v = vec3(pose.T_reference_tool.p);
    } else if (keys.keys[k] == "tool_orient") {
      v = numbers({kin::rad_to_deg(xyz.x()), kin::rad_to_deg(xyz.y()), kin::rad_to_deg(xyz.z())});
    } else if (keys.keys[k] == "tool_number") {
      if (tool_number == kNoToolYet) {
        v = "UNAVAILABLE";
      } else {
        v = std::to_string(tool_number);
      }
    } else if (keys.keys[k] == "feed") {  // PATH_FEEDRATE is in mm/s
      if (pose.velocity) {
        append_number(v, pose.velocity->linear_mm_s.norm() + 0.0);
      } else {
        v = "UNAVAILABLE";
      }
    }
  }
}

std::string shdr_value(std::string_view value) {
  std::string out(value);
  for (char& c : out) {
    if (c == '|') c = '/';
    if (c == '\n' || c == '\r') c = ' ';
  }
  return out;
}

}  // namespace toolpose::machine
