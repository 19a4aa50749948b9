"""The Dask helpers on a two-worker LocalCluster bound to 127.0.0.1: eight chunks of 1e6
samples merged equal the whole series and allantools on it; many recordings in parallel."""

import allantools
import numpy as np
import pytest
import distributed

import gyroarray
from gyroarray.dask import map_recordings, oadev_chunks


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None, processes=True
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_eight_chunks_merged_on_the_cluster_equal_the_whole_and_allantools(client):
    rate, m_max = 100.0, 1 << 16
    rng = np.random.default_rng(2026)
    chunks = [0.2 + 0.3 * rng.standard_normal(1_000_000) for _ in range(8)]
    futures = client.scatter(chunks)
    merged = oadev_chunks(client, futures, rate, m_max)
    y = np.concatenate(chunks)
    whole = gyroarray.OadevAccumulator(rate, m_max)
    whole.push(y)
    (mt, md, mn), (wt, wd, wn) = merged.result(), whole.result()
    assert merged.samples == len(y)
    assert np.array_equal(mt, wt) and np.array_equal(mn, wn)
    np.testing.assert_allclose(md, wd, rtol=1e-9, atol=0)
    at, ad, _, an = allantools.oadev(y, rate=rate, data_type="freq", taus="octave")
    keep = at * rate <= m_max
    assert np.array_equal(mt, at[keep]) and np.array_equal(mn, an[keep])
    np.testing.assert_allclose(md, ad[keep], rtol=1e-9, atol=0)


def _analyse(seed, rate):
    y = np.random.default_rng(seed).standard_normal(20_000)
    return gyroarray.oadev(y, rate, "freq", "octave")[1]


def test_many_recordings_in_parallel(client):
    got = map_recordings(client, _analyse, range(6), rate=50.0)
    want = [_analyse(s, 50.0) for s in range(6)]
    assert len(got) == 6
    for g, w in zip(got, want):
        assert np.array_equal(g, w)
