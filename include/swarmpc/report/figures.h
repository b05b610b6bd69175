// Publication figures of a run, drawn once with cairo and written as SVG and PNG.
#pragma once

#include <string>
#include <vector>

#include "swarmpc/io/run_record.h"
#include "swarmpc/report/run_series.h"

namespace swarmpc {

struct FigureOptions {
  double width_pt = 480;   ///< figure width [pt] (SVG size; 1 pt = 1/72 in)
  double height_pt = 360;  ///< figure height [pt]
  double png_scale = 2.0;  ///< PNG pixels per pt (2 → 960×720 px), > 0
  bool svg = true;
  bool png = true;
};

/// The figures `WriteFigures` draws (file stems): trajectories_3d (oblique 3D view, equal
/// axes, obstacles as shaded solids), top_view (xy plane), clearance (minimum agent–agent and
/// agent–obstacle clearance over time with the collision line at 0), solve_time_histogram,
/// speeds (‖v‖ of every drone over time).
std::vector<std::string> FigureNames();

/// Writes every figure as `directory`/NAME.svg and NAME.png (directory created when missing)
/// and returns the paths written. Throws std::runtime_error when a file cannot be written.
std::vector<std::string> WriteFigures(const RunRecord& record, const RunSeries& series,
                                      const std::string& directory,
                                      const FigureOptions& options = {});

}  // namespace swarmpc
