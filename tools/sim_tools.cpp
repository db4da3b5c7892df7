#include "sim_tools.hpp"

#include <charconv>
#include <string>
#include <string_view>

#include "command.hpp"

namespace toolpose::tools {

std::vector<ToolChange> plan_tools(const SimOptions& o, const machine::Machine& m,
                                   bool tool_signal) {
  std::vector<ToolChange> plan;
  if (o.tools.empty()) {
    if (tool_signal && !m.tools->table.tools.empty())
      plan.push_back({0, m.tools->table.tools.front().number});
    return plan;
  }
  if (!tool_signal) {
    throw UsageError("--tools: machine '" + m.name +
                     "' takes its tool from no DBC signal (tools.active.signal), so a recording "
                     "cannot carry it");
  }
  std::string_view rest = o.tools;
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    const std::string_view item = rest.substr(0, comma);
    rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(comma + 1);
    const std::size_t at = item.find('@');
    const std::string_view number = item.substr(0, at);
    ToolChange change{0, 0};
    const auto [end, ec] =
        std::from_chars(number.data(), number.data() + number.size(), change.number);
    if (ec != std::errc() || end != number.data() + number.size() || change.number < 0) {
      throw UsageError("--tools: '" + std::string(item) +
                       "': expected a tool number N or N@SECONDS (N from 0)");
    }
    if (at != std::string_view::npos) {
      const std::string_view seconds = item.substr(at + 1);
      const auto [e2, ec2] =
          std::from_chars(seconds.data(), seconds.data() + seconds.size(), change.at_s);
      if (ec2 != std::errc() || e2 != seconds.data() + seconds.size() || !(change.at_s >= 0)) {
        throw UsageError("--tools: '" + std::string(item) + "': SECONDS must be a number ≥ 0");
      }
    } else if (!plan.empty()) {
      throw UsageError("--tools: '" + std::string(item) +
                       "': every tool after the first needs @SECONDS");
    }
    if (change.at_s > o.duration_s) {
      throw UsageError("--tools: '" + std::string(item) + "' is after the end of the program (" +
                       "--duration " + std::to_string(o.duration_s) + ")");
    }
    if (!plan.empty() && change.at_s < plan.back().at_s) {
      throw UsageError("--tools: '" + std::string(item) +
                       "' comes before the tool listed before it");
    }
    plan.push_back(change);
  }
  return plan;
}

}  // namespace toolpose::tools
