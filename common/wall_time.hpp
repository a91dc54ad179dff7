#pragma once
// Wall-clock time as the run's files write it: the journal's `t`, workers.jsonl, status.json.

#include <string>

namespace gripfarm {

/// Wall-clock time now, unix seconds with sub-second digits.
double unix_seconds_now();
/// `unix_s` as ISO 8601 UTC with milliseconds, e.g. "2026-12-15T00:09:43.123Z".
std::string iso8601_utc(double unix_s);
/// `unix_s` as JSON number text with exactly 3 decimals (milliseconds), e.g. "1765757383.123".
std::string unix_seconds_text(double unix_s);

}  // namespace gripfarm
