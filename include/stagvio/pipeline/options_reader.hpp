#pragma once
/// \file pipeline/options_reader.hpp
/// `OptionsReader`: typed, strict reading of one YAML map of a config file
/// (cv::FileStorage). It is what `loadConfig` reads every `stagvio.*`
/// section with, and what a host's registered stage type (stage_registry.hpp)
/// or another library (the ROS bag reader's `stagvio.rosbag`) reads its own
/// section with, so that every section reports errors the same way:
///
///     <file>: key 'stagvio.segmenter.box.margin': unknown key
///
/// Every `read*` marks its key as known and leaves `*out` unchanged when the
/// key is absent (the default stays); a present key of the wrong type throws
/// ConfigError naming the full key. `finish()` throws on any key of the map
/// that was never read or ignored (typos).

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "stagvio/core/status.hpp"
#include "stagvio/export.hpp"
#include "stagvio/pipeline/options_description.hpp"

namespace stagvio {

class STAGVIO_EXPORT OptionsReader {
 public:
  /// `node` must be a map, empty or none; `path` is its dotted key ("stagvio.detector"),
  /// `source` the file name used in messages.
  OptionsReader(cv::FileNode node, std::string path, std::string source);

  /// True when `key` is present and not null.
  bool has(const char* key) const;
  /// Throws ConfigError "<source>: key '<path>.<key>': <what>".
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  void readDouble(const char* key, double* out);
  void readFloat(const char* key, float* out);
  /// Integers; a real with an integral value is accepted.
  void readInt(const char* key, int* out);
  /// true/false, True/False or 1/0.
  void readBool(const char* key, bool* out);
  void readString(const char* key, std::string* out);
  /// An integer stored unsigned (a seed).
  void readUint64(const char* key, std::uint64_t* out);
  /// A !!opencv-matrix of the given shape, converted to CV_64F; false when absent.
  bool readMatrix(const char* key, int rows, int cols, cv::Mat* out);
  void readIntList(const char* key, std::vector<int>* out);
  /// A list of [R, G, B] triples of integers in [0, 255], e.g. [[255, 0, 0], [0, 128, 255]].
  void readColorList(const char* key, std::vector<std::array<int, 3>>* out);
  void readDouble3(const char* key, std::array<double, 3>* out);
  /// A path; a relative one is resolved against `base_dir`.
  void readPath(const char* key, const std::string& base_dir, std::string* out);
  /// A path; a relative one is resolved against baseDir() (loadConfig: the config file's folder).
  void readPath(const char* key, std::string* out) { readPath(key, base_dir_, out); }
  /// A string mapped by `parse`; `choices` lists the accepted words for the message.
  template <typename Enum>
  void readEnum(const char* key, bool (*parse)(const std::string&, Enum*), const char* choices, Enum* out) {
    std::string text;
    readString(key, &text);
    if (has(key) && !parse(text, out)) fail(key, std::string("expected one of ") + choices + ", got '" + text + "'");
  }
  /// A string naming one of `names`.
  template <typename Enum>
  void readEnum(const char* key, const opt::Names<Enum>& names, Enum* out) {
    std::string text;
    readString(key, &text);
    if (!has(key)) return;
    std::string choices;
    for (const auto& [name, value] : names) {
      if (text == name) {
        *out = value;
        return;
      }
      choices += (choices.empty() ? "" : ", ") + std::string(name);
    }
    fail(key, "expected one of " + choices + ", got '" + text + "'");
  }

  /// Reads every key of a described struct (options_description.hpp) from
  /// this map; does not call finish().
  template <typename Options>
  void read(Options* options);

  /// The folder relative paths are resolved against ("." unless set); children inherit it.
  const std::string& baseDir() const { return base_dir_; }
  void setBaseDir(std::string dir) { base_dir_ = std::move(dir); }

  /// The reader of the map under `key` (marks `key` as known).
  OptionsReader child(const char* key);
  /// Marks a key as known without reading it (a section another reader owns).
  void ignore(const char* key);
  /// A key that no longer exists: throws "removed; <hint>" when it is given
  /// (even empty), else marks it as known.
  void removed(const char* key, const std::string& hint);
  /// True when `key` is given as a map (`{}` included).
  bool isMap(const char* key) const;
  /// True when `key` is given at all, with an empty (null) value too.
  bool given(const char* key) const;
  /// Every key of the map, in file order.
  std::vector<std::string> keys() const;
  /// Throws on the first key that was never read or ignored.
  void finish() const;
  /// For a lenient map (VINS keys): each key neither read, ignored nor in
  /// `also_known` that is a plausible typo of one of them, with that key.
  std::vector<std::pair<std::string, std::string>> nearMisses(const std::vector<std::string>& also_known) const;

  const std::string& path() const { return path_; }
  const std::string& source() const { return source_; }

 private:
  cv::FileNode node_;
  std::string path_;
  std::string source_;
  std::string base_dir_ = ".";
  std::set<std::string> used_;
};

namespace detail {

/// The visitor of OptionsReader::read.
class ReadVisitor {
 public:
  explicit ReadVisitor(OptionsReader& r) : r_(r) {}

  template <typename T>
  void operator()(const char* key, T& value, const char* /*doc*/,
                  const opt::Rule<typename opt::Identity<T>::type>& /*rule*/ = {}) {
    if constexpr (std::is_same_v<T, double>) r_.readDouble(key, &value);
    else if constexpr (std::is_same_v<T, float>) r_.readFloat(key, &value);
    else if constexpr (std::is_same_v<T, int>) r_.readInt(key, &value);
    else if constexpr (std::is_same_v<T, bool>) r_.readBool(key, &value);
    else if constexpr (std::is_same_v<T, std::string>) r_.readString(key, &value);
    else if constexpr (std::is_same_v<T, std::uint64_t>) r_.readUint64(key, &value);
    else if constexpr (std::is_same_v<T, std::vector<int>>) r_.readIntList(key, &value);
    else if constexpr (std::is_same_v<T, std::array<double, 3>>) r_.readDouble3(key, &value);
    else static_assert(sizeof(T) == 0, "no YAML reader for this member type");
  }
  template <typename E>
  void choice(const char* key, E& value, const opt::Names<E>& names, const char*) {
    r_.readEnum(key, names, &value);
  }
  void path(const char* key, std::string& value, const char*) { r_.readPath(key, &value); }
  template <typename T>
  void map(const char* key, T& value, const char*) {
    OptionsReader c = r_.child(key);
    c.read(&value);
    c.finish();
  }
  template <typename T>
  void optional(const char* key, std::optional<T>& value, const char*) {
    // An empty value (`appearance_check:`) is not a silent "off": only a
    // map switches the option on, and only its absence leaves it off.
    if (!r_.given(key)) {
      r_.ignore(key);
      return;
    }
    if (!r_.isMap(key)) {
      r_.fail(key, std::string("expected a map: '") + key + ": {}' switches it on with its defaults, " +
                       "no key leaves it off");
    }
    if (!value) value.emplace();
    map(key, *value, nullptr);
  }
  template <typename T>
  void inlined(T& value) {
    value.visit(*this);
  }
  void removed(const char* key, const char* hint) { r_.removed(key, hint); }
  template <typename T>
  void internal(const char*, T&, const opt::Rule<typename opt::Identity<T>::type>&) {}

 private:
  OptionsReader& r_;
};

}  // namespace detail

template <typename Options>
void OptionsReader::read(Options* options) {
  detail::ReadVisitor v(*this);
  options->visit(v);
}

/// Opens a YAML file (`from_memory` false: `text` is a path) or YAML text.
/// Throws ConfigError naming `source` when it cannot be read, is empty
/// (nothing but blanks, comments and the %YAML line), or does not parse
/// (with the line OpenCV reports, "line 4: Incorrect indentation").
STAGVIO_EXPORT cv::FileStorage openConfigYaml(const std::string& text, bool from_memory, const std::string& source);

}  // namespace stagvio
