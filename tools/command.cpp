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

std::string closest_word(std::string_view word, std::string_view names) {
  std::string_view best;
  std::size_t best_distance = 3;
  while (!names.empty()) {
    const std::size_t comma = names.find(',');
    std::string_view name = names.substr(0, comma);
    names = comma == std::string_view::npos ? std::string_view() : names.substr(comma + 1);
    while (!name.empty() && name.front() == ' ') name.remove_prefix(1);
    const std::size_t d = machine::edit_distance(word, name);
    if (d < best_distance) {
      best = name;
      best_distance = d;
    }
  }
  return best.empty() ? std::string() : " (did you mean '" + std::string(best) + "'?)";
}

void print_warnings(const std::vector<std::string>& warnings, std::ostream& err) {
  for (const std::string& w : warnings) err << "toolpose: warning: " << w << '\n';
}

}  // namespace toolpose::tools
