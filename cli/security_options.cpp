// CURVE options of `gripfarm coordinator`, `run` and `worker`, and `gripfarm keygen NAME`.

#include "cli/security_options.hpp"

#include <iostream>
#include <memory>

namespace gripfarm::cli {

void add_server_security_options(CLI::App* cmd, ServerSecurityArgs& args) {
  cmd->add_option("--key", args.key_file,
                  "CURVE: this coordinator's secret key file (NAME.key of gripfarm keygen NAME); "
                  "needs --allow")
      ->check(CLI::ExistingFile);
  cmd->add_option("--allow", args.allow_file,
                  "CURVE: allow-list of worker public keys, one per line (# comments); re-read "
                  "when it changes")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--insecure", args.insecure,
                "Bind a non-loopback endpoint without CURVE (anyone reaching it can join)");
}

void apply_server_security_args(const ServerSecurityArgs& args, CoordinatorOptions& options) {
  if (!args.key_file.empty() && args.allow_file.empty())
    throw CurveKeyError("--key needs --allow FILE: the public keys of the workers that may join");
  if (args.key_file.empty() && !args.allow_file.empty())
    throw CurveKeyError("--allow needs --key FILE: the coordinator's own key pair");
  const bool keyed = !args.key_file.empty();
  if (keyed && args.insecure) throw CurveKeyError("--insecure and --key exclude each other");
  const std::string warning = check_bind_security(options.bind_endpoint, keyed, args.insecure);
  if (!warning.empty()) std::cerr << "gripfarm: " << warning << std::endl;
  if (!keyed) return;
  options.curve = CurveServerKeys{read_secret_key_file(args.key_file)};
  options.allow_list = args.allow_file;
  (void)read_allow_list(args.allow_file);  // a bad list is refused before anything is bound
}

void add_client_security_options(CLI::App* cmd, ClientSecurityArgs& args) {
  cmd->add_option("--key", args.key_file,
                  "CURVE: this worker's secret key file (NAME.key of gripfarm keygen NAME); "
                  "needs --server-key")
      ->check(CLI::ExistingFile);
  cmd->add_option("--server-key", args.server_key_file,
                  "CURVE: the coordinator's public key file (its NAME.pub), pinned")
      ->check(CLI::ExistingFile);
}

std::optional<CurveClientKeys> client_keys_of(const ClientSecurityArgs& args) {
  if (args.key_file.empty() != args.server_key_file.empty()) {
    throw CurveKeyError(args.key_file.empty()
                            ? "--server-key needs --key FILE: this worker's own key pair"
                            : "--key needs --server-key FILE: the coordinator's public key");
  }
  if (args.key_file.empty()) return std::nullopt;
  return CurveClientKeys{read_secret_key_file(args.key_file),
                         read_public_key_file(args.server_key_file)};
}

void register_keygen_command(CLI::App& app, int& exit_code) {
  struct Args {
    std::string name;
    std::string out_dir;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "keygen", "Make a CURVE key pair: NAME.key (secret, mode 0600) and NAME.pub (public)");
  cmd->add_option("NAME", args->name, "Key name, e.g. coordinator or the worker's host name")
      ->required();
  cmd->add_option("--out", args->out_dir, "Directory for the files (default: the current one)")
      ->check(CLI::ExistingDirectory);
  cmd->callback([args, &exit_code] {
    if (args->name.empty() || args->name.find('/') != std::string::npos)
      throw CurveKeyError("keygen NAME \"" + args->name +
                          "\": a plain name (use --out DIR for the directory)");
    const std::string base =
        (args->out_dir.empty() ? std::string() : args->out_dir + "/") + args->name;
    const CurveKeyPair keys = generate_key_pair();
    write_key_files(base, keys);
    std::cerr << "gripfarm keygen: wrote " << base << ".key (secret, keep it on this machine) and "
              << base << ".pub (public: give it to the other side)\n";
    std::cout << keys.public_key << "\n";
    exit_code = 0;
  });
}

}  // namespace gripfarm::cli
