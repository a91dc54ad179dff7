#include "coordinator/broker/gatekeeper.hpp"

#include <algorithm>

#include "coordinator/broker/membership.hpp"

namespace gripfarm {

namespace {
// Refused hellos logged per address and 10 s before the rest are summarised: enough for the
// several workers of one host (an old build on every slot of a lab PC) to be named each.
constexpr long long kRefusedHelloLinesPerAddress = 4;
}  // namespace

Gatekeeper::Gatekeeper(GatekeeperOptions options, WorkerPool& pool, RunLedger& ledger,
                       Router& router, GatekeeperHooks hooks)
    : options_(std::move(options)),
      pool_(pool),
      ledger_(ledger),
      router_(router),
      hooks_(std::move(hooks)),
      refusal_log_("hellos", hooks_.log, std::chrono::seconds(10), 4096,
                   kRefusedHelloLinesPerAddress),
      unadmitted_log_("messages", hooks_.log) {}

namespace {
/// Where log lines about a peer are counted: its address, or its connection without one (ipc).
std::string log_source(const std::string& address, const std::string& identity) {
  return address.empty() ? "peer " + printable_identity(identity) : address;
}
}  // namespace

bool Gatekeeper::screen_unadmitted(const Incoming& in, std::size_t max_message_bytes) {
  if (pool_.contains(in.identity)) return false;
  const auto now = Clock::now();
  if (now - unadmitted_second_ >= std::chrono::seconds(1)) {
    unadmitted_messages_.clear();
    unadmitted_second_ = now;
  }
  if (++unadmitted_messages_[in.connection] > kMaxUnadmittedMessagesPerSecond) {
    log_unadmitted(in.peer_address,
                   "ignoring messages from " + log_source(in.peer_address, in.identity) +
                       " beyond " + std::to_string(kMaxUnadmittedMessagesPerSecond) +
                       " a second before it is admitted");
    return true;
  }
  const std::size_t limit = std::min(kMaxUnadmittedMessageBytes, max_message_bytes);
  if (in.first.size() <= limit) return false;
  refuse(in.identity, nullptr, kProtocolVersion,
         "a message of " + std::to_string(in.first.size()) + " bytes before a welcome (at most " +
             std::to_string(limit) + " before a worker is admitted)",
         in.peer_address, in.key_id);
  return true;
}

void Gatekeeper::log_unadmitted(const std::string& address, const std::string& text) {
  unadmitted_log_.line(address.empty() ? "local peers" : address, text, Clock::now());
}

void Gatekeeper::flush_logs(Clock::time_point now) {
  refusal_log_.flush(now);
  unadmitted_log_.flush(now);
}

bool Gatekeeper::admit(const std::string& identity, const HelloMsg& hello, int version,
                       const std::string& key, const std::string& address,
                       const std::string& connection) {
  if (const std::string* ban = bans_.key_ban(key)) {
    const std::string reason = *ban;
    bans_.ban_connection(connection, reason);
    refuse(identity, &hello, version, reason, address, key);
    return false;
  }
  if (const auto why = hello_refusal(hello)) {
    refuse(identity, &hello, version, *why, address, key);
    return false;
  }
  if (version < 3 && !options_.allow_old_protocol) {
    refuse(identity, &hello, version,
           "protocol " + std::to_string(version) +
               " hello: a worker of protocol 1 or 2 sends no build id, so whether its physics is "
               "this build's cannot be checked (its results could differ); run this build's "
               "worker, or start the coordinator with --allow-old-protocol",
           address, key);
    return false;
  }
  return true;
}

void Gatekeeper::refuse(const std::string& identity, const HelloMsg* hello, int version,
                        const std::string& reason, const std::string& address,
                        const std::string& key) {
  MemberRecord m = hello != nullptr ? member_of(*hello, version, address, key) : MemberRecord{};
  if (hello == nullptr) {
    m.address = address;
    m.key_id = key;
    m.protocol = version;
  }
  const std::string who =
      hello != nullptr ? m.name : "unknown peer " + printable_identity(identity);
  bans_.count_refusal();
  // Logged and recorded once per address per 10 s: a peer sending 200,000 bad hellos must not
  // fill the disk.
  if (refusal_log_.line(log_source(m.address, identity),
                        "refused " + who + (m.address.empty() ? "" : " at " + m.address) + ": " +
                            reason,
                        Clock::now()))
    pool_.log().refused(m, reason);
  if (pool_.contains(identity)) hooks_.remove_worker(identity, "refused", "");
  hooks_.send(identity, encode(RefusedMsg{reason}, version));
}

void Gatekeeper::ban_forger(std::string identity, std::string name, std::string key,
                            std::uint64_t job_id, double fitness, const std::string& problem) {
  const std::string& run_id = ledger_.run_id();
  ledger_.journal().append(Journal::implausible_line(run_id, name, key, job_id, fitness, problem));
  hooks_.log("implausible result for job " + std::to_string(job_id) + " from " + name +
             (key.empty() ? "" : " (key " + key + ")") + ": " + problem +
             "; dropping the worker for the rest of the run, its jobs go to others");
  // Banned by what the peer cannot choose: its CURVE key, and this connection; never by the
  // host:pid it announced (an impersonator could get an honest worker banned).
  const std::string reason = "banned for the rest of run " + run_id + ": its result for job " +
                             std::to_string(job_id) + " broke the plausibility rule (" +
                             problem + ")";
  if (!key.empty()) {
    bans_.ban_key(key, reason);
    if (ZapAuthenticator* zap = router_.zap()) zap->deny(key);
  }
  const WorkerState* w = pool_.find(identity);
  if (w != nullptr) bans_.ban_connection(w->member.connection, reason);
  bans_.count_refusal();
  hooks_.send(identity, encode(RefusedMsg{reason}, w == nullptr ? kProtocolVersion : w->protocol));
  hooks_.remove_worker(identity, "implausible", problem);  // if still connected
}

void Gatekeeper::cut_off_revoked_keys() {
  ZapAuthenticator* zap = router_.zap();
  if (zap == nullptr) return;
  const std::size_t reloads = zap->counters().reloads;
  if (reloads == seen_reloads_) return;
  seen_reloads_ = reloads;
  std::vector<std::string> revoked;
  for (const auto& [id, w] : pool_.all())
    if (!w.key.empty() && !zap->admits(w.key)) revoked.push_back(id);
  for (const std::string& id : revoked) {
    const WorkerState& w = pool_.at(id);
    const std::string reason =
        "key " + w.key + " is no longer in the allow-list " + options_.allow_list;
    hooks_.log("cutting off " + w.name + ": " + reason + "; its jobs go to others");
    bans_.ban_connection(w.member.connection, reason);
    bans_.count_refusal();
    hooks_.send(id, encode(RefusedMsg{reason}, w.protocol));
    hooks_.remove_worker(id, "revoked", reason);
  }
}

bool Gatekeeper::nobody_usable_left(Clock::time_point now) {
  if (pool_.any_usable() || options_.give_up_heartbeats <= 0) {
    last_usable_ = now;
    refusals_at_last_usable_ = bans_.refusals();
    return false;
  }
  if (bans_.refusals() == refusals_at_last_usable_) return false;  // workers may yet come
  if (now - last_usable_ < options_.heartbeat * options_.give_up_heartbeats) return false;
  hooks_.log("error: no usable worker for " + std::to_string(options_.give_up_heartbeats) +
             " heartbeats, and every worker that called meanwhile was refused or banned (" +
             std::to_string(bans_.refusals() - refusals_at_last_usable_) +
             " refusal(s), see workers.jsonl); stopping with a checkpoint: fix or replace the "
             "workers and resume with --resume (run dir " + ledger_.paths().dir + ")");
  return true;
}

}  // namespace gripfarm
