// Alignment, association, ATE / RPE / statistics and Correct Rate on
// hand-built trajectories with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "stagvio/eval/evaluation.hpp"
#include "stagvio/eval/report.hpp"

namespace stagvio::eval {
namespace {

// A non-planar, non-degenerate path: a rising helix with rotations along it.
Trajectory helix(int n = 200, Duration dt = 50 * kNanosPerMillisecond) {
  Trajectory t;
  for (int i = 0; i < n; ++i) {
    const double a = 0.05 * i;
    const Eigen::Vector3d p(3.0 * std::cos(a), 2.0 * std::sin(a), 0.02 * i + 0.3 * std::sin(3 * a));
    const Eigen::Quaterniond q(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.1 * std::sin(a), Eigen::Vector3d::UnitX()));
    t.add(1'000'000'000'000LL + i * dt, Pose3(q, p));
  }
  return t;
}

// est = S^-1 * gt for S = (s, R, t): aligning est onto gt must recover S.
Trajectory transformed(const Trajectory& gt, double s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Trajectory e = gt;
  for (Pose3& p : e.T_world_body) {
    p = Pose3(Eigen::Matrix3d(R.transpose() * p.rotationMatrix()), R.transpose() * (p.translation() - t) / s);
  }
  return e;
}

const Eigen::Matrix3d kR =
    (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitY()) *
     Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
const Eigen::Vector3d kT(4.0, -2.0, 1.5);

TEST(EvalAlignment, Sim3RecoversRotationTranslationAndScaleExactly) {
  const Trajectory gt = helix();
  const Trajectory est = transformed(gt, 2.5, kR, kT);
  EvalOptions o;
  o.alignment.method = AlignmentMethod::kSim3;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_NEAR(r.alignment.scale, 2.5, 1e-9);
  EXPECT_LT((r.alignment.R - kR).norm(), 1e-9);
  EXPECT_LT((r.alignment.t - kT).norm(), 1e-9);
  EXPECT_LT(r.ate.max, 1e-9);
  EXPECT_LT(r.aoe.max, 1e-6);
  EXPECT_LT(r.rpe_translation.max, 1e-9);
  // SE(3) cannot undo the scale: a large residual remains.
  o.alignment.method = AlignmentMethod::kSE3;
  const EvalResult se3 = evaluate(gt, est, o);
  EXPECT_DOUBLE_EQ(se3.alignment.scale, 1.0);
  EXPECT_GT(se3.ate.rmse, 0.5);
}

TEST(EvalAlignment, Se3RecoversARigidMotionExactly) {
  const Trajectory gt = helix();
  const EvalResult r = evaluate(gt, transformed(gt, 1.0, kR, kT), EvalOptions{});
  EXPECT_LT((r.alignment.R - kR).norm(), 1e-9);
  EXPECT_LT(r.ate.max, 1e-9);
  EXPECT_LT(r.aoe.max, 1e-6);
}

TEST(EvalAlignment, DegenerateEstimatesAndHiddenScalesAreWarnedOf) {
  const Trajectory gt = helix();
  EvalOptions o;
  o.alignment.method = AlignmentMethod::kSim3;
  const auto warnings = [&](const Trajectory& est) {
    std::string all;
    for (const std::string& w : evaluate(gt, est, o).warnings) all += w + "\n";
    return all;
  };
  // Within [0.5, 2] and well spread: nothing to say.
  EXPECT_EQ(warnings(transformed(gt, 1.5, kR, kT)), "");
  // A scale the Sim3 alignment hides.
  EXPECT_NE(warnings(transformed(gt, 2.5, kR, kT)).find("the Sim3 scale is 2.5"), std::string::npos);
  // An estimate standing still: Sim3 shrinks the ground truth onto it.
  Trajectory still = gt;
  for (Pose3& p : still.T_world_body) p = Pose3(p.rotation(), Eigen::Vector3d(1, 2, 3));
  EXPECT_NE(warnings(still).find("the estimate barely moves"), std::string::npos);
  // Along a line: the rotation about it is free.
  Trajectory line = gt;
  for (std::size_t i = 0; i < line.size(); ++i) line.T_world_body[i] = Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.01 * i, 0, 0));
  EXPECT_NE(warnings(line).find("moves along a line"), std::string::npos);
  // posyaw fixes roll and pitch: a line is no warning there; se3 has no scale to hide.
  o.alignment.method = AlignmentMethod::kPosYaw;
  EXPECT_EQ(warnings(line), "");
  o.alignment.method = AlignmentMethod::kSE3;
  EXPECT_EQ(warnings(transformed(gt, 2.5, kR, kT)), "");
}

TEST(EvalAlignment, PosYawRecoversYawAndTranslationButNotRoll) {
  const Trajectory gt = helix();
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(-2.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EvalOptions o;
  o.alignment.method = AlignmentMethod::kPosYaw;
  const EvalResult r = evaluate(gt, transformed(gt, 1.0, yaw, kT), o);
  EXPECT_LT((r.alignment.R - yaw).norm(), 1e-9);
  EXPECT_LT((r.alignment.t - kT).norm(), 1e-9);
  EXPECT_LT(r.ate.max, 1e-9);
  // A roll/pitch misalignment is not removable by a 4-DoF alignment (VIO
  // observes gravity, so it is an error to report), but SE(3) removes it.
  const EvalResult tilted = evaluate(gt, transformed(gt, 1.0, kR, kT), o);
  EXPECT_GT(tilted.ate.rmse, 0.1);
  o.alignment.method = AlignmentMethod::kSE3;
  EXPECT_LT(evaluate(gt, transformed(gt, 1.0, kR, kT), o).ate.max, 1e-9);
}

TEST(EvalAlignment, FirstNUsesOnlyTheFirstPairs) {
  const Trajectory gt = helix(100);
  Trajectory est = transformed(gt, 1.0, kR, kT);
  // From pose 30 on the estimate is off by 1 m (R * (1,0,0) in the GT frame).
  for (std::size_t i = 30; i < est.size(); ++i) {
    est.T_world_body[i].setTranslation(est.T_world_body[i].translation() + Eigen::Vector3d(1, 0, 0));
  }
  EvalOptions o;
  o.alignment.first_n = 30;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_LT((r.alignment.R - kR).norm(), 1e-9);
  for (std::size_t i = 0; i < 30; ++i) EXPECT_LT(r.ate_errors.translation_m[i], 1e-9);
  for (std::size_t i = 30; i < 100; ++i) EXPECT_NEAR(r.ate_errors.translation_m[i], 1.0, 1e-9);
  o.alignment.first_n = 0;
  EXPECT_GT(evaluate(gt, est, o).ate_errors.translation_m[0], 0.1);
}

TEST(EvalMetrics, ConstantOffsetGivesThatAte) {
  const Trajectory gt = helix();
  Trajectory est = gt;
  for (Pose3& p : est.T_world_body) p.setTranslation(p.translation() + Eigen::Vector3d(0.3, -0.4, 0.0));
  EvalOptions o;
  o.alignment.method = AlignmentMethod::kNone;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_EQ(r.ate.n, gt.size());
  EXPECT_NEAR(r.ate.rmse, 0.5, 1e-12);
  EXPECT_NEAR(r.ate.mean, 0.5, 1e-12);
  EXPECT_NEAR(r.ate.median, 0.5, 1e-12);
  EXPECT_NEAR(r.ate.max, 0.5, 1e-12);
  EXPECT_NEAR(r.ate.min, 0.5, 1e-12);
  EXPECT_NEAR(r.ate.std, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.ate.share_above, 0.0);
  EXPECT_LT(r.rpe_translation.max, 1e-12);  // a constant offset has no relative error
  // SE(3) alignment removes a pure translation.
  o.alignment.method = AlignmentMethod::kSE3;
  EXPECT_LT(evaluate(gt, est, o).ate.max, 1e-9);
}

TEST(EvalMetrics, DistributionStatisticsMatchNumpyDefinitions) {
  const ErrorStats s = computeStats({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population std (ddof 0)
  EXPECT_DOUBLE_EQ(s.iqr, 3.25 - 1.75);
  EXPECT_NEAR(s.p95, 3.85, 1e-12);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(s.share_above, 0.75);  // 2, 3, 4 > 1 m
  EXPECT_DOUBLE_EQ(computeStats({1.0, 2.0, 3.0}).median, 2.0);
  const ErrorStats e = computeStats({});
  EXPECT_EQ(e.n, 0u);
  EXPECT_TRUE(std::isnan(e.rmse));
}

// GT moves 1 m per frame along x; the estimate 1.1 m: 10 % scale drift.
TEST(EvalMetrics, RpeMeasuresAKnownDriftByFramesAndByDistance) {
  Trajectory gt;
  Trajectory est;
  for (int i = 0; i <= 20; ++i) {
    gt.add(i * kNanosPerSecond, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0, 0)));
    est.add(i * kNanosPerSecond, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1.1 * i, 0, 0)));
  }
  EvalOptions o;
  o.alignment.method = AlignmentMethod::kNone;
  EvalResult r = evaluate(gt, est, o);
  EXPECT_EQ(r.rpe_translation.n, 20u);
  EXPECT_NEAR(r.rpe_translation.mean, 0.1, 1e-12);
  EXPECT_NEAR(r.rpe_translation.std, 0.0, 1e-12);
  EXPECT_NEAR(r.ate.max, 2.0, 1e-12);  // at frame 20
  o.rpe.delta = 5;                       // non-overlapping chain 0-5-10-15-20
  r = evaluate(gt, est, o);
  EXPECT_EQ(r.rpe_translation.n, 4u);
  EXPECT_NEAR(r.rpe_translation.rmse, 0.5, 1e-12);
  o.rpe.all_pairs = true;  // (0,5) ... (15,20)
  EXPECT_EQ(evaluate(gt, est, o).rpe_translation.n, 16u);
  o.rpe = RpeOptions{};
  o.rpe.unit = RpeDeltaUnit::kMeters;
  o.rpe.delta = 2.0;  // ids where 2 m of GT path accumulated: 2, 4, ..., 20
  r = evaluate(gt, est, o);
  EXPECT_EQ(r.rpe_translation.n, 9u);
  EXPECT_NEAR(r.rpe_translation.mean, 0.2, 1e-12);
  EXPECT_EQ(r.rpe_errors.first_index.front(), 2u);
  // A yaw drift of 1 deg per frame shows in the rotation part.
  for (int i = 0; i <= 20; ++i) {
    est.T_world_body[static_cast<std::size_t>(i)] =
        Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(i * M_PI / 180.0, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(i, 0, 0));
  }
  o.rpe = RpeOptions{};
  r = evaluate(gt, est, o);
  EXPECT_NEAR(r.rpe_rotation.mean, 1.0, 1e-9);
}

TEST(EvalAssociation, NearestWithinMaxDiffWithOffset) {
  Trajectory gt;
  Trajectory est;
  for (int i = 0; i < 100; ++i) gt.add(i * 10 * kNanosPerMillisecond, Pose3());          // 100 Hz
  for (int i = 0; i < 20; ++i) est.add(i * 50 * kNanosPerMillisecond + 3'000'000, Pose3());  // 20 Hz, +3 ms
  AssociationOptions o;
  o.max_diff_s = 0.002;
  EXPECT_EQ(associate(gt, est, o).size(), 0u);
  o.max_diff_s = 0.004;
  Association a = associate(gt, est, o);
  ASSERT_EQ(a.size(), 20u);
  EXPECT_EQ(a.gt_index[3], 15u);
  o.max_diff_s = 0.001;
  o.offset_s = -0.003;  // est stamps + offset = gt stamps
  a = associate(gt, est, o);
  EXPECT_EQ(a.size(), 20u);
  // A longer estimate than GT: GT stamps pick estimate stamps.
  o = AssociationOptions{};
  o.max_diff_s = 0.05;
  a = associate(est, gt, o);
  EXPECT_EQ(a.size(), 20u);
  for (std::size_t k = 1; k < a.size(); ++k) EXPECT_GT(a.est_index[k], a.est_index[k - 1]);
  // No stamps on either: by index.
  Trajectory k1 = gt, k2 = est;
  k1.has_stamps = k2.has_stamps = false;
  a = associate(k1, k2, AssociationOptions{});
  EXPECT_TRUE(a.by_index);
  EXPECT_EQ(a.size(), 20u);
}

// GT and estimate at 10 Hz over 10 s; estimate identical unless modified.
struct CrCase {
  Trajectory gt;
  Trajectory est;
  CrCase() {
    for (int i = 0; i <= 100; ++i) {
      gt.add(i * 100 * kNanosPerMillisecond, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1 * i, 0, 0)));
    }
    est = gt;
  }
  double cr(double ate_thr = 0.5, double aoe_thr = 10.0) const {
    EvalOptions o;
    o.alignment.method = AlignmentMethod::kNone;
    o.correct_rate.ate_threshold_m = ate_thr;
    o.correct_rate.aoe_threshold_deg = aoe_thr;
    return evaluate(gt, est, o).correct_rate.cr;
  }
  void erase(double from_s, double to_s) {  // drops est poses with from < t < to
    Trajectory e;
    for (std::size_t i = 0; i < est.size(); ++i) {
      const double t = toSeconds(est.stamps[i]);
      if (t > from_s + 1e-6 && t < to_s - 1e-6) continue;
      e.add(est.stamps[i], est.T_world_body[i]);
    }
    est = e;
  }
};

TEST(EvalCorrectRate, PerfectTrackingIsOne) { EXPECT_NEAR(CrCase().cr(), 1.0, 1e-12); }

TEST(EvalCorrectRate, ShortGapsStillCountButGapsOverOneSecondAreLost) {
  CrCase c;
  c.erase(3.0, 3.5);  // 0.5 s gap: the pose at 3.0 covers it
  EXPECT_NEAR(c.cr(), 1.0, 1e-12);
  CrCase d;
  d.erase(3.0, 5.0);  // 2 s gap: 1 s counted, 1 s lost
  EXPECT_NEAR(d.cr(), 0.9, 1e-12);
  CrCase late;
  late.erase(-1.0, 2.0);  // starts at 2 s: the first 2 s are not correct
  EXPECT_NEAR(late.cr(), 0.8, 1e-12);
  CrCase early_end;
  early_end.erase(6.0, 11.0);  // stops at 6 s: the last pose covers 1 s more
  EXPECT_NEAR(early_end.cr(), 0.7, 1e-12);
}

TEST(EvalCorrectRate, WrongPosesLoseTheirInterval) {
  CrCase c;
  c.est.T_world_body[70].setTranslation(c.est.T_world_body[70].translation() + Eigen::Vector3d(0, 1, 0));
  EXPECT_NEAR(c.cr(), 0.99, 1e-12);     // ATE 1 m > 0.5 m
  EXPECT_NEAR(c.cr(2.0), 1.0, 1e-12);   // within a 2 m threshold
  CrCase r;
  r.est.T_world_body[10].setRotation(Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX())));
  EXPECT_NEAR(r.cr(0.5, 10.0), 0.99, 1e-12);  // 28.6 deg > 10 deg
  EXPECT_NEAR(r.cr(0.5, 30.0), 1.0, 1e-12);
}

TEST(EvalOptionsValidation, MessagesNameTheField) {
  EvalOptions o;
  EXPECT_TRUE(o.validate().ok());
  o.association.max_diff_s = -1;
  EXPECT_EQ(o.validate().message(), "AssociationOptions.max_diff_s: must be > 0 (got -1)");
  o = EvalOptions{};
  o.rpe.delta = 1.5;
  EXPECT_EQ(o.validate().message(), "RpeOptions.delta: must be an integer >= 1 for frames (got 1.5)");
  o = EvalOptions{};
  o.correct_rate.max_pose_interval_s = 0;
  EXPECT_EQ(o.validate().message(), "CorrectRateOptions.max_pose_interval_s: must be > 0 s (got 0)");
  o = EvalOptions{};
  o.alignment.first_n = -2;
  EXPECT_EQ(o.validate().message(), "AlignmentOptions.first_n: must be >= 0 (0 = all pairs) (got -2)");
  o = EvalOptions{};
  o.correct_rate.ate_threshold_m = -0.1;
  EXPECT_FALSE(o.validate().ok());
  EXPECT_THROW((void)evaluate(helix(), helix(), o), InvalidArgumentError);
}

TEST(EvalOptionsValidation, TooFewMatchesIsAClearError) {
  Trajectory gt = helix(10);
  Trajectory est = helix(10);
  for (Timestamp& t : est.stamps) t += 10 * kNanosPerSecond;
  try {
    (void)evaluate(gt, est, EvalOptions{}, "late");
    FAIL() << "expected an error";
  } catch (const InvalidArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("evaluate(late): only 0 poses matched"), std::string::npos) << e.what();
  }
}

TEST(EvalReport, JsonParsesBackWithEscapedNamesAndNullForNonFiniteFigures) {
  EvalResult r;
  r.name = "run \"a\"\\b\n";
  r.ate.n = 3;
  r.ate.rmse = 0.25;
  r.ate.p95 = std::numeric_limits<double>::quiet_NaN();
  r.correct_rate.cr = std::numeric_limits<double>::infinity();
  const nlohmann::json j = nlohmann::json::parse(toJson({r, r}, EvalOptions{}));
  ASSERT_EQ(j["results"].size(), 2u);
  EXPECT_EQ(j["results"][0]["name"], r.name);
  EXPECT_EQ(j["results"][0]["matched"], 3);
  EXPECT_DOUBLE_EQ(j["results"][0]["ate_m"]["rmse"].get<double>(), 0.25);
  EXPECT_TRUE(j["results"][0]["ate_m"]["p95"].is_null());
  EXPECT_TRUE(j["results"][1]["correct_rate"]["cr"].is_null());
  EXPECT_EQ(j["options"]["alignment"], toString(EvalOptions{}.alignment.method));
}

}  // namespace
}  // namespace stagvio::eval
