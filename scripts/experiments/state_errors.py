#!/usr/bin/env python3
"""Errors of a run's whole navigation state against a simulated sequence's truth, over time.

Usage: scripts/experiments/state_errors.py RUN/states.csv SEQ [--step S]

RUN/states.csv is written by `stagvio run`; SEQ is the sequence folder (EuRoC
layout with mav0/state_groundtruth_estimate0/data.csv and mav0/imu0/data.csv,
e.g. from `stagvio sim`). One row per S seconds (default 4) of the run:

- speed: estimated / true speed at the chunk's first frame;
- tilt: angle between the estimated and the true gravity direction in the body, deg;
- dba_w: accelerometer-bias error rotated into the world, m/s^2, and g*tilt_w: the
  horizontal specific force that the tilt error alone would explain. When the two
  agree, the estimator has moved along the tilt / accelerometer-bias direction that a
  short window cannot tell apart (they cancel in the accelerometer model);
- dbg: gyro-bias error, rad/s (body);
- yaw corr: sum over the chunk of each output frame's rotation about body z relative to
  the previous output frame, minus the gyro's rotation integrated with the estimate's
  own bias (rad). The gyro noise alone gives about 4e-5 rad per 20 Hz frame, so a
  chunk of 80 frames should sum to ~4e-4 rad; much more, with one sign, means each
  solve rotates the window (its yaw gauge) rather than following the gyro.

Pure Python (no numpy), so it runs wherever the project's scripts run.
"""
import argparse
import bisect
import csv
import math
import sys


def quat_to_R(w, x, y, z):
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def mul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def tr(A):
    return [[A[j][i] for j in range(3)] for i in range(3)]


def mv(A, v):
    return [sum(A[i][k] * v[k] for k in range(3)) for i in range(3)]


def exp_so3(w):
    th = math.sqrt(sum(c * c for c in w))
    if th < 1e-12:
        return [[1, -w[2], w[1]], [w[2], 1, -w[0]], [-w[1], w[0], 1]]
    k = [c / th for c in w]
    K = [[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]]
    KK = mul(K, K)
    s, c = math.sin(th), 1 - math.cos(th)
    return [[(1 if i == j else 0) + s * K[i][j] + c * KK[i][j] for j in range(3)] for i in range(3)]


def log_so3(M):
    c = max(-1.0, min(1.0, (M[0][0] + M[1][1] + M[2][2] - 1) / 2))
    th = math.acos(c)
    v = [M[2][1] - M[1][2], M[0][2] - M[2][0], M[1][0] - M[0][1]]
    f = 0.5 if th < 1e-9 else th / (2 * math.sin(th))
    return [f * x for x in v]


def read_rows(path, sep=","):
    try:
        with open(path) as f:
            return [list(map(float, r)) for r in csv.reader(f, delimiter=sep)
                    if r and not r[0].startswith("#") and r[0][:1].isdigit()]
    except OSError as e:
        sys.exit("state_errors.py: cannot read %s: %s" % (path, e))
    except ValueError as e:
        sys.exit("state_errors.py: %s is not numeric CSV: %s" % (path, e))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("states")
    ap.add_argument("seq")
    ap.add_argument("--step", type=float, default=4.0, help="seconds per row (> 0)")
    a = ap.parse_args()
    if not a.step > 0:
        sys.exit("state_errors.py: --step must be > 0")
    est = read_rows(a.states)
    gt = read_rows(a.seq + "/mav0/state_groundtruth_estimate0/data.csv")
    imu = read_rows(a.seq + "/mav0/imu0/data.csv")
    if len(est) < 2 or not gt or not imu:
        sys.exit("state_errors.py: need >= 2 estimated states, ground truth and IMU rows")
    if len(est[0]) < 17:
        sys.exit("state_errors.py: %s has %d columns, expected the 24 of states.csv" % (a.states, len(est[0])))
    gt_t = [g[0] for g in gt]
    imu_t = [m[0] for m in imu]
    t0 = gt[0][0]

    def gt_at(t):
        return gt[min(bisect.bisect_left(gt_t, t), len(gt) - 1)]

    def gyro_rotation(ta, tb, bg):
        i = bisect.bisect_left(imu_t, ta)
        M = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        while i < len(imu) and imu[i][0] < tb:
            t_next = imu[i + 1][0] if i + 1 < len(imu) and imu[i + 1][0] < tb else tb
            dt = (t_next - imu[i][0]) * 1e-9
            M = mul(M, exp_so3([(imu[i][1 + k] - bg[k]) * dt for k in range(3)]))
            i += 1
        return M

    print("| t s | speed est/true | tilt deg | dba_w m/s^2 | g*tilt_w m/s^2 | dbg rad/s | yaw corr rad |")
    print("|---|---|---|---|---|---|---|")
    start = 0
    while start < len(est):
        t_start = est[start][0]
        end = bisect.bisect_left([e[0] for e in est], t_start + a.step * 1e9, lo=start + 1)
        e, g = est[start], gt_at(t_start)
        Re, Rg = quat_to_R(*e[4:8]), quat_to_R(*g[4:8])
        ze, zg = mv(tr(Re), [0, 0, 1]), mv(tr(Rg), [0, 0, 1])
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, sum(p * q for p, q in zip(ze, zg))))))
        dba_w = mv(Rg, [e[14 + k] - g[14 + k] for k in range(3)])
        gtilt_w = mv(Rg, [9.81 * (zg[k] - ze[k]) for k in range(3)])
        dbg = [e[11 + k] - g[11 + k] for k in range(3)]
        ve, vg = math.sqrt(sum(x * x for x in e[8:11])), math.sqrt(sum(x * x for x in g[8:11]))
        yaw = 0.0
        for i in range(max(start, 1), min(end, len(est))):
            p, c = est[i - 1], est[i]
            rel = mul(tr(quat_to_R(*p[4:8])), quat_to_R(*c[4:8]))
            yaw += log_so3(mul(tr(gyro_rotation(p[0], c[0], p[11:14])), rel))[2]
        print("| %.1f | %s | %.3f | %s | %s | %s | %+.1e |" % (
            (t_start - t0) * 1e-9, "%.3f" % (ve / vg) if vg > 0.1 else "-", tilt,
            " ".join("%+.3f" % x for x in dba_w[:2]), " ".join("%+.3f" % x for x in gtilt_w[:2]),
            " ".join("%+.1e" % x for x in dbg), yaw))
        start = end


if __name__ == "__main__":
    main()
