#include "common/curve_keys.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>

#include <zmq.hpp>

#include "common/json_limits.hpp"

namespace gripfarm {

namespace {

constexpr std::size_t kZ85KeyLength = 40;

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return "";
  const auto end = s.find_last_not_of(" \t\r");
  return s.substr(begin, end - begin + 1);
}

std::vector<std::string> read_lines(const std::string& path, const char* what) {
  std::string text;
  try {
    text = read_capped_file(path, kMaxSmallFileBytes, what);
  } catch (const FileLimitError& e) {
    throw CurveKeyError(e.what());
  }
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

/// `name = "value"` (zcert/ZPL, quotes optional) -> value, if the trimmed line names `name`.
bool zpl_value(const std::string& line, const std::string& name, std::string& value) {
  if (line.rfind(name, 0) != 0) return false;
  std::string rest = trim(line.substr(name.size()));
  if (rest.empty() || rest[0] != '=') return false;
  rest = trim(rest.substr(1));
  if (rest.size() >= 2 && rest.front() == '"' && rest.back() == '"')
    rest = rest.substr(1, rest.size() - 2);
  value = rest;
  return true;
}

std::string key_problem(const std::string& key) {
  return key.size() != kZ85KeyLength
             ? "is " + std::to_string(key.size()) + " characters long, a Z85 key has 40"
             : "is not valid Z85";
}

/// Reads the zcert fields of a key file; "" for a field that is not there.
void read_zcert(const std::string& path, std::string& public_key, std::string& secret_key) {
  const std::vector<std::string> lines = read_lines(path, "the key file");
  std::vector<std::string> bare;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string line = trim(lines[i]);
    if (line.empty()) continue;
    std::string value;
    const std::string where = path + ":" + std::to_string(i + 1) + ": ";
    if (zpl_value(line, "public-key", value)) {
      if (!is_z85_key(value)) throw CurveKeyError(where + "public-key " + key_problem(value));
      public_key = value;
    } else if (zpl_value(line, "secret-key", value)) {
      if (!is_z85_key(value)) throw CurveKeyError(where + "secret-key " + key_problem(value));
      secret_key = value;
    } else if (is_z85_key(line)) {
      bare.push_back(line);
    }
  }
  // A file holding just the key (e.g. `gripfarm keygen`'s stdout saved).
  if (public_key.empty() && secret_key.empty() && bare.size() == 1 && is_z85_key(bare[0]))
    public_key = bare[0];
}

std::string key_file_text(const CurveKeyPair& keys, bool with_secret) {
  char date[64] = "";
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M:%S UTC", &tm);
  std::ostringstream out;
  out << "#   ****  Generated on " << date << " by gripfarm keygen  ****\n";
  if (with_secret) {
    out << "#   ZeroMQ CURVE **Secret** Certificate\n"
        << "#   DO NOT PROVIDE THIS FILE TO OTHER USERS nor change its permissions.\n";
  } else {
    out << "#   ZeroMQ CURVE Public Certificate\n"
        << "#   Give this file (or the key below) to the other side; for a coordinator's\n"
        << "#   allow-list, append it: cat NAME.pub >> workers.allow\n";
  }
  out << "\nmetadata\ncurve\n    public-key = \"" << keys.public_key << "\"\n";
  if (with_secret) out << "    secret-key = \"" << keys.secret_key << "\"\n";
  return out.str();
}

void write_new_file(const std::string& path, const std::string& text, mode_t mode) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) {
    const int err = errno;
    throw CurveKeyError(path + ": cannot create (" + std::strerror(err) + ")" +
                        (err == EEXIST ? "; remove it first or choose another name" : ""));
  }
  bool ok = ::fchmod(fd, mode) == 0;  // whatever the umask
  std::size_t done = 0;
  while (ok && done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    ok = n > 0;
    if (ok) done += static_cast<std::size_t>(n);
  }
  ok = ::fsync(fd) == 0 && ok;
  ok = ::close(fd) == 0 && ok;
  if (!ok) throw CurveKeyError(path + ": cannot write (" + std::strerror(errno) + ")");
}

/// Host part of tcp://HOST:PORT ("" when there is none).
std::string tcp_host(const std::string& endpoint) {
  std::string rest = endpoint.substr(6);
  if (const auto semi = rest.find(';'); semi != std::string::npos) rest = rest.substr(semi + 1);
  if (!rest.empty() && rest[0] == '[') {
    const auto close = rest.find(']');
    return close == std::string::npos ? rest : rest.substr(1, close - 1);
  }
  const auto colon = rest.rfind(':');
  return colon == std::string::npos ? rest : rest.substr(0, colon);
}

bool is_ipv4_loopback(const std::string& host) {
  unsigned a = 0, b = 0, c = 0, d = 0;
  char tail = 0;
  if (std::sscanf(host.c_str(), "%u.%u.%u.%u%c", &a, &b, &c, &d, &tail) != 4) return false;
  return a == 127 && b <= 255 && c <= 255 && d <= 255;
}

}  // namespace

bool curve_available() { return zmq_has("curve") != 0; }

bool is_z85_key(const std::string& key) {
  if (key.size() != kZ85KeyLength) return false;
  std::array<std::uint8_t, 32> binary{};
  return zmq_z85_decode(binary.data(), key.c_str()) != nullptr;
}

std::string short_key_id(const std::string& z85_key) { return z85_key.substr(0, 8); }

std::string z85_of_binary_key(const void* data, std::size_t size) {
  if (size != 32) return "(not a 32-byte key)";
  std::array<char, kZ85KeyLength + 1> text{};
  zmq_z85_encode(text.data(), static_cast<const std::uint8_t*>(data), size);
  return text.data();
}

CurveKeyPair generate_key_pair() {
  if (!curve_available())
    throw CurveKeyError("this libzmq was built without CURVE (libsodium); cannot make keys");
  std::array<char, kZ85KeyLength + 1> pub{}, sec{};
  if (zmq_curve_keypair(pub.data(), sec.data()) != 0)
    throw CurveKeyError(std::string("zmq_curve_keypair: ") + zmq_strerror(zmq_errno()));
  return {pub.data(), sec.data()};
}

void write_key_files(const std::string& base, const CurveKeyPair& keys) {
  if (!is_z85_key(keys.public_key) || !is_z85_key(keys.secret_key))
    throw CurveKeyError("write_key_files: not a Z85 key pair");
  const std::string secret = base + ".key", pub = base + ".pub";
  struct stat st {};
  if (::stat(pub.c_str(), &st) == 0)
    throw CurveKeyError(pub + ": exists already; remove it first or choose another name");
  write_new_file(secret, key_file_text(keys, true), 0600);
  write_new_file(pub, key_file_text(keys, false), 0644);
}

CurveKeyPair read_secret_key_file(const std::string& path) {
  CurveKeyPair keys;
  read_zcert(path, keys.public_key, keys.secret_key);
  if (keys.secret_key.empty()) {
    throw CurveKeyError(path + ": no secret-key line; --key takes the NAME.key file that " +
                        "`gripfarm keygen NAME` wrote (NAME.pub is the public half)");
  }
  if (!curve_available())
    throw CurveKeyError(path + ": this libzmq was built without CURVE (libsodium)");
  std::array<char, kZ85KeyLength + 1> derived{};
  if (zmq_curve_public(derived.data(), keys.secret_key.c_str()) != 0)
    throw CurveKeyError(path + ": secret-key is not a CURVE key");
  if (keys.public_key.empty()) keys.public_key = derived.data();
  if (keys.public_key != derived.data())
    throw CurveKeyError(path + ": public-key does not belong to secret-key");
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 0077) != 0) {
    throw CurveKeyError(path + ": open to its group or others (mode " +
                        [&] {
                          char mode[8];
                          std::snprintf(mode, sizeof mode, "%04o",
                                        static_cast<unsigned>(st.st_mode & 07777));
                          return std::string(mode);
                        }() +
                        "); a secret key must be private: chmod 600 " + path +
                        " and chown it to the user gripfarm runs as (for the systemd units: "
                        "gripfarm)");
  }
  return keys;
}

std::string read_public_key_file(const std::string& path) {
  std::string public_key, secret_key;
  read_zcert(path, public_key, secret_key);
  if (public_key.empty())
    throw CurveKeyError(path +
                        ": no public-key line (expected a NAME.pub file of gripfarm keygen)");
  return public_key;
}

std::vector<std::string> read_allow_list(const std::string& path) {
  const std::vector<std::string> lines = read_lines(path, "the allow-list");
  std::vector<std::string> keys;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string line = trim(lines[i]);
    if (line.empty() || line == "metadata" || line == "curve") continue;
    const std::string where = path + ":" + std::to_string(i + 1) + ": ";
    std::string value;
    if (zpl_value(line, "public-key", value)) {  // `cat NAME.pub >> allow-list` works
      if (!is_z85_key(value)) throw CurveKeyError(where + "public-key " + key_problem(value));
      keys.push_back(value);
      continue;
    }
    const std::string token = line.substr(0, line.find_first_of(" \t"));
    if (is_z85_key(token)) {
      keys.push_back(token);  // the rest of the line names the key
      continue;
    }
    if (line[0] == '#') continue;
    if (zpl_value(line, "secret-key", value)) {
      throw CurveKeyError(where +
                          "a secret key: an allow-list holds public keys only (NAME.pub); "
                          "this secret is no longer secret, make a new pair");
    }
    throw CurveKeyError(where +
                        "expected a Z85 public key (40 characters), a `public-key = "
                        "\"...\"` line or a # comment; \"" +
                        token + "\" " + key_problem(token));
  }
  return keys;
}

bool is_loopback_endpoint(const std::string& endpoint) {
  if (endpoint.rfind("ipc://", 0) == 0 || endpoint.rfind("inproc://", 0) == 0) return true;
  if (endpoint.rfind("tcp://", 0) != 0) return false;
  const std::string host = tcp_host(endpoint);
  return host == "localhost" || host == "::1" || is_ipv4_loopback(host);
}

bool is_ipv6_endpoint(const std::string& endpoint) {
  return endpoint.rfind("tcp://", 0) == 0 && tcp_host(endpoint).find(':') != std::string::npos;
}

std::string bindable_endpoint(const std::string& endpoint) {
  if (endpoint.rfind("tcp://", 0) != 0 || tcp_host(endpoint) != "localhost") return endpoint;
  const std::string rest = endpoint.substr(6);
  if (rest.find(';') != std::string::npos) return endpoint;  // a source;destination pair
  return "tcp://127.0.0.1" + rest.substr(std::string_view("localhost").size());
}

std::string check_bind_security(const std::string& endpoint, bool keyed, bool insecure) {
  if (keyed || is_loopback_endpoint(endpoint)) return "";
  if (!insecure) {
    throw CurveKeyError(
        "--bind " + endpoint +
        ": other machines can reach this endpoint, and without CURVE keys anyone who reaches it "
        "can join, read every job and forge results. Make keys: `gripfarm keygen coordinator` "
        "on this machine and `gripfarm keygen NAME` on each worker machine, collect the workers' "
        "NAME.pub files in an allow-list (cat *.pub > workers.allow), then pass --key "
        "coordinator.key --allow workers.allow here and --key NAME.key --server-key "
        "coordinator.pub to each worker (docs/security.md). Or bind a loopback endpoint "
        "(tcp://127.0.0.1:PORT, ipc://PATH), or pass --insecure to run unauthenticated anyway");
  }
  return "WARNING: --insecure: " + endpoint +
         " is bound without CURVE: anyone who reaches it can join the farm, read every job and "
         "send forged results (only the plausibility rule stands in the way; docs/security.md)";
}

void apply_server_security(zmq::socket_t& socket, const CurveServerKeys& keys) {
  if (!curve_available()) throw CurveKeyError("this libzmq was built without CURVE (libsodium)");
  socket.set(zmq::sockopt::curve_server, 1);
  socket.set(zmq::sockopt::curve_secretkey, keys.own.secret_key);
  socket.set(zmq::sockopt::zap_domain, "gripfarm");
}

void apply_client_security(zmq::socket_t& socket, const CurveClientKeys& keys) {
  if (!curve_available()) throw CurveKeyError("this libzmq was built without CURVE (libsodium)");
  socket.set(zmq::sockopt::curve_serverkey, keys.server_public_key);
  socket.set(zmq::sockopt::curve_publickey, keys.own.public_key);
  socket.set(zmq::sockopt::curve_secretkey, keys.own.secret_key);
}

}  // namespace gripfarm
