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
  if (!m.channels.empty()) {  // the first channel is the machine's pair
    m.channels[0].reference_frame = m.reference_frame;
    m.channels[0].reference_index = m.reference_index;
    m.channels[0].tool_frame = m.tool_frame;
    m.channels[0].tool_index = m.tool_index;
  }
  return m;
}

const Channel& find_channel(const Machine& m, std::string_view name) {
  std::string list;
  for (const Channel& c : m.channels) {
    if (c.name == name) return c;
    list += (list.empty() ? "" : ", ") + c.name;
  }
  throw std::invalid_argument("unknown channel '" + std::string(name) + "' (channels: " + list +
                              ")");
}

namespace {

// The frames whose joints lie on the path between frames a and b of the tree: each one's
// ancestors up to (not including) the frame they share.
std::vector<int> path_frames(const kinematics::Model& model, int a, int b) {
  std::vector<int> up_a, up_b;
  for (int f = a; f >= 0; f = model.parent(f)) up_a.push_back(f);
  for (int f = b; f >= 0; f = model.parent(f)) up_b.push_back(f);
  while (!up_a.empty() && !up_b.empty() && up_a.back() == up_b.back()) {
    up_a.pop_back();
    up_b.pop_back();
  }
  up_a.insert(up_a.end(), up_b.begin(), up_b.end());
  return up_a;
}

}  // namespace

std::vector<int> channel_values(const Machine& m, const Channel& channel) {
  std::vector<bool> on_path(static_cast<std::size_t>(m.model.frame_count()), false);
  auto mark = [&](int reference) {
    for (int f : path_frames(m.model, reference, channel.tool_index)) on_path[f] = true;
  };
  mark(channel.reference_index);
  if (channel.reference) {
    for (const ReferenceSelect::Choice& c : channel.reference->frames) mark(c.frame_index);
  }
  std::vector<bool> wanted_q(static_cast<std::size_t>(m.model.value_count()), false);
  for (const JointValue& v : m.values) {
    if (on_path[v.frame]) wanted_q[v.q_index] = true;
  }
  for (int f = 0; f < m.model.frame_count(); ++f) {  // a mimic on the path needs its master
    if (!on_path[f]) continue;
    for (const Mimic& mimic : m.mimics) {
      if (mimic.q_index == m.model.value_offset(f)) wanted_q[mimic.master_q_index] = true;
    }
  }
  std::vector<int> out;
  for (std::size_t k = 0; k < m.values.size(); ++k) {
    if (wanted_q[m.values[k].q_index]) out.push_back(static_cast<int>(k));
  }
  return out;
}

Machine channel_machine(const Machine& m, std::size_t k) {
  const Channel& c = m.channels.at(k);
  Machine out = m;
  out.reference_frame = c.reference_frame;
  out.reference_index = c.reference_index;
  out.tool_frame = c.tool_frame;
  out.tool_index = c.tool_index;
  out.tools = c.tools;
  out.values.clear();
  std::vector<bool> kept_q(static_cast<std::size_t>(m.model.value_count()), false);
  for (int v : c.values) {
    out.values.push_back(m.values[v]);
    kept_q[m.values[v].q_index] = true;
  }
  out.axes.clear();
  for (const AxisMapping& a : m.axes) {
    if (out.find_value(a.joint)) out.axes.push_back(a);
  }
  out.mimics.clear();
  for (const Mimic& mimic : m.mimics) {
    if (kept_q[mimic.master_q_index]) out.mimics.push_back(mimic);
  }
  out.channels = {c};
  out.channels[0].values.clear();
  for (std::size_t i = 0; i < out.values.size(); ++i) out.channels[0].values.push_back(int(i));
  return out;
}

bool within_limits(const JointValue& v, double value) {
  return !v.limits || (value >= v.limits->lower && value <= v.limits->upper);
}

}  // namespace toolpose::machine
