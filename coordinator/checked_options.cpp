#include "coordinator/checked_options.hpp"

#include <stdexcept>
#include <string>
#include <string_view>

#include "common/protocol.hpp"
#include "common/robust_objective.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm {

namespace {

/// The longest shortest-round-trip text of a double, e.g. -2.2250738585072014e-308.
constexpr std::size_t kLongestNumberText = 24;

}  // namespace

DispatchPolicy checked_policy(const Scenario& scenario, const CoordinatorOptions& options) {
  if (options.drop_after_deadlines < 1) {
    throw std::invalid_argument("--drop-after-deadlines " +
                                std::to_string(options.drop_after_deadlines) + ": must be >= 1");
  }
  if (options.max_requeues < 0) {
    throw std::invalid_argument("--max-requeues " + std::to_string(options.max_requeues) +
                                ": must be >= 0");
  }
  const std::size_t needed = jobs_message_bytes_needed(scenario);
  if (options.max_message_bytes < needed) {
    throw std::invalid_argument(
        "--max-message-bytes " + std::to_string(options.max_message_bytes) +
        ": too small for scenario \"" + scenario.name +
        "\", whose first jobs message (the scenario document and one job) takes up to " +
        std::to_string(needed) + " bytes");
  }
  DispatchPolicy p;
  p.batch_size = scenario.ga.batch_size;
  p.timeout_s = scenario.timeout_s;
  p.deadline_slack_s = options.deadline_slack_s;
  p.max_message_bytes = options.max_message_bytes;
  p.jobs_header_bytes = encode_jobs(std::string(16, '0'), scenario_hash(scenario), nullptr, {}).size();
  p.scenario_bytes = scenario.source.size() + std::string_view(R"(,"scenario":)").size();
  p.max_requeues = options.max_requeues;
  p.drop_after_deadlines = options.drop_after_deadlines;
  return p;
}

CoordinatorOptions checked(CoordinatorOptions options, const std::unique_ptr<Optimizer>& optimizer) {
  if (options.run_dir.empty()) throw std::runtime_error("--run-dir: required");
  if (!optimizer) throw std::invalid_argument("coordinator: no optimiser");
  if (options.repair && !options.resume) throw std::invalid_argument("--repair: only with --resume");
  return options;
}

std::size_t jobs_message_bytes_needed(const Scenario& scenario) {
  // A variant job carries its case index after the design's values (common/robust_objective.hpp).
  const std::size_t genes = gene_names(scenario).size() + (has_cases(scenario) ? 1 : 0);
  const std::size_t longest_genes = 2 + genes * kLongestNumberText + (genes > 0 ? genes - 1 : 0);
  const std::string header =
      encode_jobs(std::string(16, '0'), scenario_hash(scenario), &scenario.source, {});
  return header.size() + job_entry_bytes(std::string(longest_genes, '0'));
}

}  // namespace gripfarm
