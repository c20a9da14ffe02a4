// AsyncPipeline: same outputs as Pipeline when blocking, IMU/frame order,
// the front-end running ahead of the estimator, callback order, shutdown, the realtime drop/skip policy and worker
// failures. These are the threaded tests scripts/test.sh runs under TSan
// (stagvio_threaded_tests), so they stay small.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <string>
#include <vector>

#include "stagvio/pipeline/async_pipeline.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "support/test_util.hpp"

namespace stagvio {
namespace {

constexpr int kW = 256, kH = 192;
constexpr Timestamp kFrameNs = 50'000'000;
constexpr Timestamp kImuNs = 5'000'000;

Config asyncTestConfig() {
  Config c;
  c.camera.image_width = kW;
  c.camera.image_height = kH;
  c.camera.fx = c.camera.fy = 180.0;
  c.camera.cx = kW / 2.0;
  c.camera.cy = kH / 2.0;
  c.estimator_type = "strapdown";  // an estimate on every frame, cheap under TSan
  c.strapdown_estimator.alignment_samples = 10;
  c.pipeline.encoder.interval = 1;
  return c;
}

// A box sliding right; on frame `gate_seq` waits for `gate` before answering.
class SlidingDetector final : public detection::IDetector {
 public:
  SlidingDetector() = default;
  SlidingDetector(std::shared_future<void> gate, std::uint64_t gate_seq) : gate_(std::move(gate)), gate_seq_(gate_seq) {}
  Detections detect(const ImageFrame& frame) override {
    if (gate_.valid() && frame.seq == gate_seq_) {
      entered.set_value();
      gate_.wait();
    }
    std::lock_guard<std::mutex> lk(m);
    seqs.push_back(frame.seq);
    return {{Box{60.0 + 3.0 * static_cast<double>(frame.seq), 70.0, 60.0, 70.0}, 0.9f, 0}};
  }
  std::string name() const override { return "sliding"; }
  std::mutex m;
  std::vector<std::uint64_t> seqs;
  std::promise<void> entered;  // set when the detector starts on frame gate_seq

 private:
  std::shared_future<void> gate_;
  std::uint64_t gate_seq_ = 0;
};

class ThrowingDetector final : public detection::IDetector {
 public:
  Detections detect(const ImageFrame& f) override {
    if (f.seq == 2) throw std::runtime_error("model exploded");
    return {};
  }
  std::string name() const override { return "throwing"; }
};

// Records the order in which the estimator sees IMU samples and frames.
class RecordingEstimator final : public estimation::IEstimator {
 public:
  explicit RecordingEstimator(std::vector<std::string>* log) : log_(log) {}
  Status addImu(const ImuSample& s) override {
    log_->push_back("imu " + std::to_string(s.stamp));
    return Status::Ok();
  }
  estimation::EstimatorOutput addFrame(Timestamp stamp, const Features& f) override {
    log_->push_back("frame " + std::to_string(stamp) + " n=" + std::to_string(f.size()));
    return {};
  }
  Status addWheelSpeed(const WheelSpeedSample& s) override {
    log_->push_back("wheel " + std::to_string(s.stamp));
    return Status::Ok();
  }
  void reset() override {}
  std::string name() const override { return "recording"; }

 private:
  std::vector<std::string>* log_;
};

// Blocks in addFrame of its first frame until `gate` is released.
class GatedEstimator final : public estimation::IEstimator {
 public:
  explicit GatedEstimator(std::shared_future<void> gate) : gate_(std::move(gate)) {}
  Status addImu(const ImuSample&) override { return Status::Ok(); }
  estimation::EstimatorOutput addFrame(Timestamp, const Features&) override {
    if (frames_++ == 0) {
      entered.set_value();
      gate_.wait();
    }
    return {};
  }
  void reset() override {}
  std::string name() const override { return "gated"; }
  std::promise<void> entered;

 private:
  std::shared_future<void> gate_;
  int frames_ = 0;
};

// Counts the frames the front-end worker has refined (the front-end's first stage).
class CountingRefiner final : public refinement::IMaskRefiner {
 public:
  cv::Mat refine(const cv::Mat& mask) override {
    std::lock_guard<std::mutex> lk(m);
    ++calls;
    cv_.notify_all();
    return mask.clone();
  }
  std::string name() const override { return "counting"; }
  // True once `n` frames were refined, false after `timeout`.
  bool waitFor(int n, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lk(m);
    return cv_.wait_for(lk, timeout, [&] { return calls >= n; });
  }
  std::mutex m;
  int calls = 0;

 private:
  std::condition_variable cv_;
};

ImageFrame frameAt(int i, const cv::Mat& bg) {
  return {1'000'000'000LL + i * kFrameNs, static_cast<std::uint64_t>(i), test::shifted(bg, 2 * i, i % 3)};
}
ImuSample imuAt(Timestamp t) { return {t, Eigen::Vector3d(0.1, 0, 9.81), Eigen::Vector3d(0, 0.01, 0)}; }

// Feeds IMU up to each frame, then the frame, to either pipeline type.
template <typename P>
void feed(P& p, int frames, const cv::Mat& bg) {
  Timestamp imu_t = 900'000'000;
  for (int i = 0; i < frames; ++i) {
    const ImageFrame f = frameAt(i, bg);
    for (; imu_t <= f.stamp; imu_t += kImuNs) ASSERT_TRUE(p.onImu(imuAt(imu_t)).ok());
    ASSERT_TRUE(p.onImage(f).ok());
  }
}

PipelineStages stagesWith(std::unique_ptr<detection::IDetector> det) {
  PipelineStages s = makeStages(asyncTestConfig());
  s.detector = std::move(det);
  return s;
}

TEST(AsyncPipeline, BlockingModeGivesTheSameOutputsAsPipelineInOrder) {
  const cv::Mat bg = test::texturedImage({kW, kH}, 7);
  constexpr int kFrames = 12;
  std::vector<PipelineOutput> sync_out, async_out;
  {
    Pipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::make_unique<SlidingDetector>()));
    p.setOutputCallback([&](const PipelineOutput& o) { sync_out.push_back(o); });
    feed(p, kFrames, bg);
  }
  {
    AsyncPipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::make_unique<SlidingDetector>()),
                    AsyncPipelineOptions{2, false, 1});
    p.setOutputCallback([&](const PipelineOutput& o) { async_out.push_back(o); });
    feed(p, kFrames, bg);
    p.flush();
    EXPECT_EQ(p.stats().images_accepted, static_cast<std::uint64_t>(kFrames));
    EXPECT_EQ(p.asyncStats().detector_skipped, 0u);
  }
  ASSERT_EQ(sync_out.size(), static_cast<std::size_t>(kFrames));
  ASSERT_EQ(async_out.size(), sync_out.size());
  for (std::size_t i = 0; i < sync_out.size(); ++i) {
    const PipelineOutput& a = async_out[i];
    const PipelineOutput& s = sync_out[i];
    EXPECT_EQ(a.seq, i);
    EXPECT_EQ(a.prompts.size(), s.prompts.size());
    EXPECT_EQ(cv::countNonZero(a.dynamic_mask != s.dynamic_mask), 0) << "frame " << i;
    ASSERT_EQ(a.features.size(), s.features.size()) << "frame " << i;
    for (std::size_t k = 0; k < a.features.size(); ++k) {
      EXPECT_EQ(a.features[k].id, s.features[k].id);
      EXPECT_EQ(a.features[k].pixel.x(), s.features[k].pixel.x());
      EXPECT_EQ(a.features[k].pixel.y(), s.features[k].pixel.y());
    }
    EXPECT_EQ(a.estimate.status, s.estimate.status);
    EXPECT_TRUE(a.estimate.state.T_world_body.translation() == s.estimate.state.T_world_body.translation());
  }
}

TEST(AsyncPipeline, EstimatorSeesImuAndFramesInCallOrder) {
  const cv::Mat bg = test::texturedImage({kW, kH}, 9);
  std::vector<std::string> sync_log, async_log;
  {
    PipelineStages s = stagesWith(std::make_unique<SlidingDetector>());
    s.estimator = std::make_unique<RecordingEstimator>(&sync_log);
    Pipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, std::move(s));
    feed(p, 6, bg);
  }
  {
    PipelineStages s = stagesWith(std::make_unique<SlidingDetector>());
    s.estimator = std::make_unique<RecordingEstimator>(&async_log);  // written by the estimator worker only
    AsyncPipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, std::move(s));
    feed(p, 6, bg);
  }  // the destructor processes everything queued
  ASSERT_FALSE(sync_log.empty());
  EXPECT_EQ(async_log, sync_log);
}

// Frames with IMU at 200 Hz and wheel speeds at 50 Hz, interleaved in time.
template <typename P>
void feedWithWheels(P& p, int frames, const cv::Mat& bg) {
  Timestamp t = 900'000'000;
  for (int i = 0; i < frames; ++i) {
    const ImageFrame f = frameAt(i, bg);
    for (; t <= f.stamp; t += kImuNs) {
      ASSERT_TRUE(p.onImu(imuAt(t)).ok());
      if (t % (4 * kImuNs) == 0) {
        ASSERT_TRUE(p.onWheelSpeed({t, 2.0}).ok());
      }
    }
    ASSERT_TRUE(p.onImage(f).ok());
  }
}

TEST(AsyncPipeline, WheelSpeedsReachTheEstimatorInCallOrderAndRefusalsAreCounted) {
  const cv::Mat bg = test::texturedImage({kW, kH}, 10);
  std::vector<std::string> sync_log, async_log;
  {
    PipelineStages s = stagesWith(std::make_unique<SlidingDetector>());
    s.estimator = std::make_unique<RecordingEstimator>(&sync_log);
    Pipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, std::move(s));
    feedWithWheels(p, 4, bg);
  }
  {
    PipelineStages s = stagesWith(std::make_unique<SlidingDetector>());
    s.estimator = std::make_unique<RecordingEstimator>(&async_log);
    AsyncPipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, std::move(s));
    feedWithWheels(p, 4, bg);
    EXPECT_EQ(p.onWheelSpeed({1, 2.0}).code(), StatusCode::kOutOfOrder);  // checked on the caller
    EXPECT_EQ(p.onWheelSpeed({2'000'000'000, -1.0}).code(), StatusCode::kInvalidArgument);
    p.flush();
    EXPECT_EQ(p.stats().wheel_speed_rejected, 2u);
  }
  int wheels = 0;
  for (const std::string& e : sync_log) wheels += e.rfind("wheel ", 0) == 0;
  EXPECT_GT(wheels, 5);
  EXPECT_EQ(async_log, sync_log);
  // The strapdown estimator does not use wheel speeds: every sample is
  // refused on the worker and counted, none dropped silently.
  AsyncPipeline q(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::make_unique<SlidingDetector>()));
  feedWithWheels(q, 2, bg);
  q.flush();
  EXPECT_EQ(q.stats().wheel_speed_accepted, 0u);
  EXPECT_GT(q.stats().wheel_speed_rejected, 0u);
}

TEST(AsyncPipeline, TheFrontEndRunsAheadOfABusyEstimator) {
  // The estimator is stuck in frame 0: frames 1-3 still go through the
  // front-end (queue_capacity 4 lets them in), and every output follows
  // once the estimator is released, in order.
  const cv::Mat bg = test::texturedImage({kW, kH}, 13);
  std::promise<void> release;
  PipelineStages s = stagesWith(std::make_unique<SlidingDetector>());
  auto est = std::make_unique<GatedEstimator>(release.get_future().share());
  GatedEstimator* estimator = est.get();
  s.estimator = std::move(est);
  auto ref = std::make_unique<CountingRefiner>();
  CountingRefiner* refiner = ref.get();
  s.mask_refiner = std::move(ref);
  std::vector<std::uint64_t> seqs;
  AsyncPipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, std::move(s), AsyncPipelineOptions{4, false, 1});
  p.setOutputCallback([&](const PipelineOutput& o) { seqs.push_back(o.seq); });
  feed(p, 4, bg);
  estimator->entered.get_future().wait();
  EXPECT_TRUE(refiner->waitFor(4, std::chrono::seconds(20))) << "front-end blocked behind the estimator";
  EXPECT_TRUE(seqs.empty());  // read before release: the callback waits for the estimator
  release.set_value();
  p.flush();
  EXPECT_EQ(seqs, (std::vector<std::uint64_t>{0, 1, 2, 3}));
}

TEST(AsyncPipeline, StopProcessesQueuedFramesThenRejectsInput) {
  const cv::Mat bg = test::texturedImage({kW, kH}, 3);
  std::vector<std::uint64_t> seqs;
  AsyncPipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::make_unique<SlidingDetector>()));
  p.setOutputCallback([&](const PipelineOutput& o) { seqs.push_back(o.seq); });
  feed(p, 5, bg);
  p.stop();
  EXPECT_EQ(seqs, (std::vector<std::uint64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(p.onImage(frameAt(5, bg)).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(p.onImu(imuAt(2'000'000'000)).code(), StatusCode::kFailedPrecondition);
  p.stop();  // idempotent
  // Checks run on the caller: an out-of-order frame is rejected at once.
  AsyncPipeline q(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::make_unique<SlidingDetector>()));
  ASSERT_TRUE(q.onImage(frameAt(3, bg)).ok());
  EXPECT_EQ(q.onImage(frameAt(2, bg)).code(), StatusCode::kOutOfOrder);
  EXPECT_EQ(q.stats().images_rejected, 1u);
}

TEST(AsyncPipeline, FeedingOrStoppingFromTheOutputCallbackIsAnErrorNotADeadlock) {
  const cv::Mat bg = test::texturedImage({kW, kH}, 3);
  AsyncPipelineOptions o;
  o.queue_capacity = 2;
  AsyncPipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::make_unique<SlidingDetector>()), o);
  std::vector<Status> inner;  // written on the geometry worker, read after stop()
  std::vector<std::uint64_t> seqs;
  p.setOutputCallback([&](const PipelineOutput& out) {
    seqs.push_back(out.seq);
    inner.push_back(p.onImage(frameAt(static_cast<int>(out.seq) + 100, bg)));
    inner.push_back(p.onImu(imuAt(5'000'000'000)));
    p.flush();
  });
  feed(p, 4, bg);  // more frames than the queue holds: a deadlock would hang here
  const Status finished = p.finish();
  EXPECT_EQ(seqs, (std::vector<std::uint64_t>{0, 1, 2, 3}));
  ASSERT_EQ(inner.size(), 8u);
  for (const Status& s : inner) {
    EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(s.message().find("called from the output callback"), std::string::npos) << s.message();
  }
  EXPECT_EQ(finished.code(), StatusCode::kFailedPrecondition);  // the callback's flush
  EXPECT_NE(finished.message().find("AsyncPipeline::flush"), std::string::npos) << finished.message();
}

TEST(AsyncPipeline, RealtimeSkipsTheDetectorThenDropsWhenTheDetectorFallsBehind) {
  const cv::Mat bg = test::texturedImage({kW, kH}, 5);
  std::promise<void> release;
  auto det = std::make_unique<SlidingDetector>(release.get_future().share(), 5);
  SlidingDetector* detector = det.get();
  std::vector<PipelineOutput> outs;
  AsyncPipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::move(det)), AsyncPipelineOptions{4, true, 1});
  p.setOutputCallback([&](const PipelineOutput& o) { outs.push_back(o); });
  // Frames 0-4 one at a time: the detector keeps up, the track is confirmed.
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(p.onImage(frameAt(i, bg)).ok());
    p.flush();
  }
  // Frame 5 blocks the detector; frame 6 waits for it; frames 7, 8 find one
  // frame waiting (detector_backlog = 1) and skip the detector; frames 9-14
  // find 4 in flight (queue_capacity) and are dropped. None of this blocks.
  ASSERT_TRUE(p.onImage(frameAt(5, bg)).ok());
  detector->entered.get_future().wait();  // frame 5 has left the queue
  for (int i = 6; i < 15; ++i) ASSERT_TRUE(p.onImage(frameAt(i, bg)).ok());
  release.set_value();
  p.flush();
  const AsyncStats a = p.asyncStats();
  EXPECT_EQ(a.detector_skipped, 2u);
  EXPECT_EQ(a.frames_dropped, 6u);
  EXPECT_EQ(a.max_in_flight, 4);
  ASSERT_EQ(outs.size(), 9u);
  for (std::size_t i = 0; i < outs.size(); ++i) EXPECT_EQ(outs[i].seq, i);
  EXPECT_EQ(outs[7].detections.size(), 0u);  // skipped: no detector call...
  ASSERT_GT(outs[6].prompts.size(), 0u);
  EXPECT_EQ(outs[7].prompts.size(), outs[6].prompts.size());  // ...the tracker's prompts carried on
  EXPECT_GT(cv::countNonZero(outs[7].dynamic_mask), 0);
  {
    std::lock_guard<std::mutex> lk(detector->m);
    EXPECT_EQ(detector->seqs, (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5, 6}));
  }
  // After the backlog, frames flow again and the gap is reported.
  ASSERT_TRUE(p.onImage(frameAt(17, bg)).ok());
  p.flush();
  ASSERT_EQ(outs.size(), 10u);
  EXPECT_EQ(outs[9].diagnostics.frames_missing_before, 8u);  // 9-14 dropped, 15, 16 never sent
}

TEST(AsyncPipeline, AStageFailureOnAWorkerIsCountedAndNamed) {
  const cv::Mat bg = test::texturedImage({kW, kH}, 11);
  int outputs = 0;
  AsyncPipeline p(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::make_unique<ThrowingDetector>()));
  p.setOutputCallback([&](const PipelineOutput&) { ++outputs; });
  feed(p, 5, bg);
  p.flush();
  EXPECT_EQ(outputs, 4);
  EXPECT_EQ(p.stats().images_failed, 1u);
  EXPECT_EQ(p.lastError().code(), StatusCode::kInternal);
  EXPECT_NE(p.lastError().message().find("stage 'detector' failed on image seq 2"), std::string::npos);
}

TEST(AsyncPipeline, InvalidOptionsNameTheField) {
  AsyncPipelineOptions o;
  o.queue_capacity = 0;
  EXPECT_NE(o.validate().message().find("queue_capacity"), std::string::npos);
  EXPECT_THROW(AsyncPipeline(asyncTestConfig().camera, asyncTestConfig().pipeline, stagesWith(std::make_unique<SlidingDetector>()), o),
               InvalidArgumentError);
}

}  // namespace
}  // namespace stagvio
