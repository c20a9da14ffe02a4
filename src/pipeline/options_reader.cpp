#include "stagvio/pipeline/options_reader.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <fstream>
#include <iterator>
#include <sstream>

namespace stagvio {

OptionsReader::OptionsReader(cv::FileNode node, std::string path, std::string source)
    : node_(std::move(node)), path_(std::move(path)), source_(std::move(source)) {
  if (!node_.empty() && !node_.isNone() && !node_.isMap()) fail("", "expected a map");
}

bool OptionsReader::has(const char* key) const { return !node_[key].empty() && !node_[key].isNone(); }

void OptionsReader::fail(const std::string& key, const std::string& what) const {
  std::string full = path_;
  if (!key.empty()) full += (full.empty() ? "" : ".") + key;
  throw ConfigError(source_ + ": key '" + full + "': " + what);
}

namespace {

// What a value that is not of the expected type holds, for the message; an
// anchor or alias (OpenCV reads "&a 0.08" as a string) is named as such.
std::string gotValue(const cv::FileNode& n) {
  if (!n.isString()) return "";
  const std::string v = static_cast<std::string>(n);
  if (!v.empty() && (v[0] == '&' || v[0] == '*')) {
    return " (got '" + v + "': YAML anchors and aliases are not supported by the config reader; write the value out)";
  }
  return " (got '" + v + "')";
}

}  // namespace

void OptionsReader::readDouble(const char* key, double* out) {
  used_.insert(key);
  if (!has(key)) return;
  const cv::FileNode n = node_[key];
  if (!n.isReal() && !n.isInt()) fail(key, "expected a number" + gotValue(n));
  *out = static_cast<double>(n);
}

void OptionsReader::readFloat(const char* key, float* out) {
  double v = *out;
  readDouble(key, &v);
  *out = static_cast<float>(v);
}

void OptionsReader::readInt(const char* key, int* out) {
  used_.insert(key);
  if (!has(key)) return;
  const cv::FileNode n = node_[key];
  if (n.isInt()) {
    *out = static_cast<int>(n);
    return;
  }
  if (n.isReal()) {
    const double v = static_cast<double>(n);
    // Range check first: casting a NaN or out-of-range double is UB.
    if (std::isfinite(v) && v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max() &&
        v == std::trunc(v)) {
      *out = static_cast<int>(v);
      return;
    }
  }
  fail(key, "expected an integer" + gotValue(n));
}

void OptionsReader::readBool(const char* key, bool* out) {
  used_.insert(key);
  if (!has(key)) return;
  const cv::FileNode n = node_[key];
  if (n.isInt()) {
    const int v = static_cast<int>(n);
    if (v == 0 || v == 1) {
      *out = v == 1;
      return;
    }
  } else if (n.isString()) {
    const std::string s = static_cast<std::string>(n);
    if (s == "true" || s == "True") { *out = true; return; }
    if (s == "false" || s == "False") { *out = false; return; }
  }
  fail(key, "expected true/false or 1/0");
}

void OptionsReader::readString(const char* key, std::string* out) {
  used_.insert(key);
  if (!has(key)) return;
  const cv::FileNode n = node_[key];
  if (!n.isString()) fail(key, "expected a string");
  *out = static_cast<std::string>(n);
}

void OptionsReader::readUint64(const char* key, std::uint64_t* out) {
  // OpenCV stores YAML integers as int; a negative one wraps (as before the
  // description, which read seeds as int).
  int v = static_cast<int>(*out);
  readInt(key, &v);
  if (has(key)) *out = static_cast<std::uint64_t>(v);
}

bool OptionsReader::readMatrix(const char* key, int rows, int cols, cv::Mat* out) {
  used_.insert(key);
  if (!has(key)) return false;
  cv::Mat m;
  const cv::FileNode n = node_[key];
  // Check the declared size before OpenCV allocates it: "rows: t" read as a
  // huge number made cv::Mat try to allocate 64 GiB (found by fuzz_config).
  const bool sized = n.isMap() && n["rows"].isInt() && n["cols"].isInt() && static_cast<int>(n["rows"]) == rows &&
                     static_cast<int>(n["cols"]) == cols && n["data"].isSeq() &&
                     n["data"].size() == static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  try {
    if (sized) n >> m;
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty() || m.rows != rows || m.cols != cols) {
    std::ostringstream os;
    os << "expected a " << rows << 'x' << cols << " !!opencv-matrix";
    fail(key, os.str());
  }
  m.convertTo(*out, CV_64F);
  return true;
}

void OptionsReader::readIntList(const char* key, std::vector<int>* out) {
  used_.insert(key);
  if (!has(key)) return;
  const cv::FileNode n = node_[key];
  if (!n.isSeq()) fail(key, "expected a list of integers, e.g. [0, 2, 5]");
  std::vector<int> v;
  for (const cv::FileNode& e : n) {
    if (!e.isInt()) fail(key, "expected a list of integers, e.g. [0, 2, 5]");
    v.push_back(static_cast<int>(e));
  }
  *out = std::move(v);
}

void OptionsReader::readColorList(const char* key, std::vector<std::array<int, 3>>* out) {
  used_.insert(key);
  if (!has(key)) return;
  const cv::FileNode n = node_[key];
  const char* what = "expected a list of [R, G, B] triples of integers in [0, 255], e.g. [[255, 0, 0]]";
  if (!n.isSeq()) fail(key, what);
  std::vector<std::array<int, 3>> v;
  for (const cv::FileNode& e : n) {
    if (!e.isSeq() || e.size() != 3) fail(key, what);
    std::array<int, 3> c{};
    for (int i = 0; i < 3; ++i) {
      if (!e[i].isInt() || static_cast<int>(e[i]) < 0 || static_cast<int>(e[i]) > 255) fail(key, what);
      c[i] = static_cast<int>(e[i]);
    }
    v.push_back(c);
  }
  *out = std::move(v);
}

void OptionsReader::readDouble3(const char* key, std::array<double, 3>* out) {
  used_.insert(key);
  if (!has(key)) return;
  const cv::FileNode n = node_[key];
  if (!n.isSeq() || n.size() != 3) fail(key, "expected a list of 3 numbers");
  for (int i = 0; i < 3; ++i) {
    if (!n[i].isReal() && !n[i].isInt()) fail(key, "expected a list of 3 numbers");
    (*out)[i] = static_cast<double>(n[i]);
  }
}

void OptionsReader::readPath(const char* key, const std::string& base_dir, std::string* out) {
  readString(key, out);
  if (has(key) && !out->empty() && (*out)[0] != '/') *out = base_dir + "/" + *out;
}

OptionsReader OptionsReader::child(const char* key) {
  used_.insert(key);
  OptionsReader r(node_[key], path_.empty() ? key : path_ + "." + key, source_);
  r.base_dir_ = base_dir_;
  return r;
}

void OptionsReader::ignore(const char* key) { used_.insert(key); }

void OptionsReader::removed(const char* key, const std::string& hint) {
  used_.insert(key);
  if (!node_[key].empty()) fail(key, "removed; " + hint);
}

bool OptionsReader::isMap(const char* key) const { return !node_[key].empty() && node_[key].isMap(); }

bool OptionsReader::given(const char* key) const { return !node_[key].empty(); }

std::vector<std::string> OptionsReader::keys() const {
  std::vector<std::string> out;
  if (node_.empty() || node_.isNone()) return out;
  for (const cv::FileNode& n : node_) out.push_back(n.name());
  return out;
}

namespace {

// Levenshtein distance, for "did you mean".
std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

namespace {

// The closest of `known` to `k` when it is a plausible typo of it, else "".
template <typename Keys>
std::string closestKey(const std::string& k, const Keys& known) {
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, k.size() / 4) + 1;
  for (const std::string& key : known) {
    const std::size_t d = editDistance(k, key);
    if (d < best_d) {
      best_d = d;
      best = key;
    }
  }
  return best;
}

}  // namespace

void OptionsReader::finish() const {
  if (node_.empty() || node_.isNone()) return;
  for (const cv::FileNode& n : node_) {
    const std::string k = n.name();
    if (used_.count(k)) continue;
    const std::string best = closestKey(k, used_);
    fail(k, best.empty() ? "unknown key" : "unknown key (did you mean '" + best + "'?)");
  }
}

std::vector<std::pair<std::string, std::string>> OptionsReader::nearMisses(
    const std::vector<std::string>& also_known) const {
  std::vector<std::pair<std::string, std::string>> out;
  if (node_.empty() || node_.isNone()) return out;
  std::set<std::string> known(used_);
  known.insert(also_known.begin(), also_known.end());
  for (const cv::FileNode& n : node_) {
    const std::string k = n.name();
    if (known.count(k)) continue;
    const std::string best = closestKey(k, known);
    if (!best.empty()) out.emplace_back(k, best);
  }
  return out;
}

namespace {

// Nothing but blank lines, comments and directives ("%YAML:1.0"): OpenCV's
// own message for such a file is "buf" or "Input file is invalid".
bool isBlankYaml(std::istream& in) {
  std::string line;
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#' || line[first] == '%') continue;
    if (line.compare(first, 3, "---") == 0 && line.find_first_not_of(" \t\r", first + 3) == std::string::npos) continue;
    return false;
  }
  return true;
}

// OpenCV 4.6 puts a YAML syntax error's "<file>(<line>): <what>" in the
// exception's function name and its own function in `err`; other versions
// swap them. Returns "line <n>: <what>", or "" when neither has that form.
std::string lineOf(const std::string& text) {
  const auto close = text.rfind("): ");
  if (close == std::string::npos) return {};
  const auto open = text.rfind('(', close);
  if (open == std::string::npos || open + 1 == close) return {};
  const std::string digits = text.substr(open + 1, close - open - 1);
  if (digits.find_first_not_of("0123456789") != std::string::npos) return {};
  return "line " + digits + ": " + text.substr(close + 3);
}

}  // namespace

namespace {

// True when a line holds an anchor (&name) or alias (*name) where a YAML node
// starts (line start or after one of ":-[,{" and blanks), or a merge key "<<:".
bool hasAnchorOrAlias(const std::string& code) {
  bool node_start = true;
  for (std::size_t i = 0; i < code.size(); ++i) {
    const char c = code[i];
    if (c == ' ' || c == '\t') continue;
    if (node_start && (c == '&' || c == '*') && i + 1 < code.size() &&
        (std::isalpha(static_cast<unsigned char>(code[i + 1])) || code[i + 1] == '_')) {
      return true;
    }
    if (c == '<' && code.compare(i, 2, "<<") == 0) {
      const auto next = code.find_first_not_of(" \t", i + 2);
      if (next != std::string::npos && code[next] == ':') return true;
    }
    node_start = std::strchr(":-[,{", c) != nullptr;
  }
  return false;
}

// The keys of a one-line flow map ("{ a: 1, b: { c: 2 } }", from its '{'):
// two equal keys at one depth are an error.
void refuseDuplicateFlowKeys(const std::string& text, const std::string& path, int line, const std::string& source) {
  std::vector<std::map<std::string, int>> seen;
  std::vector<std::string> prefix;
  std::string token;
  bool in_seq = false;
  int seq_depth = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '#' && (i == 0 || text[i - 1] == ' ')) break;
    if (c == '[') ++seq_depth, in_seq = true;
    if (c == ']' && seq_depth > 0) in_seq = --seq_depth > 0;
    if (in_seq) continue;
    if (c == '{') {
      seen.emplace_back();
      token.clear();
    } else if (c == '}' || c == ',') {
      if (c == '}' && !seen.empty()) {
        seen.pop_back();
        if (!prefix.empty() && prefix.size() > seen.size()) prefix.pop_back();
      }
      token.clear();
    } else if (c == ':' && !seen.empty() && (i + 1 == text.size() || text[i + 1] == ' ')) {
      std::string key = token;
      key.erase(0, key.find_first_not_of(" \t"));
      key.erase(key.find_last_not_of(" \t") + 1);
      if (key.size() >= 2 && (key[0] == '"' || key[0] == '\'')) key = key.substr(1, key.size() - 2);
      while (prefix.size() >= seen.size()) prefix.pop_back();  // a sibling's name, not a parent's
      std::string full = path;
      for (const std::string& p : prefix) full += p + ".";
      if (!seen.back().emplace(key, line).second) {
        throw ConfigError(source + ": key '" + full + key + "' is given twice (line " + std::to_string(line) +
                          "); the YAML reader would use the first and ignore the second: keep one");
      }
      prefix.push_back(key);  // the parent of a nested map that may follow
      token.clear();
    } else {
      token += c;
    }
  }
}

// OpenCV's YAML reader keeps the first of two equal keys and never looks at
// the second (`g_norm` given twice: the second silently ignored). A line
// scan of block mappings finds them; flow maps ({a: 1}) are not scanned.
void refuseDuplicateKeys(const std::string& content, const std::string& source) {
  struct Level {
    std::size_t indent;
    std::string path;  // "parent.child." prefix of its keys
    std::map<std::string, int> lines;
    std::string last_key;
  };
  std::vector<Level> stack;
  std::istringstream in(content);
  std::string line;
  int no = 0;
  std::size_t block_indent = std::string::npos;  // inside a block scalar (| or >) of a key at this indent
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::size_t indent = line.find_first_not_of(' ');
    if (indent == std::string::npos) continue;
    if (block_indent != std::string::npos) {
      if (indent > block_indent) continue;
      block_indent = std::string::npos;
    }
    std::string rest = line.substr(indent);
    if (rest[0] == '#' || rest[0] == '%' || rest.compare(0, 3, "---") == 0) continue;
    bool item = false;
    while (rest.size() >= 2 && rest[0] == '-' && rest[1] == ' ') {
      const std::size_t skip = rest.find_first_not_of(' ', 1);
      if (skip == std::string::npos) break;
      indent += skip;
      rest = rest.substr(skip);
      item = true;
    }
    // A plain or quoted key followed by ':' and a blank or the line's end.
    std::size_t end = 0;
    if (rest[0] == '"' || rest[0] == '\'') {
      end = rest.find(rest[0], 1);
      if (end == std::string::npos) continue;
      ++end;
    } else {
      // "key:" or "key :" followed by a blank or the line's end.
      end = 0;
      while ((end = rest.find(':', end)) != std::string::npos && end + 1 < rest.size() && rest[end + 1] != ' ') ++end;
      if (end == std::string::npos || end == 0) continue;
    }
    if (end >= rest.size() || rest[end] != ':' || (end + 1 < rest.size() && rest[end + 1] != ' ')) continue;
    std::string key = rest.substr(0, end);
    if (key[0] == '"' || key[0] == '\'') {
      key = key.substr(1, key.size() - 2);
    } else {
      key.erase(key.find_last_not_of(" \t") + 1);
      if (key.empty() || key.find_first_of(" \t[]{},#") != std::string::npos) continue;
    }
    while (!stack.empty() && stack.back().indent > indent) stack.pop_back();
    if (stack.empty() || stack.back().indent < indent) {
      const std::string parent = stack.empty() ? std::string() : stack.back().path + stack.back().last_key + ".";
      stack.push_back({indent, parent, {}, {}});
    } else if (item) {
      stack.back().lines.clear();  // a new list item is a new map
    }
    Level& level = stack.back();
    const auto [it, inserted] = level.lines.emplace(key, no);
    if (!inserted) {
      throw ConfigError(source + ": key '" + level.path + key + "' is given twice (lines " +
                        std::to_string(it->second) + " and " + std::to_string(no) +
                        "); the YAML reader would use the first and ignore the second: keep one");
    }
    level.last_key = key;
    const std::size_t value = rest.find_first_not_of(' ', end + 1);
    if (value != std::string::npos && (rest[value] == '|' || rest[value] == '>')) block_indent = indent;
    if (value != std::string::npos && rest[value] == '{') {
      refuseDuplicateFlowKeys(rest.substr(value), level.path + key + ".", no, source);
    }
  }
}

// OpenCV's YAML reader has no anchors or aliases; it fails on them with an
// indentation or syntax message that does not say so.
std::string anchorHint(const std::string& content) {
  std::istringstream lines(content);
  std::string line;
  while (std::getline(lines, line)) {
    if (hasAnchorOrAlias(line.substr(0, line.find('#')))) {
      return "; YAML anchors and aliases (&name, *name, <<:) are not supported by the config reader (OpenCV's "
             "YAML): write the values out";
    }
  }
  return "";
}

}  // namespace

cv::FileStorage openConfigYaml(const std::string& text, bool from_memory, const std::string& source) {
  const char* empty_hint = ": the config is empty (expected a YAML map such as the files in config/; see docs/configuration.md)";
  // The text once, for the checks OpenCV's reader does not make.
  std::string content;
  if (from_memory) {
    content = text;
  } else {
    std::ifstream in(text);
    if (!in) throw ConfigError(source + ": cannot open the file");
    content.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  {
    std::istringstream in(content);
    if (isBlankYaml(in)) throw ConfigError(source + empty_hint);
  }
  cv::FileStorage fs;
  try {
    int flags = cv::FileStorage::READ;
    if (from_memory) flags |= cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML;
    fs.open(text, flags);
  } catch (const cv::Exception& e) {
    std::string where = lineOf(e.func);
    if (where.empty()) where = lineOf(e.err);
    throw ConfigError(source + ": invalid YAML: " + (where.empty() ? e.err : where) + anchorHint(content));
  } catch (const std::exception& e) {
    // OpenCV's YAML parser throws std::length_error on some invalid bytes
    // ("unexpected error", exit 2; found by fuzz_config).
    throw ConfigError(source + ": invalid YAML (invalid bytes?): " + e.what());
  }
  if (!fs.isOpened()) throw ConfigError(source + ": cannot open or parse the file");
  refuseDuplicateKeys(content, source);
  return fs;
}

}  // namespace stagvio
