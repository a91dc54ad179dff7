#include "coordinator/run/run_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "common/wall_time.hpp"

namespace gripfarm {

namespace {

std::string read_all(int fd) {
  std::string text;
  char buf[512];
  for (off_t at = 0;;) {
    const ssize_t n = ::pread(fd, buf, sizeof buf, at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    at += n;
    if (text.size() > 4096) break;  // a holder line is short; never read a huge file
  }
  return text;
}

/// "pid 1234 on host lab-pc-7 since 2026-...Z" from the lock file's content, or what is known.
std::string holder_of(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object()) return "a process that has not written its name yet";
  std::string out = "pid " + std::to_string(j.value("pid", 0LL)) + " on host " +
                    j.value("host", std::string("?"));
  if (j.contains("since") && j["since"].is_string()) out += " since " + j["since"].get<std::string>();
  return out;
}

std::string this_host() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) return "?";
  return host;
}

}  // namespace

RunDirLock::RunDirLock(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir + ": cannot create run directory (" + ec.message() + ")");
  const std::string path = path_in(dir);
  path_ = path;
  existed_ = std::filesystem::exists(path);
  // O_CLOEXEC: a local worker started with fork + exec must not inherit (and keep) the lock.
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error(path + ": cannot open the run directory's lock (" +
                             std::strerror(errno) + ")");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    const std::string holder = read_all(fd_);
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK) {
      throw RunDirBusy(dir + " is in use by another gripfarm coordinator (" + holder_of(holder) +
                       ", lock " + path +
                       "); one coordinator per run directory: stop that one first, or choose "
                       "another --run-dir");
    }
    throw std::runtime_error(path + ": cannot lock the run directory (" + std::strerror(err) +
                             ")");
  }
  // Ours now: say who holds it (the previous holder's text is stale, its lock died with it).
  previous_ = read_all(fd_);
  const std::string me = nlohmann::json{{"pid", ::getpid()},
                                        {"host", this_host()},
                                        {"since", iso8601_utc(unix_seconds_now())}}
                             .dump() +
                         "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) < 0) {
    // The lock holds all the same; only the name shown to a refused coordinator is missing.
  }
}

void RunDirLock::restore_previous_holder() {
  if (fd_ < 0) return;
  if (!existed_) {
    std::error_code ec;
    std::filesystem::remove(path_, ec);  // the lock on the open file stays ours until we exit
    return;
  }
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, previous_.data(), previous_.size(), 0) < 0) {
    // Only the holder's name differs; the run's own files are untouched.
  }
}

RunDirLock::~RunDirLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

}  // namespace gripfarm
