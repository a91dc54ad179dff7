#include "cli/report/plots.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <nlohmann/json.hpp>

#include "cli/report/svg.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm::report {

namespace {

std::string svg_open(const std::string& id, double w, double h) {
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"gf-figure gf-plot\" id=\"" + id +
         "\" viewBox=\"0 0 " + num(w) + " " + num(h) + "\" width=\"" + num(w) + "\" height=\"" +
         num(h) + "\">";
}

std::string polyline(const std::string& cls, const std::vector<double>& xs,
                     const std::vector<double>& ys, const Axis& x, const Axis& y,
                     const std::string& data = "") {
  std::string pts;
  for (std::size_t i = 0; i < xs.size(); ++i)
    pts += num(x(xs[i]), 2) + "," + num(y(ys[i]), 2) + " ";
  return "<polyline class=\"" + cls + "\" points=\"" + pts + "\"" + data + "/>";
}

/// How many of `values` fall in each of `bins` equal bins over [0, top] (the last one closed).
std::vector<int> bin_counts(const std::vector<double>& values, double top, int bins) {
  std::vector<int> count(static_cast<std::size_t>(bins), 0);
  for (double v : values) count[std::min(bins - 1, static_cast<int>(v / top * bins))]++;
  return count;
}

/// The bars of bin_counts(values, top, count.size()), each with its count and its bin's ends
/// (data-from, data-to) for a reader of the file; empty bins are not drawn.
std::string histogram_bars(const std::vector<int>& count, double top, const Axis& x,
                           const Axis& y) {
  const int bins = static_cast<int>(count.size());
  std::string s;
  for (int b = 0; b < bins; ++b) {
    if (count[b] == 0) continue;
    const double from = top * b / bins, to = top * (b + 1) / bins;
    const double x0 = x(from), x1 = x(to);
    s += "<rect class=\"gf-bar\" data-count=\"" + std::to_string(count[b]) + "\" data-from=\"" +
         sig(from, 8) + "\" data-to=\"" + sig(to, 8) + "\" x=\"" + num(x0, 2) + "\" y=\"" +
         num(y(count[b]), 2) + "\" width=\"" + num(std::max(0.5, x1 - x0 - 1), 2) +
         "\" height=\"" + num(y(0) - y(count[b]), 2) + "\"/>";
  }
  return s;
}

const char* kind_colour(const std::string& kind) {
  if (kind == "ok") return "#2e8b57";
  if (kind == "penalty") return "#d9a400";
  if (kind == "timeout") return "#d9534f";
  return "#7b2cbf";  // crashed
}

}  // namespace

std::string fitness_history_svg(const std::vector<HistoryRow>& history, double threshold) {
  const double w = 720, h = 320;
  std::string s = svg_open("plot-fitness", w, h);
  if (history.empty()) {
    return s + "<text x=\"20\" y=\"40\">No generation has ended yet.</text></svg>";
  }
  std::vector<double> gens, best, mean;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const HistoryRow& r : history) {
    gens.push_back(r.generation);
    best.push_back(r.best);
    mean.push_back(r.mean);
    for (double v : {r.best, r.mean}) {
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
  }
  if (threshold > 0) {
    lo = std::min(lo, threshold);
    hi = std::max(hi, threshold);
  }
  const bool log = lo > 0 && hi / lo > 100;
  if (!(hi > lo)) {
    hi = lo + 1;
    lo -= 1;
  }
  if (log) {
    lo = std::pow(10.0, std::floor(std::log10(lo)));
    hi = std::pow(10.0, std::ceil(std::log10(hi)));
  } else {
    const double pad = (hi - lo) * 0.05;
    lo -= pad;
    hi += pad;
  }
  const Axis x{gens.front(), std::max(gens.back(), gens.front() + 1), 70, w - 20, false};
  const Axis y{lo, hi, h - 50, 20, log};
  s += axes_svg(x, y, "generation", log ? "fitness (log scale)" : "fitness");
  s += "<g data-log=\"" + std::string(log ? "1" : "0") + "\">";
  std::string data_best = " data-values=\"";
  for (double v : best) data_best += sig(v, 8) + " ";
  data_best += "\"";
  s += polyline("gf-mean", gens, mean, x, y);
  s += polyline("gf-best", gens, best, x, y, data_best);
  if (threshold > 0) {
    s += "<line class=\"gf-threshold\" x1=\"" + num(x.px_lo) + "\" x2=\"" + num(x.px_hi) +
         "\" y1=\"" + num(y(threshold)) + "\" y2=\"" + num(y(threshold)) + "\" data-value=\"" +
         sig(threshold, 8) + "\"/><text class=\"gf-small\" x=\"" + num(x.px_hi - 4) + "\" y=\"" +
         num(y(threshold) - 4) + "\" text-anchor=\"end\">fitness " + sig(threshold) +
         ": lifts at or below</text>";
  }
  s += "</g><g class=\"gf-key\"><line class=\"gf-best\" x1=\"80\" y1=\"12\" x2=\"100\" y2=\"12\"/>"
       "<text x=\"104\" y=\"16\">best of the generation (last " +
       sig(best.back()) +
       ")</text><line class=\"gf-mean\" x1=\"340\" y1=\"12\" x2=\"360\" y2=\"12\"/>"
       "<text x=\"364\" y=\"16\">mean of the generation</text></g>";
  return s + "</svg>";
}

std::string gene_spread_svg(const RunData& run) {
  const std::vector<std::string> names = gene_names(run.scenario);
  const std::size_t n = names.size();
  int last_gen = -1;
  for (const JobRecord& j : run.jobs) last_gen = std::max(last_gen, j.generation);
  const std::size_t cols = 4, rows = (std::min<std::size_t>(n, 16) + cols - 1) / cols;
  const double cell_w = 180, cell_h = 110, w = cols * cell_w, h = rows * cell_h + 10;
  std::string s = svg_open("plot-genes", w, h);
  if (last_gen < 0) return s + "<text x=\"20\" y=\"40\">No generation has ended yet.</text></svg>";
  // values[gene][generation] = normalised values of that generation's designs
  std::vector<std::vector<std::vector<double>>> values(
      n, std::vector<std::vector<double>>(static_cast<std::size_t>(last_gen) + 1));
  for (const JobRecord& j : run.jobs) {
    if (j.generation < 0 || j.genes.size() != n) continue;
    for (std::size_t g = 0; g < n; ++g) {
      const double lo = run.scenario.bounds.lower[g], hi = run.scenario.bounds.upper[g];
      values[g][static_cast<std::size_t>(j.generation)].push_back((j.genes[g] - lo) / (hi - lo));
    }
  }
  for (std::size_t g = 0; g < std::min<std::size_t>(n, 16); ++g) {
    const double left = static_cast<double>(g % cols) * cell_w,
                 top = static_cast<double>(g / cols) * cell_h;
    const Axis x{0, std::max(1.0, static_cast<double>(last_gen)), left + 34, left + cell_w - 8,
                 false};
    const Axis y{0, 1, top + cell_h - 24, top + 16, false};
    s += "<g class=\"gf-gene\" data-gene=\"" + esc(names[g]) + "\" data-lower=\"" +
         sig(run.scenario.bounds.lower[g], 8) + "\" data-upper=\"" +
         sig(run.scenario.bounds.upper[g], 8) + "\">";
    s += "<rect class=\"gf-bounds\" x=\"" + num(x.px_lo) + "\" y=\"" + num(y.px_hi) +
         "\" width=\"" + num(x.px_hi - x.px_lo) + "\" height=\"" + num(y.px_lo - y.px_hi) + "\"/>";
    std::string upper, lower, median;
    for (int gen = 0; gen <= last_gen; ++gen) {
      std::vector<double>& v = values[g][static_cast<std::size_t>(gen)];
      if (v.empty()) continue;
      std::sort(v.begin(), v.end());
      const double px = x(gen);
      upper += num(px, 2) + "," + num(y(v.back()), 2) + " ";
      lower = num(px, 2) + "," + num(y(v.front()), 2) + " " + lower;
      median += num(px, 2) + "," + num(y(v[v.size() / 2]), 2) + " ";
    }
    s += "<polygon class=\"gf-band\" points=\"" + upper + lower + "\"/>";
    s += "<polyline class=\"gf-median\" points=\"" + median + "\"/>";
    s += "<text x=\"" + num(left + 34) + "\" y=\"" + num(top + 12) + "\">" + esc(names[g]) + " [" +
         sig(run.scenario.bounds.lower[g], 3) + ", " + sig(run.scenario.bounds.upper[g], 3) +
         "]</text>";
    s += "<text class=\"gf-small\" x=\"" + num(left + 30) + "\" y=\"" + num(y.px_lo) +
         "\" text-anchor=\"end\">lo</text><text class=\"gf-small\" x=\"" + num(left + 30) +
         "\" y=\"" + num(y.px_hi + 8) + "\" text-anchor=\"end\">hi</text>";
    s += "<text class=\"gf-small\" x=\"" + num(x.px_hi) + "\" y=\"" + num(y.px_lo + 12) +
         "\" text-anchor=\"end\">gen " + std::to_string(last_gen) + "</text></g>";
  }
  return s + "</svg>";
}

std::string wall_time_histogram_svg(const RunData& run) {
  const double w = 720, h = 260;
  std::string s = svg_open("plot-walltime", w, h);
  std::vector<double> t;
  for (const JobRecord& j : run.jobs) {
    if (j.has_result && std::isfinite(j.wall_time_s)) t.push_back(j.wall_time_s);
  }
  if (t.empty()) return s + "<text x=\"20\" y=\"40\">No evaluation has finished yet.</text></svg>";
  std::sort(t.begin(), t.end());
  const double top = std::max(t.back(), 1e-6);
  const std::vector<int> count = bin_counts(t, top, 40);
  const int peak = *std::max_element(count.begin(), count.end());
  const Axis x{0, top, 70, w - 20, false};
  const Axis y{0, static_cast<double>(peak), h - 50, 20, false};
  s += axes_svg(x, y, "wall time per evaluation (s)", "evaluations");
  s += histogram_bars(count, top, x, y);
  s += "<text x=\"" + num(w - 20) + "\" y=\"16\" text-anchor=\"end\">" + std::to_string(t.size()) +
       " evaluations; median " + sig(t[t.size() / 2], 3) + " s, longest " + sig(t.back(), 3) +
       " s</text>";
  return s + "</svg>";
}

std::string worker_timeline_svg(const RunData& run) {
  std::vector<std::string> workers;
  for (const ResultEvent& e : run.events) {
    if (std::find(workers.begin(), workers.end(), e.worker) == workers.end())
      workers.push_back(e.worker);
  }
  const double row_h = 18, w = 720, h = 60 + row_h * static_cast<double>(workers.size());
  std::string s = svg_open("plot-timeline", w, h);
  if (run.events.empty())
    return s + "<text x=\"20\" y=\"40\">No evaluation has finished yet.</text></svg>";
  const bool stamped = std::all_of(run.events.begin(), run.events.end(),
                                   [](const ResultEvent& e) { return e.t.has_value(); });
  struct Segment {
    double from, to;
    std::string kind;
  };
  std::vector<std::vector<Segment>> rows(workers.size());
  std::vector<double> busy(workers.size(), 0.0);
  double t0 = std::numeric_limits<double>::infinity(), t_end = 0;
  if (stamped) {
    for (const ResultEvent& e : run.events) t0 = std::min(t0, *e.t - e.wall_time_s);
  }
  for (const ResultEvent& e : run.events) {
    const auto r = static_cast<std::size_t>(std::find(workers.begin(), workers.end(), e.worker) -
                                            workers.begin());
    const double wall = std::max(0.0, e.wall_time_s);
    const double to = stamped ? *e.t - t0 : busy[r] + wall;
    const double from = to - wall;
    busy[r] += wall;
    t_end = std::max(t_end, to);
    auto& row = rows[r];
    if (!row.empty() && row.back().kind == e.kind && from - row.back().to <= 1e-3 * (to + 1))
      row.back().to = std::max(row.back().to, to);
    else
      row.push_back({from, to, e.kind});
  }
  const Axis x{0, std::max(t_end, 1e-6), 150, w - 20, false};
  const double axis_y = 30 + row_h * static_cast<double>(workers.size());
  s += "<g data-stamped=\"" + std::string(stamped ? "1" : "0") + "\">";
  for (std::size_t r = 0; r < workers.size(); ++r) {
    const double y = 26 + row_h * static_cast<double>(r);
    s += "<g class=\"gf-worker\" data-worker=\"" + esc(workers[r]) + "\" data-busy-s=\"" +
         sig(busy[r], 6) + "\"><text x=\"144\" y=\"" + num(y + 12) + "\" text-anchor=\"end\">" +
         esc(workers[r]) + "</text>";
    for (const Segment& g : rows[r]) {
      s += "<rect class=\"gf-seg gf-" + g.kind + "\" data-from-s=\"" + sig(g.from, 8) +
           "\" data-to-s=\"" + sig(g.to, 8) + "\" fill=\"" + kind_colour(g.kind) + "\" x=\"" +
           num(x(g.from), 2) + "\" y=\"" + num(y) + "\" width=\"" +
           num(std::max(0.4, x(g.to) - x(g.from)), 2) + "\" height=\"" + num(row_h - 4) + "\"/>";
    }
    s += "</g>";
  }
  s += "</g><line class=\"gf-axisline\" x1=\"150\" x2=\"" + num(w - 20) + "\" y1=\"" + num(axis_y) +
       "\" y2=\"" + num(axis_y) + "\"/>";
  for (double t : linear_ticks(0, x.hi)) {
    s += "<text class=\"gf-small\" x=\"" + num(x(t)) + "\" y=\"" + num(axis_y + 12) +
         "\" text-anchor=\"middle\">" + sig(t, 3) + "</text>";
  }
  s += "<text x=\"150\" y=\"" + num(axis_y + 26) + "\">" +
       std::string(stamped ? "time since the first evaluation started (s, journal time stamps)"
                           : "busy time per worker (s): no time stamps in the journal, so each "
                             "worker's evaluations are laid end to end") +
       "</text><g class=\"gf-key\">";
  double kx = 150;
  for (const char* kind : {"ok", "penalty", "timeout", "crashed"}) {
    s += "<rect x=\"" + num(kx) + "\" y=\"6\" width=\"10\" height=\"10\" fill=\"" +
         kind_colour(kind) + "\"/><text x=\"" + num(kx + 14) + "\" y=\"15\">" + kind + "</text>";
    kx += 90;
  }
  return s + "</g></svg>";
}

std::string reasons_table_html(const RunData& run) {
  std::map<std::string, long long> counts;
  long long finals = 0;
  for (const JobRecord& j : run.jobs) {
    if (!j.has_result) continue;
    ++finals;
    ++counts[j.reason.empty() ? "(ok)" : j.reason];
  }
  std::vector<std::pair<std::string, long long>> sorted(counts.begin(), counts.end());
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  std::string h =
      "<table class=\"gf-table\" id=\"table-reasons\"><tr><th>outcome / reason</th>"
      "<th>evaluations</th><th>share</th></tr>";
  for (const auto& [reason, count] : sorted) {
    h += "<tr data-reason=\"" + esc(reason) + "\" data-count=\"" + std::to_string(count) +
         "\"><td>" + esc(reason) + "</td><td>" + std::to_string(count) + "</td><td>" +
         num(100.0 * static_cast<double>(count) / static_cast<double>(finals), 1) + " %</td></tr>";
  }
  h +=
      "<tr><th>simulated (final results)</th><th>" + std::to_string(finals) + "</th><th></th></tr>";
  if (run.retries > 0)
    h += "<tr><td>crashes retried</td><td>" + std::to_string(run.retries) + "</td><td></td></tr>";
  return h + "</table>";
}

std::string held_out_svg(const nlohmann::json& held_out, double lift_safety) {
  const double w = 720, h = 260;
  std::string s = svg_open("plot-held-out", w, h);
  std::vector<double> factors;
  if (held_out.is_object() && held_out.contains("safety_factors") &&
      held_out["safety_factors"].is_array()) {
    for (const auto& f : held_out["safety_factors"])
      if (f.is_number() && std::isfinite(f.get<double>()) && f.get<double>() >= 0)
        factors.push_back(f.get<double>());
  }
  if (factors.empty())
    return s + "<text x=\"20\" y=\"40\">held-out.json has no safety factors.</text></svg>";
  // Variants that hold nothing (or are penalised: safety factor 0) get a bar of their own left
  // of the axis' zero; the others are binned over (0, the largest], the lift line among them.
  std::vector<double> holding;
  for (double f : factors)
    if (f > 0) holding.push_back(f);
  const int none = static_cast<int>(factors.size() - holding.size());
  // Bins of lift_safety / d (d = 10, 5, 2 or 1, the finest that needs at most 40 bins), so the
  // lift line is a bin edge and every bar lies wholly on one side of it.
  const double ls = lift_safety > 0 ? lift_safety : 1.0;
  const double largest =
      std::max(holding.empty() ? 0.0 : *std::max_element(holding.begin(), holding.end()), 1.25 * ls);
  double width = ls * std::ceil(largest / ls / 40);
  for (const double d : {1.0, 2.0, 5.0, 10.0})
    if (largest / (ls / d) <= 40) width = ls / d;
  const int bins = static_cast<int>(std::floor(largest / width)) + 1;
  const double top = bins * width;
  const std::vector<int> count = bin_counts(holding, top, bins);
  const int peak = std::max(none, *std::max_element(count.begin(), count.end()));
  const Axis x{0, top, 110, w - 20, false};
  const Axis y{0, static_cast<double>(std::max(peak, 1)), h - 50, 24, false};
  s += axes_svg(x, y, "safety factor F_hold / F_weight of each held-out variant", "variants");
  if (none > 0) {
    s += "<rect class=\"gf-bar gf-none\" data-count=\"" + std::to_string(none) +
         "\" x=\"72\" y=\"" + num(y(none), 2) + "\" width=\"28\" height=\"" +
         num(y(0) - y(none), 2) + "\"/><text class=\"gf-small\" x=\"86\" y=\"" + num(h - 36) +
         "\" text-anchor=\"middle\">none</text>";
  }
  s += histogram_bars(count, top, x, y);
  const int lifting = static_cast<int>(
      std::count_if(factors.begin(), factors.end(), [&](double f) { return f >= lift_safety; }));
  s += "<line class=\"gf-threshold\" data-lift-safety=\"" + sig(lift_safety, 8) + "\" x1=\"" +
       num(x(lift_safety), 2) + "\" x2=\"" + num(x(lift_safety), 2) + "\" y1=\"" + num(y.px_lo) +
       "\" y2=\"" + num(y.px_hi) + "\"/>";
  s += "<text x=\"" + num(w - 20) + "\" y=\"16\" text-anchor=\"end\">" +
       std::to_string(factors.size()) + " variants: " + std::to_string(none) +
       " hold nothing, " + std::to_string(lifting) + " reach the lift line (safety factor " +
       sig(lift_safety, 3) + ")</text>";
  return s + "</svg>";
}

std::string sensitivity_table_html(const nlohmann::json& held_out) {
  std::vector<std::pair<std::string, double>> rows;
  if (held_out.is_object() && held_out.contains("sensitivity_spearman") &&
      held_out["sensitivity_spearman"].is_object()) {
    for (const auto& [source, rho] : held_out["sensitivity_spearman"].items())
      if (rho.is_number()) rows.emplace_back(source, rho.get<double>());
  }
  std::stable_sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) {
    return std::abs(a.second) > std::abs(b.second);
  });
  std::string h = "<table class=\"gf-table\" id=\"table-sensitivity\"><caption>What hurts most: "
                  "Spearman's rho of each source's draw with the safety factor (− : more of it, "
                  "less held; offset by its size)</caption><tr><th>source</th><th>rho</th></tr>";
  for (const auto& [source, rho] : rows)
    h += "<tr data-rho=\"" + sig(rho, 8) + "\"><td>" + esc(source) + "</td><td>" + num(rho, 3) +
         "</td></tr>";
  return h + "</table>";
}

}  // namespace gripfarm::report
