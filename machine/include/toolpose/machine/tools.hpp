#pragma once
/// Tools and their offsets (docs/interface.md, "Tools"): the tool table, in LinuxCNC's format or
/// inline in the machine file, and which tool is active.
///
/// The tip frame is a frame of the kinematic tree, a leaf: the child of `mount_frame` by a fixed
/// joint at the identity (the tip of tool 0, "no tool"). A pose of a pair that ends at the tip is
/// the pose of the same pair ending at the mount times the active tool's transform (PoseSolver):
/// the default pair, frame pairs, the Jacobian and velocity all see the tip, and changing the
/// tool swaps one constant — nothing is rebuilt and nothing allocates.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "toolpose/kinematics/transform.hpp"

namespace toolpose::machine {

/// No active tool known yet (a machine whose tool comes from a signal, before its first frame).
inline constexpr std::int32_t kNoToolYet = -1;

/// One tool of the table.
struct Tool {
  std::int32_t number = 0;                              ///< T, positive
  std::int32_t pocket = 0;                              ///< P, not negative
  Eigen::Vector3d offset_mm = Eigen::Vector3d::Zero();  ///< the tip in mount-frame coordinates
  Eigen::Vector3d rpy_deg = Eigen::Vector3d::Zero();    ///< the tip's orientation (JSON form only)
  std::optional<double> diameter_mm;                    ///< D
  std::string comment;                                  ///< after `;`, trimmed
  /// LinuxCNC words accepted and kept but not applied (A B C U V W I J Q), as written
  /// ("I+95.000000"), in line order.
  std::vector<std::string> other_words;
  /// mount → tip: offset_mm and rpy_deg as a transform (update_transform makes it).
  kinematics::Transform T_mount_tip;
  bool rotates = false;  ///< rpy_deg is not zero
};

/// A tool table: tools sorted by number, each number once.
struct ToolTable {
  std::vector<Tool> tools;

  /// The tool with this number, or nullptr. A binary search: no allocation.
  const Tool* find(std::int32_t number) const;
  /// Adds or replaces a tool, keeping the order.
  void put(Tool tool);
  /// Removes a tool; false when the table has none of that number.
  bool erase(std::int32_t number);
};

/// Fills Tool::T_mount_tip and Tool::rotates from offset_mm and rpy_deg (call after changing
/// them; parse_tool_table and the machine file's reader do).
void update_transform(Tool& tool);

/// Parses LinuxCNC tool-table text: one tool a line, `T<n> P<p> [X Y Z A B C U V W D I J Q
/// words] [;comment]`, words in any order and either case, numbers with optional sign, decimals
/// and exponent (`Z+120.500000`, `D.005`); blank lines and lines that start with `;` skipped.
/// Throws InputFileError `FILE:LINE:COLUMN: reason` for a malformed number, an unknown or
/// repeated word, a missing, non-integral or non-positive T, a missing or negative P, and a tool
/// listed twice (naming the line of the first).
ToolTable parse_tool_table(std::string_view text, const std::string& file);

/// The table in LinuxCNC's format, one line per tool (`T3 P3 X+0.000000 Y+0.000000 Z+120.500000
/// D+10.000000 ;comment`): numbers with six decimals as LinuxCNC writes them, other words as
/// read. Orientation (rpy) has no LinuxCNC word and is not written.
std::string tool_table_text(const ToolTable& table);

/// Where a machine's active tool number comes from (the machine file's `tools.active`).
struct ActiveToolSource {
  enum class Kind { option, signal, canopen };  ///< --tool-number / HTTP, a DBC signal, an object
  Kind kind = Kind::option;
  std::string signal;  ///< "Message.Signal" or "Signal" (kind signal)
  unsigned node = 0;   ///< kind canopen
  std::uint16_t object_index = 0;
  std::uint8_t object_sub = 0;
};

/// The machine file's `tools`.
struct Tools {
  std::string mount_frame;
  std::string tip_frame = "tool_tip";
  std::string table_file;  ///< `table` as written when it names a file (empty: inline)
  std::string table_path;  ///< resolved against the machine file's folder
  ToolTable table;
  ActiveToolSource active;
};

/// The tool table and the requested active tool of a running service, shared between the HTTP
/// thread that changes them (docs/interface.md, "Writes") and the data path that uses them. The
/// data path looks at version() once per pose (one atomic load) and takes the new table only
/// when it changed; nothing it does waits for a writer for longer than a pointer copy.
class ToolBoard {
 public:
  explicit ToolBoard(ToolTable table)
      : table_(std::make_shared<const ToolTable>(std::move(table))) {}

  std::shared_ptr<const ToolTable> table() const {
    std::lock_guard lock(mu_);
    return table_;
  }
  /// Bumped by every replace().
  std::uint64_t version() const { return version_.load(std::memory_order_acquire); }
  void replace(ToolTable table) {
    auto next = std::make_shared<const ToolTable>(std::move(table));
    std::lock_guard lock(mu_);
    table_ = std::move(next);
    version_.fetch_add(1, std::memory_order_release);
  }

  /// A tool number for the poses formed from now on (machines without an `active` source).
  void request_tool(std::int32_t number) { requested_.store(number, std::memory_order_release); }
  /// The number requested since the last call, if any.
  std::optional<std::int32_t> take_requested_tool() {
    if (requested_.load(std::memory_order_relaxed) == kNone) return std::nullopt;
    const std::int32_t n = requested_.exchange(kNone, std::memory_order_acq_rel);
    if (n == kNone) return std::nullopt;
    return n;
  }

 private:
  static constexpr std::int32_t kNone = -2;
  mutable std::mutex mu_;
  std::shared_ptr<const ToolTable> table_;
  std::atomic<std::uint64_t> version_{0};
  std::atomic<std::int32_t> requested_{kNone};
};

}  // namespace toolpose::machine
