// The cairo drawing primitives of the run figures (internal to report/): colours, text, a 2D
// plot area with grid, ticks and polylines, legends and polygon outlines. Lengths are in points
// of the surface unless a function says data units.
#pragma once

#include <cairo.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc::plot {

inline constexpr double kPi = 3.14159265358979323846;

/// A colour, each channel in [0, 1].
struct Rgb {
  double r, g, b;
};

/// Sets the source colour of `cr` to `c` with opacity `alpha`.
void SetColor(cairo_t* cr, Rgb c, double alpha = 1.0);

/// Round tick steps 1, 2, 5 × 10^k covering [lo, hi] with about `target` intervals.
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

/// `v` as a tick label ("%g").
std::string TickLabel(double v);

enum class Align { kLeft, kCenter, kRight };

/// Draws `s` (DejaVu Sans, `size` pt) aligned horizontally by `h` at x and vertically so that y
/// lies `v_align` × size above the baseline.
void Text(cairo_t* cr, double x, double y, const std::string& s, double size, Align h,
          double v_align = 0.35, bool bold = false);

/// Draws `s` centred on (x, y), rotated to read bottom to top.
void VerticalText(cairo_t* cr, double x, double y, const std::string& s, double size);

/// A 2D plot area: data limits [x0, x1] × [y0, y1] mapped onto the rectangle (left, top,
/// width, height) of the surface, y up.
struct Axes {
  cairo_t* cr;
  double left, top, width, height;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  /// Surface x of data x `v`.
  double X(double v) const { return left + (v - x0) / (x1 - x0) * width; }
  /// Surface y of data y `v`.
  double Y(double v) const { return top + height - (v - y0) / (y1 - y0) * height; }
  /// Widens the data limits about their centre so that both axes have the same scale.
  void EqualAspect();
  /// Grid, frame, ticks with labels, axis labels and title.
  void Frame(const std::string& xlabel, const std::string& ylabel, const std::string& title);
  /// Polyline through (x[i], y[i]) in data units, clipped to the area; NaN values break it.
  void Line(const std::vector<double>& x, const std::vector<double>& y, Rgb color,
            double line_width = 1.2, bool dashed = false);
};

/// A legend box whose top right corner is (right, top): one row per label, with a line in its
/// colour (dashed where `dashed[i]`).
void Legend(cairo_t* cr, double right, double top, const std::vector<std::string>& labels,
            const std::vector<Rgb>& colors, const std::vector<bool>& dashed = {});

/// 2D convex hull (monotone chain) of the xy-projection of `points`, counter-clockwise.
std::vector<Eigen::Vector2d> HullXy(const std::vector<Vec3>& points);

/// Adds the closed polygon through `points` (data units of `ax`) to the current path.
void PolygonPath(const Axes& ax, const std::vector<Eigen::Vector2d>& points);

/// Strokes an × of half-width `r` centred on (x, y).
void Cross(cairo_t* cr, double x, double y, double r);

}  // namespace swarmpc::plot
