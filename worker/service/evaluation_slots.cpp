#include "worker/service/evaluation_slots.hpp"

#include <algorithm>
#include <utility>

#include "common/penalties.hpp"
#include "worker/service/worker_log.hpp"

namespace gripfarm {

namespace {

/// The worker keeps at most this many scenario documents; a new one evicts another.
constexpr std::size_t kMaxKnownScenarios = 4;

}  // namespace

EvaluationSlots::EvaluationSlots(int slots, Send send_now)
    : send_now_(std::move(send_now)), slots_(static_cast<std::size_t>(slots)) {
  for (auto& s : slots_) s.child = std::make_unique<EvalChild>();
}

int EvaluationSlots::output_fd(std::size_t slot) const {
  return slots_[slot].child ? slots_[slot].child->output_fd() : -1;
}

std::chrono::milliseconds EvaluationSlots::next_timeout(std::chrono::milliseconds wait) const {
  const auto now = Clock::now();
  for (const auto& s : slots_) {
    if (s.running.empty()) continue;
    const auto deadline = s.current_started + limit_of(s.running.front());
    wait = std::min(wait, std::chrono::ceil<std::chrono::milliseconds>(
                              std::max(deadline - now, Clock::duration::zero())) +
                              std::chrono::milliseconds(1));
  }
  return std::max(wait, std::chrono::milliseconds(1));
}

const Scenario& EvaluationSlots::rules_of(const Task& task) const {
  // A task reaches a child only while its scenario is known, but a newer scenario may evict that
  // document while the child (which holds its own copy) still runs the task. Such a task is timed
  // and scored by the defaults of Scenario (timeout_s 10, penalties.timeout and .crashed 40), as
  // the worker always has, read from the struct so they cannot drift from it.
  static const Scenario kEvicted{};
  const auto it = scenarios_.find(task.scenario_hash);
  return it == scenarios_.end() ? kEvicted : it->second.scenario;
}

EvaluationSlots::Clock::duration EvaluationSlots::limit_of(const Task& task) const {
  return std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(rules_of(task).timeout_s));
}

void EvaluationSlots::accept(const JobsMsg& m) {
  std::vector<std::uint64_t> ids;
  for (const auto& job : m.jobs) ids.push_back(job.job_id);
  if (!scenarios_.contains(m.scenario_hash)) {
    if (!m.scenario) {
      send_now_(RejectMsg{ids, "unknown_scenario", "send the scenario for hash " + m.scenario_hash});
      return;
    }
    try {
      Scenario s = parse_scenario(*m.scenario);
      const std::string actual = scenario_hash(s);
      if (actual != m.scenario_hash) {
        send_now_(RejectMsg{ids, "bad_scenario",
                            "hash " + m.scenario_hash + " announced, document hashes to " + actual});
        return;
      }
      if (scenarios_.size() >= kMaxKnownScenarios) scenarios_.erase(scenarios_.begin());
      std::string text = s.source;
      scenarios_.emplace(m.scenario_hash, KnownScenario{std::move(s), std::move(text)});
    } catch (const std::exception& e) {
      send_now_(RejectMsg{ids, "bad_scenario", e.what()});
      return;
    }
  }
  for (const auto& job : m.jobs) queue_.push_back(Task{job.job_id, job.genes, m.scenario_hash});
}

void EvaluationSlots::feed() {
  for (auto& s : slots_) {
    if (queue_.empty()) return;
    if (!s.running.empty()) continue;
    if (!s.child) {
      try {
        s.child = std::make_unique<EvalChild>();
      } catch (const std::exception& e) {
        worker_log(std::string("cannot start evaluation child: ") + e.what());
        continue;
      }
    }
    const std::string hash = queue_.front().scenario_hash;
    const auto known = scenarios_.find(hash);
    if (known == scenarios_.end()) {  // evicted meanwhile: ask again
      send_now_(RejectMsg{{queue_.front().job_id}, "unknown_scenario", "evicted"});
      queue_.pop_front();
      continue;
    }
    if (s.child->scenario_hash() != hash) s.child->load_scenario(hash, known->second.text);
    const std::size_t share =
        std::max<std::size_t>(1, (queue_.size() + slots_.size() - 1) / slots_.size());
    std::vector<ChildTask> batch;
    std::size_t bytes = 0;
    const std::size_t limit = queue_.front().isolate ? 1 : share;
    while (!queue_.empty() && batch.size() < limit && queue_.front().scenario_hash == hash &&
           (batch.empty() || !queue_.front().isolate)) {
      ChildTask t{queue_.front().job_id, queue_.front().genes};
      bytes += EvalChild::encoded_size(t);
      if (!batch.empty() && bytes > EvalChild::kMaxPipeBytes) break;
      batch.push_back(std::move(t));
      s.running.push_back(std::move(queue_.front()));
      queue_.pop_front();
    }
    s.child->submit(batch);
    s.current_started = Clock::now();
  }
  top_up();
}

void EvaluationSlots::top_up() {
  for (auto& s : slots_) {
    if (queue_.empty()) return;
    // A child on its last task gets the next one in its pipe, so that it starts it the moment it
    // answers instead of after a round trip through this loop. Never beside a task that must run
    // alone, never for another scenario.
    if (s.running.size() != 1 || s.running.front().isolate || queue_.front().isolate ||
        !s.child || s.child->scenario_hash() != queue_.front().scenario_hash)
      continue;
    s.child->submit({ChildTask{queue_.front().job_id, queue_.front().genes}});
    s.running.push_back(std::move(queue_.front()));
    queue_.pop_front();
  }
}

void EvaluationSlots::add_penalty(const Task& t, Reason reason, double wall_s) {
  EvalResult r = penalty_for(rules_of(t), reason);
  r.wall_time_s = wall_s;
  outgoing_.push_back(JobResult{t.job_id, r});
}

void EvaluationSlots::collect(std::size_t slot) { collect(slots_[slot]); }

void EvaluationSlots::collect(Slot& s) {
  if (!s.child) return;
  std::vector<ChildOutput> outputs;
  const bool open = s.child->read_available(outputs);
  for (auto& o : outputs) {
    const auto it = std::find_if(s.running.begin(), s.running.end(),
                                 [&](const Task& t) { return t.job_id == o.job_id; });
    if (it == s.running.end()) continue;  // a task dropped on reconnect
    if (o.is_error) {
      rejects_.push_back(RejectMsg{{o.job_id}, "bad_job", o.error});
    } else {
      outgoing_.push_back(JobResult{o.job_id, std::move(o.result)});
    }
    s.running.erase(it);
    s.current_started = Clock::now();
  }
  if (!open) {
    const std::string how = s.child->kill_and_reap();
    if (s.running.size() == 1) {
      const double wall = std::chrono::duration<double>(Clock::now() - s.current_started).count();
      worker_log("evaluation child " + std::to_string(s.child->pid()) + " died (" + how +
                 ") on job " + std::to_string(s.running.front().job_id) + "; reporting crashed");
      add_penalty(s.running.front(), Reason::kCrashed, wall);
      s.running.pop_front();
    } else if (!s.running.empty()) {
      worker_log("evaluation child " + std::to_string(s.child->pid()) + " died (" + how +
                 ") with " + std::to_string(s.running.size()) +
                 " jobs unanswered; running them one by one");
      isolate_running(s);
    }
    requeue_running(s);
    s.child.reset();
    restart_child(s);
  }
}

void EvaluationSlots::isolate_running(Slot& s) {
  for (auto& t : s.running) t.isolate = true;
}

void EvaluationSlots::requeue_running(Slot& s) {
  while (!s.running.empty()) {
    queue_.push_front(std::move(s.running.back()));
    s.running.pop_back();
  }
}

void EvaluationSlots::restart_child(Slot& s) {
  try {
    s.child = std::make_unique<EvalChild>();
  } catch (const std::exception& e) {
    worker_log(std::string("cannot start evaluation child: ") + e.what());
  }
}

void EvaluationSlots::check_deadlines() {
  const auto now = Clock::now();
  for (auto& s : slots_) {
    if (s.running.empty() || !s.child) continue;
    if (now - s.current_started < limit_of(s.running.front())) continue;
    // The id, not the task: collect() may take the task out of `running`.
    const std::uint64_t job_id = s.running.front().job_id;
    // Collect what finished just before the limit, then kill the child's whole group.
    collect(s);
    if (s.running.empty() || !s.child || s.running.front().job_id != job_id) continue;
    const double wall = std::chrono::duration<double>(now - s.current_started).count();
    s.child->kill_and_reap();
    if (s.running.size() == 1) {
      worker_log("job " + std::to_string(job_id) + " exceeded timeout_s; killed its child after " +
                 std::to_string(wall) + " s");
      add_penalty(s.running.front(), Reason::kTimeout, wall);
      s.running.pop_front();
    } else {
      // Quick results are sent back in bulk, so any unanswered task of the batch may be the one.
      worker_log("a batch of " + std::to_string(s.running.size()) +
                 " jobs exceeded timeout_s; killed its child, running them one by one");
      isolate_running(s);
    }
    requeue_running(s);
    s.child.reset();
    restart_child(s);
  }
}

SlotAnswers EvaluationSlots::take_answers() {
  SlotAnswers answers{std::move(outgoing_), std::move(rejects_)};
  outgoing_.clear();
  rejects_.clear();
  return answers;
}

void EvaluationSlots::drop_all_work() {
  queue_.clear();
  outgoing_.clear();
  rejects_.clear();
  for (auto& s : slots_) {
    if (s.running.empty()) continue;
    s.running.clear();
    s.child.reset();
    restart_child(s);
  }
}

}  // namespace gripfarm
