#!/usr/bin/python3
"""The bad-input catalogue (docs/failure_behaviour.md) as a data-driven CLI test.

Each row of CASES is: a name, a setup that writes its hostile input from the
small fixture sequence (generated here with `stagvio sim`, nothing
downloaded), the command, the expected exit code, a regex the combined
stdout+stderr must match, and whether outputs that existed before the run
(a sentinel --out folder, the input dataset) must be left byte-for-byte
untouched. Run by CTest (robustness.bad_input_table); `--only REGEX` runs a
subset.

usage: run_table.py --stagvio BIN --source SRC --work DIR [--only REGEX]
"""
import argparse
import hashlib
import os
import re
import shutil
import struct
import subprocess
import sys
import time
import zlib

ARGS = None
BASE = None  # the fixture sequence
CLEANUP = []  # run after each case (background processes, mounts)


class Skip(Exception):
    """A row that cannot run on this machine (said, not counted as passed)."""


def sh(cmd, timeout=300):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=timeout)
    return p.returncode, p.stdout.decode("utf-8", "replace")


def tree_digest(root):
    """{relative path: sha1} of every file under root (or of root itself)."""
    out = {}
    if os.path.isfile(root):
        with open(root, "rb") as f:
            return {"": hashlib.sha1(f.read()).hexdigest()}
    for d, _, files in os.walk(root):
        for n in files:
            p = os.path.join(d, n)
            with open(p, "rb") as f:
                out[os.path.relpath(p, root)] = hashlib.sha1(f.read()).hexdigest()
    return out


def write_png(path, width, height, pixels, bit_depth=8):
    """A greyscale PNG (8 or 16 bits) from a row-major list of values."""
    raw = bytearray()
    for y in range(height):
        raw.append(0)
        for x in range(width):
            v = pixels[y * width + x]
            raw += struct.pack(">H", v) if bit_depth == 16 else bytes([v])

    def chunk(tag, data):
        c = struct.pack(">I", len(data)) + tag + data
        return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth, 0, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(bytes(raw))) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def texture(width, height, shift=0):
    # Corners everywhere (a checkerboard with a gradient): KLT finds features.
    return [((((x + shift) // 8) + (y // 8)) % 2) * 150 + (x * 3 + y) % 100 for y in range(height) for x in range(width)]


def copy_base(d):
    dst = os.path.join(d, "seq")
    shutil.copytree(BASE, dst)
    return dst


def rows(path):
    with open(path) as f:
        return f.read().splitlines()


def set_rows(path, lines):
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def cam_csv(seq):
    return os.path.join(seq, "mav0", "cam0", "data.csv")


def imu_csv(seq):
    return os.path.join(seq, "mav0", "imu0", "data.csv")


def data_rows(lines):
    return [i for i, l in enumerate(lines) if l and not l.startswith("#")]


def sentinel_out(d):
    """An --out folder holding an earlier run's results (to be kept on failure)."""
    o = os.path.join(d, "out")
    os.makedirs(o)
    for n in ("trajectory.tum", "diagnostics.csv", "summary.json"):
        with open(os.path.join(o, n), "w") as f:
            f.write("earlier results: " + n + "\n")
    return o


def run_cmd(seq, out, *extra):
    return [ARGS.stagvio, "run", seq, "--out", out, "--quiet"] + list(extra)


# --- setups: each returns (command, paths that must stay untouched) -----------------

def s_visualize_under_file(d):
    seq, out = copy_base(d), sentinel_out(d)
    f = os.path.join(d, "f")
    open(f, "w").write("a file\n")
    return run_cmd(seq, out, "--visualize", os.path.join(f, "vis")), [seq, out, f]


def s_visualize_video_under_file(d):
    seq, out = copy_base(d), sentinel_out(d)
    f = os.path.join(d, "f")
    open(f, "w").write("a file\n")
    return run_cmd(seq, out, "--visualize", os.path.join(f, "v.avi")), [seq, out, f]


def s_visualize_into_dataset(d):
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--visualize", os.path.join(seq, "mav0", "cam0", "data")), [seq, out]


def s_out_into_dataset(d):
    seq = copy_base(d)
    return run_cmd(seq, os.path.join(seq, "mav0", "results")), [seq]


def s_out_is_a_file(d):
    seq = copy_base(d)
    f = os.path.join(d, "out")
    open(f, "w").write("a file\n")
    return run_cmd(seq, f), [seq, f]


def s_out_dangling_symlink(d):
    seq = copy_base(d)
    link = os.path.join(d, "out")
    os.symlink(os.path.join(d, "missing-target"), link)
    return run_cmd(seq, link), [seq]


def s_rerun_into_out(d):
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out), [seq]


def s_failing_rerun_keeps_results(d):
    # A run that fails after reading some frames (a corrupt row near the end).
    seq, out = copy_base(d), sentinel_out(d)
    lines = rows(imu_csv(seq))
    idx = data_rows(lines)
    lines[idx[-3]] = "not,a,valid,imu,row"
    set_rows(imu_csv(seq), lines)
    return run_cmd(seq, out), [seq, out]


def s_run_help(d):
    return [ARGS.stagvio, "run", "--help"], []


def _camera_config(d, drop):
    cfg = rows(os.path.join(BASE, "config.yaml"))
    keep, skip_block = [], False
    for l in cfg:
        key = l.split(":")[0].strip()
        if skip_block:
            if l.startswith(" ") or l.startswith("\t"):
                continue
            skip_block = False
        if key == drop and not l.startswith(" "):
            skip_block = drop == "projection_parameters"
            continue
        keep.append(l)
    p = os.path.join(d, "cfg.yaml")
    set_rows(p, keep)
    return p


def s_config_without_projection(d):
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--config", _camera_config(d, "projection_parameters")), [seq, out]


def s_config_without_image_width(d):
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--config", _camera_config(d, "image_width")), [seq, out]


def s_config_corrupt_yaml(d):
    seq, out = copy_base(d), sentinel_out(d)
    p = os.path.join(d, "cfg.yaml")
    open(p, "w").write("%YAML:1.0\nimage_width: [1, 2\nstagvio: {\n")
    return run_cmd(seq, out, "--config", p), [seq, out]


def s_config_empty(d):
    seq, out = copy_base(d), sentinel_out(d)
    p = os.path.join(d, "cfg.yaml")
    open(p, "w").write("")
    return run_cmd(seq, out, "--config", p), [seq, out]


def s_config_matrix_bad_rows(d):
    # fuzz_config's finding: "rows: t" in an !!opencv-matrix made OpenCV
    # allocate 64 GiB (out of memory / unexpected error).
    seq, out = copy_base(d), sentinel_out(d)
    cfg = rows(os.path.join(BASE, "config.yaml"))
    i = cfg.index("   rows: 3")
    cfg[i] = "   rows: t"
    p = os.path.join(d, "cfg.yaml")
    set_rows(p, cfg)
    return run_cmd(seq, out, "--config", p), [seq, out]


def _edited_config(d, prefix, replacement):
    """BASE's config.yaml with the first line starting with `prefix` replaced."""
    cfg = rows(os.path.join(BASE, "config.yaml"))
    i = next(k for k, l in enumerate(cfg) if l.startswith(prefix))
    cfg[i] = replacement
    p = os.path.join(d, "cfg.yaml")
    set_rows(p, cfg)
    return p


def s_config_absurd_k1(d):
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--config", _edited_config(d, "   k1:", "   k1: 1000000.0")), [seq, out]


def s_config_principal_point_outside(d):
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--config", _edited_config(d, "   cx:", "   cx: 1e9")), [seq, out]


def s_config_lever_arm_too_long(d):
    seq, out = copy_base(d), sentinel_out(d)
    cfg = rows(os.path.join(BASE, "config.yaml"))
    i = cfg.index("extrinsicTranslation: !!opencv-matrix")
    cfg[i + 4] = "   data: [1000000.0, 0.0, 0.0]"
    p = os.path.join(d, "cfg.yaml")
    set_rows(p, cfg)
    return run_cmd(seq, out, "--config", p), [seq, out]


def _detections(seq):
    return os.path.join(seq, "mav0", "stagvio", "detections.csv")


def s_detections_empty(d):
    seq, out = copy_base(d), sentinel_out(d)
    p = os.path.join(d, "empty.csv")
    open(p, "w").write(rows(_detections(seq))[0] + "\n")  # the header only
    return run_cmd(seq, out, "--detections", p), [seq, p]


def s_detections_of_other_stamps(d):
    seq, out = copy_base(d), sentinel_out(d)
    lines = rows(_detections(seq))
    shifted = [l if l.startswith("#") else ",".join([str(int(l.split(",")[0]) + 7)] + l.split(",")[1:]) for l in lines]
    p = os.path.join(d, "other.csv")
    set_rows(p, shifted)
    return run_cmd(seq, out, "--detections", p), [seq, p]


def s_init_from_gt_without_overlap(d):
    # Ground truth that starts 1 h after the images.
    seq, out = copy_base(d), sentinel_out(d)
    gt = os.path.join(seq, "mav0", "state_groundtruth_estimate0", "data.csv")
    lines = rows(gt)
    set_rows(gt, [l if l.startswith("#") else ",".join([str(int(l.split(",")[0]) + 3600 * 10**9)] + l.split(",")[1:])
                  for l in lines])
    return run_cmd(seq, out, "--init-from-gt"), [seq, out]


def s_detections_device(d):
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--detections", "/dev/zero"), [seq, out]


def s_config_invalid_bytes(d):
    # fuzz_config's finding: these bytes made OpenCV's YAML parser throw
    # std::length_error ("unexpected error", exit 2).
    seq, out = copy_base(d), sentinel_out(d)
    p = os.path.join(d, "cfg.yaml")
    shutil.copy(os.path.join(ARGS.source, "tests", "fuzz", "corpus", "fuzz_config", "regression-length-error.yaml"), p)
    return run_cmd(seq, out, "--config", p), [seq, out]


def s_bag_huge_record_length(d):
    # fuzz_rosbag's finding: a record length of ~4 GiB was allocated by
    # rosbag_storage before reading.
    out = sentinel_out(d)
    bag = os.path.join(d, "x.bag")
    shutil.copy(os.path.join(ARGS.source, "tests", "fuzz", "corpus", "fuzz_rosbag", "regression-huge-record-length"), bag)
    return [ARGS.stagvio, "run", bag, "--config", os.path.join(ARGS.source, "config", "viode.yaml"), "--out", out,
            "--quiet"], [out, bag]


def s_bag_header_field_overflow(d):
    # fuzz_rosbag's finding: a header field longer than its header overflowed
    # a heap buffer in ros::Header::parse.
    out = sentinel_out(d)
    bag = os.path.join(d, "x.bag")
    shutil.copy(os.path.join(ARGS.source, "tests", "fuzz", "corpus", "fuzz_rosbag", "regression-header-field-overflow"),
                bag)
    return [ARGS.stagvio, "run", bag, "--config", os.path.join(ARGS.source, "config", "viode.yaml"), "--out", out,
            "--quiet"], [out, bag]


def s_png16_8bit_values(d):
    seq = copy_base(d)
    data = os.path.join(seq, "mav0", "cam0", "data")
    for i, n in enumerate(sorted(os.listdir(data))):
        write_png(os.path.join(data, n), 188, 120, texture(188, 120, i), 16)
    return run_cmd(seq, os.path.join(d, "out")), []


def s_image_wrong_size(d):
    seq, out = copy_base(d), sentinel_out(d)
    data = os.path.join(seq, "mav0", "cam0", "data")
    n = sorted(os.listdir(data))[2]
    write_png(os.path.join(data, n), 100, 60, texture(100, 60))
    return run_cmd(seq, out), [seq, out]


def s_image_missing(d):
    seq = copy_base(d)
    data = os.path.join(seq, "mav0", "cam0", "data")
    os.remove(os.path.join(data, sorted(os.listdir(data))[3]))
    return run_cmd(seq, os.path.join(d, "out")), [seq]


def s_image_empty_file(d):
    seq = copy_base(d)
    data = os.path.join(seq, "mav0", "cam0", "data")
    open(os.path.join(data, sorted(os.listdir(data))[3]), "w").close()
    return run_cmd(seq, os.path.join(d, "out")), [seq]


def s_cam_stamp_absurd(d):
    seq, out = copy_base(d), sentinel_out(d)
    lines = rows(cam_csv(seq))
    last = lines[data_rows(lines)[-1]]
    lines.append("9000000000000000000," + last.split(",")[1])
    set_rows(cam_csv(seq), lines)
    return run_cmd(seq, out), [seq, out]


def s_cam_duplicate_row(d):
    seq = copy_base(d)
    lines = rows(cam_csv(seq))
    i = data_rows(lines)[4]
    lines.insert(i + 1, lines[i])
    set_rows(cam_csv(seq), lines)
    return run_cmd(seq, os.path.join(d, "out")), [seq]


def s_cam_out_of_order(d):
    seq, out = copy_base(d), sentinel_out(d)
    lines = rows(cam_csv(seq))
    idx = data_rows(lines)
    lines[idx[4]], lines[idx[5]] = lines[idx[5]], lines[idx[4]]
    set_rows(cam_csv(seq), lines)
    return run_cmd(seq, out), [seq, out]


def s_imu_stamp_absurd(d):
    seq, out = copy_base(d), sentinel_out(d)
    lines = rows(imu_csv(seq))
    i = data_rows(lines)[20]
    f = lines[i].split(",")
    lines[i] = ",".join(["9000000000000000000"] + f[1:])
    set_rows(imu_csv(seq), lines)
    return run_cmd(seq, out), [seq, out]


def s_imu_header_only(d):
    seq, out = copy_base(d), sentinel_out(d)
    lines = rows(imu_csv(seq))
    set_rows(imu_csv(seq), [l for l in lines if l.startswith("#")])
    return run_cmd(seq, out), [seq, out]


def s_imu_empty_file(d):
    seq, out = copy_base(d), sentinel_out(d)
    open(imu_csv(seq), "w").close()
    return run_cmd(seq, out), [seq, out]


def _imu_edit(d, fn):
    seq = copy_base(d)
    lines = rows(imu_csv(seq))
    fn(lines, data_rows(lines))
    set_rows(imu_csv(seq), lines)
    return run_cmd(seq, os.path.join(d, "out")), [seq]


def _set_field(lines, i, k, v):
    f = lines[i].split(",")
    f[k] = v
    lines[i] = ",".join(f)


def s_imu_nan(d):
    return _imu_edit(d, lambda L, idx: _set_field(L, idx[30], 4, "nan"))


def s_imu_inf(d):
    return _imu_edit(d, lambda L, idx: _set_field(L, idx[30], 1, "inf"))


def s_imu_duplicate(d):
    return _imu_edit(d, lambda L, idx: L.insert(idx[30] + 1, L[idx[30]]))


def s_imu_out_of_order(d):
    def f(L, idx):
        L[idx[30]], L[idx[31]] = L[idx[31]], L[idx[30]]
    return _imu_edit(d, f)


def s_imu_gap(d):
    # 0.2 s of IMU missing: the pipeline bridges or restarts, never crashes.
    def f(L, idx):
        for i in reversed(idx[30:70]):
            del L[i]
    return _imu_edit(d, f)


def s_csv_with_utf8_bom(d):
    # A spreadsheet's byte-order mark before the header of every CSV read.
    seq = copy_base(d)
    for p in (cam_csv(seq), imu_csv(seq), os.path.join(seq, "mav0", "state_groundtruth_estimate0", "data.csv")):
        data = open(p, "rb").read()
        open(p, "wb").write(b"\xef\xbb\xbf" + data)
    return run_cmd(seq, os.path.join(d, "out"), "--init-from-gt"), [seq]


def s_imu_sparse(d):
    # Every 20th sample of a 200 Hz stream: 10 Hz.
    def f(L, idx):
        for k, i in reversed(list(enumerate(idx))):
            if k % 20:
                del L[i]
    return _imu_edit(d, f)


def s_imu_starts_late(d):
    # The IMU's first 0.5 s (of the 1 s sequence) removed.
    def f(L, idx):
        for i in reversed(idx[:100]):
            del L[i]
    return _imu_edit(d, f)


def s_imu_ends_early(d):
    def f(L, idx):
        for i in reversed(idx[-100:]):
            del L[i]
    return _imu_edit(d, f)


def s_imu_corrupt_row(d):
    seq, out = copy_base(d), sentinel_out(d)
    lines = rows(imu_csv(seq))
    lines[data_rows(lines)[10]] = "12345,abc"
    set_rows(imu_csv(seq), lines)
    return run_cmd(seq, out), [seq, out]


def s_corrupt_bag(d):
    out = sentinel_out(d)
    bag = os.path.join(d, "x.bag")
    open(bag, "wb").write(b"#ROSBAG V2.0\n" + bytes(range(256)) * 4)
    return [ARGS.stagvio, "run", bag, "--config", os.path.join(ARGS.source, "config", "viode.yaml"), "--out", out,
            "--quiet"], [out, bag]


def s_missing_model(d):
    seq, out = copy_base(d), sentinel_out(d)
    cfg = rows(os.path.join(BASE, "config.yaml"))
    p = os.path.join(d, "cfg.yaml")
    cfg = cfg[: cfg.index("stagvio:")]  # the camera part only
    set_rows(p, cfg + ["stagvio:", "  detector:", "    type: onnx_yolo", "    onnx_yolo:", "      model: no_such.onnx"])
    return run_cmd(seq, out, "--config", p), [seq, out]


def _tiny_darknet(d, truncate):
    models = os.path.join(ARGS.source, "tests", "models")
    w = os.path.join(d, "tiny.weights")
    data = open(os.path.join(models, "tiny_darknet.weights"), "rb").read()
    open(w, "wb").write(data[: int(len(data) * 0.22)] if truncate else data)
    cfg = os.path.join(d, "detect.yaml")
    set_rows(cfg, ["%YAML:1.0", "stagvio:", "  detector:", "    type: darknet_yolo", "    darknet_yolo:",
                   "      cfg: " + os.path.join(models, "tiny_darknet.cfg"), "      weights: " + w,
                   "      input_width: 32", "      input_height: 32"])
    return cfg


def s_darknet_truncated(d):
    cfg = _tiny_darknet(d, True)
    out = os.path.join(d, "det.csv")
    open(out, "w").write("earlier detections\n")
    return [ARGS.stagvio, "detect", "--config", cfg, "--images", os.path.join(ARGS.source, "tests", "data", "detect",
                                                                              "images"), "--out", out, "--quiet"], [out]


def s_detect_out_under_file(d):
    cfg = _tiny_darknet(d, False)
    f = os.path.join(d, "f")
    open(f, "w").write("a file\n")
    return [ARGS.stagvio, "detect", "--config", cfg, "--images",
            os.path.join(ARGS.source, "tests", "data", "detect", "images"), "--out", os.path.join(f, "det.csv"),
            "--quiet"], [f]


def _traj_files(d):
    gt = os.path.join(d, "gt.tum")
    est = os.path.join(d, "est.kitti")
    with open(gt, "w") as f:
        for i in range(40):
            f.write("%.9f %.3f 0 0 0 0 0 1\n" % (1403715529.0 + 0.05 * i, 0.1 * i))
    with open(est, "w") as f:
        for i in range(20):
            f.write("1 0 0 %.3f 0 1 0 0 0 0 1 0\n" % (0.1 * i))
    return gt, est


def s_eval_stamped_vs_unstamped(d):
    gt, est = _traj_files(d)
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", est], [gt, est]


def s_eval_by_index(d):
    gt, est = _traj_files(d)
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", est, "--by-index", "--align", "none"], [gt, est]


def s_eval_zero_quaternion(d):
    gt, _ = _traj_files(d)
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", gt, "--gt-to-est", "0", "0", "0", "0", "0", "0", "0"], [gt]


def s_eval_nan_max_diff(d):
    gt, _ = _traj_files(d)
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", gt, "--max-diff", "nan"], [gt]


def s_eval_json_under_file(d):
    gt, _ = _traj_files(d)
    f = os.path.join(d, "f")
    open(f, "w").write("a file\n")
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", gt, "--json", os.path.join(f, "r.json")], [gt, f]


def s_eval_json_is_the_gt(d):
    gt, est = _traj_files(d)
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", est, "--json", gt], [gt, est]


def s_eval_malformed(d):
    gt, _ = _traj_files(d)
    bad = os.path.join(d, "bad.tum")
    open(bad, "w").write("1 2 3\n")
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", bad], [gt, bad]


def s_demo_nan_jitter(d):
    return [ARGS.stagvio, "demo", "--jitter", "nan", "--frames", "3"], []


def s_sim_nan_duration(d):
    return [ARGS.stagvio, "sim", "--duration", "nan", "--out", os.path.join(d, "s")], []


# --- outputs that would collide with other data ------------------------------------

def _real_dataset(d, name="other"):
    """A copy of the fixture without mav0/stagvio: a dataset stagvio sim did not write."""
    dst = os.path.join(d, name)
    shutil.copytree(BASE, dst)
    shutil.rmtree(os.path.join(dst, "mav0", "stagvio"))
    return dst


def sentinel_overlays(d):
    """A --visualize folder holding an earlier run's overlays (to be kept on failure)."""
    v = os.path.join(d, "vis")
    os.makedirs(v)
    for stamp in ("1600000000000000000", "1600000000050000000"):
        with open(os.path.join(v, stamp + ".png"), "wb") as f:
            f.write(b"earlier overlay " + stamp.encode())
    return v


def s_config_duplicate_key(d):
    cfg = os.path.join(d, "cfg.yaml")
    text = open(os.path.join(BASE, "config.yaml")).read() + "g_norm: 9.7\n"
    open(cfg, "w").write(text)
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--config", cfg), [seq, out, cfg]


def s_sim_over_a_dataset(d):
    other = _real_dataset(d)
    return [ARGS.stagvio, "sim", "--duration", "0.5", "--width", "188", "--height", "120", "--quiet", "--out",
            other], [other]


def s_sim_into_a_folder_with_files(d):
    f = os.path.join(d, "notes")
    os.makedirs(f)
    open(os.path.join(f, "todo.txt"), "w").write("mine\n")
    return [ARGS.stagvio, "sim", "--duration", "0.5", "--width", "188", "--height", "120", "--quiet", "--out",
            f], [f]


def s_sim_rerun_replaces_whole(d):
    seq = copy_base(d)
    open(os.path.join(seq, "mav0", "cam0", "data", "1.png"), "wb").write(b"a stale image")
    return [ARGS.stagvio, "sim", "--duration", "0.5", "--width", "188", "--height", "120", "--quiet", "--out",
            seq], []


def no_stale_image(d):
    p = os.path.join(d, "seq", "mav0", "cam0", "data", "1.png")
    return "the earlier sequence's stale image is still there" if os.path.exists(p) else None


def s_visualize_into_another_dataset(d):
    seq, out, other = copy_base(d), sentinel_out(d), _real_dataset(d)
    return run_cmd(seq, out, "--visualize", os.path.join(other, "mav0", "cam0", "data")), [seq, out, other]


def s_out_into_another_dataset(d):
    seq, other = copy_base(d), _real_dataset(d)
    return run_cmd(seq, os.path.join(other, "results")), [seq, other]


def s_visualize_folder_with_other_files(d):
    seq, out = copy_base(d), sentinel_out(d)
    v = os.path.join(d, "photos")
    os.makedirs(v)
    open(os.path.join(v, "holiday.jpg"), "wb").write(b"mine")
    return run_cmd(seq, out, "--visualize", v), [seq, out, v]


def s_failing_rerun_keeps_overlays(d):
    seq, out = copy_base(d), sentinel_out(d)
    vis = sentinel_overlays(d)
    lines = rows(imu_csv(seq))
    idx = data_rows(lines)
    lines[idx[-3]] = "not,a,valid,imu,row"
    set_rows(imu_csv(seq), lines)
    return run_cmd(seq, out, "--visualize", vis), [seq, out, vis]


def s_out_locked_by_another_run(d):
    seq, out = copy_base(d), sentinel_out(d)
    # util-linux flock(1) takes the same flock(2) lock a running `stagvio run` holds.
    holder = subprocess.Popen(["flock", "--exclusive", out, "sleep", "60"])
    CLEANUP.append(holder.kill)
    deadline = time.time() + 10
    while time.time() < deadline and subprocess.run(["flock", "--nonblock", out, "true"]).returncode == 0:
        time.sleep(0.05)
    return run_cmd(seq, out), [seq, out]


def s_interrupted_run(d):
    # A longer sequence, interrupted once a few overlays are staged.
    seq = os.path.join(d, "long")
    rc, o = sh([ARGS.stagvio, "sim", "--duration", "20", "--width", "188", "--height", "120", "--quiet", "--out", seq])
    if rc != 0:
        raise RuntimeError("fixture sim failed: " + o)
    out, vis = sentinel_out(d), sentinel_overlays(d)
    script = ('"$@" & p=$!; for i in $(seq 400); do n=$(ls "%s"/.vis.partial-$p 2>/dev/null | wc -l); '
              '[ "$n" -ge 3 ] && break; sleep 0.02; done; kill -INT $p; wait $p' % d)
    return ["bash", "-c", script, "run"] + run_cmd(seq, out, "--visualize", vis), [seq, out, vis]


def _tiny_disk(d, size="96k"):
    """A small tmpfs under d, or None where mounting is not permitted."""
    m = os.path.join(d, "disk")
    os.makedirs(m)
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=" + size, "tmpfs", m], stdout=subprocess.DEVNULL,
                      stderr=subprocess.DEVNULL).returncode != 0:
        return None
    CLEANUP.append(lambda: subprocess.run(["umount", m]))
    return m


def s_visualize_video_on_a_full_disk(d):
    disk = _tiny_disk(d)
    if disk is None:
        raise Skip("cannot mount a small tmpfs here (needs root)")
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--visualize", os.path.join(disk, "v.avi")), [seq, out]


def s_sim_larger_than_the_disk(d):
    disk = _tiny_disk(d, "1m")  # room for the IMU files and the first frames
    if disk is None:
        raise Skip("cannot mount a small tmpfs here (needs root)")
    return [ARGS.stagvio, "sim", "--duration", "10", "--width", "188", "--height", "120", "--quiet", "--out",
            os.path.join(disk, "seq")], []


def s_eval_sim3_hidden_scale(d):
    gt, _ = _traj_files(d)
    est = os.path.join(d, "half.tum")
    with open(est, "w") as f:
        for line in rows(gt):
            v = line.split()
            if len(v) == 8 and not line.startswith("#"):
                f.write("%s %.9f %.9f %.9f %s\n" % (v[0], float(v[1]) / 3, float(v[2]) / 3, float(v[3]) / 3,
                                                    " ".join(v[4:])))
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", est, "--align", "sim3"], [gt, est]



def s_eval_json_into_a_dataset(d):
    gt, _ = _traj_files(d)
    other = _real_dataset(d)
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", gt, "--json",
            os.path.join(other, "mav0", "state_groundtruth_estimate0", "data.csv")], [gt, other]


def s_eval_json_and_markdown_one_file(d):
    gt, _ = _traj_files(d)
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", gt, "--json", os.path.join(d, "r.out"), "--markdown",
            os.path.join(d, "r.out")], [gt]


def _out_holding_detections(d):
    """A sequence, and an --out folder whose diagnostics.csv holds its detections."""
    seq = copy_base(d)
    o = os.path.join(d, "o")
    os.makedirs(o)
    det = os.path.join(o, "diagnostics.csv")
    shutil.copy(os.path.join(seq, "mav0", "stagvio", "detections.csv"), det)
    return seq, o, det


def s_run_out_file_is_the_detections(d):
    seq, o, det = _out_holding_detections(d)
    return run_cmd(seq, o, "--detections", det), [seq, o]


def s_detect_out_is_the_config(d):
    cfg = os.path.join(d, "detect.yaml")
    shutil.copy(os.path.join(BASE, "config.yaml"), cfg)
    return [ARGS.stagvio, "detect", "--config", cfg, "--dataset", copy_base(d), "--out", cfg, "--quiet"], [cfg]


def s_sim_over_a_sequence_with_a_note(d):
    seq = copy_base(d)
    open(os.path.join(seq, "mav0", "cam0", "notes.txt"), "w").write("mine\n")
    return [ARGS.stagvio, "sim", "--duration", "0.5", "--width", "188", "--height", "120", "--quiet", "--out",
            seq], [seq]


def s_rerun_after_a_killed_run(d):
    seq, out = copy_base(d), sentinel_out(d)
    for n in ("trajectory.tum.partial-999999999", "states.csv.partial-999999999"):
        open(os.path.join(out, n), "w").write("left by a killed run\n")
    os.makedirs(os.path.join(d, ".vis.partial-999999999"))
    return run_cmd(seq, out, "--visualize", os.path.join(d, "vis")), [seq]


def s_imu_shifted_past_the_images(d):
    def f(L, idx):
        for i in idx:
            v = L[i].split(",")
            v[0] = str(int(v[0]) + 100 * 10**9)
            L[i] = ",".join(v)
    return _imu_edit(d, f)


def s_imu_in_g(d):
    def f(L, idx):
        for i in idx:
            v = L[i].split(",")
            for k in (4, 5, 6):
                v[k] = "%.9f" % (float(v[k]) / 9.81)
            L[i] = ",".join(v)
    return _imu_edit(d, f)


def s_config_absurd_imu_noise(d):
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--config", _edited_config(d, "acc_n:", "acc_n: 1.0e6")), [seq, out]


def s_config_duplicate_in_flow_map(d):
    cfg = os.path.join(d, "cfg.yaml")
    text = open(os.path.join(BASE, "config.yaml")).read()
    text = text.replace("  estimator: { type: sliding_window }", "  estimator: { type: sliding_window, type: none }")
    open(cfg, "w").write(text)
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--config", cfg), [seq, out, cfg]


def s_config_conflicting_extrinsics(d):
    cfg = os.path.join(d, "cfg.yaml")
    text = open(os.path.join(BASE, "config.yaml")).read()
    text += ("body_T_cam0: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
             "   data: [1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n")
    open(cfg, "w").write(text)
    seq, out = copy_base(d), sentinel_out(d)
    return run_cmd(seq, out, "--config", cfg), [seq, out, cfg]


def s_eval_plot_file_is_the_est(d):
    gt, _ = _traj_files(d)
    pl = os.path.join(d, "pl")
    os.makedirs(pl)
    est = os.path.join(pl, "trajectories.png")
    shutil.copy(gt, est)
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", est, "--est-format", "tum", "--plot", pl], [gt, est]


def s_run_out_file_is_the_configs_replay_file(d):
    seq, o, det = _out_holding_detections(d)
    text = open(os.path.join(BASE, "config.yaml")).read().replace("replay: { file: mav0/stagvio/detections.csv }",
                                                                "replay: { file: %s }" % det)
    cfg = os.path.join(d, "cfg.yaml")
    open(cfg, "w").write(text)
    return run_cmd(seq, o, "--config", cfg), [seq, o, cfg]


def s_eval_plot_hard_link_into_a_dataset(d):
    gt, _ = _traj_files(d)
    seq = copy_base(d)
    pl = os.path.join(d, "pl")
    os.makedirs(pl)
    img = os.path.join(seq, "mav0", "cam0", "data", sorted(os.listdir(os.path.join(seq, "mav0", "cam0", "data")))[0])
    os.link(img, os.path.join(pl, "trajectories.png"))
    return [ARGS.stagvio, "eval", "--gt", gt, "--est", gt, "--plot", pl, "--quiet"], [seq]


def s_run_out_holds_the_configs_camera_file(d):
    seq = copy_base(d)
    o = os.path.join(d, "o")
    os.makedirs(o)
    # The intrinsics in a camera file that happens to be named like an output.
    cfg_lines = rows(os.path.join(BASE, "config.yaml"))
    cam_keys = ("model_type", "camera_name", "image_width", "image_height", "distortion_parameters",
                "projection_parameters")
    cam, rest, inside = ["%YAML:1.0"], [], False
    for l in cfg_lines[1:]:
        top = not l.startswith(" ")
        if top:
            inside = l.split(":")[0] in cam_keys
        (cam if inside else rest).append(l)
    set_rows(os.path.join(o, "summary.json"), cam)
    cfg = os.path.join(o, "cfg.yaml")
    set_rows(cfg, [cfg_lines[0], "cam0_calib: \"summary.json\""] + rest)
    return run_cmd(seq, os.path.join(d, "o"), "--config", cfg), [seq, o]

CLI_PARSE_ERROR = 105  # CLI11's exit code for a rejected option value
E = 1  # a stagvio::Error

# name, setup, expected rc, regex on the output, outputs untouched on this run
CASES = [
    ("visualize_under_a_file", s_visualize_under_file, E, r"error: --visualize: cannot create .*f/vis.* is a file"),
    ("visualize_video_under_a_file", s_visualize_video_under_file, E, r"error: --visualize: cannot write .* is a file"),
    ("visualize_into_the_dataset", s_visualize_into_dataset, E, r"error: --visualize: .* is inside the input"),
    ("out_into_the_dataset", s_out_into_dataset, E, r"error: --out: .* is inside the input"),
    ("out_is_a_file", s_out_is_a_file, E, r"error: --out: .* exists and is not a folder"),
    ("out_is_a_dangling_symlink", s_out_dangling_symlink, E,
     r"error: --out: .*out is a symbolic link to .*missing-target, which does not exist"),
    ("rerun_into_out_says_so", s_rerun_into_out, 0,
     r"already holds results .*replaced if this run succeeds(.|\n)*replacing the earlier results"),
    ("failing_rerun_keeps_earlier_results", s_failing_rerun_keeps_results, E, r"error: .*imu0/data.csv:\d+:"),
    ("run_help_says_out_is_replaced", s_run_help, 0, r"replaced,\s+but only when the run succeeds"),
    ("config_without_projection_parameters", s_config_without_projection, E,
     r"error: .*cfg.yaml: key 'projection_parameters': missing"),
    ("config_without_image_width", s_config_without_image_width, E, r"error: .*cfg.yaml: key 'image_width': missing"),
    ("config_corrupt_yaml", s_config_corrupt_yaml, E, r"error: .*cfg.yaml"),
    ("config_empty", s_config_empty, E, r"error: .*cfg.yaml"),
    ("config_matrix_bad_rows", s_config_matrix_bad_rows, E,
     r"error: .*cfg.yaml: key 'extrinsicRotation': expected a 3x3 !!opencv-matrix"),
    ("config_absurd_k1", s_config_absurd_k1, E,
     r"error: .*cfg.yaml: key 'distortion_parameters.k1': must move the image corners by less than 5x"),
    ("config_principal_point_outside", s_config_principal_point_outside, E,
     r"error: .*cfg.yaml: key 'projection_parameters.cx': must be inside the image"),
    ("config_lever_arm_too_long", s_config_lever_arm_too_long, E,
     r"error: .*cfg.yaml: key 'extrinsicTranslation': a camera-IMU lever arm of 1e\+06 m"),
    ("detections_empty_file_warns", s_detections_empty, 0, r"warning: .*empty.csv holds no detection"),
    ("detections_of_other_stamps_warn", s_detections_of_other_stamps, 0,
     r"0 of \d+ frames matched a stamp(.|\n)*warning: no frame's stamp is in .*other.csv"),
    ("detections_from_a_device", s_detections_device, E, r"error: --detections /dev/zero: not a regular file"),
    ("init_from_gt_without_overlap", s_init_from_gt_without_overlap, E,
     r"error: --init-from-gt: the ground truth has no sample within 0.05 s of the first frame"),
    ("config_invalid_bytes", s_config_invalid_bytes, E, r"^stagvio: error: .*cfg.yaml: (cannot parse|invalid) YAML"),
    ("bag_huge_record_length", s_bag_huge_record_length, E, r"^stagvio: error: .*x.bag: cannot read as a ROS 1 bag"),
    ("bag_header_field_overflow", s_bag_header_field_overflow, E, r"^stagvio: error: .*x.bag: cannot read as a ROS 1 bag"),
    ("png16_holding_8bit_values", s_png16_8bit_values, 0, r"frames \(\d+ tracked\).* [1-9][0-9]*\.\d+ features"),
    ("image_wrong_size", s_image_wrong_size, E, r"error: frame .*png: InvalidArgument: .* is 100x60, the camera is 188x120"),
    ("image_missing", s_image_missing, 0, r"frame skipped: cannot read image(.|\n)*skipped 1 unreadable frames"),
    ("image_empty_file", s_image_empty_file, 0, r"frame skipped: cannot read image(.|\n)*skipped 1 unreadable frames"),
    ("cam0_stamp_absurd", s_cam_stamp_absurd, E, r"error: .*cam0/data.csv:\d+: timestamp 9000000000000000000 .*corrupt"),
    ("cam0_duplicate_row_skipped", s_cam_duplicate_row, 0, r"skipped 1 image rows with a duplicated timestamp"),
    ("cam0_out_of_order", s_cam_out_of_order, E, r"error: .*cam0/data.csv:\d+: timestamp .* is not after the previous"),
    ("imu_stamp_absurd", s_imu_stamp_absurd, E, r"error: .*imu0/data.csv:\d+: timestamp 9000000000000000000 .*corrupt"),
    ("imu_header_only", s_imu_header_only, E, r"error: .*the IMU stream has no sample"),
    ("imu_empty_file", s_imu_empty_file, E, r"error: .*the IMU stream has no sample"),
    ("imu_nan_rejected", s_imu_nan, 0, r"IMU sample skipped: .*(.|\n)*1 rejected IMU samples"),
    ("imu_inf_rejected", s_imu_inf, 0, r"IMU sample skipped: .*(.|\n)*1 rejected IMU samples"),
    ("imu_duplicate_rejected", s_imu_duplicate, 0, r"IMU sample skipped: .*(.|\n)*1 rejected IMU samples"),
    ("imu_out_of_order_rejected", s_imu_out_of_order, 0, r"IMU sample skipped: .*(.|\n)*1 rejected IMU samples"),
    ("imu_gap_survives", s_imu_gap, 0, r"stagvio run: \d+ frames"),
    ("csv_with_utf8_bom", s_csv_with_utf8_bom, 0, r"stagvio run: \d+ frames(.|\n)*ATE \(posyaw-aligned\)"),
    ("imu_sparse_rate_named", s_imu_sparse, 0, r"IMU: \d+ samples at 10.00 Hz(.|\n)*warning: the IMU rate \(10.00 Hz\)"),
    ("imu_starting_late_named", s_imu_starts_late, 0, r"warning: the IMU starts 0.\d+ s after the first image"),
    ("imu_ending_early_named", s_imu_ends_early, 0, r"warning: the IMU ends 0.\d+ s before the last image"),
    ("imu_corrupt_row", s_imu_corrupt_row, E, r"error: .*imu0/data.csv:\d+: expected 7 fields"),
    ("corrupt_bag", s_corrupt_bag, E, r"error: .*x\.bag"),
    ("missing_model", s_missing_model, E, r"error: .*no_such.onnx"),
    ("darknet_weights_truncated", s_darknet_truncated, E, r"error: .*tiny.weights' hold \d+ bytes but cfg .* needs 404"),
    ("detect_out_under_a_file", s_detect_out_under_file, E, r"^stagvio: error: --out: cannot write .* is a file"),
    ("eval_stamped_vs_unstamped", s_eval_stamped_vs_unstamped, E, r"error: the estimate has no timestamps.*--by-index"),
    ("eval_by_index_when_asked", s_eval_by_index, 0, r"stagvio eval: 1 estimate"),
    ("eval_zero_quaternion", s_eval_zero_quaternion, E, r"error: --gt-to-est: the quaternion .* must be unit"),
    ("eval_nan_max_diff", s_eval_nan_max_diff, CLI_PARSE_ERROR, r"--max-diff.*finite"),
    ("eval_json_under_a_file", s_eval_json_under_file, E, r"error: --json: cannot write .* is a file"),
    ("eval_json_is_the_gt", s_eval_json_is_the_gt, E, r"error: --json .* is the --gt input: it would be replaced"),
    ("eval_malformed_file", s_eval_malformed, E, r"error: .*bad.tum:1: cannot detect the trajectory format"),
    ("demo_nan_jitter", s_demo_nan_jitter, CLI_PARSE_ERROR, r"--jitter.*finite"),
    ("sim_nan_duration", s_sim_nan_duration, CLI_PARSE_ERROR, r"--duration.*finite"),
    ("config_duplicate_key", s_config_duplicate_key, E,
     r"error: .*cfg.yaml: key 'g_norm' is given twice \(lines \d+ and \d+\)"),
    ("sim_over_a_dataset", s_sim_over_a_dataset, E,
     r"error: --out: .*other is not empty and is not an earlier `stagvio sim` sequence"),
    ("sim_into_a_folder_with_files", s_sim_into_a_folder_with_files, E, r"error: --out: .*notes .*it holds todo.txt"),
    ("sim_rerun_replaces_the_whole_sequence", s_sim_rerun_replaces_whole, 0, r"stagvio sim: wrote", no_stale_image),
    ("visualize_into_another_dataset", s_visualize_into_another_dataset, E,
     r"error: --visualize: .*other/mav0/cam0/data is inside the dataset .*other"),
    ("out_into_another_dataset", s_out_into_another_dataset, E, r"error: --out: .*results is inside the dataset"),
    ("visualize_folder_with_other_files", s_visualize_folder_with_other_files, E,
     r"error: --visualize: .*photos holds holiday.jpg, which is not an overlay"),
    ("failing_rerun_keeps_earlier_overlays", s_failing_rerun_keeps_overlays, E, r"error: .*imu0/data.csv:\d+:"),
    ("out_locked_by_another_run", s_out_locked_by_another_run, E,
     r"error: --out: .*out is being written by another stagvio process"),
    ("interrupted_run_removes_partial_outputs", s_interrupted_run, 130,
     r"interrupted by SIGINT: stopped; its partial outputs were removed, earlier results are kept"),
    ("visualize_video_on_a_full_disk", s_visualize_video_on_a_full_disk, E,
     r"error: --visualize: .*v.avi: the video's last frame cannot be read back \(disk full\?\)"),
    ("sim_larger_than_the_disk", s_sim_larger_than_the_disk, E, r"error: --out: the sequence needs about .* GiB"),
    ("eval_sim3_hidden_scale_warned", s_eval_sim3_hidden_scale, 0, r"warning: half: the Sim3 scale is 3"),
    ("eval_json_into_a_dataset", s_eval_json_into_a_dataset, E, r"error: --json: .*data.csv is inside the dataset"),
    ("eval_json_and_markdown_one_file", s_eval_json_and_markdown_one_file, E,
     r"error: --json and --markdown both name .*r.out"),
    ("run_out_file_is_the_detections", s_run_out_file_is_the_detections, E,
     r"error: --out .*o/diagnostics.csv is the --detections input"),
    ("detect_out_is_the_config", s_detect_out_is_the_config, E, r"error: --out .*detect.yaml is the --config input"),
    ("sim_over_a_sequence_with_a_note", s_sim_over_a_sequence_with_a_note, E, r"it holds mav0/cam0/notes.txt"),
    ("rerun_after_a_killed_run_sweeps_its_partials", s_rerun_after_a_killed_run, 0,
     r"removed 3 partial outputs of an earlier run that was killed"),
    ("imu_shifted_past_the_images", s_imu_shifted_past_the_images, E,
     r"error: .*the IMU stream does not overlap the images .*its first sample is 9\d(\.\d+)? s after the last image"),
    ("imu_in_g_named", s_imu_in_g, 0, r"warning: the accelerometer's mean norm is 1.\d+ m/s\^2 against g_norm"),
    ("config_absurd_imu_noise", s_config_absurd_imu_noise, E, r"error: .*cfg.yaml: key 'acc_n': must be in \[1e-6, 10\]"),
    ("config_duplicate_in_a_flow_map", s_config_duplicate_in_flow_map, E,
     r"error: .*cfg.yaml: key 'stagvio.estimator.type' is given twice"),
    ("eval_plot_file_is_the_est", s_eval_plot_file_is_the_est, E,
     r"error: --plot .*pl/trajectories.png is the --est input"),
    ("run_out_file_is_the_configs_replay_file", s_run_out_file_is_the_configs_replay_file, E,
     r"error: --out .*o/diagnostics.csv is the config's replay file input"),
    ("eval_plot_hard_link_into_a_dataset", s_eval_plot_hard_link_into_a_dataset, 0, r"stagvio eval: 1 estimate"),
    ("run_out_holds_the_configs_camera_file", s_run_out_holds_the_configs_camera_file, E,
     r"error: --out .*o/summary.json is the config's camera file input"),
    ("config_conflicting_extrinsics", s_config_conflicting_extrinsics, E,
     r"error: .*cfg.yaml: key 'extrinsic(Rotation|Translation)': differs from body_T_cam0's"),
]


def main():
    global ARGS, BASE
    ap = argparse.ArgumentParser()
    ap.add_argument("--stagvio", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--only", default="")
    ARGS = ap.parse_args()
    shutil.rmtree(ARGS.work, ignore_errors=True)
    os.makedirs(ARGS.work)
    BASE = os.path.join(ARGS.work, "base")
    rc, out = sh([ARGS.stagvio, "sim", "--env", "day", "--level", "low", "--duration", "1.0", "--width", "188",
                  "--height", "120", "--seed", "2", "--quiet", "--out", BASE])
    if rc != 0:
        print("fixture: stagvio sim failed (%d):\n%s" % (rc, out))
        return 1
    failures = 0
    ran = 0
    skipped = 0
    for name, setup, want_rc, regex, *post in CASES:
        if ARGS.only and not re.search(ARGS.only, name):
            continue
        d = os.path.join(ARGS.work, name)
        os.makedirs(d)
        try:
            try:
                cmd, keep = setup(d)
            except Skip as e:
                skipped += 1
                print("skip %-40s %s" % (name, e))
                continue
            ran += 1
            before = {p: tree_digest(p) for p in keep}
            rc, out = sh(cmd)
            problems = []
            if rc != want_rc:
                problems.append("exit code %d, expected %d" % (rc, want_rc))
            if not re.search(regex, out, re.MULTILINE):
                problems.append("output does not match /%s/" % regex)
            for p in keep:
                after = tree_digest(p)
                if after != before[p]:
                    changed = sorted(set(after.items()) ^ set(before[p].items()))
                    problems.append("%s was touched: %s" % (p, ", ".join(sorted({k for k, _ in changed}))[:300]))
            # Whatever happened, nothing half-written stays behind.
            for root, dirs, files in os.walk(d):
                for n in dirs + files:
                    if ".partial" in n:
                        problems.append("left behind: " + os.path.relpath(os.path.join(root, n), d))
            for check in post:
                problem = check(d)
                if problem:
                    problems.append(problem)
        finally:
            while CLEANUP:
                CLEANUP.pop()()
        if problems:
            failures += 1
            print("FAIL %-40s %s\n  $ %s\n%s" % (name, "; ".join(problems), " ".join(cmd),
                                                 "\n".join("  | " + l for l in out.splitlines()[-15:])))
        else:
            print("ok   %-40s rc=%d" % (name, rc))
    if skipped:
        print("%d rows skipped (see above)" % skipped)
    print("%d of %d rows passed" % (ran - failures, ran))
    return 1 if failures or ran == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
