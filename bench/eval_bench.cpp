// Median wall time of one gripper evaluation per bundled scenario, over random genes drawn
// uniformly inside each scenario's bounds. Also prints the share of designs that were simulated
// (not rejected by the pre-check), the share of the wall time each phase takes (descent, hold,
// lift, pull), the median over the designs that went through the whole pull-out, how many designs
// had steps whose LCP ODE reported degenerate (solver warnings), and the best design seen.
// Beside the wall time, the medians of the evaluations' CPU time (this thread's): on a shared
// machine the wall time also counts the other processes' turns, the CPU time does not.
//
//   build/bench/eval_bench [samples=200] [--convergence] [--designs FILE] [scenario.json ...]
//
// --convergence also simulates each design at half the time step and prints how many designs
// change status or fitness by more than 2 %: the figure behind the default step.
// --designs FILE writes one line per design (scenario, index, reason or "ok", pulled out or not,
// fitness, F_hold, exactly; steps, CPU ms and each phase's wall ms): two builds' files compared
// line by line show what a change moved.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "common/scenario.hpp"
#include "worker/simulate.hpp"

using gripfarm::Genes;
using gripfarm::kGeneCount;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// This thread's CPU time, ms.
double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  int samples = 200;
  bool convergence = false;
  std::vector<std::string> files;
  std::ofstream designs;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--convergence") {
      convergence = true;
    } else if (arg == "--designs" && i + 1 < argc) {
      designs.open(argv[++i]);
      if (!designs) {
        std::fprintf(stderr, "eval_bench: cannot write %s\n", argv[i]);
        return 2;
      }
    } else if (arg.ends_with(".json")) {
      files.push_back(arg);
    } else {
      samples = std::stoi(arg);
    }
  }
  if (files.empty()) {
    for (const char* name :
         {"cylinder", "sphere", "prism45", "prism30", "prism15", "box", "polygon"}) {
      files.push_back(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json");
    }
  }
  std::printf("%-10s %8s %10s %10s %11s %8s %11s %9s %7s %5s %23s %7s  %s\n", "scenario",
              "samples", "median_ms", "sim_med_ms", "pulled_med", "p90_ms", "pulled_cpu", "simulated",
              "pulled", "ok", "descent/hold/lift/pull %", "warned", "best (fitness: genes)");
  for (const std::string& file : files) {
    const gripfarm::Scenario s = gripfarm::load_scenario(file);
    const gripfarm::Scenario half_step = gripfarm::load_scenario(
        file, {"simulation.time_step_s=" + std::to_string(s.simulation.time_step_s / 2)});
    int compared = 0, status_changed = 0, over_2_percent = 0;
    double worst_change = 0;
    std::mt19937_64 rng(12345);
    std::vector<double> all_ms, simulated_ms, pulled_ms, pulled_cpu_ms;
    int ok = 0;
    double best = 1e300;
    gripfarm::PhaseTimes phases;
    int warned = 0;
    Genes best_genes;
    for (int k = 0; k < samples; ++k) {
      std::array<double, kGeneCount> v{};
      for (std::size_t i = 0; i < kGeneCount; ++i) {
        v[i] = std::uniform_real_distribution<double>(s.bounds.lower[i], s.bounds.upper[i])(rng);
      }
      const Genes g = Genes::from_array(v);
      const auto t0 = std::chrono::steady_clock::now();
      const double cpu0 = thread_cpu_ms();
      const gripfarm::EvalResult r = gripfarm::simulate_gripper(s, g);
      const double cpu_ms = thread_cpu_ms() - cpu0;
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      all_ms.push_back(ms);
      if (designs) {
        char line[240];
        const gripfarm::PhaseTimes& w = r.phase_wall;
        std::snprintf(line, sizeof line, "%s %d %s %d %.17g %.17g %lld %.3f %.2f/%.2f/%.2f/%.2f\n",
                      s.name.c_str(), k, r.penalised ? gripfarm::reason_code(r.reason).c_str() : "ok",
                      r.pullout.done ? 1 : 0, r.fitness, r.f_hold_n, r.steps, cpu_ms,
                      1e3 * w.descent_s, 1e3 * w.hold_s, 1e3 * w.lift_s, 1e3 * w.pull_s);
        designs << line;
      }
      if (convergence && r.simulated) {
        const gripfarm::EvalResult fine = gripfarm::simulate_gripper(half_step, g);
        ++compared;
        if (fine.penalised != r.penalised || fine.reason != r.reason) {
          ++status_changed;
        } else if (!r.penalised) {
          const double change = std::abs(fine.fitness / r.fitness - 1);
          worst_change = std::max(worst_change, change);
          if (change > 0.02) ++over_2_percent;
        }
      }
      if (r.simulated) simulated_ms.push_back(ms);
      if (r.pullout.done) {  // a full evaluation: descent to pull-out
        pulled_ms.push_back(ms);
        pulled_cpu_ms.push_back(cpu_ms);
      }
      warned += r.solver_warnings > 0;
      phases.descent_s += r.phase_wall.descent_s;
      phases.hold_s += r.phase_wall.hold_s;
      phases.lift_s += r.phase_wall.lift_s;
      phases.pull_s += r.phase_wall.pull_s;
      if (!r.penalised) ++ok;
      if (r.fitness < best) {
        best = r.fitness;
        best_genes = g;
      }
    }
    std::sort(all_ms.begin(), all_ms.end());
    const auto bv = best_genes.to_array();
    const double total =
        std::max(1e-12, phases.descent_s + phases.hold_s + phases.lift_s + phases.pull_s);
    char shares[64];
    std::snprintf(shares, sizeof shares, "%.0f/%.0f/%.0f/%.0f", 100 * phases.descent_s / total,
                  100 * phases.hold_s / total, 100 * phases.lift_s / total,
                  100 * phases.pull_s / total);
    std::printf("%-10s %8d %10.2f %10.2f %11.2f %8.2f %11.2f %9zu %7zu %5d %23s %7d  %.3f:",
                s.name.c_str(), samples, median(all_ms), median(simulated_ms), median(pulled_ms),
                all_ms[all_ms.size() * 9 / 10], median(pulled_cpu_ms), simulated_ms.size(),
                pulled_ms.size(), ok, shares, warned, best);
    for (double x : bv) std::printf(" %.2f", x);
    std::printf("\n");
    if (convergence) {
      std::printf(
          "%-10s half step: %d compared, %d changed status, %d ok designs moved > 2%%, worst "
          "%.2f%%\n",
          s.name.c_str(), compared, status_changed, over_2_percent, 100 * worst_change);
    }
  }
  return 0;
}
