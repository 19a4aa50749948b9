"""Spreading gyroarray over Dask (``dask.distributed``): many recordings at once, and one long
series in chunks whose Allan accumulators merge exactly.

The same code runs on a laptop's ``LocalCluster`` and on a real cluster: give it a
``Client`` connected to the cluster's scheduler (``Client("tcp://scheduler:8786")``) and have
the workers ``pip install`` the same gyroarray wheel. What travels between workers is an
accumulator, O(m_max) numbers (its sums and its first and last 2 m_max - 1 samples), never
the data; each merge costs O(m_max) work.
"""

from . import OadevAccumulator


def _accumulate(chunk, rate, m_max):
    acc = OadevAccumulator(rate, m_max)
    acc.push(chunk)
    return acc


def _merge(left, right):
    left.merge(right)
    return left


def oadev_chunks(client, chunks, rate, m_max):
    """The overlapping Allan deviation of the series that ``chunks`` (rate samples, in order;
    numpy arrays, or Dask futures of them) make up, each chunk's accumulator computed on a
    worker and merged in order by a tree reduction on the workers. Returns the merged
    ``OadevAccumulator`` (``.result()`` gives ``(taus, devs, ns)``)."""
    level = client.map(_accumulate, list(chunks), rate=rate, m_max=m_max, pure=False)
    if not level:
        raise ValueError("no chunks")
    while len(level) > 1:
        pairs = [level[i : i + 2] for i in range(0, len(level), 2)]
        level = [client.submit(_merge, *p, pure=False) if len(p) == 2 else p[0] for p in pairs]
    return level[0].result()


def map_recordings(client, function, items, **kwargs):
    """``function(item, **kwargs)`` for each item (a recording, a file name) on the workers,
    in parallel; the results in the items' order."""
    return client.gather(client.map(function, list(items), pure=False, **kwargs))
