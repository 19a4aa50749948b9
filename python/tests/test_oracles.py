"""gyroarray.denoise against the references nobody here wrote, run live on fresh seeded data:
the array Kalman filter and its RTS smoother against filterpy 1.4.5 (1e-9), the wavelet
threshold denoiser against PyWavelets 1.9.0 (the transform, the universal threshold from the
finest details, soft shrinkage, the inverse; decimated and stationary: bit for bit)."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import pywt
from filterpy.kalman import KalmanFilter

import gyroarray

# The random SPD matrices of the Rust golden files' generator.
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools" / "oracles"))
from kalman_golden import spd  # noqa: E402

RATE = 100.0


def kalman_case(n, seed, steps=3000):
    """A model {dt, q, r, x0, p0} of the state [b_1..b_n, w] and array data for it."""
    rng = np.random.default_rng(seed)
    s = n + 1
    r = spd(rng, n, 0.05**2)
    q = spd(rng, s, 1e-6)
    q[n, n] = 1e-3
    x0 = rng.standard_normal(s) * 0.1
    p0 = spd(rng, s, 0.01)
    t = np.arange(steps) / RATE
    w = np.cumsum(0.03 * rng.standard_normal(steps)) + 5.0 * np.sin(2 * np.pi * 0.5 * t)
    b = np.cumsum(1e-3 * rng.standard_normal((steps, n)), axis=0) + rng.standard_normal(n) * 0.05
    z = w[:, None] + b + rng.multivariate_normal(np.zeros(n), r, size=steps)
    model = {"dt": 1.0 / RATE, "q": q.tolist(), "r": r.tolist(), "x0": x0.tolist(), "p0": p0.tolist()}
    return model, z


def filterpy_run(model, z):
    n = z.shape[1]
    kf = KalmanFilter(dim_x=n + 1, dim_z=n)
    kf.F = np.eye(n + 1)
    kf.H = np.hstack([np.eye(n), np.ones((n, 1))])
    kf.Q = np.array(model["q"])
    kf.R = np.array(model["r"])
    kf.x = np.array(model["x0"]).reshape(n + 1, 1)
    kf.P = np.array(model["p0"])
    xs, ps = [], []
    for row in z:
        kf.predict()
        kf.update(row.reshape(n, 1))
        xs.append(kf.x.copy())
        ps.append(kf.P.copy())
    return np.array(xs), np.array(ps), kf


@pytest.mark.parametrize("n,seed", [(1, 11), (3, 12), (4, 13), (8, 14)])
def test_kalman_equals_filterpy(n, seed):
    model, z = kalman_case(n, seed)
    xs, ps, kf = filterpy_run(model, z)
    want = xs[:, n, 0]
    # The explicit matrices are exactly that model: the filter and the paper's form.
    for method in ("kalman", "kalman-paper"):
        got = gyroarray.denoise(z, RATE, method, model=model)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12, err_msg=method)
    smoothed, _, _, _ = kf.rts_smoother(xs, ps)
    got = gyroarray.denoise(z, RATE, "kalman", model=model, smooth=True)
    np.testing.assert_allclose(got, smoothed[:, n, 0], rtol=1e-9, atol=1e-12, err_msg="rts")


def pywt_denoise(x, wavelet, mode, level):
    c = pywt.wavedec(x, wavelet, mode, level)
    t = np.median(np.abs(c[-1])) / 0.6745 * math.sqrt(2 * math.log(len(x)))
    c[1:] = [pywt.threshold(d, t, "soft") for d in c[1:]]
    return pywt.waverec(c, wavelet, mode)[: len(x)]


def pywt_swt_denoise(x, wavelet, level):
    c = pywt.swt(x, wavelet, level)
    t = np.median(np.abs(c[-1][1])) / 0.6745 * math.sqrt(2 * math.log(len(x)))
    return pywt.iswt([(a, pywt.threshold(d, t, "soft")) for a, d in c], wavelet)


def rate_signal(seed, n):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    return 3.0 * np.sin(2 * np.pi * 0.7 * t) + np.cumsum(0.02 * rng.standard_normal(n)) + rng.standard_normal(n)


@pytest.mark.parametrize(
    "seed,n,wavelet,mode,level",
    [
        (21, 1000, "db4", "symmetric", None),
        (22, 777, "sym8", "periodization", 4),
        (23, 2048, "coif3", "reflect", 5),
        (24, 513, "haar", "zero", None),
        (25, 4001, "db10", "smooth", 3),
        (26, 1500, "sym5", "antisymmetric", 2),
    ],
)
def test_wavelet_equals_pywavelets(seed, n, wavelet, mode, level):
    x = rate_signal(seed, n)
    deepest = pywt.dwt_max_level(n, pywt.Wavelet(wavelet).dec_len)
    want = pywt_denoise(x, wavelet, mode, level if level is not None else deepest)
    options = {"wavelet": wavelet, "mode": mode}
    if level is not None:
        options["level"] = level
    got = gyroarray.denoise(x, RATE, "wavelet", **options)
    # The same operations in the same order: equal to the bit.
    assert np.array_equal(got, want), f"max difference {np.max(np.abs(got - want))}"
    # An array with equal weights: its mean, denoised.
    pair = np.column_stack([x - 0.25, x + 0.25])
    got = gyroarray.denoise(pair, RATE, "wavelet", weights="equal", **options)
    want = pywt_denoise(pair @ np.array([0.5, 0.5]), wavelet, mode, level if level is not None else deepest)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed,wavelet,level", [(31, "sym8", 3), (32, "db2", 4), (33, "haar", 1)])
def test_swt_equals_pywavelets(seed, wavelet, level):
    x = rate_signal(seed, 512)
    want = pywt_swt_denoise(x, wavelet, level)
    got = gyroarray.denoise(x, RATE, "wavelet", wavelet=wavelet, transform="swt", level=level)
    assert np.array_equal(got, want), f"max difference {np.max(np.abs(got - want))}"
