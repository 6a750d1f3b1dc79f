#pragma once
// Running a command line from a test: its exit code and captured output. The one place tests
// spawn processes (the CLI tests, the runner's tests, the headless-browser viewer test).
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace backhoe::testing {

struct CommandOutput {
  int exit_code = -1;  ///< -1: could not start, or did not exit normally
  std::string text;    ///< what the command wrote to its stdout (redirect stderr in `command`)
};

/// Runs `command` through the shell and captures its stdout.
inline CommandOutput run_command(const std::string& command) {
  CommandOutput out;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return out;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) out.text.append(buffer.data(), n);
  const int status = pclose(pipe);
  out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

#ifdef BACKHOE_BENCH_EXE
/// `backhoe-bench ARGS` with stdout and stderr together; `env` is prefixed (e.g. "X=1 ").
inline CommandOutput run_backhoe_bench(const std::string& args, const std::string& env = "") {
  return run_command(env + std::string(BACKHOE_BENCH_EXE) + " " + args + " 2>&1");
}
#endif

}  // namespace backhoe::testing
