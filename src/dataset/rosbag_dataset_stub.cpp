// RosbagDataset without ROS 1 bag support (STAGVIO_WITH_ROSBAG off or the
// packages missing): every entry point says how to get it.

#include "stagvio/dataset/rosbag_dataset.hpp"

#include "stagvio/segmentation/oracle_segmenter.hpp"

namespace stagvio::dataset {

struct RosbagDataset::Impl {};

namespace {
[[noreturn]] void notBuilt(const std::string& path) {
  throw Error(path + ": this stagvio was built without ROS 1 bag support; install librosbag-storage-dev, "
                     "libsensor-msgs-dev, libgeometry-msgs-dev and libnav-msgs-dev (scripts/install-deps.sh) and "
                     "reconfigure with -DSTAGVIO_WITH_ROSBAG=ON");
}
}  // namespace

bool RosbagDataset::supported() { return false; }
RosbagDataset::RosbagDataset(const std::string& bag_path, const RosbagDatasetOptions&) { notBuilt(bag_path); }
RosbagDataset::~RosbagDataset() = default;
std::string RosbagDataset::source() const { return {}; }
std::size_t RosbagDataset::imageCount() const { return 0; }
bool RosbagDataset::nextImage(ImageFrame*) { return false; }
std::string RosbagDataset::currentImageName() const { return {}; }
bool RosbagDataset::nextImu(ImuSample*) { return false; }
bool RosbagDataset::hasGroundTruth() const { return false; }
bool RosbagDataset::isStereo() const { return false; }
StereoPairingCounts RosbagDataset::stereoCounts() const { return {}; }
eval::Trajectory RosbagDataset::groundTruth() { notBuilt("RosbagDataset"); }
NavState RosbagDataset::groundTruthStateAt(Timestamp) { notBuilt("RosbagDataset"); }
std::shared_ptr<segmentation::IInstanceImageSource> RosbagDataset::instanceImages() { return nullptr; }

}  // namespace stagvio::dataset
