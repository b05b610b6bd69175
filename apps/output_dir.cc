#include "output_dir.h"

#include <unistd.h>

#include <filesystem>
#include <system_error>
#include <utility>

#include "cli_common.h"

namespace swarmpc::cli {
namespace fs = std::filesystem;

namespace {

/// `dir` without trailing slashes ("runs/x/" names the directory x, as "runs/x" does).
fs::path Clean(const fs::path& dir) {
  std::string text = dir.string();
  while (text.size() > 1 && text.back() == '/') text.pop_back();
  return fs::path(text);
}

/// `.NAME.TAG-PID` beside `dir` (same parent, so the same file system).
fs::path Sibling(const fs::path& dir, const std::string& tag) {
  const fs::path clean = Clean(dir);
  return clean.parent_path() /
         ("." + clean.filename().string() + "." + tag + "-" + std::to_string(getpid()));
}

}  // namespace

StagedOutput::StagedOutput(std::string final_dir, bool replace) : final_(std::move(final_dir)) {
  const fs::path dir(final_);
  const std::string leaf = Clean(dir).filename().string();
  if (leaf.empty() || leaf == "." || leaf == ".." || leaf == "/") {
    throw UsageError("--out '" + final_ + "': name a directory (not ., .. or /)");
  }
  std::error_code ec;
  const fs::file_status status = fs::status(dir, ec);
  if (fs::exists(status)) {
    if (!fs::is_directory(status)) {
      throw UsageError("--out " + final_ + ": exists and is not a directory");
    }
    if (!replace && !fs::is_empty(dir, ec)) {
      throw UsageError("--out " + final_ +
                       ": exists and is not empty; pass --force to replace it whole, or choose "
                       "another directory");
    }
  }
  const fs::path staging = Sibling(dir, "partial");
  if (!staging.parent_path().empty()) fs::create_directories(staging.parent_path(), ec);
  fs::remove_all(staging, ec);  // a leftover of a killed process with this pid
  ec.clear();
  fs::create_directory(staging, ec);
  if (ec || !fs::is_directory(staging)) {
    throw UsageError("--out " + final_ + ": cannot create a directory beside it" +
                     (ec ? ": " + ec.message() : ""));
  }
  staging_ = staging.string();
}

StagedOutput::~StagedOutput() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void StagedOutput::Commit() {
  const fs::path dir(final_);
  std::error_code ec;
  fs::path old;
  if (fs::exists(dir, ec)) {
    old = Sibling(dir, "old");
    fs::remove_all(old, ec);
    fs::rename(dir, old, ec);
    if (ec) throw std::runtime_error("cannot move " + final_ + " aside: " + ec.message());
  }
  fs::rename(staging_, dir, ec);
  if (ec) {
    if (!old.empty()) fs::rename(old, dir, ec);  // put the old run back
    throw std::runtime_error("cannot rename " + staging_ + " to " + final_ + ": " + ec.message());
  }
  committed_ = true;
  if (!old.empty()) fs::remove_all(old, ec);
}

ReportFiles StagedOutput::Relocated(ReportFiles files) const {
  const auto relocate = [this](std::string* path) {
    if (path->rfind(staging_, 0) == 0) *path = final_ + path->substr(staging_.size());
  };
  relocate(&files.html);
  relocate(&files.mcap);
  for (std::string& f : files.figures) relocate(&f);
  return files;
}

}  // namespace swarmpc::cli
