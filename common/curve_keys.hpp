#pragma once
// CURVE keys for the farm's TCP endpoints (docs/security.md): key files in czmq's zcert text
// layout (Z85, `NAME.key` with both keys, mode 0600; `NAME.pub` with the public key only),
// allow-lists of worker public keys, the rule for which endpoints need keys, and the socket
// set-up for both ends. The only part of common/ that links ZeroMQ (library gripfarm_curve).

#include <stdexcept>
#include <string>
#include <vector>

namespace zmq {
class socket_t;  // <zmq.hpp>: only the two set-up functions below take a socket
}

namespace gripfarm {

/// A key file, allow-list or endpoint that cannot be used; the message names the file (and line)
/// and the problem. The CLI exits 2 with it.
class CurveKeyError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A key pair as two 40-character Z85 strings.
struct CurveKeyPair {
  std::string public_key;
  std::string secret_key;
};

/// What a CURVE server (the coordinator) needs: its own key pair. ZAP (coordinator/
/// zap_authenticator.hpp) decides which clients get in.
struct CurveServerKeys {
  CurveKeyPair own;
};

/// What a CURVE client (a worker, `gripfarm status`) needs: its key pair and the server's public
/// key, pinned.
struct CurveClientKeys {
  CurveKeyPair own;
  std::string server_public_key;
};

/// True when this libzmq was built with CURVE (libsodium); Debian 12's is.
bool curve_available();

/// A fresh key pair (zmq_curve_keypair). Throws CurveKeyError when CURVE is unavailable.
CurveKeyPair generate_key_pair();

/// Writes `base`.key (public and secret key, mode 0600) and `base`.pub (public key, 0644).
/// Refuses to overwrite either file. Throws CurveKeyError naming the file.
void write_key_files(const std::string& base, const CurveKeyPair& keys);

/// Reads a secret key file (`NAME.key`): both keys, checked to belong together.
CurveKeyPair read_secret_key_file(const std::string& path);

/// Reads a public key from a `NAME.pub` or `NAME.key` file, or from a file holding just the
/// 40-character Z85 key.
std::string read_public_key_file(const std::string& path);

/// An allow-list: one Z85 public key per line, optionally followed by whitespace and a name;
/// blank lines and lines starting with '#' are ignored. Throws CurveKeyError naming the line.
std::vector<std::string> read_allow_list(const std::string& path);

/// True when `key` is 40 characters of valid Z85 (a 32-byte key).
bool is_z85_key(const std::string& key);

/// The first 8 characters of a Z85 key, for logs.
std::string short_key_id(const std::string& z85_key);

/// Z85 text of a 32-byte binary key (as ZAP hands it over).
std::string z85_of_binary_key(const void* data, std::size_t size);

/// True for endpoints only this machine can reach: ipc://, inproc://, tcp:// on 127.0.0.0/8,
/// ::1 or localhost. Everything else (tcp://*, 0.0.0.0, an interface, another address) is not.
bool is_loopback_endpoint(const std::string& endpoint);

/// True for a tcp:// endpoint whose host is an IPv6 address (`tcp://[::1]:5555`): the socket
/// needs ZMQ_IPV6 for it.
bool is_ipv6_endpoint(const std::string& endpoint);

/// `endpoint` as libzmq can bind it: `tcp://localhost:PORT` becomes `tcp://127.0.0.1:PORT`
/// (libzmq resolves no host names when binding: "No such device"); anything else unchanged.
std::string bindable_endpoint(const std::string& endpoint);

/// The bind rule: a non-loopback endpoint needs keys unless `insecure`. Throws CurveKeyError
/// (saying how to make keys) when refused; returns a warning to print ("" if none).
std::string check_bind_security(const std::string& endpoint, bool keyed, bool insecure);

/// Makes `socket` a CURVE server with the ZAP domain "gripfarm". Call before bind().
void apply_server_security(zmq::socket_t& socket, const CurveServerKeys& keys);

/// Makes `socket` a CURVE client that talks only to the pinned server key. Call before connect().
void apply_client_security(zmq::socket_t& socket, const CurveClientKeys& keys);

}  // namespace gripfarm
