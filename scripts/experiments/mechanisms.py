#!/usr/bin/python3
"""What each dynamic-scene mechanism does to unmasked and masked VIO.

  mechanisms.py BIN WORK [--motion flight] [--env day] [--seeds 11,12,13] [--duration 40]
                [--imu datasheet|vibration] [--modes baseline,stag] [--peer] [--sim-args "..."]
                [--segmenter box|oracle|sam_like] [--level L] [--scenarios a,b+c]

For every scenario of `stagvio sim --scenario` (and `none`, the reference),
alone on level `none` (or --level), and every seed: simulates the sequence, runs each mode
with the benchmark suite's per-job config (no wall-clock solver budget, so the
figures do not depend on the machine's load), evaluates SE3 ATE, and prints a
Markdown table: dynamic-pixel fraction (mean / max over frames), the share of
the estimator's features that sit on moving objects in `baseline` (mean /
peak frame), and each mode's SE3 ATE as mean over seeds (min-max) with the
ratio to its own `none` figure.

--imu vibration simulates (and declares) the IMU of a multirotor without
vibration damping (accel 0.08 m/s^2/sqrt(Hz), gyro 0.004 rad/s/sqrt(Hz),
VINS-Mono's tuning for EuRoC) instead of the datasheet IMU.

--sim-args passes more `stagvio sim` options (e.g. "--still 3 --launch 3
--wheel-sigma 0.05" for a drive with wheel speeds); a hash of them becomes
part of the cached sequence's name.

--peer adds OpenVINS (GPL-3, never part of stagvio) through a peer harness
kept outside the repository (PEER_DIR: its run.sh SEQ OUT CONFIG builds no
part of stagvio and writes OUT/trajectory.tum; OV_ROOT: the folder its
build.sh built OpenVINS in); configs F on flights, A on drives. Runs are cached in WORK; a run
that fails, or whose ATE exceeds 10 m (diverged), is counted as failed in its
cell and left out of the mean. Standard library only.
"""

import argparse
import csv
import hashlib
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
BENCH = os.path.join(REPO, "scripts", "benchmarks", "bench.py")
SCENARIOS = ["none", "close_pass", "departure", "follow", "cross_traffic"]
IMU = {"datasheet": [], "vibration": ["--accel-noise", "0.08", "--gyro-noise", "0.004"]}


def sh(cmd, log):
    with open(log, "w") as f:
        return subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT).returncode == 0


def sequence(a, scenario, seed):
    extra = a.sim_args.split()
    tag = "-" + hashlib.sha1(" ".join(extra).encode()).hexdigest()[:8] if extra else ""
    name = "%s-%s-%s-%s-s%d-%gs-%s%s" % (a.motion, a.env, a.level, scenario, seed, a.duration, a.imu, tag)
    d = os.path.join(a.work, "seq", name)
    if not os.path.exists(os.path.join(d, ".done")):
        os.makedirs(d, exist_ok=True)
        cmd = [a.bin, "sim", "--motion", a.motion, "--env", a.env, "--level", a.level, "--duration", str(a.duration),
               "--seed", str(seed), "--quiet", "--out", d] + IMU[a.imu] + extra
        if scenario != "none":
            cmd += ["--scenario", scenario.replace("+", ",")]
        if not sh(cmd, d + ".log"):
            sys.exit("stagvio sim failed, see " + d + ".log")
        open(os.path.join(d, ".done"), "w").close()
    return name, d


def config(a, seq):
    """The benchmark suite's per-job config for this sequence and --segmenter."""
    path = os.path.join(seq, "bench-%s.yaml" % a.segmenter)
    if not os.path.exists(path):
        subprocess.run(["/usr/bin/python3", BENCH, "config", "--seq", seq, "--out", path, "--segmenter",
                        a.segmenter], check=True)
    return path


def frames_fraction(seq):
    with open(os.path.join(seq, "mav0", "stagvio", "frames.csv")) as f:
        fr = [float(r[1]) for r in csv.reader(f) if r and not r[0].startswith("#")]
    return statistics.mean(fr), max(fr)


def run(a, name, seq, mode):
    tag = "" if a.segmenter == "box" or mode in ("baseline", "openvins") else "-" + a.segmenter
    out = os.path.join(a.work, "runs", name + "-" + mode + tag)
    ev = os.path.join(out, "se3.json")
    failed = os.path.join(out, "FAILED")  # a deterministic failure is not rerun
    if os.path.exists(failed):
        return None
    if not os.path.exists(ev):
        os.makedirs(out, exist_ok=True)
        if mode == "openvins":
            peer = os.environ["PEER_DIR"]
            # The harness's configs: F for flights (a 1 s rest before take-off), A for drives.
            ok = sh(["bash", os.path.join(peer, "run.sh"), seq, out, "F" if a.motion == "flight" else "A"],
                    out + ".log")
        else:
            ok = sh([a.bin, "run", seq, "--config", config(a, seq), "--mode", mode, "--out", out, "--quiet"],
                    out + ".log")
        gt = os.path.join(seq, "mav0", "state_groundtruth_estimate0", "data.csv")
        est = os.path.join(out, "trajectory.tum")
        if not ok or not os.path.exists(est) or not sh(
                [a.bin, "eval", "--gt", gt, "--est", est, "--align", "se3", "--max-diff", "0.02", "--quiet", "--json",
                 ev], out + ".eval.log"):
            open(failed, "w").close()
            return None
    res = {"se3": json.load(open(ev))["results"][0]["ate_m"]["rmse"]}
    diag = os.path.join(out, "diagnostics.csv")
    if os.path.exists(diag):
        on = tot = 0
        peak = 0.0
        for r in csv.DictReader(open(diag)):
            if r.get("features_on_dynamic"):
                n, k = int(r["features_total"]), int(r["features_on_dynamic"])
                on, tot = on + k, tot + n
                peak = max(peak, k / n if n else 0.0)
        res["dfs"], res["dfs_peak"] = (on / tot if tot else 0.0), peak
    return res


# A run this far off (10 % of a 40 s flight's 114 m) has diverged: counted as failed, kept out of the mean.
DIVERGED_M = 10.0


def cell(values, ref):
    v = [x for x in values if x is not None and x < DIVERGED_M]
    if not v:
        return "all %d failed" % len(values)
    m = statistics.mean(v)
    s = "%.3f (%.3f–%.3f)" % (m, min(v), max(v)) if len(v) > 1 else "%.3f" % m
    if len(v) < len(values):
        s += ", %d failed" % (len(values) - len(v))
    if ref:
        s += " ×%.1f" % (m / ref)
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bin")
    ap.add_argument("work")
    ap.add_argument("--motion", default="flight")
    ap.add_argument("--env", default="day")
    ap.add_argument("--seeds", default="11,12,13")
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--imu", choices=sorted(IMU), default="datasheet")
    ap.add_argument("--modes", default="baseline,stag")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS),
                    help="comma-separated; a+b runs scenarios a and b together")
    ap.add_argument("--level", default="none", help="the level the scenarios are added to")
    ap.add_argument("--peer", action="store_true", help="add OpenVINS (needs OV_ROOT)")
    ap.add_argument("--sim-args", default="", help="more stagvio sim options")
    ap.add_argument("--segmenter", default="box", choices=["box", "oracle", "sam_like"],
                    help="the masks of the masked modes")
    a = ap.parse_args()
    a.bin = os.path.abspath(a.bin)
    seeds = [int(s) for s in a.seeds.split(",")]
    modes = a.modes.split(",") + (["openvins"] if a.peer else [])
    if a.peer and not (os.environ.get("OV_ROOT") and os.environ.get("PEER_DIR")):
        sys.exit("--peer needs PEER_DIR (the OpenVINS peer harness: build.sh, run.sh, driver) and OV_ROOT "
                 "(the folder its build.sh used)")
    rows, ref = [], {}
    for sc in a.scenarios.split(","):
        per = {m: [] for m in modes}
        frac, dfs = [], []
        for seed in seeds:
            name, seq = sequence(a, sc, seed)
            frac.append(frames_fraction(seq))
            for m in modes:
                r = run(a, name, seq, m)
                per[m].append(r["se3"] if r else None)
                if m == "baseline" and r and "dfs" in r:
                    dfs.append((r["dfs"], r["dfs_peak"]))
            print("done %s seed %d: %s" % (sc, seed, " ".join("%s %s" % (m, per[m][-1]) for m in modes)),
                  file=sys.stderr, flush=True)
        if sc == "none":
            ref = {m: statistics.mean([x for x in per[m] if x is not None and x < DIVERGED_M] or [0]) for m in modes}
        rows.append((sc, frac, dfs, per))
    print("%s %s, %g s, level %s + scenario, IMU %s%s, seeds %s; SE3 ATE m, mean (min–max) ×ratio to none"
          % (a.motion, a.env, a.duration, a.level, a.imu, (", " + a.sim_args) if a.sim_args else "", a.seeds))
    print()
    print("| scenario | dynamic pixels mean / max | baseline features on moving objects mean / peak | "
          + " | ".join(modes) + " |")
    print("|---|---|---|" + "---|" * len(modes))
    for sc, frac, dfs, per in rows:
        fm = "%.3f / %.3f" % (statistics.mean(f[0] for f in frac), max(f[1] for f in frac))
        dm = "%.3f / %.2f" % (statistics.mean(d[0] for d in dfs), max(d[1] for d in dfs)) if dfs else "—"
        print("| %s | %s | %s | %s |" % (sc, fm, dm, " | ".join(
            cell(per[m], None if sc == "none" else ref.get(m)) for m in modes)))


if __name__ == "__main__":
    main()
