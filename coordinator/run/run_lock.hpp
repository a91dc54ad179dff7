#pragma once
// The run directory's exclusive lock (RUN_DIR/lock, docs/journal.md "One coordinator per run
// directory"): a coordinator holds flock(LOCK_EX) on it from before it touches the directory
// until it exits, so a second coordinator on the same directory (another `run`, a `run --resume`
// while the first still runs, a second SLURM job) is refused instead of interleaving the journal.
// The file holds who has it (pid, host, since); the kernel drops the lock when its holder dies,
// so a SIGKILLed coordinator never leaves a stale lock.

#include <stdexcept>
#include <string>

namespace gripfarm {

/// Another live coordinator holds the run directory; the message names it.
class RunDirBusy : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RunDirLock {
 public:
  /// Creates `dir` if needed and takes its lock. Throws RunDirBusy naming the holder (pid, host,
  /// since when) if another process has it, std::runtime_error if the lock cannot be taken.
  explicit RunDirLock(const std::string& dir);
  ~RunDirLock();
  RunDirLock(const RunDirLock&) = delete;
  RunDirLock& operator=(const RunDirLock&) = delete;

  /// The lock file's path (RUN_DIR/lock).
  static std::string path_in(const std::string& dir) { return dir + "/lock"; }

  /// Puts back what the lock file said before this holder (removes it if it did not exist), so
  /// a coordinator that finds its run already finished leaves the directory byte for byte as it
  /// was. The lock itself is held until destruction.
  void restore_previous_holder();

 private:
  int fd_{-1};
  std::string path_;
  bool existed_{false};
  std::string previous_;  ///< the file's content before this holder wrote its name
};

}  // namespace gripfarm
