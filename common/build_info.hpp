#pragma once
// What this binary is: version, git commit, build type and physics id, generated at build time
// (cmake/build_info.cmake). Shown by `--version`, sent in the worker's `hello` and written into
// status.json and workers.jsonl (docs/protocol.md, "Build id").

#include <string>

#include <nlohmann/json_fwd.hpp>

namespace gripfarm {

struct BuildInfo {
  std::string version;     ///< the project version, e.g. "0.1.0"
  std::string commit;      ///< full git commit, "-dirty" appended for changed tracked files;
                           ///< "unknown" when built outside a git checkout
  std::string build_type;  ///< CMAKE_BUILD_TYPE, e.g. "Release"
  /// 16 hex digits: SHA-256 of the sources that decide an evaluation's result (common/ but the
  /// protocol, worker/ physics, the evaluation child) and the toolchain (compiler and version,
  /// flags, ODE and Eigen versions). Two builds with the same physics id compute the same
  /// results; the coordinator refuses workers whose physics id differs from its own.
  std::string physics;
  bool operator==(const BuildInfo&) const = default;
};

/// This binary's build info.
const BuildInfo& build_info();

/// One line for `--version`: "gripfarm 0.1.0 (commit C, Release build, physics P)".
std::string build_info_text();

/// {"version", "commit", "build_type", "physics"}.
nlohmann::json to_json(const BuildInfo& info);

}  // namespace gripfarm
