"""gyroarray.oadev against allantools.oadev on the same 1e7 samples, octave taus, in one
process, alternating, best of N runs each, on frequency data (rates) and on its phase:
`python bench/python_oadev.py [N] [SAMPLES]`."""

import sys
import time

import allantools
import numpy as np

import gyroarray

runs = int(sys.argv[1]) if len(sys.argv) > 1 else 3
n = int(float(sys.argv[2])) if len(sys.argv) > 2 else 10_000_000
y = np.random.default_rng(1).standard_normal(n)
data = {"freq": y, "phase": np.cumsum(y) / 100.0}
for data_type, d in data.items():
    best = {"gyroarray": float("inf"), "allantools": float("inf")}
    for _ in range(runs):
        for name, f in [("gyroarray", gyroarray.oadev), ("allantools", allantools.oadev)]:
            t = time.perf_counter()
            out = f(d, rate=100.0, data_type=data_type, taus="octave")
            best[name] = min(best[name], time.perf_counter() - t)
    g, a = best["gyroarray"], best["allantools"]
    print(f"oadev, {data_type} data, {n:.0e} samples, octave taus ({len(out[0])} taus), best of {runs}:")
    print(f"  gyroarray  {g:.3f} s\n  allantools {a:.3f} s\n  ratio      {a / g:.1f}x")
