#pragma once
// Who is refused for the rest of the run (docs/security.md): CURVE keys caught forging, and
// connections banned (forgers, revoked keys), each with the reason they are told; and the
// refusals counted for the give-up rule (docs/farm.md). A connection is the name the ZAP handler
// gave it (Incoming::connection), never the routing id, which the peer may choose.

#include <map>
#include <string>

namespace gripfarm {

class Bans {
 public:
  /// Refuses `key` at every later hello (the connection's ban is separate: ban_connection()).
  void ban_key(const std::string& key, const std::string& reason) { keys_.emplace(key, reason); }
  void ban_connection(const std::string& connection, const std::string& reason) {
    if (!connection.empty()) connections_.emplace(connection, reason);
  }
  /// Why `key` is refused, nullptr if it is not ("" is never banned).
  const std::string* key_ban(const std::string& key) const { return find(keys_, key); }
  const std::string* connection_ban(const std::string& connection) const {
    return find(connections_, connection);
  }

  void count_refusal() { ++refusals_; }
  long long refusals() const { return refusals_; }

 private:
  static const std::string* find(const std::map<std::string, std::string>& in,
                                 const std::string& key) {
    if (key.empty()) return nullptr;
    const auto it = in.find(key);
    return it == in.end() ? nullptr : &it->second;
  }

  std::map<std::string, std::string> keys_, connections_;
  long long refusals_{0};  ///< refusals and bans this session
};

}  // namespace gripfarm
