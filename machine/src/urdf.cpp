#include "toolpose/machine/urdf.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>
#include <sstream>

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include "toolpose/can/dbc.hpp"
#include "toolpose/machine/json_reader.hpp"

namespace toolpose::machine {
namespace {

namespace kin = toolpose::kinematics;

constexpr double kMm = 1000;                     // per metre
constexpr double kDeg = 180 / std::numbers::pi;  // per radian

// urdfdom reports what is wrong through console_bridge: while it parses, its messages are
// collected here instead of printed (console_bridge's handler is global: one parse at a time).
class Collect : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) errors.push_back(text);
  }
  std::vector<std::string> errors;
};

std::mutex parse_mutex;

std::optional<kin::JointType> joint_type(int urdf_type) {
  switch (urdf_type) {
    case urdf::Joint::REVOLUTE:
      return kin::JointType::revolute;
    case urdf::Joint::CONTINUOUS:
      return kin::JointType::continuous;
    case urdf::Joint::PRISMATIC:
      return kin::JointType::prismatic;
    case urdf::Joint::FIXED:
      return kin::JointType::fixed;
    case urdf::Joint::FLOATING:
      return kin::JointType::floating;
    case urdf::Joint::PLANAR:
      return kin::JointType::planar;
  }
  return std::nullopt;
}

// Millimetres or degrees per URDF unit of a 1-DoF joint's value.
double value_unit(kin::JointType type) {
  return type == kin::JointType::prismatic ? kMm : kDeg;
}

JointDescription describe(const urdf::Joint& j, const std::string& source) {
  auto fail = [&](const std::string& why) -> JointDescription {
    throw InputFileError(source + ": joint '" + j.name + "': " + why);
  };
  JointDescription d;
  d.name = j.name;
  const auto type = joint_type(j.type);
  if (!type) return fail("unknown joint type");
  d.type = *type;
  d.parent = j.parent_link_name;
  d.child = j.child_link_name;
  const urdf::Pose& o = j.parent_to_joint_origin_transform;
  d.origin_xyz_mm = Eigen::Vector3d(o.position.x, o.position.y, o.position.z) * kMm;
  double roll = 0, pitch = 0, yaw = 0;
  o.rotation.getRPY(roll, pitch, yaw);
  d.origin_rpy_deg = Eigen::Vector3d(roll, pitch, yaw) * kDeg;
  const Eigen::Vector3d axis(j.axis.x, j.axis.y, j.axis.z);
  if (d.type == kin::JointType::fixed || d.type == kin::JointType::floating) {
    d.axis = Eigen::Vector3d::UnitX();  // unused; urdfdom leaves it zero
  } else if (!(axis.norm() > 0) || !axis.allFinite()) {
    return fail("<axis xyz> must be a non-zero vector");
  } else {
    d.axis = axis.normalized();
  }
  if (j.limits && (d.type == kin::JointType::revolute || d.type == kin::JointType::prismatic)) {
    const double unit = value_unit(d.type);
    if (!(j.limits->lower <= j.limits->upper)) {
      std::ostringstream why;
      why << "<limit> lower " << j.limits->lower << " is above upper " << j.limits->upper;
      return fail(why.str());
    }
    d.limits = Limits{j.limits->lower * unit, j.limits->upper * unit};
  }
  if (j.mimic) {
    MimicDescription m;
    m.joint = j.mimic->joint_name;
    m.multiplier = j.mimic->multiplier;  // converted once the master's type is known
    m.offset = j.mimic->offset;
    d.mimic = m;
  }
  return d;
}

}  // namespace

namespace {

// urdfdom's reading of `xml`, its complaints collected into the error.
urdf::ModelInterfaceSharedPtr read_model(std::string_view xml, const std::string& source_name) {
  urdf::ModelInterfaceSharedPtr model;
  Collect collect;
  {
    std::lock_guard lock(parse_mutex);
    console_bridge::useOutputHandler(&collect);
    try {
      model = urdf::parseURDF(std::string(xml));
    } catch (const std::exception& e) {
      collect.errors.push_back(e.what());
    }
    console_bridge::restorePreviousOutputHandler();
  }
  if (!model) {
    std::string why = collect.errors.empty() ? "not a URDF robot description" : collect.errors[0];
    for (std::size_t k = 1; k < collect.errors.size(); ++k) why += "; " + collect.errors[k];
    throw InputFileError(source_name + ": " + why);
  }
  return model;
}

// The joints depth-first from the root, siblings by joint name.
void read_joints(const urdf::ModelInterface& model, const std::string& source_name,
                 UrdfRobot& robot) {
  std::vector<urdf::LinkConstSharedPtr> stack = {model.getRoot()};
  while (!stack.empty()) {
    const urdf::LinkConstSharedPtr link = stack.back();
    stack.pop_back();
    std::vector<urdf::JointSharedPtr> children = link->child_joints;
    std::sort(children.begin(), children.end(),
              [](const auto& a, const auto& b) { return a->name < b->name; });
    for (auto it = children.rbegin(); it != children.rend(); ++it) {
      stack.push_back(model.getLink((*it)->child_link_name));
    }
    if (link->parent_joint) robot.joints.push_back(describe(*link->parent_joint, source_name));
  }
}

// Every joint must hang below the root link: none is left out unsaid.
void check_connected(const urdf::ModelInterface& model, const std::string& source_name,
                     const UrdfRobot& robot) {
  for (const auto& entry : model.joints_) {
    const urdf::Joint& joint = *entry.second;
    const bool read = std::any_of(robot.joints.begin(), robot.joints.end(),
                                  [&](const JointDescription& d) { return d.name == joint.name; });
    if (!read) {
      throw InputFileError(source_name + ": joint '" + joint.name + "' (parent link " +
                           joint.parent_link_name + ", child link " + joint.child_link_name +
                           ") is not connected to the root link " + robot.root_link);
    }
  }
}

// Mimic multipliers and offsets from URDF units (m, rad) into the interface's (mm, deg).
void convert_mimics(const std::string& source_name, UrdfRobot& robot) {
  for (JointDescription& d : robot.joints) {
    if (!d.mimic) continue;
    const auto master = std::find_if(robot.joints.begin(), robot.joints.end(),
                                     [&](const auto& j) { return j.name == d.mimic->joint; });
    if (master == robot.joints.end()) {
      throw InputFileError(source_name + ": joint '" + d.name + "': <mimic joint=\"" +
                           d.mimic->joint + "\"> is not a joint of the robot");
    }
    if (kin::joint_value_count(d.type) != 1 || kin::joint_value_count(master->type) != 1) {
      throw InputFileError(source_name + ": joint '" + d.name +
                           "': <mimic> joins only revolute, continuous and prismatic joints");
    }
    d.mimic->multiplier *= value_unit(d.type) / value_unit(master->type);
    d.mimic->offset *= value_unit(d.type);
  }
}

}  // namespace

UrdfRobot parse_urdf(std::string_view xml, const std::string& source_name) {
  // TinyXML, under urdfdom, reads C strings and steps over multi-byte sequences without looking:
  // it gets only whole UTF-8 text (a truncated sequence made it read past the end: found by
  // fuzzing).
  if (const std::size_t at = can::first_invalid_utf8(xml); at != std::string_view::npos) {
    throw InputFileError(source_name + ": byte " + std::to_string(at + 1) + " is " +
                         (xml[at] == '\0' ? "a NUL" : "not UTF-8") + ": a URDF is UTF-8 text");
  }
  const urdf::ModelInterfaceSharedPtr model = read_model(xml, source_name);
  // urdfdom's links hold their child links and joints by shared_ptr; a tree it accepts with a
  // joint whose child is its own parent is a cycle of them that would never be freed. The links
  // are unlinked once read.
  struct Unlink {
    urdf::ModelInterface& m;
    ~Unlink() {
      for (auto& [name, link] : m.links_) {
        link->child_links.clear();
        link->child_joints.clear();
        link->parent_joint.reset();
      }
    }
  } unlink{*model};
  for (const auto& [name, joint] : model->joints_) {
    if (joint->parent_link_name == joint->child_link_name) {
      throw InputFileError(source_name + ": joint '" + name +
                           "': its parent and child are the same link " + joint->parent_link_name);
    }
  }
  UrdfRobot robot;
  robot.name = model->getName();
  robot.root_link = model->getRoot()->name;
  read_joints(*model, source_name, robot);
  if (robot.joints.empty()) throw InputFileError(source_name + ": the robot has no joints");
  check_connected(*model, source_name, robot);
  convert_mimics(source_name, robot);
  return robot;
}

UrdfRobot load_urdf_file(const std::filesystem::path& path) {
  return parse_urdf(read_text_file(path.string(), "URDF file"), path.string());
}

}  // namespace toolpose::machine
