// stagvio_stereo_gating: does gating the left image suffice for the right
// one? Runs a stereo Pipeline over a simulated stereo sequence (`stagvio sim
// --stereo ...`; cam0 and IMU through EurocDataset, the right images from
// mav0/cam1/data) and counts, against both cameras' instance images, how
// many of the estimator's features sit on a moving object's pixel: in cam0
// (what `stagvio run` reports as features_on_dynamic) and, for the features
// the stereo matcher matched, in cam1. docs/frontend.md, "Stereo matching",
// reports its figures.
//
// The config is the sequence's config.yaml with cam1 added: the same
// intrinsics, T_body_cam1 = sim::SimulationOptions::T_body_cam1() for the
// config's T_body_cam and --baseline. The estimator is the strapdown one:
// the front-end never reads the estimate, so the features are those of any
// estimator, at a fraction of the time.
//
// Usage: stagvio_stereo_gating DIR [--mode stag|baseline] [--baseline M] [--frames N]

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "stagvio/dataset/euroc_dataset.hpp"
#include "stagvio/dataset/replay.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/pipeline.hpp"
#include "stagvio/sim/simulation.hpp"

namespace {

using namespace stagvio;
namespace fs = std::filesystem;

// cam0 and the IMU of an EuRoC folder, each frame with its right image.
class StereoFolder final : public dataset::IDataset {
 public:
  explicit StereoFolder(const std::string& root) : root_(root), cam0_(root) {}
  std::string source() const override { return cam0_.source(); }
  std::size_t imageCount() const override { return cam0_.imageCount(); }
  bool nextImage(ImageFrame* frame) override {
    if (!cam0_.nextImage(frame)) return false;
    const fs::path right = fs::path(root_) / "mav0" / "cam1" / "data" / (std::to_string(frame->stamp) + ".png");
    frame->image_cam1 = cv::imread(right.string(), cv::IMREAD_GRAYSCALE);
    if (frame->image_cam1.empty()) throw IoError("cannot read " + right.string());
    return true;
  }
  std::string currentImageName() const override { return cam0_.currentImageName(); }
  bool nextImu(ImuSample* sample) override { return cam0_.nextImu(sample); }
  bool nextWheelSpeed(WheelSpeedSample* sample) override { return cam0_.nextWheelSpeed(sample); }
  bool hasWheelSpeed() const override { return cam0_.hasWheelSpeed(); }
  bool hasGroundTruth() const override { return cam0_.hasGroundTruth(); }
  eval::Trajectory groundTruth() override { return cam0_.groundTruth(); }
  NavState groundTruthStateAt(Timestamp stamp) override { return cam0_.groundTruthStateAt(stamp); }
  std::shared_ptr<segmentation::IInstanceImageSource> instanceImages() override { return cam0_.instanceImages(); }
  std::string detectionsPath() const override { return cam0_.detectionsPath(); }
  std::string configPath() const override { return cam0_.configPath(); }

 private:
  std::string root_;
  dataset::EurocDataset cam0_;
};

cv::Mat instanceImage(const std::string& root, const char* cam, Timestamp stamp) {
  const fs::path p = fs::path(root) / "mav0" / cam / "instances" / (std::to_string(stamp) + ".png");
  const cv::Mat ids = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  if (ids.empty() || ids.type() != CV_16UC1) throw IoError("cannot read instance image " + p.string());
  return ids;
}

bool onObject(const cv::Mat& ids, const Eigen::Vector2d& px) {
  const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
  return x >= 0 && y >= 0 && x < ids.cols && y < ids.rows && ids.at<std::uint16_t>(y, x) != 0;
}

struct Counts {
  long frames = 0, stereo_frames = 0;
  long features = 0, features_on_dynamic = 0;  // cam0 pixels
  long cam1 = 0, cam1_on_dynamic = 0;          // cam1 pixels of the matched features
  long cam1_on_dynamic_left_static = 0;        // of them, whose cam0 pixel is static
  long left_on_dynamic_matched = 0;            // matched features whose cam0 pixel is dynamic
  double stereo_ms = 0.0;                      // the matcher's time, summed
};

double pct(long a, long b) { return b > 0 ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : 0.0; }

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') {
    std::fprintf(stderr, "usage: %s DIR [--mode stag|baseline] [--baseline M] [--frames N]\n", argv[0]);
    return 2;
  }
  const std::string root = argv[1];
  std::string mode = "stag";
  double baseline = 0.11;
  long frames = -1;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--mode")) {
      mode = argv[i + 1];
    } else if (!std::strcmp(argv[i], "--baseline")) {
      baseline = std::atof(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--frames")) {
      frames = std::atol(argv[i + 1]);
    } else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  try {
    StereoFolder ds(root);
    Config config = loadConfig(ds.configPath());
    if (config.detector_type == "replay" && !fs::exists(config.replay_detections_file)) {
      config.replay_detections_file = ds.detectionsPath();
    }
    if (mode == "baseline") {  // as `stagvio run --mode baseline`: no masking
      config.detector_type = "none";
      config.mask_refiner_type = "identity";
      config.redistributor_type = "vins";
    } else if (mode != "stag") {
      std::fprintf(stderr, "--mode must be stag or baseline\n");
      return 2;
    }
    sim::SimulationOptions rig;
    rig.T_body_cam = config.T_body_cam;
    rig.stereo = true;
    rig.stereo_baseline_m = baseline;
    config.cam1 = SecondCameraConfig{config.camera, rig.T_body_cam1()};
    config.estimator_type = "strapdown";
    std::shared_ptr<segmentation::IInstanceImageSource> instances;
    if ((config.segmenter_type == "oracle" || config.segmenter_type == "sam_like") &&
        !fs::is_directory(config.oracle_instances_dir)) {
      instances = ds.instanceImages();
    }
    Pipeline pipeline = Pipeline::fromConfig(config, instances);
    Counts n;
    pipeline.setOutputCallback([&](const PipelineOutput& o) {
      ++n.frames;
      n.stereo_frames += o.diagnostics.stereo_matched ? 1 : 0;
      n.stereo_ms += o.diagnostics.timings.stereo_ms;
      const cv::Mat ids0 = instanceImage(root, "cam0", o.stamp), ids1 = instanceImage(root, "cam1", o.stamp);
      for (const Feature& f : o.features) {
        const bool left_dynamic = onObject(ids0, f.pixel);
        ++n.features;
        n.features_on_dynamic += left_dynamic;
        if (!f.cam1) continue;
        const bool right_dynamic = onObject(ids1, f.cam1->pixel);
        ++n.cam1;
        n.cam1_on_dynamic += right_dynamic;
        n.cam1_on_dynamic_left_static += right_dynamic && !left_dynamic;
        n.left_on_dynamic_matched += left_dynamic;
      }
    });
    dataset::ReplayOptions ro;
    ro.td = config.td;
    ro.max_frames = frames;
    dataset::replay(ds, pipeline, ro);
    std::printf("%s, mode %s, baseline %.2f m: %ld frames (%ld matched in stereo, %.2f ms a frame)\n", root.c_str(),
                mode.c_str(), baseline, n.frames, n.stereo_frames,
                n.stereo_frames > 0 ? n.stereo_ms / static_cast<double>(n.stereo_frames) : 0.0);
    std::printf("  cam0: %ld features, %ld on a moving object (%.2f%%)\n", n.features, n.features_on_dynamic,
                pct(n.features_on_dynamic, n.features));
    std::printf("  cam1: %ld observations (%.1f%% of the features), %ld on a moving object (%.2f%%): "
                "%ld with a static cam0 pixel (%.2f%%), %ld of a feature on one in cam0 too\n",
                n.cam1, pct(n.cam1, n.features), n.cam1_on_dynamic, pct(n.cam1_on_dynamic, n.cam1),
                n.cam1_on_dynamic_left_static, pct(n.cam1_on_dynamic_left_static, n.cam1),
                n.cam1_on_dynamic - n.cam1_on_dynamic_left_static);
    std::printf("  matched features on a moving object in cam0: %ld (%.2f%% of the cam1 observations)\n",
                n.left_on_dynamic_matched, pct(n.left_on_dynamic_matched, n.cam1));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stagvio_stereo_gating: %s\n", e.what());
    return 1;
  }
  return 0;
}
