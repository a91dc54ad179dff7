// Fuzzes the wire-message parser (common/protocol.*). decode() reads `results` and `jobs` in our
// own compact form with a fast scanner and everything else with nlohmann; the same payload with
// one leading space is the same JSON document but never matches the scanner, so it always takes
// the nlohmann path. Oracle: both paths accept the same payloads, with the same message, and
// refuse the same payloads, with the same error; every accepted message encodes and decodes back
// to the same wire text. Anything but a ProtocolError escaping decode() is a crash too.
// An input that does not start with '{' is a list of number texts separated by ';', placed into
// a `results` and a `jobs` message in exactly the scanner's form, so that mutations land in its
// number and job-id grammar rather than in the envelope.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/protocol.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace {

using gripfarm::fuzz::check;

struct Outcome {
  std::optional<std::string> wire;  ///< encode(decoded message), when the payload was accepted
  std::string error;                ///< the ProtocolError's text, when it was refused
};

Outcome decode_outcome(std::string_view payload) {
  Outcome out;
  gripfarm::Message message;
  int version = 0;  // re-encoded in its own version: a hello's fields differ between versions
  try {
    message = gripfarm::decode(payload, gripfarm::kDefaultMaxMessageBytes, &version);
  } catch (const gripfarm::ProtocolError& e) {
    out.error = e.what();
    return out;
  }
  try {
    out.wire = gripfarm::encode(message, version);
  } catch (const gripfarm::ProtocolError&) {
    check(false, "decode accepted a message that encode refuses");
  }
  return out;
}

/// Checks the oracle for one payload.
void check_paths_agree(std::string_view payload) {
  const Outcome first = decode_outcome(payload);
  std::string spaced(1, ' ');  // not " " + payload: GCC 12's -Wrestrict misfires on that
  spaced += payload;
  const Outcome general = decode_outcome(spaced);
  check(first.wire.has_value() == general.wire.has_value(),
        "fast scanner and nlohmann path disagree on accepting the payload");
  if (!first.wire) {
    check(first.error == general.error, "fast scanner and nlohmann path give different errors");
    return;
  }
  check(*first.wire == *general.wire, "fast scanner and nlohmann path decode different messages");
  const Outcome again = decode_outcome(*first.wire);
  check(again.wire.has_value(), "an encoded message does not decode");
  check(*again.wire == *first.wire, "encode(decode(encode(m))) differs from encode(m)");
}

/// Up to nine ';'-separated texts as the job id, fitness and wall time of a result, and as the
/// job id and genes of a job.
void check_number_texts(std::string_view input) {
  std::vector<std::string_view> t;
  for (std::size_t start = 0; t.size() < 9;) {
    const std::size_t end = input.find(';', start);
    t.push_back(input.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  const auto at = [&](std::size_t i) { return std::string(i < t.size() ? t[i] : "1.0"); };
  check_paths_agree(R"({"type":"results","protocol":1,"results":[{"job_id":)" + at(0) +
                    R"(,"status":"ok","reason":null,"fitness":)" + at(1) + R"(,"wall_time_s":)" +
                    at(2) + "}]}");
  std::string genes = at(1);
  for (std::size_t i = 2; i < t.size(); ++i) genes.append(",").append(at(i));
  check_paths_agree(R"({"type":"jobs","protocol":1,"run_id":"r","scenario_hash":"h","jobs":[)"
                    R"({"job_id":)" +
                    at(0) + R"(,"genes":[)" + genes + "]}]}");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view payload(reinterpret_cast<const char*>(data), size);
  if (payload.starts_with('{')) {
    check_paths_agree(payload);
  } else {
    check_number_texts(payload);
  }
  return 0;
}
