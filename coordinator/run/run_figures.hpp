#pragma once
// The run's counters, in one struct: the checkpoint stores it, status.json, the progress line
// and result.json show it (docs/journal.md, "Figures across resumes").

#include "coordinator/run/result_cache.hpp"

namespace gripfarm {

struct RunFigures {
  long long told{0};  ///< results told to the optimiser (cache hits included), whole run
  /// Of those, penalised as timed out, crashed, or lost (no worker answered in time).
  long long timeouts{0}, crashes{0}, lost{0};
  long long unique_designs{0};  ///< designs entered into the cache (an evicted one counts again)
  long long simulated_before{0};  ///< final results computed by workers in earlier sessions
  long long simulated{0};         ///< final results computed by workers in this session

  long long simulated_total() const { return simulated_before + simulated; }

  /// Counts a result told to the optimiser.
  void count_told(const CachedResult& result) {
    if (result.penalised && result.reason == Reason::kTimeout) ++timeouts;
    if (result.penalised && result.reason == Reason::kCrashed) ++crashes;
    if (result.penalised && result.reason == Reason::kLost) ++lost;
  }
};

}  // namespace gripfarm
