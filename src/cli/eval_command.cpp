// `stagvio eval`: trajectory evaluation (ATE, RPE, distribution statistics,
// Correct Rate) of one or more estimates against a ground truth, with table,
// JSON, Markdown and PNG output. Definitions: docs/evaluation.md.

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli_util.hpp"
#include "commands.hpp"
#include "stagvio/eval/evaluation.hpp"
#include "stagvio/eval/plot.hpp"
#include "stagvio/eval/report.hpp"
#include "stagvio/eval/trajectory_io.hpp"

namespace stagvio::cli {

namespace {

// The files --plot writes.
constexpr const char* kPlotFiles[] = {"trajectories.png", "ate_over_time.png", "ate_distribution.png"};

struct EvalArgs {
  std::string gt_path;
  std::vector<std::string> est_paths;
  std::string gt_format = "auto";
  std::string est_format = "auto";
  std::string gt_times;
  std::vector<std::string> est_times;
  std::string time_unit = "auto";
  int gt_seq = 1;
  int est_seq = 1;
  std::string align = "se3";
  int align_first = 0;
  double max_diff = 0.01;
  double offset = 0.0;
  double rpe_delta = 1.0;
  std::string rpe_unit = "frames";
  bool rpe_all_pairs = false;
  double cr_ate = std::numeric_limits<double>::infinity();
  double cr_rot = std::numeric_limits<double>::infinity();
  double cr_max_interval = 1.0;
  std::vector<double> gt_to_est;
  std::string json_path;
  std::string markdown_path;
  std::string plot_dir;
  bool quiet = false;
  bool by_index = false;
};

eval::TrajectoryFormat formatOf(const std::string& name, const char* option) {
  eval::TrajectoryFormat f;
  if (!eval::parseTrajectoryFormat(name, &f)) {
    throw InvalidArgumentError(std::string(option) + ": unknown format '" + name +
                               "' (expected auto, tum, euroc, vins, kitti or openloris)");
  }
  return f;
}

eval::TimeUnit unitOf(const std::string& name) {
  if (name == "auto") return eval::TimeUnit::kAuto;
  if (name == "s") return eval::TimeUnit::kSeconds;
  if (name == "ns") return eval::TimeUnit::kNanoseconds;
  throw InvalidArgumentError("--time-unit: unknown unit '" + name + "' (expected auto, s or ns)");
}

int runEval(const EvalArgs& args) {
  eval::EvalOptions opt;
  if (!eval::parseAlignmentMethod(args.align, &opt.alignment.method)) {
    throw InvalidArgumentError("--align: unknown method '" + args.align + "' (expected se3, sim3, posyaw or none)");
  }
  opt.alignment.first_n = args.align_first;
  opt.association.max_diff_s = args.max_diff;
  opt.association.offset_s = args.offset;
  opt.association.by_index = args.by_index;
  opt.rpe.delta = args.rpe_delta;
  if (args.rpe_unit == "frames") {
    opt.rpe.unit = eval::RpeDeltaUnit::kFrames;
  } else if (args.rpe_unit == "m") {
    opt.rpe.unit = eval::RpeDeltaUnit::kMeters;
  } else {
    throw InvalidArgumentError("--rpe-unit: unknown unit '" + args.rpe_unit + "' (expected frames or m)");
  }
  opt.rpe.all_pairs = args.rpe_all_pairs;
  opt.correct_rate.ate_threshold_m = args.cr_ate;
  opt.correct_rate.aoe_threshold_deg = args.cr_rot;
  opt.correct_rate.max_pose_interval_s = args.cr_max_interval;
  if (!args.gt_to_est.empty()) {
    if (args.gt_to_est.size() != 7) throw InvalidArgumentError("--gt-to-est: expected 7 numbers 'x y z qx qy qz qw'");
    const auto& v = args.gt_to_est;
    const double qn = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
    if (!(std::fabs(qn - 1.0) <= 1e-2)) {
      // A zero quaternion would give "AOE RMSE nan".
      throw InvalidArgumentError("--gt-to-est: the quaternion qx qy qz qw must be unit (norm " + std::to_string(qn) +
                                 ")");
    }
    opt.T_gtbody_estbody = Pose3(Eigen::Quaterniond(v[6], v[3], v[4], v[5]), Eigen::Vector3d(v[0], v[1], v[2]));
  }
  throwIfError(opt.validate());
  // Every output path is checked before any work (docs/failure_behaviour.md):
  // none may be an input (--json g.csv with --gt g.csv replaced the truth).
  {
    // The plot folder's files are outputs too: none may be an input or the JSON/Markdown.
    std::vector<NamedPath> outputs = {{"--json", args.json_path}, {"--markdown", args.markdown_path}, {"--plot", args.plot_dir}};
    if (!args.plot_dir.empty()) {
      for (const char* f : kPlotFiles) outputs.push_back({"--plot", (std::filesystem::path(args.plot_dir) / f).string()});
    }
    std::vector<NamedPath> inputs = {{"--gt", args.gt_path}, {"--gt-times", args.gt_times}};
    for (const std::string& e : args.est_paths) inputs.push_back({"--est", e});
    for (const std::string& e : args.est_times) inputs.push_back({"--est-times", e});
    refuseOutputCollisions(outputs, inputs);
  }
  if (!args.json_path.empty()) checkOutputFile("--json", args.json_path);
  if (!args.markdown_path.empty()) checkOutputFile("--markdown", args.markdown_path);
  if (!args.plot_dir.empty()) checkOutputDir("--plot", args.plot_dir);
  if (!args.est_times.empty() && args.est_times.size() != args.est_paths.size()) {
    throw InvalidArgumentError("--est-times: give one times file per --est (" + std::to_string(args.est_paths.size()) +
                               " estimates, " + std::to_string(args.est_times.size()) + " times files)");
  }

  eval::ReadOptions gro;
  gro.format = formatOf(args.gt_format, "--gt-format");
  gro.time_unit = unitOf(args.time_unit);
  gro.kitti_times_path = args.gt_times;
  gro.openloris_seq = args.gt_seq;
  const eval::Trajectory gt = eval::readTrajectory(args.gt_path, gro);

  std::vector<eval::EvalResult> results;
  for (std::size_t i = 0; i < args.est_paths.size(); ++i) {
    eval::ReadOptions ero;
    ero.format = formatOf(args.est_format, "--est-format");
    ero.time_unit = gro.time_unit;
    ero.kitti_times_path = args.est_times.empty() ? std::string() : args.est_times[i];
    ero.openloris_seq = args.est_seq;
    const eval::Trajectory est = eval::readTrajectory(args.est_paths[i], ero);
    std::string name = std::filesystem::path(args.est_paths[i]).stem().string();
    for (const eval::EvalResult& r : results) {
      if (r.name == name) name += "#" + std::to_string(i + 1);
    }
    results.push_back(eval::evaluate(gt, est, opt, name));
    for (const std::string& w : results.back().warnings) std::cerr << "stagvio eval: warning: " << name << ": " << w << '\n';
  }

  if (!args.quiet) std::cout << eval::formatTable(results, opt);
  for (const std::string* out : {&args.json_path, &args.markdown_path}) {
    const std::filesystem::path parent = std::filesystem::path(*out).parent_path();
    std::error_code ec;
    if (!out->empty() && !parent.empty()) std::filesystem::create_directories(parent, ec);
  }
  if (!args.json_path.empty()) eval::writeTextFile(args.json_path, eval::toJson(results, opt));
  if (!args.markdown_path.empty()) eval::writeTextFile(args.markdown_path, eval::toMarkdown(results, opt));
  if (!args.plot_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(args.plot_dir, ec);
    if (ec) throw IoError(args.plot_dir + ": cannot create the plot directory (" + ec.message() + ")");
    const std::filesystem::path dir(args.plot_dir);
    // Written under temporary names and renamed: a hard link in the folder is replaced, not written through.
    StagedFiles staged;
    eval::plotTrajectoriesTopDown(gt, results, staged.add(dir / kPlotFiles[0], true));
    eval::plotErrorOverTime(results, staged.add(dir / kPlotFiles[1], true));
    eval::plotErrorDistribution(results, staged.add(dir / kPlotFiles[2], true));
    staged.commit();
  }
  std::ostringstream summary;
  summary << "stagvio eval: " << results.size() << " estimate(s) against " << args.gt_path << " (" << gt.size()
          << " poses)";
  std::cout << summary.str() << '\n';
  return 0;
}

}  // namespace

void registerEvalCommand(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval", "Evaluate estimated trajectories against a ground truth (ATE, RPE, distribution statistics, Correct Rate)");
  cmd->add_option("--gt", a->gt_path, "Ground-truth trajectory file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--est", a->est_paths, "Estimated trajectory file (repeat for several methods; name = file stem)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--gt-format", a->gt_format, "Ground-truth format: auto, tum, euroc, vins, kitti, openloris")
      ->capture_default_str();
  cmd->add_option("--est-format", a->est_format, "Format of every --est file")->capture_default_str();
  cmd->add_option("--gt-times", a->gt_times, "KITTI: times file of the ground truth (s)")->check(CLI::ExistingFile);
  cmd->add_option("--est-times", a->est_times, "KITTI: times file of each --est, in order")->check(CLI::ExistingFile);
  cmd->add_option("--time-unit", a->time_unit, "Unit of the stamp column: auto, s, ns")->capture_default_str();
  cmd->add_option("--gt-seq", a->gt_seq, "OpenLORIS: seq section of the ground truth")->capture_default_str();
  cmd->add_option("--est-seq", a->est_seq, "OpenLORIS: seq section of the estimates")->capture_default_str();
  cmd->add_option("--align", a->align, "Alignment: se3, sim3, posyaw (4-DoF), none")->capture_default_str();
  cmd->add_option("--align-first", a->align_first, "Align on the first N matched poses only (0 = all)")
      ->capture_default_str();
  cmd->add_option("--max-diff", a->max_diff, "Largest timestamp difference of a pair, s (evo's rule, float seconds)")
      ->check(finiteNumber())
      ->capture_default_str();
  cmd->add_option("--offset", a->offset, "Time offset added to the estimates' stamps, s")
      ->check(finiteNumber())
      ->capture_default_str();
  cmd->add_flag("--by-index", a->by_index,
                "Pair pose i with pose i, even when the files have timestamps (required to compare a stamped "
                "and an unstamped trajectory)");
  cmd->add_option("--rpe-delta", a->rpe_delta, "RPE pair spacing (frames or m)")->check(finiteNumber())->capture_default_str();
  cmd->add_option("--rpe-unit", a->rpe_unit, "RPE delta unit: frames, m")->capture_default_str();
  cmd->add_flag("--rpe-all-pairs", a->rpe_all_pairs, "RPE over all overlapping pairs");
  cmd->add_option("--cr-ate-threshold", a->cr_ate, "Correct Rate: ATE threshold, m (default inf)");
  cmd->add_option("--cr-rot-threshold", a->cr_rot, "Correct Rate: orientation error threshold, deg (default inf)");
  cmd->add_option("--cr-max-interval", a->cr_max_interval, "Correct Rate: tracking counts as lost after this gap, s")
      ->capture_default_str();
  cmd->add_option("--gt-to-est", a->gt_to_est,
                  "Pose of the estimate's body in the GT body frame, 'x y z qx qy qz qw' (e.g. OpenLORIS base_link -> camera)")
      ->check(finiteNumber())
      ->expected(7);
  cmd->add_option("--json", a->json_path, "Write the results as JSON to this file (replaced if it exists)");
  cmd->add_option("--markdown", a->markdown_path, "Write a Markdown table (one column per method) to this file");
  cmd->add_option("--plot", a->plot_dir, "Write PNG plots into this directory");
  cmd->add_flag("--quiet", a->quiet, "Do not print the table");
  cmd->callback([a, exit_code] { *exit_code = runEval(*a); });
}

}  // namespace stagvio::cli
