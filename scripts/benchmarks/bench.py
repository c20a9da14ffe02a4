#!/usr/bin/python3
"""stagvio benchmark suite: the paper's tables re-measured on simulated data.

One job = one `stagvio sim ... && stagvio run ... && stagvio eval ...` line
that ends by writing one JSON row (rows/<job>.json). The job list runs with
GNU parallel on one machine (`parallel -j2`), on many (`--sshlogin`), or as a
Slurm array (one line per task); finished jobs (their row exists) are skipped,
so an interrupted campaign resumes where it stopped. The reducer turns the
rows into Markdown tables and PNG plots (docs/benchmarks.md, docs/img/).

  scripts/benchmarks/bench.py --suite quick --out /tmp/bq            # run + reduce
  scripts/benchmarks/bench.py --suite reduced --out OUT --emit-jobs > jobs.txt
  parallel -j2 < jobs.txt; scripts/benchmarks/bench.py --suite reduced --out OUT --reduce-only

Determinism: the estimator's wall-clock solver budget (solver.max_solver_time_s)
would make a row depend on the machine's load; every job's config lifts it
(max_solver_time_s: 1000, the iteration bound max_iterations stays 8), so the
same job gives the same row on a busy machine. Only the timing columns (fps,
ms) depend on the machine.

Only the Python standard library is needed to run jobs; the reducer's plots
use matplotlib and numpy when present (Debian python3-matplotlib) and are
skipped otherwise.
"""

import argparse
import json
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
SELF = os.path.abspath(__file__)

MODES = ["stag", "no-stabilization", "no-mask", "baseline"]
# ../shared (docs/benchmarks.md, Table 5): the real video and detector; jobs that need it are left out without it.
SHARED = os.environ.get("STAGVIO_SHARED_DIR") or os.path.join(os.path.dirname(REPO), "shared")
VTEST = os.path.join(SHARED, "data", "opencv-samples", "vtest.avi")
YOLO_FASTEST = os.path.join(SHARED, "models", "yolo-fastest-1.1", "yolo-fastest-1.1.weights")


# ---------------------------------------------------------------- suites
def seq_spec(env, level, seed, duration, motion="drive", width=752, height=480, stereo=False):
    s = {"env": env, "level": level, "seed": seed, "duration": duration, "motion": motion,
         "width": width, "height": height}
    if stereo:
        s["stereo"] = True  # `stagvio sim --stereo`: its cam0 is the mono sequence's, and it runs as a stereo rig
    return s


def seq_name(s):
    return "%s-%s-%s-s%d-%gs-%dx%d%s" % (s["motion"], s["env"], s["level"], s["seed"], s["duration"], s["width"],
                                         s["height"], "-stereo" if s.get("stereo") else "")


def job(table, seq, mode="stag", segmenter="box", n_max=None, d_min=None, k=None, encoder=None):
    j = {"table": table, "seq": seq, "mode": mode, "segmenter": segmenter, "n_max": n_max, "d_min": d_min, "k": k,
         "encoder": encoder}
    parts = [table, seq_name(seq), mode, segmenter]  # a stereo sequence names the job too
    if n_max is not None:
        parts.append("n%d-d%d" % (n_max, d_min))
    if k is not None:
        parts.append("k%d" % k)
    if encoder:
        parts.append("enc-" + encoder)
    j["name"] = "_".join(parts)
    return j


def t5_job(max_frames=0, high_score=None):
    """Table 5: prompt stability on vtest.avi with Yolo-Fastest (`stagvio prompts`); high_score overrides the
    adaptive Kalman tracker's track-birth score."""
    j = {"table": "t5", "video": "vtest", "detector": "yolo-fastest-1.1", "max_frames": max_frames,
         "high_score": high_score, "mode": "prompts", "segmenter": None}
    j["name"] = "t5_vtest_yolo-fastest" + ("_f%d" % max_frames if max_frames else "") + (
        "_hs%g" % high_score if high_score is not None else "")
    return j


def t5_jobs(max_frames=0):
    if not (os.path.exists(VTEST) and os.path.exists(YOLO_FASTEST)):
        print("bench: Table 5 left out: %s or the Yolo-Fastest weights not found (../shared or STAGVIO_SHARED_DIR)"
              % VTEST, file=sys.stderr)
        return []
    # The tracker's defaults, and track births at the detector's own threshold (0.3, config/detect-yolo-fastest.yaml).
    return [t5_job(max_frames), t5_job(max_frames, 0.3)]


def with_stereo(jobs):
    """--stereo: each Table 1 job of mode stag with box masks gets a twin on the stereo version of its sequence."""
    twins = []
    for j in jobs:
        if j["table"] == "t1" and j["mode"] == "stag" and j["segmenter"] == "box" and not j["seq"].get("stereo"):
            twins.append(job("t1", dict(j["seq"], stereo=True), "stag", "box"))
    return jobs + twins


def suite_jobs(suite):
    jobs = []
    if suite == "quick":
        # One Table 1 cell, short and small: what CI runs so that the suite cannot rot.
        s = seq_spec("day", "high", 1, 6.0, width=376, height=240)
        for m in MODES:
            jobs.append(job("t1", s, m))
        return jobs + t5_jobs(max_frames=100)
    if suite == "reduced":
        # What fits on a shared 2-core machine, in priority order (a stopped campaign
        # keeps the first tables complete); docs/benchmarks.md says what was run.
        def t1(motion, envs, segs, modes):
            for env in envs:
                for level in ["none", "high"]:
                    for seed in [1, 2]:
                        s = seq_spec(env, level, seed, 20.0, motion)
                        for seg in segs:
                            if seg != "box" and level != "high":
                                continue
                            for m in modes:
                                jobs.append(job("t1", s, m, seg))
        t1("drive", ["day", "night"], ["box"], MODES)
        t1("flight", ["day"], ["box"], MODES)
        t1("drive", ["day", "night"], ["sam_like", "oracle"], ["stag", "no-stabilization"])
        s = seq_spec("day", "high", 1, 20.0)
        for n in [40, 120, 200]:
            for d in [5, 20, 40]:
                for m in ["stag", "baseline"]:
                    jobs.append(job("t3", s, m, n_max=n, d_min=d))
        t1("flight", ["day"], ["sam_like", "oracle"], ["stag", "no-stabilization"])
        for seed in [1, 2, 3]:
            s = seq_spec("day", "high", seed, 20.0)
            for k in [1, 2, 3, 5, 10]:
                jobs.append(job("t4", s, "stag", "sam_like", k=k))
        # A third seed where the paper's claims are made: level high, box masks, both profiles.
        for motion, envs in [("drive", ["day", "night"]), ("flight", ["day"])]:
            for env in envs:
                s = seq_spec(env, "high", 3, 20.0, motion)
                for m in MODES:
                    jobs.append(job("t1", s, m))
        jobs += t5_jobs()
        # Table 4's timing half: a MobileSAM-size ONNX encoder (random weights, make_models.py), one 10 s sequence.
        s = seq_spec("day", "high", 1, 10.0)
        for k in [1, 2, 3, 5, 10]:
            jobs.append(job("t4t", s, "stag", "sam_onnx", k=k, encoder="mobilesam_size"))
        # Last: the parking environment on the drive, box masks, seeds 1-3.
        t1("drive", ["parking"], ["box"], MODES)
        s = seq_spec("parking", "high", 3, 20.0)
        for m in MODES:
            jobs.append(job("t1", s, m))
        return jobs
    if suite == "extended":
        # `reduced` plus Table 3's whole N_max x D_min grid (72 configurations, the paper's) on the same
        # sequence; the reduced 3x3 is a subset of it, so a campaign folder of `reduced` resumes into this.
        jobs = suite_jobs("reduced")
        names = {j["name"] for j in jobs}
        s = seq_spec("day", "high", 1, 20.0)
        for n in range(40, 201, 20):
            for d in range(5, 41, 5):
                for m in ["stag", "baseline"]:
                    j = job("t3", s, m, n_max=n, d_min=d)
                    if j["name"] not in names:
                        jobs.append(j)
        return jobs
    if suite == "levels":
        # Table 1 at all four levels on one commit: the paper's "spread across levels" per mode,
        # box masks, 20 s, the three environments on both profiles, seeds 1-2 and then seed 3 (in the order
        # they were run, so a campaign folder resumes into the later ones).
        for seeds, profiles in [([1, 2], [("drive", ["day", "night", "parking"]), ("flight", ["day"]),
                                          ("flight", ["night", "parking"])]),
                                ([3], [("drive", ["day", "night", "parking"]), ("flight", ["day", "night", "parking"])])]:
            for motion, envs in profiles:
                for env in envs:
                    for level in ["none", "low", "mid", "high"]:
                        for seed in seeds:
                            s = seq_spec(env, level, seed, 20.0, motion)
                            for m in MODES:
                                jobs.append(job("t1", s, m))
        return jobs
    if suite == "masks":
        # `levels` plus the two stand-ins for the paper's MobileSAM: sam_like and oracle masks
        # for the two masked modes, on the same 72 sequences (a `levels` campaign folder resumes into this).
        jobs = suite_jobs("levels")
        for motion in ["drive", "flight"]:
            for env in ["day", "night", "parking"]:
                for level in ["none", "low", "mid", "high"]:
                    for seed in [1, 2, 3]:
                        s = seq_spec(env, level, seed, 20.0, motion)
                        for seg in ["sam_like", "oracle"]:
                            for m in ["stag", "no-stabilization"]:
                                jobs.append(job("t1", s, m, seg))
        return jobs
    if suite == "flight":
        # Tables 3 and 4 on the flight profile, as `extended` has them on the drive: the
        # 72-configuration N_max x D_min grid on flight day high seed 1 and the K sweep with sam_like masks on
        # seeds 1-3. Not Table 4's timing half: the encoder's cost per image does not depend on the motion.
        for seed in [1, 2, 3]:
            s = seq_spec("day", "high", seed, 20.0, "flight")
            for k in [1, 2, 3, 5, 10]:
                jobs.append(job("t4", s, "stag", "sam_like", k=k))
        s = seq_spec("day", "high", 1, 20.0, "flight")
        for n in range(40, 201, 20):
            for d in range(5, 41, 5):
                for m in ["stag", "baseline"]:
                    jobs.append(job("t3", s, m, n_max=n, d_min=d))
        return jobs
    if suite == "full":
        for motion in ["drive", "flight"]:
            for env in ["day", "night", "parking"]:
                for level in ["none", "low", "mid", "high"]:
                    for seed in [1, 2, 3]:
                        s = seq_spec(env, level, seed, 60.0, motion)
                        for seg in ["box", "sam_like", "oracle"]:
                            for m in MODES:
                                if seg != "box" and m in ("no-mask", "baseline"):
                                    continue  # no masks: the segmenter does not matter
                                jobs.append(job("t1", s, m, seg))
            for env in ["day", "night", "parking"]:
                s = seq_spec(env, "high", 1, 60.0, motion)
                for n in range(40, 201, 20):
                    for d in range(5, 41, 5):
                        for m in ["stag", "baseline"]:
                            jobs.append(job("t3", s, m, n_max=n, d_min=d))
            for env in ["day", "night"]:
                s = seq_spec(env, "high", 1, 60.0, motion)
                for k in [1, 2, 3, 5, 10]:
                    jobs.append(job("t4", s, "stag", "sam_like", k=k))
                    jobs.append(job("t4t", s, "stag", "sam_onnx", k=k, encoder="mobilesam_size"))
        return jobs + t5_jobs()
    raise SystemExit("bench.py: --suite must be quick, reduced, extended, levels, masks, flight or full")


# ---------------------------------------------------------------- job lines
def q(x):
    return shlex.quote(str(x))


def t5_line(j, out, stagvio):
    """detect once (shared by the t5 jobs, under a lock), then `stagvio prompts` on the replayed detections."""
    det_dir = os.path.join(out, "seq", "vtest-yolo-fastest" + ("-f%d" % j["max_frames"] if j["max_frames"] else ""))
    dets = os.path.join(det_dir, "detections.csv")
    run_dir = os.path.join(out, "runs", j["name"])
    row = os.path.join(out, "rows", j["name"] + ".json")
    frames = ["--max-frames", j["max_frames"]] if j["max_frames"] else []
    mkcfg = lambda path, extra: " ".join(q(a) for a in ["/usr/bin/python3", SELF, "t5config", "--out", path] + extra)
    det = [stagvio, "detect", "--config", os.path.join(det_dir, "detect.yaml"), "--video", VTEST, "--out", dets,
           "--quiet"] + frames
    det_cmd = "mkdir -p %s && flock %s sh -c %s" % (
        q(det_dir), q(det_dir + ".lock"),
        q("test -f %s/.done || { %s && %s > %s/detect.log 2>&1 && touch %s/.done; }" % (
            q(det_dir), mkcfg(os.path.join(det_dir, "detect.yaml"), []), " ".join(q(a) for a in det), q(det_dir),
            q(det_dir))))
    cfg = os.path.join(run_dir, "config.yaml")
    hs = ["--high-score", j["high_score"]] if j["high_score"] is not None else []
    pr = [stagvio, "prompts", "--config", cfg, "--video", VTEST, "--detections", dets, "--class-id", "0", "--json",
          os.path.join(run_dir, "prompts.json"), "--quiet"] + frames
    rowc = ["/usr/bin/python3", SELF, "row", "--job", json.dumps(j, sort_keys=True), "--run", run_dir, "--out", row]
    return "%s && mkdir -p %s && %s && %s > %s 2>&1; %s" % (
        det_cmd, q(run_dir), mkcfg(cfg, hs), " ".join(q(a) for a in pr), q(os.path.join(run_dir, "prompts.log")),
        " ".join(q(a) for a in rowc))


def make_t5_config(a):
    """The shipped detector config with the shared paths made absolute (and the tracker override)."""
    with open(os.path.join(REPO, "config", "detect-yolo-fastest.yaml")) as f:
        text = f.read().replace("../../shared/", os.path.abspath(SHARED) + "/")
    if a.high_score is not None:
        text = text.rstrip() + "\n  prompt_tracker:\n    type: adaptive_kalman\n    adaptive_kalman: { high_score: %g }\n" % (
            a.high_score)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as f:
        f.write(text)


def job_line(j, out, stagvio):
    if j["table"] == "t5":
        return t5_line(j, out, stagvio)
    s = j["seq"]
    seq_dir = os.path.join(out, "seq", seq_name(s))
    run_dir = os.path.join(out, "runs", j["name"])
    row = os.path.join(out, "rows", j["name"] + ".json")
    sim = [stagvio, "sim", "--env", s["env"], "--level", s["level"], "--seed", s["seed"], "--duration",
           s["duration"], "--motion", s["motion"], "--width", s["width"], "--height", s["height"], "--quiet",
           "--out", seq_dir]
    # From rest (2 s still, 3 s launch), so that the estimator initializes without ground truth.
    sim += ["--still", "2", "--launch", "3"]
    if s.get("stereo"):
        sim += ["--stereo"]
    # Sequences are shared by jobs: the first job to come writes it, under a lock.
    sim_cmd = "mkdir -p %s && flock %s sh -c %s" % (
        q(os.path.join(out, "seq")), q(seq_dir + ".lock"),
        q("test -f %s/.done || { %s && touch %s/.done; }" % (q(seq_dir), " ".join(q(a) for a in sim), q(seq_dir))))
    if j.get("encoder") == "mobilesam_size":
        # The timing-only encoder is generated (python3-onnx), never downloaded; once per campaign, under a lock.
        mdir = os.path.join(out, "models")
        sim_cmd += " && mkdir -p %s && flock %s sh -c %s" % (q(mdir), q(mdir + ".lock"), q(
            "test -f %s/mobilesam_size_encoder.onnx || /usr/bin/python3 %s %s > %s/make_models.log 2>&1" % (
                q(mdir), q(os.path.join(HERE, "make_models.py")), q(mdir), q(mdir))))
    cfg = os.path.join(run_dir, "config.yaml")
    mk = ["/usr/bin/python3", SELF, "config", "--seq", seq_dir, "--out", cfg, "--segmenter", j["segmenter"]]
    for key in ["n_max", "d_min", "k", "encoder"]:
        if j[key] is not None:
            mk += ["--" + key.replace("_", "-"), j[key]]
    run = [stagvio, "run", seq_dir, "--config", cfg, "--mode", j["mode"], "--out", run_dir, "--quiet"]
    gt = os.path.join(seq_dir, "mav0", "state_groundtruth_estimate0", "data.csv")
    est = os.path.join(run_dir, "trajectory.tum")
    ev = lambda align: [stagvio, "eval", "--gt", gt, "--est", est, "--align", align, "--cr-ate-threshold", "1",
                        "--cr-rot-threshold", "30", "--quiet", "--json", os.path.join(run_dir, "eval_%s.json" % align)]
    rowc = ["/usr/bin/python3", SELF, "row", "--job", json.dumps(j, sort_keys=True), "--run", run_dir, "--out", row]
    return "%s && %s && %s > %s 2>&1 && { %s; %s; } > %s 2>&1; %s" % (
        sim_cmd, " ".join(q(a) for a in mk), " ".join(q(a) for a in run), q(os.path.join(run_dir, "run.log")),
        " ".join(q(a) for a in ev("se3")), " ".join(q(a) for a in ev("sim3")), q(os.path.join(run_dir, "eval.log")),
        " ".join(q(a) for a in rowc))


# ---------------------------------------------------------------- per-job config
def make_config(a):
    """The sequence's own config (true calibration) with a stagvio section for this job."""
    src = os.path.join(a.seq, "config.yaml")
    with open(src) as f:
        text = f.read()
    head = text.split("\nstagvio:")[0].rstrip() + "\n"
    seq = os.path.abspath(a.seq)
    # A stereo sequence's cam1_calib is relative to its config.yaml; the job's config lives in the run folder.
    head = re.sub(r"^cam1_calib:[ \t]*(\S+)", lambda m: "cam1_calib: " + os.path.join(seq, m.group(1)), head,
                  flags=re.M)
    lines = ["stagvio:",
             "  detector:",
             "    type: replay",
             "    replay: { file: %s/mav0/stagvio/detections.csv }" % seq,
             "  segmenter:"]
    seg = a.segmenter
    if a.encoder == "mobilesam_size":
        # Timing only: a SAM-family encoder of MobileSAM's size, random weights (make_models.py).
        enc = os.path.join(os.path.dirname(os.path.abspath(a.out)), "..", "..", "models")
        lines += ["    type: sam_onnx",
                  "    sam_onnx: { encoder: %s/mobilesam_size_encoder.onnx, decoder: %s/tiny_sam_decoder.onnx }" % (
                      os.path.abspath(enc), os.path.join(REPO, "tests", "models"))]
    else:
        lines += ["    type: %s" % seg]
    lines += ["    oracle: { instances_dir: %s/mav0/cam0/instances }" % seq]
    if a.n_max is not None:
        lines += ["  redistributor:",
                  "    anms: { max_features: %d, min_distance_px: %g }" % (a.n_max, a.d_min),
                  "    vins: { max_features: %d, min_distance_px: %g }" % (a.n_max, a.d_min)]
    lines += ["  estimator:",
              "    type: sliding_window",
              # No wall-clock budget: the same job gives the same row on a busy machine.
              "    sliding_window: { solver: { max_solver_time_s: 1000 } }"]
    if a.k is not None:
        lines += ["  pipeline: { encoder_interval: %d, adaptive_reencode: 0 }" % a.k]
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as f:
        f.write(head + "\n# bench.py: the job's stagvio section\n" + "\n".join(lines) + "\n")


# ---------------------------------------------------------------- row
def git_commit():
    try:
        c = subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                           check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", REPO, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return c + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def encoder_runs(run_dir):
    """From diagnostics.csv: frames whose encoder ran and their mean encode time (the per-frame mean of
    summary.json averages over every frame)."""
    n, ms = 0, 0.0
    try:
        with open(os.path.join(run_dir, "diagnostics.csv")) as f:
            head = f.readline().lstrip("#").strip().split(",")
            ie, im = head.index("encoder_ran"), head.index("encode_ms")
            for line in f:
                v = line.split(",")
                if len(v) > max(ie, im) and v[ie].strip() not in ("0", ""):
                    n += 1
                    ms += float(v[im])
    except (OSError, ValueError):
        return None
    return {"runs": n, "ms_per_run": ms / n if n else 0.0}


def make_row(a):
    j = json.loads(a.job)
    row = dict(j)
    row["commit"] = git_commit()
    if j["table"] == "t5":
        p = load(os.path.join(a.run, "prompts.json"))
        row["status"] = "ok" if p else "run_failed"
        if p:
            row["prompts"] = p
            # The detector ran in the shared detect step (prompts replays it): its time is in that log.
            log = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(a.run))), "seq", "vtest-yolo-fastest" + (
                "-f%d" % j["max_frames"] if j["max_frames"] else ""), "detect.log")
            try:
                with open(log) as f:
                    m = re.search(r"mean_ms/frame=([0-9.]+)", f.read())
                if m:
                    p["detect_ms_per_frame"] = float(m.group(1))
            except OSError:
                pass
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        with open(a.out + ".tmp", "w") as f:
            json.dump(row, f, sort_keys=True)
        os.replace(a.out + ".tmp", a.out)
        return
    summ = load(os.path.join(a.run, "summary.json"))
    if summ is None:
        row["status"] = "run_failed"
    else:
        row["summary"] = summ
        row["status"] = "ok"
        for align in ["se3", "sim3"]:
            e = load(os.path.join(a.run, "eval_%s.json" % align))
            if e is None or not e.get("results"):
                row["status"] = "no_trajectory"
                continue
            r = e["results"][0]
            row["ate_" + align] = r["ate_m"]
            row["cr_" + align] = r["correct_rate"]["cr"]
            row["scale_" + align] = r["alignment"]["scale"]
    if row["status"] == "ok":
        row["per_frame_ate_se3"] = per_frame_ate(a.run, j)
    if j["table"] in ("t4", "t4t"):
        row["encoder_runs"] = encoder_runs(a.run)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(row, f, sort_keys=True)
    os.replace(tmp, a.out)  # a row exists only when complete: resumability


def read_tum(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = line.split()
            out.append((float(v[0]), float(v[1]), float(v[2]), float(v[3])))
    return out


def read_gt(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = line.split(",")
            out.append((int(v[0]) * 1e-9, float(v[1]), float(v[2]), float(v[3])))
    return out


def per_frame_ate(run_dir, j):
    """SE(3)-aligned per-frame position errors (for the violin plots), numpy-free Umeyama via stagvio eval:
    the aligned transform from eval_se3.json applied to the estimate, matched to the nearest GT stamp."""
    e = load(os.path.join(run_dir, "eval_se3.json"))
    if e is None:
        return []
    al = e["results"][0]["alignment"]
    x, y, z, w = al["q_xyzw"]
    R = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    t, s = al["t"], al["scale"]
    seq_dir = os.path.join(os.path.dirname(os.path.dirname(run_dir)), "seq", seq_name(j["seq"]))
    gt = read_gt(os.path.join(seq_dir, "mav0", "state_groundtruth_estimate0", "data.csv"))
    est = read_tum(os.path.join(run_dir, "trajectory.tum"))
    errs, gi = [], 0
    for (ts, px, py, pz) in est:
        while gi + 1 < len(gt) and abs(gt[gi + 1][0] - ts) <= abs(gt[gi][0] - ts):
            gi += 1
        if abs(gt[gi][0] - ts) > 0.01:
            continue
        p = [s * (R[r][0] * px + R[r][1] * py + R[r][2] * pz) + t[r] for r in range(3)]
        g = gt[gi][1:]
        errs.append(round(math.sqrt(sum((p[r] - g[r]) ** 2 for r in range(3))), 5))
    return errs


# ---------------------------------------------------------------- runner
_last = [None, 0.0]


def progress(out, jobs, done0, start):
    done = sum(1 for j in jobs if os.path.exists(os.path.join(out, "rows", j["name"] + ".json")))
    if not sys.stderr.isatty() and done == _last[0] and time.time() - _last[1] < 60:
        return  # a log gets a line per finished job (and one a minute), a terminal a live line
    _last[0], _last[1] = done, time.time()
    el = time.time() - start
    new = done - done0
    eta = el / new * (len(jobs) - done) if new > 0 else float("nan")
    end = "\r" if sys.stderr.isatty() else "\n"
    print("bench: %d/%d jobs done, %.0f s elapsed, ~%.0f s left   " % (done, len(jobs), el, eta), end=end,
          file=sys.stderr, flush=True)


def run_jobs(jobs, out, stagvio, n_jobs):
    todo = [j for j in jobs if not os.path.exists(os.path.join(out, "rows", j["name"] + ".json"))]
    done0 = len(jobs) - len(todo)
    print("bench: %d jobs, %d finished earlier, %d to run (-j%d)" % (len(jobs), done0, len(todo), n_jobs),
          file=sys.stderr)
    if not todo:
        return 0
    lines = [job_line(j, out, stagvio) for j in todo]
    os.makedirs(out, exist_ok=True)
    start = time.time()
    par = shutil.which("parallel")
    if par:
        jf = os.path.join(out, "jobs.todo")
        with open(jf, "w") as f:
            f.write("\n".join(lines) + "\n")
        # GNU parallel runs the lines (--joblog +FILE appends each job's wall time); the progress
        # line counts the rows as they appear.
        log = os.path.join(out, "joblog.txt")
        p = subprocess.Popen([par, "--will-cite", "-j", str(n_jobs), "--joblog", "+" + log, "--arg-file", jf],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        while p.poll() is None:
            time.sleep(2)
            progress(out, jobs, done0, start)
        rc = p.returncode
        progress(out, jobs, done0, start)
        print(file=sys.stderr)
    else:
        rc = 0
        for line in lines:
            progress(out, jobs, done0, start)
            rc |= subprocess.call(line, shell=True)
        progress(out, jobs, done0, start)
        print(file=sys.stderr)
    print("bench: ran %d jobs in %.0f s" % (len(todo), time.time() - start), file=sys.stderr)
    missing = [j["name"] for j in todo if not os.path.exists(os.path.join(out, "rows", j["name"] + ".json"))]
    if missing:
        print("bench: %d jobs wrote no row (see runs/<job>/*.log): %s" % (len(missing), " ".join(missing[:5])),
              file=sys.stderr)
    return 1 if missing else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd")
    c = sub.add_parser("config", help="(job step) write a job's config")
    c.add_argument("--seq", required=True)
    c.add_argument("--out", required=True)
    c.add_argument("--segmenter", default="box")
    c.add_argument("--n-max", dest="n_max", type=int)
    c.add_argument("--d-min", dest="d_min", type=float)
    c.add_argument("--k", type=int)
    c.add_argument("--encoder")
    t5 = sub.add_parser("t5config", help="(job step) write a Table 5 job's config")
    t5.add_argument("--out", required=True)
    t5.add_argument("--high-score", dest="high_score", type=float)
    r = sub.add_parser("row", help="(job step) write a job's JSON row")
    r.add_argument("--job", required=True)
    r.add_argument("--run", required=True)
    r.add_argument("--out", required=True)
    ap.add_argument("--suite", default="quick", help="quick | reduced | extended | levels | masks | flight | full")
    ap.add_argument("--out", help="campaign folder: seq/, runs/, rows/")
    ap.add_argument("--stagvio", default=os.path.join(REPO, "build", "stagvio"))
    ap.add_argument("--jobs", type=int, default=1, help="jobs at a time (GNU parallel -j)")
    ap.add_argument("--fresh", action="store_true", help="delete OUT first (no resume)")
    ap.add_argument("--emit-jobs", action="store_true", help="print the unfinished jobs' lines and exit")
    ap.add_argument("--reduce-only", action="store_true", help="only write the tables and plots")
    ap.add_argument("--doc", help="Markdown file to write (default: OUT/benchmarks.md)")
    ap.add_argument("--img", help="folder for the PNG plots (default: OUT/img)")
    ap.add_argument("--title", default=None, help="what was run, for the document's header")
    ap.add_argument("--stereo", action="store_true", help="Table 1 gets a column `stag-stereo`: every stag job with "
                    "box masks also runs on the stereo version of its sequence (`stagvio sim --stereo`)")
    ap.add_argument("--tables", help="only these tables' jobs (comma-separated: t1,t3,t4,t4t,t5); the reducer then "
                    "writes them into their own marked section of --doc, leaving the suite's section alone")
    a = ap.parse_args()
    if a.cmd == "config":
        return make_config(a)
    if a.cmd == "t5config":
        return make_t5_config(a)
    if a.cmd == "row":
        return make_row(a)
    if not a.out:
        ap.error("--out is required")
    out = os.path.abspath(a.out)
    if a.fresh and os.path.isdir(out):
        shutil.rmtree(out)
    jobs = suite_jobs(a.suite)
    if a.stereo:
        jobs = with_stereo(jobs)
    section = None
    if a.tables:
        section = ",".join(sorted(set(a.tables.split(","))))
        jobs = [j for j in jobs if j["table"] in section.split(",")]
    stagvio = os.path.abspath(a.stagvio)
    if a.emit_jobs:
        for j in jobs:
            if not os.path.exists(os.path.join(out, "rows", j["name"] + ".json")):
                print(job_line(j, out, stagvio))
        return 0
    rc = 0
    if not a.reduce_only:
        if not os.access(stagvio, os.X_OK):
            raise SystemExit("bench.py: no stagvio binary at %s (--stagvio)" % stagvio)
        rc = run_jobs(jobs, out, stagvio, a.jobs)
    sys.path.insert(0, HERE)
    import reduce as reducer
    # The document names the campaign folder OUT: a generated page holds no path of the machine it ran on.
    cmd = "scripts/benchmarks/bench.py --suite %s%s%s --out OUT" % (a.suite, " --stereo" if a.stereo else "",
                                                                  " --tables " + section if section else "")
    reducer.write(out, jobs, a.doc or os.path.join(out, "benchmarks.md"), a.img or os.path.join(out, "img"), cmd,
                  a.suite, a.title, section)
    return rc


if __name__ == "__main__":
    sys.exit(main() or 0)
