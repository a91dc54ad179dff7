#pragma once
// The protocol's fast paths for its two hot messages, `jobs` and `results`: written and read as
// text, without a JSON tree (protocol_text.cpp), and the checks they share with the JSON
// messages (protocol.cpp). Only common/protocol*.cpp include it.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "common/protocol.hpp"

namespace gripfarm::protocol_detail {

/// Throws ProtocolError "where: problem".
[[noreturn]] void fail(const std::string& where, const std::string& problem);
/// Throws ProtocolError unless 1 <= id <= kMaxJobId.
void check_job_id(std::uint64_t id);
/// Throws ProtocolError unless kOldestProtocolVersion <= version <= kProtocolVersion.
void check_version(int version);

/// `results` exactly as encode_plain_results() writes it (compact, our field order, no escapes,
/// no diagnostics), read without a JSON tree; std::nullopt for anything else, including any value
/// the strict JSON decoder would refuse, so that the decoder's answer and messages stay the same.
/// Stores the payload's version in `version`.
std::optional<ResultsMsg> fast_results(std::string_view payload, int& version);
/// The same for `jobs` without a scenario document (encode_jobs() with none).
std::optional<JobsMsg> fast_jobs(std::string_view payload, int& version);

/// Results without diagnostics, written directly (the fields and order of job_result_to_json).
std::string encode_plain_results(const ResultsMsg& m, int version);

}  // namespace gripfarm::protocol_detail
