// Runs the `sar` binary as users do, capturing its output and exit code.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace sar::test {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

inline CommandResult sar_run_binary(const std::string& binary, const std::string& args) {
  CommandResult r;
  const std::string cmd = binary + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) r.output += buf;
  const int status = p ? pclose(p) : -1;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline CommandResult sar_run(const std::string& args) { return sar_run_binary(SAR_BINARY, args); }

}  // namespace sar::test
