#include "swarmpc/report/figures.h"

#include <cairo-svg.h>
#include <cairo.h>
#include <fontconfig/fontconfig.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <stdexcept>

#include "palette.h"
#include "plot.h"

namespace swarmpc {
namespace {

namespace fs = std::filesystem;
using plot::Align;
using plot::Axes;
using plot::Cross;
using plot::HullXy;
using plot::kPi;
using plot::Legend;
using plot::NiceTicks;
using plot::PolygonPath;
using plot::Rgb;
using plot::SetColor;
using plot::Text;
using plot::TickLabel;
using plot::VerticalText;

Rgb AgentColor(int i) {
  const std::uint32_t c = AgentColorRgb(i);
  return {((c >> 16) & 0xFF) / 255.0, ((c >> 8) & 0xFF) / 255.0, (c & 0xFF) / 255.0};
}

// Per-agent series of one coordinate (NaN-free) over the ticks.
std::vector<double> AgentCoord(const RunSeries& s, int agent, int axis) {
  std::vector<double> v(s.num_ticks);
  for (int k = 0; k < s.num_ticks; ++k) v[k] = s.Position(k, agent)[axis];
  return v;
}

std::vector<std::string> AgentLabels(const RunRecord& r) {
  std::vector<std::string> labels;
  for (const auto& a : r.agents) labels.push_back(a.name);
  return labels;
}
std::vector<Rgb> AgentColors(const RunRecord& r) {
  std::vector<Rgb> colors;
  for (size_t i = 0; i < r.agents.size(); ++i) colors.push_back(AgentColor(static_cast<int>(i)));
  return colors;
}
constexpr size_t kMaxLegendAgents = 12;

// Moving obstacles (#c2185b, as in the page and the MCAP scene): traces dashed in this colour.
constexpr Rgb kMovingObstacleColor{0xc2 / 255.0, 0x18 / 255.0, 0x5b / 255.0};

// The positions of moving obstacle `m` over the run, in sample order (tick order).
std::vector<Vec3> MovingTrace(const RunRecord& r, int m) {
  std::vector<Vec3> trace;
  for (const MovingObstacleSample& sample : r.moving_samples) {
    if (sample.obstacle == m) trace.push_back(sample.position);
  }
  return trace;
}

// The drones' legend, plus one dashed entry for the moving obstacles when there are any.
void TrajectoryLegend(cairo_t* cr, double right, double top, const RunRecord& r) {
  std::vector<std::string> labels;
  std::vector<Rgb> colors;
  std::vector<bool> dashed;
  if (r.agents.size() <= kMaxLegendAgents) {
    labels = AgentLabels(r);
    colors = AgentColors(r);
    dashed.assign(labels.size(), false);
  }
  if (!r.moving_obstacles.empty()) {
    labels.push_back(r.moving_obstacles.size() == 1 ? "moving obstacle" : "moving obstacles");
    colors.push_back(kMovingObstacleColor);
    dashed.push_back(true);
  }
  Legend(cr, right, top, labels, colors, dashed);
}

// ----- top view -----------------------------------------------------------------------------
void DrawTopView(cairo_t* cr, double w, double h, const RunRecord& r, const RunSeries& s) {
  Axes ax{cr, 55, 30, w - 75, h - 75};
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  auto grow = [&](const Vec3& p, double pad = 0) {
    x0 = std::min(x0, p.x() - pad);
    x1 = std::max(x1, p.x() + pad);
    y0 = std::min(y0, p.y() - pad);
    y1 = std::max(y1, p.y() + pad);
  };
  for (const Vec3& p : s.position) grow(p);
  for (const auto& a : r.agents) {
    grow(a.start, a.shape.BoundingRadius());
    grow(a.goal, a.shape.BoundingRadius());
  }
  for (const Polytope& o : r.obstacles) {
    for (const Vec3& v : o.vertices()) grow(v);
  }
  for (const MovingObstacleSample& m : r.moving_samples) {
    grow(m.position, r.moving_obstacles.at(m.obstacle).radius);
  }
  if (!(x1 > x0)) x0 = -1, x1 = 1;
  if (!(y1 > y0)) y0 = -1, y1 = 1;
  const double pad = 0.06 * std::max(x1 - x0, y1 - y0) + 0.2;
  ax.x0 = x0 - pad, ax.x1 = x1 + pad, ax.y0 = y0 - pad, ax.y1 = y1 + pad;
  ax.EqualAspect();
  ax.Frame("x [m]", "y [m]", "Top view: " + r.scenario);
  cairo_save(cr);
  cairo_rectangle(cr, ax.left, ax.top, ax.width, ax.height);
  cairo_clip(cr);
  for (const Polytope& o : r.obstacles) {
    PolygonPath(ax, HullXy(o.vertices()));
    cairo_set_source_rgba(cr, 0.45, 0.5, 0.58, 0.55);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.25, 0.28, 0.33);
    cairo_set_line_width(cr, 0.8);
    cairo_stroke(cr);
  }
  const double scale = ax.width / (ax.x1 - ax.x0);
  // Moving obstacles: dashed traces, and their footprint at the end of the run.
  for (int m = 0; m < static_cast<int>(r.moving_obstacles.size()); ++m) {
    const std::vector<Vec3> trace = MovingTrace(r, m);
    if (trace.empty()) continue;
    std::vector<double> x, y;
    for (const Vec3& p : trace) x.push_back(p.x()), y.push_back(p.y());
    ax.Line(x, y, kMovingObstacleColor, 1.1, true);
    const MovingObstacleSpec& o = r.moving_obstacles[m];
    const Vec3& p = trace.back();
    if (o.shape == MovingObstacleSpec::Shape::kSphere) {
      cairo_arc(cr, ax.X(p.x()), ax.Y(p.y()), std::max(1.5, o.radius * scale), 0, 2 * kPi);
    } else {
      PolygonPath(ax, HullXy(o.body.Translated(p).vertices()));
    }
    SetColor(cr, kMovingObstacleColor, 0.3);
    cairo_fill(cr);
  }
  for (int i = 0; i < s.num_agents; ++i) {
    const Rgb c = AgentColor(i);
    ax.Line(AgentCoord(s, i, 0), AgentCoord(s, i, 1), c, 1.3);
    const RunRecordAgent& a = r.agents[i];
    SetColor(cr, c);
    cairo_set_line_width(cr, 1.2);
    cairo_arc(cr, ax.X(a.start.x()), ax.Y(a.start.y()), 3, 0, 2 * kPi);
    cairo_stroke(cr);
    Cross(cr, ax.X(a.goal.x()), ax.Y(a.goal.y()), 3.5);
    if (s.num_ticks > 0) {  // final position with the safety radius to scale
      const Vec3& p = s.Position(s.num_ticks - 1, i);
      SetColor(cr, c, 0.25);
      cairo_arc(cr, ax.X(p.x()), ax.Y(p.y()), std::max(1.5, a.shape.BoundingRadius() * scale), 0,
                2 * kPi);
      cairo_fill(cr);
    }
  }
  cairo_restore(cr);
  TrajectoryLegend(cr, ax.left + ax.width - 4, ax.top + 4, r);
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  Text(cr, ax.left, h - 10,
       r.moving_obstacles.empty()
           ? "o start   x goal   disc: safety radius at the end"
           : "o start   x goal   disc: safety radius at the end   dashed: moving obstacles",
       8, Align::kLeft);
}

// ----- 3D trajectories ---------------------------------------------------------------------------
struct View3D {
  Vec3 dir, right, up;  // dir points from the scene towards the camera
  double scale = 1, ox = 0, oy = 0;
  Eigen::Vector2d Raw(const Vec3& p) const { return {p.dot(right), p.dot(up)}; }
  Eigen::Vector2d Screen(const Vec3& p) const {
    const auto q = Raw(p);
    return {ox + scale * q.x(), oy - scale * q.y()};
  }
  double Depth(const Vec3& p) const { return p.dot(dir); }
};

// True when the segment from `p` towards the camera passes through the convex `o`.
bool Occluded(const Polytope& o, const Vec3& p, const Vec3& dir) {
  double t0 = 1e-6, t1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < o.num_halfspaces(); ++i) {
    const double ad = o.A().row(i).dot(dir), slack = o.b()(i) - o.A().row(i).dot(p);
    if (std::abs(ad) < 1e-12) {
      if (slack < 0) return false;
    } else if (ad > 0) {
      t1 = std::min(t1, slack / ad);
    } else {
      t0 = std::max(t0, slack / ad);
    }
    if (t0 > t1) return false;
  }
  return true;
}

void DrawTrajectories3d(cairo_t* cr, double w, double h, const RunRecord& r, const RunSeries& s) {
  const double az = -60 * kPi / 180, el = 28 * kPi / 180;  // matplotlib's default view
  View3D v;
  v.dir = Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  v.right = Vec3(-std::sin(az), std::cos(az), 0);
  v.up = v.dir.cross(v.right) * -1.0;
  if (v.up.z() < 0) v.up = -v.up;

  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  auto grow = [&](const Vec3& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const Vec3& p : s.position) grow(p);
  for (const auto& a : r.agents) {
    grow(a.start);
    grow(a.goal);
  }
  for (const Polytope& o : r.obstacles) {
    for (const Vec3& p : o.vertices()) grow(p);
  }
  for (const MovingObstacleSample& m : r.moving_samples) grow(m.position);
  if (!(hi.x() >= lo.x())) lo = Vec3::Zero(), hi = Vec3::Ones();
  lo.z() = std::min(lo.z(), r.bounds_min.z());
  for (int i = 0; i < 3; ++i) {
    const double pad = 0.05 * (hi[i] - lo[i]) + 0.3;
    lo[i] -= pad;
    hi[i] += pad;
  }
  if (lo.z() < r.bounds_min.z()) lo.z() = std::min(r.bounds_min.z(), lo.z() + 0.3);

  // Fit the projected box into the figure (equal scale on every axis).
  std::vector<Vec3> corners;
  for (int c = 0; c < 8; ++c) {
    corners.emplace_back(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z());
  }
  double u0 = 1e300, u1 = -1e300, w0 = 1e300, w1 = -1e300;
  for (const Vec3& c : corners) {
    const auto q = v.Raw(c);
    u0 = std::min(u0, q.x()), u1 = std::max(u1, q.x());
    w0 = std::min(w0, q.y()), w1 = std::max(w1, q.y());
  }
  const double margin_x = 50, margin_top = 34, margin_bottom = 40;
  v.scale = std::min((w - 2 * margin_x) / (u1 - u0), (h - margin_top - margin_bottom) / (w1 - w0));
  v.ox = w / 2 - v.scale * (u0 + u1) / 2;
  v.oy = margin_top + (h - margin_top - margin_bottom) / 2 + v.scale * (w0 + w1) / 2;

  auto move = [&](const Vec3& p) {
    const auto q = v.Screen(p);
    cairo_move_to(cr, q.x(), q.y());
  };
  auto line = [&](const Vec3& p) {
    const auto q = v.Screen(p);
    cairo_line_to(cr, q.x(), q.y());
  };
  // Back panes: the floor and the two walls facing the camera, with grid lines.
  const double xb = v.dir.x() > 0 ? lo.x() : hi.x(), yb = v.dir.y() > 0 ? lo.y() : hi.y();
  const double xf = v.dir.x() > 0 ? hi.x() : lo.x(), yf = v.dir.y() > 0 ? hi.y() : lo.y();
  auto pane = [&](const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    move(a), line(b), line(c), line(d);
    cairo_close_path(cr);
    cairo_set_source_rgb(cr, 0.95, 0.95, 0.96);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.75, 0.75, 0.78);
    cairo_set_line_width(cr, 0.6);
    cairo_stroke(cr);
  };
  pane({lo.x(), lo.y(), lo.z()}, {hi.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), lo.z()},
       {lo.x(), hi.y(), lo.z()});
  pane({xb, lo.y(), lo.z()}, {xb, hi.y(), lo.z()}, {xb, hi.y(), hi.z()}, {xb, lo.y(), hi.z()});
  pane({lo.x(), yb, lo.z()}, {hi.x(), yb, lo.z()}, {hi.x(), yb, hi.z()}, {lo.x(), yb, hi.z()});
  const auto xt = NiceTicks(lo.x(), hi.x(), 5), yt = NiceTicks(lo.y(), hi.y(), 5),
             zt = NiceTicks(lo.z(), hi.z(), 4);
  cairo_set_source_rgb(cr, 0.84, 0.84, 0.86);
  cairo_set_line_width(cr, 0.4);
  for (double t : xt) {
    move({t, lo.y(), lo.z()}), line({t, hi.y(), lo.z()});
    move({t, yb, lo.z()}), line({t, yb, hi.z()});
  }
  for (double t : yt) {
    move({lo.x(), t, lo.z()}), line({hi.x(), t, lo.z()});
    move({xb, t, lo.z()}), line({xb, t, hi.z()});
  }
  for (double t : zt) {
    move({xb, lo.y(), t}), line({xb, hi.y(), t});
    move({lo.x(), yb, t}), line({hi.x(), yb, t});
  }
  cairo_stroke(cr);
  // Tick labels on the front edges of the floor and on a front vertical edge.
  const Vec3 centre = (lo + hi) / 2;
  auto label = [&](const Vec3& p, const std::string& text) {
    const auto q = v.Screen(p), c = v.Screen(Vec3(centre.x(), centre.y(), p.z()));
    Eigen::Vector2d d = q - c;
    if (d.norm() > 1e-9) d.normalize();
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    Text(cr, q.x() + 10 * d.x(), q.y() + 10 * d.y(), text, 8, Align::kCenter);
  };
  for (double t : xt) label({t, yf, lo.z()}, TickLabel(t));
  for (double t : yt) label({xf, t, lo.z()}, TickLabel(t));
  // The z axis on the vertical edge at the far left of the picture.
  Vec3 zedge(xf, yb, lo.z());
  for (const Vec3& c : {Vec3(xf, yb, lo.z()), Vec3(xb, yf, lo.z())}) {
    if (v.Screen(c).x() < v.Screen(zedge).x()) zedge = c;
  }
  for (double t : zt) {
    const auto q = v.Screen(Vec3(zedge.x(), zedge.y(), t));
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    Text(cr, q.x() - 6, q.y(), TickLabel(t), 8, Align::kRight);
  }
  {
    const auto qx = v.Screen(Vec3(centre.x(), yf, lo.z())), cx = v.Screen(centre);
    const auto qy = v.Screen(Vec3(xf, centre.y(), lo.z()));
    const auto qz = v.Screen(Vec3(zedge.x(), zedge.y(), centre.z()));
    Eigen::Vector2d dx = (qx - cx).normalized(), dy = (qy - cx).normalized();
    Text(cr, qx.x() + 28 * dx.x(), qx.y() + 28 * dx.y(), "x [m]", 9.5, Align::kCenter);
    Text(cr, qy.x() + 28 * dy.x(), qy.y() + 28 * dy.y(), "y [m]", 9.5, Align::kCenter);
    VerticalText(cr, qz.x() - 30, qz.y(), "z [m]", 9.5);
  }

  // Obstacle faces: split into those facing away (drawn first) and towards the camera.
  struct Face {
    std::vector<Vec3> points;
    double depth, shade;
    bool front;
  };
  std::vector<Face> faces;
  const Vec3 light = Vec3(0.3, -0.5, 0.8).normalized();
  for (const Polytope& o : r.obstacles) {
    for (int f = 0; f < o.num_halfspaces(); ++f) {
      const auto& idx = o.faces()[f];
      if (idx.size() < 3) continue;
      Face face;
      Vec3 c = Vec3::Zero();
      for (int i : idx) {
        face.points.push_back(o.vertices()[i]);
        c += o.vertices()[i];
      }
      c /= static_cast<double>(idx.size());
      const Vec3 n = o.A().row(f).transpose();
      face.depth = v.Depth(c);
      face.shade = 0.55 + 0.35 * std::max(0.0, n.dot(light));
      face.front = n.dot(v.dir) > 0;
      faces.push_back(face);
    }
  }
  std::sort(faces.begin(), faces.end(),
            [](const Face& a, const Face& b) { return a.depth < b.depth; });
  auto draw_faces = [&](bool front) {
    for (const Face& f : faces) {
      if (f.front != front) continue;
      move(f.points[0]);
      for (size_t i = 1; i < f.points.size(); ++i) line(f.points[i]);
      cairo_close_path(cr);
      cairo_set_source_rgba(cr, 0.42 * f.shade + 0.1, 0.48 * f.shade + 0.1, 0.58 * f.shade + 0.1,
                            front ? 0.78 : 0.9);
      cairo_fill_preserve(cr);
      cairo_set_source_rgba(cr, 0.2, 0.22, 0.27, 0.9);
      cairo_set_line_width(cr, 0.6);
      cairo_stroke(cr);
    }
  };
  // Trajectory segments: those hidden behind an obstacle go under its front faces.
  auto draw_segments = [&](bool hidden) {
    cairo_set_line_width(cr, 1.3);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    for (int i = 0; i < s.num_agents; ++i) {
      SetColor(cr, AgentColor(i), hidden ? 0.9 : 1.0);
      for (int k = 1; k < s.num_ticks; ++k) {
        const Vec3 &a = s.Position(k - 1, i), &b = s.Position(k, i);
        bool occluded = false;
        for (const Polytope& o : r.obstacles)
          occluded = occluded || Occluded(o, (a + b) / 2, v.dir);
        if (occluded != hidden) continue;
        move(a);
        line(b);
      }
      cairo_stroke(cr);
    }
  };
  // Moving obstacles' traces: dashed, over everything (no occlusion test).
  auto draw_moving_traces = [&]() {
    cairo_save(cr);
    const double dash[] = {5, 3};
    cairo_set_dash(cr, dash, 2, 0);
    cairo_set_line_width(cr, 1.1);
    SetColor(cr, kMovingObstacleColor, 0.9);
    for (int m = 0; m < static_cast<int>(r.moving_obstacles.size()); ++m) {
      const std::vector<Vec3> trace = MovingTrace(r, m);
      for (size_t k = 0; k < trace.size(); ++k) {
        if (k == 0) {
          move(trace[k]);
        } else {
          line(trace[k]);
        }
      }
      cairo_stroke(cr);
    }
    cairo_restore(cr);
  };
  draw_faces(false);
  draw_segments(true);
  draw_faces(true);
  draw_segments(false);
  draw_moving_traces();
  for (int i = 0; i < s.num_agents; ++i) {
    const RunRecordAgent& a = r.agents[i];
    SetColor(cr, AgentColor(i));
    cairo_set_line_width(cr, 1.2);
    const auto p = v.Screen(a.start), g = v.Screen(a.goal);
    cairo_arc(cr, p.x(), p.y(), 2.8, 0, 2 * kPi);
    cairo_stroke(cr);
    Cross(cr, g.x(), g.y(), 3.2);
  }
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  Text(cr, w / 2, 14, "Trajectories: " + r.scenario + " (" + r.controller + ")", 11, Align::kCenter,
       0.35, true);
  TrajectoryLegend(cr, w - 6, 28, r);
}

// ----- clearance -------------------------------------------------------------------------------
void DrawClearance(cairo_t* cr, double w, double h, const RunRecord& r, const RunSeries& s) {
  Axes ax{cr, 55, 30, w - 75, h - 75};
  double lo = 0, hi = 0.5;
  for (const auto* series : {&s.min_agent_clearance, &s.min_obstacle_clearance}) {
    for (double v : *series) {
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
  }
  const double pad = 0.06 * (hi - lo);
  ax.x0 = s.time.empty() ? 0 : s.time.front();
  ax.x1 = s.time.empty() ? 1 : std::max(s.time.back(), ax.x0 + 1e-3);
  ax.y0 = lo - pad;
  ax.y1 = hi + pad;
  ax.Frame("time [s]", "minimum clearance [m]", "Clearance: " + r.scenario);
  ax.Line({ax.x0, ax.x1}, {0, 0}, {0.84, 0.15, 0.16}, 1.0, true);
  std::vector<std::string> labels;
  std::vector<Rgb> colors;
  std::vector<bool> dashed;
  const Rgb agent_c{0.12, 0.47, 0.71}, obstacle_c{1.0, 0.5, 0.05};
  if (s.num_agents > 1) {
    ax.Line(s.time, s.min_agent_clearance, agent_c, 1.4);
    labels.push_back("between drones");
    colors.push_back(agent_c);
    dashed.push_back(false);
  }
  if (!r.obstacles.empty()) {
    ax.Line(s.time, s.min_obstacle_clearance, obstacle_c, 1.4);
    labels.push_back("to obstacles");
    colors.push_back(obstacle_c);
    dashed.push_back(false);
  }
  labels.push_back("collision (0 m)");
  colors.push_back({0.84, 0.15, 0.16});
  dashed.push_back(true);
  Legend(cr, ax.left + ax.width - 4, ax.top + 4, labels, colors, dashed);
}

// ----- speeds ----------------------------------------------------------------------------------
void DrawSpeeds(cairo_t* cr, double w, double h, const RunRecord& r, const RunSeries& s) {
  Axes ax{cr, 55, 30, w - 75, h - 75};
  double hi = 0.5;
  for (double v : s.speed) hi = std::max(hi, v);
  ax.x0 = s.time.empty() ? 0 : s.time.front();
  ax.x1 = s.time.empty() ? 1 : std::max(s.time.back(), ax.x0 + 1e-3);
  ax.y0 = 0;
  ax.y1 = hi * 1.08;
  ax.Frame("time [s]", "speed [m/s]", "Speeds: " + r.scenario);
  for (int i = 0; i < s.num_agents; ++i) {
    std::vector<double> v(s.num_ticks);
    for (int k = 0; k < s.num_ticks; ++k) v[k] = s.speed[static_cast<size_t>(k) * s.num_agents + i];
    ax.Line(s.time, v, AgentColor(i), 1.0);
  }
  if (r.agents.size() <= kMaxLegendAgents) {
    Legend(cr, ax.left + ax.width - 4, ax.top + 4, AgentLabels(r), AgentColors(r));
  }
}

// ----- solve-time histogram ----------------------------------------------------------------------
void DrawSolveHistogram(cairo_t* cr, double w, double h, const RunRecord& r, const RunSeries& s) {
  Axes ax{cr, 55, 30, w - 75, h - 75};
  std::vector<double> v = s.solve_ms_all;
  std::sort(v.begin(), v.end());
  const int bins = 30;
  double lo = 0, hi = v.empty() ? 1 : v.back();
  if (!(hi > lo)) hi = lo + 1;
  std::vector<int> count(bins, 0);
  for (double x : v) ++count[std::min(bins - 1, static_cast<int>((x - lo) / (hi - lo) * bins))];
  const int peak = std::max(1, *std::max_element(count.begin(), count.end()));
  ax.x0 = lo;
  ax.x1 = hi * 1.02;
  ax.y0 = 0;
  ax.y1 = peak * 1.1;
  ax.Frame("solve time [ms]", "solves", "Solve times: " + r.scenario + " (" + r.controller + ")");
  cairo_save(cr);
  for (int b = 0; b < bins; ++b) {
    const double x0 = lo + (hi - lo) * b / bins, x1 = lo + (hi - lo) * (b + 1) / bins;
    cairo_rectangle(cr, ax.X(x0), ax.Y(count[b]), ax.X(x1) - ax.X(x0), ax.Y(0) - ax.Y(count[b]));
  }
  cairo_set_source_rgba(cr, 0.12, 0.47, 0.71, 0.8);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_set_line_width(cr, 0.4);
  cairo_stroke(cr);
  cairo_restore(cr);
  if (!v.empty()) {
    double mean = 0;
    for (double x : v) mean += x;
    mean /= v.size();
    const double p95 =
        v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.95 * v.size())) - 1)];
    const Rgb mean_c{0.84, 0.15, 0.16}, p95_c{0.2, 0.2, 0.2};
    ax.Line({mean, mean}, {ax.y0, ax.y1}, mean_c, 1.2, true);
    ax.Line({p95, p95}, {ax.y0, ax.y1}, p95_c, 1.2, true);
    char a[64], b[64];
    std::snprintf(a, sizeof a, "mean %.2f ms", mean);
    std::snprintf(b, sizeof b, "p95 %.2f ms", p95);
    char c[64];
    std::snprintf(c, sizeof c, "%zu solves", v.size());
    Legend(cr, ax.left + ax.width - 4, ax.top + 4, {a, b, c}, {mean_c, p95_c, {1, 1, 1}},
           {true, true, false});
  }
}

using DrawFn = std::function<void(cairo_t*, double, double, const RunRecord&, const RunSeries&)>;

// Destroys `surface` (written to `path` with `status`) and adds `path` to `written`, or throws
// when writing failed.
void CloseFile(cairo_status_t status, cairo_surface_t* surface, const std::string& path,
               std::vector<std::string>* written) {
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error("cannot write " + path + ": " + cairo_status_to_string(status));
  }
  written->push_back(path);
}

void WriteOne(const std::string& stem, const DrawFn& draw, const RunRecord& r, const RunSeries& s,
              const FigureOptions& o, std::vector<std::string>* written) {
  auto paint = [&](cairo_t* cr) {
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    draw(cr, o.width_pt, o.height_pt, r, s);
  };
  if (o.svg) {
    const std::string path = stem + ".svg";
    cairo_surface_t* surface = cairo_svg_surface_create(path.c_str(), o.width_pt, o.height_pt);
    cairo_t* cr = cairo_create(surface);
    paint(cr);
    cairo_destroy(cr);
    cairo_surface_finish(surface);
    CloseFile(cairo_surface_status(surface), surface, path, written);
  }
  if (o.png) {
    const std::string path = stem + ".png";
    const int pw = static_cast<int>(std::lround(o.width_pt * o.png_scale));
    const int ph = static_cast<int>(std::lround(o.height_pt * o.png_scale));
    cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, pw, ph);
    cairo_t* cr = cairo_create(surface);
    cairo_scale(cr, o.png_scale, o.png_scale);
    paint(cr);
    cairo_destroy(cr);
    CloseFile(cairo_surface_write_to_png(surface, path.c_str()), surface, path, written);
  }
}

}  // namespace

std::vector<std::string> FigureNames() {
  return {"trajectories_3d", "top_view", "clearance", "solve_time_histogram", "speeds"};
}

std::vector<std::string> WriteFigures(const RunRecord& record, const RunSeries& series,
                                      const std::string& directory, const FigureOptions& options) {
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec) throw std::runtime_error("cannot create " + directory + ": " + ec.message());
  const std::vector<DrawFn> draws = {DrawTrajectories3d, DrawTopView, DrawClearance,
                                     DrawSolveHistogram, DrawSpeeds};
  const std::vector<std::string> names = FigureNames();
  std::vector<std::string> written;
  for (size_t i = 0; i < names.size(); ++i) {
    WriteOne((fs::path(directory) / names[i]).string(), draws[i], record, series, options,
             &written);
  }
  // Release cairo's font cache and fontconfig's configuration (both re-initialise on the next
  // use), so that a process that drew figures ends without reachable allocations in them.
  cairo_debug_reset_static_data();
  FcFini();
  return written;
}

}  // namespace swarmpc
