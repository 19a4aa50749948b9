#!/usr/bin/env python3
"""The broadband true-rate profile `gyroarray compare` ships: the random-motion part of the KTH
MIMU4444 recording (experiment 1), the z gyros of its 8 IMUs averaged, smoothed (zero-phase
4th-order Butterworth at 8 Hz, which also rounds the +-2000 deg/s saturation the shaking
reaches), its mean removed and scaled to a std of 40 deg/s (peaks under 90 deg/s, inside an
MPU-6050's +-250). Written as `time_s,rate_dps` at the recording's 62.5 Hz.

Source: hcarlsso/Self-Calibration-Inertial-Sensor-Arrays-BCD.jl,
experimental_data/calibration/exp_1/data.bin (MIT licence, Copyright (c) its authors),
Carlsson, Skog, Jalden, "Self-Calibration of Inertial Sensor Arrays", IEEE Sensors Journal
21(6), 2021; exported as a CSV of deg/s with the IMUs rotated into one board frame.

    python3 tools/profiles/kth_random_motion.py EXP_1_GYRO.csv > crates/gyroarray-io/data/kth_random_motion.csv

numpy 1.26+ and scipy 1.11+.
"""
import sys

import numpy as np
from scipy import signal

# The last static pose ends at sample 30941 (the dataset's static-segment list); the motion
# starts 50 samples (0.8 s) later.
MOTION_FROM = 30941 + 50
CUTOFF_HZ = 8.0
STD_DPS = 40.0


def main(path):
    d = np.loadtxt(path, delimiter=",", skiprows=1)
    t, fs = d[:, 0], 62.5
    z = d[MOTION_FROM:, [1 + 3 * k + 2 for k in range(8)]].mean(axis=1)
    b, a = signal.butter(4, CUTOFF_HZ / (fs / 2))
    y = signal.filtfilt(b, a, z)
    y = (y - y.mean()) * STD_DPS / y.std()
    out = sys.stdout
    out.write("time_s,rate_dps\n")
    for ti, yi in zip(t[MOTION_FROM:] - t[MOTION_FROM], y):
        out.write(f"{ti:.6f},{yi:.4f}\n")


if __name__ == "__main__":
    main(sys.argv[1])
