// Fuzzes the wire-message parser (common/protocol.*). decode() reads `results` and `jobs` in our
// own compact form with a fast scanner and everything else with nlohmann; the same payload with
// one leading space is the same JSON document but never matches the scanner, so it always takes
// the nlohmann path. Oracle: both paths accept the same payloads, with the same message, and
// refuse the same payloads, with the same error; every accepted message encodes and decodes back
// to the same wire text. Anything but a ProtocolError escaping decode() is a crash too.

#include <optional>
#include <string>
#include <string_view>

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
  try {
    message = gripfarm::decode(payload);
  } catch (const gripfarm::ProtocolError& e) {
    out.error = e.what();
    return out;
  }
  try {
    out.wire = gripfarm::encode(message);
  } catch (const gripfarm::ProtocolError& e) {
    check(false, "decode accepted a message that encode refuses");
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view payload(reinterpret_cast<const char*>(data), size);
  const Outcome first = decode_outcome(payload);
  const Outcome general = decode_outcome(" " + std::string(payload));
  check(first.wire.has_value() == general.wire.has_value(),
        "fast scanner and nlohmann path disagree on accepting the payload");
  if (!first.wire) {
    check(first.error == general.error, "fast scanner and nlohmann path give different errors");
    return 0;
  }
  check(*first.wire == *general.wire, "fast scanner and nlohmann path decode different messages");
  const Outcome again = decode_outcome(*first.wire);
  check(again.wire.has_value(), "an encoded message does not decode");
  check(*again.wire == *first.wire, "encode(decode(encode(m))) differs from encode(m)");
  return 0;
}
