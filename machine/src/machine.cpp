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
}

bool within_limits(const JointValue& v, double value) {
  return !v.limits || (value >= v.limits->lower && value <= v.limits->upper);
}

}  // namespace toolpose::machine
