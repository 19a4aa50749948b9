"""gyroarray: MEMS gyro arrays in Rust, from Python.

Allantools-shaped deviations (``oadev``, ``adev``, ``mdev``, ``ohdev``: same signature,
defaults, tau grids and return values as allantools 2024.6), computed in Rust with the GIL
released; and ``OadevAccumulator``, an overlapping Allan deviation of a series in chunks that
merges exactly (picklable); ``gyroarray.dask`` spreads both over a Dask cluster.

The engine in the CLI's vocabulary, each the same code path as its subcommand: ``allan``
(``gyroarray allan --format json``), ``simulate`` (``gyroarray simulate``), ``calibrate``
(``gyroarray calibrate``: a ``gyroarray.model/1`` dict) and ``denoise`` (``gyroarray denoise``).
Rates are in deg/s throughout.
"""

import json
import os

import numpy as np

from . import _native
from ._native import ONE_SIGMA, OadevAccumulator, __version__, adev, mdev, oadev, ohdev

__all__ = [
    "ONE_SIGMA",
    "OadevAccumulator",
    "__version__",
    "adev",
    "allan",
    "calibrate",
    "denoise",
    "mdev",
    "oadev",
    "ohdev",
    "simulate",
]

#: The adaptive filters' bandwidth at rest, Hz (``gyroarray calibrate --bandwidth``'s default).
REST_BANDWIDTH_HZ = 0.5


def _names(data, names):
    """The channel names: given, or gyro_1..gyro_N as ``gyroarray simulate`` writes them."""
    width = 1 if np.ndim(data) == 1 else np.shape(data)[1]
    if names is None:
        return [f"gyro_{i + 1}" for i in range(width)]
    names = [str(n) for n in ([names] if isinstance(names, str) else names)]
    return names


def allan(
    rates,
    rate,
    taus="octave",
    deviation="oadev",
    ci=ONE_SIGMA,
    tau_max="usable",
    fit_tau_min=None,
    names=None,
):
    """The Allan analysis of rates in deg/s, as ``gyroarray allan --format json``.

    ``rates``: a 1-D array (one gyro) or a 2-D array (samples x channels); ``rate`` in Hz.
    ``taus``: ``"octave"``, ``"decade"``, ``"all"``, ``"per-decade:N"`` or seconds;
    ``deviation``: ``"oadev"``, ``"adev"``, ``"mdev"``, ``"ohdev"``; ``ci``: the intervals'
    confidence level (one sigma, 0.683, by default); ``tau_max``: ``"usable"`` (Stable32's stop
    ratios), ``"full"`` or seconds; ``fit_tau_min``: fit the noise terms from this tau up, s
    (default: from the first tau the IEEE 952 model describes).

    Returns for a 1-D array the dict of one channel of the CLI's report: ``name``,
    ``samples``, ``points`` (``tau_s``, ``m``, ``dev``, ``ci_low``, ``ci_high``, ``edf``,
    ``alpha``, ``alpha_identified``), ``noise`` (``arw_deg_sqrt_h``,
    ``bias_instability_deg_h``, ``rrw_deg_h_sqrt_h``, ``quantization_deg``,
    ``rate_ramp_deg_h2``, each ``value``, ``ci_low``, ``ci_high``, ``upper_bound_only``; None
    without a fit), ``read_off`` and ``kalibr``; for a 2-D array a list of them.
    """
    names = _names(rates, names)
    text = _native.allan_json(rates, float(rate), taus, deviation, float(ci), tau_max, fit_tau_min, names)
    channels = json.loads(text)
    return channels[0] if np.ndim(rates) == 1 else channels


def simulate(
    preset=None,
    seed=None,
    duration=None,
    samples=None,
    profile=None,
    config=None,
    rate=None,
    gyros=None,
):
    """A simulated gyro array, as ``gyroarray simulate``: the same seed, the same numbers.

    ``preset``: ``"paper"`` (the default without a config: the source paper's 4-gyro
    MPU-6050 array at 150 Hz, 72,000 samples) or ``"mpu6050"``; ``seed`` (default 1);
    ``duration`` in s or ``samples``; ``profile``: the true motion as the CLI's ``--profile``
    (``"static"``, ``"static:RATE_DPS"``, ``"sine:AMPLITUDE_DPS:FREQ_HZ[:PHASE_DEG]"``,
    ``"csv:FILE"``); ``config``: a TOML file's path or a dict of the same keys; ``rate`` in Hz,
    ``gyros`` the array's size. Keywords override the config, which overrides its preset.

    Returns a dict: ``time_s`` (samples), ``gyros`` (samples x N, deg/s), ``truth`` (the true
    rate, deg/s) and ``rate_hz``.
    """
    config_path = config_json = None
    if isinstance(config, (str, os.PathLike)):
        config_path = os.fspath(config)
    elif config is not None:
        config_json = json.dumps(config)
    time_s, rates, truth, rate_hz = _native.simulate(
        preset, seed, duration, samples, profile, config_path, config_json, rate, gyros
    )
    return {"time_s": time_s, "gyros": rates, "truth": truth, "rate_hz": rate_hz}


def calibrate(static, rate, names=None, sensor_bandwidth=None, bandwidth=REST_BANDWIDTH_HZ, source="gyroarray.calibrate"):
    """The array's noise model from a recording at rest, as ``gyroarray calibrate``.

    ``static``: samples x gyros in deg/s (the board still); ``rate`` in Hz; ``names`` of the
    gyros (default gyro_1..gyro_N); ``sensor_bandwidth`` in Hz (default: estimated from the
    noise's spectrum); ``bandwidth``: the adaptive filters' rest bandwidth the tuning section
    reports. Returns the ``gyroarray.model/1`` dict (R, the bias random walk, each gyro's
    IEEE 952 terms, the correlations, the fused terms, the sensor, the tuning) that
    ``denoise(..., model=)`` takes and ``json.dump`` writes as the CLI's model file.
    """
    names = _names(static, names)
    text = _native.calibrate_json(static, float(rate), names, sensor_bandwidth, float(bandwidth), source)
    return json.loads(text)


def _option(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "none"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def denoise(data, rate, method="sage-husa", model=None, *, bandwidth=None, q_omega=None, each=False, **options):
    """The fused, filtered rate of an array recording, as ``gyroarray denoise``.

    ``data``: samples x gyros (or one gyro, 1-D) in deg/s; ``rate`` in Hz; ``method``:
    ``average``, ``kalman``, ``sage-husa``, ``moving-average``, ``wavelet``, ``kalman-paper``,
    ``sage-husa-paper``; ``model``: a ``gyroarray.model/1`` dict from ``calibrate`` (or the
    paper filter's explicit matrices ``{"dt", "q", "r", "x0", "p0"}``), or a model file's path;
    without it the Kalman filters and the optimal weights are tuned from the data, which must
    then be at rest. ``bandwidth`` (Hz) and ``q_omega`` as the CLI's flags; ``each``: filter
    each column on its own (moving-average, wavelet). The other keywords are the method's
    parameters by the CLI's flag names, ``-`` written ``_``: ``motion``, ``sensor``,
    ``forgetting``, ``adapt``, ``r_update``, ``weights``, ``smooth``, ``window``, ``centered``,
    ``wavelet``, ``level``, ``mode``, ``threshold``, ``thresholding``, ``transform``,
    ``noise``, ``shifts``, ``causal_window``, ``causal_delay``.

    Returns the fused rate (1-D), or with ``each`` samples x gyros.
    """
    if isinstance(model, (str, os.PathLike)):
        with open(model, encoding="utf-8") as f:
            model = f.read()
    elif model is not None:
        model = json.dumps(model)
    opts = [(k, _option(v)) for k, v in options.items()]
    return _native.denoise(data, float(rate), method, model, opts, bandwidth, q_omega, bool(each))
