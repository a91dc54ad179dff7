#include "coordinator/robustness.hpp"

#include "common/lift_verdict.hpp"
#include "common/robust_objective.hpp"
#include "coordinator/run/robust_designs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace gripfarm {

namespace {

/// Clips to the physical ranges; true if any gene moved.
bool clip_to_physical(GeneVector& genes) {
  bool clipped = false;
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    const double v = std::clamp(genes[i], kGeneRanges[i].min, kGeneRanges[i].max);
    clipped = clipped || v != genes[i];
    genes[i] = v;
  }
  return clipped;
}

/// Uniform in [0, 1) from the engine's top 53 bits (std::uniform_real_distribution differs
/// between standard libraries).
double unit(std::mt19937_64& engine) { return static_cast<double>(engine() >> 11) * 0x1p-53; }

nlohmann::json genes_by_name(const GeneVector& genes) {
  nlohmann::json out = nlohmann::json::object();
  for (std::size_t i = 0; i < genes.size() && i < kGeneCount; ++i)
    out[std::string(kGeneNames[i])] = genes[i];
  return out;
}

std::string fixed(double v, const char* format = "%.4g") {
  char buf[48];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

std::string to_string(RobustnessDesign::Kind kind) {
  switch (kind) {
    case RobustnessDesign::Kind::kNominal:
      return "nominal";
    case RobustnessDesign::Kind::kCorner:
      return "corner";
    case RobustnessDesign::Kind::kSample:
      return "sample";
  }
  return "?";
}

std::vector<RobustnessDesign> robustness_designs(const GeneVector& nominal,
                                                 const RobustnessSpec& spec) {
  if (nominal.size() != kGeneCount) {
    throw std::invalid_argument("robustness: the design has " + std::to_string(nominal.size()) +
                                " genes, not " + std::to_string(kGeneCount));
  }
  check_gene_ranges(Genes::from_array([&] {
                      std::array<double, kGeneCount> a{};
                      std::copy(nominal.begin(), nominal.end(), a.begin());
                      return a;
                    }()),
                    "robustness: the design");
  std::vector<RobustnessDesign> designs;
  designs.reserve(1 + kRobustnessCorners + static_cast<std::size_t>(spec.samples));
  designs.push_back(RobustnessDesign{RobustnessDesign::Kind::kNominal, 0, nominal, false});
  for (int k = 0; k < kRobustnessCorners; ++k) {
    RobustnessDesign d{RobustnessDesign::Kind::kCorner, k, nominal, false};
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      const double dev = spec.deviation(i, nominal[i]);
      d.genes[i] += (k >> i) & 1 ? dev : -dev;
    }
    d.clipped = clip_to_physical(d.genes);
    designs.push_back(std::move(d));
  }
  std::mt19937_64 engine(spec.seed);
  for (int s = 0; s < spec.samples; ++s) {
    RobustnessDesign d{RobustnessDesign::Kind::kSample, s, nominal, false};
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      d.genes[i] += spec.deviation(i, nominal[i]) * (2 * unit(engine) - 1);
    }
    d.clipped = clip_to_physical(d.genes);
    designs.push_back(std::move(d));
  }
  return designs;
}

nlohmann::json robustness_report(const Scenario& scenario,
                                 const std::vector<RobustnessDesign>& designs,
                                 const std::vector<CachedResult>& results) {
  if (designs.empty() || designs.size() != results.size())
    throw std::invalid_argument("robustness report: one result per design needed");
  const double threshold = scenario.lift_threshold;
  auto lifting_result = [&](const CachedResult& r) {
    return lifts(scenario, r.penalised, r.safety_factor, r.fitness);
  };
  auto entry = [&](std::size_t i) {
    const CachedResult& r = results[i];
    return nlohmann::json{
        {"kind", to_string(designs[i].kind)},
        {"index", designs[i].index},
        {"genes", genes_by_name(designs[i].genes)},
        {"fitness", r.fitness},
        {"lift", lifting_result(r)},
        {"safety_factor", r.safety_factor},
        {"status", r.penalised ? "penalty" : "ok"},
        {"reason", r.penalised ? nlohmann::json(reason_code(r.reason)) : nlohmann::json(nullptr)},
        {"clipped", designs[i].clipped},
    };
  };
  nlohmann::json per_design = nlohmann::json::array();
  long long lifting = 0, checked = 0, clipped = 0;
  std::size_t worst = 0;
  for (std::size_t i = 0; i < designs.size(); ++i) {
    per_design.push_back(entry(i));
    if (designs[i].kind == RobustnessDesign::Kind::kNominal) continue;
    ++checked;
    lifting += lifting_result(results[i]) ? 1 : 0;
    clipped += designs[i].clipped ? 1 : 0;
    if (worst == 0 || results[i].fitness > results[worst].fitness) worst = i;
  }
  nlohmann::json deviations = nlohmann::json::object();
  for (std::size_t i = 0; i < kGeneCount; ++i)
    deviations[std::string(kGeneNames[i])] =
        scenario.robustness.deviation(i, designs.front().genes[i]);
  const nlohmann::json& nominal = per_design[0];
  nlohmann::json doc{
      {"share_meeting_verdict",
       checked > 0 ? static_cast<double>(lifting) / static_cast<double>(checked) : 0.0},
      {"samples", scenario.robustness.samples},
      {"corners", kRobustnessCorners},
      {"seed", scenario.robustness.seed},
      {"deviations", deviations},
      {"deviation_mode", scenario.robustness.relative ? "relative" : "absolute"},
      {"lift_threshold", threshold},
      {"lift_safety", scenario.lift_safety},
      {"lifting", lifting},
      {"checked", checked},
      {"clipped", clipped},
      {"nominal",
       {{"genes", nominal["genes"]},
        {"fitness", nominal["fitness"]},
        {"lift", nominal["lift"]},
        {"reason", nominal["reason"]}}},
      {"per_design", per_design},
  };
  if (worst > 0) {
    const nlohmann::json& w = per_design[worst];
    doc["worst"] = {{"genes", w["genes"]},   {"fitness", w["fitness"]}, {"lift", w["lift"]},
                    {"reason", w["reason"]}, {"kind", w["kind"]},       {"index", w["index"]}};
  }
  return doc;
}

std::string robustness_summary(const nlohmann::json& report) {
  const auto& nominal = report["nominal"];
  std::string text = "nominal design: fitness " + fixed(nominal["fitness"].get<double>()) +
                     (nominal["lift"].get<bool>() ? ", lifts" : ", does not lift") +
                     " (lift_threshold " + fixed(report["lift_threshold"].get<double>()) + ")\n";
  std::string box;
  for (std::string_view name : kGeneNames) {  // gene order, not the object's sorted keys
    if (!box.empty()) box += ", ";
    box += std::string(name) + " " + fixed(report["deviations"][std::string(name)].get<double>());
  }
  const long long checked = report["checked"].get<long long>();
  text += "build deviations +-(" + box +
          "): " + std::to_string(report["lifting"].get<long long>()) + " of " +
          std::to_string(checked) + " designs lift (" +
          fixed(100 * report["share_meeting_verdict"].get<double>(), "%.1f") + " %; " +
          std::to_string(report["corners"].get<int>()) + " corners, " +
          std::to_string(report["samples"].get<int>()) + " samples";
  if (report["clipped"].get<long long>() > 0)
    text +=
        ", " + std::to_string(report["clipped"].get<long long>()) + " clipped to physical ranges";
  text += ")\n";
  if (report.contains("worst")) {
    const auto& w = report["worst"];
    std::string genes;
    for (std::string_view name : kGeneNames) {
      if (!genes.empty()) genes += ",";
      genes += fixed(w["genes"][std::string(name)].get<double>(), "%.6g");
    }
    text += "worst: " + w["kind"].get<std::string>() + " " + std::to_string(w["index"].get<int>()) +
            ", fitness " + fixed(w["fitness"].get<double>()) +
            (w["reason"].is_null() ? std::string() : " (" + w["reason"].get<std::string>() + ")") +
            (w["lift"].get<bool>() ? ", lifts" : ", does not lift") + ", genes " + genes + "\n";
  }
  return text;
}

namespace {

/// Ranks 1..n, ties sharing their mean rank.
std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> order(v.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) r[order[k]] = (i + j) / 2.0 + 1;
    i = j + 1;
  }
  return r;
}

/// Spearman's rho: Pearson's correlation of the ranks; 0 when either side is constant.
double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  const std::vector<double> rx = ranks(x), ry = ranks(y);
  const double n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += rx[i] / n;
    my += ry[i] / n;
  }
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (rx[i] - mx) * (ry[i] - my);
    sxx += (rx[i] - mx) * (rx[i] - mx);
    syy += (ry[i] - my) * (ry[i] - my);
  }
  return sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : 0.0;
}

/// The q-quantile of sorted values (lower: the floor(q·n)-th, as the robust score counts).
double lower_quantile(const std::vector<double>& sorted, double q) {
  return sorted[std::min(sorted.size() - 1, static_cast<std::size_t>(q * sorted.size()))];
}

}  // namespace

nlohmann::json held_out_report(const Scenario& scenario, const GeneVector& design,
                               const std::vector<CachedResult>& variant_results) {
  const int n = static_cast<int>(variant_results.size());
  if (n == 0 || n != scenario.robust.variants)
    throw std::invalid_argument("held-out report: one result per variant needed");
  std::vector<double> factors;
  int lifting = 0;
  for (const CachedResult& r : variant_results) {
    const VariantOutcome o = outcome_of(scenario, r);
    factors.push_back(o.safety_factor);
    lifting += o.lifts;
  }
  // Each source's draws, in variant order, signed so that + is "more than nominal".
  std::vector<std::pair<std::string, std::vector<double>>> sources;
  for (std::size_t i = 0; i < kGeneCount; ++i) sources.push_back({"build." + std::string(kGeneNames[i]), {}});
  for (const char* name : {"offset_mm", "size", "mass", "mu", "youngs_modulus"}) sources.push_back({name, {}});
  for (int k = 0; k < n; ++k) {
    const Variant v = draw_variant(scenario, k);
    for (std::size_t i = 0; i < kGeneCount; ++i) sources[i].second.push_back(v.build_factor[i]);
    sources[kGeneCount].second.push_back(std::abs(v.offset_mm));
    sources[kGeneCount + 1].second.push_back(v.size_factor);
    sources[kGeneCount + 2].second.push_back(v.mass_factor);
    sources[kGeneCount + 3].second.push_back(v.mu_factor);
    sources[kGeneCount + 4].second.push_back(v.youngs_factor);
  }
  nlohmann::json sensitivity = nlohmann::json::object();
  std::string worst_source;
  double worst_rho = 0;
  for (const auto& [name, draws] : sources) {
    const double rho = spearman(draws, factors);
    sensitivity[name] = rho;
    if (std::abs(rho) > std::abs(worst_rho)) {
      worst_rho = rho;
      worst_source = name;
    }
  }
  std::vector<double> sorted = factors;
  std::sort(sorted.begin(), sorted.end());
  const LiftShare share = lift_share(lifting, n);
  return nlohmann::json{
      {"design", genes_by_name(design)},
      {"variants", n},
      {"seed", scenario.robust.seed != 0 ? scenario.robust.seed : scenario.seed},
      {"lifting", lifting},
      {"lift_safety", scenario.lift_safety},  // a variant lifts at this safety factor or above
      {"p_lift", share.share},
      {"p_lift_95", {share.low, share.high}},
      {"safety_factor",
       {{"min", sorted.front()},
        {"q10", lower_quantile(sorted, 0.1)},
        {"median", lower_quantile(sorted, 0.5)},
        {"q90", lower_quantile(sorted, 0.9)},
        {"max", sorted.back()}}},
      {"sensitivity_spearman", sensitivity},
      {"hurts_most", worst_source.empty() ? nlohmann::json(nullptr) : nlohmann::json(worst_source)},
      {"safety_factors", factors},
  };
}

nlohmann::json several_objects_report(std::vector<nlohmann::json> reports) {
  if (reports.empty()) throw std::invalid_argument("held-out report: no object checked");
  if (reports.size() == 1) return std::move(reports.front());
  std::size_t worst = 0;
  const auto key = [&](std::size_t j) {
    return std::pair{reports[j].at("p_lift").get<double>(),
                     reports[j].at("safety_factor").at("q10").get<double>()};
  };
  for (std::size_t j = 1; j < reports.size(); ++j)
    if (key(j) < key(worst)) worst = j;
  nlohmann::json doc = reports[worst];
  doc["worst_object"] = worst;
  doc["objects"] = reports;
  return doc;
}

std::string held_out_summary(const nlohmann::json& report) {
  if (report.contains("objects")) {
    std::string text;
    for (const auto& one : report["objects"]) {
      const auto& o = one["object"];
      text += "object " + std::to_string(o["index"].get<int>()) + " (" +
              o["type"].get<std::string>() + ", " + fixed(o["mass_g"].get<double>(), "%.4g") +
              " g): ";
      nlohmann::json alone = one;
      alone.erase("object");
      text += held_out_summary(alone);
    }
    return text + "worst: object " + std::to_string(report["worst_object"].get<int>()) + "\n";
  }
  const auto& sf = report["safety_factor"];
  std::string text = std::to_string(report["lifting"].get<int>()) + " of " +
                     std::to_string(report["variants"].get<int>()) +
                     " held-out variants lift: P(lift) " +
                     fixed(report["p_lift"].get<double>(), "%.3f") + " (95 % interval " +
                     fixed(report["p_lift_95"][0].get<double>(), "%.3f") + " to " +
                     fixed(report["p_lift_95"][1].get<double>(), "%.3f") + ")\n";
  text += "safety factor: min " + fixed(sf["min"].get<double>()) + ", 10 % " +
          fixed(sf["q10"].get<double>()) + ", median " + fixed(sf["median"].get<double>()) +
          ", 90 % " + fixed(sf["q90"].get<double>()) + ", max " + fixed(sf["max"].get<double>()) +
          "\n";
  if (!report["hurts_most"].is_null()) {
    const std::string source = report["hurts_most"].get<std::string>();
    text += "hurts most: " + source + " (Spearman rho " +
            fixed(report["sensitivity_spearman"][source].get<double>(), "%.2f") +
            " with the safety factor)\n";
  }
  return text;
}

}  // namespace gripfarm
