#pragma once
// Packing a worker's results into `results` messages that fit the agreed message size.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/protocol.hpp"

namespace gripfarm {

/// Results encoded as `results` messages of at most `max_bytes` each, in their original order.
struct PackedResults {
  std::vector<std::string> payloads;
  /// One "bad_job" reject per result that cannot be sent: alone it is larger than `max_bytes`, or
  /// it does not encode (e.g. a non-finite fitness). The detail names the sizes or the problem.
  std::vector<RejectMsg> refused;
};

/// Splits `results` into as few messages as fit, halving a batch that is too large; each names
/// `run_id` (the run they answer; "" for none) and `incarnation` (the welcome they answer; 0
/// for none). Never throws for a result's content.
PackedResults pack_results(std::vector<JobResult> results, std::size_t max_bytes,
                           const std::string& run_id = {}, std::uint64_t incarnation = 0);

}  // namespace gripfarm
