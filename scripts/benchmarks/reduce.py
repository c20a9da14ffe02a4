"""Reducer of the benchmark rows: Markdown tables and PNG plots.

Writes the generated part of the document between the markers
`<!-- bench:begin -->` and `<!-- bench:end -->` (the rest of the file, the
hand-written reading of the figures, is kept), and the plots into IMG.
"""

import json
import math
import os
import statistics

BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"
LEVELS = ["none", "low", "mid", "high"]
ENVS = ["day", "night", "parking"]
MODES = ["stag", "no-stabilization", "no-mask", "baseline", "stag-stereo"]


def mode_of(r):
    """The row's column: its mode, `stag-stereo` for a stereo sequence (bench.py --stereo)."""
    return r["mode"] + ("-stereo" if r.get("seq", {}).get("stereo") else "")


def rows_of(out, jobs):
    rows = []
    for j in jobs:
        p = os.path.join(out, "rows", j["name"] + ".json")
        if os.path.exists(p):
            with open(p) as f:
                rows.append(json.load(f))
    return rows


def ate(r, align="se3"):
    a = r.get("ate_" + align)
    return a["rmse"] if a else None


def fmt_cell(vals, failed, digits=3):
    """mean ± sd over seeds; failures (no trajectory) counted apart."""
    s = ""
    if vals:
        m = statistics.mean(vals)
        s = ("%.*f" % (digits, m)) + (" ± %.*f" % (digits, statistics.pstdev(vals)) if len(vals) > 1 else "")
    if failed:
        s += (" " if s else "") + "(%d fail)" % failed
    return s or "—"


def percentile(v, p):
    v = sorted(v)
    if not v:
        return float("nan")
    k = (len(v) - 1) * p
    lo, hi = math.floor(k), math.ceil(k)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def dist_stats(v):
    if not v:
        return None
    return {"n": len(v), "rmse": math.sqrt(sum(x * x for x in v) / len(v)), "mean": statistics.mean(v),
            "median": percentile(v, 0.5), "std": statistics.pstdev(v), "iqr": percentile(v, 0.75) - percentile(v, 0.25),
            "p95": percentile(v, 0.95), "max": max(v), "above1": sum(1 for x in v if x > 1.0) / len(v)}


def pearson(x, y):
    if len(x) < 3:
        return float("nan")
    mx, my = statistics.mean(x), statistics.mean(y)
    sx = math.sqrt(sum((a - mx) ** 2 for a in x))
    sy = math.sqrt(sum((b - my) ** 2 for b in y))
    return sum((a - mx) * (b - my) for a, b in zip(x, y)) / (sx * sy) if sx > 0 and sy > 0 else float("nan")


def header(md, title, cmd, rows):
    commits = sorted({r.get("commit", "?") for r in rows})
    wall = sum(r.get("summary", {}).get("wall_s", 0.0) for r in rows)
    md.append("### " + title)
    md.append("")
    md.append("Regenerate: `%s` (then `--reduce-only`); measured on commit %s; %d runs, %.0f s of `stagvio run` wall "
              "time." % (cmd, ", ".join("`%s`" % c for c in commits), len(rows), wall))
    md.append("")


def try_plots():
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        return plt
    except ImportError:
        return None


def table1(md, rows, cmd, img, plt):
    t1 = [r for r in rows if r["table"] == "t1"]
    if not t1:
        return
    for motion in ["drive", "flight"]:
        rs = [r for r in t1 if r["seq"]["motion"] == motion]
        if not rs:
            continue
        cells = sorted({(r["seq"]["env"], r["seq"]["level"]) for r in rs},
                       key=lambda c: (ENVS.index(c[0]), LEVELS.index(c[1])))
        segs = [s for s in ["box", "sam_like", "oracle"] if any(r["segmenter"] == s for r in rs)]
        dur = sorted({r["seq"]["duration"] for r in rs})
        seeds = sorted({r["seq"]["seed"] for r in rs})
        header(md, "Table 1 analog — %s, %s s, seeds %s" % (motion, "/".join("%g" % d for d in dur),
                                                          ", ".join(map(str, seeds))), cmd, rs)
        md.append("ATE RMSE [m], SE(3)-aligned (Umeyama, evo `--align`), mean ± sd over seeds; "
                  "`fail` = no trajectory (never initialized or the run failed).")
        md.append("")
        md.append("| mode | masks | " + " | ".join("%s %s" % c for c in cells) + " | spread (max/min over levels) |")
        md.append("|---|---|" + "---|" * len(cells) + "---|")
        for seg in segs:
            for m in MODES:
                sel = [r for r in rs if mode_of(r) == m and r["segmenter"] == seg]
                if not sel:
                    continue
                line, means = [], {}
                for c in cells:
                    cs = [r for r in sel if (r["seq"]["env"], r["seq"]["level"]) == c]
                    v = [ate(r) for r in cs if ate(r) is not None]
                    line.append(fmt_cell(v, len(cs) - len(v)))
                    if v:
                        means[c] = statistics.mean(v)
                spreads = []
                for env in sorted({c[0] for c in cells}):
                    ms = [means[c] for c in cells if c[0] == env and c in means]
                    if len(ms) > 1 and min(ms) > 0:
                        spreads.append("%s %.1f×" % (env, max(ms) / min(ms)))
                shown_seg = seg if m in ("stag", "no-stabilization", "stag-stereo") else "—"
                md.append("| %s | %s | %s | %s |" % (m, shown_seg, " | ".join(line), ", ".join(spreads) or "—"))
        md.append("")
        md.append("Same runs: ATE RMSE Sim(3) [m] / tracked share of the time [%] / OpenLORIS correct rate CR "
                  "(1 m, 30°) [%], means over seeds.")
        md.append("")
        md.append("| mode | masks | " + " | ".join("%s %s" % c for c in cells) + " |")
        md.append("|---|---|" + "---|" * len(cells))
        for seg in segs:
            for m in MODES:
                sel = [r for r in rs if mode_of(r) == m and r["segmenter"] == seg]
                if not sel:
                    continue
                line = []
                for c in cells:
                    cs = [r for r in sel if (r["seq"]["env"], r["seq"]["level"]) == c]
                    s3 = [ate(r, "sim3") for r in cs if ate(r, "sim3") is not None]
                    tr = [r["summary"]["tracked_fraction"] for r in cs if "summary" in r]
                    cr = [r["cr_se3"] for r in cs if "cr_se3" in r]
                    line.append("%s / %s / %s" % ("%.3f" % statistics.mean(s3) if s3 else "—",
                                                  "%.0f" % (100 * statistics.mean(tr)) if tr else "—",
                                                  "%.0f" % (100 * statistics.mean(cr)) if cr else "—"))
                md.append("| %s | %s | %s |" % (m, seg if m in ("stag", "no-stabilization", "stag-stereo") else "—",
                                                " | ".join(line)))
        md.append("")


def table2(md, rows, cmd, img, plt):
    t1 = [r for r in rows if r["table"] == "t1" and r["seq"]["level"] == "high"
          and mode_of(r) in ("stag", "no-stabilization")]
    if not t1:
        return
    header(md, "Table 2 analog — stabilization ablation, level high (per-frame ATE, SE(3)-aligned, seeds pooled)",
           cmd, t1)
    groups = sorted({(r["seq"]["motion"], r["seq"]["env"], r["segmenter"]) for r in t1})
    md.append("| sequence | masks | mode | n | RMSE | mean | median | std | IQR | p95 | max | > 1 m |")
    md.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    violins = []
    for g in groups:
        for m in ["no-stabilization", "stag"]:
            v = []
            for r in t1:
                if (r["seq"]["motion"], r["seq"]["env"], r["segmenter"]) == g and mode_of(r) == m:
                    v += r.get("per_frame_ate_se3", [])
            s = dist_stats(v)
            if s is None:
                md.append("| %s %s | %s | %s | 0 | — | — | — | — | — | — | — | — |" % (g[0], g[1], g[2], m))
                continue
            violins.append(("%s %s %s\n%s" % (g[0], g[1], g[2], "w/" if m == "stag" else "w/o"), v))
            md.append("| %s %s | %s | %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.1f %% |" % (
                g[0], g[1], g[2], m, s["n"], s["rmse"], s["mean"], s["median"], s["std"], s["iqr"], s["p95"],
                s["max"], 100 * s["above1"]))
    md.append("")
    if plt and violins:
        fig, ax = plt.subplots(figsize=(max(6, 0.9 * len(violins)), 4))
        ax.violinplot([v for _, v in violins], showmedians=True)
        ax.set_xticks(range(1, len(violins) + 1))
        ax.set_xticklabels([n for n, _ in violins], fontsize=6)
        ax.set_ylabel("per-frame ATE [m] (SE(3)-aligned)")
        ax.set_title("Prompt stabilization: w/o = no-stabilization, w/ = stag (level high)")
        fig.tight_layout()
        os.makedirs(img, exist_ok=True)
        fig.savefig(os.path.join(img, "bench_stabilization_violin.png"), dpi=110)
        plt.close(fig)
        md.append("![violin](img/bench_stabilization_violin.png)")
        md.append("")


def table3(md, rows, cmd, img, plt):
    t3 = [r for r in rows if r["table"] == "t3"]
    if not t3:
        return
    header(md, "Table 3 analog — N_max × D_min robustness (%s)" % ", ".join(sorted({"%s %s %s seed %d, %g s" % (
        r["seq"]["motion"], r["seq"]["env"], r["seq"]["level"], r["seq"]["seed"], r["seq"]["duration"])
        for r in t3})), cmd, t3)
    ns = sorted({r["n_max"] for r in t3})
    ds = sorted({r["d_min"] for r in t3})
    stats = {}
    FAIL = 10.0  # a configuration without trajectory counts as 10 m (the paper's grid has no failures to count)
    for m in ["baseline", "stag"]:
        v, vn, vd, grid = [], [], [], {}
        for r in t3:
            if mode_of(r) != m:
                continue
            a = ate(r)
            a = FAIL if a is None else a
            grid[(r["n_max"], r["d_min"])] = a
            v.append(a)
            vn.append(r["n_max"])
            vd.append(r["d_min"])
        if not v:
            continue
        best = min(v)
        stats[m] = {"median": percentile(v, 0.5), "mean": statistics.mean(v), "std": statistics.pstdev(v),
                    "iqr": percentile(v, 0.75) - percentile(v, 0.25), "min": best, "max": max(v),
                    "lt05": sum(1 for x in v if x < 0.5) / len(v), "gt1": sum(1 for x in v if x > 1.0) / len(v),
                    "within2": sum(1 for x in v if x <= 2 * best) / len(v), "rn": pearson(v, vn),
                    "rd": pearson(v, vd), "n": len(v), "fail": sum(1 for r in t3 if mode_of(r) == m and ate(r) is None),
                    "grid": grid}
    md.append("%d configurations per method: N_max ∈ {%s}, D_min ∈ {%s} px. ATE RMSE SE(3) [m]; a run without a "
              "trajectory counts as %g m." % (len(ns) * len(ds), ", ".join(map(str, ns)),
                                              ", ".join("%g" % d for d in ds), FAIL))
    md.append("")
    ms = [m for m in ["baseline", "stag"] if m in stats]
    md.append("| statistic | " + " | ".join(ms) + " |")
    md.append("|---|" + "---|" * len(ms))
    for key, label, pct in [("median", "median", 0), ("mean", "mean", 0), ("std", "std", 0), ("iqr", "IQR", 0),
                            ("min", "min", 0), ("max", "max", 0), ("lt05", "configs < 0.5 m", 1),
                            ("gt1", "configs > 1 m", 1), ("within2", "configs within 2× of the best", 1),
                            ("rn", "Pearson ρ with N_max", 2), ("rd", "Pearson ρ with D_min", 2),
                            ("fail", "configs without trajectory", 3)]:
        cells = []
        for m in ms:
            x = stats[m][key]
            cells.append("%.1f %%" % (100 * x) if pct == 1 else ("%.2f" % x if pct == 2 else
                                                                ("%d" % x if pct == 3 else "%.3f" % x)))
        md.append("| %s | %s |" % (label, " | ".join(cells)))
    md.append("")
    for m in ms:
        md.append("%s heat map, ATE [m] (rows N_max, columns D_min):" % m)
        md.append("")
        md.append("| N_max \\ D_min | " + " | ".join("%g" % d for d in ds) + " |")
        md.append("|---|" + "---|" * len(ds))
        for n in ns:
            md.append("| %d | %s |" % (n, " | ".join("%.3f" % stats[m]["grid"][(n, d)] if (n, d) in stats[m]["grid"]
                                                     else "—" for d in ds)))
        md.append("")
    if plt and ms:
        fig, axes = plt.subplots(1, len(ms), figsize=(5 * len(ms), 4))
        axes = axes if len(ms) > 1 else [axes]
        vmax = max(max(stats[m]["grid"].values()) for m in ms)
        for ax, m in zip(axes, ms):
            data = [[stats[m]["grid"].get((n, d), float("nan")) for d in ds] for n in ns]
            im = ax.imshow(data, origin="lower", aspect="auto", vmin=0, vmax=vmax, cmap="viridis")
            ax.set_xticks(range(len(ds)))
            ax.set_xticklabels(["%g" % d for d in ds])
            ax.set_yticks(range(len(ns)))
            ax.set_yticklabels([str(n) for n in ns])
            ax.set_xlabel("D_min [px]")
            ax.set_ylabel("N_max")
            ax.set_title(m)
            fig.colorbar(im, ax=ax, label="ATE RMSE [m]")
        fig.tight_layout()
        os.makedirs(img, exist_ok=True)
        fig.savefig(os.path.join(img, "bench_nmax_dmin_heatmap.png"), dpi=110)
        plt.close(fig)
        md.append("![heat maps](img/bench_nmax_dmin_heatmap.png)")
        md.append("")


def table4(md, rows, cmd, img, plt):
    t4 = [r for r in rows if r["table"] == "t4"]
    if not t4:
        return
    header(md, "Table 4 analog — encoder interval K (%s)" % ", ".join(sorted({"%s %s %s, %g s" % (
        r["seq"]["motion"], r["seq"]["env"], r["seq"]["level"], r["seq"]["duration"]) for r in t4})), cmd, t4)
    md.append("| K | masks / encoder | seeds | ATE SE(3) [m], mean ± sd | per seed | fps (end to end) | encode ms/frame |")
    md.append("|---|---|---|---|---|---|---|")
    for key in sorted({(r.get("encoder") or "", r["segmenter"], r["k"]) for r in t4}, key=lambda x: (x[0], x[2])):
        sel = sorted([r for r in t4 if (r.get("encoder") or "", r["segmenter"], r["k"]) == key],
                     key=lambda r: r["seq"]["seed"])
        v = [ate(r) for r in sel if ate(r) is not None]
        ss = [r["summary"] for r in sel if "summary" in r]
        md.append("| %d | %s | %s | %s | %s | %s | %s |" % (
            key[2], key[1] + (" + %s (timing only)" % key[0] if key[0] else ""),
            ", ".join(str(r["seq"]["seed"]) for r in sel), fmt_cell(v, len(sel) - len(v)),
            " / ".join("%.3f" % ate(r) if ate(r) is not None else "fail" for r in sel),
            "%.1f" % statistics.mean(x["fps"] for x in ss) if ss else "—",
            "%.2f" % statistics.mean(x["mean_ms"]["encode"] for x in ss) if ss else "—"))
    md.append("")


def table4t(md, rows, cmd, img, plt):
    t4 = [r for r in rows if r["table"] == "t4t"]
    if not t4:
        return
    header(md, "Table 4 analog, timing half — encoder interval K with a MobileSAM-size ONNX encoder (%s)" % ", ".join(
        sorted({"%s %s %s seed %d, %g s at %dx%d" % (r["seq"]["motion"], r["seq"]["env"], r["seq"]["level"],
                                                   r["seq"]["seed"], r["seq"]["duration"], r["seq"]["width"],
                                                   r["seq"]["height"]) for r in t4})), cmd, t4)
    md.append("**Timing only**: the encoder (`scripts/benchmarks/make_models.py`: 5.9 M parameters, 29 G "
              "multiply-adds per 1024×1024 input, a convolution stack of MobileSAM's size) has random weights and the "
              "decoder is the tests' toy (`tests/models/tiny_sam_decoder.onnx`, so the decode column is not MobileSAM's "
              "decoder either): the masks are meaningless and no accuracy is reported here (accuracy: the `sam_like` K "
              "sweep above). `adaptive_reencode` off.")
    md.append("")
    md.append("| K | encoder runs / frames | encode ms per run | encode ms/frame | decode ms/frame | total ms/frame | "
              "fps (end to end) | trajectory |")
    md.append("|---|---|---|---|---|---|---|---|")
    for r in sorted(t4, key=lambda r: (r["k"], r["seq"]["seed"])):
        sm = r.get("summary")
        er = r.get("encoder_runs") or {}
        if not sm:
            md.append("| %d | run failed | — | — | — | — | — | — |" % r["k"])
            continue
        md.append("| %d | %s / %d | %s | %.1f | %.2f | %.1f | %.2f | %s |" % (
            r["k"], er.get("runs", "—"), sm["frames"], "%.0f" % er["ms_per_run"] if er.get("runs") else "—",
            sm["mean_ms"]["encode"], sm["mean_ms"]["decode"], sm["mean_ms"]["total"], sm["fps"],
            "ok" if ate(r) is not None else "none"))
    md.append("")
    md.append("Timing columns depend on the machine's load (measured under `nice -n 10` on a shared 2-core machine).")
    md.append("")


T5_VARIANTS = [("raw", "raw detections (pass-through)"), ("stabilized", "adaptive Kalman"),
               ("stabilized_image_hint", "adaptive Kalman + image-motion hint")]


def table5(md, rows, cmd, img, plt):
    t5 = [r for r in rows if r["table"] == "t5" and "prompts" in r]
    if not t5:
        return
    commits = sorted({r.get("commit", "?") for r in t5})
    p0 = t5[0]["prompts"]
    ref = p0["reference"]
    md.append("### Table 5 analog — prompt stability on real detections (vtest.avi, Yolo-Fastest 1.1, persons)")
    md.append("")
    md.append("Regenerate: `%s` (then `--reduce-only`); measured on commit %s; %d runs of `stagvio prompts`." % (
        cmd, ", ".join("`%s`" % c for c in commits), len(t5)))
    md.append("")
    md.append("%d frames (%d×%d, %g fps, static camera), %.2f person detections per frame (confidence ≥ 0.3, "
              "%.1f ms/frame of detection). Reference (no ground truth): %d detection links (IoU ≥ %g, gaps ≤ %d "
              "frames, ≥ %d detections), %d detected + %d gap object-frames." % (
                  p0["frames"], p0["image_width"], p0["image_height"], p0["fps"], p0["detections_per_frame"],
                  p0["detect_ms_per_frame"], ref["links"], ref["link_min_iou"], ref["link_max_gap"],
                  ref["link_min_detections"], ref["detected_object_frames"], ref["gap_object_frames"]))
    md.append("")
    md.append("| prompts | track births | centre jitter [px] | centre jitter [× box h] | size jitter [%] | samples | "
              "tracks | mean track length [frames] | tracks per reference link | coverage [%] | gap coverage [%] | "
              "off-reference prompts [%] |")
    md.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    raw_done = False
    for r in sorted(t5, key=lambda r: (r.get("high_score") is not None, r.get("high_score") or 0)):
        for key, label in T5_VARIANTS:
            v = r["prompts"]["variants"].get(key)
            if v is None or (key == "raw" and raw_done):
                continue  # raw detections do not depend on the tracker's options
            raw_done = raw_done or key == "raw"
            births = "—" if key == "raw" else ("score ≥ %g" % r["high_score"] if r.get("high_score") is not None
                                                else "score ≥ 0.5 (default)")
            md.append("| %s | %s | %.2f | %.3f | %.1f | %d | %d | %.1f | %.2f | %.1f | %.1f | %.1f |" % (
                label, births, v["center_jitter_px"], v["center_jitter_rel"], v["size_jitter_pct"],
                v["jitter_samples"], v["tracks"], v["mean_track_length"], v["tracks_per_link"], 100 * v["coverage"],
                100 * v["gap_coverage"], 100 * v["off_reference_prompt_rate"]))
    md.append("")
    md.append("Jitters: RMS second difference along a track over three consecutive frames with a counted prompt "
              "(raw detections chained frame to frame at IoU ≥ %g, a miss ends the chain; tracker prompts by track "
              "id, tentative ones not counted, coasting ones counted). Coverage: share of the reference object-frames "
              "matched one-to-one by a prompt at IoU ≥ %g; gap coverage: the same over the gap frames only "
              "(raw detections: 0 by construction). Tracks per reference link below 1: tracks outlive the links "
              "(they coast through longer gaps and crossings). Off-reference prompts: on no reference box. "
              "Definitions: `include/stagvio/tracking/prompt_stability.hpp`." % (
                  p0["chain_min_iou"], ref["cover_min_iou"]))
    md.append("")


def table6(md, rows, cmd, img, plt):
    t1 = [r for r in rows if r["table"] == "t1" and "summary" in r and r["segmenter"] == "box"]
    if not t1:
        return
    header(md, "Table 6 analog — per-stage time per mode (mean ms/frame over the Table 1 runs, box masks)", cmd, t1)
    stages = ["detect", "prompt", "encode", "decode", "refine", "track_features", "redistribute", "estimate", "total"]
    md.append("| mode | runs | " + " | ".join(stages) + " | fps |")
    md.append("|---|---|" + "---|" * (len(stages) + 1))
    for m in MODES:
        sel = [r["summary"] for r in t1 if mode_of(r) == m]
        if not sel:
            continue
        md.append("| %s | %d | %s | %.1f |" % (m, len(sel), " | ".join(
            "%.2f" % statistics.mean(s["mean_ms"][k] for s in sel) for k in stages),
            statistics.mean(s["fps"] for s in sel)))
    md.append("")
    md.append("Timing columns depend on the machine's load (measured under `nice -n 10` on a shared 2-core "
              "machine); the accuracy columns do not.")
    md.append("")


def write(out, jobs, doc, img, cmd, suite, title, section=None):
    """section (bench.py --tables): the tables' own markers, so that the suite's section is left alone."""
    rows = rows_of(out, jobs)
    plt = try_plots()
    begin, end = (BEGIN, END) if not section else ("<!-- bench:begin:%s -->" % section, "<!-- bench:end:%s -->" % section)
    md = [begin, "", "<!-- generated by scripts/benchmarks/bench.py; edit outside the markers -->", ""]
    md.append("Suite `%s`%s: %d of %d jobs have a row%s." % (suite, ", tables " + section if section else "", len(rows),
                                                             len(jobs), "" if plt else " (matplotlib absent: no plots)"))
    md.append("")
    for f in (table1, table2, table3, table4, table4t, table5, table6):
        f(md, rows, cmd, img, plt)
    md.append(end)
    text = "\n".join(md) + "\n"
    if os.path.exists(doc):
        with open(doc) as f:
            old = f.read()
        if begin in old and end in old:
            text = old.split(begin)[0] + text.rstrip("\n") + old.split(end, 1)[1]
        elif section:
            text = old.rstrip("\n") + "\n\n" + text  # a new section: appended
    else:
        text = "# Benchmarks (%s)\n\n%s" % (title or suite, text)
    os.makedirs(os.path.dirname(os.path.abspath(doc)), exist_ok=True)
    with open(doc, "w") as f:
        f.write(text)
    print("bench: wrote %s (%d rows, %d with ATE)" % (doc, len(rows), sum(1 for r in rows if ate(r) is not None)))
