#pragma once
// sim's tool plan (docs/interface.md, "Tools"): which tool is in the spindle when.

#include <cstdint>
#include <vector>

#include "sim_command.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::tools {

struct ToolChange {
  double at_s;
  std::int32_t number;
};

/// --tools N[@SECONDS],N@SECONDS,...: in time order, each within the program. Without it, the
/// table's first tool from the start (a machine whose tool comes from a signal), else none.
/// Throws UsageError naming the item at fault.
std::vector<ToolChange> plan_tools(const SimOptions& o, const machine::Machine& m,
                                   bool tool_signal);

}  // namespace toolpose::tools
