// `stagvio prompts`: prompt stability on real video (the benchmark's Table 5).
// Runs the configured detector (or replays `stagvio detect`'s file) over a
// video or image folder, feeds the detections to the raw pass-through and to
// the configured prompt tracker (with and without the image-motion hint),
// and writes one JSON row of stability, fragmentation and coverage
// (tracking/prompt_stability.hpp defines every figure).

#include <chrono>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "commands.hpp"
#include "frame_source.hpp"
#include "stagvio/detection/replay_detector.hpp"
#include "stagvio/pipeline/config.hpp"
#include "stagvio/pipeline/stage_factory.hpp"
#include "stagvio/tracking/camera_motion.hpp"
#include "stagvio/tracking/passthrough_prompt_tracker.hpp"
#include "stagvio/tracking/prompt_quality.hpp"
#include "stagvio/tracking/prompt_stability.hpp"

namespace stagvio::cli {

namespace {

namespace fs = std::filesystem;

struct PromptsArgs {
  std::string config, detections, json, prompts_csv;
  FrameSourceArgs input;
  int class_id = -1;
  double cover_min_iou = 0.3;
  tracking::DetectionLinkOptions link;
  tracking::PromptStabilityOptions stability;
  bool quiet = false;
};

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct Variant {
  std::string name, tracker;
  bool chain = false;  // frame-local ids: chain by IoU
  std::vector<Prompts> frames;
  double ms = 0.0;
};

std::string num(double v, int digits = 4) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

int runPrompts(const PromptsArgs& a) {
  requireOneInput(a.input);
  throwIfError(a.link.validate());
  throwIfError(a.stability.validate());
  if (!a.json.empty()) checkOutputFile("--json", a.json);
  if (!a.prompts_csv.empty()) checkOutputFile("--prompts-csv", a.prompts_csv);
  const Config config = loadConfig(a.config);
  refuseOutputCollisions({{"--json", a.json}, {"--prompts-csv", a.prompts_csv}},
                         {{"--config", a.config}, {"--detections", a.detections},
                          {"config's replay file", config.replay_detections_file}, {"--video", a.input.video}});
  for (const std::string* in : {&a.input.images, &a.input.dataset}) {
    for (const std::string* out : {&a.json, &a.prompts_csv}) {
      if (!in->empty() && !out->empty()) refuseInsideInput(out == &a.json ? "--json" : "--prompts-csv", *out, *in);
    }
  }
  std::unique_ptr<detection::IDetector> detector;
  if (!a.detections.empty()) {
    detector = std::make_unique<detection::ReplayDetector>(a.detections);
  } else {
    if (config.detector_type == "none") {
      throw ConfigError(a.config + ": key 'stagvio.detector.type': is 'none'; configure a detector or give --detections");
    }
    detector = makeDetector(config);
  }
  FrameSource src;
  openFrameSource(a.input, &src);

  // Variants: raw detections; the configured tracker as `stagvio run` uses it on a
  // camera without IMU (no camera-motion hint); and with the image-motion hint
  // (stagvio.pipeline.image_motion_fallback).
  std::vector<Variant> v(1);
  v[0].name = "raw";
  v[0].tracker = "passthrough";
  v[0].chain = true;
  tracking::PassthroughPromptTracker raw;
  std::unique_ptr<tracking::IPromptTracker> stab = makePromptTracker(config), stab_hint = makePromptTracker(config);
  const bool filtered = stab->name() != "passthrough";
  v.push_back(Variant{"stabilized", stab->name(), !filtered, {}, 0.0});
  if (filtered) v.push_back(Variant{"stabilized_image_hint", stab_hint->name(), false, {}, 0.0});
  tracking::ImageMotionEstimator motion;

  std::vector<Detections> dets;
  double detect_ms = 0.0, motion_ms = 0.0;
  int hints = 0, width = 0, height = 0, frames_with_detections = 0;
  const int total = a.input.max_frames > 0 && (src.total() <= 0 || a.input.max_frames < src.total()) ? a.input.max_frames : src.total();
  for (std::size_t i = 0;; ++i) {
    if (a.input.max_frames > 0 && static_cast<int>(i) >= a.input.max_frames) break;
    ImageFrame f;
    if (!readFrame(src, i, false, &f)) break;
    const cv::Size size = f.image.size();
    width = size.width;
    height = size.height;
    auto t0 = Clock::now();
    Detections d;
    const Detections all = detector->detect(f);
    frames_with_detections += all.empty() ? 0 : 1;
    for (const Detection& x : all)
      if (a.class_id < 0 || x.class_id == a.class_id) d.push_back(x);
    detect_ms += msSince(t0);
    dets.push_back(d);
    t0 = Clock::now();
    v[0].frames.push_back(raw.update(f.stamp, size, d));
    v[0].ms += msSince(t0);
    t0 = Clock::now();
    v[1].frames.push_back(stab->update(f.stamp, size, d));
    v[1].ms += msSince(t0);
    if (filtered) {
      t0 = Clock::now();
      cv::Mat grey = f.image;
      if (grey.channels() == 3) cv::cvtColor(grey, grey, cv::COLOR_BGR2GRAY);
      Eigen::Matrix3d H;
      if (motion.update(grey, &H)) {
        stab_hint->setCameraMotion(H);
        ++hints;
      }
      motion_ms += msSince(t0);
      t0 = Clock::now();
      v[2].frames.push_back(stab_hint->update(f.stamp, size, d));
      v[2].ms += msSince(t0);
    }
    if (!a.quiet && (i + 1) % 50 == 0) {
      std::cerr << "\rstagvio prompts: " << (i + 1);
      if (total > 0) std::cerr << '/' << total;
      std::cerr << " frames" << std::flush;
    }
  }
  if (!a.quiet) std::cerr << '\n';
  const int n = static_cast<int>(dets.size());
  if (n == 0) throw IoError("no frame could be read from the input");
  // A replay matches frames by exact stamp: another --fps or input than `stagvio detect`'s would
  // silently give no detections at all.
  const auto* replay = dynamic_cast<const detection::ReplayDetector*>(detector.get());
  if (replay != nullptr && replay->framesInFile() > 0 && frames_with_detections == 0) {
    throw InvalidArgumentError("--detections: no frame stamp of the input matches '" + a.detections +
                               "' (give the same input and --fps as `stagvio detect`)");
  }

  const tracking::DetectionLinks ref = tracking::linkDetections(dets, a.link);
  long n_dets = 0;
  for (const Detections& d : dets) n_dets += static_cast<long>(d.size());

  // Figures rounded as printed (num's digits): the JSON is read by people too.
  const auto r = [](double x, int digits = 4) { return std::stod(num(x, digits)); };
  nlohmann::ordered_json js;
  js["input"] = a.input.input();
  js["config"] = a.config;
  js["detector"] = detector->name();
  js["class_id"] = a.class_id;
  js["frames"] = n;
  js["image_width"] = width;
  js["image_height"] = height;
  js["fps"] = r(src.fps, 3);
  js["detections"] = n_dets;
  js["detections_per_frame"] = r(static_cast<double>(n_dets) / n);
  js["detect_ms_per_frame"] = r(detect_ms / n, 3);
  js["image_motion_ms_per_frame"] = r(motion_ms / n, 3);
  js["image_motion_hints"] = hints;
  js["reference"] = {{"links", ref.links},
                     {"detected_object_frames", ref.detected_object_frames},
                     {"gap_object_frames", ref.gap_object_frames},
                     {"link_min_iou", r(a.link.min_iou, 3)},
                     {"link_max_gap", a.link.max_gap},
                     {"link_min_detections", a.link.min_detections},
                     {"cover_min_iou", r(a.cover_min_iou, 3)}};
  js["chain_min_iou"] = r(a.stability.chain_min_iou, 3);
  js["variants"] = nlohmann::ordered_json::object();
  std::cout << "stagvio prompts: " << n << " frames, " << num(static_cast<double>(n_dets) / n, 2)
            << " detections/frame (" << detector->name() << "), reference: " << ref.links << " links, "
            << ref.detected_object_frames << " detected + " << ref.gap_object_frames << " gap object-frames\n";
  tracking::PromptQualityOptions qo;
  qo.min_iou = a.cover_min_iou;
  for (std::size_t k = 0; k < v.size(); ++k) {
    const tracking::PromptStability s = tracking::measurePromptStability(v[k].frames, v[k].chain, a.stability);
    tracking::PromptQualityComparison cmp(qo);
    for (int i = 0; i < n; ++i) {
      throwIfError(cmp.addFrame(ref.frames[static_cast<std::size_t>(i)], dets[static_cast<std::size_t>(i)],
                                v[k].frames[static_cast<std::size_t>(i)]));
    }
    const tracking::PromptQualityComparisonResult q = cmp.result();
    const double per_link = ref.links > 0 ? static_cast<double>(s.tracks) / ref.links : 0.0;
    js["variants"][v[k].name] = {{"tracker", v[k].tracker},
                                 {"center_jitter_px", r(s.center_jitter_px)},
                                 {"center_jitter_rel", r(s.center_jitter_rel)},
                                 {"size_jitter_pct", r(s.size_jitter_pct)},
                                 {"jitter_samples", s.samples},
                                 {"tracks", s.tracks},
                                 {"mean_track_length", r(s.mean_track_length, 3)},
                                 {"tracks_per_link", r(per_link)},
                                 {"prompts", s.prompts},
                                 {"coverage", r(q.prompts.availability)},
                                 {"gap_frames", q.detector_missed},
                                 {"gap_coverage", r(q.bridging_rate)},
                                 {"mean_iou_vs_reference", r(q.prompts.mean_iou)},
                                 {"off_reference_prompt_rate", r(q.prompts.false_prompt_rate)},
                                 {"tracker_ms_per_frame", r(v[k].ms / n, 4)}};
    std::cout << "  " << std::left << std::setw(22) << v[k].name << " centre jitter " << num(s.center_jitter_px, 2)
              << " px (" << num(s.center_jitter_rel, 3) << " h), size jitter " << num(s.size_jitter_pct, 1)
              << " %, " << s.tracks << " tracks (" << num(per_link, 2) << " per link, mean length "
              << num(s.mean_track_length, 1) << "), coverage " << num(100.0 * q.prompts.availability, 1)
              << " % (gaps " << num(100.0 * q.bridging_rate, 1) << " %)\n";
  }
  if (!a.prompts_csv.empty()) {
    StagedFiles staged;  // renamed into place: a hard link is replaced, not written through
    std::ofstream csv(staged.add(a.prompts_csv));
    csv << "#frame,variant,track_id,status,cx [px],cy [px],w [px],h [px]\n";
    for (const Variant& x : v)
      for (int i = 0; i < n; ++i)
        for (const Prompt& p : x.frames[static_cast<std::size_t>(i)])
          csv << i << ',' << x.name << ',' << p.track_id << ',' << toString(p.status) << ',' << num(p.box.cx, 2) << ','
              << num(p.box.cy, 2) << ',' << num(p.box.w, 2) << ',' << num(p.box.h, 2) << '\n';
    for (int i = 0; i < n; ++i)
      for (const tracking::GroundTruthBox& g : ref.frames[static_cast<std::size_t>(i)])
        csv << i << ",reference," << g.object_id << ",reference," << num(g.box.cx, 2) << ',' << num(g.box.cy, 2) << ','
            << num(g.box.w, 2) << ',' << num(g.box.h, 2) << '\n';
    csv.close();
    if (!csv) throw IoError("--prompts-csv: cannot write '" + a.prompts_csv + "'");
    staged.commit();
  }
  if (!a.json.empty()) {
    const fs::path out_path(a.json);
    std::error_code ec;
    if (out_path.has_parent_path()) fs::create_directories(out_path.parent_path(), ec);
    StagedFiles staged;
    std::ofstream out(staged.add(out_path));
    out << js.dump(2) << '\n';
    out.close();
    if (!out) throw IoError("--json: cannot write '" + a.json + "'");
    staged.commit();
  }
  return 0;
}

}  // namespace

void registerPromptsCommand(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<PromptsArgs>();
  CLI::App* cmd = app.add_subcommand(
      "prompts",
      "Prompt stability on a real video: raw detections vs the configured prompt tracker (jitter, fragmentation, "
      "coverage; docs/benchmarks.md, Table 5)");
  cmd->add_option("--config", a->config, "Config file: stagvio.detector (unless --detections) and stagvio.prompt_tracker")
      ->required()
      ->check(CLI::ExistingFile);
  addFrameSourceOptions(cmd, &a->input);
  cmd->add_option("--detections", a->detections,
                  "Replay this detection file (`stagvio detect --out`, same input and --fps) instead of running the detector")
      ->check(CLI::ExistingFile);
  cmd->add_option("--json", a->json, "Write the figures as one JSON object here");
  cmd->add_option("--prompts-csv", a->prompts_csv, "Write every variant's prompts and the reference boxes, one per line");
  cmd->add_option("--class-id", a->class_id, "Keep only detections of this class (COCO 0 = person; -1: all)")
      ->capture_default_str();
  cmd->add_option("--link-min-iou", a->link.min_iou, "Reference: IoU that continues a detection link")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str();
  cmd->add_option("--link-max-gap", a->link.max_gap, "Reference: undetected frames a link may bridge")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--link-min-detections", a->link.min_detections, "Reference: links with fewer detections are dropped")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--cover-min-iou", a->cover_min_iou, "A prompt covers a reference box at IoU >= this")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str();
  cmd->add_option("--chain-min-iou", a->stability.chain_min_iou, "Raw detections are chained frame to frame at IoU >= this")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str();
  cmd->add_flag("--quiet", a->quiet, "No progress output");
  cmd->callback([a, exit_code] { *exit_code = runPrompts(*a); });
}

}  // namespace stagvio::cli
