#include "coordinator/broker/result_intake.hpp"

#include <cstdio>

#include "common/penalties.hpp"
#include "common/robust_objective.hpp"
#include "coordinator/broker/membership.hpp"
#include "coordinator/broker/plausibility.hpp"
#include "coordinator/broker/verification.hpp"
#include "coordinator/progress.hpp"

namespace gripfarm {

ResultIntake::ResultIntake(const Scenario& scenario, double verify_share, JobTable& jobs,
                           WorkerPool& pool, Dispatcher& dispatcher, RunLedger& ledger,
                           DesignFeed& feed, const Bans& bans, IntakeHooks hooks)
    : scenario_(scenario),
      verify_share_(verify_share),
      jobs_(jobs),
      pool_(pool),
      dispatcher_(dispatcher),
      ledger_(ledger),
      feed_(feed),
      bans_(bans),
      hooks_(std::move(hooks)) {}

JobState* ResultIntake::job_held_by(const WorkerState& w, std::uint64_t job_id, const char* what) {
  JobState* job = jobs_.find(job_id);
  if (job == nullptr && jobs_.recently_finished(job_id)) {
    hooks_.log(std::string("ignored late duplicate ") + what + " for job " +
               std::to_string(job_id) + " from " + w.name + " (the job is finished)");
    return nullptr;
  }
  if (job == nullptr || !job->lease.assignees.contains(w.identity)) {
    hooks_.log(std::string("dropped ") + what + " for job " + std::to_string(job_id) + " from " +
               w.name + ": never given to it");
    return nullptr;
  }
  if (job->done) {
    hooks_.log(std::string("ignored late duplicate ") + what + " for job " +
               std::to_string(job_id) + " from " + w.name);
    return nullptr;
  }
  // An answer from an earlier hello on this connection, or for a job re-queued since, may be
  // stale or forged: only the current holder answers.
  if (job->lease.holder != w.identity || job->lease.holder_incarnation != w.incarnation) {
    hooks_.log(std::string("dropped ") + what + " for job " + std::to_string(job_id) + " from " +
               w.name + ": not assigned to this connection now (re-queued or given to another worker)");
    return nullptr;
  }
  return job;
}

std::string ResultIntake::implausibility_of(const JobState& job, const EvalResult& r) const {
  if (!feed_.robust()) return implausibility(scenario_, job.genes, r);
  const VariantCase c = variant_case(scenario_, job.genes);
  const auto genes = c.genes.to_array();
  return implausibility(c.scenario, genes, r);
}

void ResultIntake::finish(JobState& job, const EvalResult& result) {
  pool_.release(job);
  feed_.finish(job, result);
}

void ResultIntake::on_results(WorkerState& w, const ResultsMsg& msg) {
  const std::string& run_id = ledger_.run_id();
  // Answers of another run (a worker still holding work of an earlier coordinator on this
  // endpoint, or forged): none of them counts; the worker starts afresh.
  if (!msg.run_id.empty() && msg.run_id != run_id) {
    hooks_.log("dropped " + std::to_string(msg.results.size()) + " result(s) from " + w.name +
               ": they answer run " + msg.run_id + ", not this run " + run_id +
               "; asking it to say hello again");
    const std::string identity = w.identity;
    hooks_.remove_worker(identity, "other_run", "results of run " + msg.run_id);
    hooks_.ask_hello(identity);
    return;
  }
  // Answers to an earlier hello on this connection (the worker restarted since): stale or
  // forged, and told apart by the welcome they name, whatever order libzmq hands them over in.
  if (msg.incarnation != 0 && msg.incarnation != w.incarnation) {
    hooks_.log("dropped " + std::to_string(msg.results.size()) + " result(s) from " + w.name +
               ": they answer incarnation " + std::to_string(msg.incarnation) +
               " (an earlier hello on this connection), not its current " +
               std::to_string(w.incarnation));
    return;
  }
  ++message_serial_;
  std::vector<std::pair<JobState*, EvalResult>> finals;
  std::vector<JobState*> retries;
  std::vector<Journal::Result> journaled;  // points into msg and finals: no reallocation
  std::vector<Liar> liars;                 // caught by --verify-share
  finals.reserve(msg.results.size());
  for (const auto& r : msg.results) {
    JobState* job = job_held_by(w, r.job_id, "result");
    if (job == nullptr) continue;
    w.missed_deadlines = 0;
    if (job->lease.answered_in_message == message_serial_) {
      hooks_.log("ignored duplicate result for job " + std::to_string(r.job_id) +
                 " within one message from " + w.name);
      continue;
    }
    job->lease.answered_in_message = message_serial_;
    if (std::string problem = implausibility_of(*job, r.result); !problem.empty()) {
      // Nothing of this message counts; the worker goes, its jobs go to others, and what it
      // gave before is withdrawn.
      ban_and_withdraw(w.identity, w.name, w.key, job->id, r.result.fitness, problem);
      return;
    }
    if (verification_takes(w, *job, r.result, liars)) continue;
    const bool crashed = r.result.penalised && r.result.reason == Reason::kCrashed;
    count_result(w.member, r.result);
    if (!crashed && r.result.reason != Reason::kTimeout)
      dispatcher_.observe_evaluation(r.result.wall_time_s);
    if (crashed && job->crash_attempts < 1) {
      journaled.push_back(Journal::Result{job->id, /*final=*/false, &r.result});
      retries.push_back(job);
      continue;
    }
    EvalResult result = r.result;
    if (crashed) {
      result = penalty_for(scenario_, Reason::kCrashed);
      result.wall_time_s = r.result.wall_time_s;
    }
    finals.emplace_back(job, std::move(result));
    journaled.push_back(Journal::Result{job->id, /*final=*/true, &finals.back().second});
  }
  if (!liars.empty() && drop_liars(liars, w.identity)) return;  // w lied: nothing of it counts
  if (!journaled.empty())
    ledger_.journal().add_results(w.name, journaled);
  for (JobState* job : retries) {
    ++job->crash_attempts;
    job->lease.excluded.insert(w.identity);
    pool_.release(*job);
    hooks_.log("job " + std::to_string(job->id) + " crashed on " + w.name +
               "; retrying once elsewhere");
    jobs_.enqueue(*job, /*front=*/true);
  }
  std::vector<std::uint64_t>& given = results_given_[giver(w.identity, w.key)];
  for (auto& [job, result] : finals) {
    ++ledger_.figures().simulated;
    given.push_back(job->id);
    finish(*job, result);
  }
}

void ResultIntake::on_reject(WorkerState& w, const RejectMsg& msg) {
  for (std::uint64_t id : msg.job_ids) {
    JobState* job = job_held_by(w, id, "reject");
    if (job == nullptr) continue;
    if (msg.error == "unknown_scenario") {
      w.knows_scenario = false;
      pool_.release(*job);
      jobs_.enqueue(*job, /*front=*/true);
    } else if (msg.error == "bad_scenario") {
      if (!w.disabled)
        hooks_.log(w.name + " cannot use the scenario (" + msg.detail + "); no more jobs for it");
      pool_.disable(w);
      pool_.release(*job);
      jobs_.enqueue(*job, /*front=*/true);
    } else {  // bad_job: the evaluation threw; counts like a crash
      hooks_.log("job " + std::to_string(id) + " rejected by " + w.name + ": " + msg.detail);
      EvalResult crashed = penalty_for(scenario_, Reason::kCrashed);
      ResultsMsg as_result;
      as_result.results.push_back(JobResult{id, crashed});
      on_results(w, as_result);
    }
  }
}

// ---- --verify-share (coordinator/broker/verification.hpp) ----------------------------------

bool ResultIntake::verification_takes(WorkerState& w, JobState& job, const EvalResult& r,
                                      std::vector<Liar>& liars) {
  std::vector<JobLease::HeldAnswer>& held = job.lease.held;
  if (verify_share_ <= 0 || !comparable(r)) {
    if (held.empty()) return false;
  } else {
    const bool probation = on_probation(w);
    ++answers_sent_[giver(w.identity, w.key)];
    if (held.empty() && !probation &&
        !chosen_for_verification(scenario_.seed, job.genes, verify_share_))
      return false;
  }
  if (answered_by(job, w)) {  // the same worker again (the dispatcher avoids it): no evidence
    pool_.release(job);
    jobs_.enqueue(job, /*front=*/true);
    return true;
  }
  held.push_back({r, w.identity, w.name, w.key});
  std::vector<EvalResult> answers;
  for (const auto& h : held) answers.push_back(h.result);
  const VerifyDecision d = decide(answers);
  if (d.verdict == Verdict::kNeedAnother || held.size() == 1) {
    if (held.size() == 2) {
      hooks_.log("job " + std::to_string(job.id) + ": " + held[0].name + " and " + w.name +
                 " disagree (fitness " + six_digits(held[0].result.fitness) + " vs " +
                 six_digits(r.fitness) + "); a third worker decides");
    }
    if (held.size() == 3) held.pop_back();  // not comparable: ask yet another
    pool_.release(job);
    job.lease.excluded.insert(w.identity);
    jobs_.enqueue(job, /*front=*/true);
    log_if_no_verifier(job);
    return true;
  }
  for (const std::size_t i : d.liars) liars.push_back({held[i], job.id, held[d.accepted].result.fitness});
  accept_held(job, d.accepted);
  told_no_verifier_ = false;
  return true;
}

void ResultIntake::log_if_no_verifier(const JobState& job) {
  if (told_no_verifier_) return;
  for (const auto& [id, other] : pool_.all()) {
    if (!other.disabled && !job.lease.excluded.contains(id) && !answered_by(job, other)) return;
  }
  // Without this line a run whose workers share one key waits silently for ever.
  std::string answered;
  for (const auto& h : job.lease.held) answered += (answered.empty() ? "" : ", ") + h.name;
  hooks_.log("--verify-share: job " + std::to_string(job.id) + " waits for a worker other than " +
             answered + ", and every connected worker is one of them (same connection, host:pid " +
             "or CURVE key: workers sharing a key count as one); connect a worker with its own " +
             "key (docs/security.md). Logged once until a design is verified");
  told_no_verifier_ = true;
}

void ResultIntake::accept_held(JobState& job, std::size_t index) {
  const JobLease::HeldAnswer h = job.lease.held[index];
  job.lease.held.clear();
  ledger_.journal().add_results(h.name, {Journal::Result{job.id, true, &h.result}});
  ++ledger_.figures().simulated;
  results_given_[giver(h.identity, h.key)].push_back(job.id);
  finish(job, h.result);
}

bool ResultIntake::drop_liars(const std::vector<Liar>& liars, const std::string& sender) {
  bool sender_lied = false;
  for (const Liar& l : liars) {
    sender_lied = sender_lied || l.answer.identity == sender;
    if (bans_.connection_ban(l.answer.identity) != nullptr) continue;  // caught twice in one message
    char text[160];
    std::snprintf(text, sizeof text,
                  "--verify-share: its answer (fitness %.17g) differs bit for bit from the one "
                  "two other workers gave (fitness %.17g)",
                  l.answer.result.fitness, l.agreed_fitness);
    ban_and_withdraw(l.answer.identity, l.answer.name, l.answer.key, l.job_id,
                     l.answer.result.fitness, text);
    // Its other held answers are no evidence: those designs are verified afresh.
    for (auto& [id, job] : jobs_.all()) {
      std::erase_if(job.lease.held, [&](const JobLease::HeldAnswer& h) {
        return h.identity == l.answer.identity;
      });
    }
  }
  return sender_lied;
}

std::string ResultIntake::giver(const std::string& identity, const std::string& key) {
  return key.empty() ? "connection " + identity : "key " + key;
}

bool ResultIntake::on_probation(const WorkerState& w) const {
  const auto sent = answers_sent_.find(giver(w.identity, w.key));
  return (sent == answers_sent_.end() ? 0 : sent->second) < kProbationAnswers;
}

void ResultIntake::ban_and_withdraw(const std::string& identity, const std::string& name,
                                    const std::string& key, std::uint64_t job_id, double fitness,
                                    const std::string& problem) {
  const std::string who = giver(identity, key);  // before the ban: the pool may free `identity`
  hooks_.ban_forger(identity, name, key, job_id, fitness, problem);
  const auto given = results_given_.find(who);
  if (given == results_given_.end() || given->second.empty()) return;
  JournalWithdrawal w;
  w.worker = name;
  w.key = key;
  w.connection = printable_identity(identity);
  w.reason = problem;
  w.t = Journal::now_t();
  w.job_ids = std::move(given->second);
  results_given_.erase(given);
  hooks_.withdraw(std::move(w));
}

void ResultIntake::lose(JobState& job, const std::string& last_worker) {
  if (job.lease.held.size() == 1) {  // the re-evaluation never came back: the first answer stands
    hooks_.log("job " + std::to_string(job.id) +
               " not verified: its re-evaluation was never answered");
    accept_held(job, 0);
    return;
  }
  EvalResult result = penalty_for(scenario_, Reason::kLost);
  hooks_.log("job " + std::to_string(job.id) + " on " + last_worker + " passed its deadline " +
             std::to_string(job.lease.requeues) + " times; scored lost (penalties.timeout " +
             six_digits(result.fitness) + ")");
  ledger_.journal().add_results(last_worker, {Journal::Result{job.id, true, &result}});
  finish(job, result);
}

}  // namespace gripfarm
