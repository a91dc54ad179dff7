#include "cli/report/svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace gripfarm::report {

std::string num(double value, int decimals) {
  if (!std::isfinite(value)) return "0";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

std::string sig(double value, int digits) {
  if (!std::isfinite(value)) return std::isnan(value) ? "–" : (value > 0 ? "∞" : "−∞");
  char buf[64];
  const double a = std::abs(value);
  if (a != 0 && (a < 1e-3 || a >= 1e6)) {
    std::snprintf(buf, sizeof buf, "%.*e", digits - 1, value);
  } else {  // whole digits are never cut off into an exponent (1000, not 1e+03)
    const int whole = a >= 1 ? static_cast<int>(std::floor(std::log10(a))) + 1 : 1;
    std::snprintf(buf, sizeof buf, "%.*g", std::max(digits, whole), value);
  }
  return buf;
}

std::string esc(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::vector<double> linear_ticks(double lo, double hi, int count) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {lo};
  const double raw = (hi - lo) / std::max(1, count);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  for (double t = std::ceil(lo / step) * step; t <= hi + step * 1e-9; t += step) {
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
    if (ticks.size() > 50) break;
  }
  return ticks;
}

double Axis::operator()(double v) const {
  double a = lo, b = hi;
  if (log) {
    v = std::log10(std::max(v, lo * 1e-3));
    a = std::log10(lo);
    b = std::log10(hi);
  }
  if (!(b > a)) return (px_lo + px_hi) / 2;
  return px_lo + (v - a) / (b - a) * (px_hi - px_lo);
}

namespace {

std::vector<double> ticks_of(const Axis& a) {
  if (!a.log) return linear_ticks(a.lo, a.hi);
  std::vector<double> ticks;
  const int first = static_cast<int>(std::ceil(std::log10(a.lo) - 1e-9));
  const int last = static_cast<int>(std::floor(std::log10(a.hi) + 1e-9));
  const int stride = std::max(1, (last - first + 1) / 6);
  for (int e = first; e <= last; e += stride) ticks.push_back(std::pow(10.0, e));
  return ticks;
}

}  // namespace

std::string axes_svg(const Axis& x, const Axis& y, const std::string& x_title,
                     const std::string& y_title) {
  std::string s = "<g class=\"gf-axes\">";
  s += "<line x1=\"" + num(x.px_lo) + "\" y1=\"" + num(y.px_lo) + "\" x2=\"" + num(x.px_hi) +
       "\" y2=\"" + num(y.px_lo) + "\"/>";
  s += "<line x1=\"" + num(x.px_lo) + "\" y1=\"" + num(y.px_lo) + "\" x2=\"" + num(x.px_lo) +
       "\" y2=\"" + num(y.px_hi) + "\"/>";
  for (double t : ticks_of(x)) {
    const double px = x(t);
    s += "<line x1=\"" + num(px) + "\" y1=\"" + num(y.px_lo) + "\" x2=\"" + num(px) + "\" y2=\"" +
         num(y.px_lo + 4) + "\"/><text x=\"" + num(px) + "\" y=\"" + num(y.px_lo + 16) +
         "\" text-anchor=\"middle\">" + esc(sig(t, 3)) + "</text>";
  }
  for (double t : ticks_of(y)) {
    const double py = y(t);
    s += "<line class=\"gf-grid\" x1=\"" + num(x.px_lo) + "\" y1=\"" + num(py) + "\" x2=\"" +
         num(x.px_hi) + "\" y2=\"" + num(py) + "\"/><text x=\"" + num(x.px_lo - 6) + "\" y=\"" +
         num(py + 4) + "\" text-anchor=\"end\">" + esc(sig(t, 3)) + "</text>";
  }
  s += "<text x=\"" + num((x.px_lo + x.px_hi) / 2) + "\" y=\"" + num(y.px_lo + 34) +
       "\" text-anchor=\"middle\">" + esc(x_title) + "</text>";
  s += "<text transform=\"translate(" + num(x.px_lo - 48) + "," + num((y.px_lo + y.px_hi) / 2) +
       ") rotate(-90)\" text-anchor=\"middle\">" + esc(y_title) + "</text>";
  s += "</g>";
  return s;
}

}  // namespace gripfarm::report
