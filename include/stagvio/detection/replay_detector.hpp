#pragma once
/// \file detection/replay_detector.hpp
/// `ReplayDetector`: replays detections from a file, so any detector can be
/// run offline (`stagvio detect`, your own tool) and the simulator's
/// detections can be fed to the pipeline. The format is the one
/// docs/simulator.md defines (`mav0/stagvio/detections.csv`):
///
///     #timestamp [ns],x0 [px],y0 [px],x1 [px],y1 [px],score,class_id
///
/// one line per detection, corners in detector pixel coordinates, frames
/// without detections have no line. Frames are matched by exact timestamp.

#include <map>
#include <string>

#include "stagvio/detection/detector.hpp"

namespace stagvio::detection {

class STAGVIO_EXPORT ReplayDetector final : public IDetector {
 public:
  /// Reads the whole file (detections are small). Throws IoError naming the
  /// file and line for a missing file, one that is not a regular file (a
  /// device or pipe), a line over 4 KiB, or a malformed line (wrong field
  /// count, non-numbers, x1 < x0, score outside [0, 1]).
  explicit ReplayDetector(const std::string& path);
  Detections detect(const ImageFrame& frame) override;
  std::string name() const override { return "replay"; }
  std::size_t framesInFile() const { return by_stamp_.size(); }
  std::size_t detectionsInFile() const { return total_; }
  /// Frames detect() was asked for, and of them those whose stamp the file
  /// has (0 of many: the file is another sequence's, or another clock's).
  std::size_t framesAsked() const { return asked_; }
  std::size_t framesMatched() const { return matched_; }

 private:
  std::map<Timestamp, Detections> by_stamp_;
  std::size_t total_ = 0;
  std::size_t asked_ = 0, matched_ = 0;
};

/// Writes detections of one frame in the replay format (appends lines).
STAGVIO_EXPORT void writeReplayLines(std::ostream& os, Timestamp stamp, const Detections& detections);
/// The header line of the replay format (with its trailing newline).
STAGVIO_EXPORT const char* replayHeader();

}  // namespace stagvio::detection
