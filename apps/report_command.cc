// `swarmpc report DIR`: regenerates report.html, figures/ and run.mcap from a finished run's
// files (metrics.json, trajectory.csv, predictions.csv, run.json).
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "cli_common.h"
#include "swarmpc/report/report.h"

namespace swarmpc::cli {
namespace {

void PrintReportFiles(const ReportFiles& files) {
  if (!files.html.empty()) {
    std::printf("  %-10s %s (%.1f MB)\n", "report", files.html.c_str(), files.html_bytes / 1e6);
  }
  if (!files.figures.empty()) {
    const std::string dir = std::filesystem::path(files.figures.front()).parent_path().string();
    std::printf("  %-10s %s/ (%zu files: SVG and PNG)\n", "figures", dir.c_str(),
                files.figures.size());
  }
  if (!files.mcap.empty()) {
    std::printf("  %-10s %s (%ld messages, %d channels)\n", "log", files.mcap.c_str(),
                files.mcap_summary.messages, files.mcap_summary.channels);
  }
}

struct ReportArgs {
  std::string directory;
  bool no_figures = false, no_mcap = false;
};

const bool kRegistered = RegisterCommand(40, [](CLI::App& app) -> CommandRunner {
  static ReportArgs args;
  CLI::App* cmd = app.add_subcommand(
      "report", "Regenerate report.html, figures/ and run.mcap from a finished run directory");
  cmd->add_option("dir", args.directory, "Run directory (written by `swarmpc run`)")->required();
  cmd->add_flag("--no-figures", args.no_figures, "Skip figures/");
  cmd->add_flag("--no-mcap", args.no_mcap, "Skip run.mcap");
  return [] {
    namespace fs = std::filesystem;
    if (!fs::is_directory(args.directory)) {
      throw UsageError(args.directory + ": not a directory");
    }
    for (const char* f : {"metrics.json", "trajectory.csv", "run.json"}) {
      if (!fs::exists(fs::path(args.directory) / f)) {
        throw UsageError(args.directory + ": no " + f + " (not a swarmpc run directory?)");
      }
    }
    ReportOptions options;
    options.figures = !args.no_figures;
    options.mcap = !args.no_mcap;
    ReportFiles files;
    try {
      files = RegenerateReport(args.directory, options);
    } catch (const std::runtime_error& e) {  // malformed run files are bad input
      throw UsageError(e.what());
    }
    std::printf("swarmpc report: %s\n", args.directory.c_str());
    PrintReportFiles(files);
    return kExitOk;
  };
});

}  // namespace

void PrintReportSummary(const ReportFiles& files) { PrintReportFiles(files); }

}  // namespace swarmpc::cli
