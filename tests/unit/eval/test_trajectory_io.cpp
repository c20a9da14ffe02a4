// Trajectory readers / writers: formats, detection, units, malformed input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "stagvio/eval/trajectory_io.hpp"

namespace stagvio::eval {
namespace {

class EvalIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("stagvio_eval_io_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const std::string p = (dir_ / name).string();
    std::ofstream(p) << text;
    return p;
  }
  static std::string errorOf(const std::string& path, const ReadOptions& o = {}) {
    try {
      (void)readTrajectory(path, o);
    } catch (const IoError& e) {
      return e.what();
    }
    return "";
  }
  std::filesystem::path dir_;
};

TEST_F(EvalIo, ReadsTumInSecondsExactlyToTheNanosecond) {
  const std::string p = write("a.txt",
                              "# t x y z qx qy qz qw\n"
                              "1403715529.112143517 1 2 3 0 0 0 1\n"
                              "\n"
                              "1403715529.212142944 4 5 6 0 0 0.7071067811865476 0.7071067811865476\n");
  EXPECT_EQ(detectFormat(p), TrajectoryFormat::kTum);
  const Trajectory t = readTrajectory(p);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_TRUE(t.has_stamps);
  EXPECT_EQ(t.stamps[0], 1403715529112143517LL);  // no double rounding
  EXPECT_EQ(t.stamps[1], 1403715529212142944LL);
  EXPECT_DOUBLE_EQ(t.T_world_body[1].translation().z(), 6.0);
  EXPECT_NEAR(t.T_world_body[1].rotation().z(), 0.7071067811865476, 1e-12);  // qx qy qz qw order
}

TEST_F(EvalIo, DetectsNanosecondStampsInTum) {
  const std::string p = write("ns.txt", "1403715529112143517 0 0 0 0 0 0 1\n1403715529212142944 1 0 0 0 0 0 1\n");
  const Trajectory t = readTrajectory(p);
  EXPECT_EQ(t.stamps[0], 1403715529112143517LL);
  // Relative seconds (< 1e12) stay seconds; forcing ns reads them as ns.
  const std::string q = write("rel.txt", "0.5 0 0 0 0 0 0 1\n1.5 1 0 0 0 0 0 1\n");
  EXPECT_EQ(readTrajectory(q).stamps[1], 1'500'000'000LL);
  const std::string r = write("relns.txt", "500 0 0 0 0 0 0 1\n1500 1 0 0 0 0 0 1\n");
  ReadOptions o;
  o.time_unit = TimeUnit::kNanoseconds;
  EXPECT_EQ(readTrajectory(r, o).stamps[1], 1500LL);
  EXPECT_EQ(readTrajectory(r).stamps[1], 1500LL * kNanosPerSecond);
}

TEST_F(EvalIo, ReadsEurocGroundTruthCsvWithQuaternionWFirst) {
  const std::string p = write("gt.csv",
                              "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
                              "q_RS_z [], v_x, v_y, v_z\n"
                              "1403715524907143168,0.5,1.9,0.97,0.161996,0.789985,-0.205376,0.554528,0,0,0\n"
                              "1403715524912143104,0.6,1.9,0.97,1,0,0,0,0,0,0\n");
  EXPECT_EQ(detectFormat(p), TrajectoryFormat::kEuroc);
  const Trajectory t = readTrajectory(p);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.stamps[0], 1403715524907143168LL);
  EXPECT_NEAR(t.T_world_body[0].rotation().x(), 0.789985 / 1.0000003, 1e-5);
  EXPECT_NEAR(t.T_world_body[1].rotation().w(), 1.0, 1e-12);
}

TEST_F(EvalIo, ReadsVinsResultCsvWithTrailingComma) {
  const std::string p = write("vins_result_no_loop.csv",
                              "1403715529112143517,1.0,2.0,3.0,1,0,0,0,0.1,0.2,0.3,\n"
                              "1403715529162143517,1.5,2.0,3.0,0,0,0,1,0.1,0.2,0.3,\n");
  EXPECT_EQ(detectFormat(p), TrajectoryFormat::kVins);
  const Trajectory t = readTrajectory(p);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.stamps[1] - t.stamps[0], 50 * kNanosPerMillisecond);
  EXPECT_DOUBLE_EQ(t.T_world_body[1].translation().x(), 1.5);
  EXPECT_NEAR(t.T_world_body[1].rotation().z(), 1.0, 1e-12);  // qw,qx,qy,qz order
}

TEST_F(EvalIo, ReadsKittiWithAndWithoutTimes) {
  const std::string p = write("poses.txt",
                              "1 0 0 0 0 1 0 0 0 0 1 0\n"
                              "1 0 0 1.5 0 1 0 0 0 0 1 2.5\n");
  EXPECT_EQ(detectFormat(p), TrajectoryFormat::kKitti);
  const Trajectory a = readTrajectory(p);
  EXPECT_FALSE(a.has_stamps);
  EXPECT_DOUBLE_EQ(a.T_world_body[1].translation().z(), 2.5);
  ReadOptions o;
  o.kitti_times_path = write("times.txt", "0.000000e+00\n1.037359e-01\n");
  const Trajectory b = readTrajectory(p, o);
  EXPECT_TRUE(b.has_stamps);
  EXPECT_EQ(b.stamps[1], 103735900LL);
  o.kitti_times_path = write("short.txt", "0.0\n");
  EXPECT_NE(errorOf(p, o).find("1 stamps for the 2 poses"), std::string::npos) << errorOf(p, o);
}

TEST_F(EvalIo, ReadsOpenLorisResultsSequenceAndSkipsRepeatedPoses) {
  const std::string p = write("openloris.txt",
                              "scene: cafe\nslam: test\nframe: d400_color\n\nseq: 1\n"
                              "#DatasetTimestamp,position:x,y,z, quaterniond:x,y,z,w\n"
                              "1560004885.446172 0 0 0 0 0 0 1\n"
                              "1560004885.646313 0 0 0 0 0 0 1\n"  // repeated pose: skipped
                              "1560004885.779722 1560004890.1 1 0 0 0 0 0 1\n"  // with output time
                              "seq: 2\n"
                              "1560009999.0 5 5 5 0 0 0 1\n");
  EXPECT_EQ(detectFormat(p), TrajectoryFormat::kOpenLoris);
  const Trajectory t = readTrajectory(p);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.stamps[0], 1560004885446172000LL);
  EXPECT_DOUBLE_EQ(t.T_world_body[1].translation().x(), 1.0);
  ReadOptions o;
  o.openloris_skip_repeated = false;
  EXPECT_EQ(readTrajectory(p, o).size(), 3u);
  o.openloris_seq = 2;
  const Trajectory s2 = readTrajectory(p, o);
  ASSERT_EQ(s2.size(), 1u);
  EXPECT_DOUBLE_EQ(s2.T_world_body[0].translation().y(), 5.0);
  o.openloris_seq = 3;
  EXPECT_NE(errorOf(p, o).find("no pose in 'seq: 3'"), std::string::npos);
}

TEST_F(EvalIo, MalformedLinesNameFileAndLine) {
  const std::string bad_count = write("bad1.txt", "0 0 0 0 0 0 0 1\n# c\n1 0 0 0 0 0 1\n");
  ReadOptions tum;
  tum.format = TrajectoryFormat::kTum;
  const std::string e1 = errorOf(bad_count, tum);
  EXPECT_NE(e1.find("bad1.txt:3: expected 8 fields"), std::string::npos) << e1;

  const std::string bad_num = write("bad2.txt", "0 0 0 0 0 0 0 1\n1 0 abc 0 0 0 0 1\n");
  const std::string e2 = errorOf(bad_num);
  EXPECT_NE(e2.find("bad2.txt:2: 'abc' is not a number (y)"), std::string::npos) << e2;

  const std::string bad_q = write("bad3.csv", "#t,...\n1,0,0,0,1,0,0,0\n2,0,0,0,2,0,0,0\n");
  const std::string e3 = errorOf(bad_q);
  EXPECT_NE(e3.find("bad3.csv:3: quaternion is not unit"), std::string::npos) << e3;

  const std::string bad_order = write("bad4.txt", "2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
  const std::string e4 = errorOf(bad_order);
  EXPECT_NE(e4.find("bad4.txt:2: timestamp 1 is before the previous"), std::string::npos) << e4;
  // A repeated stamp is kept (evo's reference results have some); mostly repeated ones are an error.
  std::string few = "1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", many = "2 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n";
  for (int k = 3; k < 13; ++k) few += std::to_string(k) + " 0 0 0 0 0 0 1\n";
  EXPECT_EQ(readTrajectory(write("repeat1.txt", few)).size(), 12u);
  const std::string same = write("bad4b.txt", many);
  EXPECT_NE(errorOf(same).find("bad4b.txt:2: timestamp 2 repeats the previous pose's, and 1 of the 2 poses"),
            std::string::npos)
      << errorOf(same);
  EXPECT_NE(errorOf("/dev/zero").find("/dev/zero: not a regular file"), std::string::npos) << errorOf("/dev/zero");
  const std::string long_line = write("bad4c.txt", "1 0 0 0 0 0 0 1\n" + std::string(70000, '7') + "\n");
  EXPECT_NE(errorOf(long_line).find("bad4c.txt:2: a line of 70000 bytes"), std::string::npos) << errorOf(long_line);

  const std::string bad_kitti = write("bad5.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  tum.format = TrajectoryFormat::kKitti;
  const std::string e5 = errorOf(bad_kitti, tum);
  EXPECT_NE(e5.find("bad5.txt:2: expected 12 numbers"), std::string::npos) << e5;

  const std::string not_rot = write("bad6.txt", "2 0 0 0 0 1 0 0 0 0 1 0\n");
  EXPECT_NE(errorOf(not_rot).find("bad6.txt:1: the 3x3 block is not a rotation"), std::string::npos);

  const std::string nan = write("bad7.txt", "0 0 0 0 0 0 0 1\n1 nan 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf(nan).find("bad7.txt:2: non-finite x"), std::string::npos) << errorOf(nan);

  const std::string undetectable = write("bad8.txt", "# header\n1 2 3\n");
  EXPECT_NE(errorOf(undetectable).find("bad8.txt:2: cannot detect the trajectory format"), std::string::npos);
  EXPECT_NE(errorOf((dir_ / "missing.txt").string()).find("missing.txt: cannot open"), std::string::npos);
  EXPECT_NE(errorOf(write("empty.txt", "# nothing\n")).find("no pose"), std::string::npos);
}

TEST_F(EvalIo, TumWriterOptionsSetTheHeaderAndPrecisionAndAreChecked) {
  Trajectory t;
  t.add(1403715529112143517LL, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1.0 / 3.0, 0, 0)));
  const std::string p = (dir_ / "opt.txt").string();
  TumWriteOptions o;
  o.header = "my run";
  o.precision = 4;
  writeTum(t, p, o);
  std::ifstream in(p);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  EXPECT_EQ(header, "# my run");
  EXPECT_EQ(row, "1403715529.112143517 0.3333 0 0 0 0 0 1");
  o.header = "two\nlines";
  EXPECT_THROW(writeTum(t, p, o), InvalidArgumentError);
  o = {};
  o.precision = 0;
  EXPECT_THROW(writeTum(t, p, o), InvalidArgumentError);
}

TEST_F(EvalIo, TumAndKittiWritersRoundTrip) {
  Trajectory t;
  t.add(1403715529112143517LL, Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
                                     Eigen::Vector3d(1.25, -2.5, 3.125)));
  t.add(1403715529212142944LL, Pose3());
  const std::string p = (dir_ / "out.txt").string();
  writeTum(t, p);
  const Trajectory r = readTrajectory(p);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r.stamps, t.stamps);
  EXPECT_LT(Pose3::translationDistance(r.T_world_body[0], t.T_world_body[0]), 1e-12);
  EXPECT_LT(Pose3::rotationDistance(r.T_world_body[0], t.T_world_body[0]), 1e-9);
  const std::string k = (dir_ / "out_kitti.txt").string();
  writeKitti(t, k);
  const Trajectory rk = readTrajectory(k);
  EXPECT_FALSE(rk.has_stamps);
  EXPECT_LT(Pose3::rotationDistance(rk.T_world_body[0], t.T_world_body[0]), 1e-9);
}

TEST_F(EvalIo, FormatNamesRoundTrip) {
  for (TrajectoryFormat f : {TrajectoryFormat::kAuto, TrajectoryFormat::kTum, TrajectoryFormat::kEuroc,
                             TrajectoryFormat::kVins, TrajectoryFormat::kKitti, TrajectoryFormat::kOpenLoris}) {
    TrajectoryFormat g = TrajectoryFormat::kAuto;
    ASSERT_TRUE(parseTrajectoryFormat(toString(f), &g));
    EXPECT_EQ(f, g);
  }
  TrajectoryFormat g;
  EXPECT_FALSE(parseTrajectoryFormat("bag", &g));
}

}  // namespace
}  // namespace stagvio::eval
