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
import numpy as np

FUNCS = {"oadev": allantools.oadev, "adev": allantools.adev, "mdev": allantools.mdev, "ohdev": allantools.ohdev}


def datasets():
    rng = np.random.default_rng(20261213)
    yield "white_100hz", 100.0, 0.3 * rng.standard_normal(3001)
    yield "random_walk_offset_1hz", 1.0, 5.0 + 0.01 * np.cumsum(rng.standard_normal(2000))
    np.random.seed(7)  # allantools.noise uses the legacy global generator
    yield "flicker_10hz", 10.0, allantools.noise.pink(2500) * 1e-2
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
            results[dev] = {
                "m": [int(round(v * rate)) for v in t],
                "dev": [float(v) for v in d],
                "n": [int(v) for v in n],
            }
        sets.append({"name": name, "rate_hz": rate, "data": [float(v) for v in y], "results": results})
    out = {
        "generator": "tools/oracles/allan_golden.py",
        "allantools": allantools.__version__,
        "numpy": np.__version__,
        "datasets": sets,
    }
    json.dump(out, sys.stdout, indent=0)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
