#include "toolpose/machine/machine.hpp"

#include <stdexcept>

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::machine {

std::optional<int> Machine::find_value(std::string_view value_name) const {
  for (int i = 0; i < static_cast<int>(values.size()); ++i) {
    if (values[i].name == value_name) return i;
  }
  return std::nullopt;
}

void to_configuration(const Machine& m, std::span<const double> values, std::span<double> q) {
  if (values.size() != m.values.size() ||
      q.size() != static_cast<std::size_t>(m.model.value_count())) {
    throw std::invalid_argument("to_configuration: expected " + std::to_string(m.values.size()) +
                                " values for machine '" + m.name + "'");
  }
  for (std::size_t i = 0; i < values.size(); ++i) {
    const JointValue& v = m.values[i];
    double x = values[i];
    if (v.wrap) x = kinematics::wrap_deg(x);  // exact; keeps quarter turns exact in radians
    q[v.q_index] = v.angle ? kinematics::deg_to_rad(x) : x;
  }
  for (const Mimic& mimic : m.mimics) {
    q[mimic.q_index] = mimic.multiplier * q[mimic.master_q_index] + mimic.offset;
  }
}

void to_configuration_rates(const Machine& m, std::span<const double> rates,
                            std::span<double> q_rate) {
  for (std::size_t i = 0; i < rates.size() && i < m.values.size(); ++i) {
    const JointValue& v = m.values[i];
    q_rate[v.q_index] = v.angle ? kinematics::deg_to_rad(rates[i]) : rates[i];
  }
  for (const Mimic& mimic : m.mimics) {
    q_rate[mimic.q_index] = mimic.multiplier * q_rate[mimic.master_q_index];
  }
}

int frame_index(const Machine& m, std::string_view name) {
  if (auto f = m.model.find_frame(name)) return *f;
  std::string frames;
  for (int i = 0; i < m.model.frame_count(); ++i) {
    if (i) frames += ", ";
    frames += m.model.frame_name(i);
  }
  throw std::invalid_argument("unknown frame '" + std::string(name) + "' (frames: " + frames + ")");
}

std::string leaf_frame_list(const kinematics::Model& model) {
  std::string leaves;
  for (int i : kinematics::leaf_frames(model)) {
    leaves += (leaves.empty() ? "" : ", ") + model.frame_name(i);
  }
  return leaves;
}

void require_frames(const Machine& m) {
  if (m.tool_index >= 0 && m.reference_index >= 0) return;
  throw std::invalid_argument(m.source + ": the robot has several leaf links (" +
                              leaf_frame_list(m.model) +
                              "): give --tool FRAME (or tool_frame in a machine file that "
                              "names the URDF)");
}

Machine with_frames(Machine m, std::string_view reference, std::string_view tool) {
  const auto pick = [&](std::string_view name, std::string_view option, std::string& frame,
                        int& index) {
    if (name.empty()) return;
    try {
      index = frame_index(m, name);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(option) + ": " + e.what());
    }
    frame = std::string(name);
  };
  pick(reference, "--reference", m.reference_frame, m.reference_index);
  pick(tool, "--tool", m.tool_frame, m.tool_index);
  require_frames(m);
  return m;
}

bool within_limits(const JointValue& v, double value) {
  return !v.limits || (value >= v.limits->lower && value <= v.limits->upper);
}

}  // namespace toolpose::machine
