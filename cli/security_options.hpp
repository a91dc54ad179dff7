#pragma once
// The CURVE options of the farm subcommands (docs/security.md): `--key`, `--allow`, `--insecure`
// for whoever binds (coordinator, run), `--key`, `--server-key` for workers; and `gripfarm keygen`.

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "common/curve_keys.hpp"
#include "coordinator/coordinator.hpp"

namespace gripfarm::cli {

struct ServerSecurityArgs {
  std::string key_file;    ///< the coordinator's NAME.key
  std::string allow_file;  ///< the workers' public keys
  bool insecure{false};
};

void add_server_security_options(CLI::App* cmd, ServerSecurityArgs& args);

/// Checks the options against `options.bind_endpoint` (a non-loopback endpoint needs keys
/// unless --insecure; the warning is printed then), reads the key and fills options.curve and
/// options.allow_list. Throws CurveKeyError (exit 2) with a message.
void apply_server_security_args(const ServerSecurityArgs& args, CoordinatorOptions& options);

struct ClientSecurityArgs {
  std::string key_file;         ///< the worker's NAME.key
  std::string server_key_file;  ///< the coordinator's NAME.pub (or .key)
};

void add_client_security_options(CLI::App* cmd, ClientSecurityArgs& args);

/// The client keys the options name (nullopt without them). Throws CurveKeyError.
std::optional<CurveClientKeys> client_keys_of(const ClientSecurityArgs& args);

void register_keygen_command(CLI::App& app, int& exit_code);

}  // namespace gripfarm::cli
