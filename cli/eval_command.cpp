// `gripfarm eval`: evaluates one design on a scenario and prints the result as one JSON object.

#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/commands.hpp"
#include "common/scenario.hpp"
#include "worker/evaluate.hpp"
#include "worker/simulate.hpp"

namespace gripfarm::cli {

namespace {

struct EvalArgs {
  std::string scenario_path;
  std::string genes_csv;
  std::vector<std::string> overrides;
  std::string trace_path;
  int trace_every{10};
};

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
                           {"elements", elements}}
                .dump()
         << '\n';
  }

 private:
  std::ofstream out_;
};

int run_eval(const EvalArgs& args) {
  const Scenario scenario = load_scenario(args.scenario_path, args.overrides);
  EvalResult result;
  if (scenario.is_gripper()) {
    Genes genes;
    if (!args.genes_csv.empty()) {
      genes = Genes::parse_csv(args.genes_csv);
    } else if (scenario.example_genes) {
      genes = *scenario.example_genes;
    } else {
      throw std::invalid_argument(args.scenario_path +
                                  ": no --genes given and the scenario has no example_genes");
    }
    const auto values = genes.to_array();
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      if (values[i] < scenario.bounds.lower[i] || values[i] > scenario.bounds.upper[i]) {
        std::cerr << "gripfarm: warning: " << kGeneNames[i] << " = " << values[i]
                  << " lies outside the scenario bounds [" << scenario.bounds.lower[i] << ", "
                  << scenario.bounds.upper[i] << "]\n";
      }
    }
    std::unique_ptr<JsonlTraceWriter> trace;
    TraceSink sink;
    if (!args.trace_path.empty()) {
      trace = std::make_unique<JsonlTraceWriter>(args.trace_path);
      sink = [&trace](const TraceFrame& f) { trace->write(f); };
    }
    const auto start = std::chrono::steady_clock::now();
    result = simulate_gripper(scenario, genes, sink, args.trace_every);
    result.wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  } else {
    if (args.genes_csv.empty())
      throw std::invalid_argument("--genes is required for objective " + scenario.objective);
    std::vector<double> genes;
    std::stringstream in(args.genes_csv);
    for (std::string field; std::getline(in, field, ',');) {
      std::size_t used = 0;
      double v = 0;
      try {
        v = std::stod(field, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != field.size())
        throw std::invalid_argument("--genes: '" + field + "' is not a number");
      genes.push_back(v);
    }
    result = evaluate(scenario, genes);
  }
  std::cout << to_json(result).dump(2) << std::endl;
  return 0;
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
  cmd->add_option("--trace", args->trace_path,
                  "Write element poses over time to this file (JSON Lines)");
  cmd->add_option("--trace-every", args->trace_every, "Record every Nth step in the trace")
      ->check(CLI::PositiveNumber);
  cmd->callback([args, &exit_code] { exit_code = run_eval(*args); });
}

}  // namespace gripfarm::cli
