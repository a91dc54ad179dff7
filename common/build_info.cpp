#include "common/build_info.hpp"

#include <nlohmann/json.hpp>

#include "gripfarm_build_info_values.hpp"

namespace gripfarm {

const BuildInfo& build_info() {
  static const BuildInfo info{GRIPFARM_BUILD_VERSION, GRIPFARM_BUILD_COMMIT, GRIPFARM_BUILD_TYPE,
                              GRIPFARM_BUILD_PHYSICS};
  return info;
}

std::string build_info_text() {
  const BuildInfo& b = build_info();
  return "gripfarm " + b.version + " (commit " + b.commit + ", " +
         (b.build_type.empty() ? std::string("unspecified") : b.build_type) + " build, physics " +
         b.physics + ")";
}

nlohmann::json to_json(const BuildInfo& info) {
  return nlohmann::json{{"version", info.version},
                        {"commit", info.commit},
                        {"build_type", info.build_type},
                        {"physics", info.physics}};
}

}  // namespace gripfarm
