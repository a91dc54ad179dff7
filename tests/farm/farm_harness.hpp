#pragma once
// Test harness for the farm: real `gripfarm` processes whose stderr is read line by line with
// bounded waits, temporary run directories, and small readers for run-dir files.

#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <bit>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "coordinator/run/genes_z85.hpp"

namespace gripfarm::test {

using namespace std::chrono_literals;

/// A directory under /tmp removed with everything in it at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "gripfarm-test-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string path(const std::string& name = "") const { return name.empty() ? path_ : path_ + "/" + name; }

 private:
  std::string path_;
};

/// A `gripfarm` child process with its stderr captured. Killed and reaped when destroyed.
class FarmProcess {
 public:
  explicit FarmProcess(std::vector<std::string> args) {
    int err[2];
    if (::pipe2(err, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    std::vector<std::string> argv{GRIPFARM_BINARY};
    argv.insert(argv.end(), args.begin(), args.end());
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      ::dup2(err[1], 2);
      const int devnull = ::open("/dev/null", O_RDWR);
      ::dup2(devnull, 0);
      ::dup2(devnull, 1);
      std::vector<char*> c;
      for (auto& a : argv) c.push_back(a.data());
      c.push_back(nullptr);
      ::execv(c[0], c.data());
      ::_exit(127);
    }
    ::close(err[1]);
    fd_ = err[0];
    pidfd_ = static_cast<int>(::syscall(SYS_pidfd_open, pid_, 0));
    ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
  }
  ~FarmProcess() {
    if (!exited_) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
    ::close(fd_);
    if (pidfd_ >= 0) ::close(pidfd_);
  }
  FarmProcess(const FarmProcess&) = delete;
  FarmProcess& operator=(const FarmProcess&) = delete;

  pid_t pid() const { return pid_; }

  /// Waits until a stderr line matches `pattern`; returns it, or nullopt at the timeout / EOF.
  std::optional<std::string> wait_for_line(const std::string& pattern, std::chrono::milliseconds timeout = 20s) {
    const std::regex re(pattern);
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (true) {
      while (next_unmatched_ < lines_.size()) {
        const std::string& line = lines_[next_unmatched_++];
        if (std::regex_search(line, re)) return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
      if (left <= 0ms || !read_some(left)) return std::nullopt;
    }
  }

  /// Waits for the process to end; returns its exit code (128 + signal if killed) or nullopt.
  std::optional<int> wait_exit(std::chrono::milliseconds timeout = 60s) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (!exited_) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
      if (left <= 0ms) return std::nullopt;
      // Wait for the exit itself (pidfd) or output, which is drained so the child never blocks.
      pollfd p[2]{{pidfd_, POLLIN, 0}, {eof_ ? -1 : fd_, POLLIN, 0}};
      ::poll(p, 2, static_cast<int>(std::min(left, 1000ms).count()));
      if (p[1].revents != 0) read_some(0ms);
    }
    while (read_some(0ms)) {
    }
    return exit_code_;
  }

  void signal(int sig) { ::kill(pid_, sig); }

  /// Every stderr line so far.
  const std::vector<std::string>& lines() {
    while (read_some(0ms)) {
    }
    return lines_;
  }
  std::size_t count_lines(const std::string& pattern) {
    const std::regex re(pattern);
    std::size_t n = 0;
    for (const auto& l : lines()) n += std::regex_search(l, re) ? 1 : 0;
    return n;
  }
  std::string all_output() {
    std::string out;
    for (const auto& l : lines()) out += l + "\n";
    return out;
  }

 private:
  /// Reads what arrives within `timeout`; false at end of file or when nothing came.
  bool read_some(std::chrono::milliseconds timeout) {
    if (eof_) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return false;
    char buf[8192];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n <= 0) {
      eof_ = n == 0;
      return false;
    }
    partial_.append(buf, static_cast<std::size_t>(n));
    for (std::size_t nl; (nl = partial_.find('\n')) != std::string::npos;) {
      lines_.push_back(partial_.substr(0, nl));
      partial_.erase(0, nl + 1);
    }
    return true;
  }

  pid_t pid_{-1};
  int fd_{-1};
  int pidfd_{-1};
  bool eof_{false};
  bool exited_{false};
  int exit_code_{-1};
  std::string partial_;
  std::vector<std::string> lines_;
  std::size_t next_unmatched_{0};
};

inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

/// A double's bit pattern: results and genes compared bit for bit.
inline std::uint64_t bits(double x) { return std::bit_cast<std::uint64_t>(x); }

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline nlohmann::json read_json(const std::string& path) { return nlohmann::json::parse(read_file(path)); }

/// Expects each of `fields` to be equal in two result.json documents: a resumed, repaired or
/// restarted run against the uninterrupted reference.
inline void expect_same_fields(const nlohmann::json& actual, const nlohmann::json& expected,
                               std::initializer_list<const char*> fields) {
  for (const char* field : fields) EXPECT_EQ(actual.at(field), expected.at(field)) << field;
}

/// Direct children of `pid` (all its threads'), from /proc: a run's local workers.
inline std::set<pid_t> children_of(pid_t pid) {
  std::set<pid_t> out;
  const std::string tasks = "/proc/" + std::to_string(pid) + "/task";
  DIR* dir = ::opendir(tasks.c_str());
  if (dir == nullptr) return out;
  while (const dirent* e = ::readdir(dir)) {
    if (e->d_name[0] == '.') continue;
    std::ifstream in(tasks + "/" + e->d_name + "/children");
    for (pid_t child; in >> child;) out.insert(child);
  }
  ::closedir(dir);
  return out;
}

/// Every complete line of a journal, parsed, with the batched format-2 lines (docs/journal.md)
/// expanded into one object per job: dispatch {type, job_id, genes, worker, attempt}, result
/// {type, job_id, genes, worker, final, result{status, reason, fitness, wall_time_s, ...}}.
inline std::vector<nlohmann::json> read_journal_lines(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::map<std::uint64_t, nlohmann::json> genes_of_job;
  std::istringstream in(read_file(path));
  for (std::string line; std::getline(in, line);) {
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) continue;
    const std::string type = j.value("type", "");
    if (type == "dispatch") {
      for (const auto& d : j.value("jobs", nlohmann::json::array())) {
        // Format 5 writes the genes in Z85, formats 3 and 4 as numbers.
        const nlohmann::json genes =
            d[1].is_string() ? nlohmann::json(genes_from_z85(d[1].get<std::string>())) : d[1];
        genes_of_job[d[0].get<std::uint64_t>()] = genes;
        out.push_back({{"type", "dispatch"},
                       {"job_id", d[0]},
                       {"genes", genes},
                       {"worker", j["worker"]},
                       {"attempt", d.size() > 2 ? d[2] : nlohmann::json(1)}});
      }
      for (const auto& d : j.value("again", nlohmann::json::array())) {
        out.push_back({{"type", "dispatch"},
                       {"job_id", d[0]},
                       {"genes", genes_of_job[d[0].get<std::uint64_t>()]},
                       {"worker", j["worker"]},
                       {"attempt", d[1]}});
      }
    } else if (type == "result") {
      // Format 5: runs [worker index, [entries]] naming `workers`; before: one `worker`.
      std::vector<std::pair<nlohmann::json, nlohmann::json>> entries;
      for (const auto& r : j.value("results", nlohmann::json::array())) {
        if (!j.contains("workers")) {
          entries.emplace_back(j["worker"], r);
          continue;
        }
        for (const auto& e : r[1]) entries.emplace_back(j["workers"][r[0].get<std::size_t>()], e);
      }
      for (const auto& [worker, r] : entries) {
        nlohmann::json e{{"type", "result"}, {"worker", worker}};
        if (r.is_array()) {
          e["job_id"] = r[0];
          e["final"] = r.size() < 5 || r[4].get<bool>();
          const bool penalty = r.size() > 3 && r[3].is_string();  // null: ok, with figures
          e["result"] = {{"status", penalty ? "penalty" : "ok"},
                         {"reason", penalty ? r[3] : nlohmann::json(nullptr)},
                         {"fitness", r[1]},
                         {"wall_time_s", r[2]}};
        } else {
          e["job_id"] = r["job_id"];
          e["final"] = r["final"];
          nlohmann::json wire = r;
          wire.erase("job_id");
          wire.erase("final");
          e["result"] = wire;
        }
        e["genes"] = genes_of_job[e["job_id"].get<std::uint64_t>()];
        out.push_back(std::move(e));
      }
    } else {
      out.push_back(std::move(j));
    }
  }
  return out;
}

/// The endpoint a coordinator logged ("listening on tcp://127.0.0.1:PORT"), or "" at the timeout.
inline std::string wait_for_endpoint(FarmProcess& coordinator) {
  const auto line = coordinator.wait_for_line("listening on ");
  if (!line) return "";
  const std::smatch m = [&] {
    std::smatch s;
    std::regex_search(*line, s, std::regex("listening on (\\S+)"));
    return s;
  }();
  return m.size() > 1 ? m[1].str() : "";
}

}  // namespace gripfarm::test
