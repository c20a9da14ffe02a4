#pragma once
/// \file dataset/dataset.hpp
/// `IDataset`: a recorded sequence as a host program replays it — camera
/// frames and IMU samples as two streams in time order, plus optional ground
/// truth and ground-truth instance images. Implemented by `EurocDataset`
/// (EuRoC/ASL folders, the layout `stagvio sim` writes) and `RosbagDataset`
/// (ROS 1 bags); `openDataset` picks one by path. See docs/datasets.md.
///
/// Both streams are read lazily from disk, one item per call, so memory
/// does not grow with the sequence length.

#include <cstddef>
#include <memory>
#include <string>

#include "stagvio/eval/trajectory.hpp"
#include "stagvio/export.hpp"
#include "stagvio/core/image_frame.hpp"
#include "stagvio/core/imu.hpp"
#include "stagvio/core/wheel_speed.hpp"
#include "stagvio/core/nav_state.hpp"

namespace stagvio {
struct Config;
}  // namespace stagvio

namespace stagvio::segmentation {
class IInstanceImageSource;
}  // namespace stagvio::segmentation

namespace stagvio::dataset {

struct RosbagDatasetOptions;

/// A stereo read's pairing of the second camera's images with the first's
/// (docs/datasets.md, "Stereo"); all zero for a mono read.
struct StereoPairingCounts {
  std::size_t frames = 0;               ///< frames returned with image_cam1
  /// Frames returned mono (image_cam1 empty): no cam1 image within the
  /// tolerance of their stamp, or it could not be read or decoded.
  std::size_t frames_missing_cam1 = 0;
  /// cam1 images paired with no frame (no cam0 image of their stamp).
  std::size_t cam1_unmatched = 0;
};

/// A cam1 image belongs to the cam0 frame whose stamp is within this of its
/// own (both readers' default): 1 ms.
constexpr Duration kStereoStampTolerance = 1000000;

class STAGVIO_EXPORT IDataset {
 public:
  virtual ~IDataset();

  /// The folder or file the data comes from, for messages.
  virtual std::string source() const = 0;
  /// Number of camera frames in the sequence (known up front).
  virtual std::size_t imageCount() const = 0;
  /// Next camera frame as 8-bit grey (seq = its index in the camera stream);
  /// false at the end. Throws IoError naming the frame when it cannot be read
  /// or decoded; the stream has then moved past it, so a caller may skip the
  /// frame and continue. A stereo read (isStereo) throws Error, not IoError,
  /// when a cam1 image has another size than cam1's camera: that would
  /// repeat on every frame, so replay() stops on it.
  virtual bool nextImage(ImageFrame* frame) = 0;
  /// Where the frame returned by the last nextImage() (or the one that just
  /// failed) came from: a file path, or "BAG topic TOPIC message N".
  virtual std::string currentImageName() const = 0;
  /// Next IMU sample in time order; false at the end. Throws IoError on
  /// malformed data, naming the file (and line or message).
  virtual bool nextImu(ImuSample* sample) = 0;

  /// Next wheel-odometry speed in time order (core/wheel_speed.hpp); false
  /// at the end and for a dataset without wheel speeds. Throws IoError on
  /// malformed data, naming the file and line.
  virtual bool nextWheelSpeed(WheelSpeedSample* /*sample*/) { return false; }
  /// True when the dataset carries wheel speeds.
  virtual bool hasWheelSpeed() const { return false; }
  /// True when the dataset carries ground truth.
  virtual bool hasGroundTruth() const = 0;
  /// The whole ground-truth trajectory (T_world_body). Throws IoError when the
  /// dataset has none or it is malformed.
  virtual eval::Trajectory groundTruth() = 0;
  /// The ground-truth state of the first ground-truth sample at or after
  /// `stamp` (velocity and biases where the format has them, else zero /
  /// estimated as documented by the implementation). Throws IoError when
  /// there is none.
  virtual NavState groundTruthStateAt(Timestamp stamp) = 0;

  /// Ground-truth instance images for the oracle segmenter, or null when the
  /// dataset has none. The source stays valid after the dataset is destroyed.
  virtual std::shared_ptr<segmentation::IInstanceImageSource> instanceImages() = 0;
  /// A detection-replay file shipped with the dataset (stagvio sim), or "".
  virtual std::string detectionsPath() const { return {}; }
  /// A config file shipped with the dataset (stagvio sim), or "".
  virtual std::string configPath() const { return {}; }
  /// Image rows passed over because their stamp repeated the previous row's
  /// (documented recovery, counted in `stagvio run`'s summary).
  virtual std::size_t duplicateImagesSkipped() const { return 0; }

  /// True when the dataset was opened for a stereo rig: frames carry
  /// `image_cam1` (empty for a frame whose cam1 image is missing).
  virtual bool isStereo() const { return false; }
  /// The pairing so far (frames returned by nextImage up to now; a bag
  /// counts the cam1 messages after the last frame once its end is reached).
  virtual StereoPairingCounts stereoCounts() const { return {}; }
};

/// Largest forward jump between consecutive stamps of one stream (images,
/// IMU) a reader accepts: 1 hour. A larger jump is a corrupt stamp (a cam0
/// stamp of 9e18 made the run report "tracking 7.6e9 s"), an IoError with the
/// line number.
constexpr Duration kMaxStampJump = 3600LL * 1000000000LL;

/// Opens `path` by its kind: a directory is read as an EuRoC/ASL folder, a
/// `*.bag` file as a ROS 1 bag with `bag_options` (topics etc.). Throws
/// IoError for other paths, and Error when a bag is given but stagvio was
/// built without ROS bag support (CMake option STAGVIO_WITH_ROSBAG).
STAGVIO_EXPORT std::unique_ptr<IDataset> openDataset(const std::string& path, const RosbagDatasetOptions& bag_options);

/// Opens `path` for the rig of `config` (a name of its own: `openDataset(path,
/// {})` stays unambiguous): a folder with eurocOptions(config),
/// a bag with rosbagOptions(config). A stereo config (`config.cam1`, VINS-
/// Fusion's num_of_cam: 2) reads the second camera too (mav0/cam1, or the
/// bag's image1_topic); a mono config reads cam0 only, as the overload above.
STAGVIO_EXPORT std::unique_ptr<IDataset> openDatasetFor(const std::string& path, const Config& config);

}  // namespace stagvio::dataset
