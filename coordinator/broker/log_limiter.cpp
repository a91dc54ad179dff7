#include "coordinator/broker/log_limiter.hpp"

#include <cmath>

namespace gripfarm {

namespace {
constexpr const char* kOtherSources = "other sources";
}

LogLimiter::LogLimiter(std::string what, Logger log, Clock::duration period,
                       std::size_t max_sources, long long burst)
    : what_(std::move(what)),
      log_(std::move(log)),
      period_(period),
      max_sources_(max_sources),
      burst_(burst) {}

bool LogLimiter::line(const std::string& source, const std::string& text, Clock::time_point now) {
  flush(now);
  const std::string& key =
      windows_.size() >= max_sources_ && !windows_.contains(source) ? kOtherSources : source;
  auto it = windows_.find(key);
  if (it == windows_.end()) it = windows_.emplace(key, Window{now, 0, 0}).first;
  if (it->second.written < burst_) {
    ++it->second.written;
    log_(text);
    return true;
  }
  ++it->second.held;
  return false;
}

void LogLimiter::flush(Clock::time_point now) {
  for (auto it = windows_.begin(); it != windows_.end();) {
    if (now - it->second.start < period_) {
      ++it;
      continue;
    }
    summarise(it->first, it->second, now);
    it = windows_.erase(it);
  }
}

void LogLimiter::summarise(const std::string& source, const Window& w, Clock::time_point now) {
  if (w.held == 0) return;
  const double seconds = std::chrono::duration<double>(now - w.start).count();
  log_("refused " + std::to_string(w.held) + " more " + what_ + " from " + source +
       " in the last " + std::to_string(std::lround(seconds)) + " s");
}

}  // namespace gripfarm
