// `gripfarm eval`: evaluates one design on a scenario and prints the result as one JSON object.

#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string_view>
#include <system_error>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/report/gripper_drawing.hpp"
#include "common/child_process.hpp"
#include "common/extra_genes.hpp"
#include "common/penalties.hpp"
#include "common/robust_objective.hpp"
#include "common/scenario.hpp"
#include "coordinator/run/run_record.hpp"
#include "worker/evaluate.hpp"
#include "worker/simulate.hpp"

namespace gripfarm::cli {

namespace {

struct EvalArgs {
  std::string scenario_path;
  std::string genes_csv;
  std::vector<std::string> overrides;
  std::string trace_path;
  std::string svg_path;  ///< --svg: the design drawn at its final state (docs/report.md)
  int trace_every{10};
  double timeout_s{0};  ///< --timeout; 0: the scenario's timeout_s
  std::optional<int> variant;  ///< --variant: one robust variant of the design (docs/robust.md)
};

/// Exit statuses besides 0 (an evaluation completed, penalised or not) and 2 (bad input).
constexpr int kExitTimeout = 3;  ///< killed after the timeout; the timer-penalty result printed
constexpr int kExitCrashed = 4;  ///< the evaluating process died; the crash-penalty result printed

std::string format_seconds(double s) {
  std::ostringstream out;
  out << s << " s";
  return out.str();
}

/// Writes trace frames as JSON Lines, one frame per line.
class JsonlTraceWriter {
 public:
  explicit JsonlTraceWriter(const std::string& path) : out_(path) {
    if (!out_) throw std::runtime_error(path + ": cannot open trace file for writing");
  }
  void write(const TraceFrame& frame) {
    nlohmann::json elements = nlohmann::json::array();
    for (const auto& e : frame.elements) {
      elements.push_back({{"side", e.side},
                          {"index", e.index},
                          {"x_mm", e.x_mm},
                          {"y_mm", e.y_mm},
                          {"angle_deg", e.angle_deg},
                          {"length_mm", e.length_mm},
                          {"width_mm", e.width_mm}});
    }
    out_ << nlohmann::json{{"time_s", frame.time_s},
                           {"phase", frame.phase},
                           {"object",
                            {{"dx_mm", frame.object_dx_mm},
                             {"dy_mm", frame.object_dy_mm},
                             {"angle_deg", frame.object_angle_deg}}},
                           {"load_n", frame.load_n},
                           {"max_contact_n", frame.max_contact_n},
                           {"elements", elements}}
                .dump()
         << '\n';
  }

 private:
  std::ofstream out_;
};

/// One comma-separated field of --genes as a number; nothing when it is not one, whole.
std::optional<double> number_field(const std::string& field) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(field, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used == 0 || used != field.size()) return std::nullopt;
  return v;
}

/// The design `args` names: the eight genes, then the scenario's extra genes (docs/scenario.md),
/// checked against the physical ranges and the scenario's bounds: a value outside them is
/// refused (exit 2), naming where it came from. Eight values on a scenario with extra genes
/// take the environment's own values for them (the design placed as planned).
std::vector<double> gripper_design(const EvalArgs& args, const Scenario& scenario) {
  std::string where = "--genes";
  std::vector<double> design;
  std::size_t checked = kGeneCount;
  if (!args.genes_csv.empty()) {
    std::string_view csv = args.genes_csv;
    std::vector<double> extras;
    if (!scenario.extra_genes.empty()) {
      // "l1,...,beta,pos_ground_mm,...": the values after the eighth are the extra genes.
      std::size_t comma = 0, commas = 0;
      for (std::size_t i = 0; i < csv.size(); ++i)
        if (csv[i] == ',' && ++commas == kGeneCount) comma = i;
      if (commas + 1 == static_cast<std::size_t>(scenario.dimension)) {
        std::stringstream in{std::string(csv.substr(comma + 1))};
        for (std::string field; std::getline(in, field, ',');) {
          const std::optional<double> v = number_field(field);
          if (!v || !std::isfinite(*v)) {
            throw std::invalid_argument("genes: " + gene_names(scenario)[kGeneCount + extras.size()] +
                                        " = '" + field + "' is not a finite number");
          }
          extras.push_back(*v);
        }
        csv = csv.substr(0, comma);
        checked = kGeneCount + extras.size();
      } else if (commas + 1 != kGeneCount) {
        throw std::invalid_argument("genes: expected 8 comma-separated numbers "
                                    "(l1,w1,l2,w2,l3,w3,alpha,beta), or " +
                                    std::to_string(scenario.dimension) +
                                    " with the scenario's extra genes, got " +
                                    std::to_string(commas + 1));
      }
    }
    const Genes genes = Genes::parse_csv(csv);
    check_gene_ranges(genes, "genes");
    const auto values = genes.to_array();
    design.assign(values.begin(), values.end());
    design.insert(design.end(), extras.begin(), extras.end());
  } else if (scenario.example_genes) {
    const auto values = scenario.example_genes->to_array();  // checked by the scenario parser
    design.assign(values.begin(), values.end());
    where = args.scenario_path + ": example_genes";
  } else {
    throw std::invalid_argument(args.scenario_path +
                                ": no --genes given and the scenario has no example_genes");
  }
  const std::vector<std::string> names = gene_names(scenario);
  for (std::size_t i = 0; i < checked; ++i) {
    if (design[i] < scenario.bounds.lower[i] || design[i] > scenario.bounds.upper[i]) {
      std::ostringstream message;
      message.precision(12);
      message << where << ": " << names[i] << " = " << design[i]
              << " lies outside the scenario bounds [" << scenario.bounds.lower[i] << ", "
              << scenario.bounds.upper[i] << "] (widen bounds.lower/bounds.upper to evaluate it)";
      throw std::invalid_argument(message.str());
    }
  }
  for (std::size_t i = design.size() - kGeneCount; i < scenario.extra_genes.size(); ++i)
    design.push_back(environment_value(scenario.environment, scenario.extra_genes[i].key));
  return design;
}

std::vector<double> analytic_genes(const EvalArgs& args, const Scenario& scenario) {
  if (args.genes_csv.empty())
    throw std::invalid_argument("--genes is required for objective " + scenario.objective);
  std::vector<double> genes;
  std::stringstream in(args.genes_csv);
  for (std::string field; std::getline(in, field, ',');) {
    const std::optional<double> v = number_field(field);
    if (!v) throw std::invalid_argument("--genes: '" + field + "' is not a number");
    genes.push_back(*v);
  }
  return genes;
}

/// How the forked evaluation ended.
struct ChildEnd {
  enum Kind { kResult, kError, kTimedOut, kDied } kind{kDied};
  std::string text;  ///< the result's JSON, the error message, or how the child died
  double wall_s{0};
};

/// Runs `evaluation` (returning the result as JSON text) in a forked child and waits at most
/// `timeout_s` for it; a child still running then is killed. The child stays in the terminal's
/// process group (Ctrl-C stops both) and dies with its parent; it starts no processes of its
/// own. It answers on a pipe: 'R' + JSON, or 'E' + error message.
template <class Evaluation>
ChildEnd run_in_child(double timeout_s, Evaluation evaluation) {
  std::cout.flush();
  std::cerr.flush();
  const auto start = std::chrono::steady_clock::now();
  ChildOptions options;
  options.parent_death_signal = SIGKILL;
  options.orphan_exit_status = 1;
  options.pipe_from_child = true;
  ChildProcess child(options, [&](const ChildEnds& ends) {
    std::string answer;
    try {
      answer = "R" + evaluation();
    } catch (const std::exception& e) {
      answer = std::string("E") + e.what();
    }
    std::cerr.flush();
    return write_all(ends.out, answer) ? 0 : 1;
  });
  const auto deadline = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(timeout_s));
  std::string answer;
  bool timed_out = false;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() < 0) {
      timed_out = true;
      break;
    }
    pollfd p{child.from_child_fd(), POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count() + 1, 1000)));
    if (ready < 0 && errno != EINTR)
      throw std::system_error(errno, std::generic_category(), "poll");
    if (ready <= 0) continue;
    char chunk[65536];
    const ssize_t n = ::read(child.from_child_fd(), chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // end of file: the child has answered or died
    answer.append(chunk, static_cast<std::size_t>(n));
  }
  child.close_from_child();
  const int status = timed_out ? child.kill_and_reap() : child.wait();
  ChildEnd end;
  end.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (timed_out) {
    end.kind = ChildEnd::kTimedOut;
  } else if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && !answer.empty()) {
    end.kind = answer[0] == 'R' ? ChildEnd::kResult : ChildEnd::kError;
    end.text = answer.substr(1);
  } else {
    end.kind = ChildEnd::kDied;
    end.text = describe_wait_status(status, ExitWording::kPlain);
  }
  return end;
}

int run_eval(const EvalArgs& args) {
  Scenario scenario = load_scenario(args.scenario_path, args.overrides);
  const double timeout_s = args.timeout_s > 0 ? args.timeout_s : scenario.timeout_s;
  ChildEnd end;
  if (scenario.is_gripper()) {
    const std::vector<double> design = gripper_design(args, scenario);
    Genes genes = gripper_genes(design);
    if (args.variant) {
      // The design as variant k of the robust objective builds and meets it; without --variant
      // a robust scenario's design is evaluated as planned (nominal).
      if (!has_cases(scenario))
        throw std::invalid_argument(
            "--variant needs a scenario with robust.variants > 0 or several objects");
      VariantCase c = variant_case(scenario, variant_job_inputs(design, *args.variant));
      scenario = std::move(c.scenario);
      genes = c.genes;
    } else {
      scenario = with_extra_genes(scenario, design);  // names an extra gene it cannot run
    }
    end = run_in_child(timeout_s, [&] {
      std::unique_ptr<JsonlTraceWriter> trace;
      report::SimulatedDesign drawn;
      TraceSink sink;
      if (!args.trace_path.empty() || !args.svg_path.empty()) {
        if (!args.trace_path.empty()) trace = std::make_unique<JsonlTraceWriter>(args.trace_path);
        sink = [&](const TraceFrame& f) {
          if (trace) trace->write(f);
          if (!args.svg_path.empty()) drawn.frames.push_back(f);
        };
      }
      const auto start = std::chrono::steady_clock::now();
      EvalResult result = simulate_gripper(scenario, genes, sink, args.trace_every);
      result.wall_time_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!args.svg_path.empty()) {
        drawn.result = result;
        write_file_atomically(
            args.svg_path, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" +
                               report::design_figure_svg(scenario, genes, drawn, "design") + "\n");
      }
      return to_json(result).dump(2);
    });
  } else {
    if (!args.svg_path.empty())
      throw std::invalid_argument("--svg draws gripper designs; objective " + scenario.objective +
                                  " has none");
    const std::vector<double> genes = analytic_genes(args, scenario);
    end = run_in_child(timeout_s, [&] { return to_json(evaluate(scenario, genes)).dump(2); });
  }
  switch (end.kind) {
    case ChildEnd::kResult:
      std::cout << end.text << std::endl;
      return 0;
    case ChildEnd::kError:
      throw std::invalid_argument(end.text);
    case ChildEnd::kTimedOut:
    case ChildEnd::kDied: {
      // Scored as a worker scores them: the thesis' timer penalty, or the crash penalty.
      const bool timed_out = end.kind == ChildEnd::kTimedOut;
      EvalResult r = penalty_for(scenario, timed_out ? Reason::kTimeout : Reason::kCrashed);
      r.wall_time_s = end.wall_s;
      std::cerr << "gripfarm: "
                << (timed_out ? "evaluation exceeded the timeout of " + format_seconds(timeout_s) +
                                    "; killed it"
                              : "evaluation crashed (" + end.text + ")")
                << "\n";
      std::cout << to_json(r).dump(2) << std::endl;
      return timed_out ? kExitTimeout : kExitCrashed;
    }
  }
  return kExitCrashed;
}

}  // namespace

void register_eval_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand("eval", "Evaluate one design and print the result as JSON");
  cmd->add_option("--scenario", args->scenario_path, "Scenario file (JSON)")->required();
  cmd->add_option("--genes", args->genes_csv,
                  "l1,w1,l2,w2,l3,w3,alpha,beta (mm, deg); default: example_genes");
  cmd->add_option("--set", args->overrides,
                  "Override a scenario key: dotted.key=value (repeatable)");
  cmd->add_option("--variant", args->variant,
                  "Robust scenarios: evaluate variant K of the design (as built, placed and met; "
                  "docs/robust.md); default: the design as planned")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--trace", args->trace_path,
                  "Write element poses over time to this file (JSON Lines)");
  cmd->add_option("--svg", args->svg_path,
                  "Draw the design to scale over the object (as built, held with contact forces, "
                  "lift and pull) into this SVG file");
  cmd->add_option("--trace-every", args->trace_every, "Record every Nth step in the trace")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--timeout", args->timeout_s,
                  "Wall-clock limit in seconds (default: the scenario's timeout_s); on expiry "
                  "the timer-penalty result is printed and the exit status is 3")
      ->check(CLI::Range(1e-3, 86400.0));
  cmd->callback([args, &exit_code] { exit_code = run_eval(*args); });
}

}  // namespace gripfarm::cli
