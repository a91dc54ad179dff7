#include "worker/service/eval_child.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>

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

/// The child's whole life: read frames, evaluate, answer; leave when the parent closes the pipe.
[[noreturn]] void child_main(int in, int out) {
  std::optional<Scenario> scenario;
  FrameReader frames;
  std::string out_buffer;
  auto last_flush = std::chrono::steady_clock::now();
  auto flush = [&] {
    if (!out_buffer.empty() && !write_all(out, out_buffer)) ::_exit(0);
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
    frames.append(chunk, static_cast<std::size_t>(n));
    while (const std::optional<Frame> frame = frames.next()) {
      if (frame->kind == kScenarioFrame) {
        try {
          scenario = parse_scenario(nlohmann::json::parse(frame->payload));
        } catch (const std::exception& e) {
          scenario.reset();
          const std::string msg = std::string("scenario: ") + e.what();
          begin_frame(out_buffer, kErrorFrame, 8 + msg.size());
          put(out_buffer, std::uint64_t{0});
          out_buffer += msg;
        }
        continue;
      }
      if (frame->kind != kTaskFrame) ::_exit(3);
      const char* p = frame->payload.data();
      const auto job_id = get<std::uint64_t>(p);
      const auto count = get<std::uint32_t>(p);
      std::vector<double> genes(count);
      std::memcpy(genes.data(), p, count * sizeof(double));
      try {
        if (!scenario) throw std::invalid_argument("no scenario loaded");
        const EvalResult r = evaluate(*scenario, genes);
        const std::string diag = has_diagnostics(r) ? verdict_json(r).dump() : std::string();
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
      if (!frames.has_more() ||
          std::chrono::steady_clock::now() - last_flush > std::chrono::milliseconds(1) ||
          out_buffer.size() > 32768) {
        flush();
      }
    }
    flush();
  }
}

}  // namespace

void FrameReader::append(const char* data, std::size_t size) {
  buffer_.erase(0, pos_);
  pos_ = 0;
  buffer_.append(data, size);
}

std::optional<Frame> FrameReader::next() {
  if (!has_more()) return std::nullopt;
  std::uint32_t len;
  std::memcpy(&len, buffer_.data() + pos_, 4);
  if (buffer_.size() - pos_ - 4 < len) return std::nullopt;
  const char* p = buffer_.data() + pos_ + 4;
  pos_ += 4 + len;
  if (len == 0) return Frame{};
  return Frame{*p, std::string_view(p + 1, len - 1)};
}

namespace {

ChildOptions eval_child_options() {
  ChildOptions o;
  o.own_process_group = true;
  o.parent_death_signal = SIGKILL;
  o.pipe_to_child = true;
  o.pipe_from_child = true;
  o.keep_only_pipes = true;  // the parent's ZeroMQ descriptors are none of the child's business
  return o;
}

}  // namespace

EvalChild::EvalChild()
    : process_(eval_child_options(), [](const ChildEnds& ends) -> int {
        std::signal(SIGTERM, SIG_DFL);
        std::signal(SIGINT, SIG_IGN);  // Ctrl-C reaches the whole foreground group; the worker decides
        std::signal(SIGPIPE, SIG_DFL);
        child_main(ends.in, ends.out);
      }) {
  const int from_child = process_.from_child_fd();
  ::fcntl(from_child, F_SETFL, ::fcntl(from_child, F_GETFL) | O_NONBLOCK);
}

void EvalChild::load_scenario(const std::string& hash, const std::string& scenario_json) {
  std::string frame;
  begin_frame(frame, kScenarioFrame, scenario_json.size());
  frame += scenario_json;
  (void)process_.write_to_child(frame);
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
  (void)process_.write_to_child(frames);
}

bool EvalChild::read_available(std::vector<ChildOutput>& out) {
  char chunk[65536];
  bool open = true;
  while (true) {
    const ssize_t n = ::read(process_.from_child_fd(), chunk, sizeof chunk);
    if (n > 0) {
      frames_.append(chunk, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK)) open = false;
    break;
  }
  while (const std::optional<Frame> frame = frames_.next()) {
    const char* p = frame->payload.data();
    const char* end = p + frame->payload.size();
    ChildOutput o;
    if (frame->kind == kResultFrame && end - p >= 26) {
      o.job_id = get<std::uint64_t>(p);
      const auto fitness = get<double>(p);
      const auto wall = get<double>(p);
      const auto penalised = get<std::uint8_t>(p);
      const auto reason = get<std::uint8_t>(p);
      if (reason > static_cast<std::uint8_t>(kLastReason)) {
        o.is_error = true;
        o.error = "child sent an unknown reason " + std::to_string(reason);
      } else if (p < end) {
        try {
          // verdict_json(): the frame's own fields stand for the four top-level ones.
          nlohmann::json diag =
              nlohmann::json::parse(std::string_view(p, static_cast<std::size_t>(end - p)));
          diag["status"] = penalised != 0 ? "penalty" : "ok";
          diag["reason"] = penalised != 0 ? nlohmann::json(reason_code(static_cast<Reason>(reason)))
                                          : nlohmann::json(nullptr);
          diag["fitness"] = fitness;
          o.result = eval_result_from_json(diag);
        } catch (const std::exception& e) {
          o.is_error = true;
          o.error = std::string("child sent unreadable diagnostics: ") + e.what();
        }
      }
      o.result.fitness = fitness;
      o.result.wall_time_s = wall;
      o.result.penalised = penalised != 0;
      o.result.reason = static_cast<Reason>(reason);
    } else if (frame->kind == kErrorFrame && end - p >= 8) {
      o.job_id = get<std::uint64_t>(p);
      o.is_error = true;
      o.error.assign(p, end);
    } else {
      open = false;  // a broken frame: the child is not trustworthy any more
      break;
    }
    out.push_back(std::move(o));
  }
  return open;
}

std::string EvalChild::kill_and_reap() {
  return describe_wait_status(process_.kill_and_reap(), ExitWording::kSignalNamed);
}

}  // namespace gripfarm
