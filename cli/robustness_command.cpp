// `gripfarm robustness RUN_DIR`: re-evaluates the run's best design at the corners of its build
// deviation box and at samples inside it, through the farm (a coordinator on the run's scenario
// with a fixed list of designs, local and/or remote workers), in its own run dir
// RUN_DIR/robustness (resumable), and writes RUN_DIR/robustness.json (docs/robustness.md).

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <thread>

#include "cli/farm_support.hpp"
#include "common/config_reader.hpp"
#include "common/extra_genes.hpp"
#include "common/json_limits.hpp"
#include "common/robust_objective.hpp"
#include "coordinator/run/gene_key.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/optimizers/fixed_designs.hpp"
#include "coordinator/progress.hpp"
#include "coordinator/robustness.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm::cli {

void add_coordinator_tuning(CLI::App* cmd, CoordinatorOptions& options, int& heartbeat_ms);

namespace {

/// Designs per generation record of the robustness run (progress lines, checkpoints).
constexpr std::size_t kRobustnessBatch = 32;

struct RobustnessArgs {
  std::string run_dir;
  std::vector<std::string> overrides;
  std::optional<int> samples;
  std::optional<long long> seed;
  std::optional<int> variants;             ///< held-out check on the robust variants
  std::optional<long long> variant_seed;
  bool fresh{false};
  int workers{static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))};
  int slots{1};
  int max_worker_restarts{16};
  int heartbeat_ms{1000};
  CoordinatorOptions options;
  ProgressArgs progress;
};

/// The run's best design: result.json's best genes, or for a run not finished the best so far of
/// the last history line. Throws std::invalid_argument when there is none.
GeneVector best_design(const RunPaths& run, const Scenario& scenario, std::string& origin) {
  nlohmann::json genes;
  if (std::filesystem::exists(run.result())) {
    const nlohmann::json result = nlohmann::json::parse(
        read_capped_file(run.result(), kMaxSmallFileBytes, "a result document"), nullptr, false);
    if (result.is_discarded() || !result.contains("best_genes"))
      throw std::invalid_argument(run.result() + ": not a result document (no best_genes)");
    genes = result["best_genes"];
    origin = run.result();
  } else {
    std::ifstream in(run.history_jsonl());
    std::string line, last;
    while (std::getline(in, line)) {
      if (!line.empty()) last = line;
    }
    const nlohmann::json row = nlohmann::json::parse(last, nullptr, false);
    if (last.empty() || row.is_discarded() || !row.contains("best_genes")) {
      throw std::invalid_argument(run.dir +
                                  ": the run has no best design yet (no result.json and no "
                                  "generation in history.jsonl); run or resume it first");
    }
    genes = row["best_genes"];
    origin = run.history_jsonl() + " (the run is not finished: its best so far, generation " +
             std::to_string(row.value("generation", -1)) + ")";
  }
  // The eight genes (strictly), then the scenario's extra genes by name.
  std::vector<double> extras;
  const std::vector<std::string> names = gene_names(scenario);
  for (std::size_t i = kGeneCount; i < names.size(); ++i) {
    if (!genes.is_object() || !genes.contains(names[i]) || !genes[names[i]].is_number())
      throw std::invalid_argument(origin + ": best_genes has no number " + names[i]);
    extras.push_back(genes[names[i]].get<double>());
    genes.erase(names[i]);
  }
  const auto a = genes_from_json(genes, origin).to_array();
  GeneVector design(a.begin(), a.end());
  design.insert(design.end(), extras.begin(), extras.end());
  return design;
}

/// The run's scenario document for checking one of its designs on one of its objects (`object`
/// of a run on several: its `objects` entry; the corner check uses the first), with the extra
/// genes fixed at the design's values, so that the checks vary the eight genes of a gripper
/// placed as chosen.
nlohmann::json checked_source(const Scenario& run_scenario, const GeneVector& design,
                              std::size_t object = 0) {
  nlohmann::json source = run_scenario.source_json();
  if (source.contains("objects") && source["objects"].is_array() &&
      object < source["objects"].size()) {
    source["object"] = source["objects"][object];
    source.erase("objects");
  }
  const std::span<const double> extras = extras_of(design);
  for (std::size_t i = 0; i < run_scenario.extra_genes.size() && i < extras.size(); ++i)
    source["environment"][extra_gene_name(run_scenario.extra_genes[i])] = extras[i];
  source.erase("extra_genes");
  return source;
}

/// The robustness run's scenario: the run's snapshot with the --set overrides, --samples,
/// --seed, and the design under test as example_genes (so the robustness run dir's snapshot
/// changes, and a stale one is refused, whenever any of them does).
Scenario robustness_scenario(const Scenario& run_scenario, const RobustnessArgs& args,
                             const GeneVector& nominal) {
  std::vector<std::string> overrides = args.overrides;
  if (args.samples) overrides.push_back("robustness.samples=" + std::to_string(*args.samples));
  if (args.seed) overrides.push_back("robustness.seed=" + std::to_string(*args.seed));
  nlohmann::json genes = nlohmann::json::object();
  for (std::size_t i = 0; i < kGeneCount; ++i) genes[std::string(kGeneNames[i])] = nominal[i];
  overrides.push_back("example_genes=" + genes.dump());
  overrides.push_back("robust.variants=0");  // the corners are nominal designs, each one job
  return parse_scenario(checked_source(run_scenario, nominal), overrides);
}

/// `scenario` with its gene bounds widened to hold every design: a corner lies up to its
/// deviation outside the run's bounds, and a worker following docs/protocol.md runs `gripfarm
/// eval` on the job's scenario, which refuses genes outside its bounds. The bounds decide only
/// what the optimiser may search, never a result.
Scenario with_bounds_around(const Scenario& scenario,
                            const std::vector<RobustnessDesign>& designs) {
  Bounds bounds = scenario.bounds;
  for (const RobustnessDesign& d : designs) {
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      bounds.lower[i] = std::min(bounds.lower[i], d.genes[i]);
      bounds.upper[i] = std::max(bounds.upper[i], d.genes[i]);
    }
  }
  if (bounds.lower == scenario.bounds.lower && bounds.upper == scenario.bounds.upper)
    return scenario;
  nlohmann::json source = scenario.source_json();
  source["bounds"] = {{"lower", bounds.lower}, {"upper", bounds.upper}};
  return parse_scenario(source, {});
}

/// A job's inputs and how to name them in an error.
struct Wanted {
  GeneVector inputs;
  std::string name;
};

/// Each wanted job's result, from the check's journal (the record a resume also reads).
std::vector<CachedResult> journaled_results(const RunPaths& dir, const std::vector<Wanted>& wanted) {
  ResultCache cache(wanted.size() + 2);
  JournalReplay replay;
  read_journal(dir.journal(), JournalReadOptions{}, cache, replay);
  std::vector<CachedResult> results;
  for (const Wanted& w : wanted) {
    const CachedResult* r = cache.find(gene_key(w.inputs));
    if (r == nullptr) {
      throw std::runtime_error(dir.journal() + ": no result for " + w.name +
                               "; --fresh runs the check again");
    }
    results.push_back(*r);
  }
  return results;
}

/// Writes RUN_DIR/`file` and prints its summary and path.
void write_report(const RobustnessArgs& args, nlohmann::json report, const std::string& origin,
                  const std::string& file, std::string (*summary)(const nlohmann::json&)) {
  report["run_dir"] = args.run_dir;
  report["design_from"] = origin;
  const std::string path = args.run_dir + "/" + file;
  write_file_atomically(path, report.dump(2) + "\n");
  std::cout << summary(report) << path << std::endl;
}

/// Runs `designs` through a farm in `dir` (resumable: a started check is continued), unless
/// it finished before. Returns a process exit code; 0 when every design has its result.
int check_designs(RobustnessArgs& args, const Scenario& scenario, const RunPaths& dir,
                  std::vector<GeneVector> designs, const std::string& what) {
  const bool started =
      std::filesystem::exists(dir.journal()) && std::filesystem::file_size(dir.journal()) > 0;
  if (started && scenario_hash(load_scenario_snapshot(dir)) != scenario_hash(scenario)) {
    throw std::invalid_argument(dir.dir + " holds a " + what +
                                " with other settings (--samples, --seed, --variants, "
                                "--variant-seed, --set or the run's best design differ); --fresh "
                                "discards it");
  }
  if (std::filesystem::exists(dir.result())) return 0;
  args.options.run_dir = dir.dir;
  args.options.resume = started;
  args.options.heartbeat = std::chrono::milliseconds(args.heartbeat_ms);
  const std::size_t batch = std::min(kRobustnessBatch, designs.size());
  args.options.progress_budget =
      ProgressBudget{static_cast<int>((designs.size() + batch - 1) / batch),
                     static_cast<long long>(designs.size())};
  auto optimizer = std::make_unique<FixedDesigns>(std::move(designs), batch);
  const LocalFarm farm{args.workers, args.slots, args.heartbeat_ms, args.max_worker_restarts,
                       "gripfarm robustness " + args.run_dir, {}, {}, {}};  // no endpoint file, key, tick
  const LocalRun local = run_with_local_workers(scenario, args.options, std::move(optimizer), farm);
  return local.outcome.finished ? 0 : local.exit_code;
}

/// `--variants N`: the best design on N robust variants drawn with a seed the run did not use
/// (docs/robust.md), in RUN_DIR/held-out (a run on several objects: each object in a check of
/// its own, RUN_DIR/held-out for the first, RUN_DIR/held-out-object-J for object J), reported in
/// RUN_DIR/held-out.json.
int run_held_out(RobustnessArgs& args, const Scenario& run_scenario, const GeneVector& design,
                 const std::string& origin) {
  const std::uint64_t trained = run_scenario.robust.seed != 0 ? run_scenario.robust.seed
                                                              : run_scenario.seed;
  const long long seed = args.variant_seed ? *args.variant_seed
                                           : static_cast<long long>(trained + 1);
  std::vector<std::string> overrides = args.overrides;
  overrides.push_back("robust.variants=" + std::to_string(*args.variants));
  overrides.push_back("robust.seed=" + std::to_string(seed));
  overrides.push_back("fitness.kind=holding");
  const GeneVector best(design.begin(), design.begin() + kGeneCount);
  nlohmann::json genes = nlohmann::json::object();
  for (std::size_t i = 0; i < kGeneCount; ++i) genes[std::string(kGeneNames[i])] = best[i];
  overrides.push_back("example_genes=" + genes.dump());
  args.progress.json_progress = false;
  args.options.progress = configure_console(args.progress);
  const std::size_t objects = 1 + run_scenario.more_objects.size();
  std::vector<nlohmann::json> reports;
  for (std::size_t j = 0; j < objects; ++j) {
    const Scenario scenario = parse_scenario(checked_source(run_scenario, design, j), overrides);
    const RunPaths dir{args.run_dir + (j == 0 ? "/held-out" : "/held-out-object-" + std::to_string(j))};
    if (args.fresh) std::filesystem::remove_all(dir.dir);
    console().info("gripfarm robustness: the best of " + origin + " on " +
                   std::to_string(*args.variants) + " held-out variants (seed " +
                   std::to_string(seed) + ")" +
                   (objects > 1 ? " of object " + std::to_string(j) : std::string()) + " in " +
                   dir.dir);
    if (const int code = check_designs(args, scenario, dir, {best}, "held-out check")) return code;
    std::vector<Wanted> wanted;
    for (int k = 0; k < *args.variants; ++k)
      wanted.push_back({variant_job_inputs(best, k), "variant " + std::to_string(k)});
    reports.push_back(held_out_report(scenario, best, journaled_results(dir, wanted)));
    reports.back()["object"] = {{"index", j},
                                {"type", to_string(scenario.object.type)},
                                {"mass_g", scenario.object.mass_g}};
  }
  write_report(args, several_objects_report(std::move(reports)), origin, "held-out.json",
               held_out_summary);
  return 0;
}

int run_robustness(RobustnessArgs& args) {
  const RunPaths run{args.run_dir};
  if (!std::filesystem::is_directory(args.run_dir))
    throw std::invalid_argument(args.run_dir + ": no such run directory");
  const Scenario run_scenario = load_scenario_snapshot(run);
  if (!run_scenario.is_gripper()) {
    throw std::invalid_argument(run.scenario() + ": objective \"" + run_scenario.objective +
                                "\": robustness to build error needs objective gripper");
  }
  std::string origin;
  const GeneVector design = best_design(run, run_scenario, origin);
  if (args.variants) return run_held_out(args, run_scenario, design, origin);
  const GeneVector nominal(design.begin(), design.begin() + kGeneCount);
  const Scenario nominal_scenario = robustness_scenario(run_scenario, args, design);
  const std::vector<RobustnessDesign> designs =
      robustness_designs(nominal, nominal_scenario.robustness);
  const Scenario scenario = with_bounds_around(nominal_scenario, designs);

  const RunPaths rob{args.run_dir + "/robustness"};
  if (args.fresh) std::filesystem::remove_all(rob.dir);
  args.progress.json_progress = false;
  args.options.progress = configure_console(args.progress);
  console().info("gripfarm robustness: " + std::to_string(designs.size()) +
                 " designs around the best of " + origin + " in " + rob.dir);
  std::vector<GeneVector> list;
  for (const RobustnessDesign& d : designs) list.push_back(d.genes);
  if (const int code = check_designs(args, scenario, rob, std::move(list), "robustness check"))
    return code;
  std::vector<Wanted> wanted;
  for (const RobustnessDesign& d : designs)
    wanted.push_back({d.genes, to_string(d.kind) + " " + std::to_string(d.index)});
  const std::vector<CachedResult> results = journaled_results(rob, wanted);
  write_report(args, robustness_report(scenario, designs, results), origin, "robustness.json",
               robustness_summary);
  return 0;
}

}  // namespace

void register_robustness_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RobustnessArgs>();
  args->options.bind_endpoint = "tcp://127.0.0.1:*";
  CLI::App* cmd = app.add_subcommand(
      "robustness",
      "Re-evaluate a run's best design with every gene off by up to its build deviation "
      "(the 256 corners and --samples inside), through the farm; writes RUN_DIR/robustness.json");
  cmd->add_option("RUN_DIR", args->run_dir, "Run directory of a finished (or started) run")
      ->required();
  cmd->add_option("--samples", args->samples,
                  "Random designs inside the deviation box besides the 256 corners (default: "
                  "robustness.samples, 64)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--seed", args->seed, "Seed of the samples (default: robustness.seed, 1)")
      ->check(CLI::Range(0LL, std::numeric_limits<long long>::max()));
  cmd->add_option("--set", args->overrides,
                  "Override a key of the run's scenario, e.g. robustness.deviations.l1=1 "
                  "(repeatable)");
  cmd->add_option("--variants", args->variants,
                  "Instead: the best design on N of the scenario's robust variants (docs/robust.md), "
                  "drawn with --variant-seed; writes RUN_DIR/held-out.json")
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--variant-seed", args->variant_seed,
                  "Seed of the held-out variants (default: the seed the run drew its variants "
                  "with, plus 1)")
      ->check(CLI::Range(1LL, std::numeric_limits<long long>::max()));
  cmd->add_flag("--fresh", args->fresh,
                "Discard RUN_DIR/robustness (or RUN_DIR/held-out) and check again");
  add_local_worker_options(cmd, args->workers, args->slots);
  cmd->add_option("--bind", args->options.bind_endpoint,
                  "Endpoint for the workers (remote ones may join, e.g. tcp://*:5555)")
      ->capture_default_str();
  cmd->add_option("--max-worker-restarts", args->max_worker_restarts,
                  "Replacements for local workers that die")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  cmd->add_flag("--quiet", args->progress.quiet,
                "No progress (the summary is still printed)");
  add_coordinator_tuning(cmd, args->options, args->heartbeat_ms);
  // A repaired checkpoint would be replaced by the scenario's optimiser; --fresh starts over.
  cmd->remove_option(cmd->get_option("--repair"));
  cmd->callback([args, &exit_code] { exit_code = run_robustness(*args); });
}

}  // namespace gripfarm::cli
