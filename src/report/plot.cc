#include "plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace swarmpc::plot {

void SetColor(cairo_t* cr, Rgb c, double alpha) { cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha); }

std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return ticks;
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step) {
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  }
  return ticks;
}

std::string TickLabel(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void Text(cairo_t* cr, double x, double y, const std::string& s, double size, Align h,
          double v_align, bool bold) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  double dx = -e.x_bearing;
  if (h == Align::kCenter) dx -= e.width / 2;
  if (h == Align::kRight) dx -= e.width;
  cairo_move_to(cr, x + dx, y + v_align * size);
  cairo_show_text(cr, s.c_str());
}

void VerticalText(cairo_t* cr, double x, double y, const std::string& s, double size) {
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, -kPi / 2);
  Text(cr, 0, 0, s, size, Align::kCenter);
  cairo_restore(cr);
}

void Axes::EqualAspect() {
  const double sx = (x1 - x0) / width, sy = (y1 - y0) / height, s = std::max(sx, sy);
  const double cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  x0 = cx - s * width / 2;
  x1 = cx + s * width / 2;
  y0 = cy - s * height / 2;
  y1 = cy + s * height / 2;
}

void Axes::Frame(const std::string& xlabel, const std::string& ylabel, const std::string& title) {
  cairo_save(cr);
  cairo_set_line_width(cr, 0.5);
  cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
  for (double t : NiceTicks(x0, x1)) {
    cairo_move_to(cr, X(t), top);
    cairo_line_to(cr, X(t), top + height);
  }
  for (double t : NiceTicks(y0, y1)) {
    cairo_move_to(cr, left, Y(t));
    cairo_line_to(cr, left + width, Y(t));
  }
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  cairo_set_line_width(cr, 0.8);
  cairo_rectangle(cr, left, top, width, height);
  cairo_stroke(cr);
  for (double t : NiceTicks(x0, x1)) {
    cairo_move_to(cr, X(t), top + height);
    cairo_line_to(cr, X(t), top + height + 3);
    cairo_stroke(cr);
    Text(cr, X(t), top + height + 10, TickLabel(t), 8.5, Align::kCenter);
  }
  for (double t : NiceTicks(y0, y1)) {
    cairo_move_to(cr, left - 3, Y(t));
    cairo_line_to(cr, left, Y(t));
    cairo_stroke(cr);
    Text(cr, left - 5, Y(t), TickLabel(t), 8.5, Align::kRight);
  }
  Text(cr, left + width / 2, top + height + 25, xlabel, 10, Align::kCenter);
  VerticalText(cr, left - 36, top + height / 2, ylabel, 10);
  Text(cr, left + width / 2, top - 12, title, 11, Align::kCenter, 0.35, true);
  cairo_restore(cr);
}

void Axes::Line(const std::vector<double>& x, const std::vector<double>& y, Rgb color,
                double line_width, bool dashed) {
  cairo_save(cr);
  cairo_rectangle(cr, left, top, width, height);
  cairo_clip(cr);
  SetColor(cr, color);
  cairo_set_line_width(cr, line_width);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  if (dashed) {
    const double dash[] = {5, 3};
    cairo_set_dash(cr, dash, 2, 0);
  }
  bool pen_down = false;
  for (size_t i = 0; i < x.size() && i < y.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
      pen_down = false;
      continue;
    }
    if (pen_down) {
      cairo_line_to(cr, X(x[i]), Y(y[i]));
    } else {
      cairo_move_to(cr, X(x[i]), Y(y[i]));
    }
    pen_down = true;
  }
  cairo_stroke(cr);
  cairo_restore(cr);
}

void Legend(cairo_t* cr, double right, double top, const std::vector<std::string>& labels,
            const std::vector<Rgb>& colors, const std::vector<bool>& dashed) {
  if (labels.empty()) return;
  const double row = 12;
  double width = 0;
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 8.5);
  for (const std::string& l : labels) {
    cairo_text_extents_t e;
    cairo_text_extents(cr, l.c_str(), &e);
    width = std::max(width, e.x_advance);
  }
  const double box_w = width + 30, box_h = row * labels.size() + 6;
  cairo_save(cr);
  cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
  cairo_rectangle(cr, right - box_w, top, box_w, box_h);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.7, 0.7, 0.7);
  cairo_set_line_width(cr, 0.5);
  cairo_stroke(cr);
  for (size_t i = 0; i < labels.size(); ++i) {
    const double y = top + 3 + row * (i + 0.5);
    SetColor(cr, colors[i]);
    cairo_set_line_width(cr, 1.5);
    if (i < dashed.size() && dashed[i]) {
      const double dash[] = {4, 2};
      cairo_set_dash(cr, dash, 2, 0);
    }
    cairo_move_to(cr, right - box_w + 4, y);
    cairo_line_to(cr, right - box_w + 20, y);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    Text(cr, right - box_w + 24, y, labels[i], 8.5, Align::kLeft);
  }
  cairo_restore(cr);
}

std::vector<Eigen::Vector2d> HullXy(const std::vector<Vec3>& points) {
  std::vector<Eigen::Vector2d> p;
  for (const Vec3& v : points) p.emplace_back(v.x(), v.y());
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return p;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

void PolygonPath(const Axes& ax, const std::vector<Eigen::Vector2d>& points) {
  for (size_t i = 0; i < points.size(); ++i) {
    const double x = ax.X(points[i].x()), y = ax.Y(points[i].y());
    i == 0 ? cairo_move_to(ax.cr, x, y) : cairo_line_to(ax.cr, x, y);
  }
  cairo_close_path(ax.cr);
}

void Cross(cairo_t* cr, double x, double y, double r) {
  cairo_move_to(cr, x - r, y - r);
  cairo_line_to(cr, x + r, y + r);
  cairo_move_to(cr, x - r, y + r);
  cairo_line_to(cr, x + r, y - r);
  cairo_stroke(cr);
}

}  // namespace swarmpc::plot
