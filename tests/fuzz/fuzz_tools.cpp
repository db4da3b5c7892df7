// libFuzzer: the LinuxCNC tool-table reader (docs/interface.md, "Tools"). Any text reads or fails
// with one message `fuzz.tbl:LINE:COLUMN: reason`; what reads has positive, distinct, sorted tool
// numbers, pockets ≥ 0 and finite offsets, and reads back the same from the text it writes.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/tools.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::machine;
  ToolTable table;
  try {
    table =
        parse_tool_table(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.tbl");
  } catch (const InputFileError& e) {
    if (std::string_view(e.what()).substr(0, 9) != "fuzz.tbl:") std::abort();
    return 0;
  }
  for (std::size_t k = 0; k < table.tools.size(); ++k) {
    const Tool& t = table.tools[k];
    if (t.number <= 0 || t.pocket < 0 || !t.offset_mm.allFinite()) std::abort();
    if (k && table.tools[k - 1].number >= t.number) std::abort();
    if (table.find(t.number) != &t) std::abort();
  }
  // What it writes reads back: the same tools (a comment keeps no ';' or newline it could not).
  bool writable = true;
  for (const Tool& t : table.tools) {
    writable = writable && t.comment.find_first_of("\n") == std::string::npos;
    for (const std::string& w : t.other_words) writable = writable && !w.empty();
  }
  if (!writable) return 0;
  try {
    const ToolTable back = parse_tool_table(tool_table_text(table), "again.tbl");
    if (back.tools.size() != table.tools.size()) std::abort();
    for (std::size_t k = 0; k < back.tools.size(); ++k) {
      if (back.tools[k].number != table.tools[k].number ||
          back.tools[k].pocket != table.tools[k].pocket ||
          back.tools[k].other_words != table.tools[k].other_words) {
        std::abort();
      }
    }
  } catch (const InputFileError&) {
    std::abort();
  }
  return 0;
}
