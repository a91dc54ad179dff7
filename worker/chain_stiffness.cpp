#include "worker/chain_stiffness.hpp"

#include <limits>

#include "worker/beam_chain.hpp"

namespace gripfarm {

namespace {
constexpr double kMetresPerMm = 1e-3;
}

std::vector<double> half_chain_stiffness(const HalfLayout& layout, const MaterialSpec& mat) {
  const double thickness = mat.thickness_mm * kMetresPerMm;
  auto ei = [&](const ElementLayout& el) {
    return bending_stiffness(mat.youngs_modulus_pa, el.width_mm * kMetresPerMm, thickness);
  };
  std::vector<double> stiffness;
  const ElementLayout* previous = nullptr;  // the held middle element: rigid
  for (const ElementLayout& el : layout.elements) {
    const double ei_previous = previous ? ei(*previous) : std::numeric_limits<double>::infinity();
    const double length_previous = previous ? previous->length_mm() * kMetresPerMm : 0.0;
    stiffness.push_back(
        joint_stiffness(length_previous, ei_previous, el.length_mm() * kMetresPerMm, ei(el)));
    previous = &el;
  }
  return stiffness;
}

}  // namespace gripfarm
