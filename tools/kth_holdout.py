#!/usr/bin/env python3
"""The filters on a real board that moves, judged against an independent half of the board.

The KTH MIMU4444 array (experiment 1: 8 IMUs at 62.5 Hz, 20 poses held ~22 s each with turns
between them; MIT licence, Carlsson, Skog & Jalden, IEEE Sensors J. 21(6), 2021) has no true
rate, but it has eight gyros per axis. This script calibrates the z gyros of IMUs 1-4 on the
first pose, filters those four over the poses and the turns (the first 495 s, before the
random motion that saturates), and compares each output with the mean of IMUs 5-8, whose noise
is independent of theirs:

- at rest: the std of each output about its mean within each pose (2 s into it), pooled;
- in the turns: the RMS of output - reference (less the constant offset between the two halves
  at rest), with the reference's own noise variance at rest taken out. The reference gyros see
  the rate through their own low-pass; the ladder filters (kalman, sage-husa) undo it, so their
  output is passed through the calibrated sensor low-pass before the comparison.

    python3 tools/kth_holdout.py KTH_DIR [--gyroarray target/release/gyroarray]

KTH_DIR holds exp_1_gyro.csv and exp_1_static_segments.csv. Needs numpy
(tools/oracles/requirements.txt).
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

RATE = 62.5
END_S = 495.0
ARRAY = [f"imu{k}_gz_dps" for k in range(1, 5)]
REFERENCE = [f"imu{k}_gz_dps" for k in range(5, 9)]
METHODS = ["average", "kalman", "sage-husa", "kalman-paper", "sage-husa-paper"]
LADDER = {"kalman", "sage-husa"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("kth_dir")
    ap.add_argument("--gyroarray", default=os.path.join(os.path.dirname(__file__), "..", "target", "release", "gyroarray"))
    a = ap.parse_args()
    src = os.path.join(a.kth_dir, "exp_1_gyro.csv")
    segs = [(int(r["i_start"]), int(r["i_end_excl"])) for r in csv.DictReader(open(os.path.join(a.kth_dir, "exp_1_static_segments.csv")))]
    with tempfile.TemporaryDirectory() as tmp:
        cut = os.path.join(tmp, "kth.csv")
        with open(src) as f, open(cut, "w") as g:
            g.write(f.readline())
            for line in f:
                if float(line.split(",", 1)[0]) < END_S:
                    g.write(line)
        model = os.path.join(tmp, "model.json")
        cols = ",".join(ARRAY)
        a0, b0 = segs[0]
        run = lambda *args: subprocess.run([a.gyroarray, *args, "-q"], check=True)
        run("calibrate", cut, "--columns", cols, "--start", str(a0 / RATE), "--end", str(b0 / RATE), "-o", model)
        fc = json.load(open(model))["sensor"]["bandwidth_hz"]
        outs = {}
        for m in METHODS:
            out = os.path.join(tmp, f"{m}.csv")
            run("denoise", cut, "--columns", cols, "--method", m, "--model", model, "-o", out)
            outs[m] = np.genfromtxt(out, delimiter=",", names=True)["rate"]
        d = np.genfromtxt(cut, delimiter=",", names=True)
    n = len(d)
    raw = np.mean([d[c] for c in ARRAY], axis=0)
    ref = np.mean([d[c] for c in REFERENCE], axis=0)
    skip = int(2 * RATE)
    rest = np.zeros(n, bool)
    turns = np.ones(n, bool)
    turns[: segs[0][0]] = False
    for s0, s1 in segs:
        rest[s0 + skip : min(s1, n)] = True
        turns[max(s0 - 10, 0) : s1 + 10] = False

    def rest_std(x):
        v = [np.var(x[s0 + skip : s1]) * len(x[s0 + skip : s1]) for s0, s1 in segs if s1 - s0 > skip + 10]
        k = sum(len(x[s0 + skip : s1]) for s0, s1 in segs if s1 - s0 > skip + 10)
        return math.sqrt(sum(v) / k)

    ref_noise = rest_std(ref)
    offset = np.mean(raw[rest] - ref[rest])
    # No low-pass in the model (calibrate saw none): the ladder does not undo one either.
    alpha = 1.0 if fc is None else 1 - math.exp(-2 * math.pi * fc / RATE)

    def lowpass(x):
        y = np.empty_like(x)
        s = x[0]
        for i, v in enumerate(x):
            s += alpha * (v - s)
            y[i] = s
        return y

    def score(y, seen):
        e = seen[turns] - ref[turns] - offset
        return rest_std(y), math.sqrt(max(np.mean(e**2) - ref_noise**2, 0.0))

    print(f"# KTH MIMU4444 exp. 1, z gyros: IMUs 1-4 filtered, IMUs 5-8 the reference")
    print(f"calibrated on samples {a0}..{b0}; sensor bandwidth {'none seen' if fc is None else f'{fc:.2f} Hz'}; turns: {turns.sum() / RATE:.0f} s, "
          f"rate up to {np.abs(ref[turns]).max():.0f} deg/s (RMS {math.sqrt(np.mean(ref[turns] ** 2)):.1f}); "
          f"reference noise at rest {ref_noise:.4f} deg/s\n")
    print("| method | std at rest, deg/s | vs raw | RMS error in the turns, deg/s | vs raw |")
    print("| --- | --- | --- | --- | --- |")
    r0 = score(raw, raw)
    for m in ["raw"] + METHODS:
        y = raw if m == "raw" else outs[m]
        label = m + (" (turns: through the sensor low-pass)" if m in LADDER else "")
        s = score(y, lowpass(y) if m in LADDER else y)
        print(f"| {label} | {s[0]:.4f} | {s[0] / r0[0]:.2f}x | {s[1]:.4f} | {s[1] / r0[1]:.2f}x |")
    print("\nper pose, std at rest vs raw (min - max):")
    ratios = {m: [np.std(outs[m][s0 + skip : s1]) / np.std(raw[s0 + skip : s1]) for s0, s1 in segs] for m in METHODS}
    pose_raw = [np.std(raw[s0 + skip : s1]) for s0, s1 in segs]
    print(f"  raw noise {min(pose_raw):.3f} - {max(pose_raw):.3f} deg/s (the calibration pose: {pose_raw[0]:.3f})")
    for m in METHODS:
        print(f"  {m}: {min(ratios[m]):.2f} - {max(ratios[m]):.2f}x")


if __name__ == "__main__":
    sys.exit(main())
