"""Golden outputs of scipy.signal.welch for gyroarray's Welch spectrum (issue 23).

gyroarray::spectrum::welch is Welch's averaged periodogram as scipy computes it by default:
the periodic Hann window, 50% overlap, each segment's mean removed ('constant' detrend), the
one-sided density. For seeded signals of several kinds (white noise, white noise through a
first-order low-pass with a white floor, a random walk, a sine in noise), lengths (an exact
number of segments and a remainder) and segment lengths, this stores each input's samples
and scipy's frequencies and densities. The test (crates/gyroarray/tests/welch_golden.rs)
needs no Python.

    pip install -r tools/oracles/requirements.txt
    python3 tools/oracles/welch_golden.py > tests/golden/welch_scipy.json
"""
import json

import numpy as np
import scipy
from scipy import signal


def lowpassed(rng, n, fc, fs, floor):
    a = 1.0 - np.exp(-2.0 * np.pi * fc / fs)
    x = rng.standard_normal(n)
    y = signal.lfilter([a], [1.0, -(1.0 - a)], x)
    return y + floor * rng.standard_normal(n)


def main():
    rng = np.random.default_rng(20261219)
    cases = []
    specs = [
        ("white", 4096, 256, 100.0),
        ("white", 5000, 512, 150.0),
        ("lowpassed", 8192, 1024, 1000.0),
        ("lowpassed", 3000, 256, 62.5),
        ("random_walk", 4096, 512, 100.0),
        ("sine", 6000, 1024, 200.0),
    ]
    for kind, n, seg, fs in specs:
        if kind == "white":
            x = 0.3 * rng.standard_normal(n) + 5.0
        elif kind == "lowpassed":
            x = lowpassed(rng, n, fs / 12.0, fs, 0.05)
        elif kind == "random_walk":
            x = np.cumsum(0.01 * rng.standard_normal(n)) + 0.1 * rng.standard_normal(n)
        else:
            t = np.arange(n) / fs
            x = 0.5 * np.sin(2 * np.pi * 17.3 * t) + 0.2 * rng.standard_normal(n)
        f, p = signal.welch(x, fs=fs, nperseg=seg)
        cases.append(
            {
                "kind": kind,
                "rate_hz": fs,
                "segment": seg,
                "x": [float(v) for v in x],
                "freqs_hz": [float(v) for v in f],
                "psd": [float(v) for v in p],
            }
        )
    json.dump({"scipy": scipy.__version__, "numpy": np.__version__, "cases": cases}, fp=__import__("sys").stdout)


if __name__ == "__main__":
    main()
