#include "toolpose/service/cli.hpp"

#include <charconv>
#include <ostream>

#include <CLI/CLI.hpp>

#include "toolpose/machine/names.hpp"
#include "toolpose/machine/rate.hpp"

namespace toolpose::service::cli {

void one_value_per_occurrence(CLI::App& app) {
  for (CLI::Option* o : app.get_options()) {
    // A vector option takes every following word by default (CLI11's expected_max is large):
    // positionals after it would be swallowed.
    if (!o->get_positional() && o->get_expected_max() > 1) o->allow_extra_args(false);
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    one_value_per_occurrence(*sub);
  }
}

CLI::Validator rate(std::string zero_means) {
  return CLI::Validator(
      [zero_means](std::string& text) -> std::string {
        if (machine::parse_rate(text)) return {};
        return machine::rate_reason(text, zero_means);
      },
      "RATE");
}

namespace {

// The option names of `app` (long and short, with their dashes), comma separated.
std::string option_names(const CLI::App& app) {
  std::string names;
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& n : o->get_lnames()) names += (names.empty() ? "--" : ", --") + n;
    for (const std::string& n : o->get_snames()) names += (names.empty() ? "-" : ", -") + n;
  }
  return names;
}

// The command being parsed when the error came: the deepest subcommand given.
const CLI::App& parsed_command(const CLI::App& app) {
  for (const CLI::App* sub : app.get_subcommands()) return parsed_command(*sub);
  return app;
}

}  // namespace

int report_usage_error(const CLI::App& app, const CLI::ParseError& e, std::string_view program,
                       std::ostream& err) {
  std::string message = e.what();
  const CLI::App& command = parsed_command(app);
  const std::vector<std::string> extras = command.remaining();
  for (const std::string& word : extras.empty() ? app.remaining() : extras) {
    if (word.size() < 2 || word[0] != '-') continue;
    // An unknown option is named as such, with the closest one the command has.
    const std::string name = word.substr(0, word.find('='));
    message = "unknown option '" + name + "'" + machine::closest_word(name, option_names(command));
    break;
  }
  err << program << ": " << message << "\nRun with --help for more information.\n";
  return 2;
}

CLI::Option* add_sink_rate(CLI::App& app, const std::string& name, double& rate_hz,
                           const std::string& what, CLI::Option* needs) {
  return app
      .add_option(name, rate_hz, what + " per second at most, the newest pose wins (0: every pose)")
      ->capture_default_str()
      ->check(rate("every pose"))
      ->needs(needs);
}

CLI::Option* add_tool_number(CLI::App& app, std::optional<std::int32_t>& number,
                             const std::string& help) {
  // Checked before conversion, so that every bad text gets the same message.
  CLI::Validator whole(
      [](std::string& text) -> std::string {
        std::int64_t v = -1;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (ec == std::errc() && end == text.data() + text.size() && v >= 0 && v <= 2147483647)
          return {};
        return "expected a tool number from 0 (no tool) to 2147483647, got '" + text + "'";
      },
      "N");
  return app.add_option("--tool-number", number, help)->type_name("N")->check(whole);
}

}  // namespace toolpose::service::cli
