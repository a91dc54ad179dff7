#pragma once
// One forked child process, owned: started (in its own process group or the parent's, with an
// optional parent-death signal and pipes), signalled, reaped and described. The destructor kills
// a child still running, reaps it and closes its pipes, so no path, an exception's included,
// leaves a process or a descriptor behind. Used by `gripfarm eval`, the worker's evaluation
// children, `gripfarm run`'s local workers and the benchmarks.

#include <sys/resource.h>
#include <sys/types.h>

#include <csignal>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace gripfarm {

/// How a child starts.
struct ChildOptions {
  /// Its own process group, so kill_group() reaches everything it starts; otherwise it stays in
  /// the parent's (a terminal's Ctrl-C then reaches both).
  bool own_process_group{false};
  /// PR_SET_PDEATHSIG: the signal the child receives when the parent dies; 0 for none. A child
  /// whose parent died before that took effect exits at once with `orphan_exit_status`.
  int parent_death_signal{0};
  int orphan_exit_status{0};
  /// A pipe the parent writes and the child reads (ChildEnds::in), and one the other way
  /// (ChildEnds::out). Both are close-on-exec.
  bool pipe_to_child{false};
  bool pipe_from_child{false};
  /// The child keeps only descriptors 0-2 and its pipe ends, moved to 3 (in) and 4 (out): the
  /// parent's sockets are none of its business. Otherwise it inherits every descriptor but the
  /// parent's ends of its own pipes and `close_in_child`.
  bool keep_only_pipes{false};
  /// Descriptors the child closes first, e.g. the parent's ends of its other children's pipes: a
  /// sibling holding a write end would keep that child from ever reading end of file.
  std::vector<int> close_in_child;
};

/// The child's ends of its pipes; -1 for a pipe it was not given.
struct ChildEnds {
  int in{-1};
  int out{-1};
};

/// The three ways the farm's logs have always described how a process ended.
enum class ExitWording {
  kPlain,        ///< "killed by signal 9", "exited with status 3" (gripfarm eval)
  kSignalNamed,  ///< "killed by signal 9 (Killed)", "exited with status 3" (evaluation children)
  kShort,        ///< "killed by signal 9", "exit status 3" (gripfarm run's local workers)
};

/// How a process ended, from its wait status (waitpid), in `wording`.
std::string describe_wait_status(int wait_status, ExitWording wording = ExitWording::kPlain);

/// Writes all of `bytes` to `fd`, retrying after EINTR; false when the reader has gone.
bool write_all(int fd, std::string_view bytes);

/// The pipe or the fork of a new child failed; call() says which ("pipe" or "fork").
class ChildStartError : public std::system_error {
 public:
  ChildStartError(int error, const char* call)
      : std::system_error(error, std::generic_category(), call), call_(call) {}
  const char* call() const { return call_; }

 private:
  const char* call_;
};

class ChildProcess {
 public:
  /// What the child runs; it exits with the returned status. An exception escaping it ends the
  /// child by std::terminate (SIGABRT): it must never unwind into the parent's code.
  using Body = std::function<int(const ChildEnds&)>;

  /// Forks a child that runs `body`. Flush buffered output first, or the child writes it again.
  /// Throws ChildStartError when a pipe or the fork fails.
  ChildProcess(const ChildOptions& options, const Body& body);
  /// A child still running is killed (kill_group(SIGKILL)) and reaped; the pipes are closed.
  ~ChildProcess();
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// The child's pid (also once reaped, for the logs).
  pid_t pid() const { return pid_; }
  /// The parent's ends of the pipes; -1 when not asked for or closed.
  int to_child_fd() const { return to_child_; }
  int from_child_fd() const { return from_child_; }
  /// Writes all of `bytes` to the child's pipe; false when the child has gone or closed it.
  bool write_to_child(std::string_view bytes) const;
  /// Closes the parent's end (the child then reads end of file, or its writes fail).
  void close_to_child();
  void close_from_child();

  /// Sends `signal` to the child alone; nothing once it is reaped.
  void signal(int signal) const;
  /// Sends `signal` to the child's process group (with own_process_group) and to the child;
  /// nothing once it is reaped.
  void kill_group(int signal = SIGKILL) const;

  /// Reaps the child if it has ended, without blocking: its wait status, or nullopt while it
  /// runs. A child that cannot be waited for any more (ECHILD) counts as ended, status 0.
  std::optional<int> try_reap();
  /// Waits for the child to end (at once if already reaped) and returns its wait status;
  /// `usage`, if given, receives its resource usage (wait4).
  int wait(rusage* usage = nullptr);
  /// kill_group(SIGKILL), then wait(): the wait status (the first one if already reaped).
  int kill_and_reap();
  bool reaped() const { return wait_status_.has_value(); }
  /// The wait status once reaped.
  std::optional<int> wait_status() const { return wait_status_; }

 private:
  void release() noexcept;

  pid_t pid_{-1};
  bool own_group_{false};
  int to_child_{-1};
  int from_child_{-1};
  std::optional<int> wait_status_;
};

}  // namespace gripfarm
