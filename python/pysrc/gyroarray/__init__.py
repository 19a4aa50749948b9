"""gyroarray: MEMS gyro arrays in Rust, from Python.

Allantools-shaped deviations (``oadev``, ``adev``, ``mdev``, ``ohdev``: same signature,
defaults, tau grids and return values as allantools 2024.6), computed in Rust with the GIL
released; and ``OadevAccumulator``, an overlapping Allan deviation of a series in chunks that
merges exactly (picklable); ``gyroarray.dask`` spreads both over a Dask cluster.
"""

from ._native import OadevAccumulator, __version__, adev, mdev, oadev, ohdev

__all__ = ["OadevAccumulator", "__version__", "adev", "mdev", "oadev", "ohdev"]
