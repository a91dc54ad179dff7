#pragma once
// One long-lived evaluation child: forked once, it loops reading jobs from a pipe, calls
// evaluate() and writes results back. Each runs in its own process group so a hung or runaway
// simulation can be killed with everything it started. Replaced only when it dies or is killed.

#include <sys/types.h>

#include <cstdint>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/child_process.hpp"
#include "common/eval_result.hpp"

namespace gripfarm {

/// One evaluation handed to a child.
struct ChildTask {
  std::uint64_t job_id{0};
  std::vector<double> genes;
};

/// What a child sends back for one task: a result, or an error text (evaluate() threw).
struct ChildOutput {
  std::uint64_t job_id{0};
  bool is_error{false};
  EvalResult result;
  std::string error;
};

/// One pipe frame: its kind and payload (a view into the reader's buffer).
struct Frame {
  char kind{0};
  std::string_view payload;
};

/// Cuts the bytes read from a pipe into frames (u32 length of what follows, in host order, u8
/// kind, payload): the child reading tasks and the parent reading results. The views it hands
/// out stay valid until the next append().
class FrameReader {
 public:
  void append(const char* data, std::size_t size);
  /// The next complete frame, or nullopt while the rest is incomplete. A frame too short to hold
  /// its kind comes out with kind 0, which no reader accepts.
  std::optional<Frame> next();
  /// True when at least the start of another frame is waiting.
  bool has_more() const { return buffer_.size() - pos_ >= 4; }

 private:
  std::string buffer_;
  std::size_t pos_{0};  ///< start of the first frame not handed out
};

class EvalChild {
 public:
  /// Forks the child. Throws std::system_error when pipes or fork fail.
  EvalChild();
  /// The child's process group is killed and the child reaped (ChildProcess).
  EvalChild(const EvalChild&) = delete;
  EvalChild& operator=(const EvalChild&) = delete;

  pid_t pid() const { return process_.pid(); }
  /// Readable when the child has output (or has died: end of file).
  int output_fd() const { return process_.from_child_fd(); }
  /// Hash of the scenario the child holds ("" before the first load_scenario).
  const std::string& scenario_hash() const { return scenario_hash_; }

  /// Sends a validated scenario document to the (idle) child.
  void load_scenario(const std::string& hash, const std::string& scenario_json);
  /// Sends tasks in one write. Keep their encoded size under kMaxPipeBytes so it never blocks.
  void submit(const std::vector<ChildTask>& tasks);
  /// Encoded size of one task on the pipe, bytes.
  static std::size_t encoded_size(const ChildTask& task);
  /// Bytes that are safe to have in the pipe at once (below the Linux pipe capacity).
  static constexpr std::size_t kMaxPipeBytes = 48 * 1024;

  /// Reads what is available without blocking and appends complete outputs. Returns false once
  /// the child has gone (end of file or a broken frame).
  bool read_available(std::vector<ChildOutput>& out);

  /// SIGKILLs the whole process group, reaps the child and says how it ended
  /// ("killed by signal 9 (Killed)", "exited with status 0", ...).
  std::string kill_and_reap();

 private:
  ChildProcess process_;
  FrameReader frames_;
  std::string scenario_hash_;
};

}  // namespace gripfarm
