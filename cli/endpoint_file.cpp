// `--endpoint-file FILE` of `gripfarm coordinator` and `gripfarm run`: the endpoint actually bound
// (e.g. tcp://0.0.0.0:41123 for --bind 'tcp://*:*'), for scripts that start workers elsewhere
// (deploy/slurm/gripfarm.sbatch).

#include "cli/farm_support.hpp"
#include "coordinator/coordinator.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm::cli {

void add_endpoint_file_option(CLI::App* cmd, std::string& path) {
  cmd->add_option("--endpoint-file", path,
                  "Write the endpoint bound (port resolved) to this file once listening");
}

void write_endpoint_file(const std::string& path, const Coordinator& coordinator) {
  if (path.empty() || coordinator.already_finished()) return;
  write_file_atomically(path, coordinator.endpoint() + "\n");
}

}  // namespace gripfarm::cli
