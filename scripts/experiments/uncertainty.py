#!/usr/bin/python3
"""Is the estimator's covariance honest? Position NEES and window-scale checks.

  uncertainty.py BIN WORK [--profiles flight,wheels,drive] [--envs day,night,parking]
                 [--levels none,high] [--seeds 1,2,3] [--duration 40] [--mode stag] [--drift K]

For every profile x env x level x seed: simulates the sequence (`stagvio sim`;
flight: `--motion flight`; wheels: a drive from rest with wheel speeds,
`--still 3 --launch 3 --wheel-sigma 0.05`; drive: the same drive without
wheels), runs `stagvio run` with the benchmark suite's per-job config (no
wall-clock solver budget) and reads summary.json's "uncertainty" block
(docs/estimator.md, "Uncertainty"). Prints one Markdown row per profile x level
with means over envs and seeds: position NEES (3 when consistent; each
segment aligned to the truth at its first frame by position and yaw), the
share of frames whose window scale error lies within 3 scale_std, the share
of frames flagged good / weak_scale / weak_yaw, the mean and end position std,
and the posyaw ATE; then one row per run. --drift K sets
`uncertainty.drift_per_meter` (default: the library's; 0: the window's own
covariance). Runs are cached in WORK. Standard library only.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
BENCH = os.path.join(REPO, "scripts", "benchmarks", "bench.py")
PROFILES = {
    "flight": ["--motion", "flight"],
    "wheels": ["--still", "3", "--launch", "3", "--wheel-sigma", "0.05"],
    "drive": ["--still", "3", "--launch", "3"],
}


def sh(cmd, log):
    with open(log, "w") as f:
        return subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT).returncode == 0


def run_one(a, profile, env, level, seed):
    name = "%s-%s-%s-s%d-%gs" % (profile, env, level, seed, a.duration)
    seq = os.path.join(a.work, "seq", name)
    if not os.path.exists(os.path.join(seq, ".done")):
        os.makedirs(seq, exist_ok=True)
        cmd = [a.bin, "sim", "--env", env, "--level", level, "--duration", str(a.duration), "--seed", str(seed),
               "--quiet", "--out", seq] + PROFILES[profile]
        if not sh(cmd, seq + ".log"):
            sys.exit("stagvio sim failed, see " + seq + ".log")
        open(os.path.join(seq, ".done"), "w").close()
    cfg = os.path.join(seq, "bench-box.yaml")
    if not os.path.exists(cfg):
        subprocess.run(["/usr/bin/python3", BENCH, "config", "--seq", seq, "--out", cfg, "--segmenter", "box"],
                       check=True)
    if a.drift is not None:
        lines = open(cfg).read().split("\n")
        i = next(k for k, l in enumerate(lines) if l.strip().startswith("sliding_window: {"))
        lines[i] = lines[i].rstrip().rstrip("}") + ", uncertainty: { drift_per_meter: %g } }" % a.drift
        cfg = os.path.join(seq, "bench-box-drift%g.yaml" % a.drift)
        open(cfg, "w").write("\n".join(lines))
    tag = "" if a.drift is None else "-drift%g" % a.drift
    out = os.path.join(a.work, "runs", name + "-" + a.mode + tag)
    summary = os.path.join(out, "summary.json")
    if not os.path.exists(summary):
        os.makedirs(out, exist_ok=True)
        if not sh([a.bin, "run", seq, "--config", cfg, "--mode", a.mode, "--out", out, "--quiet"], out + ".log"):
            return None
    return json.load(open(summary))


def figures(s):
    u = s.get("uncertainty") or {}
    nees = (u.get("position_nees") or {}).get("mean")
    obs = u.get("observability") or {}
    return {
        "nees": nees,
        "scale3": u.get("scale_within_3_std"),
        "good": obs.get("good"),
        "weak_scale": obs.get("weak_scale"),
        "weak_yaw": obs.get("weak_yaw"),
        "std_mean": (u.get("position_std_m") or {}).get("mean"),
        "std_end": (u.get("position_std_m") or {}).get("end"),
        "ate": s.get("ate_rmse_m"),
        "tracked": s.get("tracked_fraction"),
    }


def fmt(v, spec="%.3f"):
    return "–" if v is None else spec % v


def mean(rows, key):
    v = [r[key] for r in rows if r.get(key) is not None]
    return statistics.mean(v) if v else None


def spread(rows, key):
    v = [r[key] for r in rows if r.get(key) is not None]
    return "%.2f (%.2f–%.2f)" % (statistics.mean(v), min(v), max(v)) if v else "–"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bin")
    p.add_argument("work")
    p.add_argument("--profiles", default="flight,wheels,drive")
    p.add_argument("--envs", default="day,night,parking")
    p.add_argument("--levels", default="none,high")
    p.add_argument("--seeds", default="1,2,3")
    p.add_argument("--duration", type=float, default=40.0)
    p.add_argument("--mode", default="stag")
    p.add_argument("--drift", type=float, default=None)
    a = p.parse_args()
    a.bin = os.path.abspath(a.bin)
    a.work = os.path.abspath(a.work)
    table, runs = [], []
    for profile in a.profiles.split(","):
        if profile not in PROFILES:
            sys.exit("unknown profile %r (one of %s)" % (profile, ", ".join(PROFILES)))
        for level in a.levels.split(","):
            rows = []
            for env in a.envs.split(","):
                for seed in [int(x) for x in a.seeds.split(",")]:
                    s = run_one(a, profile, env, level, seed)
                    r = figures(s) if s else {}
                    r["name"] = "%s %s %s s%d" % (profile, env, level, seed)
                    rows.append(r)
                    runs.append(r)
            table.append((profile, level, rows))
    print("| profile | level | runs | position NEES (3 = consistent) | window scale within 3 std | good / weak_scale / "
          "weak_yaw | position std mean / end, m | ATE posyaw, m |")
    print("|---|---|---|---|---|---|---|---|")
    for profile, level, rows in table:
        ok = [r for r in rows if r.get("nees") is not None]
        print("| %s | %s | %d/%d | %s | %s | %s / %s / %s | %s / %s | %s |" % (
            profile, level, len(ok), len(rows), spread(ok, "nees"), fmt(mean(ok, "scale3"), "%.2f"),
            fmt(mean(ok, "good"), "%.2f"), fmt(mean(ok, "weak_scale"), "%.2f"), fmt(mean(ok, "weak_yaw"), "%.2f"),
            fmt(mean(ok, "std_mean")), fmt(mean(ok, "std_end")), fmt(mean(ok, "ate"))))
    print()
    print("| run | NEES | scale within 3 std | good | position std end, m | ATE, m | tracked |")
    print("|---|---|---|---|---|---|---|")
    for r in runs:
        print("| %s | %s | %s | %s | %s | %s | %s |" % (r["name"], fmt(r.get("nees"), "%.2f"), fmt(r.get("scale3"), "%.2f"),
                                                    fmt(r.get("good"), "%.2f"), fmt(r.get("std_end")),
                                                    fmt(r.get("ate")), fmt(r.get("tracked"), "%.2f")))


if __name__ == "__main__":
    main()
