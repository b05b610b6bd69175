// A command's output directory, written whole or not at all (docs/cli.md, "Outputs"): the files
// go into a hidden sibling that is renamed into place once complete, so an interrupt, a full
// disk or an error leaves the old directory (or none) and never a mix of two runs.
#pragma once

#include <string>

#include "swarmpc/report/report.h"

namespace swarmpc::cli {

class StagedOutput {
 public:
  /// Refuses (UsageError: exit 2, before anything is flown) a `final_dir` that exists and is not
  /// a directory, or is a directory that is not empty unless `replace`. Creates the staging
  /// sibling `.NAME.partial-PID` now, so that an unwritable place fails at once too.
  StagedOutput(std::string final_dir, bool replace);
  /// Removes the staging directory if it was not committed (an error on the way).
  ~StagedOutput();
  StagedOutput(const StagedOutput&) = delete;
  StagedOutput& operator=(const StagedOutput&) = delete;

  const std::string& staging() const { return staging_; }
  const std::string& final_dir() const { return final_; }

  /// Puts the staging directory in place of `final_dir`: a rename on the same file system, the
  /// old directory (if any) moved aside first and removed after. Throws std::runtime_error.
  void Commit();

  /// `files` as they are named once committed.
  ReportFiles Relocated(ReportFiles files) const;

 private:
  std::string final_, staging_;
  bool committed_ = false;
};

}  // namespace swarmpc::cli
