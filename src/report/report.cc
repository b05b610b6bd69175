#include "swarmpc/report/report.h"

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "swarmpc/report/html_report.h"
#include "swarmpc/report/run_series.h"

namespace swarmpc {

ReportFiles WriteReport(const RunRecord& record, const std::string& directory,
                        const ReportOptions& options) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec) throw std::runtime_error("cannot create " + directory + ": " + ec.message());
  const RunSeries series = ComputeRunSeries(record);
  ReportFiles files;
  if (options.html) {
    files.html = (fs::path(directory) / "report.html").string();
    const std::string page = RenderHtmlReport(record, series);
    std::ofstream out(files.html, std::ios::binary);
    if (!out) throw std::runtime_error("cannot write " + files.html);
    out << page;
    if (!out) throw std::runtime_error("error writing " + files.html);
    files.html_bytes = static_cast<long>(page.size());
  }
  if (options.figures) {
    files.figures =
        WriteFigures(record, series, (fs::path(directory) / "figures").string(), options.figure);
  }
  if (options.mcap) {
    files.mcap = (fs::path(directory) / "run.mcap").string();
    files.mcap_summary = WriteRunMcap(record, series, files.mcap);
  }
  return files;
}

ReportFiles RegenerateReport(const std::string& directory, const ReportOptions& options) {
  return WriteReport(ReadRunRecord(directory), directory, options);
}

}  // namespace swarmpc
