#include "common/wall_time.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace gripfarm {

double unix_seconds_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string iso8601_utc(double unix_s) {
  const double whole = std::floor(unix_s);
  const std::time_t t = static_cast<std::time_t>(whole);
  int millis = static_cast<int>(std::lround((unix_s - whole) * 1000.0));
  std::time_t shown = t;
  if (millis >= 1000) {
    millis -= 1000;
    ++shown;
  }
  std::tm tm{};
  ::gmtime_r(&shown, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, millis);
  return buf;
}

std::string unix_seconds_text(double unix_s) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.3f", unix_s);
  return buf;
}

}  // namespace gripfarm
