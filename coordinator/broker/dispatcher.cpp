#include "coordinator/broker/dispatcher.hpp"

#include <algorithm>

namespace gripfarm {

std::size_t job_entry_bytes(std::string_view genes_json) {
  return genes_json.size() + std::string_view(R"({"job_id":,"genes":},)").size() + 16;
}

void Dispatcher::observe_evaluation(double wall_time_s) {
  eval_time_s_ = eval_time_s_ < 0 ? wall_time_s : 0.9 * eval_time_s_ + 0.1 * wall_time_s;
}

int Dispatcher::auto_batch() const {
  if (eval_time_s_ < 0) return 1;
  // Aim for about 2 ms of work per message, so messaging cost vanishes for quick objectives.
  return static_cast<int>(std::clamp(0.002 / std::max(eval_time_s_, 1e-7), 1.0, 512.0));
}

std::size_t Dispatcher::limit_of(const WorkerState& w) const {
  const std::size_t per_message = static_cast<std::size_t>(std::max(policy_.batch_size, auto_batch()));
  // Quick evaluations: two messages in flight per slot, so a worker never waits for the next.
  return static_cast<std::size_t>(w.slots) * per_message * (quick_evaluations() ? 2 : 1);
}

std::size_t Dispatcher::total_capacity(const WorkerPool& pool) const {
  // limit_of() is linear in the slots: the usable workers' slots times one slot's limit.
  const std::size_t slots = pool.usable(false).slots + pool.usable(true).slots;
  const std::size_t per_message = static_cast<std::size_t>(std::max(policy_.batch_size, auto_batch()));
  return slots * per_message * (quick_evaluations() ? 2 : 1);
}

bool Dispatcher::someone_else_can_take(const WorkerPool& pool, const JobState& job,
                                       const std::string& identity) {
  for (const auto& [id, w] : pool.all()) {
    if (id != identity && !w.disabled && !job.lease.excluded.contains(id)) return true;
  }
  return false;
}

void Dispatcher::dispatch(WorkerPool& pool, JobTable& table, Clock::time_point now,
                          const Deliver& deliver) {
  if (table.queue_empty() || pool.empty()) return;
  // Workers dropped for unanswered deadlines before get jobs only when no other worker can.
  const bool last_resort = pool.usable(false).workers == 0;
  // Fair shares count the slots there when dispatch began, and what was sent since.
  const std::size_t total_slots = pool.usable(last_resort).slots;
  std::size_t in_flight = pool.usable(last_resort).in_flight;
  if (total_slots == 0) return;
  // Served in ready order, one message each, back of the queue while room is left: each call
  // costs what it hands out, not the number of workers.
  std::vector<WorkerState*>& stalled = stalled_;  // got nothing now: ready again afterwards
  stalled.clear();
  while (!table.queue_empty()) {
    WorkerState* w = pool.next_ready(last_resort);
    if (w == nullptr) break;
    if (w->disabled) continue;
    const std::size_t limit = limit_of(*w);
    // Full: ready again once one of its jobs is released (an answer, a deadline).
    if (w->in_flight.size() >= limit) continue;
    const std::size_t outstanding = table.queue_size() + in_flight;
    const std::size_t fair_total =
        (outstanding * static_cast<std::size_t>(w->slots) + total_slots - 1) / total_slots;
    const std::size_t fair = fair_total > w->in_flight.size() ? fair_total - w->in_flight.size() : 1;
    const std::size_t free = limit - w->in_flight.size();
    // Quick evaluations: one auto batch (about 2 ms of work) per slot in one message, half
    // the worker's room, so it holds a second message's worth while it works on the first.
    // Slow ones: one job per free slot, all in one message (the worker starts each on its own
    // idle child). Either way one message where one job a message would take many.
    const std::size_t per_message =
        quick_evaluations() ? static_cast<std::size_t>(auto_batch()) * static_cast<std::size_t>(w->slots)
                            : free;
    std::size_t count = std::min(per_message, fair);
    count = std::max(count, static_cast<std::size_t>(policy_.batch_size));
    count = std::min(count, free);
    const std::vector<JobState*>& jobs =
        plan_message(pool, *w, table, std::max<std::size_t>(count, 1), now);
    if (jobs.empty()) {
      stalled.push_back(w);
      continue;
    }
    if (!deliver(*w, jobs)) continue;  // w is gone
    in_flight += jobs.size();
    if (w->in_flight.size() < limit) pool.make_ready(*w);
  }
  for (WorkerState* w : stalled) pool.make_ready(*w);
}

const std::vector<JobState*>& Dispatcher::plan_message(WorkerPool& pool, WorkerState& w,
                                                       JobTable& table, std::size_t count,
                                                       Clock::time_point now) {
  std::vector<JobState*>& jobs = planned_;
  std::vector<JobState*>& kept = kept_;  // jobs that crashed on w wait for another worker
  jobs.clear();
  kept.clear();
  // Exact size of the message so far: it must fit max_message_bytes with the scenario in it.
  std::size_t bytes = policy_.jobs_header_bytes + (w.knows_scenario ? 0 : policy_.scenario_bytes);
  const auto deadline_step = std::chrono::duration<double>(policy_.timeout_s);
  while (jobs.size() < count) {
    JobState* job = table.take();
    if (job == nullptr) break;
    // A held answer waits for a worker that has not answered it (docs/security.md).
    if ((job->lease.excluded.contains(w.identity) && someone_else_can_take(pool, *job, w.identity)) ||
        (!job->lease.held.empty() && (job->lease.excluded.contains(w.identity) || answered_by(*job, w)))) {
      kept.push_back(job);
      continue;
    }
    const std::size_t entry = job_entry_bytes(job->genes_json);
    if (!jobs.empty() && bytes + entry > policy_.max_message_bytes) {
      table.put_back(*job);
      break;
    }
    bytes += entry;
    const std::size_t ahead = w.in_flight.size() / static_cast<std::size_t>(w.slots);
    job->lease.deadline = now + std::chrono::duration_cast<Clock::duration>(
                                    deadline_step * static_cast<double>(ahead + 1) +
                                    std::chrono::duration<double>(policy_.deadline_slack_s));
    pool.lease(w, *job);
    ++job->dispatches;
    jobs.push_back(job);
  }
  for (auto it = kept.rbegin(); it != kept.rend(); ++it) table.put_back(**it);
  return jobs;
}

Dispatcher::Expiries Dispatcher::expire(WorkerPool& pool, JobTable& table,
                                        Clock::time_point now) const {
  std::vector<std::uint64_t> late;
  for (const auto& [id, w] : pool.all()) {
    for (std::uint64_t job_id : w.in_flight) {
      if (table.at(job_id).lease.deadline < now) late.push_back(job_id);
    }
  }
  std::sort(late.rbegin(), late.rend());
  Expiries out;
  for (std::uint64_t job_id : late) {
    JobState& job = table.at(job_id);
    WorkerState& w = pool.at(job.lease.holder);
    pool.release(job);
    job.lease.excluded.insert(w.identity);
    if (++w.missed_deadlines == policy_.drop_after_deadlines) out.to_drop.push_back(w.identity);
    const bool lost = ++job.lease.requeues > policy_.max_requeues;
    out.jobs.push_back(Expired{job_id, w.name, lost});
    if (!lost) table.enqueue(job, /*front=*/true);
  }
  return out;
}

}  // namespace gripfarm
