// The lumped joint chain of one half of the gripper against an Euler–Bernoulli frame model of the
// same half: the whole shape (every joint and the tip end), corners included.
//
// The half is an open chain clamped at the end of the held middle element, so it is statically
// determinate: the bending moment at arc position s is the moment of all loads beyond s, and for
// small deflections a point P moves by δ_P = ∫_0^{s_P} (M(s)/EI(s)) · ẑ × (r_P − r(s)) ds. The
// frame model integrates that with the midpoint rule on many sub-intervals per element. The
// lumped chain is built exactly as the simulation builds it (right_half_layout,
// half_chain_stiffness, BeamChain) with its root fixed, and stepped to rest.
//
// Loads stay small (the frame model's largest displacement is kDeflection of the half's size) so
// both models are linear. The error of a design is the largest distance between the two models'
// displacements of the same point, divided by the frame model's largest displacement.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "common/gripper_geometry.hpp"
#include "common/scenario.hpp"
#include "worker/beam_chain.hpp"
#include "worker/chain_stiffness.hpp"
#include "worker/ode_world.hpp"

namespace gripfarm {
namespace {

constexpr double kM = 1e-3;  // m per mm

/// What loads one half: its own weight at `gravity` (m/s², pulling −y) and a force at the tip end.
struct Load {
  double gravity{0};
  Vec2 tip_force{0, 0};  ///< N
};

Load scaled(const Load& load, double factor) {
  return Load{load.gravity * factor, load.tip_force * factor};
}

double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }
Vec2 z_cross(const Vec2& v) { return Vec2(-v.y(), v.x()); }

/// The points compared: the joints at the starts of elements 1..n−1, then the tip end (m).
std::vector<Vec2> rest_points(const HalfLayout& layout) {
  std::vector<Vec2> points;
  for (std::size_t i = 1; i < layout.elements.size(); ++i)
    points.push_back(layout.elements[i].start * kM);
  points.push_back(layout.elements.back().end * kM);
  return points;
}

double ei_of(const ElementLayout& el, const MaterialSpec& mat) {
  return bending_stiffness(mat.youngs_modulus_pa, el.width_mm * kM, mat.thickness_mm * kM);
}

double weight_per_m(const ElementLayout& el, const MaterialSpec& mat, double gravity) {
  return mat.density_kg_m3 * el.width_mm * kM * mat.thickness_mm * kM * gravity;
}

/// Euler–Bernoulli displacements of rest_points(layout), integrating the curvature M/EI with the
/// midpoint rule on `parts` sub-intervals per element.
std::vector<Vec2> frame_displacements(const HalfLayout& layout, const MaterialSpec& mat,
                                      const Load& load, int parts = 2000) {
  const std::vector<ElementLayout>& els = layout.elements;
  const std::size_t n = els.size();
  const std::vector<Vec2> points = rest_points(layout);
  const Vec2 tip = els.back().end * kM;
  // Weight and its first moment (Σ W·x) of the elements beyond element e.
  std::vector<double> weight_beyond(n + 1, 0), moment_beyond(n + 1, 0);
  for (std::size_t e = n; e-- > 0;) {
    const double w = weight_per_m(els[e], mat, load.gravity) * els[e].length_mm() * kM;
    const double x = (els[e].start.x() + els[e].end.x()) / 2 * kM;
    weight_beyond[e] = weight_beyond[e + 1] + w;
    moment_beyond[e] = moment_beyond[e + 1] + w * x;
  }
  std::vector<Vec2> delta(points.size(), Vec2(0, 0));
  for (std::size_t e = 0; e < n; ++e) {
    const Vec2 a = els[e].start * kM, b = els[e].end * kM;
    const double length = (b - a).norm();
    const double ds = length / parts;
    const double q = weight_per_m(els[e], mat, load.gravity);
    const double ei = ei_of(els[e], mat);
    for (int k = 0; k < parts; ++k) {
      const double u = (k + 0.5) / parts;
      const Vec2 r = a + u * (b - a);
      // Loads beyond r: the rest of this element (weight at its middle), the elements beyond
      // (weights at their centres) and the tip force. Weights pull −y: moment −W·(x_W − x).
      const double rest_weight = q * (1 - u) * length;
      const double rest_x = (r.x() + b.x()) / 2;
      const double moment = -rest_weight * (rest_x - r.x()) -
                            (moment_beyond[e + 1] - weight_beyond[e + 1] * r.x()) +
                            cross(tip - r, load.tip_force);
      const double rotation = moment / ei * ds;
      // Element e's sub-intervals lie before point e (the start of element e + 1) and beyond.
      for (std::size_t p = e; p < points.size(); ++p) delta[p] += rotation * z_cross(points[p] - r);
    }
  }
  return delta;
}

/// The ODE chain's displacements of rest_points(layout) at rest under `load`.
std::vector<Vec2> chain_displacements(const HalfLayout& layout, const MaterialSpec& mat,
                                      const Load& load) {
  OdeWorld world;
  dWorldSetGravity(world.id(), 0, -load.gravity, 0);
  std::vector<ChainElement> elements;
  for (const ElementLayout& el : layout.elements)
    elements.push_back(ChainElement{el.start * kM, el.end * kM, el.width_mm * kM});
  const std::vector<double> stiffness = half_chain_stiffness(layout, mat);
  // The implicit springs at the simulation's own 10 ms step damp every mode within a few hundred
  // steps (measured: 200 steps already agree with lumped_displacements to 1e-5).
  const double damping = 1e-4;  // N·m·s/rad
  BeamChain chain(world.id(), nullptr, elements, stiffness, damping, mat.thickness_mm * kM,
                  mat.density_kg_m3);
  const double h = 0.01;
  chain.set_time_step(h);
  const std::size_t last = chain.size() - 1;
  for (int step = 0; step < 500; ++step) {
    const Vec2 tip = chain.end(last);
    dBodyAddForceAtPos(chain.body(last), load.tip_force.x(), load.tip_force.y(), 0, tip.x(),
                       tip.y(), 0);
    chain.update_spring_angles();
    dWorldStep(world.id(), h);
    chain.project_to_plane();
  }
  const std::vector<Vec2> rest = rest_points(layout);
  std::vector<Vec2> delta;
  for (std::size_t i = 1; i < chain.size(); ++i) delta.push_back(chain.start(i) - rest[i - 1]);
  delta.push_back(chain.end(last) - rest.back());
  return delta;
}

/// The statics of the lumped chain without ODE: joint j turns by M(s_j)/k_j, M being exactly the
/// frame's moment there (an element's weight acts at its centre either way), and moves the points
/// beyond it rigidly. What separates it from frame_displacements is only where the joints sit and
/// how stiff they are.
std::vector<Vec2> lumped_displacements(const HalfLayout& layout, const MaterialSpec& mat,
                                       const Load& load) {
  const std::vector<ElementLayout>& els = layout.elements;
  const std::vector<double> stiffness = half_chain_stiffness(layout, mat);
  const std::vector<Vec2> points = rest_points(layout);
  const Vec2 tip = els.back().end * kM;
  std::vector<Vec2> delta(points.size(), Vec2(0, 0));
  for (std::size_t j = 0; j < els.size(); ++j) {
    const Vec2 r = els[j].start * kM;
    double moment = cross(tip - r, load.tip_force);
    for (std::size_t e = j; e < els.size(); ++e) {
      const double w = weight_per_m(els[e], mat, load.gravity) * els[e].length_mm() * kM;
      moment -= w * ((els[e].start.x() + els[e].end.x()) / 2 * kM - r.x());
    }
    for (std::size_t p = j; p < points.size(); ++p)
      delta[p] += moment / stiffness[j] * z_cross(points[p] - r);
  }
  return delta;
}

double largest(const std::vector<Vec2>& v) {
  double m = 0;
  for (const Vec2& d : v) m = std::max(m, d.norm());
  return m;
}

/// Largest distance of a rest point from the clamp, m: the half's size.
double half_size(const HalfLayout& layout) {
  const Vec2 clamp = layout.elements.front().start * kM;
  double size = 0;
  for (const Vec2& p : rest_points(layout)) size = std::max(size, (p - clamp).norm());
  return size;
}

// Largest frame displacement / half size. Not 1 %: the chain is geometrically exact, and its
// weights hanging on displaced lever arms (P-delta) add an error proportional to the deflection,
// measured as up to 12 % of the largest displacement at 1e-2, 1.4 % at 1e-3 and 1.4e-4 at 1e-5
// (designs with short tips: small lever arms). At 1e-6 the chain at rest agrees with the linear
// lumped statics to 1e-5.
constexpr double kDeflection = 1e-6;

double shape_error(const std::vector<Vec2>& model, const std::vector<Vec2>& frame) {
  double error = 0;
  for (std::size_t p = 0; p < frame.size(); ++p)
    error = std::max(error, (model[p] - frame[p]).norm());
  return error / largest(frame);
}

/// `load` scaled so that the frame model's largest displacement is kDeflection of the half's size
/// (the load only sets the direction and the mix of weight and tip force).
Load small_load(const HalfLayout& layout, const MaterialSpec& mat, const Load& load) {
  const double unit = largest(frame_displacements(layout, mat, load));
  return scaled(load, kDeflection * half_size(layout) / unit);
}

/// The ODE chain's shape error: max |δ_chain − δ_frame| over the joints and the tip end, relative
/// to the frame model's largest displacement.
double chain_error(const Genes& genes, const ElementCounts& counts, const Load& load) {
  const MaterialSpec mat;
  const HalfLayout layout = right_half_layout(genes, counts, 0);
  const Load small = small_load(layout, mat, load);
  return shape_error(chain_displacements(layout, mat, small),
                     frame_displacements(layout, mat, small));
}

/// The same physical half with each beam cut into twice as many elements (the top beam's free
/// part too: upper 5 → 9 keeps (upper − 1)/2·l1; the clamp moves, which only translates it).
Genes with_halved_elements(Genes g) {
  g.l1_mm /= 2;
  g.l2_mm /= 2;
  g.l3_mm /= 2;
  return g;
}
const ElementCounts kDefaultCounts{5, 5, 3};
const ElementCounts kDoubledCounts{9, 10, 6};

struct Design {
  const char* name;
  Genes genes;
};

// Spread over the cylinder scenario's gene bounds (l1 0.944–9.44, w 2–5, l2 7.28–12, l3 3–6,
// alpha 0–45, beta 0–70 deg).
const std::vector<Design> kDesigns{
    {"cylinder example", {9, 3, 9, 3, 5, 3, 5, 35}},
    {"all lower bounds", {0.944, 2, 7.28, 2, 3, 2, 0, 0}},
    {"all upper bounds", {9.44, 5, 12, 5, 6, 5, 45, 70}},
    {"long thin top, thick vertical", {9.44, 2, 12, 5, 3, 2, 0, 70}},
    {"short thick top, thin splayed vertical", {0.944, 5, 7.28, 2, 6, 5, 45, 0}},
    {"thin top, splayed, tip 45 deg", {9.44, 2, 7.28, 5, 6, 2, 45, 45}},
    {"middle of the bounds", {5.19, 3.5, 9.64, 3.5, 4.5, 3.5, 22.5, 35}},
    {"thick top, thin vertical and tip", {9.44, 5, 12, 2, 6, 2, 0, 20}},
};

const Load kOwnWeight{1.0, Vec2(0, 0)};
const Load kTipPull{0, Vec2(0, -1.0)};  // the pull-out: the object hangs on the tip end
const Load kTipPush{0, Vec2(1.0, 0)};   // the object pushing the tip end outwards
const std::vector<std::pair<const char*, Load>> kLoads{
    {"own weight", kOwnWeight}, {"tip pull", kTipPull}, {"tip push", kTipPush}};

TEST(FrameModel, MatchesClosedFormsForACantileverAndAnLFrame) {
  const MaterialSpec mat;
  // A straight cantilever of 5 elements of 10 mm (upper 11: five free top elements).
  const Genes straight{10, 3, 10, 3, 5, 3, 0, 0};
  const HalfLayout bar = right_half_layout(straight, ElementCounts{11, 0, 0}, 0);
  const double length = 0.05, ei = bending_stiffness(mat.youngs_modulus_pa, 3e-3, 7e-3);
  const double force = 1e-3;
  const Vec2 tip_load = frame_displacements(bar, mat, Load{0, Vec2(0, -force)}).back();
  EXPECT_NEAR(tip_load.y() / (-force * std::pow(length, 3) / (3 * ei)), 1, 1e-6);
  EXPECT_NEAR(tip_load.x(), 0, 1e-12);
  const double q = mat.density_kg_m3 * 3e-3 * 7e-3 * 9.81;
  const Vec2 sag = frame_displacements(bar, mat, Load{9.81, Vec2(0, 0)}).back();
  EXPECT_NEAR(sag.y() / (-q * std::pow(length, 4) / (8 * ei)), 1, 1e-6);

  // An L frame: two free top elements of 8 mm (w1 = 4), a vertical of 5 × 10 mm (w2 = 3) hanging
  // straight down, pushed outwards at its bottom end by H. The top carries the constant moment
  // H·b and the vertical H·(b − depth).
  const Genes ell{8, 4, 10, 3, 5, 3, 0, 0};
  const HalfLayout frame = right_half_layout(ell, ElementCounts{5, 5, 0}, 0);
  const double a = 0.016, b = 0.05;
  const double ei1 = bending_stiffness(mat.youngs_modulus_pa, 4e-3, 7e-3);
  const double ei2 = bending_stiffness(mat.youngs_modulus_pa, 3e-3, 7e-3);
  const Vec2 pushed = frame_displacements(frame, mat, Load{0, Vec2(force, 0)}).back();
  EXPECT_NEAR(pushed.x() / (force * b * b * a / ei1 + force * std::pow(b, 3) / (3 * ei2)), 1, 1e-6);
  EXPECT_NEAR(pushed.y() / (force * b * a * a / (2 * ei1)), 1, 1e-6);
}

TEST(HalfChainStiffness, HalfElementsPerJointWithGregorysCorrectionAtTheClampAndCorners) {
  const MaterialSpec mat;
  const Genes g{8, 4, 10, 3, 5, 2, 10, 40};
  const HalfLayout layout = right_half_layout(g, kDefaultCounts, 0);
  const std::vector<double> k = half_chain_stiffness(layout, mat);
  ASSERT_EQ(k.size(), 10u);
  auto c = [&](double l_mm, double w_mm) {  // an element's compliance l/(E·I)
    return l_mm * 1e-3 / bending_stiffness(mat.youngs_modulus_pa, w_mm * 1e-3, 7e-3);
  };
  const double c1 = c(8, 4), c2 = c(10, 3), c3 = c(5, 2);
  EXPECT_DOUBLE_EQ(k[0], 1 / (5.0 / 12 * c1));   // clamp
  EXPECT_DOUBLE_EQ(k[1], 1 / (14.0 / 12 * c1));  // both corrections of the 2-element top beam
  EXPECT_DOUBLE_EQ(k[2], 1 / (5.0 / 12 * c1 + 5.0 / 12 * c2));  // corner top/vertical
  EXPECT_DOUBLE_EQ(k[3], 1 / (13.0 / 12 * c2));                 // next to the corner
  EXPECT_DOUBLE_EQ(k[4], 1 / c2);                               // inside the vertical
  EXPECT_DOUBLE_EQ(k[5], 1 / c2);
  EXPECT_DOUBLE_EQ(k[6], 1 / (13.0 / 12 * c2));
  EXPECT_DOUBLE_EQ(k[7], 1 / (5.0 / 12 * c2 + 5.0 / 12 * c3));  // corner vertical/tip
  EXPECT_DOUBLE_EQ(k[8], 1 / (13.0 / 12 * c3));
  EXPECT_DOUBLE_EQ(k[9], 1 / c3);  // the free tip end needs no correction
}

TEST(HalfChainStiffness, AStraightCantileverDeflectsOnePlusOneOverFourNCubedTimesTheory) {
  // Under a tip load, joint j turns by F·(L − s_j)·c_j, so the tip moves F·Σ c_j·(L − s_j)²:
  // (1 + 1/(2n²))·F·L³/(3·E·I) with half elements, and with the clamp's correction (the free end
  // has none) exactly (1 + 1/(4n³))·F·L³/(3·E·I). The chain at rest agrees to better than 1e-9.
  const MaterialSpec mat;
  for (int n : {5, 10}) {
    const double l_mm = 50.0 / n;
    const HalfLayout bar =
        right_half_layout(Genes{l_mm, 3, 10, 3, 5, 3, 0, 0}, ElementCounts{2 * n + 1, 0, 0}, 0);
    const Load small = small_load(bar, mat, kTipPull);
    const double theory =
        small.tip_force.y() * 0.05 * 0.05 * 0.05 / (3 * ei_of(bar.elements.front(), mat));
    const double tip = chain_displacements(bar, mat, small).back().y();
    EXPECT_NEAR(tip / theory, 1 + 1 / (4.0 * n * n * n), 1e-6) << "n = " << n;
  }
}

TEST(FrameModel, TheChainAtRestIsTheLumpedJointStatics) {
  // What remains between the chain and the frame model is where the joints sit and how stiff
  // they are, not the ODE solution: measured agreement 1e-5.
  const MaterialSpec mat;
  for (const auto& [load_name, load] : kLoads) {
    for (const Design& d : kDesigns) {
      const HalfLayout layout = right_half_layout(d.genes, kDefaultCounts, 0);
      const Load small = small_load(layout, mat, load);
      EXPECT_LT(shape_error(chain_displacements(layout, mat, small),
                            lumped_displacements(layout, mat, small)),
                1e-4)
          << d.name << ", " << load_name;
    }
  }
}

// The half-element joints are the trapezoid rule on the frame integral, and Gregory's end
// correction removes its leading error at the clamp and the corners; what is left is O(l²) in the
// element length l, mostly at joints inside a run (where the integration ends between two
// corrections). Measured at the default counts: at most 1.7 % (own weight), 2.1 % (tip pull),
// 1.9 % (tip push), against 3.5 %, 7.8 % and 7.8 % with plain half elements.
TEST(FrameModel, ChainShapeWithinTwoAndAHalfPercentOfTheFrameAtTheDefaultCounts) {
  for (const auto& [load_name, load] : kLoads) {
    for (const Design& d : kDesigns)
      EXPECT_LT(chain_error(d.genes, kDefaultCounts, load), 0.025) << d.name << ", " << load_name;
  }
}

TEST(FrameModel, ChainShapeErrorFallsAboutFourfoldAsTheElementCountsDouble) {
  // O(l²): halving every element divides the error by 4 in theory; measured 3.1 to 8.2 (the
  // default counts are not yet asymptotic), and at most 0.5 % at the doubled counts.
  for (const auto& [load_name, load] : kLoads) {
    for (const Design& d : kDesigns) {
      const double coarse = chain_error(d.genes, kDefaultCounts, load);
      const double fine = chain_error(with_halved_elements(d.genes), kDoubledCounts, load);
      EXPECT_LT(fine, coarse / 2.5)
          << d.name << ", " << load_name << ": " << coarse << " -> " << fine;
      EXPECT_LT(fine, 0.006) << d.name << ", " << load_name;
    }
  }
}

}  // namespace
}  // namespace gripfarm
