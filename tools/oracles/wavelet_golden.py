"""Golden outputs of PyWavelets for gyroarray's wavelet transforms and denoiser (issue 5).

For every wavelet gyroarray offers (haar, db1-db20, sym2-sym20, coif1-coif17), every mode,
an even and an odd length (two random signals) and every level 1..dwt_max_level:
- c = pywt.wavedec(x, w, mode, level): the coefficients [cA_n, cD_n, .., cD_1];
- pywt.waverec(c, w, mode)[:n];
- the default denoiser of the issue: s = median(|c[-1]|)/0.6745, t = s*sqrt(2*ln(n)),
  soft-threshold c[1:], y = pywt.waverec(c, w, mode)[:n].
And pywt.swt / pywt.iswt (levels 1..4, n = 256) with the same universal soft thresholds;
and pywt.dwt / pywt.idwt of signals of 1 to 13 samples, shorter than most filters.

Each array is stored as the SHA-256 of its little-endian doubles (zeros made +0.0 first), so
equal hashes mean equal bits; db4 at its deepest level is also stored in full, to show the
difference when there is one. The tests (`crates/gyroarray/tests/wavelet_golden.rs`) need no
Python.

    pip install -r tools/oracles/requirements.txt
    python3 tools/oracles/wavelet_golden.py > tests/golden/wavelet_pywt.json
"""
import hashlib
import json
import math
import sys

import numpy as np
import pywt

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from wavelet_banks import NAMES  # noqa: E402

MODES = list(pywt.Modes.modes)
LENGTHS = {"even": (256, 20261213), "odd": (211, 20261214)}


def digest(arrays):
    h = hashlib.sha256()
    for a in arrays:
        h.update((np.asarray(a, dtype="<f8") + 0.0).tobytes())
    return h.hexdigest()


def universal(detail, n):
    s = np.median(np.abs(detail)) / 0.6745
    t = s * np.sqrt(2 * np.log(n))
    assert np.log(n) == math.log(n), "numpy's log differs from libm's here: pick another length"
    return t


def denoise(x, w, mode, level):
    c = pywt.wavedec(x, w, mode, level)
    t = universal(c[-1], len(x))
    c[1:] = [pywt.threshold(d, t, "soft") for d in c[1:]]
    return pywt.waverec(c, w, mode)[: len(x)]


def main():
    signals = {}
    for key, (n, seed) in LENGTHS.items():
        rng = np.random.default_rng(seed)
        # A slow random walk and a sine under white noise: a gyro rate.
        x = np.cumsum(rng.standard_normal(n)) * 0.05 + np.sin(np.arange(n) * 0.07) + rng.standard_normal(n)
        signals[key] = x
    cases = []
    full = []
    for name in NAMES:
        w = pywt.Wavelet(name)
        for key, x in signals.items():
            n = len(x)
            top = pywt.dwt_max_level(n, w.dec_len)
            for mode in MODES:
                for level in range(1, top + 1):
                    c = pywt.wavedec(x, w, mode, level)
                    rec = pywt.waverec(c, w, mode)[:n]
                    den = denoise(x, w, mode, level)
                    cases.append({
                        "wavelet": name, "signal": key, "mode": mode, "level": level,
                        "lengths": [len(a) for a in c],
                        "coeffs": digest(c), "waverec": digest([rec]), "denoised": digest([den]),
                    })
                    if name == "db4" and level == top:
                        full.append({"wavelet": name, "signal": key, "mode": mode, "level": level,
                                     "coeffs": [a.tolist() for a in c], "denoised": den.tolist()})
    swt_cases = []
    x = signals["even"]
    for name in NAMES:
        w = pywt.Wavelet(name)
        for level in range(1, 5):
            c = pywt.swt(x, w, level)
            t = universal(c[-1][1], len(x))
            thr = [(a, pywt.threshold(d, t, "soft")) for a, d in c]
            y = pywt.iswt(thr, w)
            swt_cases.append({"wavelet": name, "level": level,
                              "coeffs": digest([v for pair in c for v in pair]),
                              "iswt": digest([pywt.iswt(c, w)]), "denoised": digest([y])})
    # Single levels of short signals (the extension wraps around several times) and inverse
    # levels of few coefficients, for a short and a long filter of each family.
    short_cases = []
    rng = np.random.default_rng(20261215)
    for name in ["haar", "db3", "db20", "sym9", "coif5", "coif17"]:
        w = pywt.Wavelet(name)
        for n in [1, 2, 3, 5, 8, 13]:
            xs = rng.standard_normal(n)
            for mode in MODES:
                try:
                    a, d = pywt.dwt(xs, w, mode)
                except ValueError:  # one sample has no mirror in reflect and antireflect
                    short_cases.append({"wavelet": name, "mode": mode, "x": xs.tolist(), "dwt": None})
                    continue
                case = {"wavelet": name, "mode": mode, "x": xs.tolist(), "dwt": digest([a, d])}
                if mode == "periodization" or n >= w.dec_len // 2:
                    case["idwt"] = digest([pywt.idwt(xs, xs[::-1].copy(), w, mode)])
                short_cases.append(case)
    json.dump({
        "generator": "tools/oracles/wavelet_golden.py",
        "pywt": pywt.__version__, "numpy": np.__version__,
        "signals": {k: v.tolist() for k, v in signals.items()},
        "cases": cases, "full": full, "swt": swt_cases, "short": short_cases,
    }, sys.stdout, separators=(",", ":"))


if __name__ == "__main__":
    main()
