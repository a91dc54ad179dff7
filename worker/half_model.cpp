#include "worker/half_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "worker/chain_stiffness.hpp"

namespace gripfarm {

HalfModel::HalfModel(dWorldID world, dJointGroupID contacts, const Scenario& s,
                     const HalfLayout& layout, double side, const ObjectBody& object,
                     double initial_vy, bool mirror_plane, JointPin pin)
    : world_(world),
      group_(contacts),
      side_(side),
      object_(object),
      tip_begin_(layout.tip_begin),
      vertical_begin_(layout.vertical_begin),
      solid_(s.contact.model == ContactModel::kSolid),
      mirror_plane_(mirror_plane && solid_) {
  const MaterialSpec& mat = s.material;
  const double thickness = mat.thickness_mm * kMetresPerMm;

  const Vec2 e = to_m(layout.middle.start + layout.middle.end) / 2;
  root_ = dBodyCreate(world_);
  dBodySetPosition(root_, e.x(), e.y(), 0);
  dBodySetKinematic(root_);
  root_half_length_m_ = layout.middle.length_mm() * kMetresPerMm / 2;
  middle_width_m_ = layout.middle.width_mm * kMetresPerMm;
  dBodySetLinearVel(root_, 0, initial_vy, 0);

  std::vector<ChainElement> elements;
  for (const ElementLayout& el : layout.elements)
    elements.push_back(ChainElement{to_m(el.start), to_m(el.end), el.width_mm * kMetresPerMm});
  const std::vector<double> stiffness = half_chain_stiffness(layout, mat);
  chain_ = std::make_unique<BeamChain>(world_, root_, elements, stiffness, mat.damping, thickness,
                                       mat.density_kg_m3, pin);
  for (std::size_t i = 0; i < chain_->size(); ++i)
    dBodySetLinearVel(chain_->body(i), 0, initial_vy, 0);
  tip_radius_m_ = layout.elements.back().width_mm * kMetresPerMm / 2;

  std::size_t sites = 0;
  if (solid_) {
    // Every element's two ends and the projections of the object's features onto it: the
    // exact nearest points of a capsule to the contour (ObjectShape::features).
    sites_per_element_ = 2 + object_.shape().features().size();
    sites = (chain_->size() + 1) * sites_per_element_;
    contacts_.reserve(3 * sites + 2 * chain_->size() * chain_->size());
  } else {
    // Tip samples spaced evenly along the tip, the last one at its end.
    const int n_tip = static_cast<int>(layout.elements.size()) - tip_begin_;
    const double l3 = layout.elements.back().length_mm() * kMetresPerMm;
    const int points = s.contact.points_per_tip;
    for (int j = 0; j < points; ++j) {
      const double arc = (j + 1.0) / points * n_tip * l3;
      const int k = std::min(static_cast<int>(arc / l3), n_tip - 1);
      samples_.push_back(TipSample{static_cast<std::size_t>(tip_begin_ + k), arc - k * l3 - l3 / 2,
                                   tip_radius_m_});
    }
    tip_samples_ = samples_.size();
    // The beams' samples (used in the pull-out only): at the centre and a third from each end.
    for (int i = 0; i < tip_begin_; ++i) {
      const double l = layout.elements[i].length_mm() * kMetresPerMm;
      for (double at : {-l / 3, 0.0, l / 3}) {
        samples_.push_back(TipSample{static_cast<std::size_t>(i), at,
                                     layout.elements[i].width_mm * kMetresPerMm / 2});
      }
    }
    sites = samples_.size();
    contacts_.reserve(2 * sites);
  }
  slip_m_.assign(sites, 0.0);
  last_normal_n_.assign(sites, 0.0);
  contact_k_ = s.contact.stiffness_n_m;
  contact_b_ = s.contact.damping_n_s_m;
  margin_m_ = s.contact.margin_mm * kMetresPerMm;
}

void HalfModel::set_time_step(double h) {
  h_ = h;
  chain_->set_time_step(h);
  contact_soft_ = spring_damper(contact_k_, contact_b_, h);
}

Capsule HalfModel::capsule(std::size_t i) const {
  if (i == chain_->size()) {
    const dReal* p = dBodyGetPosition(root_);
    const Vec2 e(p[0], p[1]);
    return Capsule{root_, e, e + Vec2(side_ * root_half_length_m_, 0), middle_width_m_ / 2};
  }
  return Capsule{chain_->body(i), chain_->start(i), chain_->end(i), chain_->width(i) / 2};
}

std::vector<Capsule> HalfModel::lower_capsules() const {
  std::vector<Capsule> out;
  for (std::size_t i = static_cast<std::size_t>(vertical_begin_); i < chain_->size(); ++i)
    out.push_back(capsule(i));
  return out;
}

void HalfModel::prepare_step(double root_vy, double mu, bool table) {
  mu_ = mu;
  dBodySetLinearVel(root_, 0, root_vy, 0);
  chain_->update_spring_angles();
  contacts_.clear();
  if (solid_) {
    prepare_solid_contacts(mu, table);
  } else {
    prepare_thesis_contacts(mu, table);
  }
}

void HalfModel::prepare_thesis_contacts(double mu, bool table) {
  const std::size_t active = beam_contacts_ ? samples_.size() : tip_samples_;
  for (std::size_t k = 0; k < active; ++k) {
    const TipSample& ts = samples_[k];
    const Vec2 p = chain_->point(ts.element, ts.offset_m);
    const Site site{k, chain_->body(ts.element), ts.radius_m};
    add_contact(site, ContactKind::kObject, p, object_.query(p), mu);
    // The object stands on a table: tips cannot pass through the ground (y = 0) either.
    if (table && k < tip_samples_)
      add_contact(site, ContactKind::kTable, p, SurfacePoint{p.y(), Vec2(0, 1)}, 0.0);
  }
}

void HalfModel::prepare_solid_contacts(double mu, bool table) {
  object_.world_features(features_);
  const std::vector<Vec2>& features = features_;
  for (std::size_t i = 0; i <= chain_->size(); ++i) {
    const Capsule c = capsule(i);
    const std::size_t base = i * sites_per_element_;
    // The ends touch the table and the mirror plane (a straight segment is nearest a line at an
    // end); the ends and the features' projections touch the object.
    const Vec2 ends[2] = {c.a, c.b};
    // An element farther from the object's bounding circle than any contact reaches cannot
    // touch it: its object queries (a tenth of a polygon's step) are skipped, nothing else.
    const bool near_object =
        object_.segment_clearance_bound(c.a, c.b) - c.radius < object_reach_m();
    for (int k = 0; k < 2; ++k) {
      const Site site{base + k, c.body, c.radius};
      if (near_object)
        add_contact(site, ContactKind::kObject, ends[k], object_.query(ends[k]), mu);
      if (table)
        add_contact(site, ContactKind::kTable, ends[k], SurfacePoint{ends[k].y(), Vec2(0, 1)}, 0);
      // The mirror plane: the half's elements meet their mirror images at x = 0 (frictionless:
      // mirror images slide along the plane at the same speed). Not the middle element, which
      // is one rigid body across the plane, nor the top beam, which continues it.
      if (mirror_plane_ && i >= static_cast<std::size_t>(vertical_begin_) && i < chain_->size())
        add_contact(site, ContactKind::kMirror, ends[k],
                    SurfacePoint{side_ * ends[k].x(), Vec2(side_, 0)}, 0);
    }
    const Vec2 ab = c.b - c.a;
    const double len2 = ab.squaredNorm();
    for (std::size_t f = 0; near_object && f < features.size(); ++f) {
      const double t = (features[f] - c.a).dot(ab) / len2;
      if (!(t > 0 && t < 1)) continue;
      const Vec2 p = c.a + t * ab;
      add_contact(Site{base + 2 + f, c.body, c.radius}, ContactKind::kObject, p, object_.query(p),
                  mu);
    }
  }
}

void HalfModel::add_element_contact(dBodyID mine, dBodyID other, const Vec2& at,
                                    const Vec2& normal, double gap) {
  if (contacts_.size() == contacts_.capacity()) return;  // feedback addresses must stay put
  dContact c{};
  c.surface.mode = dContactSoftERP | dContactSoftCFM;
  c.surface.mu = 0;
  c.surface.soft_erp = contact_soft_.erp;
  c.surface.soft_cfm = contact_soft_.cfm;
  c.geom.pos[0] = at.x();
  c.geom.pos[1] = at.y();
  c.geom.normal[0] = normal.x();
  c.geom.normal[1] = normal.y();
  c.geom.depth = -gap;
  dJointID j = dJointCreateContact(world_, group_, &c);
  dJointAttach(j, mine, other);
  contacts_.push_back(ActiveContact{0, ContactKind::kOtherHalf, mine, at, normal, -gap, {}});
  dJointSetFeedback(j, &contacts_.back().feedback);
}

double HalfModel::ActiveContact::normal_force() const {
  return std::max(0.0, Vec2(feedback.f1[0], feedback.f1[1]).dot(normal));
}

void HalfModel::after_step(double h) {
  chain_->project_to_plane();
  std::fill(last_normal_n_.begin(), last_normal_n_.end(), 0.0);
  for (const ActiveContact& ac : contacts_) {
    if (ac.kind == ContactKind::kObject)
      last_normal_n_[ac.site] = std::max(last_normal_n_[ac.site], ac.normal_force());
  }
  if (!object_.released()) return;  // slip is measured once the object moves (reset_slip)
  for (const ActiveContact& ac : contacts_) {
    if (ac.kind != ContactKind::kObject || ac.normal_force() <= 0) continue;
    dVector3 v;
    dBodyGetPointVel(ac.body, ac.position.x(), ac.position.y(), 0, v);
    const Vec2 relative = Vec2(v[0], v[1]) - object_.point_velocity(ac.position);
    const Vec2 tangent(-ac.normal.y(), ac.normal.x());
    slip_m_[ac.site] += std::abs(relative.dot(tangent)) * h;
  }
}

double HalfModel::max_slip() const {
  return slip_m_.empty() ? 0.0 : *std::max_element(slip_m_.begin(), slip_m_.end());
}

void HalfModel::reset_slip() { std::fill(slip_m_.begin(), slip_m_.end(), 0.0); }

Vec2 HalfModel::force_on_object() const {
  Vec2 f(0, 0);
  for (const ActiveContact& ac : contacts_) {
    if (ac.kind != ContactKind::kObject) continue;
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
    if (ac.kind == ContactKind::kObject) f += ac.normal_force();
  }
  return f;
}

double HalfModel::normal_lift_on_object() const {
  double f = 0;
  for (const ActiveContact& ac : contacts_) {
    // ac.normal points out of the object
    if (ac.kind == ContactKind::kObject) f -= ac.normal_force() * ac.normal.y();
  }
  return f;
}

bool HalfModel::touches_object() const {
  for (const ActiveContact& ac : contacts_) {
    if (ac.kind == ContactKind::kObject && ac.normal_force() > 0) return true;
  }
  return false;
}

double HalfModel::largest_contact_force() const {
  double f = 0;
  for (const ActiveContact& ac : contacts_) {
    if (ac.kind == ContactKind::kObject) f = std::max(f, ac.normal_force());
  }
  return f;
}

double HalfModel::max_speed() const {
  double v = 0;
  for (std::size_t i = 0; i < chain_->size(); ++i) {
    const dReal* lv = dBodyGetLinearVel(chain_->body(i));
    v = std::max(v, std::hypot(lv[0], lv[1]));
  }
  return v;
}

void HalfModel::add_contact(const Site& site, ContactKind kind, const Vec2& p,
                            const SurfacePoint& q, double mu) {
  const double gap = q.distance - site.radius;
  const bool speculative = kind == ContactKind::kObject && speculative_margin_m_ > 0;
  if (gap >= (kind == ContactKind::kObject ? object_reach_m() : margin_m_)) return;
  if (contacts_.size() == contacts_.capacity()) return;  // feedback addresses must stay put
  dContact c{};
  c.surface.mode = dContactSoftERP | dContactSoftCFM;
  c.surface.mu = 0;  // thesis model: friction is off during the descent and the hold
  const double bound = kind == ContactKind::kObject ? mu * last_normal_n_[site.id] : 0.0;
  if (bound > 0) {
    // 2D Coulomb friction: one row along the contact tangent (none out of the plane, mu2 = 0)
    // whose force limit is mu times this site's normal force in the previous step. ODE's own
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
  dJointAttach(j, site.body, kind == ContactKind::kObject ? object_.body() : nullptr);
  contacts_.push_back(ActiveContact{site.id, kind, site.body, at, q.normal, c.geom.depth, {}});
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
  if (solid_) {
    for (std::size_t i = 0; i <= chain_->size(); ++i) {
      const Capsule c = capsule(i);
      if (object_.segment_clearance(c.a, c.b) < 0) return false;
    }
  } else {
    for (std::size_t k = 0; k < tip_samples_; ++k) {
      const TipSample& ts = samples_[k];
      if (object_.query(chain_->point(ts.element, ts.offset_m)).distance < 0) return false;
    }
  }
  // The forces are read from the last step's contacts: their depths (before that step) must be
  // plausible too.
  for (const ActiveContact& ac : contacts_) {
    if (ac.kind == ContactKind::kObject && ac.depth > tip_radius_m_) return false;
  }
  return true;
}

JointStrain HalfModel::max_joint_strain(const MaterialSpec& mat) const {
  // ε = M·(w/2)/(E·I) = 6·M/(E·h·w²) on the thinner of the two elements a joint joins.
  const double eh = mat.youngs_modulus_pa * mat.thickness_mm * kMetresPerMm;
  JointStrain out;
  for (std::size_t i = 0; i < chain_->size(); ++i) {
    const double before = i == 0 ? middle_width_m_ : chain_->width(i - 1);
    const double w = std::min(before, chain_->width(i));
    const double strain = 6 * std::abs(chain_->joint_moment(i)) / (eh * w * w);
    if (strain > out.strain) out = JointStrain{strain, static_cast<int>(i)};
  }
  return out;
}

HalfOutcome HalfModel::outcome(double mu, const std::string& side_name) const {
  HalfOutcome out;
  for (const ActiveContact& ac : contacts_) {
    const double fn = ac.normal_force();
    if (fn == 0 && ac.depth <= 0) continue;  // within the margin, not touching
    if (ac.kind == ContactKind::kTable) {
      out.ground_force_n += fn;
      continue;
    }
    if (ac.kind != ContactKind::kObject) continue;
    ContactReport c;
    c.side = side_name;
    c.index = static_cast<int>(ac.site);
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
