#include "common/robust_objective.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "common/extra_genes.hpp"
#include "common/lift_verdict.hpp"

namespace gripfarm {

namespace {

/// SplitMix64: a portable, fully specified generator, so that a variant is the same on every
/// worker whatever its standard library (std:: distributions are implementation-defined).
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [-1, 1).
  double symmetric() { return static_cast<double>(next() >> 11) * 0x1.0p-52 - 1.0; }
};

double scaled(double factor_pct, double unit) { return 1.0 + factor_pct / 100.0 * unit; }

}  // namespace

Variant draw_variant(const Scenario& s, int k) {
  const std::uint64_t seed = s.robust.seed != 0 ? s.robust.seed : s.seed;
  // Each variant has a stream of its own: variant k does not depend on how many there are.
  SplitMix64 rng{seed * 0x9e3779b97f4a7c15ULL ^
                 (static_cast<std::uint64_t>(k) + 1) * 0xd1b54a32d192ed03ULL};
  rng.next();
  Variant v;
  for (std::size_t i = 0; i < kGeneCount; ++i)
    v.build_factor[i] =
        scaled(s.robust.build_scale * s.robustness.relative_pct[i], rng.symmetric());
  v.offset_mm = s.robust.offset_mm * rng.symmetric();
  v.size_factor = scaled(s.robust.size_pct, rng.symmetric());
  v.mass_factor = scaled(s.robust.mass_pct, rng.symmetric());
  v.mu_factor = scaled(s.robust.mu_pct, rng.symmetric());
  v.youngs_factor = scaled(s.robust.youngs_pct, rng.symmetric());
  return v;
}

VariantCase apply_variant(const Scenario& s, const Genes& genes, const Variant& v) {
  VariantCase c{s, genes};
  std::array<double, kGeneCount> g = genes.to_array();
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    const PhysicalRange& range = kGeneRanges[i];
    g[i] = std::clamp(g[i] * v.build_factor[i], range.min, range.max);
  }
  c.genes = Genes::from_array(g);
  ObjectSpec& o = c.scenario.object;
  o.offset_mm += v.offset_mm;
  o.radius_mm *= v.size_factor;
  o.height_mm *= v.size_factor;
  o.width_mm *= v.size_factor;
  o.edge_radius_mm *= v.size_factor;
  for (auto& p : o.points_mm) {
    p[0] *= v.size_factor;
    p[1] *= v.size_factor;
  }
  o.mass_g *= v.mass_factor;
  o.mu *= v.mu_factor;
  c.scenario.material.youngs_modulus_pa *= v.youngs_factor;
  c.scenario.robust.variants = 0;  // a variant is simulated as a nominal design
  return c;
}

std::vector<double> variant_job_inputs(std::span<const double> design, int k) {
  std::vector<double> out(design.begin(), design.end());
  out.push_back(static_cast<double>(k));
  return out;
}

int variants_per_object(const Scenario& s) { return std::max(s.robust.variants, 1); }

int cases_per_design(const Scenario& s) {
  return static_cast<int>(1 + s.more_objects.size()) * variants_per_object(s);
}

VariantJob split_variant_job(const Scenario& s, std::span<const double> inputs) {
  const auto design = static_cast<std::size_t>(s.dimension);
  if (inputs.size() != design + 1) {
    throw std::invalid_argument("genes: a robust scenario's job has " +
                                std::to_string(design + 1) + " values (the " +
                                std::to_string(design) + " genes, then the variant index), got " +
                                std::to_string(inputs.size()));
  }
  const double k = inputs[design];
  const int cases = cases_per_design(s);
  if (!(k >= 0 && k < cases && k == std::floor(k))) {
    throw std::invalid_argument("genes[" + std::to_string(design) +
                                "]: the variant index must be an integer in [0, " +
                                std::to_string(cases) + "), got " + std::to_string(k));
  }
  return VariantJob{gripper_genes(inputs), {inputs.begin() + kGeneCount, inputs.begin() + design},
                    static_cast<int>(k)};
}

Genes gripper_genes(std::span<const double> design) {
  std::array<double, kGeneCount> g{};
  std::copy_n(design.begin(), std::min(design.size(), kGeneCount), g.begin());
  return Genes::from_array(g);
}

VariantCase case_of(const Scenario& s, const Genes& design, int k) {
  const int per_object = variants_per_object(s);
  const auto object = static_cast<std::size_t>(k / per_object);
  Scenario one = s;
  if (object > 0) one.object = s.more_objects.at(object - 1);
  one.more_objects.clear();
  if (s.robust.enabled()) return apply_variant(one, design, draw_variant(s, k % per_object));
  return VariantCase{std::move(one), design};
}

VariantCase variant_case(const Scenario& s, std::span<const double> inputs) {
  const VariantJob job = split_variant_job(s, inputs);
  if (job.extras.empty()) return case_of(s, job.design, job.index);
  Scenario placed = s;
  apply_extra_genes(placed, job.extras);
  return case_of(placed, job.design, job.index);
}

VariantCase gripper_case(const Scenario& s, std::span<const double> inputs) {
  if (has_cases(s)) return variant_case(s, inputs);
  if (inputs.size() != static_cast<std::size_t>(s.dimension)) {
    throw std::invalid_argument("genes: expected " + std::to_string(s.dimension) +
                                " values, got " + std::to_string(inputs.size()));
  }
  return VariantCase{with_extra_genes(s, inputs), gripper_genes(inputs)};
}

VariantOutcome variant_outcome(const Scenario& variant_scenario, const EvalResult& r) {
  VariantOutcome o;
  o.safety_factor = r.penalised ? 0.0 : r.safety_factor;
  o.lifts = lifts(variant_scenario, r);
  o.fitness = r.fitness;
  o.penalised = r.penalised;
  o.reason = r.reason;
  return o;
}

LiftShare lift_share(int lifting, int total) {
  LiftShare s{lifting, total, 0, 0, 1};
  if (total <= 0) return s;
  // Wilson score interval, z = 1.96: it stays inside [0, 1] and is not empty at 0 or n of n.
  const double n = total, p = lifting / n, z = 1.959963984540054, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n);
  s.share = p;
  s.low = std::max(0.0, centre - half);
  s.high = std::min(1.0, centre + half);
  return s;
}

RobustScore robust_score(const Scenario& s, std::span<const VariantOutcome> outcomes) {
  if (outcomes.empty()) throw std::invalid_argument("robust_score: no variants");
  std::vector<double> factors;
  int lifting = 0;
  double mean_fitness = 0;
  for (const VariantOutcome& o : outcomes) {
    factors.push_back(o.safety_factor);
    lifting += o.lifts;
    mean_fitness += o.fitness / static_cast<double>(outcomes.size());
  }
  std::sort(factors.begin(), factors.end());
  const auto index =
      std::min(factors.size() - 1,
               static_cast<std::size_t>(s.robust.quantile * static_cast<double>(factors.size())));
  RobustScore score;
  score.quantile_safety_factor = factors[index];
  score.lift = lift_share(lifting, static_cast<int>(outcomes.size()));
  EvalResult& r = score.result;
  r.simulated = true;
  r.safety_factor = score.quantile_safety_factor;
  r.f_weight_n = s.object.mass_g * 1e-3 * s.environment.gravity_m_s2;
  r.f_hold_n = score.quantile_safety_factor * r.f_weight_n;
  r.holds_2d = r.f_hold_n >= r.f_weight_n;
  const double m = std::max(0.0, mean_fitness);
  const double by_mean_fitness = std::min(m / (m + s.penalties.no_grip), std::nextafter(1.0, 0.0));
  if (s.robust.score_share) {
    // How many variants do not lift, graded by their mean fitness; never penalised.
    r.penalised = false;
    r.reason = Reason::kNone;
    r.grade = by_mean_fitness;
    r.fitness = r.thesis_fitness =
        static_cast<double>(static_cast<int>(outcomes.size()) - lifting) + by_mean_fitness;
    r.lift = score.quantile_safety_factor >= s.lift_safety;
  } else if (score.quantile_safety_factor * s.penalties.no_grip > 1) {
    r.penalised = false;  // an EvalResult starts as a crash
    r.reason = Reason::kNone;
    r.fitness = r.thesis_fitness = 1 / score.quantile_safety_factor;
    r.lift = score.quantile_safety_factor >= s.lift_safety;
  } else {
    r.penalised = true;
    r.reason = Reason::kNotRobust;
    r.grade = by_mean_fitness;
    r.fitness = r.thesis_fitness = s.penalties.not_robust + r.grade;
  }
  return score;
}

DesignScore design_score(const Scenario& s, std::span<const VariantOutcome> cases) {
  const auto per_object = static_cast<std::size_t>(variants_per_object(s));
  if (cases.size() != static_cast<std::size_t>(cases_per_design(s)))
    throw std::invalid_argument("design_score: one outcome per case needed");
  DesignScore d;
  for (std::size_t o = 0; o * per_object < cases.size(); ++o) {
    const auto mine = cases.subspan(o * per_object, per_object);
    if (s.robust.enabled()) {
      Scenario own = s;  // its weight is the object's own
      if (o > 0) own.object = s.more_objects[o - 1];
      d.per_object.push_back(robust_score(own, mine));
      continue;
    }
    // As planned: the object's one result, as the holding fitness scored it.
    const VariantOutcome& only = mine.front();
    RobustScore one;
    one.quantile_safety_factor = only.safety_factor;
    one.lift = lift_share(only.lifts ? 1 : 0, 1);
    one.result.penalised = only.penalised;
    one.result.reason = only.reason;
    one.result.fitness = one.result.thesis_fitness = only.fitness;
    one.result.safety_factor = only.safety_factor;
    one.result.lift = only.lifts;
    one.result.simulated = true;
    d.per_object.push_back(one);
  }
  const auto worst = std::max_element(d.per_object.begin(), d.per_object.end(),
                                      [](const RobustScore& a, const RobustScore& b) {
                                        return a.result.fitness < b.result.fitness;
                                      });
  d.result = worst->result;
  d.result.lift = std::all_of(d.per_object.begin(), d.per_object.end(),
                              [](const RobustScore& o) { return o.result.lift; });
  return d;
}

}  // namespace gripfarm
