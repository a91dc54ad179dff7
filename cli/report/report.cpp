#include "cli/report/report.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>

#include "cli/report/build_sheet.hpp"
#include "cli/report/gripper_drawing.hpp"
#include "cli/report/plots.hpp"
#include "cli/report/run_data.hpp"
#include "cli/report/svg.hpp"
#include "common/build_info.hpp"
#include "common/extra_genes.hpp"
#include "common/robust_objective.hpp"
#include "coordinator/optimizers/algorithms.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm::report {

std::string report_build_version() { return build_info_text(); }

namespace {

/// The fitness at or below which a design lifts: the thesis kind's lift_threshold; for the
/// holding kind F_weight / F_hold <= 1 / lift_safety (a design that passed every check).
double lift_fitness(const Scenario& s) {
  if (!s.is_gripper()) return 0;
  if (s.fitness_kind == FitnessKind::kThesis) return s.lift_threshold;
  return s.lift_safety > 0 ? 1 / s.lift_safety : 0;
}


constexpr const char* kStyle = R"(
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#222;margin:0;background:#f6f7f9}
main{max-width:1000px;margin:0 auto;padding:16px 24px 48px;background:#fff}
h1{font-size:22px;margin:8px 0 4px}h2{font-size:17px;margin:28px 0 8px;border-bottom:1px solid #ddd;padding-bottom:4px}
.gf-note{color:#8a5a00;background:#fff6e0;padding:6px 10px;border-radius:4px}
.gf-table{border-collapse:collapse;margin:6px 16px 10px 0;font-size:13px}
.gf-table th,.gf-table td{border:1px solid #ddd;padding:3px 8px;text-align:left;vertical-align:top}
.gf-table caption{text-align:left;font-weight:600;padding:2px 0}
.gf-cols{display:flex;flex-wrap:wrap;align-items:flex-start}
.gf-verdict-yes{color:#1b7a3a;font-weight:600}.gf-verdict-no{color:#b02a2a;font-weight:600}
svg{font:11px sans-serif;max-width:100%;height:auto}
.gf-axes line{stroke:#444}.gf-axes line.gf-grid{stroke:#e6e6e6}.gf-axes text{fill:#444}
.gf-best{fill:none;stroke:#0a58ca;stroke-width:2}.gf-mean{fill:none;stroke:#888;stroke-width:1.2;stroke-dasharray:4 3}
.gf-threshold{stroke:#b02a2a;stroke-dasharray:6 3}.gf-small{font-size:10px;fill:#555}
.gf-bounds{fill:#fafafa;stroke:#ccc}.gf-band{fill:#9ec5fe;opacity:.7}.gf-median{fill:none;stroke:#0a58ca;stroke-width:1.2}
.gf-bar{fill:#6c8ebf}.gf-none{fill:#b9b9b9}.gf-axisline{stroke:#444}
)";

std::string yes_no(bool v) {
  return v ? "<span class=\"gf-verdict-yes\">yes</span>"
           : "<span class=\"gf-verdict-no\">no</span>";
}

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

std::string json_number(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j.at(key).is_number()) return "–";
  return sig(j.at(key).get<double>());
}

/// The best design re-simulated, or nothing (not a gripper run, no result yet).
struct BestDesign {
  Genes genes;
  Scenario placed;  ///< the run's scenario with the design's extra genes applied
  SimulatedDesign sim;
};

std::string settings_html(const RunData& run, const BestDesign* best) {
  const Scenario& s = run.scenario;
  const nlohmann::json& r = run.result;
  std::string h = "<table class=\"gf-table\" id=\"table-settings\">";
  auto row = [&](const std::string& name, const std::string& value) {
    h += "<tr><th>" + esc(name) + "</th><td>" + value + "</td></tr>";
  };
  std::string object = esc(to_string(s.object.type));
  if (s.is_gripper()) {
    object += ", " + sig(s.object.mass_g) + " g, μ " + sig(s.object.mu);
    if (s.object.type == ObjectType::kCylinder || s.object.type == ObjectType::kSphere)
      object += ", radius " + sig(s.object.radius_mm) + " mm";
  }
  row("scenario", esc(s.name) + (s.is_gripper() ? " (object: " + object + ")"
                                                : " (objective " + esc(s.objective) + ")"));
  row("seed", std::to_string(s.seed));
  row("algorithm", esc(s.ga.algorithm) + " — " +
                       esc(algorithm_named(s.ga.algorithm).description));
  const long long budget = s.ga.max_evaluations > 0
                               ? s.ga.max_evaluations
                               : static_cast<long long>(s.ga.population_size) * s.ga.generations;
  row("budget", "population " + std::to_string(s.ga.population_size) + " × " +
                    std::to_string(s.ga.generations) + " generations (" + std::to_string(budget) +
                    " evaluations at most)");
  row("build", esc(report_build_version()));
  if (!run.run_id.empty()) row("run id", esc(run.run_id));
  std::string status;
  if (r.is_object()) {
    status = "finished (" + esc(r.value("stop_reason", std::string("?"))) + ")";
  } else {
    status = "in progress, or stopped before the end (no result.json yet)";
  }
  const long long told = run.history.empty() ? 0 : run.history.back().evaluations;
  status += "; " + std::to_string(run.history.size()) + " generations, " + std::to_string(told) +
            " evaluations told, " + std::to_string(run.jobs.size()) + " designs simulated";
  row("status", status);
  if (run.best_genes) row("best fitness", sig(run.best_fitness, 6));
  if (best != nullptr) {
    const EvalResult& e = best->sim.result;
    const bool holding = s.fitness_kind == FitnessKind::kHolding;
    const std::string rule =
        holding ? "F_hold " + std::string(e.lift ? "≥ " : "< ") + "lift_safety " +
                      sig(s.lift_safety) + " × F_weight"
                : "fitness " + sig(e.fitness, 6) + (e.lift ? " ≤ " : " > ") + "lift_threshold " +
                      sig(s.lift_threshold);
    row("verdict (lift)", yes_no(e.lift) + " (" + rule + ", fitness.kind " +
                              esc(to_string(s.fitness_kind)) + ", contact.model " +
                              esc(to_string(s.contact.model)) +
                              (e.penalised ? ", penalised: " + esc(reason_code(e.reason)) : "") +
                              ")");
    row("F_hold", sig(e.f_hold_n) + " N (F_weight " + sig(e.f_weight_n) +
                      " N; holds in 2D: " + yes_no(e.holds_2d) + ")");
    row("safety factor", sig(e.safety_factor) + " (F_hold / F_weight)");
    row("robot's push", sig(e.peak_push_n) + " N at most (environment.max_push_n " +
                            sig(s.environment.max_push_n) + " N)");
    row("largest strain",
        sig(100 * e.strain.max_strain) + " % (" + sig(e.strain.max_stress_pa / 1e6) + " MPa; " +
            (e.strain.phase.empty() ? std::string("never bent")
                                    : esc(e.strain.phase) + ", " + esc(e.strain.side) +
                                          " joint " + std::to_string(e.strain.joint)) +
            "; material.max_strain " + sig(100 * s.material.max_strain) + " %)");
  } else if (r.is_object()) {
    row("verdict (lift)",
        r.contains("lift") && r["lift"].is_boolean() ? yes_no(r["lift"].get<bool>()) : "–");
    row("F_hold", json_number(r, "f_hold_n") + " N");
    row("safety factor", json_number(r, "safety_factor"));
  }
  if (run.best_genes) {
    const std::vector<std::string> names = gene_names(s);
    std::string genes;
    for (std::size_t i = 0; i < run.best_genes->size() && i < names.size(); ++i)
      genes += (i ? ", " : "") + esc(names[i]) + " " + sig((*run.best_genes)[i], 5);
    row("best genes", genes);
  }
  if (run.skipped_lines > 0)
    row("skipped", std::to_string(run.skipped_lines) +
                       " torn or damaged lines of the journal/history (being written, or damaged)");
  return h + "</table>";
}

/// "0.766 [0.710, 0.813]" from a p_lift and its p_lift_95.
std::string share_with_interval(const nlohmann::json& j) {
  std::string text = json_number(j, "p_lift");
  if (j.contains("p_lift_95") && j["p_lift_95"].is_array() && j["p_lift_95"].size() == 2 &&
      j["p_lift_95"][0].is_number() && j["p_lift_95"][1].is_number())
    text += " [" + sig(j["p_lift_95"][0].get<double>()) + ", " +
            sig(j["p_lift_95"][1].get<double>()) + "] (95 %)";
  return text;
}

/// The first-try objective's account (docs/robust.md): the best's variants from result.json,
/// each object's score, and the held-out check when held-out.json exists.
std::string first_try_html(const RunData& run) {
  std::string h = "<table class=\"gf-table\" id=\"table-first-try\">";
  auto row = [&](const std::string& name, const std::string& value) {
    h += "<tr><th>" + esc(name) + "</th><td>" + value + "</td></tr>";
  };
  if (run.result.is_object() && run.result.contains("robust") && run.result["robust"].is_object()) {
    const auto& rb = run.result["robust"];
    row("variants per object", json_number(rb, "variants") + ", score " +
                                   esc(rb.value("score", std::string("quantile"))) + ", quantile " +
                                   json_number(rb, "quantile"));
    if (rb.contains("p_lift")) {
      row("the best's variants: lifting", json_number(rb, "lifting") + " of " +
                                              json_number(rb, "variants") +
                                              ", P(lift) " + share_with_interval(rb));
      row("safety factor at the quantile", json_number(rb, "safety_factor_quantile"));
    }
  }
  if (run.result.is_object() && run.result.contains("objects") && run.result["objects"].is_array()) {
    for (const auto& o : run.result["objects"]) {
      if (!o.is_object()) continue;
      std::string value = "fitness " + json_number(o, "fitness") + ", safety factor " +
                          json_number(o, "safety_factor") + ", " +
                          (o.value("lift", false) ? "lifts" : "does not lift");
      if (o.contains("p_lift")) value += ", P(lift) " + share_with_interval(o);
      row("object " + esc(o.value("type", std::string("?"))) + " " + json_number(o, "mass_g") +
              " g",
          value);
    }
  }
  if (run.held_out.is_object()) {
    const auto& ho = run.held_out;
    row("held-out variants", json_number(ho, "variants") + " (seed " + json_number(ho, "seed") +
                                 "): " + json_number(ho, "lifting") + " lift, P(lift) " +
                                 share_with_interval(ho));
    if (ho.contains("safety_factor") && ho["safety_factor"].is_object()) {
      const auto& sf = ho["safety_factor"];
      row("held-out safety factor", "min " + json_number(sf, "min") + ", 10 % " +
                                        json_number(sf, "q10") + ", median " +
                                        json_number(sf, "median") + ", 90 % " +
                                        json_number(sf, "q90") + ", max " + json_number(sf, "max"));
    }
    if (ho.contains("hurts_most") && ho["hurts_most"].is_string())
      row("hurts most (Spearman rho with the safety factor)",
          esc(ho["hurts_most"].get<std::string>()));
    // A run on several objects: each object's check; the rows above are its worst object's.
    if (ho.contains("objects") && ho["objects"].is_array()) {
      for (const auto& one : ho["objects"]) {
        if (!one.is_object() || !one.contains("object") || !one["object"].is_object()) continue;
        const auto& o = one["object"];
        row("held-out object " + json_number(o, "index") + " (" +
                esc(o.value("type", std::string("?"))) + " " + json_number(o, "mass_g") + " g)",
            json_number(one, "lifting") + " lift, P(lift) " + share_with_interval(one));
      }
    }
  }
  return h + "</table>";
}

std::string robustness_html(const nlohmann::json& rb) {
  std::string h = "<table class=\"gf-table\" id=\"table-robustness\">";
  auto row = [&](const std::string& name, const std::string& value) {
    h += "<tr><th>" + esc(name) + "</th><td>" + value + "</td></tr>";
  };
  row("share of perturbed designs meeting the verdict", json_number(rb, "share_meeting_verdict"));
  row("samples", json_number(rb, "samples"));
  if (rb.contains("deviations") && rb["deviations"].is_object()) {
    std::string d;
    for (const auto& [gene, dev] : rb["deviations"].items())
      d += esc(gene) + " ±" + (dev.is_number() ? sig(dev.get<double>()) : esc(dev.dump())) + "; ";
    row("deviations", d);
  }
  if (rb.contains("worst") && rb["worst"].is_object()) {
    const auto& w = rb["worst"];
    std::string genes;
    if (w.contains("genes") && w["genes"].is_object()) {
      for (const auto& [gene, v] : w["genes"].items())
        genes += esc(gene) + " " + (v.is_number() ? sig(v.get<double>(), 5) : esc(v.dump())) + ", ";
    }
    row("worst sample",
        genes + "fitness " + json_number(w, "fitness") + ", lift " +
            (w.contains("lift") && w["lift"].is_boolean() ? yes_no(w["lift"].get<bool>()) : "–"));
  }
  return h + "</table>";
}

}  // namespace

ReportFiles write_report(const std::string& run_dir) {
  const RunData run = load_run(run_dir);
  const Scenario& s = run.scenario;
  ReportFiles files{run_dir + "/report.html", ""};

  std::optional<BestDesign> best;
  // A design that timed out or crashed is not simulated again here (it would again).
  const bool unfinished = run.best_reason == "timeout" || run.best_reason == "crashed" ||
                          run.best_reason == "lost";
  if (s.is_gripper() && run.best_genes &&
      run.best_genes->size() == static_cast<std::size_t>(s.dimension) && !unfinished) {
    BestDesign b;
    b.genes = gripper_genes(*run.best_genes);
    b.placed = with_extra_genes(s, *run.best_genes);
    b.sim = simulate_design(b.placed, b.genes);
    best = std::move(b);
  }

  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
      "<title>GripFarm run report: " +
      esc(s.name) + "</title><style>" + kStyle + "</style></head><body><main>";
  html += "<h1>GripFarm run report: " + esc(s.name) + "</h1><p>" + esc(run_dir) + " — written " +
          now_utc() + " by " + esc(report_build_version()) + "</p>";
  if (!run.scenario_note.empty()) html += "<p class=\"gf-note\">" + esc(run.scenario_note) + "</p>";
  if (unfinished)
    html += "<p class=\"gf-note\">The best design so far ended as " + esc(run.best_reason) +
            ": not simulated again for the drawing.</p>";
  html += "<section id=\"settings\"><h2>Run</h2>" + settings_html(run, best ? &*best : nullptr) +
          "</section>";
  html += "<section id=\"fitness\"><h2>Fitness per generation</h2>" +
          fitness_history_svg(run.history, lift_fitness(s)) + "</section>";
  if (best) {
    html += "<section id=\"gripper\"><h2>The best gripper, to scale</h2>" +
            design_figure_svg(best->placed, best->genes, best->sim, "design") + "</section>";
  }
  html +=
      "<section id=\"genes\"><h2>Population spread per gene</h2><p>Each panel: the designs "
      "simulated in each generation, normalised to the gene's bounds (bottom: lower, top: "
      "upper); band from the smallest to the largest value, line: the median.</p>" +
      gene_spread_svg(run) + "</section>";
  html += "<section id=\"evaluations\"><h2>Evaluations</h2>" + wall_time_histogram_svg(run) +
          worker_timeline_svg(run) + "<h3>Outcomes and penalty reasons</h3>" +
          reasons_table_html(run) + "</section>";
  if (best) {
    nlohmann::json design = {{"run_dir", run_dir},
                             {"fitness", best->sim.result.fitness},
                             {"lift", best->sim.result.lift},
                             {"f_hold_n", best->sim.result.f_hold_n},
                             {"safety_factor", best->sim.result.safety_factor},
                             {"finished", run.result.is_object()}};
    const nlohmann::json sheet = build_sheet(best->placed, best->genes, design);
    files.build = run_dir + "/build.json";
    write_file_atomically(files.build, sheet.dump(2) + "\n");
    html +=
        "<section id=\"build-sheet\"><h2>Build sheet</h2><p>Also in build.json beside this "
        "report (docs/report.md).</p>" +
        build_sheet_html(sheet) + "</section>";
  }
  const bool first_try = run.held_out.is_object() ||
                         (run.result.is_object() &&
                          (run.result.contains("robust") || run.result.contains("objects")));
  if (first_try) {
    html += "<section id=\"first-try\"><h2>First try</h2><p>The best design on its variants and "
            "objects (docs/robust.md).</p>" + first_try_html(run);
    if (run.held_out.is_object()) {
      const double lift_safety = run.held_out.contains("lift_safety") &&
                                         run.held_out["lift_safety"].is_number()
                                     ? run.held_out["lift_safety"].get<double>()
                                     : s.lift_safety;
      html += "<h3>Held-out safety factors</h3>" + held_out_svg(run.held_out, lift_safety) +
              sensitivity_table_html(run.held_out);
    }
    html += "</section>";
  }
  if (run.robustness.is_object()) {
    html += "<section id=\"robustness\"><h2>Robustness</h2>" + robustness_html(run.robustness) +
            "</section>";
  }
  html += "</main></body></html>\n";
  write_file_atomically(files.html, html);
  return files;
}

}  // namespace gripfarm::report
