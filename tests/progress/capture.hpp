#pragma once
// Runs `gripfarm` to its end with stdout and stderr captured, either through pipes or with
// stderr (and stdin, stdout) on a pseudo-terminal it creates, so progress output can be checked
// as a terminal would receive it. Bounded: a process still running at the timeout is killed.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace gripfarm::test {

struct Captured {
  std::optional<int> exit_code;  ///< nullopt: killed at the timeout
  std::string out;               ///< stdout (empty with a terminal: it went there too)
  std::string err;               ///< stderr, or everything the terminal received
};

/// The machine cannot make a pseudo-terminal (e.g. a chroot without /dev/pts).
struct NoPseudoTerminal : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Runs GRIPFARM_BINARY with `args`. `terminal`: stdin/stdout/stderr on a new pseudo-terminal
/// (`columns` wide) whose output is returned in err.
inline Captured run_gripfarm(const std::vector<std::string>& args, std::chrono::seconds timeout,
                             bool terminal = false, unsigned short columns = 300) {
  int out[2] = {-1, -1}, err[2] = {-1, -1};
  int master = -1;
  std::string slave_name;
  if (terminal) {
    master = ::posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || ::grantpt(master) != 0 || ::unlockpt(master) != 0)
      throw NoPseudoTerminal("no pseudo-terminal (posix_openpt: is /dev/pts mounted?)");
    slave_name = ::ptsname(master);
  } else if (::pipe(out) != 0 || ::pipe(err) != 0) {
    throw std::runtime_error("pipe failed");
  }
  std::vector<std::string> argv{GRIPFARM_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (terminal) {
      ::setsid();
      const int slave = ::open(slave_name.c_str(), O_RDWR);
      if (slave < 0) ::_exit(126);
      ::ioctl(slave, TIOCSCTTY, 0);
      winsize ws{};
      ws.ws_row = 50;
      ws.ws_col = columns;
      ::ioctl(slave, TIOCSWINSZ, &ws);
      for (int fd = 0; fd < 3; ++fd) ::dup2(slave, fd);
      ::close(master);
    } else {
      const int devnull = ::open("/dev/null", O_RDONLY);
      ::dup2(devnull, 0);
      ::dup2(out[1], 1);
      ::dup2(err[1], 2);
      for (int fd : {out[0], out[1], err[0], err[1]}) ::close(fd);
    }
    std::vector<char*> c;
    for (auto& a : argv) c.push_back(a.data());
    c.push_back(nullptr);
    ::execv(c[0], c.data());
    ::_exit(127);
  }
  Captured result;
  std::vector<std::pair<int, std::string*>> sources;
  if (terminal) {
    sources.push_back({master, &result.err});
  } else {
    ::close(out[1]);
    ::close(err[1]);
    sources.push_back({out[0], &result.out});
    sources.push_back({err[0], &result.err});
  }
  const auto until = std::chrono::steady_clock::now() + timeout;
  bool exited = false;
  int status = 0;
  std::size_t open_sources = sources.size();
  while (open_sources > 0 || !exited) {
    if (!exited && ::waitpid(pid, &status, WNOHANG) == pid) exited = true;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        until - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    std::vector<pollfd> fds;
    for (auto& [fd, text] : sources) fds.push_back(pollfd{fd, POLLIN, 0});
    // With the process gone and its descendants too, a terminal's master may never see EOF.
    ::poll(fds.data(), fds.size(), static_cast<int>(std::min<long long>(left.count(), 100)));
    for (std::size_t i = 0; i < fds.size(); ++i) {
      if (fds[i].fd < 0 || fds[i].revents == 0) continue;
      char buf[8192];
      const ssize_t n = ::read(fds[i].fd, buf, sizeof buf);
      if (n > 0) {
        sources[i].second->append(buf, static_cast<std::size_t>(n));
      } else {  // EOF, or EIO from a terminal whose last user closed it
        ::close(sources[i].first);
        sources[i].first = -1;
        --open_sources;
      }
    }
    std::erase_if(sources, [](const auto& s) { return s.first < 0; });
    if (exited && terminal && open_sources > 0) {
      // Drain what is left, then stop: the run's own children may hold the terminal briefly.
      pollfd p{sources[0].first, POLLIN, 0};
      if (::poll(&p, 1, 200) <= 0) break;
    }
  }
  for (auto& [fd, text] : sources) ::close(fd);
  if (!exited) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    return result;
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

/// Splits on '\n' (a trailing part without newline is kept as the last element).
inline std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  for (std::size_t nl; (nl = text.find('\n', start)) != std::string::npos; start = nl + 1)
    lines.push_back(text.substr(start, nl - start));
  if (start < text.size()) lines.push_back(text.substr(start));
  return lines;
}

}  // namespace gripfarm::test
