#pragma once
// Helpers shared by the subcommands: option validators that reject NaN, and
// the output-path rules (docs/failure_behaviour.md): every output path is
// checked before anything is written, outputs go to temporary files renamed
// on success, and nothing is written inside the dataset being read.

#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "stagvio/core/status.hpp"

namespace stagvio::cli {

/// Like CLI::Range(lo, hi) for numbers, but NaN and infinities fail
/// (CLI::Range compares, and every comparison with NaN is false).
inline CLI::Validator finiteRange(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& input) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(input, v)) return "not a number: " + input;
        if (!std::isfinite(v)) return "must be a finite number (got " + input + ")";
        if (v < lo || v > hi) {
          return "value " + input + " not in range [" + CLI::detail::to_string(lo) + " - " +
                 CLI::detail::to_string(hi) + "]";
        }
        return std::string();
      },
      "FINITE in [" + CLI::detail::to_string(lo) + " - " + CLI::detail::to_string(hi) + "]");
}

/// Any finite number.
inline CLI::Validator finiteNumber() {
  return CLI::Validator(
      [](std::string& input) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(input, v)) return "not a number: " + input;
        if (!std::isfinite(v)) return "must be a finite number (got " + input + ")";
        return std::string();
      },
      "FINITE");
}

namespace fs = std::filesystem;

/// The first existing ancestor of `p` (p itself when it exists); empty when none.
inline fs::path firstExistingAncestor(const fs::path& p) {
  fs::path a = fs::absolute(p);
  std::error_code ec;
  while (!a.empty() && !fs::exists(a, ec)) {
    if (a == a.parent_path()) return fs::path();
    a = a.parent_path();
  }
  return a;
}

/// An output folder `option` can be created (or exists as a folder): throws
/// IoError naming the option and the blocking path otherwise. Writes nothing.
inline void checkOutputDir(const std::string& option, const std::string& dir) {
  if (dir.empty()) throw IoError(option + ": empty path");
  std::error_code ec;
  // fs::exists follows the link: a dangling one reads as absent, then
  // creating the folder fails with "File exists".
  if (fs::is_symlink(dir, ec) && !fs::exists(dir, ec)) {
    throw IoError(option + ": " + dir + " is a symbolic link to " + fs::read_symlink(dir, ec).string() +
                  ", which does not exist: create its target or remove the link");
  }
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    throw IoError(option + ": " + dir + " exists and is not a folder");
  }
  const fs::path anc = firstExistingAncestor(dir);
  if (!anc.empty() && !fs::is_directory(anc, ec)) {
    throw IoError(option + ": cannot create " + dir + ": " + anc.string() + " is a file, not a folder");
  }
}

/// An output file `option` can be written: not a folder, its parent creatable.
inline void checkOutputFile(const std::string& option, const std::string& file) {
  if (file.empty()) throw IoError(option + ": empty path");
  std::error_code ec;
  if (fs::is_directory(file, ec)) throw IoError(option + ": " + file + " is a folder, expected a file name");
  const fs::path parent = fs::absolute(file).parent_path();
  const fs::path anc = firstExistingAncestor(parent);
  if (!anc.empty() && !fs::is_directory(anc, ec)) {
    throw IoError(option + ": cannot write " + file + ": " + anc.string() + " is a file, not a folder");
  }
}

/// True when `p` is `root` or lies under it (after resolving symlinks of the
/// existing part and "..").
inline bool isInside(const fs::path& p, const fs::path& root) {
  std::error_code ec;
  const fs::path a = fs::weakly_canonical(fs::absolute(p), ec);
  if (ec) return false;
  const fs::path r = fs::weakly_canonical(fs::absolute(root), ec);
  if (ec) return false;
  auto ai = a.begin();
  for (auto ri = r.begin(); ri != r.end(); ++ri, ++ai) {
    if (ri->empty()) continue;  // trailing separator
    if (ai == a.end() || *ai != *ri) return false;
  }
  return true;
}

/// Refuses an output path inside the dataset being read (it would overwrite
/// the input: `--visualize D/mav0/cam0/data` replaced every image).
inline void refuseInsideInput(const std::string& option, const std::string& out, const std::string& input) {
  if (isInside(out, input)) {
    throw IoError(option + ": " + out + " is inside the input " + input + "; write the outputs elsewhere");
  }
}

/// Files written under temporary names and renamed into place by commit();
/// the destructor removes whatever was not committed, so a failing run leaves
/// the previous outputs untouched.
class StagedFiles {
 public:
  StagedFiles() = default;
  StagedFiles(const StagedFiles&) = delete;
  StagedFiles& operator=(const StagedFiles&) = delete;
  ~StagedFiles() {
    std::error_code ec;
    for (const auto& f : files_) fs::remove(f.tmp, ec);
  }
  /// The temporary path to write `final_path`'s content to.
  std::string add(const fs::path& final_path) {
    fs::path tmp = final_path;
    tmp += ".partial";
    files_.push_back({final_path, tmp});
    return tmp.string();
  }
  /// Removes `stale` first (so no old file is ever left beside new ones),
  /// then renames every staged file in the order added.
  void commit(const std::vector<fs::path>& stale = {}) {
    std::error_code ec;
    for (const auto& s : stale) fs::remove(s, ec);
    for (const auto& f : files_) {
      fs::rename(f.tmp, f.final_path, ec);
      if (ec) throw IoError("cannot rename " + f.tmp.string() + " to " + f.final_path.string() + ": " + ec.message());
    }
    files_.clear();
  }

 private:
  struct Entry {
    fs::path final_path, tmp;
  };
  std::vector<Entry> files_;
};

}  // namespace stagvio::cli
