#pragma once
// Logs about untrusted peers, at most `burst` lines per source per period (docs/security.md,
// "Before authentication"): a peer that sends 200,000 bad hellos gets a few lines per 10 s and a
// summary ("refused 298 more hellos from 10.0.0.7 in the last 10 s"), not 200,000 lines. A burst
// above one keeps the refusals of a few honest workers sharing a host (or loopback) readable.

#include <chrono>
#include <cstddef>
#include <functional>
#include <map>
#include <string>

namespace gripfarm {

class LogLimiter {
 public:
  using Clock = std::chrono::steady_clock;
  using Logger = std::function<void(const std::string&)>;

  /// `what`: the plural noun of the summary ("hellos", "connections"); `log` writes a line.
  LogLimiter(std::string what, Logger log, Clock::duration period = std::chrono::seconds(10),
             std::size_t max_sources = 4096, long long burst = 1);

  /// Writes `text` if fewer than `burst` lines about `source` were written in this period, else
  /// counts it for the summary. True when it was written.
  bool line(const std::string& source, const std::string& text, Clock::time_point now);
  /// Writes the summaries of sources whose period has ended with lines held back.
  void flush(Clock::time_point now);

 private:
  struct Window {
    Clock::time_point start;
    long long written{0};
    long long held{0};
  };
  void summarise(const std::string& source, const Window& w, Clock::time_point now);

  std::string what_;
  Logger log_;
  Clock::duration period_;
  std::size_t max_sources_;  ///< beyond: one shared window, so random sources cost no memory
  long long burst_;
  std::map<std::string, Window> windows_;
};

}  // namespace gripfarm
