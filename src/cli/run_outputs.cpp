#include "run_outputs.hpp"

#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <ostream>

#include "cli_util.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/pipeline/visualization.hpp"

namespace stagvio::cli {

namespace fs = std::filesystem;

Visualizer::Visualizer(const std::string& target) : target_(target) {
  video_ = isVideoPath(target);
  if (!video_) {
    folder_ = std::make_unique<StagedFolder>(target);
    return;
  }
  std::error_code ec;
  fs::create_directories(fs::absolute(target).parent_path(), ec);
  if (ec) throw IoError("--visualize: cannot create " + target + ": " + ec.message());
  video_tmp_ = target + partialSuffix() + lowerExtension(target);  // OpenCV picks the container by extension
}

void Visualizer::write(const cv::Mat& bgr, Timestamp stamp) {
  if (!video_) {
    const fs::path p = folder_->path() / (std::to_string(stamp) + ".png");
    if (!cv::imwrite(p.string(), bgr)) {
      throw IoError("--visualize: cannot write " + (fs::path(target_) / p.filename()).string() + " (disk full?)");
    }
    return;
  }
  if (!writer_.isOpened()) {
    const int fourcc = lowerExtension(target_) == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                                                : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    if (!writer_.open(video_tmp_, fourcc, 20.0, bgr.size())) {
      throw IoError("--visualize: OpenCV cannot open a video writer for " + target_ + " (try a folder instead)");
    }
  }
  writer_ << bgr;
  ++video_frames_;
}

void Visualizer::commit() {
  if (!video_) {
    folder_->commit();
    return;
  }
  writer_.release();
  // OpenCV's writers report no write error: a full disk left a truncated
  // file and exit 0. Read the last frame back (the header's frame count is
  // patched in even when the frames were not written).
  if (video_frames_ > 0) {
    cv::VideoCapture check(video_tmp_);
    cv::Mat last;
    const bool ok = check.isOpened() && check.get(cv::CAP_PROP_FRAME_COUNT) >= static_cast<double>(video_frames_) &&
                    check.set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(video_frames_ - 1)) && check.read(last) &&
                    !last.empty();
    if (!ok) {
      throw IoError("--visualize: " + target_ + ": the video's last frame cannot be read back (disk full?); the " +
                    std::to_string(video_frames_) + " frames were not kept");
    }
  }
  std::error_code ec;
  fs::rename(video_tmp_, target_, ec);
  if (ec) throw IoError("--visualize: cannot write " + target_ + ": " + ec.message());
  video_tmp_.clear();
}

Visualizer::~Visualizer() {
  if (video_ && !video_tmp_.empty()) {
    writer_.release();
    std::error_code ec;
    fs::remove(video_tmp_, ec);
  }
}

RunRecorder::RunRecorder(std::ostream* states, std::ostream* diagnostics, std::optional<GroundTruthBoxes> gt_boxes,
                         std::string instances_dir, const std::string& visualize)
    : states_(states), diagnostics_(diagnostics), instances_dir_(std::move(instances_dir)) {
  if (gt_boxes) {
    gt_boxes_ = std::move(*gt_boxes);
    has_gt_boxes_ = true;
  }
  if (!visualize.empty()) vis_ = std::make_unique<Visualizer>(visualize);
  *states_ << "stamp_ns,p_x,p_y,p_z,q_w,q_x,q_y,q_z,v_x,v_y,v_z,bg_x,bg_y,bg_z,ba_x,ba_y,ba_z,segment,"
              "cov_p_xx,cov_p_xy,cov_p_xz,cov_p_yy,cov_p_yz,cov_p_zz\n";
  *diagnostics_ << diagnosticsCsvHeader() << '\n';
}

void RunRecorder::keepImage(std::uint64_t seq, const cv::Mat& image) {
  if (!vis_) return;
  std::lock_guard<std::mutex> lk(vis_mutex_);
  vis_images_.emplace_back(seq, image);
}

void RunRecorder::commitOverlays() {
  if (vis_) vis_->commit();
}

void RunRecorder::onOutput(const PipelineOutput& o) {
  ++totals_.frames;
  FrameDiagnostics row = o.diagnostics;
  if (has_gt_boxes_) {
    const auto it = gt_boxes_.find(o.stamp);
    static const std::vector<tracking::GroundTruthBox> kNone;
    throwIfError(prompt_quality_.addFrame(it == gt_boxes_.end() ? kNone : it->second, o.detections, o.prompts));
    row.has_prompt_quality = true;
    row.gt_visible = prompt_quality_.lastRaw().visible;
    row.raw_matched = prompt_quality_.lastRaw().matched;
    row.raw_iou = prompt_quality_.lastRaw().mean_iou;
    row.raw_false = prompt_quality_.lastRaw().unmatched;
    row.prompt_matched = prompt_quality_.lastPrompts().matched;
    row.prompt_iou = prompt_quality_.lastPrompts().mean_iou;
    row.prompt_false = prompt_quality_.lastPrompts().unmatched;
    row.detector_missed = prompt_quality_.lastDetectorMissed();
    row.bridged = prompt_quality_.lastBridged();
  }
  if (!instances_dir_.empty()) {
    const std::string path = instances_dir_ + "/" + std::to_string(o.stamp) + ".png";
    const cv::Mat ids = cv::imread(path, cv::IMREAD_UNCHANGED);
    if (ids.empty() || ids.type() != CV_16UC1) {
      throw IoError("cannot read instance image " + path + " (a 16-bit single-channel PNG)");
    }
    // -1 outside the image, else the instance id (0 = static).
    const auto idAt = [&](const Feature& f) -> int {
      const int x = static_cast<int>(std::lround(f.pixel.x())), y = static_cast<int>(std::lround(f.pixel.y()));
      return x >= 0 && y >= 0 && x < ids.cols && y < ids.rows ? ids.at<std::uint16_t>(y, x) : -1;
    };
    GateSample g;
    g.stamp = o.stamp;
    g.passed = static_cast<int>(o.features.size());
    g.dropped = static_cast<int>(o.dropped_features.size());
    for (const Feature& f : o.features) {
      if (idAt(f) > 0) {
        ++g.on_dynamic;
        leaked_tracks_.insert(f.id);
      }
    }
    for (const Feature& f : o.features) g.dynamic_landmarks += leaked_tracks_.count(f.id) > 0;
    for (const Feature& f : o.dropped_features) g.dropped_on_static += idAt(f) == 0;
    gate_.push_back(g);
    const int on = g.on_dynamic;
    row.has_dynamic_truth = true;
    row.features_on_dynamic = on;
    row.dropped_on_static = g.dropped_on_static;
    row.dynamic_landmarks = g.dynamic_landmarks;
    totals_.features_with_truth += static_cast<long>(o.features.size());
    totals_.features_on_dynamic += on;
  }
  *diagnostics_ << toCsvRow(row) << '\n';
  totals_.sums.timings += o.diagnostics.timings;
  totals_.sums.features_total += o.diagnostics.features_total;
  totals_.sums.mask_coverage_refined += o.diagnostics.mask_coverage_refined;
  if (o.diagnostics.stereo_matched) {
    ++totals_.stereo_frames;
    totals_.stereo_frame_features += o.diagnostics.features_total;
    totals_.sums.features_stereo += o.diagnostics.features_stereo;
  }
  if (o.estimate.status == estimation::EstimatorStatus::kTracking) {
    ++totals_.tracked;
    if (!totals_.has_first) {
      totals_.first_tracked = o.estimate.state;
      totals_.has_first = true;
    }
    const NavState& x = o.estimate.state;
    const Pose3& T = x.T_world_body;
    const Eigen::Quaterniond& q = T.rotation();
    // The estimate's own stamp: the IMU clock (camera stamp + td), like the ground truth.
    const Timestamp stamp = x.stamp != 0 ? x.stamp : o.stamp;
    *states_ << stamp << std::setprecision(9) << ',' << T.translation().x() << ',' << T.translation().y() << ','
             << T.translation().z() << ',' << q.w() << ',' << q.x() << ',' << q.y() << ',' << q.z() << ','
             << x.v_world.x() << ',' << x.v_world.y() << ',' << x.v_world.z() << ',' << x.bias_gyro.x() << ','
             << x.bias_gyro.y() << ',' << x.bias_gyro.z() << ',' << x.bias_accel.x() << ',' << x.bias_accel.y() << ','
             << x.bias_accel.z() << ',' << o.estimate.segment;
    // The position covariance's upper triangle (m^2), empty without one.
    if (o.estimate.uncertainty.valid) {
      const Eigen::Matrix3d P = o.estimate.uncertainty.positionCovariance();
      *states_ << ',' << P(0, 0) << ',' << P(0, 1) << ',' << P(0, 2) << ',' << P(1, 1) << ',' << P(1, 2) << ','
               << P(2, 2) << '\n';
    } else {
      *states_ << ",,,,,,\n";
    }
    trajectory_.stamps.push_back(stamp);
    trajectory_.T_world_body.push_back(T);
    const estimation::StateUncertainty& u = o.estimate.uncertainty;
    if (u.valid) {
      UncertaintySample s;
      s.stamp = stamp;
      s.segment = o.estimate.segment;
      s.p_world = T.translation();
      s.q_world_body = q;
      s.position_covariance = u.positionCovariance();
      s.position_std_m = u.position_std_m;
      s.yaw_std_rad = u.yaw_std_rad;
      s.scale_std = u.scale_std;
      s.scale_baseline = u.scale_baseline;
      s.scale_baseline_start = u.scale_baseline_start;
      s.observability = u.observability;
      uncertainty_.push_back(s);
    }
    positions_.push_back(T.translation());
  }
  if (vis_) {
    cv::Mat image;
    {
      std::lock_guard<std::mutex> lk(vis_mutex_);
      while (!vis_images_.empty() && vis_images_.front().first < o.seq) vis_images_.pop_front();  // dropped frames
      if (!vis_images_.empty() && vis_images_.front().first == o.seq) image = vis_images_.front().second;
    }
    if (!image.empty()) vis_->write(drawPipelineOverlay(image, o, positions_), o.stamp);
  }
}

}  // namespace stagvio::cli
