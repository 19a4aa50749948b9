"""gyroarray's allantools-shaped functions against allantools 2024.6 itself, and the
mergeable accumulator against the whole series: fresh seeded random inputs each run."""

import pickle
import re
from pathlib import Path

import allantools
import numpy as np
import pytest

import gyroarray

FUNCTIONS = ["oadev", "adev", "mdev", "ohdev"]
REL = 1e-9


def series(n, seed, kind="walk"):
    rng = np.random.default_rng(seed)
    white = rng.standard_normal(n)
    if kind == "walk":
        return 250.0 + 0.3 * white + np.cumsum(0.001 * rng.standard_normal(n))
    return white


def same(got, want, what):
    taus, devs, errs, ns = got
    wt, wd, we, wn = want
    assert np.array_equal(taus, wt), f"{what}: taus {taus} vs {wt}"
    assert np.array_equal(ns, wn), f"{what}: ns {ns} vs {wn}"
    np.testing.assert_allclose(devs, wd, rtol=REL, atol=0, err_msg=f"{what}: devs")
    np.testing.assert_allclose(errs, we, rtol=REL, atol=0, err_msg=f"{what}: errs")


@pytest.mark.parametrize("name", FUNCTIONS)
@pytest.mark.parametrize("data_type", ["freq", "phase"])
@pytest.mark.parametrize("seed", range(4))
def test_equal_to_allantools(name, data_type, seed):
    n = [1000, 4097, 12345, 30000][seed]
    rate = [1.0, 100.0, 62.5, 150.0][seed]
    y = series(n, seed, "walk" if seed % 2 else "white")
    if data_type == "phase":
        y = np.cumsum(y) / rate
    ours, theirs = getattr(gyroarray, name), getattr(allantools, name)
    for taus in [None, "octave", "decade", np.array([1, 3, 7.5, 20, 1e9]) / rate]:
        same(ours(y, rate, data_type, taus), theirs(y, rate=rate, data_type=data_type, taus=taus), f"{name} {taus!r}")
    if n <= 4097:
        same(ours(y, rate, data_type, "all"), theirs(y, rate=rate, data_type=data_type, taus="all"), f"{name} all")


@pytest.mark.parametrize("seed", range(2))
def test_long_series_over_many_pieces(seed):
    # Longer than the pieces the phase is summed in by the threads (2^18) and than the blocks
    # of the all-taus pass (4096), of odd length, at a large mean (a rate of 250 deg/s).
    n = 1_000_003 + 77_777 * seed
    y = series(n, 100 + seed)
    for data_type, data in (("freq", y), ("phase", np.cumsum(y) / 100.0)):
        got = gyroarray.oadev(data, rate=100.0, data_type=data_type, taus="octave")
        want = allantools.oadev(data, rate=100.0, data_type=data_type, taus="octave")
        same(got, want, f"oadev {data_type} n={n}")


def test_defaults_lists_and_edges():
    y = list(series(500, 7, "white"))
    same(gyroarray.oadev(y), allantools.oadev(y), "defaults on a list")
    ints = np.arange(100) % 7
    same(gyroarray.adev(ints, 2.0, "freq"), allantools.adev(ints, rate=2.0, data_type="freq"), "ints")
    # NaNs at the ends of frequency data are trimmed, as allantools does.
    z = np.concatenate([[np.nan, np.nan], series(600, 8, "white"), [np.nan]])
    same(gyroarray.oadev(z, 1.0, "freq"), allantools.oadev(z, rate=1.0, data_type="freq"), "trimmed NaNs")
    with pytest.raises(ValueError):
        gyroarray.oadev(y, 1.0, "rate")
    with pytest.raises(ValueError):
        gyroarray.oadev(y, 1.0, "freq", "fortnightly")


def test_version_is_the_crates():
    cargo = (Path(__file__).parents[2] / "Cargo.toml").read_text()
    version = re.search(r'^version = "([^"]+)"', cargo, re.M).group(1)
    assert gyroarray.__version__ == version


@pytest.mark.parametrize("seed", range(3))
def test_accumulator_chunks_merge_to_the_whole_and_to_allantools(seed):
    rate, m_max = 100.0, 1 << 12
    y = series(60_000 + 7_000 * seed, seed)
    rng = np.random.default_rng(100 + seed)
    cuts = np.sort(np.concatenate([[0, len(y)], rng.integers(0, len(y), 5 + seed)]))
    parts = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        acc = gyroarray.OadevAccumulator(rate, m_max)
        for piece in np.array_split(y[a:b], 3):
            acc.push(piece)
        parts.append(pickle.loads(pickle.dumps(acc)))
    merged = parts[0]
    for p in parts[1:]:
        merged.merge(p)
    whole = gyroarray.OadevAccumulator(rate, m_max)
    whole.push(y)
    assert merged.samples == whole.samples == len(y)
    mt, md, mn = merged.result()
    wt, wd, wn = whole.result()
    assert np.array_equal(mt, wt) and np.array_equal(mn, wn)
    np.testing.assert_allclose(md, wd, rtol=REL, atol=0)
    at, ad, _, an = allantools.oadev(y, rate=rate, data_type="freq", taus="octave")
    keep = at * rate <= m_max
    assert np.array_equal(mt, at[keep]) and np.array_equal(mn, an[keep])
    np.testing.assert_allclose(md, ad[keep], rtol=REL, atol=0)


def test_accumulator_refuses_what_does_not_fit():
    with pytest.raises(ValueError):
        gyroarray.OadevAccumulator(0.0, 16)
    with pytest.raises(ValueError):
        gyroarray.OadevAccumulator(1.0, 16).merge(gyroarray.OadevAccumulator(1.0, 32))
    with pytest.raises(ValueError):
        gyroarray.OadevAccumulator(1.0, 16).merge(gyroarray.OadevAccumulator(2.0, 16))
    assert "m_max=16" in repr(gyroarray.OadevAccumulator(1.0, 16))
