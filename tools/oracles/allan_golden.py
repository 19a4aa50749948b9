#!/usr/bin/env python3
"""Golden Allan-family deviations from allantools, for crates/gyroarray/tests/allan_golden.rs.

    pip install -r tools/oracles/requirements.txt
    python3 tools/oracles/allan_golden.py > tests/golden/allan_allantools.json

Rate ("freq") data of several noise types, lengths and rates, seeded; for each, OADEV, ADEV,
MDEV and OHDEV from allantools with data_type="freq" at every averaging factor (short series)
or at a spread of them including the largest valid one (long series). Floats are written with
repr, so they read back bit for bit.
"""
import json
import sys

import allantools
import allantools.ci as aci
import numpy as np

FUNCS = {"oadev": allantools.oadev, "adev": allantools.adev, "mdev": allantools.mdev, "ohdev": allantools.ohdev}
# Greenhall & Riley shape (d, overlapping, modified), the lag-1 differencing limit and the
# alpha range each estimator converges for (alpha + 2d > 1; gyroarray clamps into it).
SHAPE = {"adev": (2, False, False), "oadev": (2, True, False), "mdev": (2, True, True), "ohdev": (3, True, False)}
DMAX = {"adev": 2, "oadev": 2, "mdev": 2, "ohdev": 3}
ALPHA = {"adev": (-2, 2), "oadev": (-2, 2), "mdev": (-2, 2), "ohdev": (-4, 2)}


def confidence(dev_name, y, m, dev):
    """alpha (lag-1 noise id), Greenhall edf and the one-sigma interval, or None (< 30 blocks)."""
    if len(y) // m < 30:
        return None
    alpha = aci.autocorr_noise_id(y, m, data_type="freq", dmin=0, dmax=DMAX[dev_name])[0]
    lo, hi = ALPHA[dev_name]
    alpha = int(min(max(alpha, lo), hi))
    d, overlapping, modified = SHAPE[dev_name]
    try:
        edf = aci.edf_greenhall(alpha=alpha, d=d, m=m, N=len(y) + 1, overlapping=overlapping, modified=modified)
    except (AssertionError, NotImplementedError):
        # allantools 2024.06 asserts on table 2's alpha = -4 row and has no case 4 for K <= d
        return None
    ci_low, ci_high = aci.confidence_interval(dev, edf, ci=aci.ONE_SIGMA_CI)
    return alpha, float(edf), float(ci_low), float(ci_high)


def datasets():
    rng = np.random.default_rng(20261213)
    yield "white_100hz", 100.0, 0.3 * rng.standard_normal(3001)
    yield "random_walk_offset_1hz", 1.0, 5.0 + 0.01 * np.cumsum(rng.standard_normal(2000))
    np.random.seed(7)  # allantools.noise uses the legacy global generator
    yield "flicker_10hz", 10.0, allantools.noise.pink(2500) * 1e-2
    # White and flicker phase noise, as rate data (differences of the phase).
    yield "white_pm_1hz", 1.0, np.diff(rng.standard_normal(3001))
    np.random.seed(11)
    yield "flicker_pm_1hz", 1.0, np.diff(allantools.noise.pink(3001))
    lsb = 1.0 / 131.0
    yield "quantized_150hz", 150.0, np.round((0.2 * rng.standard_normal(1500) + 0.03) / lsb) * lsb
    yield "short_all_taus", 2.0, rng.standard_normal(61)
    yield "tiny", 1.0, np.array([1.0, 3.0, 2.0, 5.0, 4.0, 4.5, 0.5])


def factors(n):
    """A spread of averaging factors for a series of n rate samples."""
    if n <= 100:
        return list(range(1, n + 1))
    picks = set(2 ** k for k in range(0, 20)) | {1, 3, 5, 7, 10, 13, 20, 33, 50, 77, 100, 150, 333, 500, 777}
    # the largest valid factors of every deviation
    picks |= set(range(n // 3 - 2, n // 3 + 2)) | set(range(n // 2 - 2, n // 2 + 2))
    return sorted(m for m in picks if 1 <= m <= n)


def main():
    sets = []
    for name, rate, y in datasets():
        y = np.asarray(y, dtype=float)
        results = {}
        for dev, f in FUNCS.items():
            taus = np.array(factors(len(y)), dtype=float) / rate
            t, d, _e, n = f(y, rate=rate, data_type="freq", taus=taus)
            ms = [int(round(v * rate)) for v in t]
            conf = [confidence(dev, y, mm, dd) for mm, dd in zip(ms, d)]
            results[dev] = {
                "m": ms,
                "dev": [float(v) for v in d],
                "n": [int(v) for v in n],
                "alpha": [c[0] if c else None for c in conf],
                "edf": [c[1] if c else None for c in conf],
                "ci_low": [c[2] if c else None for c in conf],
                "ci_high": [c[3] if c else None for c in conf],
            }
        sets.append({"name": name, "rate_hz": rate, "data": [float(v) for v in y], "results": results})
    grid = []
    for alpha in range(-4, 3):
        for d in (1, 2, 3):
            if alpha + 2 * d <= 1:
                continue
            for m in (1, 2, 3, 5, 10, 33, 100, 1000):
                for n in (50, 1000, 100000):
                    for overlapping, modified in ((False, False), (True, False), (True, True)):
                        if (d + 1) * m >= n:
                            continue
                        try:
                            e = aci.edf_greenhall(alpha=alpha, d=d, m=m, N=n, overlapping=overlapping, modified=modified)
                        except (AssertionError, NotImplementedError):
                            continue
                        grid.append({"alpha": alpha, "d": d, "m": m, "n": n, "overlapping": overlapping,
                                     "modified": modified, "edf": float(e)})
    out = {
        "generator": "tools/oracles/allan_golden.py",
        "allantools": allantools.__version__,
        "numpy": np.__version__,
        "datasets": sets,
        "edf_grid": grid,
    }
    json.dump(out, sys.stdout, indent=0)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
