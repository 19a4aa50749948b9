#!/usr/bin/env python3
"""Kalibr noise entries of one IMU log from allantools, for crates/gyroarray-io/tests/kalibr_golden.rs.

    pip install -r tools/oracles/requirements.txt
    python3 tools/oracles/kalibr_golden.py > tests/golden/kalibr_allantools.json

The log: 2 h at 100 Hz of three gyros (rad/s) and three accelerometers (m/s^2, gravity on z),
each white noise of density N plus a bias random walk of density K, the densities of a
consumer MEMS IMU. The noise is made by a generator that the Rust test repeats bit for bit:
splitmix64 uniforms (53 bits), twelve of them summed in order less 6 (unit variance, the
Irwin-Hall approximation of a normal: the Allan variance sees only its variance), the walk a
running sum in order.

For each channel, what Kalibr's entries are on the Allan deviation, read off allantools'
oadev at the octave taus as allan_variance_ros reads them:
- noise density: the -1/2 line through the points where the white noise dominates (tau up
  to a tenth of the crossover of the two lines), fitted in log-log with its slope held at
  -1/2 (each point weighted by its equivalent degrees of freedom, allantools' Greenhall edf),
  read at tau = 1 s;
- random walk: the +1/2 line through the points where the walk dominates (from ten times the
  crossover up to the usable N/4), its slope held at +1/2 and weighted alike, read at
  tau = 3 s.
The reference is the line through this run's points, not the injected K.
"""
import json
import sys

import allantools
import allantools.ci as aci
import numpy as np

RATE = 1000.0
SAMPLES = 7_200_000
# (name, white density N, walk density K, offset); gyros in rad/s/sqrt(Hz) and rad/s^2/sqrt(Hz),
# accelerometers in m/s^2/sqrt(Hz) and m/s^3/sqrt(Hz). The two lines cross at
# tau_c = sqrt(3) N / K, 0.1 to 0.2 s: each line is then read where the other is a hundredth
# of the variance or less (tau_c / 10 and below, 10 tau_c and above), the walk's from 1-2 s
# on, where its points rest on thousands of degrees of freedom (a walk's deviation at taus
# near the run's length is one draw that scatters by tens of per cent about K).
CHANNELS = [
    ("gx", 1.7e-4, 2.0e-3, 0.0),
    ("gy", 2.0e-4, 2.5e-3, 0.0),
    ("gz", 1.5e-4, 1.5e-3, 0.0),
    ("ax", 2.0e-3, 2.5e-2, 0.0),
    ("ay", 1.8e-3, 1.6e-2, 0.0),
    ("az", 2.5e-3, 3.0e-2, 9.80665),
]
# Draws made at once (the uniforms of a chunk take 12 * 8 bytes each).
CHUNK = 1_000_000
SEED = 20261224
MASK = (1 << 64) - 1


def splitmix64(state, n):
    """n outputs of splitmix64 from `state` (uint64 arithmetic wraps), and the next state."""
    k = np.arange(1, n + 1, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = np.uint64(state) + k * np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return z, (state + n * 0x9E3779B97F4A7C15) & MASK


def normals(state, n):
    """n unit-variance draws: twelve uniforms (k >> 11) * 2^-53 per draw, summed in order, less 6."""
    out = np.empty(n)
    for start in range(0, n, CHUNK):
        k = min(CHUNK, n - start)
        z, state = splitmix64(state, 12 * k)
        u = ((z >> np.uint64(11)).astype(np.float64) * (2.0**-53)).reshape(k, 12)
        acc = np.zeros(k)
        for j in range(12):
            acc = acc + u[:, j]
        out[start : start + k] = acc - 6.0
    return out, state


def channel(state, white, walk, offset):
    """white * sqrt(rate) * w1 + running sum of walk / sqrt(rate) * w2 + offset."""
    w1, state = normals(state, SAMPLES)
    w2, state = normals(state, SAMPLES)
    steps = (walk / np.sqrt(RATE)) * w2
    bias = np.cumsum(steps)
    return (white * np.sqrt(RATE)) * w1 + bias + offset, state


def main():
    state = SEED
    out = {
        "made_by": "tools/oracles/kalibr_golden.py",
        "allantools": allantools.__version__,
        "numpy": np.__version__,
        "rate_hz": RATE,
        "samples": SAMPLES,
        "seed": SEED,
        "channels": [],
    }
    for name, white, walk, offset in CHANNELS:
        y, state = channel(state, white, walk, offset)
        ms = [2**k for k in range(0, 40) if 2**k <= (SAMPLES + 1) // 4]
        taus_in = np.array(ms, dtype=float) / RATE
        taus, devs, _, _ = allantools.oadev(y, rate=RATE, data_type="freq", taus=taus_in)
        crossover = np.sqrt(3.0) * white / walk

        def line(sel, slope, alpha, at):
            # log dev = slope log tau + b, least squares with the slope held, each point weighted
            # by the inverse variance of its log, 2 edf (allantools' Greenhall edf for the
            # line's noise type alpha: 0 white, -2 random walk of the rate):
            # b = sum(w (log dev - slope log tau)) / sum(w).
            ms = np.rint(taus[sel] * RATE).astype(int)
            w = np.array([aci.edf_greenhall(alpha=alpha, d=2, m=int(m), N=SAMPLES + 1, overlapping=True) for m in ms])
            b = np.sum(w * (np.log(devs[sel]) - slope * np.log(taus[sel]))) / np.sum(w)
            return float(np.exp(b + slope * np.log(at)))

        white_sel = taus <= crossover / 10.0
        walk_sel = taus >= 10.0 * crossover
        one = line(white_sel, -0.5, 0, 1.0)
        at3 = line(walk_sel, 0.5, -2, 3.0)
        out["channels"].append(
            {
                "name": name,
                "white": white,
                "walk": walk,
                "offset": offset,
                "noise_density": float(one),
                "random_walk": at3,
                "noise_density_taus": [float(t) for t in taus[white_sel]],
                "random_walk_taus": [float(t) for t in taus[walk_sel]],
                "first": float(y[0]),
                "last": float(y[-1]),
            }
        )
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
