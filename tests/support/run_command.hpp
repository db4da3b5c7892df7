#pragma once
// Runs a shell command line and captures its exit code, stdout and stderr (for CLI tests).

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

namespace toolpose::test {

struct CommandResult {
  int exit_code;
  std::string out;
  std::string err;
};

inline CommandResult run_command(const std::string& command_line) {
  char err_path[] = "/tmp/toolpose-test-stderr-XXXXXX";
  const int fd = mkstemp(err_path);
  if (fd >= 0) close(fd);
  const std::string full = command_line + " 2>" + err_path;
  CommandResult r{-1, {}, {}};
  if (FILE* p = popen(full.c_str(), "r")) {
    std::array<char, 4096> buf;
    std::size_t n;
    while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
    const int status = pclose(p);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::ifstream e(err_path);
  std::ostringstream s;
  s << e.rdbuf();
  r.err = s.str();
  std::remove(err_path);
  return r;
}

}  // namespace toolpose::test
