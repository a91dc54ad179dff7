#include "cli/report/run_data.hpp"

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "common/json_limits.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm::report {

std::optional<double> time_stamp_seconds(const nlohmann::json& value) {
  if (value.is_number()) return value.get<double>();
  if (!value.is_string()) return std::nullopt;
  const std::string s = value.get<std::string>();
  std::tm tm{};
  double seconds = 0;
  int used = 0;
  if (std::sscanf(s.c_str(), "%4d-%2d-%2dT%2d:%2d:%lf%n", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
                  &tm.tm_hour, &tm.tm_min, &seconds, &used) != 6)
    return std::nullopt;
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  tm.tm_sec = 0;
  return static_cast<double>(timegm(&tm)) + seconds;
}

namespace {

/// The text of a file, or nullopt when it does not exist.
std::optional<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

/// A JSON document in `path`, or null when absent or (being written, damaged) unreadable.
nlohmann::json read_json_file(const std::string& path) {
  const auto text = read_text(path);
  if (!text || json_nests_deeper_than(*text)) return nullptr;
  nlohmann::json j = nlohmann::json::parse(*text, nullptr, false);
  return j.is_discarded() ? nlohmann::json(nullptr) : j;
}

std::vector<HistoryRow> read_history(const std::string& path, long long& skipped) {
  std::vector<HistoryRow> rows;
  const auto text = read_text(path);
  if (!text) return rows;
  std::size_t pos = 0;
  while (pos < text->size()) {
    const std::size_t end = text->find('\n', pos);
    if (end == std::string::npos) {  // being written
      ++skipped;
      break;
    }
    const std::string_view line(text->data() + pos, end - pos);
    pos = end + 1;
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_object()) {
      ++skipped;
      continue;
    }
    try {
      HistoryRow r;
      r.generation = j.at("generation").get<int>();
      r.best = j.at("best").get<double>();
      r.mean = j.value("mean", r.best);
      r.worst = j.value("worst", r.best);
      r.best_so_far = j.value("best_so_far", r.best);
      r.evaluations = j.value("evaluations", 0LL);
      r.simulated = j.value("simulated", -1LL);
      r.elapsed_s = j.value("elapsed_s", 0.0);
      rows.push_back(r);
    } catch (const std::exception&) {
      ++skipped;
    }
  }
  return rows;
}

std::string kind_of(const CachedResult& r, bool final) {
  if (!final || r.reason == Reason::kCrashed) return "crashed";
  if (r.reason == Reason::kTimeout) return "timeout";
  return r.penalised ? "penalty" : "ok";
}

}  // namespace

RunData load_run(const std::string& dir) {
  RunData run;
  run.dir = dir;
  const RunPaths paths{dir};
  if (!read_text(paths.scenario()))
    throw std::invalid_argument(paths.scenario() + ": missing: " + dir +
                                " is not a run directory (gripfarm run --run-dir makes one)");
  try {
    run.scenario = load_scenario_snapshot(paths);
  } catch (const JournalError& e) {
    run.scenario_note = e.what();
    run.scenario = load_scenario(paths.scenario());  // still the run's scenario, as far as known
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string(e.what()));
  }
  run.seed = run.scenario.seed;
  run.result = read_json_file(paths.result());
  run.robustness = read_json_file(dir + "/robustness.json");
  run.held_out = read_json_file(dir + "/held-out.json");
  run.history = read_history(paths.history_jsonl(), run.skipped_lines);

  // The journal, through the resume's reader: torn last line and damaged lines skipped.
  std::unordered_map<std::uint64_t, std::size_t> job_index;
  ResultCache cache(1);  // the reader's cache is not needed here
  JournalReplay replay;
  JournalReadOptions options;
  options.repair = true;
  options.quiet = true;
  options.observe = [&](const JournalJobSeen& seen) {
    if (seen.genes != nullptr) {
      if (job_index.count(seen.job_id) != 0) return;  // a resumed job's genes, written again
      job_index[seen.job_id] = run.jobs.size();
      JobRecord job;
      job.id = seen.job_id;
      job.worker = seen.worker;
      job.genes = *seen.genes;
      run.jobs.push_back(std::move(job));
      return;
    }
    std::optional<double> t;
    if (seen.entry != nullptr && seen.entry->is_object() && seen.entry->contains("t"))
      t = time_stamp_seconds(seen.entry->at("t"));
    if (!t && seen.line.contains("t")) t = time_stamp_seconds(seen.line.at("t"));
    run.events.push_back({seen.worker, seen.wall_time_s, kind_of(seen.result, seen.final), t});
    if (!seen.final) {
      ++run.retries;
      return;
    }
    const auto it = job_index.find(seen.job_id);
    if (it == job_index.end()) return;
    JobRecord& job = run.jobs[it->second];
    if (job.has_result) return;  // the first final result counts, as in the coordinator
    job.has_result = true;
    job.fitness = seen.result.fitness;
    job.wall_time_s = seen.wall_time_s;
    job.reason = reason_code(seen.result.reason);
    if (!seen.result.penalised) job.reason.clear();
    job.t = t;
    job.result_worker = seen.worker;
  };
  try {
    read_journal(paths.journal(), options, cache, replay);
  } catch (const JournalError& e) {
    run.scenario_note += (run.scenario_note.empty() ? "" : "; ") + std::string(e.what());
  }
  run.skipped_lines += replay.repaired_lines + (replay.torn_last_line ? 1 : 0);
  run.run_id = replay.run_id;
  // Generations: a generational run simulates its generations one after the other, so the
  // k-th job made (ids are given in the order the optimiser asks) belongs to the first
  // generation whose cumulative count of simulated evaluations reaches k.
  std::sort(run.jobs.begin(), run.jobs.end(),
            [](const JobRecord& a, const JobRecord& b) { return a.id < b.id; });
  std::size_t k = 0;
  for (const HistoryRow& row : run.history) {
    const long long upto = row.simulated >= 0 ? row.simulated : row.evaluations;
    while (k < run.jobs.size() && static_cast<long long>(k) < upto)
      run.jobs[k++].generation = row.generation;
  }

  // The best design: result.json's, else the best final result so far.
  if (run.result.is_object() && run.result.contains("best_genes")) {
    try {
      const auto& bg = run.result.at("best_genes");
      std::vector<double> genes;
      if (bg.is_object() && run.scenario.is_gripper()) {
        const auto a = genes_from_json(bg, "result.json: best_genes").to_array();
        genes.assign(a.begin(), a.end());
      } else if (bg.is_object()) {
        for (const std::string& name : gene_names(run.scenario)) genes.push_back(bg.at(name));
      } else {
        genes = bg.get<std::vector<double>>();
      }
      run.best_genes = genes;
      run.best_fitness = run.result.at("best_fitness").get<double>();
      if (run.result.contains("reason") && run.result["reason"].is_string())
        run.best_reason = run.result["reason"].get<std::string>();
    } catch (const std::exception&) {
      run.best_genes.reset();
    }
  }
  if (!run.best_genes) {
    const JobRecord* best = nullptr;
    for (const JobRecord& job : run.jobs) {
      if (job.has_result && (best == nullptr || job.fitness < best->fitness)) best = &job;
    }
    if (best != nullptr) {
      run.best_genes = best->genes;
      run.best_fitness = best->fitness;
      run.best_reason = best->reason;
    }
  }
  return run;
}

}  // namespace gripfarm::report
