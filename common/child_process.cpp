#include "common/child_process.hpp"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace gripfarm {

namespace {

void close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

/// Runs the body in the child; noexcept so an escaping exception terminates the child instead
/// of unwinding through a copy of the parent's stack.
[[noreturn]] void run_child_body(const ChildProcess::Body& body, const ChildEnds& ends) noexcept {
  ::_exit(body(ends));
}

/// Moves the child's pipe ends to 3 and 4 and closes every other descriptor above 2.
ChildEnds keep_only(ChildEnds ends) {
  if (ends.out == 3) ends.out = ::fcntl(ends.out, F_DUPFD, 5);  // dup2(in, 3) would close it
  if (ends.in >= 0 && ends.in != 3) ::dup2(ends.in, 3);
  if (ends.out >= 0 && ends.out != 4) ::dup2(ends.out, 4);
  if (ends.in < 0) ::close(3);
  if (ends.out < 0) ::close(4);
  ::close_range(5, ~0U, 0);
  return {ends.in >= 0 ? 3 : -1, ends.out >= 0 ? 4 : -1};
}

}  // namespace

std::string describe_wait_status(int wait_status, ExitWording wording) {
  if (WIFSIGNALED(wait_status)) {
    const int signal = WTERMSIG(wait_status);
    std::string text = "killed by signal " + std::to_string(signal);
    if (wording == ExitWording::kSignalNamed) text += std::string(" (") + strsignal(signal) + ")";
    return text;
  }
  const std::string status = std::to_string(WEXITSTATUS(wait_status));
  return wording == ExitWording::kShort ? "exit status " + status : "exited with status " + status;
}

bool write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

ChildProcess::ChildProcess(const ChildOptions& options, const Body& body)
    : own_group_(options.own_process_group) {
  int down[2] = {-1, -1};  // parent -> child
  int up[2] = {-1, -1};    // child -> parent
  const auto fail = [&](const char* call) {
    const int error = errno;
    for (int fd : {down[0], down[1], up[0], up[1]})
      if (fd >= 0) ::close(fd);
    throw ChildStartError(error, call);
  };
  if (options.pipe_to_child && ::pipe2(down, O_CLOEXEC) != 0) fail("pipe");
  if (options.pipe_from_child && ::pipe2(up, O_CLOEXEC) != 0) fail("pipe");
  const pid_t parent = ::getpid();
  pid_ = ::fork();
  if (pid_ < 0) fail("fork");
  if (pid_ == 0) {
    if (options.own_process_group) ::setpgid(0, 0);
    if (options.parent_death_signal != 0) {
      ::prctl(PR_SET_PDEATHSIG, options.parent_death_signal);
      if (::getppid() != parent) ::_exit(options.orphan_exit_status);  // died before prctl
    }
    for (int fd : {down[1], up[0]})
      if (fd >= 0) ::close(fd);
    for (int fd : options.close_in_child) ::close(fd);
    ChildEnds ends{down[0], up[1]};
    if (options.keep_only_pipes) ends = keep_only(ends);
    run_child_body(body, ends);
  }
  if (own_group_) ::setpgid(pid_, pid_);  // also from here, so the group exists before any kill
  for (int fd : {down[0], up[1]})
    if (fd >= 0) ::close(fd);
  to_child_ = down[1];
  from_child_ = up[0];
}

ChildProcess::~ChildProcess() { release(); }

ChildProcess::ChildProcess(ChildProcess&& other) noexcept
    : pid_(std::exchange(other.pid_, -1)),
      own_group_(other.own_group_),
      to_child_(std::exchange(other.to_child_, -1)),
      from_child_(std::exchange(other.from_child_, -1)),
      wait_status_(std::exchange(other.wait_status_, std::nullopt)) {}

ChildProcess& ChildProcess::operator=(ChildProcess&& other) noexcept {
  if (this != &other) {
    release();
    pid_ = std::exchange(other.pid_, -1);
    own_group_ = other.own_group_;
    to_child_ = std::exchange(other.to_child_, -1);
    from_child_ = std::exchange(other.from_child_, -1);
    wait_status_ = std::exchange(other.wait_status_, std::nullopt);
  }
  return *this;
}

void ChildProcess::release() noexcept {
  if (pid_ > 0) kill_and_reap();
  close_fd(to_child_);
  close_fd(from_child_);
  pid_ = -1;
}

bool ChildProcess::write_to_child(std::string_view bytes) const {
  return to_child_ >= 0 && write_all(to_child_, bytes);
}

void ChildProcess::close_to_child() { close_fd(to_child_); }

void ChildProcess::close_from_child() { close_fd(from_child_); }

void ChildProcess::signal(int signal) const {
  if (pid_ > 0 && !reaped()) ::kill(pid_, signal);
}

void ChildProcess::kill_group(int signal) const {
  if (pid_ <= 0 || reaped()) return;
  if (own_group_) ::kill(-pid_, signal);
  ::kill(pid_, signal);
}

std::optional<int> ChildProcess::try_reap() {
  if (reaped() || pid_ <= 0) return wait_status_;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    wait_status_ = status;
  } else if (r < 0 && errno == ECHILD) {
    wait_status_ = 0;
  }
  return wait_status_;
}

int ChildProcess::wait(rusage* usage) {
  if (reaped() || pid_ <= 0) return wait_status_.value_or(0);
  int status = 0;
  while (::wait4(pid_, &status, 0, usage) < 0 && errno == EINTR) {
  }
  wait_status_ = status;
  return status;
}

int ChildProcess::kill_and_reap() {
  kill_group(SIGKILL);
  return wait();
}

}  // namespace gripfarm
