// ChildProcess (common/child_process.hpp) with real children: how an ending is described, that a
// group kill reaches a grandchild, that the destructor leaves no zombie and no descriptor, and
// that write_all delivers more than a pipe holds.

#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <string>

#include "common/child_process.hpp"

namespace gripfarm {
namespace {

[[noreturn]] void sleep_forever() {
  while (true) ::pause();
}

/// Reads `fd` until end of file; false if none came within `timeout_ms` (a failure guard only).
bool reaches_end_of_file(int fd, int timeout_ms) {
  char buf[256];
  while (true) {
    pollfd p{fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, timeout_ms);
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) return false;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n == 0) return true;
    if (n < 0 && errno != EINTR) return false;
  }
}

TEST(ChildProcess, AChildThatExitsWithThreeIsDescribedSo) {
  ChildProcess child(ChildOptions{}, [](const ChildEnds&) { return 3; });
  const int status = child.wait();
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  EXPECT_EQ(describe_wait_status(status), "exited with status 3");
  EXPECT_EQ(describe_wait_status(status, ExitWording::kSignalNamed), "exited with status 3");
  EXPECT_EQ(describe_wait_status(status, ExitWording::kShort), "exit status 3");
  EXPECT_TRUE(child.reaped());
  EXPECT_EQ(child.wait(), status) << "a second wait returns the first status";
}

TEST(ChildProcess, AChildKilledBySigkillIsDescribedWithTheSignal) {
  ChildProcess child(ChildOptions{}, [](const ChildEnds&) -> int { sleep_forever(); });
  const int status = child.kill_and_reap();
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGKILL);
  EXPECT_EQ(describe_wait_status(status), "killed by signal 9");
  EXPECT_EQ(describe_wait_status(status, ExitWording::kSignalNamed), "killed by signal 9 (Killed)");
  EXPECT_EQ(describe_wait_status(status, ExitWording::kShort), "killed by signal 9");
}

TEST(ChildProcess, TryReapWaitsForNothingWhileTheChildRuns) {
  ChildOptions options;
  options.pipe_to_child = true;
  ChildProcess child(options, [](const ChildEnds& ends) {
    char c;
    while (::read(ends.in, &c, 1) != 0) {
    }
    return 0;  // the parent closed its end
  });
  EXPECT_FALSE(child.try_reap().has_value()) << "the child cannot end before we close the pipe";
  child.close_to_child();
  const int status = child.wait();
  EXPECT_EQ(describe_wait_status(status), "exited with status 0");
  ASSERT_TRUE(child.try_reap().has_value());
  EXPECT_EQ(*child.try_reap(), status);
}

TEST(ChildProcess, KillingTheGroupReachesAGrandchild) {
  // The grandchild is orphaned when its parent dies; as a subreaper this test inherits it and
  // can wait for it, instead of racing init for a zombie.
  ASSERT_EQ(::prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  ChildOptions options;
  options.own_process_group = true;
  options.pipe_from_child = true;
  ChildProcess child(options, [](const ChildEnds& ends) -> int {
    const pid_t grandchild = ::fork();
    if (grandchild == 0) sleep_forever();  // holds ends.out open until it dies
    if (!write_all(ends.out, std::string(reinterpret_cast<const char*>(&grandchild),
                                         sizeof grandchild)))
      return 1;
    sleep_forever();
  });
  pid_t grandchild = -1;
  ASSERT_EQ(::read(child.from_child_fd(), &grandchild, sizeof grandchild),
            static_cast<ssize_t>(sizeof grandchild));
  ASSERT_GT(grandchild, 0);

  const int status = child.kill_and_reap();
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  // End of file once the last writer, the grandchild, has died.
  const bool grandchild_died = reaches_end_of_file(child.from_child_fd(), 10000);
  EXPECT_TRUE(grandchild_died) << "the grandchild survived the group kill";
  if (!grandchild_died) ::kill(grandchild, SIGKILL);
  int grandchild_status = 0;
  ASSERT_EQ(::waitpid(grandchild, &grandchild_status, 0), grandchild);
  EXPECT_TRUE(WIFSIGNALED(grandchild_status) && WTERMSIG(grandchild_status) == SIGKILL);
  errno = 0;
  EXPECT_EQ(::kill(grandchild, 0), -1);
  EXPECT_EQ(errno, ESRCH);
  ::prctl(PR_SET_CHILD_SUBREAPER, 0);
}

TEST(ChildProcess, TheDestructorKillsAndReapsARunningChildAndClosesItsPipes) {
  pid_t pid = -1;
  int from_child = -1, to_child = -1;
  {
    ChildOptions options;
    options.pipe_to_child = true;
    options.pipe_from_child = true;
    ChildProcess child(options, [](const ChildEnds&) -> int {
      // Off the test's output, so a child left running fails this test instead of hanging ctest.
      const int null = ::open("/dev/null", O_RDWR);
      for (int fd = 0; fd <= 2; ++fd) ::dup2(null, fd);
      sleep_forever();
    });
    pid = child.pid();
    from_child = child.from_child_fd();
    to_child = child.to_child_fd();
    ASSERT_GE(from_child, 0);
    ASSERT_GE(to_child, 0);
  }
  errno = 0;
  const pid_t waited = ::waitpid(pid, nullptr, WNOHANG);
  EXPECT_EQ(waited, -1) << "still running, or a zombie";
  EXPECT_EQ(errno, ECHILD);
  if (waited >= 0) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
  }
  EXPECT_EQ(::fcntl(from_child, F_GETFD), -1);
  EXPECT_EQ(::fcntl(to_child, F_GETFD), -1);
}

TEST(ChildProcess, WriteAllDeliversMoreThanThePipeHolds) {
  constexpr std::size_t kBytes = 1 << 20;  // the pipe holds 64 KiB
  std::string data(kBytes, '\0');
  for (std::size_t i = 0; i < kBytes; ++i) data[i] = static_cast<char>(i % 251);
  // A child that stops reading early must make the write fail, not kill this process.
  struct sigaction ignore {}, previous{};
  ignore.sa_handler = SIG_IGN;
  ASSERT_EQ(::sigaction(SIGPIPE, &ignore, &previous), 0);
  ChildOptions options;
  options.pipe_to_child = true;
  ChildProcess child(options, [&](const ChildEnds& ends) {
    // Exit 0 only for exactly the bytes sent; 1 for too many (at once), 2 for too few or wrong.
    std::string got;
    char buf[4096];
    while (true) {
      const ssize_t n = ::read(ends.in, buf, sizeof buf);
      if (n == 0) break;
      if (n < 0) return 2;
      got.append(buf, static_cast<std::size_t>(n));
      if (got.size() > kBytes) return 1;
    }
    return got == data ? 0 : 2;
  });
  EXPECT_TRUE(child.write_to_child(data));
  child.close_to_child();
  EXPECT_EQ(describe_wait_status(child.wait()), "exited with status 0");
  ::sigaction(SIGPIPE, &previous, nullptr);
}

TEST(ChildProcess, KeepOnlyPipesLeavesTheChildItsPipesAtThreeAndFour) {
  int low[2];
  ASSERT_EQ(::pipe(low), 0);
  // Numbered above 4, where the child's pipe ends go: descriptors the child must not inherit.
  const int unrelated[2] = {::fcntl(low[0], F_DUPFD, 20), ::fcntl(low[1], F_DUPFD, 20)};
  ::close(low[0]);
  ::close(low[1]);
  ChildOptions options;
  options.pipe_to_child = true;
  options.pipe_from_child = true;
  options.keep_only_pipes = true;
  ChildProcess child(options, [&](const ChildEnds& ends) {
    if (ends.in != 3 || ends.out != 4) return 1;
    if (::fcntl(unrelated[0], F_GETFD) != -1 || ::fcntl(unrelated[1], F_GETFD) != -1) return 2;
    char c = 0;
    if (::read(ends.in, &c, 1) != 1) return 3;
    return write_all(ends.out, std::string(1, static_cast<char>(c + 1))) ? 0 : 4;
  });
  ::close(unrelated[0]);
  ::close(unrelated[1]);
  ASSERT_TRUE(child.write_to_child("a"));
  char answer = 0;
  EXPECT_EQ(::read(child.from_child_fd(), &answer, 1), 1);
  EXPECT_EQ(answer, 'b');
  EXPECT_EQ(describe_wait_status(child.wait()), "exited with status 0");
}

TEST(ChildProcess, TheChildClosesTheDescriptorsItIsToldTo) {
  int sibling[2];
  ASSERT_EQ(::pipe(sibling), 0);
  ChildOptions options;
  options.close_in_child = {sibling[1]};
  ChildProcess child(options, [&](const ChildEnds&) {
    const bool closed = ::fcntl(sibling[1], F_GETFD) == -1;
    const bool kept = ::fcntl(sibling[0], F_GETFD) != -1;
    return closed && kept ? 0 : 1;
  });
  EXPECT_EQ(describe_wait_status(child.wait()), "exited with status 0");
  ::close(sibling[0]);
  ::close(sibling[1]);
}

}  // namespace
}  // namespace gripfarm
