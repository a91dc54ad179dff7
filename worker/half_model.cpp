#include "worker/half_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "worker/chain_stiffness.hpp"

namespace gripfarm {

HalfModel::HalfModel(dWorldID world, dJointGroupID contacts, const Scenario& s,
                     const HalfLayout& layout, double side, const ObjectBody& object,
                     double initial_vy)
    : world_(world), group_(contacts), side_(side), object_(object), tip_begin_(layout.tip_begin) {
  const MaterialSpec& mat = s.material;
  const double thickness = mat.thickness_mm * kMetresPerMm;

  const Vec2 e = to_m(layout.middle.start + layout.middle.end) / 2;
  root_ = dBodyCreate(world_);
  dBodySetPosition(root_, e.x(), e.y(), 0);
  dBodySetKinematic(root_);
  root_half_length_m_ = layout.middle.length_mm() * kMetresPerMm / 2;
  dBodySetLinearVel(root_, 0, initial_vy, 0);

  std::vector<ChainElement> elements;
  for (const ElementLayout& el : layout.elements)
    elements.push_back(ChainElement{to_m(el.start), to_m(el.end), el.width_mm * kMetresPerMm});
  const std::vector<double> stiffness = half_chain_stiffness(layout, mat);
  chain_ = std::make_unique<BeamChain>(world_, root_, elements, stiffness, mat.damping, thickness,
                                       mat.density_kg_m3);
  for (std::size_t i = 0; i < chain_->size(); ++i)
    dBodySetLinearVel(chain_->body(i), 0, initial_vy, 0);

  // Tip samples spaced evenly along the tip, the last one at its end.
  const int n_tip = static_cast<int>(layout.elements.size()) - tip_begin_;
  const double l3 = layout.elements.back().length_mm() * kMetresPerMm;
  const int points = s.contact.points_per_tip;
  for (int j = 0; j < points; ++j) {
    const double arc = (j + 1.0) / points * n_tip * l3;
    const int k = std::min(static_cast<int>(arc / l3), n_tip - 1);
    samples_.push_back(TipSample{static_cast<std::size_t>(tip_begin_ + k), arc - k * l3 - l3 / 2,
                                 layout.elements.back().width_mm * kMetresPerMm / 2});
  }
  tip_samples_ = samples_.size();
  tip_radius_m_ = layout.elements.back().width_mm * kMetresPerMm / 2;
  // The beams' samples (used in the pull-out only): at the centre and a third from each end.
  for (int i = 0; i < tip_begin_; ++i) {
    const double l = layout.elements[i].length_mm() * kMetresPerMm;
    for (double at : {-l / 3, 0.0, l / 3}) {
      samples_.push_back(TipSample{static_cast<std::size_t>(i), at,
                                   layout.elements[i].width_mm * kMetresPerMm / 2});
    }
  }
  contacts_.reserve(2 * samples_.size());
  slip_m_.assign(samples_.size(), 0.0);
  last_normal_n_.assign(samples_.size(), 0.0);
  contact_k_ = s.contact.stiffness_n_m;
  contact_b_ = s.contact.damping_n_s_m;
  margin_m_ = s.contact.margin_mm * kMetresPerMm;
}

void HalfModel::set_time_step(double h) {
  h_ = h;
  chain_->set_time_step(h);
  contact_soft_ = spring_damper(contact_k_, contact_b_, h);
}

void HalfModel::prepare_step(double root_vy, double mu, bool table) {
  mu_ = mu;
  dBodySetLinearVel(root_, 0, root_vy, 0);
  contacts_.clear();
  const std::size_t active = beam_contacts_ ? samples_.size() : tip_samples_;
  for (std::size_t k = 0; k < active; ++k) {
    const TipSample& ts = samples_[k];
    const Vec2 p = chain_->point(ts.element, ts.offset_m);
    add_contact(k, false, p, object_.query(p), mu);
    // The object stands on a table: tips cannot pass through the ground (y = 0) either.
    if (table && k < tip_samples_) add_contact(k, true, p, SurfacePoint{p.y(), Vec2(0, 1)}, 0.0);
  }
}

double HalfModel::ActiveContact::normal_force() const {
  return std::max(0.0, Vec2(feedback.f1[0], feedback.f1[1]).dot(normal));
}

void HalfModel::after_step(double h) {
  std::fill(last_normal_n_.begin(), last_normal_n_.end(), 0.0);
  for (const ActiveContact& ac : contacts_) {
    if (!ac.ground) last_normal_n_[ac.sample] = ac.normal_force();
  }
  if (!object_.released()) return;  // slip is measured in the pull-out only (reset_slip)
  for (const ActiveContact& ac : contacts_) {
    if (ac.ground || ac.normal_force() <= 0) continue;
    const TipSample& ts = samples_[ac.sample];
    dVector3 v;
    dBodyGetPointVel(chain_->body(ts.element), ac.position.x(), ac.position.y(), 0, v);
    const Vec2 relative = Vec2(v[0], v[1]) - object_.point_velocity(ac.position);
    const Vec2 tangent(-ac.normal.y(), ac.normal.x());
    slip_m_[ac.sample] += std::abs(relative.dot(tangent)) * h;
  }
}

double HalfModel::max_slip() const { return *std::max_element(slip_m_.begin(), slip_m_.end()); }

void HalfModel::reset_slip() { std::fill(slip_m_.begin(), slip_m_.end(), 0.0); }

Vec2 HalfModel::force_on_object() const {
  Vec2 f(0, 0);
  for (const ActiveContact& ac : contacts_) {
    if (ac.ground) continue;
    // Split into normal and friction parts; the friction row's bound lagged one step, so
    // friction is counted only up to mu times this step's own normal force (Coulomb's law).
    const Vec2 on_tip(ac.feedback.f1[0], ac.feedback.f1[1]);
    const Vec2 tangent(-ac.normal.y(), ac.normal.x());
    const double fn = on_tip.dot(ac.normal);
    const double limit = mu_ * std::max(0.0, fn);
    const double ft = std::clamp(on_tip.dot(tangent), -limit, limit);
    f -= fn * ac.normal + ft * tangent;
  }
  return f;
}

double HalfModel::normal_force_on_object() const {
  double f = 0;
  for (const ActiveContact& ac : contacts_) {
    if (!ac.ground) f += ac.normal_force();
  }
  return f;
}

double HalfModel::normal_lift_on_object() const {
  double f = 0;
  for (const ActiveContact& ac : contacts_) {
    if (!ac.ground) f -= ac.normal_force() * ac.normal.y();  // ac.normal points out of the object
  }
  return f;
}

bool HalfModel::touches_object() const {
  for (const ActiveContact& ac : contacts_) {
    if (!ac.ground && ac.normal_force() > 0) return true;
  }
  return false;
}

double HalfModel::max_speed() const {
  double v = 0;
  for (std::size_t i = 0; i < chain_->size(); ++i) {
    const dReal* lv = dBodyGetLinearVel(chain_->body(i));
    v = std::max(v, std::hypot(lv[0], lv[1]));
  }
  return v;
}

void HalfModel::add_contact(std::size_t sample, bool ground, const Vec2& p, const SurfacePoint& q,
                            double mu) {
  const TipSample& ts = samples_[sample];
  const double gap = q.distance - ts.radius_m;
  const bool speculative = !ground && speculative_margin_m_ > 0;
  if (gap >= (speculative ? speculative_margin_m_ : margin_m_)) return;
  dContact c{};
  c.surface.mode = dContactSoftERP | dContactSoftCFM;
  c.surface.mu = 0;  // friction is off during the descent and the hold (thesis)
  const double bound = ground ? 0.0 : mu * last_normal_n_[sample];
  if (bound > 0) {
    // 2D Coulomb friction: one row along the contact tangent (none out of the plane, mu2 = 0)
    // whose force limit is mu times this sample's normal force in the previous step. ODE's own
    // pyramid mode (Approx1) bounds friction by the normal force *before* friction acts; a
    // pulled tip bends and relieves its normal force, and friction then reached 1.0·N for mu
    // = 0.68. One step of lag is nothing in the quasi-static pull (docs/model.md).
    c.surface.mode |= dContactMu2 | dContactFDir1 | dContactSlip1;
    c.surface.mu = bound;
    c.surface.mu2 = 0;
    c.surface.slip1 = kFrictionSlip;
    c.fdir1[0] = -q.normal.y();
    c.fdir1[1] = q.normal.x();
  }
  if (speculative && gap > 0) {
    // A speculative contact: the surfaces may close the gap within this step but not more
    // (ODE treats a row at negative depth as touching, which would hold the tip off early).
    c.surface.mode |= dContactMotionN;
    c.surface.motionN = -gap / h_;
  }
  c.surface.soft_erp = contact_soft_.erp;
  c.surface.soft_cfm = contact_soft_.cfm;
  const Vec2 at = p - q.normal * q.distance;
  c.geom.pos[0] = at.x();
  c.geom.pos[1] = at.y();
  c.geom.normal[0] = q.normal.x();
  c.geom.normal[1] = q.normal.y();
  c.geom.depth = -gap;
  dJointID j = dJointCreateContact(world_, group_, &c);
  dJointAttach(j, chain_->body(ts.element), ground ? nullptr : object_.body());
  // contacts_ holds at most two per sample (reserved), so the feedback addresses stay put.
  contacts_.push_back(ActiveContact{sample, ground, at, q.normal, c.geom.depth, {}});
  dJointSetFeedback(j, &contacts_.back().feedback);
}

bool HalfModel::sane(double limit_m) const {
  for (std::size_t i = 0; i < chain_->size(); ++i) {
    const Vec2 c = chain_->centre(i);
    if (!std::isfinite(c.x()) || !std::isfinite(c.y()) || c.norm() > limit_m) return false;
  }
  return true;
}

bool HalfModel::valid_final_state() const {
  const Vec2 anchor = Vec2(dBodyGetPosition(root_)[0], dBodyGetPosition(root_)[1]) +
                      Vec2(side_ * root_half_length_m_, 0);
  for (std::size_t i = 0; i < chain_->size(); ++i) {
    const Vec2 joint = i == 0 ? anchor : chain_->end(i - 1);
    if ((chain_->start(i) - joint).norm() > 0.05 * chain_->length(i)) return false;
  }
  for (std::size_t k = 0; k < tip_samples_; ++k) {
    const TipSample& ts = samples_[k];
    if (object_.query(chain_->point(ts.element, ts.offset_m)).distance < 0) return false;
  }
  // The forces are read from the last step's contacts: their depths (before that step) must be
  // plausible too.
  for (const ActiveContact& ac : contacts_) {
    if (ac.depth > tip_radius_m_) return false;
  }
  return true;
}

HalfOutcome HalfModel::outcome(double mu, const std::string& side_name) const {
  HalfOutcome out;
  for (const ActiveContact& ac : contacts_) {
    const double fn = ac.normal_force();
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
    out.contacts.push_back(c);
  }
  out.beam_end_mm = chain_->end(tip_begin_ - 1) / kMetresPerMm;
  out.tip_end_mm = chain_->end(chain_->size() - 1) / kMetresPerMm;
  out.root_force_n = chain_->root_force();
  out.penetrates = beams_inside_object();
  return out;
}

bool HalfModel::beams_inside_object() const {
  for (int i = 0; i < tip_begin_; ++i) {
    for (int j = 0; j <= 4; ++j) {
      const double s = (j / 4.0 - 0.5) * chain_->length(i);
      if (object_.query(chain_->point(i, s)).distance < 0) return true;
    }
  }
  return false;
}

void HalfModel::append_trace(TraceFrame& frame, const std::string& side_name) const {
  for (std::size_t i = 0; i < chain_->size(); ++i) {
    const Vec2 c = chain_->centre(i) / kMetresPerMm;
    frame.elements.push_back({side_name, static_cast<int>(i), c.x(), c.y(),
                              chain_->angle(i) * 180 / std::numbers::pi,
                              chain_->length(i) / kMetresPerMm, chain_->width(i) / kMetresPerMm});
  }
}

Vec2 HalfModel::root_position_mm() const {
  const dReal* p = dBodyGetPosition(root_);
  return Vec2(p[0], p[1]) / kMetresPerMm;
}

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
  return out;
}

}  // namespace gripfarm
