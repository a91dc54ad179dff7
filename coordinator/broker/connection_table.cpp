#include "coordinator/broker/connection_table.hpp"

namespace gripfarm {

ConnectionTable::Verdict ConnectionTable::accepted(int fd, const std::string& address) {
  closed(fd);  // a descriptor number reused before its close was reported
  by_fd_.emplace(fd, address);
  const std::size_t from_address = address.empty() ? 0 : ++by_address_[address];
  if (limits_.total > 0 && by_fd_.size() > limits_.total) return Verdict::too_many_in_all;
  if (limits_.per_address > 0 && from_address > limits_.per_address)
    return Verdict::too_many_from_address;
  return Verdict::admitted;
}

void ConnectionTable::closed(int fd) {
  const auto it = by_fd_.find(fd);
  if (it == by_fd_.end()) return;
  if (!it->second.empty()) {
    const auto a = by_address_.find(it->second);
    if (a != by_address_.end() && --a->second == 0) by_address_.erase(a);
  }
  by_fd_.erase(it);
}

std::size_t ConnectionTable::from(const std::string& address) const {
  const auto it = by_address_.find(address);
  return it == by_address_.end() ? 0 : it->second;
}

}  // namespace gripfarm
