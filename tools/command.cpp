#include "command.hpp"

#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/names.hpp"

namespace toolpose::tools {

std::shared_ptr<const machine::Machine> select_machine(const std::string& path) {
  if (path.empty()) {
    // The default lives for the whole program; share it without copying or owning it.
    return {std::shared_ptr<const machine::Machine>{}, &machine::default_machine()};
  }
  return std::make_shared<const machine::Machine>(machine::load_machine_file(path));
}

void print_warnings(const std::vector<std::string>& warnings, std::ostream& err) {
  for (const std::string& w : warnings) err << "toolpose: warning: " << w << '\n';
}

}  // namespace toolpose::tools
