#pragma once
// One long-lived evaluation child: forked once, it loops reading jobs from a pipe, calls
// evaluate() and writes results back. Each runs in its own process group so a hung or runaway
// simulation can be killed with everything it started. Replaced only when it dies or is killed.

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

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

class EvalChild {
 public:
  /// Forks the child. Throws std::system_error when pipes or fork fail.
  EvalChild();
  /// Kills the child's process group and reaps it.
  ~EvalChild();
  EvalChild(const EvalChild&) = delete;
  EvalChild& operator=(const EvalChild&) = delete;

  pid_t pid() const { return pid_; }
  /// Readable when the child has output (or has died: end of file).
  int output_fd() const { return from_child_; }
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
  /// ("killed by signal 9", "exited with status 0", ...).
  std::string kill_and_reap();

 private:
  void write_all(const std::string& bytes);

  pid_t pid_{-1};
  int to_child_{-1};
  int from_child_{-1};
  std::string read_buffer_;
  std::string scenario_hash_;
  bool reaped_{false};
  std::string end_description_;
};

}  // namespace gripfarm
