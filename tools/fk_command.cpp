#include "fk_command.hpp"

#include <charconv>
#include <cmath>
#include <ostream>

#include "options.hpp"
#include "toolpose/kinematics/euler.hpp"
#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/service/cli.hpp"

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

// Values in machine order from NAME=VALUE arguments, each name at most once; `given` says which.
std::vector<double> parse_named(const machine::Machine& m, const std::vector<std::string>& args,
                                std::string_view what, std::vector<bool>& given) {
  std::vector<double> values(m.values.size());
  given.assign(m.values.size(), false);
  for (const std::string& a : args) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw UsageError(std::string(what) + "'" + a +
                       "': expected NAME=VALUE (joints: " + value_list(m) + ")");
    }
    const std::string name = a.substr(0, eq);
    auto index = m.find_value(name);
    if (!index) {
      throw UsageError(std::string(what) + "unknown joint '" + name + "' for machine '" + m.name +
                       "' (joints: " + value_list(m) + ")");
    }
    if (given[*index]) throw UsageError(std::string(what) + "joint '" + name + "' is given twice");
    values[*index] = parse_number(std::string_view(a).substr(eq + 1), a);
    given[*index] = true;
  }
  return values;
}

// The joint values in machine order from NAME=VALUE arguments; every movable value exactly once.
std::vector<double> parse_assignments(const machine::Machine& m,
                                      const std::vector<std::string>& assignments) {
  std::vector<bool> given;
  std::vector<double> values = parse_named(m, assignments, "", given);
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

// The machine as the channel sees it (docs/interface.md, "Channels and buses"): on a machine
// with channels, the named one (default: the first) with only its joints; otherwise the machine.
std::shared_ptr<const machine::Machine> channel_of(std::shared_ptr<const machine::Machine> m,
                                                   const std::string& name) {
  if (!m->channels_given && name.empty()) return m;
  std::size_t k = 0;
  if (!name.empty()) {
    try {
      k = static_cast<std::size_t>(&machine::find_channel(*m, name) - m->channels.data());
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--channel: ") + e.what());
    }
  }
  if (!m->channels_given) return m;  // `main`, the whole machine
  return std::make_shared<const machine::Machine>(machine::channel_machine(*m, k));
}

}  // namespace

void add_fk_options(CLI::App& cmd, FkOptions& options) {
  cmd.add_option("--machine", options.machine_path,
                 "Machine file (default: embedded mill-turn-xyc)");
  cmd.add_option("--euler", options.euler_order,
                 "Euler order of the output: ZYX, XYZ, ZXZ or any of the 12 (also 321, 123, 313)")
      ->capture_default_str();
  add_frame_options(cmd, options.reference, options.tool);
  cmd.add_option("--channel", options.channel,
                 "The channel whose tool and reference to use (default: the first); its joints "
                 "are the values to give");
  cmd.add_option("--rate", options.rates,
                 "A joint rate NAME=RATE in mm/s or deg/s (repeatable; joints not named have "
                 "rate 0): the pose gains \"velocity\"");
  service::cli::add_tool_number(cmd, options.tool_number,
                                "The tool in the mount (docs/interface.md, \"Tools\"; default 0, "
                                "none): the tip frame is at its offset");
  cmd.add_flag("--jacobian", options.jacobian,
               "Add \"jacobian\": 6 rows (vx, vy, vz in mm/s; wx, wy, wz in deg/s) by one column "
               "per joint value (per mm/s or deg/s)");
  cmd.add_option("values", options.assignments,
                 "Joint values NAME=VALUE in mm and degrees, one per movable joint "
                 "(multi-value joints: NAME.angle, NAME.offset, NAME.x, NAME.qw, ...)");
}

Exit run_fk(const FkOptions& options, const Io& io) {
  auto order = kinematics::parse_euler_order(options.euler_order);
  if (!order) throw UsageError("--euler: unknown order '" + options.euler_order + "'");
  const auto m = with_frames(channel_of(select_machine(options.machine_path), options.channel),
                             options.reference, options.tool);
  const std::vector<double> values = parse_assignments(*m, options.assignments);
  machine::PoseSolver solver(*m);
  if (options.tool_number && !m->tools) {
    throw UsageError("--tool-number: machine '" + m->name +
                     "' has no tools (give \"tools\" in its machine file)");
  }
  const std::int32_t tool_number = options.tool_number.value_or(0);
  if (m->tools) solver.set_tool(m->tools->table.find(tool_number));
  machine::Pose pose;
  if (options.rates.empty()) {
    solver.solve(values, *order, pose);
  } else {
    std::vector<bool> given;
    solver.solve(values, parse_named(*m, options.rates, "--rate: ", given), *order, pose);
  }
  std::string out = machine::fk_pose_json(*m, pose, tool_number);
  if (options.jacobian) {
    Eigen::Matrix<double, 6, Eigen::Dynamic> J;
    solver.jacobian(values, J);
    out.pop_back();  // the closing brace
    out += ",\"jacobian\":[";
    for (int r = 0; r < 6; ++r) {
      out += r ? ",[" : "[";
      for (Eigen::Index c = 0; c < J.cols(); ++c) {
        if (c) out += ',';
        machine::append_number(out, J(r, c) + 0.0);
      }
      out += ']';
    }
    out += "]}";
  }
  io.out << out << '\n';
  return Exit::success;
}

}  // namespace toolpose::tools
