#pragma once
// Helpers shared by the subcommands: option validators that reject NaN, and
// the output-path rules (docs/failure_behaviour.md): every output path is
// checked before anything is written, outputs go to temporary files renamed
// on success, and nothing is written inside the dataset being read.

#include <CLI/CLI.hpp>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <string>
#include <sys/file.h>
#include <system_error>
#include <unistd.h>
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

/// The file name's extension in lower case (".avi" for "v.AVI").
inline std::string lowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

/// True for a --visualize target that is a video file (.avi / .mp4, any case).
inline bool isVideoPath(const std::string& path) {
  const std::string ext = lowerExtension(path);
  return ext == ".avi" || ext == ".mp4";
}

/// True for "<digits>.png", the name of a frame's image or overlay.
inline bool isStampPng(const std::string& name) {
  return name.size() > 4 && name.compare(name.size() - 4, 4, ".png") == 0 &&
         name.find_first_not_of("0123456789") == name.size() - 4;
}

/// ".partial-<pid>": temporary names of two processes never meet.
inline std::string partialSuffix() { return ".partial-" + std::to_string(::getpid()); }

/// Removes what a killed stagvio process left in `dir` (SIGKILL, power
/// loss): entries named "*.partial-<pid>*" whose process no longer exists.
/// Returns how many were removed.
inline int sweepStalePartials(const fs::path& dir) {
  int removed = 0;
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    const auto at = n.find(".partial-");
    if (at == std::string::npos) continue;
    const std::string digits = n.substr(at + 9, n.find_first_not_of("0123456789", at + 9) - (at + 9));
    if (digits.empty() || digits.size() > 9) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid != ::getpid() && ::kill(pid, 0) != 0 && errno == ESRCH) stale.push_back(e.path());
  }
  for (const fs::path& p : stale) removed += fs::remove_all(p, ec) > 0;
  return removed;
}

/// The dataset folder (one holding mav0/) that `p` is or lies in, or empty.
/// A path through a folder named mav0 lies in that folder's parent.
inline fs::path datasetContaining(const fs::path& p) {
  std::error_code ec;
  fs::path a = fs::weakly_canonical(fs::absolute(p), ec);
  if (ec) return fs::path();
  for (; !a.empty(); a = a.parent_path()) {
    if (a.filename() == "mav0") return a.parent_path();
    if (fs::is_directory(a / "mav0", ec)) return a;
    if (a == a.parent_path()) break;
  }
  return fs::path();
}

/// Refuses an output path inside any dataset folder (not only the one being
/// read: `--visualize other/mav0/cam0/data` replaced its images).
inline void refuseInsideDataset(const std::string& option, const std::string& out) {
  const fs::path d = datasetContaining(out);
  if (!d.empty()) {
    throw IoError(option + ": " + out + " is inside the dataset " + d.string() +
                  " (it holds mav0/); write the outputs elsewhere");
  }
}

/// True when `a` and `b` name one file (hard links and symlinks included),
/// or, where one does not exist yet, the same resolved path.
inline bool samePath(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  const fs::path ca = fs::weakly_canonical(fs::absolute(a), ec);
  const fs::path cb = fs::weakly_canonical(fs::absolute(b), ec);
  return !ca.empty() && ca == cb;
}

/// An option and the path it names.
struct NamedPath {
  std::string option, path;
};

/// The rules every command's outputs follow (docs/failure_behaviour.md,
/// "Outputs"): none lies inside a dataset, none is one of the command's
/// inputs, and no two name the same file. Throws IoError naming both options.
inline void refuseOutputCollisions(const std::vector<NamedPath>& outputs, const std::vector<NamedPath>& inputs) {
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    const NamedPath& o = outputs[k];
    if (o.path.empty()) continue;
    refuseInsideDataset(o.option, o.path);
    for (const NamedPath& i : inputs) {
      if (i.path.empty()) continue;
      std::error_code ec;
      if (samePath(o.path, i.path)) {
        throw IoError(o.option + " " + o.path + " is the " + i.option + " input: it would be replaced; write the " +
                      "results elsewhere");
      }
      if (fs::is_directory(i.path, ec) && isInside(o.path, i.path)) {
        throw IoError(o.option + " " + o.path + " is inside the " + i.option + " input " + i.path +
                      "; write the results elsewhere");
      }
    }
    for (std::size_t m = k + 1; m < outputs.size(); ++m) {
      if (!outputs[m].path.empty() && samePath(o.path, outputs[m].path)) {
        throw IoError(o.option + " and " + outputs[m].option + " both name " + o.path +
                      ": one would replace the other; give each its own file");
      }
    }
  }
}

/// An exclusive, advisory lock on an output folder for as long as the object
/// lives (flock on the folder itself: nothing is left behind). A second
/// stagvio process writing the same folder fails at once, naming it.
class FolderLock {
 public:
  FolderLock(const std::string& option, const std::string& dir) {
    fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd_ < 0) throw IoError(option + ": cannot open " + dir + ": " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      ::close(fd_);
      fd_ = -1;
      if (err == EWOULDBLOCK) {
        throw IoError(option + ": " + dir +
                      " is being written by another stagvio process; wait for it to finish or choose another folder");
      }
      throw IoError(option + ": cannot lock " + dir + ": " + std::strerror(err));
    }
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  ~FolderLock() {
    if (fd_ >= 0) ::close(fd_);  // closing releases the lock
  }

 private:
  int fd_ = -1;
};

/// A folder written as a whole: its content goes to a hidden sibling
/// (".NAME.partial-<pid>") and commit() swaps it in for `final_dir`, so a
/// failing or interrupted command leaves the earlier folder as it was and
/// never mixes old files with new ones. The destructor removes an
/// uncommitted sibling.
class StagedFolder {
 public:
  explicit StagedFolder(const fs::path& final_dir) {
    std::error_code ec;
    // A symbolic link is followed: its target is what gets replaced.
    final_ = fs::weakly_canonical(fs::absolute(final_dir), ec);
    if (ec) final_ = fs::absolute(final_dir).lexically_normal();
    if (final_.filename().empty()) final_ = final_.parent_path();  // trailing separator
    staging_ = final_.parent_path() / ("." + final_.filename().string() + partialSuffix());
    fs::remove_all(staging_, ec);
    fs::create_directories(staging_, ec);
    if (ec) throw IoError("cannot create " + staging_.string() + ": " + ec.message());
  }
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;
  ~StagedFolder() {
    std::error_code ec;
    if (!staging_.empty()) fs::remove_all(staging_, ec);
  }
  const fs::path& path() const { return staging_; }
  /// Replaces `final_dir` (if any) by the staged folder.
  void commit() {
    std::error_code ec;
    fs::path old;
    if (fs::exists(final_, ec)) {
      old = final_.parent_path() / ("." + final_.filename().string() + ".old-" + std::to_string(::getpid()));
      fs::remove_all(old, ec);
      fs::rename(final_, old, ec);
      if (ec) throw IoError("cannot replace " + final_.string() + ": " + ec.message());
    }
    fs::rename(staging_, final_, ec);
    if (ec) {
      std::error_code ec2;
      if (!old.empty()) fs::rename(old, final_, ec2);  // put the earlier folder back
      throw IoError("cannot write " + final_.string() + ": " + ec.message() +
                    (ec == std::errc::directory_not_empty ? " (another process wrote it meanwhile)" : ""));
    }
    staging_.clear();
    if (!old.empty()) fs::remove_all(old, ec);
  }

 private:
  fs::path final_, staging_;
};

/// Thrown between frames once SIGINT or SIGTERM arrived (see InterruptGuard).
class Interrupted : public Error {
 public:
  explicit Interrupted(int signal)
      : Error(std::string("interrupted by ") + (signal == SIGTERM ? "SIGTERM" : "SIGINT")), signal_(signal) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};

inline std::atomic<int>& interruptSignal() {
  static std::atomic<int> s{0};
  return s;
}

/// While alive, SIGINT and SIGTERM only set a flag that throwIfInterrupted()
/// turns into an Interrupted exception at the next frame, so staged outputs
/// are removed on the way out; a second signal ends the process at once.
class InterruptGuard {
 public:
  InterruptGuard() {
    interruptSignal() = 0;
    struct sigaction sa {};
    sa.sa_handler = &InterruptGuard::onSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;  // the second one takes the default action
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
  ~InterruptGuard() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  static void onSignal(int sig) { interruptSignal() = sig; }
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

inline void throwIfInterrupted() {
  if (const int sig = interruptSignal().load()) throw Interrupted(sig);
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
  /// The temporary path to write `final_path`'s content to; with
  /// `keep_extension` the extension stays last ("a.partial-<pid>.png": image
  /// writers pick the format by it).
  std::string add(const fs::path& final_path, bool keep_extension = false) {
    fs::path tmp = final_path;
    if (keep_extension) {
      tmp.replace_extension();
      tmp += partialSuffix() + final_path.extension().string();
    } else {
      tmp += partialSuffix();
    }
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
