#pragma once
// The worker's log: one line per event on stderr, naming the process.

#include <unistd.h>

#include <iostream>
#include <string>

namespace gripfarm {

/// Writes "gripfarm worker PID: text" as one line to stderr.
inline void worker_log(const std::string& text) {
  std::cerr << "gripfarm worker " << ::getpid() << ": " << text << std::endl;
}

}  // namespace gripfarm
