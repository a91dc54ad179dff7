#include "worker/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "common/buildability.hpp"
#include "common/gripper_geometry.hpp"
#include "worker/beam_chain.hpp"
#include "worker/ode_world.hpp"

namespace gripfarm {

namespace {

constexpr double kMetresPerMm = 1e-3;

/// A sampled point on a tip: element index in the chain and offset from its centre (m).
struct TipSample {
  std::size_t element{0};
  double offset_m{0};
};

/// What one half reports at the final state (world frame, mm and N).
struct HalfOutcome {
  std::vector<ContactReport> contacts;
  Vec2 beam_end_mm, tip_end_mm;
  Vec2 root_force_n{0, 0};
  Vec2 contact_force_n{0, 0};  ///< sum of the object's contact forces on this half
  double ground_force_n{0};     ///< upward force of the ground on this half's tips
  double weight_n{0};
  bool penetrates{false};
};

/// One half of the gripper (the elements right or left of the middle element) in its own ODE
/// world. The middle element is a kinematic body driven by the robot, so the halves interact only
/// through it and can be simulated apart.
class HalfModel {
 public:
  HalfModel(const Scenario& s, const HalfLayout& layout, double side, const ObjectShape& object_m,
            double initial_vy)
      : side_(side), object_(object_m), tip_begin_(layout.tip_begin) {
    const MaterialSpec& mat = s.material;
    const double thickness = mat.thickness_mm * kMetresPerMm;
    dWorldSetGravity(world_.id(), 0, -s.environment.gravity_m_s2, 0);
    dWorldSetContactSurfaceLayer(world_.id(), 0);
    dWorldSetAutoDisableFlag(world_.id(), 0);

    const Vec2 e = to_m(layout.middle.start + layout.middle.end) / 2;
    root_ = dBodyCreate(world_.id());
    dBodySetPosition(root_, e.x(), e.y(), 0);
    dBodySetKinematic(root_);
    root_half_length_m_ = layout.middle.length_mm() * kMetresPerMm / 2;
    dBodySetLinearVel(root_, 0, initial_vy, 0);

    std::vector<ChainElement> elements;
    std::vector<double> stiffness;
    const ElementLayout* previous = &layout.middle;
    for (const ElementLayout& el : layout.elements) {
      elements.push_back(ChainElement{to_m(el.start), to_m(el.end), el.width_mm * kMetresPerMm});
      const double ei_prev = bending_stiffness(mat.youngs_modulus_pa, previous->width_mm * kMetresPerMm, thickness);
      const double ei = bending_stiffness(mat.youngs_modulus_pa, el.width_mm * kMetresPerMm, thickness);
      stiffness.push_back(joint_stiffness(previous->length_mm() * kMetresPerMm, ei_prev,
                                          el.length_mm() * kMetresPerMm, ei));
      previous = &el;
    }
    chain_ = std::make_unique<BeamChain>(world_.id(), root_, elements, stiffness, mat.damping, thickness,
                                         mat.density_kg_m3);
    for (std::size_t i = 0; i < chain_->size(); ++i) dBodySetLinearVel(chain_->body(i), 0, initial_vy, 0);
    weight_n_ = chain_->total_mass() * s.environment.gravity_m_s2;

    // Tip samples spaced evenly along the tip, the last one at its end.
    const int n_tip = static_cast<int>(layout.elements.size()) - tip_begin_;
    const double l3 = layout.elements.back().length_mm() * kMetresPerMm;
    const int points = s.contact.points_per_tip;
    for (int j = 0; j < points; ++j) {
      const double arc = (j + 1.0) / points * n_tip * l3;
      const int k = std::min(static_cast<int>(arc / l3), n_tip - 1);
      samples_.push_back(TipSample{static_cast<std::size_t>(tip_begin_ + k), arc - k * l3 - l3 / 2});
    }
    tip_radius_m_ = layout.elements.back().width_mm * kMetresPerMm / 2;
    contacts_.reserve(2 * samples_.size());
    contact_k_ = s.contact.stiffness_n_m;
    contact_b_ = s.contact.damping_n_s_m;
    margin_m_ = s.contact.margin_mm * kMetresPerMm;
  }

  void set_time_step(double h) {
    h_ = h;
    chain_->set_time_step(h);
    contact_soft_ = spring_damper(contact_k_, contact_b_, h);
  }

  /// One step with the attachment moving at `root_vy` (m/s). The contacts of the latest step
  /// keep their constraint forces: the final state's forces are read from them.
  void step(double root_vy) {
    dBodySetLinearVel(root_, 0, root_vy, 0);
    contacts_.clear();
    for (std::size_t k = 0; k < samples_.size(); ++k) {
      const TipSample& ts = samples_[k];
      const Vec2 p = chain_->point(ts.element, ts.offset_m);
      add_contact(k, false, p, object_.query(p));
      // The object stands on a table: tips cannot pass through the ground (y = 0) either.
      add_contact(k, true, p, SurfacePoint{p.y(), Vec2(0, 1)});
    }
    dWorldStep(world_.id(), h_);
    dJointGroupEmpty(world_.contacts());
  }

  /// Largest speed of any element's centre (m/s), to tell when the gripper has come to rest.
  double max_speed() const {
    double v = 0;
    for (std::size_t i = 0; i < chain_->size(); ++i) {
      const dReal* lv = dBodyGetLinearVel(chain_->body(i));
      v = std::max(v, std::hypot(lv[0], lv[1]));
    }
    return v;
  }

  /// Contacts start `margin` before touching, so a point resting at a tiny equilibrium depth keeps
  /// its contact row between steps instead of switching it on and off every step.
  void add_contact(std::size_t sample, bool ground, const Vec2& p, const SurfacePoint& q) {
      if (q.distance >= tip_radius_m_ + margin_m_) return;
      const TipSample& ts = samples_[sample];
      dContact c{};
      c.surface.mode = dContactSoftERP | dContactSoftCFM;
      c.surface.mu = 0;  // friction is off during the descent (thesis)
      c.surface.soft_erp = contact_soft_.erp;
      c.surface.soft_cfm = contact_soft_.cfm;
      const Vec2 at = p - q.normal * q.distance;
      c.geom.pos[0] = at.x();
      c.geom.pos[1] = at.y();
      c.geom.normal[0] = q.normal.x();
      c.geom.normal[1] = q.normal.y();
      c.geom.depth = tip_radius_m_ - q.distance;
      dJointID j = dJointCreateContact(world_.id(), world_.contacts(), &c);
      dJointAttach(j, chain_->body(ts.element), nullptr);
      // contacts_ holds at most two per sample (reserved), so the feedback addresses stay put.
      contacts_.push_back(ActiveContact{sample, ground, at, q.normal, c.geom.depth, {}});
      dJointSetFeedback(j, &contacts_.back().feedback);
  }

  /// False once any body left the scene or became non-finite.
  bool sane(double limit_m) const {
    for (std::size_t i = 0; i < chain_->size(); ++i) {
      const Vec2 c = chain_->centre(i);
      if (!std::isfinite(c.x()) || !std::isfinite(c.y()) || c.norm() > limit_m) return false;
    }
    return true;
  }

  /// False when the final state left the model's validity: a joint pulled apart by more than 5 %
  /// of an element, or a tip sample's centre inside the object (the tip went through its
  /// surface). Both happen only when the kinematic drive jams the gripper into the object.
  bool valid_final_state() const {
    const Vec2 anchor = Vec2(dBodyGetPosition(root_)[0], dBodyGetPosition(root_)[1]) +
                        Vec2(side_ * root_half_length_m_, 0);
    for (std::size_t i = 0; i < chain_->size(); ++i) {
      const Vec2 joint = i == 0 ? anchor : chain_->end(i - 1);
      if ((chain_->start(i) - joint).norm() > 0.05 * chain_->length(i)) return false;
    }
    for (const TipSample& ts : samples_) {
      if (object_.signed_distance(chain_->point(ts.element, ts.offset_m)) < 0) return false;
    }
    return true;
  }

  HalfOutcome outcome(double mu, const std::string& side_name) const {
    HalfOutcome out;
    for (const ActiveContact& ac : contacts_) {
      const Vec2 force(ac.feedback.f1[0], ac.feedback.f1[1]);  // on the gripper
      const double fn = std::max(0.0, force.dot(ac.normal));
      if (fn == 0 && ac.depth <= 0) continue;  // within the margin, not touching
      if (ac.ground) {
        out.ground_force_n += fn;
        continue;
      }
      ContactReport c;
      c.side = side_name;
      c.index = static_cast<int>(ac.sample);
      c.position_mm = {ac.position.x() / kMetresPerMm, ac.position.y() / kMetresPerMm};
      c.depth_mm = ac.depth / kMetresPerMm;
      c.normal_force_n = fn;
      c.normal = {-ac.normal.x(), -ac.normal.y()};  // the gripper pushes into the object
      c.tangent = {-ac.normal.y(), ac.normal.x()};
      c.support_n = std::max(0.0, fn * c.normal[1]) + mu * fn * std::abs(c.tangent[1]);
      out.contact_force_n += fn * ac.normal;
      out.contacts.push_back(c);
    }
    out.beam_end_mm = chain_->end(tip_begin_ - 1) / kMetresPerMm;
    out.tip_end_mm = chain_->end(chain_->size() - 1) / kMetresPerMm;
    out.root_force_n = chain_->root_force();
    out.weight_n = weight_n_;
    for (int i = 0; i < tip_begin_ && !out.penetrates; ++i) {
      for (int j = 0; j <= 4; ++j) {
        const double s = (j / 4.0 - 0.5) * chain_->length(i);
        if (object_.signed_distance(chain_->point(i, s)) < 0) out.penetrates = true;
      }
    }
    return out;
  }

  void append_trace(TraceFrame& frame, const std::string& side_name) const {
    for (std::size_t i = 0; i < chain_->size(); ++i) {
      const Vec2 c = chain_->centre(i) / kMetresPerMm;
      frame.elements.push_back({side_name, static_cast<int>(i), c.x(), c.y(),
                                chain_->angle(i) * 180 / std::numbers::pi, chain_->length(i) / kMetresPerMm,
                                chain_->width(i) / kMetresPerMm});
    }
  }

  Vec2 root_position_mm() const {
    const dReal* p = dBodyGetPosition(root_);
    return Vec2(p[0], p[1]) / kMetresPerMm;
  }

  const std::vector<TipSample>& samples() const { return samples_; }

 private:
  Vec2 to_m(const Vec2& mm) const { return Vec2(side_ * mm.x(), mm.y()) * kMetresPerMm; }

  OdeWorld world_;
  double side_;
  const ObjectShape& object_;
  int tip_begin_;
  dBodyID root_{nullptr};
  std::unique_ptr<BeamChain> chain_;
  std::vector<TipSample> samples_;
  struct ActiveContact {
    std::size_t sample;
    bool ground;
    Vec2 position;  ///< on the contact surface, m
    Vec2 normal;    ///< outward from the object (or up from the ground)
    double depth;   ///< m
    dJointFeedback feedback;
  };
  std::vector<ActiveContact> contacts_;
  double margin_m_{0};
  double root_half_length_m_{0};
  double tip_radius_m_{0}, contact_k_{0}, contact_b_{0}, weight_n_{0}, h_{0};
  SoftConstraint contact_soft_;
};

HalfOutcome mirror(const HalfOutcome& in, const std::string& side_name) {
  HalfOutcome out = in;
  auto flip = [](Point2 p) { return Point2{-p[0], p[1]}; };
  for (ContactReport& c : out.contacts) {
    c.side = side_name;
    c.position_mm = flip(c.position_mm);
    c.normal = flip(c.normal);
    c.tangent = {c.tangent[0], -c.tangent[1]};  // t = (-n_y, n_x) of the mirrored outward normal
  }
  out.beam_end_mm = mirrored(in.beam_end_mm);
  out.tip_end_mm = mirrored(in.tip_end_mm);
  out.root_force_n = mirrored(in.root_force_n);
  out.contact_force_n = mirrored(in.contact_force_n);
  return out;
}

/// How far the gripper can fall freely before a tip sample comes within `clearance` of the object.
double free_descent_mm(const HalfLayout& layout, const Scenario& s, const ObjectShape& object_mm,
                       bool both_sides) {
  const auto& tip = layout.elements;
  const double radius = tip.back().width_mm / 2;
  const double tip_length = (tip.size() - layout.tip_begin) * tip.back().length_mm();
  const Vec2 root = tip[layout.tip_begin].start;
  const Vec2 dir = (tip.back().end - root).normalized();
  double clearance = s.environment.descent_mm;
  // Rest pose: the tip is straight, so its samples lie on the segment root -> end.
  const int points = std::max(s.contact.points_per_tip, 1);
  for (int j = 0; j <= points; ++j) {
    const Vec2 p = root + dir * tip_length * (static_cast<double>(j) / points);
    clearance = std::min(clearance, object_mm.vertical_clearance(p, radius, clearance));
    if (both_sides) clearance = std::min(clearance, object_mm.vertical_clearance(mirrored(p), radius, clearance));
  }
  return std::max(0.0, clearance - s.simulation.approach_clearance_mm);
}

void check_genes(const Genes& g) {
  const auto v = g.to_array();
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    if (!std::isfinite(v[i])) throw std::invalid_argument("genes." + std::string(kGeneNames[i]) + ": must be finite");
    if (i < 6 && !(v[i] > 0)) {
      throw std::invalid_argument("genes." + std::string(kGeneNames[i]) + " = " + std::to_string(v[i]) +
                                  ": lengths and widths must be > 0 mm");
    }
  }
  if (std::abs(g.alpha_deg) > 90 || std::abs(g.beta_deg) > 180) {
    throw std::invalid_argument("genes: alpha must lie in [-90, 90] deg and beta in [-180, 180] deg");
  }
}

}  // namespace

EvalResult simulate_gripper(const Scenario& s, const Genes& genes, const TraceSink& trace, int trace_every) {
  if (!s.is_gripper()) throw std::invalid_argument("simulate_gripper: scenario objective is not gripper");
  check_genes(genes);
  if (const auto failed = precheck(s, genes)) return penalty_result(failed->reason, failed->penalty, s.lift_threshold);

  const ObjectShape object_mm = ObjectShape::from_spec(s.object, 1.0);
  const ObjectShape object_m = ObjectShape::from_spec(s.object, kMetresPerMm);
  const bool symmetric = s.simulation.use_symmetry && object_mm.mirror_symmetric();
  const HalfLayout rest = right_half_layout(genes, s.elements, s.environment.pos_ground_mm);
  const double skipped_mm = free_descent_mm(rest, s, object_mm, !symmetric);
  const HalfLayout start = right_half_layout(genes, s.elements, s.environment.pos_ground_mm - skipped_mm);

  // The attachment moves the remaining distance in whole steps at (at most) the thesis speed.
  const double h = s.simulation.time_step_s;
  const double travel_m = (s.environment.descent_mm - skipped_mm) * kMetresPerMm;
  const long long descent_steps =
      std::max(1LL, static_cast<long long>(std::ceil(travel_m / (s.environment.speed_mm_s * kMetresPerMm) / h)));
  const double vy = -travel_m / (descent_steps * h);

  std::vector<std::unique_ptr<HalfModel>> halves;
  halves.push_back(std::make_unique<HalfModel>(s, start, +1.0, object_m, vy));
  if (!symmetric) halves.push_back(std::make_unique<HalfModel>(s, start, -1.0, object_m, vy));
  for (auto& half : halves) half->set_time_step(h);

  auto record = [&](double time_s) {
    TraceFrame frame;
    frame.time_s = time_s;
    const Vec2 e = halves.front()->root_position_mm();
    frame.elements.push_back({"middle", 0, e.x(), e.y(), 0.0, genes.l1_mm, genes.w1_mm});
    halves.front()->append_trace(frame, "right");
    if (halves.size() > 1) halves.back()->append_trace(frame, "left");
    trace(frame);
  };

  const double scene_limit_m = 10 * s.environment.pos_ground_mm * kMetresPerMm;
  const double t0 = skipped_mm / s.environment.speed_mm_s;
  double time_s = t0;
  long long steps = 0;
  auto unstable = [&] {
    for (auto& half : halves) {
      if (!half->sane(scene_limit_m)) return true;
    }
    return false;
  };
  auto unstable_result = [&] {
    EvalResult r = penalty_result(Reason::kUnstable, s.penalties.unstable, s.lift_threshold);
    r.simulated = true;
    r.steps = steps;
    r.sim_time_s = time_s - t0;
    return r;
  };
  if (trace) record(time_s);
  // 1. The descent, at the scenario's time step.
  for (long long k = 0; k < descent_steps; ++k) {
    for (auto& half : halves) half->step(vy);
    ++steps;
    time_s += h;
    if (k % 16 == 15 && unstable()) return unstable_result();
    if (trace && steps % trace_every == 0) record(time_s);
  }
  // 2. Held at the lowest position until at rest. The springs and contacts are implicit, so a
  //    larger step only speeds up the approach to the same static equilibrium.
  const double h_settle = h * s.simulation.settle_step_factor;
  for (auto& half : halves) half->set_time_step(h_settle);
  const double rest_speed = s.simulation.rest_speed_mm_s * kMetresPerMm;
  const long long max_settle_steps = static_cast<long long>(std::ceil(s.simulation.settle_s / h_settle));
  for (long long k = 0; k < max_settle_steps; ++k) {
    for (auto& half : halves) half->step(0.0);
    ++steps;
    time_s += h_settle;
    if (unstable()) return unstable_result();
    if (trace && steps % trace_every == 0) record(time_s);
    double speed = 0;
    for (auto& half : halves) speed = std::max(speed, half->max_speed());
    if (speed < rest_speed) break;
  }
  if (trace) record(time_s);
  for (auto& half : halves) {
    if (!half->valid_final_state()) return unstable_result();
  }

  const HalfOutcome right = halves.front()->outcome(s.object.mu, "right");
  const HalfOutcome left = symmetric ? mirror(right, "left") : halves.back()->outcome(s.object.mu, "left");

  EvalResult r;
  r.simulated = true;
  r.steps = steps;
  r.sim_time_s = time_s - t0;
  r.f_weight_n = s.object.mass_g * 1e-3 * s.environment.gravity_m_s2;
  for (const HalfOutcome* half : {&left, &right}) {
    for (const ContactReport& c : half->contacts) {
      r.contacts.push_back(c);
      r.f_support_n += c.support_n;
    }
  }
  const double middle_weight = s.material.density_kg_m3 * genes.l1_mm * genes.w1_mm * s.material.thickness_mm *
                               1e-9 * s.environment.gravity_m_s2;
  const Vec2 drive = left.root_force_n + right.root_force_n + Vec2(0, middle_weight);
  r.drive_force_n = {drive.x(), drive.y()};
  r.ground_force_n = left.ground_force_n + right.ground_force_n;
  r.tip_left_mm = {left.tip_end_mm.x(), left.tip_end_mm.y()};
  r.tip_right_mm = {right.tip_end_mm.x(), right.tip_end_mm.y()};
  r.beam_end_left_mm = {left.beam_end_mm.x(), left.beam_end_mm.y()};
  r.beam_end_right_mm = {right.beam_end_mm.x(), right.beam_end_mm.y()};

  FinalShape shape{left.beam_end_mm, right.beam_end_mm, left.tip_end_mm, right.tip_end_mm,
                   left.penetrates || right.penetrates, r.f_support_n,
                   left.ground_force_n + right.ground_force_n};
  if (const auto failed = postcheck(s, object_mm, shape)) {
    r.penalised = true;
    r.reason = failed->reason;
    r.fitness = failed->penalty;
  } else {
    r.penalised = false;
    r.reason = Reason::kNone;
    r.fitness = r.f_weight_n / r.f_support_n;
  }
  r.lift = r.fitness <= s.lift_threshold;
  return r;
}

}  // namespace gripfarm
