#pragma once
// The coordinator's TCP connections by source address, before and after authentication
// (docs/security.md, "Before authentication"): each accepted file descriptor is counted against
// its address and against the descriptors the process may use; one over either limit is refused
// at once, usually before it has sent a byte. Bookkeeping only: the ZAP handler's thread feeds it from
// the socket monitor's accepted / disconnected events and shuts refused descriptors down.

#include <cstddef>
#include <map>
#include <string>

namespace gripfarm {

struct ConnectionLimits {
  std::size_t per_address{8};  ///< connections one source address may hold; 0: no limit
  std::size_t total{0};        ///< connections the file descriptors allow; 0: no limit
};

class ConnectionTable {
 public:
  explicit ConnectionTable(ConnectionLimits limits) : limits_(limits) {}

  enum class Verdict { admitted, too_many_from_address, too_many_in_all };
  /// Counts descriptor `fd` from `address` ("" for a non-IP peer, e.g. ipc: not limited per
  /// address). A refused one is counted too: it holds its descriptor until libzmq closes it.
  Verdict accepted(int fd, const std::string& address);
  /// Descriptor `fd` was closed (unknown ones are ignored).
  void closed(int fd);

  std::size_t open() const { return by_fd_.size(); }
  std::size_t from(const std::string& address) const;
  const ConnectionLimits& limits() const { return limits_; }

 private:
  ConnectionLimits limits_;
  std::map<int, std::string> by_fd_;
  std::map<std::string, std::size_t> by_address_;
};

}  // namespace gripfarm
