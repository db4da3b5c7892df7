#pragma once
/// What `toolpose` and `toolposed` share on their command lines, on top of CLI11
/// (docs/interface.md, "Command-line rules"): one value per occurrence of a repeatable option,
/// the one rate rule, and usage errors that name the program and the closest option.

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>

#include <CLI/App.hpp>

namespace toolpose::service::cli {

/// Every option of `app` and of its subcommands that may repeat (a vector) takes exactly one
/// value per occurrence, so `--rate C=360 X=40` leaves X=40 to the positionals. Call once every
/// option is added.
void one_value_per_occurrence(CLI::App& app);

/// A validator for the rate rule (machine/rate.hpp): 0, meaning `zero_means`, or a finite
/// number from 0.001 to 1000000; the message names the value and the range.
CLI::Validator rate(std::string zero_means);

/// `--tool-number N` (docs/interface.md, "Tools"): a whole number from 0 (no tool) to
/// 2147483647, stored in `number`, with `help` as its description.
/// A sink's `--NAME-rate-hz` (docs/interface.md, "Rates"): what it sends per second at most, the
/// newest pose winning, 0 every pose; only with `needs`.
CLI::Option* add_sink_rate(CLI::App& app, const std::string& name, double& rate_hz,
                           const std::string& what, CLI::Option* needs);

CLI::Option* add_tool_number(CLI::App& app, std::optional<std::int32_t>& number,
                             const std::string& help);

/// Writes a parse error as `PROGRAM: MESSAGE[ (did you mean '--listen'?)]` and a pointer to
/// --help on `err`; returns the usage exit code 2. The suggestion is the option of the command
/// that was being parsed (the subcommand, if one was named) closest to the first unknown option.
int report_usage_error(const CLI::App& app, const CLI::ParseError& e, std::string_view program,
                       std::ostream& err);

}  // namespace toolpose::service::cli
