#include <algorithm>
#include <gtest/gtest.h>

#include "stagvio/estimation/sliding_window_estimator.hpp"

#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "support/test_util.hpp"

namespace stagvio {
namespace {

constexpr int kW = 320, kH = 240;
constexpr Timestamp kFrameNs = 50'000'000;

Config smallConfig() {
  Config c;
  c.camera.image_width = kW;
  c.camera.image_height = kH;
  c.camera.fx = c.camera.fy = 200.0;
  c.camera.cx = kW / 2.0;
  c.camera.cy = kH / 2.0;
  // The images pan over a resting IMU: composition tests need an estimate,
  // not visual-inertial consistency, so the IMU-only estimator.
  c.estimator_type = "strapdown";
  c.strapdown_estimator.alignment_samples = 20;
  // Exact box masks on every frame keep the expectations below exact; the
  // paper's defaults (morphological refiner, K = 2) are tested separately.
  c.mask_refiner_type = "identity";
  c.pipeline.encoder.interval = 1;
  c.prompt_tracker_type = "passthrough";  // prompts from the first frame on
  c.redistributor_type = "vins";
  return c;
}

// Reports a fixed box moving right by 4 px per call.
class ScriptedDetector final : public detection::IDetector {
 public:
  Detections detect(const ImageFrame& frame) override {
    ++calls;
    return {{Box{80.0 + 4.0 * static_cast<double>(frame.seq), 120.0, 100.0, 120.0}, 0.9f, 0}};
  }
  std::string name() const override { return "scripted"; }
  int calls = 0;
};

class ThrowingDetector final : public detection::IDetector {
 public:
  Detections detect(const ImageFrame&) override { throw std::runtime_error("model exploded"); }
  std::string name() const override { return "throwing"; }
};

ImageFrame frame(int i, const cv::Mat& img) { return {1'000'000'000LL + i * kFrameNs, static_cast<std::uint64_t>(i), img}; }

ImuSample restingImu(Timestamp t) { return {t, Eigen::Vector3d(0, 0, 9.81007), Eigen::Vector3d::Zero()}; }

struct Fixture : public ::testing::Test {
  void build(std::unique_ptr<detection::IDetector> det = std::make_unique<ScriptedDetector>()) {
    Config c = smallConfig();
    PipelineStages s = makeStages(c);
    s.detector = std::move(det);
    pipeline = std::make_unique<Pipeline>(c.camera, c.pipeline, std::move(s));
    pipeline->setOutputCallback([this](const PipelineOutput& o) { outputs.push_back(o); });
  }
  void feedImuUntil(Timestamp t) {
    for (; imu_t <= t; imu_t += 5'000'000) ASSERT_TRUE(pipeline->onImu(restingImu(imu_t)).ok());
  }
  std::unique_ptr<Pipeline> pipeline;
  std::vector<PipelineOutput> outputs;
  Timestamp imu_t = 800'000'000;
};

TEST_F(Fixture, RunsEveryStageAndNoOutputFeatureLiesInTheDynamicMask) {
  build();
  const cv::Mat bg = test::texturedImage({kW, kH}, 31);
  for (int i = 0; i < 8; ++i) {
    feedImuUntil(frame(i, bg).stamp);
    ASSERT_TRUE(pipeline->onImage(frame(i, test::shifted(bg, i, 0))).ok());
  }
  ASSERT_EQ(outputs.size(), 8u);
  for (const PipelineOutput& o : outputs) {
    const FrameDiagnostics& d = o.diagnostics;
    EXPECT_EQ(d.detections, 1);
    EXPECT_EQ(d.prompts_segmented, 1);
    EXPECT_EQ(d.instance_masks, 1);
    EXPECT_TRUE(d.encoder_ran);
    EXPECT_NEAR(d.mask_coverage_refined, 100.0 * 120.0 / (kW * kH), 0.01);
    EXPECT_EQ(d.features_total, static_cast<int>(o.features.size()));
    EXPECT_LE(d.features_total, 150);
    EXPECT_GT(d.features_total, 30);  // 320x240 at min_dist 30 holds about 50
    for (const Feature& f : o.features) EXPECT_FALSE(isDynamic(o.dynamic_mask, f.pixel.x(), f.pixel.y()));
    EXPECT_GE(d.timings.total_ms, d.timings.track_features_ms);
  }
  // The box moves over static features: some get dropped by Eq. 7.
  int dropped = 0;
  for (const PipelineOutput& o : outputs) dropped += o.diagnostics.features_dropped_by_mask;
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(outputs.back().estimate.status, estimation::EstimatorStatus::kTracking);
  EXPECT_EQ(pipeline->stats().images_accepted, 8u);
}

TEST_F(Fixture, RejectsBadImuWithoutChangingState) {
  build();
  ASSERT_TRUE(pipeline->onImu(restingImu(1000)).ok());
  EXPECT_EQ(pipeline->onImu(restingImu(1000)).code(), StatusCode::kOutOfOrder);
  EXPECT_EQ(pipeline->onImu(restingImu(500)).code(), StatusCode::kOutOfOrder);
  ImuSample nan = restingImu(2000);
  nan.accel.z() = std::nan("");
  EXPECT_EQ(pipeline->onImu(nan).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(pipeline->onImu(restingImu(2000)).ok());  // the NaN did not advance time
  EXPECT_EQ(pipeline->stats().imu_accepted, 2u);
  EXPECT_EQ(pipeline->stats().imu_rejected, 3u);
}

TEST_F(Fixture, WheelSpeedsReachAnEstimatorThatUsesThemAndAreCountedOtherwise) {
  build();  // the strapdown estimator: no wheel speeds
  Status s = pipeline->onWheelSpeed({1000, 2.0});
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("strapdown"), std::string::npos) << s.message();
  EXPECT_EQ(pipeline->stats().wheel_speed_rejected, 1u);
  EXPECT_EQ(pipeline->stats().wheel_speed_accepted, 0u);

  Config c = smallConfig();
  PipelineStages st = makeStages(c);
  st.estimator = std::make_unique<estimation::SlidingWindowEstimator>(estimation::SlidingWindowEstimatorOptions{},
                                                                      ImuNoiseOptions{}, Pose3());
  Pipeline p(c.camera, c.pipeline, std::move(st));
  EXPECT_TRUE(p.onWheelSpeed({1000, 2.0}).ok());
  EXPECT_EQ(p.onWheelSpeed({1000, 2.0}).code(), StatusCode::kOutOfOrder);
  EXPECT_EQ(p.onWheelSpeed({2000, std::nan("")}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(p.onWheelSpeed({2000, -1.0}).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(p.onWheelSpeed({2000, 2.5}).ok());  // the bad ones did not advance time
  EXPECT_EQ(p.stats().wheel_speed_accepted, 2u);
  EXPECT_EQ(p.stats().wheel_speed_rejected, 3u);
}

TEST_F(Fixture, RejectsBadImagesWithClearMessages) {
  build();
  const cv::Mat bg = test::texturedImage({kW, kH});
  Status s = pipeline->onImage(frame(0, cv::Mat()));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("empty"), std::string::npos);
  s = pipeline->onImage(frame(0, cv::Mat::zeros(100, 100, CV_8UC1)));
  EXPECT_NE(s.message().find("100x100"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("320x240"), std::string::npos) << s.message();
  cv::Mat color;
  cv::cvtColor(bg, color, cv::COLOR_GRAY2BGR);
  s = pipeline->onImage(frame(0, color));
  EXPECT_NE(s.message().find("CV_8UC1"), std::string::npos);
  ASSERT_TRUE(pipeline->onImage(frame(5, bg)).ok());
  EXPECT_EQ(pipeline->onImage(frame(5, bg)).code(), StatusCode::kOutOfOrder);
  EXPECT_EQ(pipeline->onImage(frame(3, bg)).code(), StatusCode::kOutOfOrder);
  EXPECT_EQ(pipeline->stats().images_rejected, 5u);
  EXPECT_EQ(outputs.size(), 1u);
}

TEST_F(Fixture, ReportsMissingFramesAndKeepsGoing) {
  build();
  const cv::Mat bg = test::texturedImage({kW, kH});
  ASSERT_TRUE(pipeline->onImage(frame(0, bg)).ok());
  ASSERT_TRUE(pipeline->onImage(frame(4, bg)).ok());
  EXPECT_EQ(outputs.back().diagnostics.frames_missing_before, 3u);
  EXPECT_EQ(pipeline->stats().frames_missing, 3u);
}

TEST_F(Fixture, FeedingFromTheOutputCallbackIsAnErrorAndTheRunGoesOn) {
  build();
  const cv::Mat bg = test::texturedImage({kW, kH});
  std::vector<Status> inner;
  pipeline->setOutputCallback([&](const PipelineOutput& o) {
    outputs.push_back(o);
    inner.push_back(pipeline->onImage(frame(static_cast<int>(o.seq) + 10, bg)));
    inner.push_back(pipeline->onImu(restingImu(imu_t + 1)));
  });
  feedImuUntil(1'000'000'000LL);
  ASSERT_TRUE(pipeline->onImage(frame(0, bg)).ok());
  ASSERT_EQ(inner.size(), 2u);
  for (const Status& s : inner) {
    EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(s.message().find("another input call is under way"), std::string::npos) << s.message();
  }
  // Nothing of the refused calls was taken; the next outer calls are.
  EXPECT_EQ(pipeline->stats().images_accepted, 1u);
  feedImuUntil(1'000'000'000LL + kFrameNs);
  EXPECT_TRUE(pipeline->onImage(frame(1, bg)).ok());
  EXPECT_EQ(outputs.size(), 2u);
  EXPECT_EQ(outputs.back().seq, 1u);
}

TEST_F(Fixture, AStageThatThrowsIsNamedAndDoesNotCrash) {
  build(std::make_unique<ThrowingDetector>());
  const Status s = pipeline->onImage(frame(0, test::texturedImage({kW, kH})));
  EXPECT_EQ(s.code(), StatusCode::kInternal);
  EXPECT_NE(s.message().find("detector"), std::string::npos);
  EXPECT_NE(s.message().find("model exploded"), std::string::npos);
  EXPECT_EQ(pipeline->stats().images_failed, 1u);
  EXPECT_TRUE(outputs.empty());
}

// Plays back a status / segment script, one entry per frame.
class ScriptedEstimator final : public estimation::IEstimator {
 public:
  explicit ScriptedEstimator(std::vector<std::pair<estimation::EstimatorStatus, int>> script) : script_(std::move(script)) {}
  Status addImu(const ImuSample&) override { return Status::Ok(); }
  estimation::EstimatorOutput addFrame(Timestamp stamp, const Features&) override {
    estimation::EstimatorOutput out;
    out.state.stamp = stamp;
    std::tie(out.status, out.segment) = script_[std::min(k_++, script_.size() - 1)];
    if (out.status == estimation::EstimatorStatus::kLost) {
      out.reason = "speed";
      out.message = "lost: speed 61 m/s > max_speed_mps 50, \"restart\"\npending";
    }
    if (out.status == estimation::EstimatorStatus::kInitializing) out.message = "waiting for IMU samples";
    return out;
  }
  void reset() override {}
  std::string name() const override { return "scripted"; }

 private:
  std::vector<std::pair<estimation::EstimatorStatus, int>> script_;
  std::size_t k_ = 0;
};

TEST_F(Fixture, CountsTimeInitializingTrackingAndLostAndSegments) {
  using S = estimation::EstimatorStatus;
  Config c = smallConfig();
  PipelineStages st = makeStages(c);
  // 2 initializing, 3 tracking (segment 0), 2 lost, 2 tracking (segment 1), 1 tracking (segment 2).
  st.estimator = std::make_unique<ScriptedEstimator>(std::vector<std::pair<S, int>>{
      {S::kInitializing, 0}, {S::kInitializing, 0}, {S::kTracking, 0}, {S::kTracking, 0}, {S::kTracking, 0},
      {S::kLost, 0}, {S::kLost, 0}, {S::kTracking, 1}, {S::kTracking, 1}, {S::kTracking, 2}});
  pipeline = std::make_unique<Pipeline>(c.camera, c.pipeline, std::move(st));
  pipeline->setOutputCallback([this](const PipelineOutput& o) { outputs.push_back(o); });
  const cv::Mat bg = test::texturedImage({kW, kH});
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(pipeline->onImage(frame(i, bg)).ok());
  const PipelineStats& ps = pipeline->stats();
  const double dt = toSeconds(kFrameNs);
  EXPECT_EQ(ps.frames_initializing, 2u);
  EXPECT_EQ(ps.frames_tracking, 6u);
  EXPECT_EQ(ps.frames_lost, 2u);
  // The interval after a frame counts with that frame's status.
  EXPECT_NEAR(ps.time_initializing_s, 2 * dt, 1e-9);
  EXPECT_NEAR(ps.time_lost_s, 2 * dt, 1e-9);
  EXPECT_NEAR(ps.time_tracking_s, 5 * dt, 1e-9);  // the last frame's interval is unknown
  EXPECT_EQ(ps.segments, 3);
  ASSERT_EQ(outputs.size(), 10u);
  EXPECT_EQ(outputs[5].diagnostics.estimator_reason, "speed");
  EXPECT_EQ(outputs[8].diagnostics.estimator_segment, 1);
  EXPECT_NE(toCsvRow(outputs[5].diagnostics).find(",lost,0,speed,"), std::string::npos) << toCsvRow(outputs[5].diagnostics);
  EXPECT_NE(diagnosticsCsvHeader().find("estimator_status,estimator_segment,estimator_reason"), std::string::npos);
  // The estimator's message is the last column, quoted (RFC 4180) when it
  // holds a comma or a quote, a line break as a space, empty when nominal:
  // the column count is fixed and every frame is one line.
  EXPECT_EQ(outputs[0].diagnostics.estimator_message, "waiting for IMU samples");
  const std::string header = diagnosticsCsvHeader();
  EXPECT_EQ(header.substr(header.rfind(',') + 1), "estimator_message");
  const std::string lost = toCsvRow(outputs[5].diagnostics);
  const std::string quoted = ",\"lost: speed 61 m/s > max_speed_mps 50, \"\"restart\"\" pending\"";
  ASSERT_GE(lost.size(), quoted.size());
  EXPECT_EQ(lost.substr(lost.size() - quoted.size()), quoted) << lost;
  const std::string nominal = toCsvRow(outputs[2].diagnostics);
  EXPECT_EQ(nominal.back(), ',') << nominal;
  EXPECT_EQ(std::count(nominal.begin(), nominal.end(), ','), std::count(header.begin(), header.end(), ','));
  EXPECT_EQ(toCsvRow(outputs[0].diagnostics).substr(toCsvRow(outputs[0].diagnostics).rfind(',') + 1),
            "waiting for IMU samples");
}

TEST(Pipeline, PaperDefaultsEncodeEveryKFramesAndDilateTheMask) {
  Config c;  // paper defaults: K = 2, 25x25 dilate then 3x3 erode
  c.camera.image_width = kW;
  c.camera.image_height = kH;
  c.camera.cx = kW / 2.0;
  c.camera.cy = kH / 2.0;
  PipelineStages s = makeStages(c);
  EXPECT_EQ(s.mask_refiner->name(), "morphological");
  s.detector = std::make_unique<ScriptedDetector>();
  Pipeline p(c.camera, c.pipeline, std::move(s));
  int encodes = 0, frames = 0, segmented = 0;
  double raw = 0.0, refined = 0.0;
  p.setOutputCallback([&](const PipelineOutput& o) {
    ++frames;
    encodes += o.diagnostics.encoder_ran ? 1 : 0;
    segmented += o.diagnostics.prompts_segmented > 0 ? 1 : 0;
    raw = o.diagnostics.mask_coverage_raw;
    refined = o.diagnostics.mask_coverage_refined;
  });
  const cv::Mat bg = test::texturedImage({kW, kH}, 8);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(p.onImage(frame(i, bg)).ok());
  EXPECT_EQ(frames, 10);
  // The adaptive tracker confirms the box after min_hits frames; from then on
  // there are prompts every frame and the encoder runs on every second one.
  EXPECT_GE(segmented, 6);
  EXPECT_EQ(encodes, (segmented + 1) / 2);
  // A 100x120 box grown by 12 px on each side, less the 1 px erosion.
  EXPECT_NEAR(refined * kW * kH, 122.0 * 142.0, 0.03 * 122.0 * 142.0);
  EXPECT_GT(refined, raw);
}

TEST(Pipeline, ConstructionChecksStagesAndOptions) {
  Config c = smallConfig();
  PipelineStages s = makeStages(c);
  s.segmenter.reset();
  try {
    Pipeline p(c.camera, c.pipeline, std::move(s));
    FAIL();
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("segmenter"), std::string::npos);
  }
  CameraOptions tiny = c.camera;
  tiny.image_width = 3;
  EXPECT_THROW(Pipeline(tiny, c.pipeline, makeStages(c)), InvalidArgumentError);
  PipelineOptions bad;
  bad.encoder.interval = 0;
  EXPECT_THROW(Pipeline(c.camera, bad, makeStages(c)), InvalidArgumentError);
}

TEST(Pipeline, FromConfigUsesTheCameraSize) {
  Config c = smallConfig();
  Pipeline p = Pipeline::fromConfig(c);
  EXPECT_EQ(p.imageSize(), cv::Size(kW, kH));
  const Pipeline& view = p;  // the stages are read through a const Pipeline
  EXPECT_EQ(view.segmenter().name(), "box");
  EXPECT_EQ(view.estimator().name(), "strapdown");
  c.camera.fx = -2.0;
  EXPECT_THROW(Pipeline::fromConfig(c), ConfigError);
}

TEST(Pipeline, TentativePromptsAreNotSegmentedUnlessAsked) {
  // A tracker that marks everything tentative.
  class TentativeTracker final : public tracking::IPromptTracker {
   public:
    Prompts update(Timestamp, const cv::Size&, const Detections& d) override {
      Prompts p(d.size());
      for (std::size_t i = 0; i < d.size(); ++i) {
        p[i].track_id = static_cast<int>(i);
        p[i].box = d[i].box;
        p[i].status = TrackStatus::kTentative;
      }
      return p;
    }
    void reset() override {}
    std::string name() const override { return "tentative"; }
  };
  for (bool segment_tentative : {false, true}) {
    Config c = smallConfig();
    c.pipeline.segment_tentative_prompts = segment_tentative;
    PipelineStages s = makeStages(c);
    s.detector = std::make_unique<ScriptedDetector>();
    s.prompt_tracker = std::make_unique<TentativeTracker>();
    Pipeline p(c.camera, c.pipeline, std::move(s));
    double coverage = -1.0;
    p.setOutputCallback([&](const PipelineOutput& o) { coverage = o.diagnostics.mask_coverage_refined; });
    ASSERT_TRUE(p.onImage(frame(0, test::texturedImage({kW, kH}))).ok());
    if (segment_tentative) {
      EXPECT_GT(coverage, 0.1);
    } else {
      EXPECT_EQ(coverage, 0.0);
    }
  }
}

}  // namespace
}  // namespace stagvio
