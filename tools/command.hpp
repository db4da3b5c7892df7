#pragma once
/// What every `toolpose` subcommand shares: exit codes, streams, machine selection.

#include <iosfwd>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "toolpose/machine/machine.hpp"

namespace toolpose::tools {

/// Writes a loaded setup's warnings to stderr, `toolpose: warning: ...` each.
void print_warnings(const std::vector<std::string>& warnings, std::ostream& err);

/// Exit codes (docs/interface.md): 0 success, 1 failure, 2 usage error.
enum class Exit : int { success = 0, failure = 1, usage = 2 };

/// A mistake in the command line (unknown joint, missing value, bad number): exit code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where a command writes.
struct Io {
  std::ostream& out;
  std::ostream& err;
};

/// The machine of `--machine FILE`, or the embedded default when `path` is empty.
/// Throws machine::InputFileError.
std::shared_ptr<const machine::Machine> select_machine(const std::string& path);

}  // namespace toolpose::tools
