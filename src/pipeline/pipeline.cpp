#include "stagvio/pipeline/pipeline.hpp"

#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <cmath>
#include <sstream>

#include "internal/validation.hpp"
#include "pipeline/pipeline_core.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/frontend/feature_gating.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "stagvio/tracking/camera_motion.hpp"

namespace stagvio {

Status PipelineOptions::validate() const {
  if (hint_calibration_set && !T_body_cam.allFinite()) {
    return Status::InvalidArgument("PipelineOptions.T_body_cam: must be finite when hint_calibration_set");
  }
  return validateOptions(*this, "stagvio.pipeline");
}

namespace {

using Clock = std::chrono::steady_clock;

/// Holds the pipeline's `feeding` flag for one input call; false when
/// another call holds it (re-entry from the output callback, or a second
/// thread).
class FeedGuard {
 public:
  explicit FeedGuard(std::atomic<bool>& flag) : flag_(flag), owner_(!flag.exchange(true)) {}
  ~FeedGuard() {
    if (owner_) flag_.store(false);
  }
  FeedGuard(const FeedGuard&) = delete;
  FeedGuard& operator=(const FeedGuard&) = delete;
  explicit operator bool() const { return owner_; }

 private:
  std::atomic<bool>& flag_;
  bool owner_;
};

Status reentered(const char* what) {
  return Status::FailedPrecondition(std::string("Pipeline::") + what +
                                    " while another input call is under way (from the output callback, or a "
                                    "second thread): a Pipeline is fed from one thread, one call at a time");
}

// The stereo matcher's cam0 must be the camera the Pipeline checks images
// against and the feature tracker's bearings come from.
bool sameIntrinsics(const CameraOptions& a, const CameraOptions& b) {
  return a.model_type == b.model_type && a.image_width == b.image_width && a.image_height == b.image_height &&
         a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy && a.distortion == b.distortion;
}

std::string describe(const CameraOptions& c) {
  std::ostringstream os;
  os << c.model_type << ' ' << c.image_width << 'x' << c.image_height << " fx " << c.fx << " fy " << c.fy << " cx "
     << c.cx << " cy " << c.cy;
  return os.str();
}

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Runs one stage, timing it into `ms`; exceptions are rethrown tagged with
// the stage so that onImage can name it.
struct StageFailure {
  std::string stage;
  std::string what;
};

template <typename F>
auto timed(const char* stage, double* ms, F&& f) -> decltype(f()) {
  const auto start = Clock::now();
  try {
    if constexpr (std::is_void_v<decltype(f())>) {
      f();
      *ms += msSince(start);
    } else {
      auto result = f();
      *ms += msSince(start);
      return result;
    }
  } catch (const std::exception& e) {
    throw StageFailure{stage, e.what()};
  }
}

}  // namespace

struct Pipeline::Impl {
  PipelineOptions options;
  cv::Size image_size;  // the camera's
  cv::Size image_size_cam1;  // the stereo matcher's cam1 (stereo pipelines only)
  PipelineStages stages;
  OutputCallback callback;
  /// An input call is under way (FeedGuard): catches a second thread, or the
  /// output callback, feeding the pipeline at the same time.
  std::atomic<bool> feeding{false};
  PipelineStats stats;
  bool has_imu = false;
  Timestamp last_imu_stamp = 0;
  bool has_wheel = false;
  Timestamp last_wheel_stamp = 0;
  bool has_image = false;
  Timestamp last_image_stamp = 0;
  std::uint64_t last_seq = 0;
  segmentation::EncoderSchedule schedule;
  // Health bookkeeping (PipelineStats): the previous processed frame.
  bool has_estimate = false;
  Timestamp last_estimate_stamp = 0;
  estimation::EstimatorStatus last_estimate_status = estimation::EstimatorStatus::kInitializing;
  bool has_segment = false;
  int last_segment = 0;

  void accountEstimate(Timestamp stamp, const estimation::EstimatorOutput& e);
  // Camera-motion hints (PipelineOptions::gyro_hint): the gyro integrated
  // since the last image, body frame.
  Eigen::Quaterniond q_body_prev_cur = Eigen::Quaterniond::Identity();
  double gyro_span_s = 0.0;
  Eigen::Vector3d last_gyro = Eigen::Vector3d::Zero();
  std::unique_ptr<tracking::ImageMotionEstimator> image_motion;  // image_motion_fallback
  CameraOptions camera;  // the ctor's: intrinsics of the rotation homography
  detail::CameraHint cameraMotionHint(const ImageFrame& frame);
  // Gyro integration since the last image, on the caller's thread in both modes.
  bool gyro_has_last = false;
  Timestamp gyro_last_stamp = 0;
  void integrateGyro(const ImuSample& sample);
  std::shared_ptr<const segmentation::ImageEmbedding> embedding;  // cached for reuse on the next frames

  PipelineOutput process(const ImageFrame& frame, std::uint64_t missing, const detail::CameraHint& hint);
  // The three steps of process(), run on separate workers by AsyncPipeline.
  detail::PerceptionResult perceive(const ImageFrame& frame, std::uint64_t missing, bool run_detector,
                                   const detail::CameraHint& hint);
  void frontEnd(const ImageFrame& frame, detail::PerceptionResult& r);
  void estimate(const ImageFrame& frame, detail::PerceptionResult& r);
};

Pipeline::Pipeline(const CameraOptions& camera, const PipelineOptions& options, PipelineStages stages)
    : impl_(std::make_unique<Impl>()) {
  throwIfError(camera.validate());
  constexpr const char* kOwner = "CameraOptions";
  throwIfError([&]() -> Status {
    STAGVIO_REQUIRE_FIELD(camera.image_width >= 16, kOwner, "image_width", ">= 16 px for the Pipeline", camera.image_width);
    STAGVIO_REQUIRE_FIELD(camera.image_height >= 16, kOwner, "image_height", ">= 16 px for the Pipeline", camera.image_height);
    return Status::Ok();
  }());
  throwIfError(options.validate());
  const std::pair<const void*, const char*> required[] = {
      {stages.detector.get(), "detector"},         {stages.prompt_tracker.get(), "prompt_tracker"},
      {stages.segmenter.get(), "segmenter"},       {stages.mask_refiner.get(), "mask_refiner"},
      {stages.feature_tracker.get(), "feature_tracker"}, {stages.redistributor.get(), "redistributor"},
      {stages.estimator.get(), "estimator"}};
  for (const auto& [ptr, name] : required) {
    if (ptr == nullptr) throw InvalidArgumentError(std::string("Pipeline: stage '") + name + "' is null");
  }
  if (stages.stereo_matcher) {
    const CameraOptions& c0 = stages.stereo_matcher->cam0();
    if (!sameIntrinsics(c0, camera)) {
      throw InvalidArgumentError("Pipeline: the stereo matcher's cam0 (" + describe(c0) +
                                 ") is not the Pipeline's camera (" + describe(camera) + "; or the distortion differs)");
    }
    const CameraOptions& c1 = stages.stereo_matcher->cam1();
    impl_->image_size_cam1 = cv::Size(c1.image_width, c1.image_height);
  }
  impl_->options = options;
  impl_->image_size = cv::Size(camera.image_width, camera.image_height);
  impl_->camera = camera;
  impl_->stages = std::move(stages);
  impl_->schedule = segmentation::EncoderSchedule(options.encoder);
  if (options.image_motion_fallback) impl_->image_motion = std::make_unique<tracking::ImageMotionEstimator>();
}

Pipeline Pipeline::fromConfig(const Config& config) { return fromConfig(config, nullptr); }

Pipeline Pipeline::fromConfig(const Config& config, std::shared_ptr<segmentation::IInstanceImageSource> instances) {
  if (Status s = config.validate(); !s.ok()) {
    throw ConfigError((config.source_path.empty() ? std::string("config") : config.source_path) + ": " +
                      s.message());
  }
  PipelineOptions options = config.pipeline;
  options.T_body_cam = config.T_body_cam;  // the camera-motion hints (gyro_hint)
  options.hint_calibration_set = true;
  return Pipeline(config.camera, options, makeStages(config, std::move(instances)));
}

IPipeline::~IPipeline() = default;

Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;
Pipeline::~Pipeline() = default;

void Pipeline::setOutputCallback(OutputCallback callback) { impl_->callback = std::move(callback); }
PipelineStats Pipeline::stats() const { return impl_->stats; }
const PipelineOptions& Pipeline::options() const { return impl_->options; }
cv::Size Pipeline::imageSize() const { return impl_->image_size; }
const detection::IDetector& Pipeline::detector() const { return *impl_->stages.detector; }
const tracking::IPromptTracker& Pipeline::promptTracker() const { return *impl_->stages.prompt_tracker; }
const segmentation::ISegmenter& Pipeline::segmenter() const { return *impl_->stages.segmenter; }
const refinement::IMaskRefiner& Pipeline::maskRefiner() const { return *impl_->stages.mask_refiner; }
const frontend::IFeatureTracker& Pipeline::featureTracker() const { return *impl_->stages.feature_tracker; }
const frontend::IFeatureRedistributor& Pipeline::redistributor() const { return *impl_->stages.redistributor; }
const frontend::StereoMatcher* Pipeline::stereoMatcher() const { return impl_->stages.stereo_matcher.get(); }
const estimation::IEstimator& Pipeline::estimator() const { return *impl_->stages.estimator; }
estimation::IEstimator& Pipeline::estimator() { return *impl_->stages.estimator; }

Status Pipeline::onImu(const ImuSample& sample) {
  Impl& d = *impl_;
  const FeedGuard guard(d.feeding);
  if (!guard) return reentered("onImu");
  if (Status s = checkImuSample(sample, d.has_imu, d.last_imu_stamp); !s.ok()) {
    ++d.stats.imu_rejected;
    return s;
  }
  if (Status s = d.stages.estimator->addImu(sample); !s.ok()) {
    ++d.stats.imu_rejected;
    return s;
  }
  d.integrateGyro(sample);
  d.has_imu = true;
  d.last_imu_stamp = sample.stamp;
  ++d.stats.imu_accepted;
  return Status::Ok();
}

Status Pipeline::onWheelSpeed(const WheelSpeedSample& sample) {
  Impl& d = *impl_;
  const FeedGuard guard(d.feeding);
  if (!guard) return reentered("onWheelSpeed");
  Status s = checkWheelSpeedSample(sample, d.has_wheel, d.last_wheel_stamp);
  if (s.ok()) s = d.stages.estimator->addWheelSpeed(sample);
  if (!s.ok()) {
    ++d.stats.wheel_speed_rejected;
    return s;
  }
  d.has_wheel = true;
  d.last_wheel_stamp = sample.stamp;
  ++d.stats.wheel_speed_accepted;
  return Status::Ok();
}

Status Pipeline::onImage(const ImageFrame& frame) {
  const FeedGuard guard(impl_->feeding);
  if (!guard) return reentered("onImage");
  std::uint64_t missing = 0;
  detail::CameraHint hint;
  if (Status s = detail::PipelineCore::acceptImage(*this, frame, &missing, &hint); !s.ok()) return s;
  Impl& d = *impl_;
  PipelineOutput out;
  try {
    out = d.process(frame, missing, hint);
  } catch (const StageFailure& f) {
    ++d.stats.images_failed;
    return Status::Internal("stage '" + f.stage + "' failed on image seq " + std::to_string(frame.seq) + ": " +
                            f.what);
  }
  d.accountEstimate(frame.stamp, out.estimate);
  if (d.callback) d.callback(out);
  return Status::Ok();
}

// Checks an image and counts it as accepted (or rejected).
Status detail::PipelineCore::acceptImage(Pipeline& pipeline, const ImageFrame& frame, std::uint64_t* missing_out,
                                         CameraHint* hint_out) {
  Pipeline::Impl& d = *pipeline.impl_;
  const auto reject = [&](Status s) {
    ++d.stats.images_rejected;
    return s;
  };
  if (frame.image.empty()) return reject(Status::InvalidArgument("image at t=" + std::to_string(frame.stamp) + " ns is empty"));
  if (frame.image.type() != CV_8UC1) {
    return reject(Status::InvalidArgument("image at t=" + std::to_string(frame.stamp) +
                                          " ns is not CV_8UC1 grayscale (type " +
                                          std::to_string(frame.image.type()) + "); convert with cv::cvtColor"));
  }
  if (frame.image.size() != d.image_size) {
    std::ostringstream os;
    os << "image at t=" << frame.stamp << " ns is " << frame.image.cols << 'x' << frame.image.rows
       << ", the camera is " << d.image_size.width << 'x' << d.image_size.height;
    return reject(Status::InvalidArgument(os.str()));
  }
  const bool stereo = d.stages.stereo_matcher != nullptr;
  if (stereo && frame.isStereo()) {
    const cv::Mat& right = frame.image_cam1;
    if (right.type() != CV_8UC1) {
      return reject(Status::InvalidArgument("image_cam1 at t=" + std::to_string(frame.stamp) +
                                            " ns is not CV_8UC1 grayscale (type " + std::to_string(right.type()) +
                                            "); convert with cv::cvtColor"));
    }
    if (right.size() != d.image_size_cam1) {
      std::ostringstream os;
      os << "image_cam1 at t=" << frame.stamp << " ns is " << right.cols << 'x' << right.rows << ", cam1 is "
         << d.image_size_cam1.width << 'x' << d.image_size_cam1.height;
      return reject(Status::InvalidArgument(os.str()));
    }
  }
  if (d.has_image && frame.stamp <= d.last_image_stamp) {
    std::ostringstream os;
    os << "image at t=" << frame.stamp << " ns is not after the previous one at t=" << d.last_image_stamp << " ns";
    return reject(Status::OutOfOrder(os.str()));
  }
  if (d.has_image && frame.seq <= d.last_seq) {
    std::ostringstream os;
    os << "image seq " << frame.seq << " is not after the previous one, " << d.last_seq;
    return reject(Status::OutOfOrder(os.str()));
  }
  const std::uint64_t missing = d.has_image ? frame.seq - d.last_seq - 1 : 0;
  const bool first_image = !d.has_image;
  const Timestamp prev_image_stamp = d.last_image_stamp;
  d.has_image = true;
  d.last_image_stamp = frame.stamp;
  d.last_seq = frame.seq;
  ++d.stats.images_accepted;
  d.stats.frames_missing += missing;
  if (stereo && !frame.isStereo()) ++d.stats.stereo_frames_mono;
  if (!stereo && frame.isStereo()) ++d.stats.images_cam1_ignored;
  *missing_out = missing;
  // The camera-motion hint of this frame, from what the caller's thread saw
  // since the previous image (the gyro, optionally the image motion).
  if (first_image || d.gyro_span_s < 0.5 * toSeconds(frame.stamp - prev_image_stamp)) d.gyro_span_s = 0.0;
  detail::CameraHint h = d.cameraMotionHint(frame);
  if (hint_out != nullptr) *hint_out = h;
  return Status::Ok();
}

void Pipeline::Impl::accountEstimate(Timestamp stamp, const estimation::EstimatorOutput& e) {
  if (has_estimate) {
    const double dt = toSeconds(stamp - last_estimate_stamp);
    switch (last_estimate_status) {
      case estimation::EstimatorStatus::kInitializing: stats.time_initializing_s += dt; break;
      case estimation::EstimatorStatus::kTracking: stats.time_tracking_s += dt; break;
      case estimation::EstimatorStatus::kLost: stats.time_lost_s += dt; break;
    }
  }
  has_estimate = true;
  last_estimate_stamp = stamp;
  last_estimate_status = e.status;
  switch (e.status) {
    case estimation::EstimatorStatus::kInitializing: ++stats.frames_initializing; break;
    case estimation::EstimatorStatus::kTracking: ++stats.frames_tracking; break;
    case estimation::EstimatorStatus::kLost: ++stats.frames_lost; break;
  }
  if (e.status == estimation::EstimatorStatus::kTracking && (!has_segment || e.segment != last_segment)) {
    ++stats.segments;
    has_segment = true;
    last_segment = e.segment;
  }
}

void Pipeline::Impl::integrateGyro(const ImuSample& sample) {
  if (gyro_has_last && has_image) {
    // Trapezoidal gyro rate over the sample interval. The gyro bias is not
    // removed: a typical 0.01 rad/s moves the hint by < 0.2 px a frame at
    // 20 Hz, and a diverged estimate must not corrupt it.
    const double dt = toSeconds(sample.stamp - gyro_last_stamp);
    const Eigen::Vector3d w = 0.5 * (last_gyro + sample.gyro);
    const double angle = w.norm() * dt;
    if (angle > 0.0) {
      q_body_prev_cur = (q_body_prev_cur * Eigen::Quaterniond(Eigen::AngleAxisd(angle, w.normalized()))).normalized();
    }
    gyro_span_s += dt;
  }
  last_gyro = sample.gyro;
  gyro_has_last = true;
  gyro_last_stamp = sample.stamp;
}

void detail::PipelineCore::integrateGyro(Pipeline& pipeline, const ImuSample& sample) {
  pipeline.impl_->integrateGyro(sample);
}

detail::CameraHint Pipeline::Impl::cameraMotionHint(const ImageFrame& frame) {
  // A gyro span of 0 means no usable gyro since the last image (first
  // image, or the IMU covered less than half the interval).
  detail::CameraHint h;
  const bool gyro = options.gyro_hint && options.hint_calibration_set && gyro_span_s > 0.0;
  if (gyro) {
    const Eigen::Matrix3d R_bc = options.T_body_cam.rotationMatrix();
    h.R_cam_prev_cam_cur = R_bc.transpose() * q_body_prev_cur.toRotationMatrix() * R_bc;
    h.has_rotation = true;
    h.H_cur_prev = tracking::rotationHomography(camera.fx, camera.fy, camera.cx, camera.cy, h.R_cam_prev_cam_cur);
    h.has_homography = true;
    h.source = "gyro";
    h.rotation_deg = Eigen::AngleAxisd(h.R_cam_prev_cam_cur).angle() * 180.0 / M_PI;
  }
  if (image_motion) {
    const auto start = Clock::now();
    Eigen::Matrix3d H_image;
    const bool ok = image_motion->update(frame.image, &H_image);
    h.image_motion_ms = msSince(start);
    if (!gyro && ok) {
      h.H_cur_prev = H_image;
      h.has_homography = true;
      h.source = "image";
    }
  }
  q_body_prev_cur.setIdentity();
  gyro_span_s = 0.0;
  return h;
}

PipelineOutput Pipeline::Impl::process(const ImageFrame& frame, std::uint64_t missing, const detail::CameraHint& hint) {
  const auto start = Clock::now();
  detail::PerceptionResult r = perceive(frame, missing, /*run_detector=*/true, hint);
  frontEnd(frame, r);
  estimate(frame, r);
  r.out.diagnostics.timings.total_ms = msSince(start);
  return std::move(r.out);
}

// D_t -> B^_t -> M_t. Without the detector (AsyncPipeline falling behind),
// the prompt tracker propagates its tracks with no detections.
detail::PerceptionResult Pipeline::Impl::perceive(const ImageFrame& frame, std::uint64_t missing, bool run_detector,
                                                  const detail::CameraHint& hint) {
  detail::PerceptionResult r;
  PipelineOutput& out = r.out;
  out.stamp = frame.stamp;
  out.seq = frame.seq;
  r.hint = hint;
  FrameDiagnostics& diag = out.diagnostics;
  StageTimings& t = diag.timings;
  diag.camera_motion = hint.source;
  diag.camera_rotation_deg = hint.rotation_deg;
  t.prompt_ms += hint.image_motion_ms;
  diag.stamp = frame.stamp;
  diag.seq = frame.seq;
  diag.frames_missing_before = missing;
  const cv::Size size = frame.image.size();

  // D_t
  if (run_detector) out.detections = timed("detector", &t.detect_ms, [&] { return stages.detector->detect(frame); });
  diag.detections = static_cast<int>(out.detections.size());

  // Track-to-Prompt: D_t -> B^_t, the prediction warped by the camera's motion
  out.prompts = timed("prompt_tracker", &t.prompt_ms, [&] {
    if (hint.has_homography) stages.prompt_tracker->setCameraMotion(hint.H_cur_prev);
    return stages.prompt_tracker->update(frame.stamp, size, out.detections);
  });
  Prompts& to_segment = r.to_segment;
  for (const Prompt& p : out.prompts) {
    if (p.status == TrackStatus::kCoasting) ++diag.prompts_coasting;
    if (p.status != TrackStatus::kTentative || options.segment_tentative_prompts) to_segment.push_back(p);
  }
  diag.prompts = static_cast<int>(out.prompts.size());
  diag.prompts_segmented = static_cast<int>(to_segment.size());

  // Prompt-to-Mask: B^_t -> M_t -> M_t^ref (Eq. 4-6)
  // Nothing to segment: skip the encoder and decoder altogether.
  std::vector<InstanceMask>& masks = r.masks;
  if (!to_segment.empty()) {
    if (!embedding || (run_detector && schedule.needsEncode(frame))) {
      embedding = timed("segmenter.encode", &t.encode_ms, [&] { return stages.segmenter->encode(frame); });
      schedule.markEncoded(frame);
      diag.encoder_ran = true;
    }
    masks = timed("segmenter.decode", &t.decode_ms, [&] { return stages.segmenter->decode(*embedding, to_segment); });
    diag.instance_masks = static_cast<int>(masks.size());
  }
  const cv::Mat raw_mask = timed("segmenter.union", &t.decode_ms, [&] { return unionMask(masks, size); });  // Eq. 4
  diag.mask_coverage_raw = maskCoverage(raw_mask);
  return r;
}

// M_t -> M_t^ref -> P_t^static.
void Pipeline::Impl::frontEnd(const ImageFrame& frame, detail::PerceptionResult& r) {
  PipelineOutput& out = r.out;
  FrameDiagnostics& diag = out.diagnostics;
  StageTimings& t = diag.timings;
  const cv::Size size = frame.image.size();
  const std::vector<InstanceMask>& masks = r.masks;
  const Prompts& to_segment = r.to_segment;
  out.dynamic_mask = timed("mask_refiner", &t.refine_ms,
                           [&] { return stages.mask_refiner->refineInstances(masks, to_segment, size); });
  if (out.dynamic_mask.size() != size || out.dynamic_mask.type() != CV_8UC1) {
    throw StageFailure{"mask_refiner", "returned a mask of another size or type"};
  }
  diag.mask_coverage_refined = maskCoverage(out.dynamic_mask);

  // Mask-to-Geometry: track, gate (Eq. 7), refill the budget.
  timed("feature_tracker", &t.track_features_ms, [&] {
    if (r.hint.has_rotation) stages.feature_tracker->setPredictedRotation(r.hint.R_cam_prev_cam_cur);
    diag.features_tracked = static_cast<int>(stages.feature_tracker->track(frame).size());
    const std::vector<FeatureId> dynamic = frontend::featuresInMask(stages.feature_tracker->features(), out.dynamic_mask);
    if (!dynamic.empty()) {
      std::size_t k = 0;  // featuresInMask keeps the tracker's order
      for (const Feature& f : stages.feature_tracker->features()) {
        if (k < dynamic.size() && f.id == dynamic[k]) {
          out.dropped_features.push_back(f);
          ++k;
        }
      }
    }
    stages.feature_tracker->remove(dynamic);
    diag.features_dropped_by_mask = static_cast<int>(dynamic.size());
  });
  timed("redistributor", &t.redistribute_ms, [&] {
    const std::size_t before = stages.feature_tracker->features().size();
    const auto proposals =
        stages.redistributor->propose(frame.image, out.dynamic_mask, stages.feature_tracker->features());
    stages.feature_tracker->add(proposals);
    diag.features_added = static_cast<int>(stages.feature_tracker->features().size() - before);
  });
  out.features = stages.feature_tracker->features();
  diag.features_total = static_cast<int>(out.features.size());
  // The right image of a stereo rig: cam1 of the gated features.
  if (stages.stereo_matcher && frame.isStereo()) {
    const frontend::StereoMatchStats st = timed("stereo_matcher", &t.stereo_ms, [&] {
      return stages.stereo_matcher->match(frame.image, frame.image_cam1, &out.features);
    });
    diag.stereo_matched = true;
    diag.features_stereo = st.matched;
  }
}

// Back-end: P_t^static -> x_t. Reads only the features frontEnd left in r.
void Pipeline::Impl::estimate(const ImageFrame& frame, detail::PerceptionResult& r) {
  PipelineOutput& out = r.out;
  FrameDiagnostics& diag = out.diagnostics;
  StageTimings& t = diag.timings;
  out.estimate = timed("estimator", &t.estimate_ms, [&] { return stages.estimator->addFrame(frame.stamp, out.features); });
  diag.estimator_status = toString(out.estimate.status);
  diag.estimator_segment = out.estimate.segment;
  diag.estimator_reason = out.estimate.reason;
  diag.estimator_message = out.estimate.message;
  const estimation::StateUncertainty& u = out.estimate.uncertainty;
  diag.has_uncertainty = u.valid;
  if (u.valid) {
    diag.position_std_m = u.position_std_m;
    diag.yaw_std_deg = u.yaw_std_rad * 180.0 / M_PI;
    diag.scale_std = u.scale_std;
    diag.observability = estimation::toString(u.observability);
  }
}

detail::PerceptionResult detail::PipelineCore::perceive(Pipeline& pipeline, const ImageFrame& frame,
                                                        std::uint64_t missing, bool run_detector,
                                                        const CameraHint& hint, Status* status) {
  try {
    return pipeline.impl_->perceive(frame, missing, run_detector, hint);
  } catch (const StageFailure& f) {
    *status = Status::Internal("stage '" + f.stage + "' failed on image seq " + std::to_string(frame.seq) + ": " + f.what);
    return {};
  }
}

namespace {

template <typename F>
Status stageStatus(const ImageFrame& frame, F&& step) {
  try {
    step();
  } catch (const StageFailure& f) {
    return Status::Internal("stage '" + f.stage + "' failed on image seq " + std::to_string(frame.seq) + ": " + f.what);
  }
  return Status::Ok();
}

}  // namespace

Status detail::PipelineCore::frontEnd(Pipeline& pipeline, const ImageFrame& frame, PerceptionResult& r) {
  return stageStatus(frame, [&] { pipeline.impl_->frontEnd(frame, r); });
}

Status detail::PipelineCore::estimate(Pipeline& pipeline, const ImageFrame& frame, PerceptionResult& r) {
  return stageStatus(frame, [&] { pipeline.impl_->estimate(frame, r); });
}

void detail::PipelineCore::account(Pipeline& pipeline, const PipelineOutput& out) {
  pipeline.impl_->accountEstimate(out.stamp, out.estimate);
}

PipelineStats& detail::PipelineCore::stats(Pipeline& pipeline) { return pipeline.impl_->stats; }

estimation::IEstimator& detail::PipelineCore::estimator(Pipeline& pipeline) { return *pipeline.impl_->stages.estimator; }

}  // namespace stagvio
