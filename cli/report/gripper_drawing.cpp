#include "cli/report/gripper_drawing.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cli/report/build_sheet.hpp"
#include "cli/report/svg.hpp"
#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"

namespace gripfarm::report {

SimulatedDesign simulate_design(const Scenario& scenario, const Genes& genes, int trace_every) {
  SimulatedDesign d;
  d.result = simulate_gripper(
      scenario, genes, [&d](const TraceFrame& f) { d.frames.push_back(f); }, trace_every);
  return d;
}

KeyFrames key_frames(const std::vector<TraceFrame>& frames) {
  KeyFrames k;
  if (frames.empty()) return k;
  k.start = &frames.front();
  k.last = &frames.back();
  for (const TraceFrame& f : frames) {
    if (f.phase == "hold") k.held = &f;
    if (f.phase == "lift") k.lifted = &f;
    if (f.phase == "pull" && (k.peak == nullptr || f.load_n > k.peak->load_n)) k.peak = &f;
  }
  return k;
}

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// World mm to SVG px inside a panel: X = ox + scale·x, Y = oy − scale·y.
struct View {
  double scale{1}, ox{0}, oy{0};
  double x(double mm) const { return ox + scale * mm; }
  double y(double mm) const { return oy - scale * mm; }
};

/// The world region every panel shows (mm).
struct Extent {
  double xmin{-10}, xmax{10}, ymin{-2}, ymax{10};
  void include(double x, double y) {
    xmin = std::min(xmin, x);
    xmax = std::max(xmax, x);
    ymin = std::min(ymin, y);
    ymax = std::max(ymax, y);
  }
};

/// A frame's elements with the left half mirrored in when the simulation used the symmetry.
std::vector<TraceFrame::Element> full_elements(const TraceFrame& f) {
  std::vector<TraceFrame::Element> out = f.elements;
  const bool has_left = std::any_of(f.elements.begin(), f.elements.end(),
                                    [](const auto& e) { return e.side == "left"; });
  if (!has_left) {
    for (const auto& e : f.elements) {
      if (e.side != "right") continue;
      TraceFrame::Element m = e;
      m.side = "left";
      m.x_mm = -e.x_mm;
      m.angle_deg = 180.0 - e.angle_deg;
      out.push_back(m);
    }
  }
  return out;
}

std::string object_svg(const Scenario& s, const View& v, const TraceFrame* f) {
  const ObjectShape shape = ObjectShape::from_spec(s.object, 1.0);
  const Vec2 c = shape.area_moments().centroid;
  const double a = f ? f->object_angle_deg * kDeg : 0.0;
  const Vec2 d = f ? Vec2(f->object_dx_mm, f->object_dy_mm) : Vec2(0, 0);
  std::string pts;
  for (const Vec2& p : shape.outline(12)) {
    const Vec2 r = p - c;
    const Vec2 q =
        c + d +
        Vec2(std::cos(a) * r.x() - std::sin(a) * r.y(), std::sin(a) * r.x() + std::cos(a) * r.y());
    pts += num(v.x(q.x()), 2) + "," + num(v.y(q.y()), 2) + " ";
  }
  return "<polygon class=\"gf-object\" points=\"" + pts + "\"/>";
}

std::string frame_svg(const TraceFrame& f, const View& v) {
  std::string s = "<g class=\"gf-shape\" data-phase=\"" + esc(f.phase) + "\" data-time-s=\"" +
                  num(f.time_s, 6) + "\" data-load-n=\"" + num(f.load_n, 6) + "\">";
  for (const auto& e : full_elements(f)) {
    const double c = std::cos(e.angle_deg * kDeg), sn = std::sin(e.angle_deg * kDeg);
    const double hx = e.length_mm / 2 * c, hy = e.length_mm / 2 * sn;
    s += "<line class=\"gf-element gf-" + esc(e.side) + "\" data-side=\"" + esc(e.side) +
         "\" data-index=\"" + std::to_string(e.index) + "\" x1=\"" + num(v.x(e.x_mm - hx), 3) +
         "\" y1=\"" + num(v.y(e.y_mm - hy), 3) + "\" x2=\"" + num(v.x(e.x_mm + hx), 3) +
         "\" y2=\"" + num(v.y(e.y_mm + hy), 3) + "\" stroke-width=\"" +
         num(std::max(1.0, e.width_mm * v.scale), 2) + "\"/>";
  }
  for (const auto& e : f.elements) {
    if (e.side == "middle")
      s += "<circle class=\"gf-e\" cx=\"" + num(v.x(e.x_mm), 2) + "\" cy=\"" + num(v.y(e.y_mm), 2) +
           "\" r=\"2.5\"/>";
  }
  return s + "</g>";
}

std::string arrows_svg(const std::vector<ContactReport>& contacts, const View& v, double mm_per_n) {
  std::string s = "<g class=\"gf-forces\">";
  for (const ContactReport& c : contacts) {
    const double x0 = c.position_mm[0], y0 = c.position_mm[1];
    const double len = c.normal_force_n * mm_per_n;
    const double x1 = x0 + c.normal[0] * len, y1 = y0 + c.normal[1] * len;
    s += "<circle class=\"gf-contact\" cx=\"" + num(v.x(x0), 3) + "\" cy=\"" + num(v.y(y0), 3) +
         "\" r=\"2\"/>";
    s += "<line class=\"gf-force\" data-side=\"" + esc(c.side) + "\" data-index=\"" +
         std::to_string(c.index) + "\" data-force-n=\"" + sig(c.normal_force_n, 6) + "\" x1=\"" +
         num(v.x(x0), 3) + "\" y1=\"" + num(v.y(y0), 3) + "\" x2=\"" + num(v.x(x1), 3) +
         "\" y2=\"" + num(v.y(y1), 3) + "\"/>";
    // Arrowhead: a small triangle at the tip, in px.
    const double px = v.x(x1) - v.x(x0), py = v.y(y1) - v.y(y0);
    const double l = std::hypot(px, py);
    if (l > 1) {
      const double ux = px / l, uy = py / l, head = std::min(6.0, l / 2);
      const double bx = v.x(x1) - ux * head, by = v.y(y1) - uy * head;
      s += "<polygon class=\"gf-arrowhead\" points=\"" + num(v.x(x1), 2) + "," + num(v.y(y1), 2) +
           " " + num(bx - uy * head / 2, 2) + "," + num(by + ux * head / 2, 2) + " " +
           num(bx + uy * head / 2, 2) + "," + num(by - ux * head / 2, 2) + "\"/>";
    }
  }
  return s + "</g>";
}

std::string panel_open(const std::string& id, const std::string& title, const View& v, double left,
                       double top, double width, double height) {
  return "<g class=\"gf-panel\" id=\"" + esc(id) + "\" data-scale=\"" + num(v.scale, 9) +
         "\" data-ox=\"" + num(v.ox, 6) + "\" data-oy=\"" + num(v.oy, 6) + "\"><rect x=\"" +
         num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(width) + "\" height=\"" +
         num(height) + "\" class=\"gf-panel-frame\"/><text x=\"" + num(left + 6) + "\" y=\"" +
         num(top + 15) + "\" class=\"gf-panel-title\">" + esc(title) + "</text>";
}

std::string ground_svg(const View& v, const Extent& e) {
  return "<line class=\"gf-ground\" x1=\"" + num(v.x(e.xmin)) + "\" y1=\"" + num(v.y(0)) +
         "\" x2=\"" + num(v.x(e.xmax)) + "\" y2=\"" + num(v.y(0)) + "\"/>";
}

}  // namespace

std::string design_figure_svg(const Scenario& s, const Genes& genes, const SimulatedDesign& d,
                              const std::string& svg_id) {
  const double e_start = s.environment.pos_ground_mm;
  const std::vector<Vec2> rest = rest_centre_line(s, genes);
  Extent ext;
  const ObjectShape shape = ObjectShape::from_spec(s.object, 1.0);
  for (const Vec2& p : shape.outline(8)) ext.include(p.x(), p.y());
  for (const Vec2& p : rest) ext.include(p.x(), p.y() + e_start);
  for (const TraceFrame& f : d.frames) {
    for (const auto& e : full_elements(f)) {
      ext.include(e.x_mm - e.length_mm / 2, e.y_mm - e.length_mm / 2);
      ext.include(e.x_mm + e.length_mm / 2, e.y_mm + e.length_mm / 2);
    }
  }
  const double half = std::max(-ext.xmin, ext.xmax) + 6;  // centred on x = 0
  ext.xmin = -half;
  ext.xmax = half;
  ext.ymin -= 4;
  ext.ymax += 6;
  const KeyFrames k = key_frames(d.frames);

  // Contacts' force arrows: one scale for all, the largest force 12 mm long.
  double f_max = 0;
  for (const ContactReport& c : d.result.contacts) f_max = std::max(f_max, c.normal_force_n);
  const double mm_per_n = f_max > 0 ? 12.0 / f_max : 0.0;

  const double big_w = 360, title_h = 20, gap = 16;
  const double big_scale = (big_w - 12) / (ext.xmax - ext.xmin);
  const double big_h = big_scale * (ext.ymax - ext.ymin) + title_h;
  struct Small {
    const TraceFrame* frame;
    std::string id, title;
  };
  std::vector<Small> smalls;
  auto add_small = [&](const TraceFrame* f, const std::string& id, const std::string& title) {
    if (f) smalls.push_back({f, id, title});
  };
  add_small(k.start, "state-start", "start (simulated)");
  add_small(k.held, "state-held", "held");
  add_small(k.lifted, "state-lifted", "lifted");
  if (k.peak) add_small(k.peak, "state-peak", "peak load " + sig(k.peak->load_n, 3) + " N");
  add_small(k.last, "state-last", "last frame (" + (k.last ? k.last->phase : "") + ")");
  const double small_w = (2 * big_w + gap - 4 * gap) / 5;
  const double small_scale = (small_w - 8) / (ext.xmax - ext.xmin);
  const double small_h = small_scale * (ext.ymax - ext.ymin) + title_h;
  const double legend_h = 40;
  const double width = 2 * big_w + gap;
  const double height = big_h + legend_h + (smalls.empty() ? 0 : small_h + gap);

  std::string svg =
      "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"gf-figure gf-design\" id=\"" +
      esc(svg_id) + "\" viewBox=\"0 0 " + num(width) + " " + num(height) + "\" width=\"" +
      num(width) + "\" height=\"" + num(height) + "\" data-mm-per-n=\"" + num(mm_per_n, 9) +
      "\" data-e-start-mm=\"" + num(e_start, 6) + "\">";
  svg +=
      "<style>.gf-panel-frame{fill:#fff;stroke:#ccc}.gf-object{fill:#e3e8ef;stroke:#556}"
      ".gf-ground{stroke:#765;stroke-width:2}.gf-element{stroke:#c9761e;stroke-linecap:round;"
      "opacity:.9}.gf-centreline{fill:none;stroke:#333;stroke-width:1;stroke-dasharray:3 2}"
      ".gf-e{fill:#222}.gf-contact{fill:#0a58ca}.gf-force{stroke:#0a58ca;stroke-width:1.6}"
      ".gf-arrowhead{fill:#0a58ca}.gf-panel-title,.gf-legend{font:12px sans-serif;fill:#333}"
      "</style>";
  // Panel 1: as built (undeformed), E at its start height.
  {
    View v{big_scale, 6 - big_scale * ext.xmin, title_h + big_scale * ext.ymax};
    svg += panel_open("panel-rest", "as built: undeformed, E at its start height", v, 0, 0, big_w,
                      big_h);
    svg += ground_svg(v, ext) + object_svg(s, v, nullptr);
    std::string pts, mm;
    for (const Vec2& p : rest) {
      pts += num(v.x(p.x()), 4) + "," + num(v.y(p.y() + e_start), 4) + " ";
    }
    // Element widths: each segment drawn as wide as its beam, under the centre line.
    const HalfLayout half = right_half_layout(genes, s.elements, e_start);
    auto seg = [&](const Vec2& a, const Vec2& b, double w) {
      svg += "<line class=\"gf-element gf-rest\" x1=\"" + num(v.x(a.x()), 3) + "\" y1=\"" +
             num(v.y(a.y()), 3) + "\" x2=\"" + num(v.x(b.x()), 3) + "\" y2=\"" +
             num(v.y(b.y()), 3) + "\" stroke-width=\"" + num(std::max(1.0, w * v.scale), 2) +
             "\"/>";
    };
    seg(half.middle.start, half.middle.end, half.middle.width_mm);
    for (const ElementLayout& e : half.elements) {
      seg(e.start, e.end, e.width_mm);
      seg(mirrored(e.start), mirrored(e.end), e.width_mm);
    }
    svg += "<polyline class=\"gf-centreline\" id=\"" + esc(svg_id) +
           "-centre-line\" data-frame=\"robot+E\" points=\"" + pts + "\"/>";
    svg += "<circle class=\"gf-e\" cx=\"" + num(v.x(0), 2) + "\" cy=\"" + num(v.y(e_start), 2) +
           "\" r=\"2.5\"/><text class=\"gf-legend\" x=\"" + num(v.x(0) + 6) + "\" y=\"" +
           num(v.y(e_start) - 6) + "\">E</text></g>";
  }
  // Panel 2: held, with contacts and force arrows.
  {
    const double left = big_w + gap;
    View v{big_scale, left + 6 - big_scale * ext.xmin, title_h + big_scale * ext.ymax};
    svg += panel_open("panel-held",
                      k.held ? "as simulated: held at the lowest position"
                             : "as simulated: no held state (see the reason)",
                      v, left, 0, big_w, big_h);
    svg += ground_svg(v, ext) + object_svg(s, v, k.held);
    if (k.held) svg += frame_svg(*k.held, v);
    if (k.held) svg += arrows_svg(d.result.contacts, v, mm_per_n);
    svg += "</g>";
  }
  // Legend.
  {
    const double y = big_h + 16;
    svg += "<g class=\"gf-legend\" id=\"" + esc(svg_id) +
           "-legend\"><text class=\"gf-legend\" x=\"4\" y=\"" + num(y) +
           "\">To scale: " + num(big_scale, 3) + " px per mm (small multiples " +
           num(small_scale, 3) +
           "). Orange: elements, as wide as their beam; dashed: centre line; dot: E.</text>";
    svg += "<text class=\"gf-legend\" x=\"4\" y=\"" + num(y + 16) + "\">";
    if (mm_per_n > 0) {
      svg += "Blue arrows: each contact's normal force on the object; 10 mm of arrow = " +
             sig(10.0 / mm_per_n, 3) + " N (largest " + sig(f_max, 3) + " N, " +
             std::to_string(d.result.contacts.size()) + " contacts).";
    } else {
      svg += "No contacts at the held state.";
    }
    svg += "</text></g>";
  }
  // Small multiples.
  for (std::size_t i = 0; i < smalls.size(); ++i) {
    const double left = static_cast<double>(i) * (small_w + gap);
    const double top = big_h + legend_h + gap;
    View v{small_scale, left + 4 - small_scale * ext.xmin, top + title_h + small_scale * ext.ymax};
    svg += panel_open(smalls[i].id, smalls[i].title, v, left, top, small_w, small_h);
    svg += ground_svg(v, ext) + object_svg(s, v, smalls[i].frame) + frame_svg(*smalls[i].frame, v);
    svg += "</g>";
  }
  return svg + "</svg>";
}

}  // namespace gripfarm::report
