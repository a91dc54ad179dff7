#include "coordinator/broker/worker_pool.hpp"

#include <algorithm>
#include <cstdio>

namespace gripfarm {

bool answered_by(const JobState& job, const WorkerState& w) {
  return std::any_of(job.lease.held.begin(), job.lease.held.end(),
                     [&](const JobLease::HeldAnswer& h) {
                       return h.identity == w.identity || h.name == w.name ||
                              (!w.key.empty() && h.key == w.key);
                     });
}

std::string printable_identity(const std::string& identity) {
  std::string out;
  for (unsigned char c : identity) {
    char b[3];
    std::snprintf(b, sizeof b, "%02x", c);
    out += b;
  }
  return out;
}

WorkerState* WorkerPool::find(const std::string& identity) {
  const auto it = workers_.find(identity);
  return it == workers_.end() ? nullptr : &it->second;
}

const WorkerState* WorkerPool::find(const std::string& identity) const {
  const auto it = workers_.find(identity);
  return it == workers_.end() ? nullptr : &it->second;
}

std::string WorkerPool::name_of(const std::string& identity) const {
  const WorkerState* w = find(identity);
  return w == nullptr ? "unknown peer " + printable_identity(identity) : w->name;
}

bool WorkerPool::any_usable() const {
  return std::any_of(workers_.begin(), workers_.end(),
                     [](const auto& e) { return !e.second.disabled; });
}

WorkerState& WorkerPool::join(const std::string& identity, const HelloMsg& hello, int version,
                              MemberRecord member, Clock::time_point now) {
  WorkerState w;
  w.identity = identity;
  w.name = hello.host + ":" + std::to_string(hello.pid);
  w.slots = hello.slots;
  w.protocol = version;
  w.incarnation = ++incarnations_;
  w.last_resort = dropped_names_.contains(w.name);
  w.last_heard = now;
  char id[24];  // "w" + the n-th hello (snprintf: GCC 12 misreads "w" + to_string here)
  std::snprintf(id, sizeof id, "w%llu", static_cast<unsigned long long>(w.incarnation));
  member.id = id;
  member.name = w.name;
  w.member = std::move(member);
  log_->join(w.member);
  WorkerState& joined = workers_.emplace(identity, std::move(w)).first->second;
  Usable& usable = usable_[joined.last_resort ? 1 : 0];
  ++usable.workers;
  usable.slots += static_cast<std::size_t>(joined.slots);
  joined.ready = true;  // a new worker is served first
  ready_[joined.last_resort ? 1 : 0].push_front(&joined);
  return joined;
}

std::vector<std::uint64_t> WorkerPool::leave(const std::string& identity, const char* reason,
                                             const std::string& detail) {
  const auto it = workers_.find(identity);
  if (it == workers_.end()) return {};
  MemberRecord& m = it->second.member;
  m.left_reason = reason;
  m.left_detail = detail;
  m.left_unix = unix_seconds_now();
  log_->leave(m);
  departed_.push_back(m);
  if (departed_.size() > 256) departed_.pop_front();
  std::vector<std::uint64_t> held(it->second.in_flight.begin(), it->second.in_flight.end());
  std::sort(held.rbegin(), held.rend());
  disable(it->second);  // out of the ready queue and the sums
  workers_.erase(it);
  return held;
}

WorkerState* WorkerPool::next_ready(bool last_resort) {
  std::deque<WorkerState*>& queue = ready_[last_resort ? 1 : 0];
  if (queue.empty()) return nullptr;
  WorkerState* w = queue.front();
  queue.pop_front();
  w->ready = false;
  return w;
}

void WorkerPool::make_ready(WorkerState& w) {
  if (w.ready || w.disabled) return;
  w.ready = true;
  ready_[w.last_resort ? 1 : 0].push_back(&w);
}

void WorkerPool::unready(WorkerState& w) {
  if (!w.ready) return;
  std::deque<WorkerState*>& queue = ready_[w.last_resort ? 1 : 0];
  queue.erase(std::find(queue.begin(), queue.end(), &w));  // rare: a leave or a disable
  w.ready = false;
}

void WorkerPool::lease(WorkerState& w, JobState& job) {
  job.lease.holder = w.identity;
  job.lease.holder_incarnation = w.incarnation;
  job.lease.assignees.insert(w.identity);
  if (w.in_flight.insert(job.id).second && !w.disabled) ++usable_[w.last_resort ? 1 : 0].in_flight;
}

void WorkerPool::release(JobState& job) {
  if (job.lease.holder.empty()) return;
  if (WorkerState* w = find(job.lease.holder)) {
    if (w->in_flight.erase(job.id) > 0 && !w->disabled) {
      --usable_[w->last_resort ? 1 : 0].in_flight;
      make_ready(*w);
    }
  }
  job.lease.holder.clear();
  job.lease.holder_incarnation = 0;
}

void WorkerPool::disable(WorkerState& w) {
  if (w.disabled) return;
  unready(w);
  Usable& usable = usable_[w.last_resort ? 1 : 0];
  --usable.workers;
  usable.slots -= static_cast<std::size_t>(w.slots);
  usable.in_flight -= w.in_flight.size();
  w.disabled = true;
}

std::vector<MemberRecord> WorkerPool::connected() const {
  std::vector<MemberRecord> out;
  for (const auto& [id, w] : workers_) {
    out.push_back(w.member);
    out.back().in_flight = w.in_flight.size();
  }
  std::sort(out.begin(), out.end(), [](const MemberRecord& a, const MemberRecord& b) {
    return a.joined_unix < b.joined_unix;
  });
  return out;
}

WorkerPool::Silence WorkerPool::silence(Clock::time_point now, std::chrono::milliseconds heartbeat,
                                        int liveness) const {
  Silence s;
  for (const auto& [id, w] : workers_) {
    if (now - w.last_heard > heartbeat * liveness) {
      s.dead.push_back(id);
    } else if (now - w.last_sent >= heartbeat) {
      s.idle.push_back(id);
    }
  }
  return s;
}

}  // namespace gripfarm
