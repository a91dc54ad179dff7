#include "coordinator/broker/fd_budget.hpp"

#include <dirent.h>
#include <sys/resource.h>

#include <algorithm>

namespace gripfarm {

namespace {

std::size_t open_descriptors() {
  DIR* dir = ::opendir("/proc/self/fd");
  if (dir == nullptr) return 0;
  std::size_t n = 0;
  while (const dirent* e = ::readdir(dir))
    if (e->d_name[0] != '.') ++n;
  ::closedir(dir);
  return n - 1;  // the directory's own descriptor
}

}  // namespace

std::size_t FdBudget::connections() const {
  const std::size_t used = in_use + reserve;
  return limit > used ? limit - used : 1;
}

FdBudget raise_fd_limit(std::size_t reserve) {
  rlimit lim{};
  if (::getrlimit(RLIMIT_NOFILE, &lim) == 0 && lim.rlim_cur < lim.rlim_max) {
    rlimit raised = lim;
    raised.rlim_cur = lim.rlim_max;
    if (::setrlimit(RLIMIT_NOFILE, &raised) == 0) lim = raised;
  }
  FdBudget b;
  // RLIM_INFINITY is not a descriptor count; select() code aside, a million is beyond any need.
  b.limit = lim.rlim_cur == RLIM_INFINITY ? std::size_t{1} << 20
                                          : static_cast<std::size_t>(lim.rlim_cur);
  b.in_use = open_descriptors();
  b.reserve = std::max(reserve, b.limit / 8);
  return b;
}

}  // namespace gripfarm
