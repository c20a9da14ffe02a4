#pragma once
/// \file dataset/euroc_dataset.hpp
/// Reader for EuRoC / ASL folders (`DIR/mav0/cam0/data.csv` + images,
/// `DIR/mav0/imu0/data.csv`, optional ground truth), the layout `stagvio sim`
/// writes too, including its extras (instance images, detections, config).
///
/// Streaming: the image list (stamps and file names) is read up front, images
/// are decoded one at a time on request, and IMU samples are read from the
/// CSV as they are consumed, so memory stays flat on long sequences.
///
/// Errors name the file and line: a malformed CSV line throws IoError
/// "path:line: ..."; an unreadable image throws IoError naming the image.
/// NaN values are passed through (the Pipeline rejects them and counts).
///
/// Stereo (EurocDatasetOptions::stereo): frames also carry the second
/// camera's image (mav0/cam1/data.csv + images) whose stamp is within
/// `stereo_tolerance` of the frame's; a frame without one (no such row, or
/// an unreadable image) is returned mono and counted, as are cam1 rows of no
/// frame (stereoCounts()). A cam1 image of another size than cam1_width x
/// cam1_height throws Error (not IoError: replay() stops on it).
///
/// Wheel speeds (optional): `DIR/mav0/wheel0/data.csv`, rows
/// `timestamp [ns],speed [m/s]` (stamps in the IMU clock), as `stagvio sim
/// --wheel-sigma` writes them.

#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "stagvio/dataset/dataset.hpp"
#include "stagvio/export.hpp"
#include "stagvio/core/image_frame.hpp"
#include "stagvio/core/imu.hpp"
#include "stagvio/core/status.hpp"

namespace stagvio::dataset {

struct EurocImageEntry {
  Timestamp stamp = 0;
  std::string path;  ///< absolute or relative to the working directory
  /// The second camera's image of the same instant (stereo); empty: none.
  std::string path_cam1;
};

struct STAGVIO_EXPORT EurocDatasetOptions {
  std::string camera = "cam0";  ///< the folder under mav0/ of the (left) camera
  std::string imu = "imu0";
  /// Read the second camera too: mav0/<camera1>/ must exist.
  bool stereo = false;
  std::string camera1 = "cam1";
  /// cam1's image size, px (its camera's); 0 = any.
  int cam1_width = 0;
  int cam1_height = 0;
  /// A cam1 row belongs to the cam0 row whose stamp is within this, ns, in [0, 10 ms].
  Duration stereo_tolerance = kStereoStampTolerance;

  Status validate() const;
};

/// The reader's options for the rig of `config`: stereo with cam1's image
/// size when `config.cam1` is set, else mono (the defaults).
STAGVIO_EXPORT EurocDatasetOptions eurocOptions(const Config& config);

class STAGVIO_EXPORT EurocDataset final : public IDataset {
 public:
  /// `root` is the folder that contains `mav0/`. Throws IoError when
  /// mav0/<camera>/data.csv or mav0/<imu>/data.csv is missing or malformed.
  explicit EurocDataset(const std::string& root, const std::string& camera = "cam0", const std::string& imu = "imu0");
  /// The same with every option; stereo also throws IoError naming the
  /// folder when mav0/<camera1>/ is missing, and the cam1 CSV's errors.
  /// InvalidArgumentError for invalid options.
  EurocDataset(const std::string& root, const EurocDatasetOptions& options);
  ~EurocDataset() override;
  EurocDataset(EurocDataset&&) noexcept;
  EurocDataset& operator=(EurocDataset&&) noexcept;

  const std::string& root() const { return root_; }
  std::size_t imageCount() const override { return images_.size(); }
  const EurocImageEntry& imageEntry(std::size_t i) const { return images_.at(i); }
  /// Decodes image i as 8-bit grey (colour images are converted), seq = i.
  /// A 16-bit image is scaled by its bit depth seen from its largest value
  /// (values <= 255 are kept as they are, <= 4095 are divided by 16, else by
  /// 256), so a 16-bit PNG holding 8-bit values is not read as black.
  /// Throws IoError when the file is missing or cannot be decoded. Stereo:
  /// image_cam1 too, decoded the same way, left empty when the frame has no
  /// cam1 image or it cannot be read; Error when it has the wrong size.
  ImageFrame loadImage(std::size_t i) const;

  /// Next IMU sample in file order; false at the end. Throws IoError on a
  /// malformed line (with its number) and on a stamp more than
  /// kMaxStampJump after the previous sample's or the first image's.
  bool nextImu(ImuSample* sample) override;
  /// Rewinds the IMU stream to the first sample.
  void rewindImu();
  /// Next wheel speed (mav0/wheel0/data.csv); false at the end or without
  /// the file. Throws IoError on a malformed line (with its number).
  bool nextWheelSpeed(WheelSpeedSample* sample) override;
  bool hasWheelSpeed() const override { return !wheel_path_.empty(); }

  /// Paths of optional files, empty when absent.
  std::string groundTruthPath() const;  ///< mav0/state_groundtruth_estimate0/data.csv
  std::string detectionsPath() const override;  ///< mav0/stagvio/detections.csv (stagvio sim)
  std::string instancesDir() const;     ///< mav0/cam0/instances (stagvio sim)
  std::string configPath() const override;  ///< config.yaml at the root (stagvio sim)

  // IDataset. nextImage() walks the image list with loadImage(); a frame
  // that fails to load throws and is passed over on the next call.
  std::string source() const override { return root_; }
  bool nextImage(ImageFrame* frame) override;
  std::string currentImageName() const override;
  bool hasGroundTruth() const override { return !groundTruthPath().empty(); }
  /// Reads the ground-truth CSV (eval::readTrajectory).
  eval::Trajectory groundTruth() override;
  /// The EuRoC state row (p, q, v, b_w, b_a) at or after `stamp`; IoError
  /// naming the line on a malformed row.
  NavState groundTruthStateAt(Timestamp stamp) override;
  /// segmentation::InstanceImageDirectory over instancesDir(), null when absent.
  std::shared_ptr<segmentation::IInstanceImageSource> instanceImages() override;
  /// cam0 rows whose stamp equals the previous row's: skipped, counted.
  std::size_t duplicateImagesSkipped() const override { return duplicate_images_; }
  bool isStereo() const override { return options_.stereo; }
  /// frames / frames_missing_cam1: of the frames returned so far;
  /// cam1_unmatched: every cam1 row of the folder without a cam0 row.
  StereoPairingCounts stereoCounts() const override { return stereo_counts_; }

 private:
  EurocDatasetOptions options_;
  StereoPairingCounts stereo_counts_;
  std::string root_, camera_, imu_path_;
  std::vector<EurocImageEntry> images_;
  std::unique_ptr<std::ifstream> imu_stream_;
  std::string wheel_path_;  ///< empty without wheel speeds
  std::unique_ptr<std::ifstream> wheel_stream_;
  std::size_t wheel_line_ = 0;
  std::size_t imu_line_ = 0;
  std::size_t next_image_ = 0;
  std::size_t duplicate_images_ = 0;
  Timestamp last_imu_stamp_ = 0;
  bool have_imu_stamp_ = false;
};

}  // namespace stagvio::dataset
