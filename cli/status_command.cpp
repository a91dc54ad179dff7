// `gripfarm status RUN_DIR_OR_ENDPOINT [--json]`: the connected workers and the run's progress,
// from RUN_DIR/status.json (written by the coordinator about once a second) or asked of a live
// coordinator over its socket (`status_request`, docs/protocol.md).

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <zmq.hpp>

#include "cli/commands.hpp"
#include "cli/security_options.hpp"
#include "common/json_limits.hpp"
#include "common/protocol.hpp"
#include "coordinator/broker/membership.hpp"

namespace gripfarm::cli {

namespace {

/// Exit status of `gripfarm status` when no coordinator is running there (stale status.json,
/// or no answer from the endpoint).
constexpr int kNotRunningExit = 1;
/// A running coordinator rewrites status.json every second; older than this, it is gone.
constexpr double kStaleAfterS = 10.0;

struct StatusArgs {
  std::string target;
  bool json{false};
  double timeout_s{5.0};
  std::string key_file, server_key_file;
};

// A coordinator with CURVE on answers only clients whose key its ZAP handler admits (a key of
// its allow-list, or its own): the client side of the handshake, as a worker does it.
void apply_status_client_security(zmq::socket_t& socket, const StatusArgs& args) {
  if (const auto keys = client_keys_of(ClientSecurityArgs{args.key_file, args.server_key_file}))
    apply_client_security(socket, *keys);
}

std::string text_of(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return "-";
  if (it->is_string()) return it->get<std::string>().empty() ? "-" : it->get<std::string>();
  return it->dump();
}

std::string short_build(const nlohmann::json& build) {
  if (!build.is_object()) return "(none)";
  std::string commit = build.value("commit", "");
  if (commit.size() > 12 && commit != "unknown") {
    const bool dirty = commit.ends_with("-dirty");
    commit = commit.substr(0, 8) + (dirty ? "-dirty" : "");
  }
  return build.value("version", "?") + " " + commit + " physics " + build.value("physics", "?");
}

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, s < 10 ? "%.1f s" : "%.0f s", s);
  return buf;
}

void print_workers(std::ostream& out, const nlohmann::json& list, bool present) {
  char line[512];
  std::snprintf(line, sizeof line, "  %-5s %-24s %-22s %-10s %-5s %-4s %-7s %-8s %-7s %s\n", "id",
                "worker (host:pid)", "address", "key", "slots", "busy", "evals", "timeouts",
                "crashes", present ? "last seen" : "left");
  out << line;
  for (const auto& w : list) {
    const std::string key = text_of(w, "key_id");
    const std::string when = present ? seconds_text(w.value("last_seen_s_ago", 0.0)) + " ago"
                                     : text_of(w, "left_reason") + " " + text_of(w, "left");
    std::snprintf(line, sizeof line, "  %-5s %-24s %-22s %-10s %-5s %-4s %-7s %-8s %-7s %s\n",
                  text_of(w, "id").c_str(), text_of(w, "worker").c_str(),
                  text_of(w, "address").c_str(), key.substr(0, 10).c_str(),
                  text_of(w, "slots").c_str(), text_of(w, "busy_slots").c_str(),
                  text_of(w, "evaluations").c_str(), text_of(w, "timeouts").c_str(),
                  text_of(w, "crashes").c_str(), when.c_str());
    out << line;
    out << "        build " << short_build(w.value("build", nlohmann::json())) << "\n";
  }
}

/// The human-readable view of a status document; `state` is what the caller found out.
void print_status(std::ostream& out, const nlohmann::json& doc, const std::string& state) {
  const auto& c = doc.value("coordinator", nlohmann::json::object());
  out << "run " << text_of(doc, "run_id") << " (scenario " << text_of(doc, "scenario")
      << "): " << state << "\n";
  out << "  coordinator pid " << text_of(c, "pid") << " on " << text_of(c, "host") << ", "
      << text_of(doc, "endpoint") << ", build " << short_build(c.value("build", nlohmann::json()))
      << "\n";
  out << "  generation " << text_of(doc, "generation") << "/" << text_of(doc, "generations")
      << ", evaluations " << text_of(doc, "evaluations") << " (simulated "
      << text_of(doc, "simulated") << "), best " << text_of(doc, "best_fitness") << ", elapsed "
      << seconds_text(doc.value("elapsed_s", 0.0)) << "\n";
  out << "  timeouts " << text_of(doc, "timeouts") << ", crashes " << text_of(doc, "crashes")
      << ", lost " << text_of(doc, "lost") << "\n";
  const auto& workers = doc.value("workers", nlohmann::json::array());
  out << "workers: " << workers.size() << " connected, " << text_of(doc, "slots") << " slot(s)\n";
  if (!workers.empty()) print_workers(out, workers, true);
  const auto& departed = doc.value("departed", nlohmann::json::array());
  if (!departed.empty()) {
    out << "departed: " << departed.size() << "\n";
    print_workers(out, departed, false);
  }
}

int show(const nlohmann::json& doc, const std::string& state, bool as_json, int code) {
  if (as_json) {
    nlohmann::json out = doc;
    out["observed_state"] = state;
    std::cout << out.dump(1) << "\n";
  } else {
    print_status(std::cout, doc, state);
  }
  return code;
}

int status_of_endpoint(const StatusArgs& args) {
  zmq::context_t context(1);
  zmq::socket_t socket(context, zmq::socket_type::dealer);
  socket.set(zmq::sockopt::linger, 0);
  if (is_ipv6_endpoint(args.target)) socket.set(zmq::sockopt::ipv6, 1);
  apply_status_client_security(socket, args);
  try {
    socket.connect(args.target);
  } catch (const zmq::error_t& e) {
    throw std::invalid_argument(args.target + ": " + e.what());
  }
  socket.send(zmq::buffer(encode(StatusRequestMsg{})), zmq::send_flags::none);
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(args.timeout_s));
  while (std::chrono::steady_clock::now() < until) {
    std::vector<zmq::pollitem_t> items{{static_cast<void*>(socket), 0, ZMQ_POLLIN, 0}};
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        until - std::chrono::steady_clock::now());
    zmq::poll(items, std::max(left, std::chrono::milliseconds(1)));
    if (!(items[0].revents & ZMQ_POLLIN)) continue;
    zmq::message_t reply;
    if (!socket.recv(reply, zmq::recv_flags::dontwait)) continue;
    Message m;
    try {
      m = decode(reply.to_string_view());
    } catch (const ProtocolError& e) {
      throw std::runtime_error(args.target + ": unreadable answer (" + e.what() + ")");
    }
    if (const auto* s = std::get_if<StatusMsg>(&m)) {
      return show(s->status, s->status.value("state", "running"), args.json, 0);
    }
    if (const auto* r = std::get_if<RefusedMsg>(&m)) {
      throw std::runtime_error(args.target + ": refused: " + r->reason);
    }
  }
  std::cerr << "gripfarm status: no answer from " << args.target << " within " << args.timeout_s
            << " s: no coordinator running there (or an older one, or one with CURVE on that "
               "needs --key/--server-key)\n";
  return kNotRunningExit;
}

bool process_alive(long long pid) {
  if (pid <= 0) return false;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

int status_of_run_dir(const StatusArgs& args) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(args.target)) {
    throw std::invalid_argument(
        args.target + ": not a run directory nor an endpoint (tcp://HOST:PORT, ipc://PATH)");
  }
  const std::string path = args.target + "/status.json";
  if (!std::filesystem::exists(path)) {
    throw std::invalid_argument(path + ": missing (no coordinator of this gripfarm ran here yet)");
  }
  const nlohmann::json doc = nlohmann::json::parse(
      read_capped_file(path, kMaxSmallFileBytes, "a status document"), nullptr, false);
  if (!doc.is_object())
    throw std::invalid_argument(path + ": not a status document (unreadable JSON)");
  const std::string state = doc.value("state", "");
  if (state == "stopped") {
    return show(doc,
                "not running (stopped " + doc.value("written", std::string("?")) +
                    "; gripfarm run --resume or coordinator --resume continues it)",
                args.json, kNotRunningExit);
  }
  if (state != "running") return show(doc, state, args.json, 0);
  const double age = unix_seconds_now() - doc.value("written_unix", 0.0);
  const auto& c = doc.value("coordinator", nlohmann::json::object());
  char host[256] = {};
  (void)::gethostname(host, sizeof host - 1);
  const bool same_host = c.value("host", "") == host;
  const long long pid = c.value("pid", 0LL);
  if ((same_host && !process_alive(pid)) || age > kStaleAfterS) {
    const std::string why =
        "not running (status.json last written " + seconds_text(age) + " ago" +
        (same_host && !process_alive(pid) ? "; coordinator pid " + std::to_string(pid) + " is gone"
                                          : "") +
        ")";
    return show(doc, why, args.json, kNotRunningExit);
  }
  return show(doc, "running", args.json, 0);
}

}  // namespace

void register_status_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<StatusArgs>();
  CLI::App* cmd = app.add_subcommand(
      "status", "Show a run's workers and progress (from RUN_DIR or a coordinator's endpoint)");
  cmd->add_option("target", args->target,
                  "Run directory, or the coordinator's endpoint (tcp://HOST:PORT, ipc://PATH)")
      ->required();
  cmd->add_flag("--json", args->json, "Print the status document as JSON");
  cmd->add_option("--timeout-s", args->timeout_s, "Endpoint: seconds to wait for the answer")
      ->check(CLI::Range(0.01, 3600.0))
      ->capture_default_str();
  cmd->add_option("--key", args->key_file, "Endpoint with CURVE: this client's key file");
  cmd->add_option("--server-key", args->server_key_file,
                  "Endpoint with CURVE: the coordinator's public key file");
  cmd->callback([args, &exit_code] {
    exit_code = args->target.find("://") != std::string::npos ? status_of_endpoint(*args)
                                                              : status_of_run_dir(*args);
  });
}

}  // namespace gripfarm::cli
