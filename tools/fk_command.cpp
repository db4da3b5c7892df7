#include "fk_command.hpp"

#include <charconv>
#include <cmath>
#include <ostream>

#include "toolpose/kinematics/euler.hpp"
#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::tools {
namespace {

std::string value_list(const machine::Machine& m) {
  std::string s;
  for (const auto& v : m.values) s += (s.empty() ? "" : ", ") + v.name;
  return s;
}

double parse_number(std::string_view text, std::string_view assignment) {
  double v = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) {
    throw UsageError("'" + std::string(assignment) + "': '" + std::string(text) +
                     "' is not a finite number");
  }
  return v;
}

// The joint values in machine order from NAME=VALUE arguments; every movable value exactly once.
std::vector<double> parse_assignments(const machine::Machine& m,
                                      const std::vector<std::string>& assignments) {
  std::vector<double> values(m.values.size());
  std::vector<bool> given(m.values.size(), false);
  for (const std::string& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw UsageError("'" + a + "': expected NAME=VALUE (joints: " + value_list(m) + ")");
    }
    const std::string name = a.substr(0, eq);
    auto index = m.find_value(name);
    if (!index) {
      throw UsageError("unknown joint '" + name + "' for machine '" + m.name +
                       "' (joints: " + value_list(m) + ")");
    }
    if (given[*index]) throw UsageError("joint '" + name + "' is given twice");
    values[*index] = parse_number(std::string_view(a).substr(eq + 1), a);
    given[*index] = true;
  }
  for (std::size_t i = 0; i < given.size(); ++i) {
    if (!given[i]) {
      throw UsageError("missing joint '" + m.values[i].name +
                       "' (every movable joint needs a "
                       "value: " +
                       value_list(m) + ")");
    }
  }
  // Quaternion-valued joints must not be all zero: they would be no rotation at all.
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    const auto& name = m.values[i].name;
    if (name.size() > 3 && name.compare(name.size() - 3, 3, ".qw") == 0) {
      const double n =
          std::hypot(values[i], values[i + 1], values[i + 2]) + std::abs(values[i + 3]);
      if (n == 0) {
        throw UsageError("quaternion of joint '" + name.substr(0, name.size() - 3) + "' is zero");
      }
    }
  }
  return values;
}

}  // namespace

void add_fk_options(CLI::App& cmd, FkOptions& options) {
  cmd.add_option("--machine", options.machine_path,
                 "Machine file (default: embedded mill-turn-xyc)");
  cmd.add_option("--euler", options.euler_order,
                 "Euler order of the output: ZYX, XYZ, ZXZ or any of the 12 (also 321, 123, 313)")
      ->capture_default_str();
  cmd.add_option("values", options.assignments,
                 "Joint values NAME=VALUE in mm and degrees, one per movable joint "
                 "(multi-value joints: NAME.angle, NAME.offset, NAME.x, NAME.qw, ...)");
}

Exit run_fk(const FkOptions& options, const Io& io) {
  auto order = kinematics::parse_euler_order(options.euler_order);
  if (!order) throw UsageError("--euler: unknown order '" + options.euler_order + "'");
  const auto m = select_machine(options.machine_path);
  const std::vector<double> values = parse_assignments(*m, options.assignments);
  machine::PoseSolver solver(*m);
  machine::Pose pose;
  solver.solve(values, *order, pose);
  io.out << machine::fk_pose_json(*m, pose) << '\n';
  return Exit::success;
}

}  // namespace toolpose::tools
