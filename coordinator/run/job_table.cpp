#include "coordinator/run/job_table.hpp"

#include <utility>

namespace gripfarm {

JobState* JobTable::find(std::uint64_t id) {
  const auto it = jobs_.find(id);
  return it == jobs_.end() ? nullptr : &it->second;
}

std::optional<std::uint64_t> JobTable::active(const GeneKey& key) const {
  const auto it = active_by_key_.find(key);
  if (it == active_by_key_.end()) return std::nullopt;
  return it->second;
}

JobState& JobTable::create(GeneKey key, std::vector<double> genes, std::string genes_json,
                           int crash_attempts, std::uint64_t waiter) {
  const std::uint64_t id = next_id_++;
  JobState& job = jobs_.try_emplace(id).first->second;
  job.id = id;
  job.key = std::move(key);
  job.genes = std::move(genes);
  job.genes_json = std::move(genes_json);
  job.crash_attempts = crash_attempts;
  job.dispatches = crash_attempts;
  job.waiters.push_back(waiter);
  active_by_key_.emplace(std::string_view(job.key), id);
  enqueue(job, /*front=*/false);
  return job;
}

void JobTable::enqueue(JobState& job, bool front) {
  if (job.done || job.queued || !job.lease.holder.empty()) return;
  job.queued = true;
  if (front) {
    queue_.push_front(job.id);
  } else {
    queue_.push_back(job.id);
  }
}

JobState* JobTable::take() {
  while (!queue_.empty()) {
    const std::uint64_t id = queue_.front();
    queue_.pop_front();
    JobState* job = find(id);
    if (job == nullptr) continue;  // finished and forgotten
    job->queued = false;
    if (job->done || !job->lease.holder.empty()) continue;
    return job;
  }
  return nullptr;
}

void JobTable::put_back(JobState& job) {
  queue_.push_front(job.id);
  job.queued = true;
}

std::vector<std::uint64_t> JobTable::finish(JobState& job) {
  job.done = true;
  finished_.push_back(job.id);
  active_by_key_.erase(std::string_view(job.key));
  return std::exchange(job.waiters, {});
}

void JobTable::forget_finished() {
  for (std::uint64_t id : finished_) {
    jobs_.erase(id);
    recently_finished_.push_back(id);
    recently_finished_set_.insert(id);
    if (recently_finished_.size() > kRememberedFinished) {
      recently_finished_set_.erase(recently_finished_.front());
      recently_finished_.pop_front();
    }
  }
  finished_.clear();
}

}  // namespace gripfarm
