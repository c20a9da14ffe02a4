// Trajectory file readers and writers (formats and rules: trajectory_io.hpp).
#include "stagvio/eval/trajectory_io.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "internal/text_file.hpp"
#include "internal/validation.hpp"

namespace stagvio::eval {

namespace {

struct Line {
  int number = 0;
  std::string text;
};

// No trajectory line is this long; a longer one is not a trajectory file.
constexpr std::size_t kMaxLineBytes = 1 << 16;

std::vector<Line> readLines(const std::string& path) {
  detail::requireRegularFile(path, "a trajectory is read from a file");
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open trajectory file");
  std::vector<Line> lines;
  std::string s;
  int n = 0;
  while (std::getline(in, s)) {
    ++n;
    detail::stripUtf8Bom(static_cast<std::size_t>(n), &s);
    if (s.size() > kMaxLineBytes) {
      throw IoError(path + ":" + std::to_string(n) + ": a line of " + std::to_string(s.size()) +
                    " bytes; not a trajectory file");
    }
    if (!s.empty() && s.back() == '\r') s.pop_back();
    lines.push_back({n, s});
  }
  return lines;
}

std::string trim(const std::string& s) {
  std::size_t b = 0;
  std::size_t e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

bool isSkippable(const std::string& t) { return t.empty() || t[0] == '#'; }

std::vector<std::string> splitWhitespace(const std::string& s) {
  std::istringstream is(s);
  std::vector<std::string> out;
  std::string tok;
  while (is >> tok) out.push_back(tok);
  return out;
}

// Splits on commas; one trailing empty field (VINS' trailing comma) is dropped.
std::vector<std::string> splitCsv(const std::string& s) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream is(s);
  // getline yields no empty field after a trailing comma, so "a,b," -> {a, b}.
  while (std::getline(is, field, ',')) out.push_back(trim(field));
  return out;
}

[[noreturn]] void fail(const std::string& path, int line, const std::string& what) {
  throw IoError(path + ":" + std::to_string(line) + ": " + what);
}

double parseNumber(const std::string& tok, const std::string& path, int line, const char* what) {
  if (tok.empty()) fail(path, line, std::string("empty field where ") + what + " was expected");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(tok.c_str(), &end);
  if (end != tok.c_str() + tok.size() || errno == ERANGE) {
    fail(path, line, std::string("'") + tok + "' is not a number (" + what + ")");
  }
  if (!std::isfinite(v)) fail(path, line, std::string("non-finite ") + what + " '" + tok + "'");
  return v;
}

// A stamp token kept as text so it can be converted exactly once the unit is known.
struct RawStamp {
  std::string token;
  double value = 0.0;
  int line = 0;
};

bool isInteger(const std::string& t) {
  std::size_t i = (t[0] == '-' || t[0] == '+') ? 1 : 0;
  if (i >= t.size()) return false;
  for (; i < t.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(t[i]))) return false;
  return true;
}

// "123.456" (no exponent) -> true with integer and fraction digits.
bool splitDecimal(const std::string& t, bool* negative, std::string* int_part, std::string* frac_part) {
  std::size_t i = 0;
  *negative = false;
  if (t[0] == '-' || t[0] == '+') {
    *negative = t[0] == '-';
    i = 1;
  }
  const std::size_t dot = t.find('.', i);
  if (dot == std::string::npos) return false;
  *int_part = t.substr(i, dot - i);
  *frac_part = t.substr(dot + 1);
  auto digits = [](const std::string& s) {
    return std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; });
  };
  return digits(*int_part) && digits(*frac_part) && (!int_part->empty() || !frac_part->empty()) &&
         int_part->size() <= 10;
}

Timestamp toNanoseconds(const RawStamp& s, bool seconds, const std::string& path) {
  if (!seconds) {
    if (isInteger(s.token) && s.token.size() <= 19) return std::stoll(s.token);
    return static_cast<Timestamp>(std::llround(s.value));
  }
  bool neg = false;
  std::string ip;
  std::string fp;
  // Whole seconds beyond int64 nanoseconds (~9.22e9 s) are out of range (found by fuzz_trajectory:
  // 12560060000 s overflowed the multiplication).
  constexpr long long kMaxWholeSeconds = 9'223'372'035LL;
  if (isInteger(s.token) && s.token.size() <= 11) {
    const long long whole = std::stoll(s.token);
    if (whole > kMaxWholeSeconds || whole < -kMaxWholeSeconds) fail(path, s.line, "timestamp out of range for seconds");
    return whole * kNanosPerSecond;
  }
  if (splitDecimal(s.token, &neg, &ip, &fp)) {
    Timestamp whole = ip.empty() ? 0 : std::stoll(ip);
    if (whole > kMaxWholeSeconds) fail(path, s.line, "timestamp out of range for seconds");
    std::string f9 = fp.substr(0, std::min<std::size_t>(9, fp.size()));
    f9.append(9 - f9.size(), '0');
    Timestamp frac = std::stoll(f9);
    if (fp.size() > 9 && fp[9] >= '5') ++frac;  // round half up on the 10th digit
    const Timestamp ns = whole * kNanosPerSecond + frac;
    return neg ? -ns : ns;
  }
  if (std::fabs(s.value) > 9.2e9) fail(path, s.line, "timestamp out of range for seconds");
  return fromSeconds(s.value);
}

Eigen::Quaterniond checkedQuaternion(double w, double x, double y, double z, const std::string& path, int line) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (std::fabs(n - 1.0) > 1e-2) {
    std::ostringstream os;
    os << "quaternion is not unit (norm " << n << ")";
    fail(path, line, os.str());
  }
  return Eigen::Quaterniond(w, x, y, z);
}

// Converts raw stamps to ns with the chosen / detected unit and checks order.
Trajectory finish(const std::vector<RawStamp>& raw, const std::vector<Pose3>& poses, TimeUnit unit,
                  const std::string& path) {
  bool seconds = true;
  if (unit == TimeUnit::kNanoseconds) {
    seconds = false;
  } else if (unit == TimeUnit::kAuto) {
    double max_abs = 0.0;
    for (const RawStamp& s : raw) max_abs = std::max(max_abs, std::fabs(s.value));
    seconds = max_abs < 1e12;
  }
  Trajectory t;
  t.stamps.reserve(raw.size());
  t.T_world_body = poses;
  std::size_t repeats = 0, first_repeat = 0;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const Timestamp ns = toNanoseconds(raw[i], seconds, path);
    if (!t.stamps.empty() && ns < t.stamps.back()) {
      fail(path, raw[i].line, "timestamp " + raw[i].token + " is before the previous pose's");
    }
    if (!t.stamps.empty() && ns == t.stamps.back() && repeats++ == 0) first_repeat = i;
    t.stamps.push_back(ns);
    t.stamps_s.push_back(seconds ? raw[i].value : raw[i].value / 1e9);  // evo: float(column) [/ 1e9]
  }
  // A repeated stamp is kept, as evo does (ORB-SLAM's V102 result has some);
  // poses that mostly share stamps would all be matched to a few
  // ground-truth poses and give a meaningless ATE.
  if (repeats * 10 > raw.size()) {
    fail(path, raw[first_repeat].line,
         "timestamp " + raw[first_repeat].token + " repeats the previous pose's, and " + std::to_string(repeats) +
             " of the " + std::to_string(raw.size()) + " poses repeat a stamp (more than 10 %)");
  }
  return t;
}

bool isOpenLorisHeader(const std::string& t) {
  return t.rfind("seq:", 0) == 0 || t.rfind("scene:", 0) == 0 || t.rfind("slam:", 0) == 0;
}

TrajectoryFormat detectFromLines(const std::vector<Line>& lines, const std::string& path) {
  for (const Line& l : lines) {
    const std::string t = trim(l.text);
    if (isOpenLorisHeader(t)) return TrajectoryFormat::kOpenLoris;
    if (isSkippable(t)) continue;
    if (t.find(',') != std::string::npos) {
      return t.back() == ',' ? TrajectoryFormat::kVins : TrajectoryFormat::kEuroc;
    }
    const std::size_t n = splitWhitespace(t).size();
    if (n == 12) return TrajectoryFormat::kKitti;
    if (n == 8) return TrajectoryFormat::kTum;
    fail(path, l.number,
         "cannot detect the trajectory format from a line of " + std::to_string(n) +
             " fields; give the format explicitly (tum, euroc, vins, kitti, openloris)");
  }
  throw IoError(path + ": no pose in the file; cannot detect its format");
}

Trajectory readTum(const std::vector<Line>& lines, const std::string& path, TimeUnit unit) {
  std::vector<RawStamp> raw;
  std::vector<Pose3> poses;
  for (const Line& l : lines) {
    const std::string t = trim(l.text);
    if (isSkippable(t)) continue;
    const std::vector<std::string> f = splitWhitespace(t);
    if (f.size() != 8) {
      fail(path, l.number, "expected 8 fields 't x y z qx qy qz qw' (TUM), got " + std::to_string(f.size()));
    }
    double v[8];
    static const char* kNames[8] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
    for (int i = 0; i < 8; ++i) v[i] = parseNumber(f[static_cast<std::size_t>(i)], path, l.number, kNames[i]);
    raw.push_back({f[0], v[0], l.number});
    poses.emplace_back(checkedQuaternion(v[7], v[4], v[5], v[6], path, l.number), Eigen::Vector3d(v[1], v[2], v[3]));
  }
  return finish(raw, poses, unit, path);
}

Trajectory readCsv(const std::vector<Line>& lines, const std::string& path, TimeUnit unit, bool vins) {
  std::vector<RawStamp> raw;
  std::vector<Pose3> poses;
  for (const Line& l : lines) {
    const std::string t = trim(l.text);
    if (isSkippable(t)) continue;
    const std::vector<std::string> f = splitCsv(t);
    if (f.size() < 8) {
      fail(path, l.number,
           std::string("expected at least 8 comma-separated fields 't,x,y,z,qw,qx,qy,qz' (") +
               (vins ? "VINS" : "EuRoC") + "), got " + std::to_string(f.size()));
    }
    double v[8];
    static const char* kNames[8] = {"t", "x", "y", "z", "qw", "qx", "qy", "qz"};
    for (int i = 0; i < 8; ++i) v[i] = parseNumber(f[static_cast<std::size_t>(i)], path, l.number, kNames[i]);
    for (std::size_t i = 8; i < f.size(); ++i) (void)parseNumber(f[i], path, l.number, "extra column");
    raw.push_back({f[0], v[0], l.number});
    poses.emplace_back(checkedQuaternion(v[4], v[5], v[6], v[7], path, l.number), Eigen::Vector3d(v[1], v[2], v[3]));
  }
  return finish(raw, poses, unit, path);
}

Trajectory readKitti(const std::vector<Line>& lines, const std::string& path, const std::string& times_path) {
  Trajectory traj;
  std::vector<int> line_numbers;
  for (const Line& l : lines) {
    const std::string t = trim(l.text);
    if (isSkippable(t)) continue;
    const std::vector<std::string> f = splitWhitespace(t);
    if (f.size() != 12) fail(path, l.number, "expected 12 numbers (KITTI 3x4 pose), got " + std::to_string(f.size()));
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        const double v = parseNumber(f[static_cast<std::size_t>(4 * r + c)], path, l.number, "matrix entry");
        if (c < 3) R(r, c) = v; else p(r) = v;
      }
    }
    const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (ortho > 1e-2 || R.determinant() < 0.0) {
      fail(path, l.number, "the 3x3 block is not a rotation matrix");
    }
    traj.T_world_body.emplace_back(R, p);
    line_numbers.push_back(l.number);
  }
  if (times_path.empty()) {
    traj.has_stamps = false;
    for (std::size_t i = 0; i < traj.size(); ++i) traj.stamps.push_back(static_cast<Timestamp>(i));
    return traj;
  }
  std::vector<RawStamp> raw;
  for (const Line& l : readLines(times_path)) {
    const std::string t = trim(l.text);
    if (isSkippable(t)) continue;
    const std::vector<std::string> f = splitWhitespace(t);
    if (f.size() != 1) fail(times_path, l.number, "expected one stamp (seconds) per line, got " + std::to_string(f.size()));
    raw.push_back({f[0], parseNumber(f[0], times_path, l.number, "stamp"), l.number});
  }
  if (raw.size() != traj.size()) {
    throw IoError(times_path + ": " + std::to_string(raw.size()) + " stamps for the " + std::to_string(traj.size()) +
                  " poses of " + path);
  }
  Trajectory stamped = finish(raw, traj.T_world_body, TimeUnit::kSeconds, times_path);
  return stamped;
}

Trajectory readOpenLoris(const std::vector<Line>& lines, const std::string& path, const ReadOptions& o) {
  std::vector<RawStamp> raw;
  std::vector<Pose3> poses;
  int seq = 1;
  bool seq_seen = false;
  bool have_last = false;
  double last[7] = {0, 0, 0, 0, 0, 0, 0};
  for (const Line& l : lines) {
    const std::string t = trim(l.text);
    if (isSkippable(t)) continue;
    if (t.rfind("seq:", 0) == 0) {
      const std::string v = trim(t.substr(4));
      if (!isInteger(v)) fail(path, l.number, "invalid 'seq:' value '" + v + "'");
      seq = std::stoi(v);
      seq_seen = true;
      have_last = false;
      continue;
    }
    if (t.find(':') != std::string::npos) continue;  // header "key: value"
    if (seq != o.openloris_seq) continue;
    const std::vector<std::string> f = splitWhitespace(t);
    if (f.size() != 8 && f.size() != 9) {
      fail(path, l.number,
           "expected 't [t_out] x y z qx qy qz qw' (OpenLORIS, 8 or 9 fields), got " + std::to_string(f.size()));
    }
    const double stamp = parseNumber(f[0], path, l.number, "t");
    double v[7];
    static const char* kNames[7] = {"x", "y", "z", "qx", "qy", "qz", "qw"};
    for (int i = 0; i < 7; ++i) v[i] = parseNumber(f[f.size() - 7 + static_cast<std::size_t>(i)], path, l.number, kNames[i]);
    if (o.openloris_skip_repeated && have_last && std::equal(v, v + 7, last)) continue;
    std::copy(v, v + 7, last);
    have_last = true;
    raw.push_back({f[0], stamp, l.number});
    poses.emplace_back(checkedQuaternion(v[6], v[3], v[4], v[5], path, l.number), Eigen::Vector3d(v[0], v[1], v[2]));
  }
  (void)seq_seen;
  if (poses.empty()) throw IoError(path + ": no pose in 'seq: " + std::to_string(o.openloris_seq) + "'");
  return finish(raw, poses, TimeUnit::kSeconds, path);
}

}  // namespace

const char* toString(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kAuto: return "auto";
    case TrajectoryFormat::kTum: return "tum";
    case TrajectoryFormat::kEuroc: return "euroc";
    case TrajectoryFormat::kVins: return "vins";
    case TrajectoryFormat::kKitti: return "kitti";
    case TrajectoryFormat::kOpenLoris: return "openloris";
  }
  return "?";
}

bool parseTrajectoryFormat(const std::string& name, TrajectoryFormat* format) {
  for (TrajectoryFormat f : {TrajectoryFormat::kAuto, TrajectoryFormat::kTum, TrajectoryFormat::kEuroc,
                             TrajectoryFormat::kVins, TrajectoryFormat::kKitti, TrajectoryFormat::kOpenLoris}) {
    if (name == toString(f)) {
      *format = f;
      return true;
    }
  }
  return false;
}

Status ReadOptions::validate() const {
  STAGVIO_REQUIRE_FIELD(openloris_seq >= 0, "ReadOptions", "openloris_seq", ">= 0", openloris_seq);
  return Status::Ok();
}

TrajectoryFormat detectFormat(const std::string& path) { return detectFromLines(readLines(path), path); }

Trajectory readTrajectory(const std::string& path, const ReadOptions& options) {
  throwIfError(options.validate());
  const std::vector<Line> lines = readLines(path);
  TrajectoryFormat f = options.format;
  if (f == TrajectoryFormat::kAuto) f = detectFromLines(lines, path);
  Trajectory t;
  switch (f) {
    case TrajectoryFormat::kTum: t = readTum(lines, path, options.time_unit); break;
    case TrajectoryFormat::kEuroc: t = readCsv(lines, path, options.time_unit, false); break;
    case TrajectoryFormat::kVins: t = readCsv(lines, path, options.time_unit, true); break;
    case TrajectoryFormat::kKitti: t = readKitti(lines, path, options.kitti_times_path); break;
    case TrajectoryFormat::kOpenLoris: t = readOpenLoris(lines, path, options); break;
    case TrajectoryFormat::kAuto: break;
  }
  if (t.empty()) throw IoError(path + ": no pose in the file");
  return t;
}

Status TumWriteOptions::validate() const {
  if (precision < 1 || precision > 17) {
    return Status::InvalidArgument("TumWriteOptions.precision: must be in 1..17, got " + std::to_string(precision));
  }
  if (header.find_first_of("\r\n") != std::string::npos) {
    return Status::InvalidArgument("TumWriteOptions.header: must be one line (a line break would end the comment)");
  }
  return Status::Ok();
}

void writeTum(const Trajectory& trajectory, const std::string& path, const TumWriteOptions& options) {
  throwIfError(options.validate());
  std::ofstream out(path);
  if (!out) throw IoError(path + ": cannot write");
  out << "# " << options.header << '\n';
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const Timestamp s = trajectory.stamps[i];
    const Timestamp whole = s / kNanosPerSecond;
    Timestamp frac = s % kNanosPerSecond;
    std::string sign;
    if (s < 0) {
      sign = whole == 0 ? "-" : "";
      frac = -frac;
    }
    const Pose3& T = trajectory.T_world_body[i];
    const Eigen::Vector3d& p = T.translation();
    const Eigen::Quaterniond& q = T.rotation();
    out << sign << whole << '.' << std::setw(9) << std::setfill('0') << frac << std::setfill(' ')
        << std::setprecision(options.precision) << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' ' << q.y()
        << ' ' << q.z() << ' ' << q.w() << '\n';
  }
  if (!out) throw IoError(path + ": write failed");
}

void writeKitti(const Trajectory& trajectory, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw IoError(path + ": cannot write");
  out << std::setprecision(17);
  for (const Pose3& T : trajectory.T_world_body) {
    const Eigen::Matrix4d M = T.matrix();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) out << M(r, c) << ((r == 2 && c == 3) ? '\n' : ' ');
  }
  if (!out) throw IoError(path + ": write failed");
}

}  // namespace stagvio::eval
