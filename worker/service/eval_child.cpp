#include "worker/service/eval_child.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <memory>
#include <optional>
#include <system_error>

#include "common/protocol.hpp"
#include "common/scenario.hpp"
#include "worker/evaluate.hpp"

namespace gripfarm {

namespace {

// Pipe frames: u32 length of what follows, u8 kind, payload. Same binary on both ends, so the
// integers travel in host order.
constexpr char kScenarioFrame = 'S';  // payload: scenario JSON
constexpr char kTaskFrame = 'J';      // payload: u64 job id, u32 n, n doubles
constexpr char kResultFrame = 'R';    // payload: u64 job id, f64 fitness, f64 wall, u8 penalised, u8 reason, diagnostics JSON or ""
constexpr char kErrorFrame = 'E';     // payload: u64 job id, message

template <class T>
void put(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

template <class T>
T get(const char*& p) {
  T value;
  std::memcpy(&value, p, sizeof value);
  p += sizeof value;
  return value;
}

void begin_frame(std::string& out, char kind, std::size_t payload_size) {
  put(out, static_cast<std::uint32_t>(payload_size + 1));
  out.push_back(kind);
}

/// Writes everything, retrying after EINTR; false when the other end has gone.
bool write_fd(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

/// The child's whole life: read frames, evaluate, answer; leave when the parent closes the pipe.
[[noreturn]] void child_main(int in, int out) {
  std::optional<Scenario> scenario;
  std::string in_buffer, out_buffer;
  auto last_flush = std::chrono::steady_clock::now();
  auto flush = [&] {
    if (!out_buffer.empty() && !write_fd(out, out_buffer.data(), out_buffer.size())) ::_exit(0);
    out_buffer.clear();
    last_flush = std::chrono::steady_clock::now();
  };
  char chunk[65536];
  while (true) {
    const ssize_t n = ::read(in, chunk, sizeof chunk);
    if (n == 0) ::_exit(0);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::_exit(1);
    }
    in_buffer.append(chunk, static_cast<std::size_t>(n));
    std::size_t pos = 0;
    while (in_buffer.size() - pos >= 4) {
      std::uint32_t len;
      std::memcpy(&len, in_buffer.data() + pos, 4);
      if (in_buffer.size() - pos - 4 < len) break;
      const char* p = in_buffer.data() + pos + 4;
      const char kind = *p++;
      const std::size_t payload = len - 1;
      pos += 4 + len;
      if (kind == kScenarioFrame) {
        try {
          scenario = parse_scenario(nlohmann::json::parse(std::string_view(p, payload)));
        } catch (const std::exception& e) {
          scenario.reset();
          const std::string msg = std::string("scenario: ") + e.what();
          begin_frame(out_buffer, kErrorFrame, 8 + msg.size());
          put(out_buffer, std::uint64_t{0});
          out_buffer += msg;
        }
        continue;
      }
      if (kind != kTaskFrame) ::_exit(3);
      const auto job_id = get<std::uint64_t>(p);
      const auto count = get<std::uint32_t>(p);
      std::vector<double> genes(count);
      std::memcpy(genes.data(), p, count * sizeof(double));
      try {
        if (!scenario) throw std::invalid_argument("no scenario loaded");
        const EvalResult r = evaluate(*scenario, genes);
        const std::string diag = has_diagnostics(r) ? to_json(r).dump() : std::string();
        begin_frame(out_buffer, kResultFrame, 8 + 8 + 8 + 1 + 1 + diag.size());
        put(out_buffer, job_id);
        put(out_buffer, r.fitness);
        put(out_buffer, r.wall_time_s);
        put(out_buffer, static_cast<std::uint8_t>(r.penalised));
        put(out_buffer, static_cast<std::uint8_t>(r.reason));
        out_buffer += diag;
      } catch (const std::exception& e) {
        const std::string msg = e.what();
        begin_frame(out_buffer, kErrorFrame, 8 + msg.size());
        put(out_buffer, job_id);
        out_buffer += msg;
      }
      // Quick evaluations are answered in bulk; anything slower goes out at once so the
      // parent's per-evaluation clock stays close to the truth.
      const bool more_queued = in_buffer.size() - pos >= 4;
      if (!more_queued || std::chrono::steady_clock::now() - last_flush > std::chrono::milliseconds(1) ||
          out_buffer.size() > 32768) {
        flush();
      }
    }
    in_buffer.erase(0, pos);
    flush();
  }
}

}  // namespace

EvalChild::EvalChild() {
  int down[2], up[2];
  if (::pipe2(down, O_CLOEXEC) != 0) throw std::system_error(errno, std::generic_category(), "pipe");
  if (::pipe2(up, O_CLOEXEC) != 0) {
    ::close(down[0]);
    ::close(down[1]);
    throw std::system_error(errno, std::generic_category(), "pipe");
  }
  const pid_t parent = ::getpid();
  pid_ = ::fork();
  if (pid_ < 0) {
    const int err = errno;
    for (int fd : {down[0], down[1], up[0], up[1]}) ::close(fd);
    throw std::system_error(err, std::generic_category(), "fork");
  }
  if (pid_ == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(0);
    std::signal(SIGTERM, SIG_DFL);
    std::signal(SIGINT, SIG_IGN);  // Ctrl-C reaches the whole foreground group; the worker decides
    std::signal(SIGPIPE, SIG_DFL);
    // Keep only our two pipes: the parent's ZeroMQ descriptors are none of the child's business.
    ::dup2(down[0], 3);
    ::dup2(up[1], 4);
    ::close_range(5, ~0U, 0);
    child_main(3, 4);
  }
  ::setpgid(pid_, pid_);  // also from here, so the group exists before any kill
  ::close(down[0]);
  ::close(up[1]);
  to_child_ = down[1];
  from_child_ = up[0];
  ::fcntl(from_child_, F_SETFL, ::fcntl(from_child_, F_GETFL) | O_NONBLOCK);
}

EvalChild::~EvalChild() {
  kill_and_reap();
  if (to_child_ >= 0) ::close(to_child_);
  if (from_child_ >= 0) ::close(from_child_);
}

void EvalChild::write_all(const std::string& bytes) { write_fd(to_child_, bytes.data(), bytes.size()); }

void EvalChild::load_scenario(const std::string& hash, const std::string& scenario_json) {
  std::string frame;
  begin_frame(frame, kScenarioFrame, scenario_json.size());
  frame += scenario_json;
  write_all(frame);
  scenario_hash_ = hash;
}

std::size_t EvalChild::encoded_size(const ChildTask& task) {
  return 4 + 1 + 8 + 4 + task.genes.size() * sizeof(double);
}

void EvalChild::submit(const std::vector<ChildTask>& tasks) {
  std::string frames;
  for (const auto& t : tasks) {
    begin_frame(frames, kTaskFrame, 8 + 4 + t.genes.size() * sizeof(double));
    put(frames, t.job_id);
    put(frames, static_cast<std::uint32_t>(t.genes.size()));
    frames.append(reinterpret_cast<const char*>(t.genes.data()), t.genes.size() * sizeof(double));
  }
  write_all(frames);
}

bool EvalChild::read_available(std::vector<ChildOutput>& out) {
  char chunk[65536];
  bool open = true;
  while (true) {
    const ssize_t n = ::read(from_child_, chunk, sizeof chunk);
    if (n > 0) {
      read_buffer_.append(chunk, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK)) open = false;
    break;
  }
  std::size_t pos = 0;
  while (read_buffer_.size() - pos >= 4) {
    std::uint32_t len;
    std::memcpy(&len, read_buffer_.data() + pos, 4);
    if (read_buffer_.size() - pos - 4 < len) break;
    const char* p = read_buffer_.data() + pos + 4;
    const char* end = p + len;
    const char kind = *p++;
    pos += 4 + len;
    ChildOutput o;
    if (kind == kResultFrame && end - p >= 26) {
      o.job_id = get<std::uint64_t>(p);
      const auto fitness = get<double>(p);
      const auto wall = get<double>(p);
      const auto penalised = get<std::uint8_t>(p);
      const auto reason = get<std::uint8_t>(p);
      if (p < end) {
        try {
          o.result = eval_result_from_json(nlohmann::json::parse(std::string_view(p, static_cast<std::size_t>(end - p))));
        } catch (const std::exception& e) {
          o.is_error = true;
          o.error = std::string("child sent unreadable diagnostics: ") + e.what();
        }
      }
      o.result.fitness = fitness;
      o.result.wall_time_s = wall;
      o.result.penalised = penalised != 0;
      o.result.reason = static_cast<Reason>(reason);
    } else if (kind == kErrorFrame && end - p >= 8) {
      o.job_id = get<std::uint64_t>(p);
      o.is_error = true;
      o.error.assign(p, end);
    } else {
      open = false;  // a broken frame: the child is not trustworthy any more
      break;
    }
    out.push_back(std::move(o));
  }
  read_buffer_.erase(0, pos);
  return open;
}

std::string EvalChild::kill_and_reap() {
  if (reaped_ || pid_ <= 0) return end_description_;
  ::kill(-pid_, SIGKILL);
  ::kill(pid_, SIGKILL);
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  reaped_ = true;
  if (WIFSIGNALED(status)) {
    end_description_ = std::string("killed by signal ") + std::to_string(WTERMSIG(status)) + " (" +
                       strsignal(WTERMSIG(status)) + ")";
  } else if (WIFEXITED(status)) {
    end_description_ = "exited with status " + std::to_string(WEXITSTATUS(status));
  }
  return end_description_;
}

}  // namespace gripfarm
