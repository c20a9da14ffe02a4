#include "stagvio/detection/replay_detector.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "internal/text_file.hpp"
#include "stagvio/core/status.hpp"

namespace stagvio::detection {

const char* replayHeader() { return "#timestamp [ns],x0 [px],y0 [px],x1 [px],y1 [px],score,class_id\n"; }

void writeReplayLines(std::ostream& os, Timestamp stamp, const Detections& detections) {
  char buf[160];
  for (const Detection& d : detections) {
    std::snprintf(buf, sizeof(buf), "%lld,%.2f,%.2f,%.2f,%.2f,%.4f,%d\n", static_cast<long long>(stamp), d.box.left(),
                  d.box.top(), d.box.right(), d.box.bottom(), static_cast<double>(d.score), d.class_id);
    os << buf;
  }
}

ReplayDetector::ReplayDetector(const std::string& path) {
  detail::requireRegularFile(path, "detections are read from a file");
  std::ifstream f(path);
  if (!f) throw IoError("cannot read detections file " + path);
  std::string line;
  std::size_t n = 0;
  constexpr std::size_t kMaxLine = 4096;  // a detection line is ~50 bytes
  while (std::getline(f, line)) {
    ++n;
    detail::stripUtf8Bom(n, &line);
    if (line.size() > kMaxLine) {
      throw IoError(path + ":" + std::to_string(n) + ": a line over 4 KiB; not a detection-replay file");
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto fail = [&](const std::string& what) {
      throw IoError(path + ":" + std::to_string(n) + ": " + what + " (expected 't_ns,x0,y0,x1,y1,score,class_id')");
    };
    std::istringstream is(line);
    std::string field;
    std::vector<std::string> fields;
    while (std::getline(is, field, ',')) fields.push_back(field);
    if (fields.size() != 7) fail(std::to_string(fields.size()) + " fields");
    long long stamp = 0;
    double v[5];
    int cls = 0;
    try {
      std::size_t used = 0;
      stamp = std::stoll(fields[0], &used);
      if (used != fields[0].size()) fail("bad timestamp");
      for (int k = 0; k < 5; ++k) {
        v[k] = std::stod(fields[1 + k], &used);
        if (used != fields[1 + k].size()) fail("bad number '" + fields[1 + k] + "'");
        if (!std::isfinite(v[k])) fail("non-finite value");
      }
      cls = std::stoi(fields[6], &used);
      if (used != fields[6].size()) fail("bad class id");
    } catch (const std::invalid_argument&) {
      fail("not a number");
    } catch (const std::out_of_range&) {
      fail("number out of range");
    }
    if (v[2] < v[0] || v[3] < v[1]) fail("x1 < x0 or y1 < y0");
    if (v[4] < 0.0 || v[4] > 1.0) fail("score outside [0, 1]");
    Detection d;
    d.box = Box::fromCorners(v[0], v[1], v[2], v[3]);
    d.score = static_cast<float>(v[4]);
    d.class_id = cls;
    by_stamp_[static_cast<Timestamp>(stamp)].push_back(d);
    ++total_;
  }
}

Detections ReplayDetector::detect(const ImageFrame& frame) {
  ++asked_;
  const auto it = by_stamp_.find(frame.stamp);
  if (it == by_stamp_.end()) return {};
  ++matched_;
  return it->second;
}

}  // namespace stagvio::detection
