#include "worker/service/result_messages.hpp"

#include <optional>
#include <span>

namespace gripfarm {

namespace {

/// Results per message before any size check: keeps one encode bounded for quick evaluations.
constexpr std::size_t kMaxResultsPerMessage = 256;

void pack(std::span<const JobResult> results, std::size_t max_bytes, const ResultsMsg& header,
          PackedResults& out) {
  ResultsMsg message;
  message.run_id = header.run_id;
  message.incarnation = header.incarnation;
  message.results.assign(results.begin(), results.end());
  std::optional<std::string> payload;
  std::string error;
  try {
    payload = encode(message);
  } catch (const ProtocolError& e) {
    error = e.what();
  }
  if (payload && payload->size() <= max_bytes) {
    out.payloads.push_back(std::move(*payload));
    return;
  }
  if (results.size() == 1) {
    const std::string detail = payload ? "its result takes " + std::to_string(payload->size()) +
                                             " bytes, more than max_message_bytes " +
                                             std::to_string(max_bytes)
                                       : "its result cannot be sent: " + error;
    out.refused.push_back(RejectMsg{{results.front().job_id}, "bad_job", detail});
    return;
  }
  const std::size_t half = results.size() / 2;
  pack(results.first(half), max_bytes, header, out);
  pack(results.subspan(half), max_bytes, header, out);
}

}  // namespace

PackedResults pack_results(std::vector<JobResult> results, std::size_t max_bytes,
                           const std::string& run_id, std::uint64_t incarnation) {
  ResultsMsg header;
  header.run_id = run_id;
  header.incarnation = incarnation;
  PackedResults out;
  const std::span<const JobResult> all(results);
  for (std::size_t i = 0; i < all.size(); i += kMaxResultsPerMessage) {
    pack(all.subspan(i, std::min(kMaxResultsPerMessage, all.size() - i)), max_bytes, header, out);
  }
  return out;
}

}  // namespace gripfarm
