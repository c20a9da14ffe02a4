// Terminal table, JSON and Markdown reports of EvalResults.
#include "stagvio/eval/report.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iomanip>
#include <sstream>

namespace stagvio::eval {

namespace {

std::string fmt(double v, int precision = 4) {
  if (!std::isfinite(v)) return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  std::ostringstream os;
  os << std::fixed << std::setprecision(precision) << v;
  return os.str();
}

struct Row {
  std::string label;
  std::function<std::string(const EvalResult&)> value;
};

std::vector<Row> rows() {
  std::vector<Row> r;
  r.push_back({"poses (est / gt)", [](const EvalResult& e) { return std::to_string(e.est_poses) + " / " + std::to_string(e.gt_poses); }});
  r.push_back({"matched", [](const EvalResult& e) { return std::to_string(e.ate.n) + (e.matched_by_index ? " (by index)" : ""); }});
  r.push_back({"alignment scale", [](const EvalResult& e) { return fmt(e.alignment.scale, 6); }});
  r.push_back({"ATE RMSE [m]", [](const EvalResult& e) { return fmt(e.ate.rmse); }});
  r.push_back({"ATE mean [m]", [](const EvalResult& e) { return fmt(e.ate.mean); }});
  r.push_back({"ATE median [m]", [](const EvalResult& e) { return fmt(e.ate.median); }});
  r.push_back({"ATE std [m]", [](const EvalResult& e) { return fmt(e.ate.std); }});
  r.push_back({"ATE IQR [m]", [](const EvalResult& e) { return fmt(e.ate.iqr); }});
  r.push_back({"ATE p95 [m]", [](const EvalResult& e) { return fmt(e.ate.p95); }});
  r.push_back({"ATE min [m]", [](const EvalResult& e) { return fmt(e.ate.min); }});
  r.push_back({"ATE max [m]", [](const EvalResult& e) { return fmt(e.ate.max); }});
  r.push_back({"ATE > 1 m [%]", [](const EvalResult& e) { return fmt(100.0 * e.ate.share_above, 2); }});
  r.push_back({"AOE RMSE [deg]", [](const EvalResult& e) { return fmt(e.aoe.rmse, 3); }});
  r.push_back({"RPE trans RMSE [m]", [](const EvalResult& e) { return fmt(e.rpe_translation.rmse); }});
  r.push_back({"RPE trans mean [m]", [](const EvalResult& e) { return fmt(e.rpe_translation.mean); }});
  r.push_back({"RPE rot RMSE [deg]", [](const EvalResult& e) { return fmt(e.rpe_rotation.rmse, 3); }});
  r.push_back({"RPE pairs", [](const EvalResult& e) { return std::to_string(e.rpe_translation.n); }});
  r.push_back({"correct time [s]", [](const EvalResult& e) { return fmt(e.correct_rate.correct_time_s, 3); }});
  r.push_back({"correct rate CR [%]", [](const EvalResult& e) { return fmt(100.0 * e.correct_rate.cr, 2); }});
  return r;
}

std::string rpeDescription(const RpeOptions& o) {
  std::ostringstream os;
  os << "delta " << o.delta << (o.unit == RpeDeltaUnit::kFrames ? " frame(s)" : " m") << (o.all_pairs ? ", all pairs" : "");
  return os.str();
}

std::string settings(const EvalOptions& o) {
  std::ostringstream os;
  os << "alignment " << toString(o.alignment.method);
  if (o.alignment.first_n > 0) os << " (first " << o.alignment.first_n << " pairs)";
  os << ", max diff " << o.association.max_diff_s << " s, offset " << o.association.offset_s << " s, RPE "
     << rpeDescription(o.rpe) << ", CR thresholds " << fmt(o.correct_rate.ate_threshold_m, 3) << " m / "
     << fmt(o.correct_rate.aoe_threshold_deg, 2) << " deg, lost after " << o.correct_rate.max_pose_interval_s << " s";
  return os.str();
}

// JSON has no NaN or infinity: a figure that is not finite is null.
nlohmann::ordered_json jsonNumber(double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nullptr; }

nlohmann::ordered_json jsonStats(const ErrorStats& s) {
  return {{"n", s.n},
          {"rmse", jsonNumber(s.rmse)},
          {"mean", jsonNumber(s.mean)},
          {"median", jsonNumber(s.median)},
          {"std", jsonNumber(s.std)},
          {"min", jsonNumber(s.min)},
          {"max", jsonNumber(s.max)},
          {"iqr", jsonNumber(s.iqr)},
          {"p95", jsonNumber(s.p95)},
          {"share_above", jsonNumber(s.share_above)},
          {"share_threshold", jsonNumber(s.share_threshold)}};
}

}  // namespace

std::string formatTable(const std::vector<EvalResult>& results, const EvalOptions& options) {
  const std::vector<Row> rs = rows();
  std::size_t w0 = 0;
  for (const Row& r : rs) w0 = std::max(w0, r.label.size());
  std::vector<std::size_t> w;
  for (const EvalResult& e : results) {
    std::size_t m = e.name.size();
    for (const Row& r : rs) m = std::max(m, r.value(e).size());
    w.push_back(m);
  }
  std::ostringstream os;
  os << settings(options) << '\n';
  os << std::left << std::setw(static_cast<int>(w0)) << "" << std::right;
  for (std::size_t i = 0; i < results.size(); ++i) os << "  " << std::setw(static_cast<int>(w[i])) << results[i].name;
  os << '\n';
  for (const Row& r : rs) {
    os << std::left << std::setw(static_cast<int>(w0)) << r.label << std::right;
    for (std::size_t i = 0; i < results.size(); ++i) os << "  " << std::setw(static_cast<int>(w[i])) << r.value(results[i]);
    os << '\n';
  }
  return os.str();
}

std::string toMarkdown(const std::vector<EvalResult>& results, const EvalOptions& options) {
  std::ostringstream os;
  os << "Settings: " << settings(options) << ".\n\n| metric |";
  for (const EvalResult& e : results) os << ' ' << e.name << " |";
  os << "\n|---|";
  for (std::size_t i = 0; i < results.size(); ++i) os << "---:|";
  os << '\n';
  for (const Row& r : rows()) {
    os << "| " << r.label << " |";
    for (const EvalResult& e : results) os << ' ' << r.value(e) << " |";
    os << '\n';
  }
  return os.str();
}

std::string toJson(const std::vector<EvalResult>& results, const EvalOptions& options) {
  nlohmann::ordered_json j;
  j["options"] = {{"alignment", toString(options.alignment.method)},
                  {"align_first_n", options.alignment.first_n},
                  {"max_diff_s", jsonNumber(options.association.max_diff_s)},
                  {"offset_s", jsonNumber(options.association.offset_s)},
                  {"rpe_delta", jsonNumber(options.rpe.delta)},
                  {"rpe_unit", options.rpe.unit == RpeDeltaUnit::kFrames ? "frames" : "m"},
                  {"rpe_all_pairs", options.rpe.all_pairs},
                  {"cr_ate_threshold_m", jsonNumber(options.correct_rate.ate_threshold_m)},
                  {"cr_aoe_threshold_deg", jsonNumber(options.correct_rate.aoe_threshold_deg)},
                  {"cr_max_pose_interval_s", jsonNumber(options.correct_rate.max_pose_interval_s)}};
  j["results"] = nlohmann::ordered_json::array();
  for (const EvalResult& e : results) {
    const Eigen::Quaterniond q(e.alignment.R);
    j["results"].push_back(
        {{"name", e.name},
         {"est_poses", e.est_poses},
         {"gt_poses", e.gt_poses},
         {"matched", e.ate.n},
         {"matched_by_index", e.matched_by_index},
         {"warnings", e.warnings},
         {"alignment",
          {{"scale", jsonNumber(e.alignment.scale)},
           {"t", {jsonNumber(e.alignment.t.x()), jsonNumber(e.alignment.t.y()), jsonNumber(e.alignment.t.z())}},
           {"q_xyzw", {jsonNumber(q.x()), jsonNumber(q.y()), jsonNumber(q.z()), jsonNumber(q.w())}}}},
         {"ate_m", jsonStats(e.ate)},
         {"aoe_deg", jsonStats(e.aoe)},
         {"rpe_translation_m", jsonStats(e.rpe_translation)},
         {"rpe_rotation_deg", jsonStats(e.rpe_rotation)},
         {"correct_rate",
          {{"cr", jsonNumber(e.correct_rate.cr)},
           {"cr_tracking", jsonNumber(e.correct_rate.cr_tracking)},
           {"correct_time_s", jsonNumber(e.correct_rate.correct_time_s)},
           {"total_time_s", jsonNumber(e.correct_rate.total_time_s)},
           {"tracking_time_s", jsonNumber(e.correct_rate.tracking_time_s)},
           {"correct_poses", e.correct_rate.correct_poses}}},
         {"gt_path_length_m", jsonNumber(e.gt_path_length_m)}});
  }
  return j.dump(2) + "\n";
}

void writeTextFile(const std::string& path, const std::string& text) {
  // Written beside the target and renamed: a failed write never leaves a
  // truncated file in place of an earlier one.
  const std::string tmp = path + ".partial";
  {
    std::ofstream out(tmp);
    if (!out) throw IoError(path + ": cannot write");
    out << text;
    out.close();
    if (!out) {
      std::remove(tmp.c_str());
      throw IoError(path + ": write failed");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw IoError(path + ": cannot write (rename failed)");
  }
}

}  // namespace stagvio::eval
