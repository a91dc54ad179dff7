#pragma once
// Small helpers for writing SVG and HTML text by hand: numbers, escaping, axes.

#include <string>
#include <string_view>
#include <vector>

namespace gripfarm::report {

/// A number as SVG/HTML text: fixed with up to `decimals` decimals, trailing zeros dropped;
/// non-finite values give "0" (an SVG attribute must never hold "nan").
std::string num(double value, int decimals = 3);
/// A number for people: 4 significant digits (1.234e-05 style outside [1e-3, 1e6)).
std::string sig(double value, int digits = 4);
/// Escapes &, <, >, " and ' for text and attribute values.
std::string esc(std::string_view text);

/// Tick positions for a linear axis over [lo, hi]: about `count` round numbers inside it.
std::vector<double> linear_ticks(double lo, double hi, int count = 5);

/// Maps data values to pixels along one axis, linear or log10.
struct Axis {
  double lo{0}, hi{1};          ///< data range (both > 0 when log)
  double px_lo{0}, px_hi{100};  ///< pixel positions of lo and hi
  bool log{false};
  double operator()(double v) const;
};

/// A plot frame: axes lines, ticks with labels and titles, as SVG elements (no <svg> wrapper).
std::string axes_svg(const Axis& x, const Axis& y, const std::string& x_title,
                     const std::string& y_title);

}  // namespace gripfarm::report
