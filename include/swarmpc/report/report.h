// Everything a run leaves for people to look at: report.html, figures/ and run.mcap.
#pragma once

#include <string>
#include <vector>

#include "swarmpc/io/run_record.h"
#include "swarmpc/report/figures.h"
#include "swarmpc/report/run_mcap.h"

namespace swarmpc {

struct ReportOptions {
  bool html = true;     ///< report.html
  bool figures = true;  ///< figures/*.svg, *.png
  bool mcap = true;     ///< run.mcap
  FigureOptions figure;
};

/// What `WriteReport` wrote.
struct ReportFiles {
  std::string html;                  ///< path of report.html ("" when not written)
  std::vector<std::string> figures;  ///< paths of the figure files
  std::string mcap;                  ///< path of run.mcap
  McapSummary mcap_summary;
  long html_bytes = 0;
};

/// Writes the report of `record` into `directory` (report.html, figures/, run.mcap).
/// Throws std::runtime_error when a file cannot be written or the record is inconsistent.
ReportFiles WriteReport(const RunRecord& record, const std::string& directory,
                        const ReportOptions& options = {});

/// Reads the run in `directory` (`ReadRunRecord`) and writes its report there.
ReportFiles RegenerateReport(const std::string& directory, const ReportOptions& options = {});

}  // namespace swarmpc
