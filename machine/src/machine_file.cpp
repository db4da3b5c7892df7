#include "toolpose/machine/machine_file.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "machine_file_can.hpp"
#include "machine_file_channels.hpp"
#include "machine_file_tools.hpp"
#include "toolpose/can/canopen.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/euler.hpp"
#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/urdf.hpp"

namespace toolpose::embedded {
extern const std::string_view default_machine_json;
}

namespace toolpose::machine {
namespace {

using json = nlohmann::ordered_json;
using Reader = JsonReader;
namespace kin = toolpose::kinematics;

constexpr std::string_view kFormat = "toolpose-machine/1";

std::optional<kin::JointType> parse_joint_type(std::string_view s) {
  using T = kin::JointType;
  for (T t : {T::fixed, T::revolute, T::continuous, T::prismatic, T::screw, T::cylindrical,
              T::planar, T::spherical, T::floating}) {
    if (kin::to_string(t) == s) return t;
  }
  return std::nullopt;
}

// `dh`: the joint's origin and axis as Denavit–Hartenberg parameters.
void read_joint_dh(const Reader& r, const json& j, const std::string& path, JointDescription& d) {
  auto it = j.find("dh");
  if (it == j.end()) return;
  const std::string dh_path = Reader::member(path, "dh");
  if (j.contains("origin") || j.contains("axis")) {
    r.fail(dh_path, "give either dh or origin/axis, not both");
  }
  using T = kin::JointType;
  if (d.type != T::revolute && d.type != T::continuous && d.type != T::prismatic &&
      d.type != T::fixed) {
    r.fail(dh_path, "dh parameters are for revolute, continuous, prismatic and fixed joints");
  }
  r.expect_object(*it, dh_path);
  r.only_keys(*it, dh_path, {"convention", "a", "alpha", "d", "theta"});
  const std::string conv_path = Reader::member(dh_path, "convention");
  const std::string conv = r.string(r.required(*it, dh_path, "convention"), conv_path);
  if (conv == "classic") {
    d.dh_convention = kin::DhConvention::classic;
  } else if (conv == "modified") {
    d.dh_convention = kin::DhConvention::modified;
  } else {
    r.fail(conv_path, "unknown convention '" + conv + "' (expected classic or modified)");
  }
  d.dh.a_mm = r.number_or(*it, dh_path, "a", 0);
  d.dh.alpha_deg = r.number_or(*it, dh_path, "alpha", 0);
  d.dh.d_mm = r.number_or(*it, dh_path, "d", 0);
  d.dh.theta_deg = r.number_or(*it, dh_path, "theta", 0);
  d.axis = Eigen::Vector3d::UnitZ();
}

// `origin` and `axis` (a unit vector once read).
void read_joint_geometry(const Reader& r, const json& j, const std::string& path,
                         JointDescription& d) {
  if (auto it = j.find("origin"); it != j.end()) {
    const std::string origin_path = Reader::member(path, "origin");
    r.expect_object(*it, origin_path);
    r.only_keys(*it, origin_path, {"xyz", "rpy"});
    if (auto xyz = it->find("xyz"); xyz != it->end()) {
      d.origin_xyz_mm = r.vec3(*xyz, Reader::member(origin_path, "xyz"));
    }
    if (auto rpy = it->find("rpy"); rpy != it->end()) {
      d.origin_rpy_deg = r.vec3(*rpy, Reader::member(origin_path, "rpy"));
    }
  }
  if (auto it = j.find("axis"); it != j.end()) {
    const std::string axis_path = Reader::member(path, "axis");
    const Eigen::Vector3d axis = r.vec3(*it, axis_path);
    const double n = axis.norm();
    if (!(n > 0)) r.fail(axis_path, "axis has zero length");
    if (!std::isfinite(n)) r.fail(axis_path, "axis length is not finite");
    d.axis = axis / n;
  }
}

// `limits` (required for revolute joints, refused for continuous ones).
void read_joint_limits(const Reader& r, const json& j, const std::string& path,
                       JointDescription& d) {
  const bool one_value = kin::joint_value_count(d.type) == 1;
  const std::string limits_path = Reader::member(path, "limits");
  if (auto it = j.find("limits"); it != j.end()) {
    if (d.type == kin::JointType::continuous) {
      r.fail(limits_path, "continuous joints have no limits (use type revolute)");
    }
    if (!one_value) r.fail(limits_path, "limits apply to joints with one value only");
    r.expect_object(*it, limits_path);
    r.only_keys(*it, limits_path, {"lower", "upper"});
    Limits l{r.number(r.required(*it, limits_path, "lower"), Reader::member(limits_path, "lower")),
             r.number(r.required(*it, limits_path, "upper"), Reader::member(limits_path, "upper"))};
    if (l.lower > l.upper) {
      std::ostringstream msg;
      msg << "lower (" << l.lower << ") is greater than upper (" << l.upper << ")";
      r.fail(limits_path, msg.str());
    }
    d.limits = l;
  } else if (d.type == kin::JointType::revolute) {
    r.fail(limits_path, "missing (required for revolute joints; use continuous for none)");
  }
}

// `pitch` (screw joints) and `mimic`.
void read_joint_extras(const Reader& r, const json& j, const std::string& path,
                       JointDescription& d) {
  const std::string pitch_path = Reader::member(path, "pitch");
  if (auto it = j.find("pitch"); it != j.end()) {
    if (d.type != kin::JointType::screw) r.fail(pitch_path, "only screw joints have a pitch");
    d.pitch_mm_per_turn = r.number(*it, pitch_path);
  } else if (d.type == kin::JointType::screw) {
    r.fail(pitch_path, "missing (required for screw joints: mm per 360 deg)");
  }
  if (auto it = j.find("mimic"); it != j.end()) {
    const std::string mimic_path = Reader::member(path, "mimic");
    r.expect_object(*it, mimic_path);
    r.only_keys(*it, mimic_path, {"joint", "multiplier", "offset"});
    MimicDescription m;
    m.joint = r.string(r.required(*it, mimic_path, "joint"), Reader::member(mimic_path, "joint"));
    m.multiplier = r.number_or(*it, mimic_path, "multiplier", 1);
    m.offset = r.number_or(*it, mimic_path, "offset", 0);
    d.mimic = m;
  }
}

JointDescription read_joint(const Reader& r, const json& j, const std::string& path) {
  r.expect_object(j, path);
  r.only_keys(
      j, path,
      {"name", "type", "parent", "child", "origin", "axis", "limits", "pitch", "dh", "mimic"});
  JointDescription d;
  d.name = r.string(r.required(j, path, "name"), Reader::member(path, "name"));
  const std::string type_path = Reader::member(path, "type");
  const std::string type = r.string(r.required(j, path, "type"), type_path);
  auto t = parse_joint_type(type);
  if (!t) {
    r.fail(type_path, "unknown joint type '" + type +
                          "' (expected fixed, revolute, continuous, prismatic, screw, "
                          "cylindrical, planar, spherical or floating)");
  }
  d.type = *t;
  d.parent = r.string(r.required(j, path, "parent"), Reader::member(path, "parent"));
  d.child = r.string(r.required(j, path, "child"), Reader::member(path, "child"));

  read_joint_dh(r, j, path, d);
  read_joint_geometry(r, j, path, d);
  read_joint_limits(r, j, path, d);
  read_joint_extras(r, j, path, d);
  return d;
}

kin::Joint to_kinematics(const JointDescription& d) {
  const kin::Transform origin{kin::rpy_to_matrix(kin::deg_to_rad(d.origin_rpy_deg.x()),
                                                 kin::deg_to_rad(d.origin_rpy_deg.y()),
                                                 kin::deg_to_rad(d.origin_rpy_deg.z())),
                              d.origin_xyz_mm};
  if (!d.dh_convention) {
    return kin::make_joint(d.type, origin, d.axis, d.pitch_mm_per_turn / (2 * kin::kPi));
  }
  const kin::DhParams p{kin::deg_to_rad(d.dh.theta_deg), d.dh.d_mm, d.dh.a_mm,
                        kin::deg_to_rad(d.dh.alpha_deg)};
  const kin::Transform dh = kin::dh_transform(*d.dh_convention, p);
  if (*d.dh_convention == kin::DhConvention::modified) {
    return kin::make_joint(d.type, dh, Eigen::Vector3d::UnitZ());  // origin · motion about z
  }
  // Classic: the motion about the parent's z comes first, the constant part after it.
  kin::Joint j = kin::make_joint(d.type, kin::Transform::identity(), Eigen::Vector3d::UnitZ());
  j.tip = dh;
  j.has_tip = true;
  return j;
}

std::string frame_list(const kin::Model& m) {
  std::string s;
  for (int i = 0; i < m.frame_count(); ++i) s += (i ? ", " : "") + m.frame_name(i);
  return s;
}

int frame_index(const Reader& r, const kin::Model& m, const json& doc, std::string_view key) {
  const std::string name = r.string(r.required(doc, "", key), std::string(key));
  auto f = m.find_frame(name);
  if (!f) r.fail(std::string(key), "unknown frame '" + name + "' (frames: " + frame_list(m) + ")");
  return *f;
}

void add_values(Machine& m) {
  for (const JointDescription& d : m.joints) {
    const auto names = kin::joint_value_names(d.type);
    if (names.empty() || d.mimic) continue;
    const int frame = *m.model.find_joint(d.name);
    for (int k = 0; k < static_cast<int>(names.size()); ++k) {
      JointValue v;
      v.name = names.size() == 1 ? d.name : d.name + "." + std::string(names[k]);
      v.angle = kin::joint_value_is_angle(d.type, k);
      v.unit = v.angle ? "deg" : (names[k].front() == 'q' ? "" : "mm");
      v.frame = frame;
      v.q_index = m.model.value_offset(frame) + k;
      v.wrap = v.angle && d.type != kin::JointType::screw;
      v.limits = d.limits;
      m.values.push_back(std::move(v));
    }
  }
}

// Each mimic joint into the configuration: master found, 1-DoF both, chains followed to their
// end. Returns the index of the joint at fault and why, or −1.
std::pair<int, std::string> resolve_mimics(Machine& m) {
  auto find = [&](const std::string& name) -> int {
    for (std::size_t k = 0; k < m.joints.size(); ++k) {
      if (m.joints[k].name == name) return static_cast<int>(k);
    }
    return -1;
  };
  for (std::size_t k = 0; k < m.joints.size(); ++k) {
    const JointDescription& d = m.joints[k];
    if (!d.mimic) continue;
    const int self = static_cast<int>(k);
    double multiplier = 1, offset = 0;  // interface units: value = multiplier · master + offset
    int at = self;
    for (std::size_t steps = 0; m.joints[at].mimic; ++steps) {
      const MimicDescription& mimic = *m.joints[at].mimic;
      const int master = find(mimic.joint);
      if (master < 0)
        return {self, "mimic joint '" + mimic.joint + "' is not a joint of the machine"};
      if (steps > m.joints.size()) return {self, "mimic joints follow each other in a cycle"};
      offset = multiplier * mimic.offset + offset;
      multiplier *= mimic.multiplier;
      at = master;
    }
    const JointDescription& master = m.joints[at];
    if (kin::joint_value_count(d.type) != 1 || kin::joint_value_count(master.type) != 1) {
      return {self,
              "mimic joins only joints of one value (revolute, continuous, prismatic, screw)"};
    }
    const bool angle = kin::joint_value_is_angle(d.type, 0);
    const bool master_angle = kin::joint_value_is_angle(master.type, 0);
    const double unit = angle ? kin::deg_to_rad(1.0) : 1.0;  // interface → configuration
    const double master_unit = master_angle ? kin::deg_to_rad(1.0) : 1.0;
    const int frame = *m.model.find_joint(d.name);
    const int master_frame = *m.model.find_joint(master.name);
    m.mimics.push_back({m.model.value_offset(frame), m.model.value_offset(master_frame),
                        multiplier * unit / master_unit, offset * unit});
  }
  return {-1, {}};
}

}  // namespace

namespace {

// The only leaf frame of the tree, or −1 when there are several.
int only_leaf(const kin::Model& model) {
  const std::vector<int> leaves = kin::leaf_frames(model);
  return leaves.size() == 1 ? leaves[0] : -1;
}

// The joints of `m` into its model, with the tip frame of its tools (a fixed joint after the
// mount frame: docs/interface.md, "Tools"); TreeError is the caller's to report.
void build_model(Machine& m) {
  std::vector<kin::JointSpec> specs;
  for (const JointDescription& d : m.joints)
    specs.push_back({d.name, d.parent, d.child, to_kinematics(d)});
  auto add_tip = [&](const Tools& t) {  // at the identity: the tip of tool 0; PoseSolver
                                        // applies the active tool
    specs.push_back({t.tip_frame, t.mount_frame, t.tip_frame,
                     kin::make_joint(kin::JointType::fixed, kin::Transform::identity(),
                                     Eigen::Vector3d::UnitX())});
  };
  if (m.channels_given) {  // each channel's tools have their own tip frame
    for (const Channel& c : m.channels) {
      if (c.tools) add_tip(*c.tools);
    }
  } else if (m.tools) {
    add_tip(*m.tools);
  }
  m.model = kin::Model::build(specs);
}

// A URDF robot's joints into `m` (docs/interface.md, "URDF"): the model, the root link as the
// reference frame, the one leaf link as the tool frame (tool_index −1 when there are several),
// the values and the mimic joints. `fail(why)` reports what is wrong and does not return.
template <class Fail>
void take_urdf_joints(Machine& m, Fail&& fail) {
  try {
    build_model(m);
  } catch (const kin::TreeError& e) {
    fail(e.what());
  }
  m.reference_index = 0;
  m.reference_frame = m.model.frame_name(0);
  m.tool_index = only_leaf(m.model);
  if (m.tool_index >= 0) m.tool_frame = m.model.frame_name(m.tool_index);
  add_values(m);
  if (const auto [k, why] = resolve_mimics(m); k >= 0)
    fail("joint '" + m.joints[k].name + "': " + why);
}

// Where a tree error of build_model lies in the file: a joint's field, or the tip frame of the
// tools (the tree's joints after the file's, one per tools: the machine's or each channel's).
std::string tree_error_path(const Machine& m, const kin::TreeError& e) {
  const int k = e.joint_index();
  const int joints = static_cast<int>(m.joints.size());
  if (k < 0) return "joints";
  if (k < joints) return Reader::member("joints[" + std::to_string(k) + "]", e.field());
  if (!m.channels_given) return "tools.tip_frame";
  int tip = joints;
  for (std::size_t c = 0; c < m.channels.size(); ++c) {
    if (!m.channels[c].tools) continue;
    if (tip++ == k) return "channels[" + std::to_string(c) + "].tools.tip_frame";
  }
  return "channels";
}

// A machine file's own joints into `m`: the model, the frames it names, the values and mimics.
void take_file_joints(const Reader& r, const json& doc, Machine& m) {
  try {
    build_model(m);
  } catch (const kin::TreeError& e) {
    r.fail(tree_error_path(m, e), e.what());
  }
  if (!m.channels_given) {  // else each channel names its frames (resolve_channels)
    m.reference_frame = r.string(r.required(doc, "", "reference_frame"), "reference_frame");
    m.reference_index = frame_index(r, m.model, doc, "reference_frame");
    m.tool_frame = r.string(r.required(doc, "", "tool_frame"), "tool_frame");
    m.tool_index = frame_index(r, m.model, doc, "tool_frame");
  }
  add_values(m);
  if (const auto [k, why] = resolve_mimics(m); k >= 0) {
    r.fail("joints[" + std::to_string(k) + "].mimic", why);
  }
}

}  // namespace

Machine parse_machine(std::string_view text, const std::string& source_name,
                      const std::filesystem::path& base_dir) {
  const Reader r(source_name);
  json doc;
  try {
    doc = parse_json_text(text, source_name);
  } catch (const InputFileError& e) {
    // A DBC (or other text) given where a machine file goes: say what was expected.
    const std::size_t start = std::min(text.find_first_not_of(" \t\r\n"), text.size());
    const bool dbc =
        text.find("BO_ ") != std::string_view::npos || text.substr(start, 7) == "VERSION";
    if (!dbc) throw;
    throw InputFileError(std::string(e.what()) +
                         " (this looks like a DBC file: --machine takes a machine file (JSON), "
                         "--dbc takes DBC files)");
  }
  r.expect_object(doc, "");
  // What GET /api/v1/machine adds to the file: a saved copy loads, the layout read from the DBC
  // as always (docs/interface.md, "HTTP API").
  doc.erase("can_layout");
  const bool from_urdf = doc.is_object() && doc.contains("urdf");
  if (from_urdf) {  // docs/interface.md, "URDF": the joints are the URDF's
    r.only_keys(
        doc, "",
        {"format", "name", "urdf", "reference_frame", "tool_frame", "can", "axes", "tools"});
  } else {
    r.only_keys(doc, "",
                {"format", "name", "reference_frame", "tool_frame", "joints", "can", "axes",
                 "tools", "channels"});
  }
  const std::string format = r.string(r.required(doc, "", "format"), "format");
  if (format != kFormat) {
    r.fail("format", "unsupported format '" + format + "' (expected " + std::string(kFormat) + ")");
  }
  Machine m;
  m.source = source_name;
  if (from_urdf) {
    m.urdf = r.string(doc["urdf"], "urdf");
    const UrdfRobot robot = load_urdf_file(base_dir / m.urdf);
    m.name = doc.contains("name") ? r.string(doc["name"], "name") : robot.name;
    m.joints = robot.joints;
    detail::read_machine_tools(r, doc, m, base_dir);
    take_urdf_joints(m, [&](const std::string& why) { r.fail("urdf", why); });
    if (doc.contains("reference_frame")) {
      m.reference_frame = r.string(doc["reference_frame"], "reference_frame");
      m.reference_index = frame_index(r, m.model, doc, "reference_frame");
    }
    if (doc.contains("tool_frame")) {
      m.tool_frame = r.string(doc["tool_frame"], "tool_frame");
      m.tool_index = frame_index(r, m.model, doc, "tool_frame");
    } else if (m.tool_index < 0) {
      r.fail("tool_frame",
             "the URDF has several leaf links (" + leaf_frame_list(m.model) + "): give tool_frame");
    }
  } else {
    m.name = r.string(r.required(doc, "", "name"), "name");
    const json& joints = r.required(doc, "", "joints");
    if (!joints.is_array() || joints.empty())
      r.fail("joints", "expected a non-empty array of joints");
    for (std::size_t i = 0; i < joints.size(); ++i) {
      m.joints.push_back(read_joint(r, joints[i], "joints[" + std::to_string(i) + "]"));
    }
    detail::read_machine_tools(r, doc, m, base_dir);
    detail::read_channels(r, doc, m, base_dir);
    take_file_joints(r, doc, m);
  }
  detail::resolve_channels(r, m);
  detail::read_can(r, doc, m, base_dir);
  return m;
}

Machine machine_from_urdf(const std::filesystem::path& path) {
  Machine m;
  m.source = path.string();
  const UrdfRobot robot = load_urdf_file(path);
  m.name = robot.name;
  m.urdf = path.filename().string();
  m.joints = robot.joints;
  // Several leaf links: --tool names the tool frame (with_frames).
  take_urdf_joints(m, [&](const std::string& why) { throw InputFileError(m.source + ": " + why); });
  detail::resolve_channels(Reader(m.source), m);  // the one channel `main`
  detail::read_can(Reader(m.source), json::object(), m, path.parent_path());  // the default layout
  return m;
}

Machine load_machine_file(const std::filesystem::path& path) {
  if (path.extension() == ".urdf") return machine_from_urdf(path);
  const std::string text = read_text_file(path.string(), "machine file");
  return parse_machine(text, path.string(), path.parent_path());
}

std::string_view default_machine_text() {
  return embedded::default_machine_json;
}

const Machine& default_machine() {
  static const Machine m = [] {
    Machine d = parse_machine(default_machine_text(), "<embedded>", {});
    d.dbc_path.clear();  // the default machine's DBC is the embedded one
    return d;
  }();
  return m;
}

namespace {

using ojson = nlohmann::ordered_json;

ojson joint_to_json(const JointDescription& d) {
  ojson j;
  j["name"] = d.name;
  j["type"] = kin::to_string(d.type);
  j["parent"] = d.parent;
  j["child"] = d.child;
  if (d.dh_convention) {
    j["dh"] = {
        {"convention", *d.dh_convention == kin::DhConvention::classic ? "classic" : "modified"},
        {"a", json_number(d.dh.a_mm)},
        {"alpha", json_number(d.dh.alpha_deg)},
        {"d", json_number(d.dh.d_mm)},
        {"theta", json_number(d.dh.theta_deg)}};
  } else {
    j["origin"] = {{"xyz", json_vector(d.origin_xyz_mm)}, {"rpy", json_vector(d.origin_rpy_deg)}};
    if (d.type != kin::JointType::fixed) j["axis"] = json_vector(d.axis);
  }
  if (d.limits) {
    j["limits"] = {{"lower", json_number(d.limits->lower)},
                   {"upper", json_number(d.limits->upper)}};
  }
  if (d.type == kin::JointType::screw) j["pitch"] = json_number(d.pitch_mm_per_turn);
  if (d.mimic) {
    j["mimic"] = {{"joint", d.mimic->joint},
                  {"multiplier", json_number(d.mimic->multiplier)},
                  {"offset", json_number(d.mimic->offset)}};
  }
  return j;
}

// `can.canopen`: each node by its EDS, or its TPDOs written out.
ojson canopen_to_json(const can::CanopenBus& bus) {
  ojson nodes = ojson::object();
  for (const can::CanopenNode& n : bus.nodes) {
    if (!n.eds.empty()) {
      nodes[std::to_string(n.id)] = {{"eds", n.eds}};
      continue;
    }
    ojson pdos = ojson::array();
    for (const can::Tpdo& p : n.tpdos) {
      ojson mapping = ojson::array();
      for (const can::PdoEntry& e : p.mapping) {
        mapping.push_back(can::hex_text(static_cast<std::uint32_t>(e.index) << 16 |
                                            static_cast<std::uint32_t>(e.sub) << 8 | e.bits,
                                        8));
      }
      pdos.push_back({{"cob_id", can::hex_text(p.cob_id, 3)},
                      {"mapping", std::move(mapping)},
                      {"transmission_type", p.transmission_type}});
    }
    nodes[std::to_string(n.id)] = {{"tpdo", std::move(pdos)}};
  }
  return {{"sync_cob_id", can::hex_text(bus.sync_cob_id, 3)},
          {"heartbeat_timeout_ms", json_number(bus.heartbeat_timeout_ms)},
          {"nodes", std::move(nodes)}};
}

ojson axes_to_json(const Machine& m) {
  ojson axes = ojson::object();
  for (const AxisMapping& a : m.axes) {
    if (a.node != 0) {
      axes[a.joint] = {{"node", a.node},
                       {"object", a.signal},
                       {"scale", json_number(a.scale)},
                       {"offset", json_number(a.offset)}};
      if (a.velocity_required) axes[a.joint]["velocity_object"] = a.velocity_signal;
      if (a.velocity_scale_given) axes[a.joint]["velocity_scale"] = json_number(a.velocity_scale);
      continue;
    }
    axes[a.joint] = {{"signal", a.message.empty() ? a.signal : a.message + "." + a.signal},
                     {"scale", json_number(a.scale)},
                     {"offset", json_number(a.offset)}};
    if (!a.velocity_signal.empty()) {
      axes[a.joint]["velocity_signal"] = a.velocity_message.empty()
                                             ? a.velocity_signal
                                             : a.velocity_message + "." + a.velocity_signal;
      axes[a.joint]["velocity_scale"] = json_number(a.velocity_scale);
    }
  }
  return axes;
}

}  // namespace

nlohmann::ordered_json machine_to_json(const Machine& m) {
  ojson doc;
  doc["format"] = kFormat;
  doc["name"] = m.name;
  if (!m.channels_given) {
    doc["reference_frame"] = m.reference_frame;
    doc["tool_frame"] = m.tool_frame;
  }
  ojson joints = ojson::array();
  for (const JointDescription& d : m.joints) joints.push_back(joint_to_json(d));
  doc["joints"] = std::move(joints);
  if (!m.dbc.empty()) {
    doc["can"] = {{"dbc", m.dbc}};
    if (m.sync_cob_id) doc["can"]["sync_cob_id"] = can::hex_text(*m.sync_cob_id, 3);
  }
  if (m.canopen) doc["can"] = {{"canopen", canopen_to_json(*m.canopen)}};
  if (!m.default_layout) doc["axes"] = axes_to_json(m);  // else implied: the default layout
  if (m.channels_given) {
    doc["channels"] = channels_to_json(m);
  } else if (m.tools) {
    doc["tools"] = tools_to_json(*m.tools);
  }
  return doc;
}

nlohmann::ordered_json channels_to_json(const Machine& m) {
  ojson list = ojson::array();
  for (const Channel& c : m.channels) {
    ojson j = {{"name", c.name}, {"tool_frame", c.tool_frame}};
    if (c.reference) {
      ojson frames = ojson::object();
      for (const auto& choice : c.reference->frames) {
        frames[std::to_string(choice.value)] = choice.frame;
      }
      const std::string signal = c.reference->message.empty()
                                     ? c.reference->signal
                                     : c.reference->message + "." + c.reference->signal;
      j["reference"] = {{"signal", signal}, {"frames", std::move(frames)}};
    } else {
      j["reference_frame"] = c.reference_frame;
    }
    if (c.tools) j["tools"] = tools_to_json(*c.tools);
    list.push_back(std::move(j));
  }
  return list;
}

}  // namespace toolpose::machine
