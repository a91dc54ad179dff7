#include "worker/chain_stiffness.hpp"

#include "worker/beam_chain.hpp"

namespace gripfarm {

namespace {
constexpr double kMetresPerMm = 1e-3;
}

// The lumped chain turns a point's Euler–Bernoulli displacement ∫ (M/EI)·ẑ × (r_P − r(s)) ds
// into a sum over the joints, each joint's compliance being its weight in a quadrature of that
// integral. Half an element per side is the trapezoid rule on each straight run of equal
// elements; its Euler–Maclaurin error, (l²/12)·(f'(end) − f'(start)) for the integrand f, comes
// from the ends of the runs only, where f has a kink: the clamp and the corners. Gregory's
// correction approximates f' there by the first difference along the run, which moves 1/12 of
// the end element's compliance l/EI from the end joint to the next joint into the run. The free
// tip end needs none: there M = 0 and r_P − r = 0, so f' = 0.
std::vector<double> half_chain_stiffness(const HalfLayout& layout, const MaterialSpec& mat) {
  const std::vector<ElementLayout>& els = layout.elements;
  const std::size_t n = els.size();
  auto compliance_of = [&](const ElementLayout& el) {
    const double ei = bending_stiffness(mat.youngs_modulus_pa, el.width_mm * kMetresPerMm,
                                        mat.thickness_mm * kMetresPerMm);
    return el.length_mm() * kMetresPerMm / ei;
  };
  // Node i is element i's start (its joint); node n is the free tip end, which has no joint.
  std::vector<double> node(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double c = compliance_of(els[i]);
    node[i] += c / 2;
    node[i + 1] += c / 2;
  }
  constexpr double kGregory = 1.0 / 12;
  for (std::size_t first = 0; first < n;) {
    std::size_t end = first + 1;  // one past the run's last element
    while (end < n && els[end].beam == els[first].beam) ++end;
    const double c_first = compliance_of(els[first]);
    node[first] -= kGregory * c_first;  // the clamp or a corner
    node[first + 1] += kGregory * c_first;
    if (end < n) {  // a corner, not the free tip end
      const double c_last = compliance_of(els[end - 1]);
      node[end] -= kGregory * c_last;
      node[end - 1] += kGregory * c_last;
    }
    first = end;
  }
  std::vector<double> stiffness(n);
  for (std::size_t i = 0; i < n; ++i) stiffness[i] = 1.0 / node[i];
  return stiffness;
}

}  // namespace gripfarm
