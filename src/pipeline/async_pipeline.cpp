#include "stagvio/pipeline/async_pipeline.hpp"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "internal/validation.hpp"
#include "pipeline/pipeline_core.hpp"

namespace stagvio {

Status AsyncPipelineOptions::validate() const {
  constexpr const char* kOwner = "AsyncPipelineOptions";
  STAGVIO_REQUIRE_FIELD(queue_capacity >= 1, kOwner, "queue_capacity", ">= 1 frame", queue_capacity);
  STAGVIO_REQUIRE_FIELD(detector_backlog >= 1, kOwner, "detector_backlog", ">= 1 frame", detector_backlog);
  return Status::Ok();
}

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// One accepted frame on its way through the three workers.
struct FrameJob {
  ImageFrame frame;
  std::uint64_t missing = 0;
  bool run_detector = true;
  detail::CameraHint hint;
  // Set by the perception worker, then the front-end worker (under the
  // mutex); a failed step leaves its status and the later steps skip it.
  bool perceived = false;
  bool fronted = false;
  Status status;
  double perception_ms = 0.0;
  double frontend_ms = 0.0;
  detail::PerceptionResult result;
};

// The estimator worker's input: IMU samples and frames in call order.
struct GeometryEvent {
  ImuSample imu;
  std::shared_ptr<FrameJob> job;  // null for an IMU or a wheel-speed sample
  bool is_wheel = false;          // a wheel-speed sample (`wheel`), not `imu`
  WheelSpeedSample wheel;
};

}  // namespace

struct AsyncPipeline::Impl {
  explicit Impl(Pipeline p, const AsyncPipelineOptions& o) : core(std::move(p)), opt(o) {}

  Pipeline core;  // the stages and the synchronous half-steps
  AsyncPipelineOptions opt;
  OutputCallback callback;

  mutable std::mutex m;  // guards everything below and core's counters
  std::condition_variable perception_cv;  // perception queue non-empty / quit
  std::condition_variable frontend_cv;    // front-end queue non-empty, a frame perceived / quit
  std::condition_variable geometry_cv;    // estimator queue non-empty, a frame through the front-end / quit
  std::condition_variable space_cv;       // a frame left the pipeline
  std::condition_variable idle_cv;        // nothing in flight
  std::deque<std::shared_ptr<FrameJob>> perception_queue;
  std::deque<std::shared_ptr<FrameJob>> frontend_queue;  // frames in seq order
  std::deque<GeometryEvent> geometry_queue;              // the estimator's: IMU and frames in call order
  int in_flight = 0;
  bool geometry_busy = false;
  bool stopped = false;  // no more input
  bool quit = false;     // workers end once their queues are empty
  bool has_imu = false;
  Timestamp last_imu_stamp = 0;
  bool has_wheel = false;
  Timestamp last_wheel_stamp = 0;
  std::uint64_t dropped_since_output = 0;  // added to the next frame's seq gap
  AsyncStats astats;
  Status last_error;

  std::thread perception_thread;
  std::thread frontend_thread;
  std::thread geometry_thread;

  void perceptionLoop();
  void frontendLoop();
  void geometryLoop();
  void fail(const Status& s) {
    if (last_error.ok()) last_error = s;
  }
  /// The calling thread is one of the workers: the output callback (or a
  /// stage) feeding or flushing the pipeline, which would wait for itself.
  bool onWorker() const {
    const std::thread::id id = std::this_thread::get_id();
    return id == perception_thread.get_id() || id == frontend_thread.get_id() || id == geometry_thread.get_id();
  }
  static Status reentered(const char* what) {
    return Status::FailedPrecondition(std::string("AsyncPipeline::") + what +
                                      " called from the output callback or a stage (a worker thread): it would "
                                      "wait for that worker; feed the pipeline from the caller's thread");
  }
};

AsyncPipeline::AsyncPipeline(const CameraOptions& camera, const PipelineOptions& options, PipelineStages stages,
                             const AsyncPipelineOptions& async)
    : AsyncPipeline(Pipeline(camera, options, std::move(stages)), async) {}

AsyncPipeline::AsyncPipeline(Pipeline pipeline, const AsyncPipelineOptions& async) {
  throwIfError(async.validate());
  impl_ = std::make_unique<Impl>(std::move(pipeline), async);
  impl_->perception_thread = std::thread([d = impl_.get()] { d->perceptionLoop(); });
  impl_->frontend_thread = std::thread([d = impl_.get()] { d->frontendLoop(); });
  impl_->geometry_thread = std::thread([d = impl_.get()] { d->geometryLoop(); });
}

AsyncPipeline::~AsyncPipeline() { stop(); }

void AsyncPipeline::setOutputCallback(OutputCallback callback) {
  std::lock_guard<std::mutex> lk(impl_->m);
  impl_->callback = std::move(callback);
}

Status AsyncPipeline::onImu(const ImuSample& sample) {
  Impl& d = *impl_;
  if (d.onWorker()) return Impl::reentered("onImu");
  std::lock_guard<std::mutex> lk(d.m);
  PipelineStats& stats = detail::PipelineCore::stats(d.core);
  if (d.stopped) return Status::FailedPrecondition("AsyncPipeline::onImu after stop()");
  if (Status s = checkImuSample(sample, d.has_imu, d.last_imu_stamp); !s.ok()) {
    ++stats.imu_rejected;
    return s;
  }
  d.has_imu = true;
  d.last_imu_stamp = sample.stamp;
  detail::PipelineCore::integrateGyro(d.core, sample);  // the camera-motion hint, on the caller's thread
  ++stats.imu_accepted;  // moved to imu_rejected if the estimator refuses it
  GeometryEvent ev;
  ev.imu = sample;
  d.geometry_queue.push_back(std::move(ev));
  d.geometry_cv.notify_all();
  return Status::Ok();
}

Status AsyncPipeline::onWheelSpeed(const WheelSpeedSample& sample) {
  Impl& d = *impl_;
  if (d.onWorker()) return Impl::reentered("onWheelSpeed");
  std::lock_guard<std::mutex> lk(d.m);
  PipelineStats& stats = detail::PipelineCore::stats(d.core);
  if (d.stopped) return Status::FailedPrecondition("AsyncPipeline::onWheelSpeed after stop()");
  if (Status s = checkWheelSpeedSample(sample, d.has_wheel, d.last_wheel_stamp); !s.ok()) {
    ++stats.wheel_speed_rejected;
    return s;
  }
  d.has_wheel = true;
  d.last_wheel_stamp = sample.stamp;
  ++stats.wheel_speed_accepted;  // moved to wheel_speed_rejected if the estimator refuses it
  GeometryEvent ev;
  ev.is_wheel = true;
  ev.wheel = sample;
  d.geometry_queue.push_back(ev);
  d.geometry_cv.notify_all();
  return Status::Ok();
}

Status AsyncPipeline::onImage(const ImageFrame& frame) {
  Impl& d = *impl_;
  if (d.onWorker()) return Impl::reentered("onImage");
  std::unique_lock<std::mutex> lk(d.m);
  if (d.stopped) return Status::FailedPrecondition("AsyncPipeline::onImage after stop()");
  std::uint64_t missing = 0;
  detail::CameraHint hint;
  if (Status s = detail::PipelineCore::acceptImage(d.core, frame, &missing, &hint); !s.ok()) return s;
  if (d.opt.realtime) {
    if (d.in_flight >= d.opt.queue_capacity) {
      ++d.astats.frames_dropped;
      d.dropped_since_output += missing + 1;
      return Status::Ok();
    }
  } else {
    d.space_cv.wait(lk, [&] { return d.in_flight < d.opt.queue_capacity; });
  }
  auto job = std::make_shared<FrameJob>();
  // A mono pipeline does not use a right image (acceptImage counted it).
  job->frame = {frame.stamp, frame.seq, frame.image.clone(),
                d.core.stereoMatcher() != nullptr ? frame.image_cam1.clone() : cv::Mat()};
  job->missing = missing + d.dropped_since_output;
  job->hint = hint;
  d.dropped_since_output = 0;
  job->run_detector = !(d.opt.realtime && static_cast<int>(d.perception_queue.size()) >= d.opt.detector_backlog);
  if (!job->run_detector) ++d.astats.detector_skipped;
  d.perception_queue.push_back(job);
  d.frontend_queue.push_back(job);
  GeometryEvent ev;
  ev.job = job;
  d.geometry_queue.push_back(std::move(ev));
  ++d.in_flight;
  if (d.in_flight > d.astats.max_in_flight) d.astats.max_in_flight = d.in_flight;
  d.perception_cv.notify_all();
  d.geometry_cv.notify_all();
  return Status::Ok();
}

void AsyncPipeline::Impl::perceptionLoop() {
  std::unique_lock<std::mutex> lk(m);
  for (;;) {
    perception_cv.wait(lk, [&] { return quit || !perception_queue.empty(); });
    if (perception_queue.empty()) return;  // quit and drained
    std::shared_ptr<FrameJob> job = perception_queue.front();
    perception_queue.pop_front();
    lk.unlock();
    const auto start = Clock::now();
    Status status;
    detail::PerceptionResult r = detail::PipelineCore::perceive(core, job->frame, job->missing, job->run_detector, job->hint, &status);
    const double ms = msSince(start);
    lk.lock();
    job->result = std::move(r);
    job->status = status;
    job->perception_ms = ms;
    job->perceived = true;
    astats.perception_busy_ms += ms;
    frontend_cv.notify_all();
  }
}

void AsyncPipeline::Impl::frontendLoop() {
  std::unique_lock<std::mutex> lk(m);
  for (;;) {
    frontend_cv.wait(lk, [&] { return quit || !frontend_queue.empty(); });
    if (frontend_queue.empty()) return;  // quit and drained
    std::shared_ptr<FrameJob> job = frontend_queue.front();
    frontend_queue.pop_front();
    frontend_cv.wait(lk, [&] { return job->perceived; });
    if (job->status.ok()) {
      lk.unlock();
      const auto start = Clock::now();
      const Status s = detail::PipelineCore::frontEnd(core, job->frame, job->result);
      const double ms = msSince(start);
      lk.lock();
      job->status = s;
      job->frontend_ms = ms;
      astats.frontend_busy_ms += ms;
      astats.geometry_busy_ms += ms;
    }
    job->fronted = true;
    geometry_cv.notify_all();
  }
}

void AsyncPipeline::Impl::geometryLoop() {
  std::unique_lock<std::mutex> lk(m);
  for (;;) {
    geometry_cv.wait(lk, [&] { return quit || !geometry_queue.empty(); });
    if (geometry_queue.empty()) return;  // quit and drained
    GeometryEvent ev = std::move(geometry_queue.front());
    geometry_queue.pop_front();
    geometry_busy = true;
    PipelineStats& stats = detail::PipelineCore::stats(core);
    if (ev.is_wheel) {
      lk.unlock();
      const Status s = detail::PipelineCore::estimator(core).addWheelSpeed(ev.wheel);
      lk.lock();
      if (!s.ok()) {
        --stats.wheel_speed_accepted;
        ++stats.wheel_speed_rejected;
      }
    } else if (!ev.job) {
      lk.unlock();
      const Status s = detail::PipelineCore::estimator(core).addImu(ev.imu);
      lk.lock();
      if (!s.ok()) {
        --stats.imu_accepted;
        ++stats.imu_rejected;
      }
    } else {
      FrameJob& job = *ev.job;
      geometry_cv.wait(lk, [&] { return job.fronted; });
      if (!job.status.ok()) {
        ++stats.images_failed;
        fail(job.status);
      } else {
        lk.unlock();
        const auto start = Clock::now();
        const Status s = detail::PipelineCore::estimate(core, job.frame, job.result);
        const double ms = msSince(start);
        lk.lock();
        astats.estimator_busy_ms += ms;
        astats.geometry_busy_ms += ms;
        if (!s.ok()) {
          ++stats.images_failed;
          fail(s);
        } else {
          PipelineOutput& out = job.result.out;
          // Work time, without queueing.
          out.diagnostics.timings.total_ms = job.perception_ms + job.frontend_ms + ms;
          detail::PipelineCore::account(core, out);
          if (callback) {
            lk.unlock();
            try {
              callback(out);
            } catch (const std::exception& e) {
              lk.lock();
              fail(Status::Internal(std::string("output callback threw: ") + e.what()));
              lk.unlock();
            }
            lk.lock();
          }
        }
      }
      --in_flight;
      space_cv.notify_all();
    }
    geometry_busy = false;
    idle_cv.notify_all();
  }
}

void AsyncPipeline::flush() {
  Impl& d = *impl_;
  std::unique_lock<std::mutex> lk(d.m);
  if (d.onWorker()) {
    d.fail(Impl::reentered("flush"));
    return;
  }
  d.idle_cv.wait(lk, [&] { return d.in_flight == 0 && d.geometry_queue.empty() && !d.geometry_busy; });
}

void AsyncPipeline::stop() {
  Impl& d = *impl_;
  {
    std::lock_guard<std::mutex> lk(d.m);
    if (d.onWorker()) {
      d.fail(Impl::reentered("stop"));
      return;
    }
    if (d.quit) return;
    d.stopped = true;
  }
  flush();
  {
    std::lock_guard<std::mutex> lk(d.m);
    d.quit = true;
  }
  d.perception_cv.notify_all();
  d.frontend_cv.notify_all();
  d.geometry_cv.notify_all();
  d.perception_thread.join();
  d.frontend_thread.join();
  d.geometry_thread.join();
}

PipelineStats AsyncPipeline::stats() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return detail::PipelineCore::stats(impl_->core);
}

AsyncStats AsyncPipeline::asyncStats() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->astats;
}

Status AsyncPipeline::lastError() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->last_error;
}

const PipelineOptions& AsyncPipeline::options() const { return impl_->core.options(); }
const Pipeline& AsyncPipeline::pipeline() const { return impl_->core; }
estimation::IEstimator& AsyncPipeline::estimator() { return impl_->core.estimator(); }
const estimation::IEstimator& AsyncPipeline::estimator() const { return impl_->core.estimator(); }

Status AsyncPipeline::finish() {
  stop();
  return lastError();
}

}  // namespace stagvio
