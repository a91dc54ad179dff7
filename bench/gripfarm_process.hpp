#pragma once
// Starting the `gripfarm` executable from a benchmark, as a user would: a real process.

#include <spawn.h>
#include <sys/wait.h>

#include <string>
#include <vector>

extern char** environ;

namespace gripfarm::bench {

/// Starts GRIPFARM_BINARY with `args`; returns its pid, or -1 if it could not be started.
inline pid_t spawn_gripfarm(std::vector<std::string> args) {
  args.insert(args.begin(), GRIPFARM_BINARY);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

/// Runs GRIPFARM_BINARY with `args` to the end; returns its exit status (-1: did not start or
/// was killed).
inline int run_gripfarm(std::vector<std::string> args) {
  const pid_t pid = spawn_gripfarm(std::move(args));
  if (pid < 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace gripfarm::bench
