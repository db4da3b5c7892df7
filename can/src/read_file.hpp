#pragma once
// Reading a whole input file (DBC, EDS) as text: the one place both importers open files.

#include <fstream>
#include <sstream>
#include <string>

namespace toolpose::can::detail {

// The file's bytes in `out`; false (errno says why) when it cannot be opened.
inline bool read_whole_file(const std::string& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream text;
  text << in.rdbuf();
  out = std::move(text).str();
  return true;
}

}  // namespace toolpose::can::detail
