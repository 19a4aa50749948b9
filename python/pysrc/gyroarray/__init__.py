"""gyroarray: MEMS gyro arrays in Rust, from Python.

Allantools-shaped deviations (``oadev``, ``adev``, ``mdev``, ``ohdev``: same signature,
defaults, tau grids and return values as allantools 2024.6), computed in Rust with the GIL
released; and ``OadevAccumulator``, an overlapping Allan deviation of a series in chunks that
merges exactly (picklable); ``gyroarray.dask`` spreads both over a Dask cluster.

The engine in the CLI's vocabulary, each the same code path as its subcommand: ``read`` (a
``Recording`` of any file the CLI reads: CSV, ROS 2 MCAP, ROS 1 bag, PX4 ULog, raw), ``allan``
(``gyroarray allan --format json``), ``simulate`` (``gyroarray simulate``), ``calibrate``
(``gyroarray calibrate``: a ``gyroarray.model/1`` dict) and ``denoise`` (``gyroarray denoise``);
the last three take a ``Recording`` or an array. Rates are in deg/s throughout.
"""

import json
import os

import numpy as np

from . import _native
from ._native import ONE_SIGMA, OadevAccumulator, Recording, __version__, adev, mdev, oadev, ohdev

__all__ = [
    "FILTER_PARAMETERS",
    "ONE_SIGMA",
    "OadevAccumulator",
    "Recording",
    "__version__",
    "adev",
    "allan",
    "calibrate",
    "compare",
    "denoise",
    "mdev",
    "oadev",
    "ohdev",
    "read",
    "simulate",
]

#: The adaptive filters' bandwidth at rest, Hz (``gyroarray calibrate --bandwidth``'s default).
REST_BANDWIDTH_HZ = 0.5


def _names(data, names):
    """The channel names: given, a recording's own, or gyro_1..gyro_N as ``gyroarray simulate``
    writes them."""
    if isinstance(data, Recording):
        if names is not None:
            raise ValueError("names: a Recording has its own names")
        return None
    width = 1 if np.ndim(data) == 1 else np.shape(data)[1]
    if names is None:
        return [f"gyro_{i + 1}" for i in range(width)]
    names = [str(n) for n in ([names] if isinstance(names, str) else names)]
    return names


def _rate(data, rate):
    """The sample rate an array needs (a Recording has its own)."""
    if isinstance(data, Recording):
        if rate is not None and float(rate) != data.rate_hz:
            raise ValueError(f"rate: the recording is at {data.rate_hz} Hz, not {rate}")
        return None
    if rate is None:
        raise ValueError("rate: an array needs its sample rate, Hz")
    return float(rate)


def read(
    path,
    *,
    columns=None,
    axis=None,
    rate=None,
    time_column="time_s",
    units="auto",
    scale=1.0,
    delimiter="auto",
    time_unit="auto",
    missing="error",
    gaps="error",
    max_rate=1e5,
    input_format="auto",
    channels=1,
    topic=None,
    map=None,
    duplicates="error",
):
    """A recording, read as the CLI's subcommands read it (the keywords are their flags).

    ``path``: a CSV (any common dialect: EuRoC, loggers, phones; gzip or zstd too), a ROS 2
    MCAP, a ROS 1 bag, a PX4 ULog, or raw samples with ``input_format="f64"|"f32"|"i16"``
    (``channels``, ``rate``). ``columns``: names or 1-based indices (default: every gyro column,
    known by name or unit); ``axis``: ``"x"``, ``"y"`` or ``"z"``, that axis of every IMU;
    ``units``: ``"auto"`` (deg/s unless a header names rad/s), ``"dps"``, ``"rads"``; ``scale``:
    a factor after the units (raw LSB to deg/s); ``missing``: ``"error"`` or ``"skip"`` (a
    missing sample, NaN); ``gaps``: ``"error"``, ``"split"`` (the stretches analysed and
    filtered apart) or ``"interpolate"``; ``topic``: the IMU topics of a log, in order;
    ``map``: rotated sensors' columns and the board axes they read, as ``--map`` (a CSV):
    ``{"imu2_gy": "-x"}`` or ``"imu2_gy=-x,imu2_gx=y"`` (the column's values negated for
    ``-``; ``axis`` then picks it, ``calibrate`` keeps the map in the model, and ``denoise``
    refuses a model calibrated with another map); ``duplicates``: ``"error"``, ``"first"`` or
    ``"last"``, the row kept where a CSV's time stamp repeats with other values (a row written
    twice, stamp and values equal, is always dropped).

    Returns a ``Recording``: ``rates`` (samples x columns, deg/s), ``time_s``, ``names``,
    ``roles``, ``axes`` (a mapped column's board axis), ``map``, ``rate_hz``, ``gaps``,
    ``source``, ``notes`` (what the reader assumed about the file's shape: a trailing
    separator, rows short of the header, rows written twice and dropped); ``allan``, ``calibrate`` and
    ``denoise`` take it in place of an array and its rate.
    """
    if isinstance(columns, str):
        columns = [c.strip() for c in columns.split(",")]
    elif columns is not None:
        columns = [str(c) for c in columns]
    if isinstance(topic, str):
        topic = [topic]
    if isinstance(map, dict):
        map = ",".join(f"{k}={v}" for k, v in map.items())
    elif map is not None and not isinstance(map, str):
        map = ",".join(str(m) for m in map)
    return _native.read(
        os.fspath(path),
        columns,
        axis,
        None if rate is None else float(rate),
        time_column,
        units,
        float(scale),
        delimiter,
        time_unit,
        missing,
        gaps,
        float(max_rate),
        input_format,
        int(channels),
        list(topic or []),
        map,
        duplicates,
    )


def allan(
    rates,
    rate=None,
    taus="octave",
    deviation="oadev",
    ci=ONE_SIGMA,
    tau_max="usable",
    fit_tau_min=None,
    names=None,
    *,
    columns=None,
    axis=None,
):
    """The Allan analysis of rates in deg/s, as ``gyroarray allan --format json``.

    ``rates``: a 1-D array (one gyro) or a 2-D array (samples x channels), ``rate`` in Hz; or
    a ``Recording`` from ``read`` (its stretches between gaps and missing samples pooled;
    ``columns`` or ``axis`` pick its columns).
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
    rates = _select(rates, columns, axis)
    names = _names(rates, names)
    text = _native.allan_json(rates, _rate(rates, rate), taus, deviation, float(ci), tau_max, fit_tau_min, names)
    channels = json.loads(text)
    return channels[0] if not isinstance(rates, Recording) and np.ndim(rates) == 1 else channels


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


def calibrate(
    static,
    rate=None,
    names=None,
    sensor_bandwidth=None,
    bandwidth=REST_BANDWIDTH_HZ,
    source=None,
    *,
    columns=None,
    axis=None,
):
    """The array's noise model from a recording at rest, as ``gyroarray calibrate``.

    A recording of an array (2 gyros or more) that moves is calibrated from the differences
    between its gyros, in which the motion cancels: the dict's ``method`` is then
    ``"differences"``, ``scale`` each gyro's scale factor relative to the array (the filters
    divide its readings by it) and ``differences`` what they showed (``leak`` above
    ``leak_limit``: they grow with the motion, and hold more than the gyros' noise). One
    gyro in motion raises ``ValueError``.

    ``static``: samples x gyros in deg/s (the board still) and ``rate`` in Hz, or a
    ``Recording`` from ``read`` (``columns`` or ``axis`` pick its columns); ``source``: the
    name its note gives; ``names`` of the
    gyros (default gyro_1..gyro_N); ``sensor_bandwidth`` in Hz (default: estimated from the
    noise's spectrum); ``bandwidth``: the adaptive filters' rest bandwidth the tuning section
    reports. Returns the ``gyroarray.model/1`` dict (R, the bias random walk, each gyro's
    IEEE 952 terms, the correlations, the fused terms, the sensor, the tuning) that
    ``denoise(..., model=)`` takes and ``json.dump`` writes as the CLI's model file.
    """
    static = _select(static, columns, axis)
    names = _names(static, names)
    if source is None and not isinstance(static, Recording):
        source = "gyroarray.calibrate"
    text = _native.calibrate_json(static, _rate(static, rate), names, sensor_bandwidth, float(bandwidth), source)
    return json.loads(text)


def compare(
    data=None,
    rate=None,
    *,
    simulate=None,
    seed=1,
    methods=None,
    single=None,
    sine=(20.0, 0.1),
    broadband="kth",
    moving=None,
    model=None,
    bandwidth=None,
):
    """The paper's experiment, as ``gyroarray compare --format json``: every method on the
    single gyro and on the array, at rest and in motion, with the bandwidth and delay each
    costs.

    ``data``: a recording at rest (a ``Recording``, or samples x gyros in deg/s at ``rate``
    Hz); without it the simulation ``simulate`` (``"paper"``, the default, ``"mpu6050"`` or a
    config file) with ``seed``. ``methods``: a list as ``--methods`` (``"raw"``, ``"kalman"``,
    ``"kalman:motion=cj"``, ...; default all); ``single``: the single gyro's column name or
    1-based index; ``sine``: (amplitude deg/s, frequency Hz); ``broadband``: ``"kth"`` (the
    built-in hand-held motion), ``"none"`` or a CSV of ``time_s,rate_dps``; ``moving``: a CSV
    recording with the same gyros and a ``truth`` column, in place of both tests; ``model``:
    ``calibrate``'s dict or a model file's path; ``bandwidth`` in Hz for every filter without
    its own.

    Returns the ``gyroarray.compare/2`` dict: ``static`` (a row per method and signal: std,
    its ratio to raw, ARW, bias instability, bandwidth and delay at rest and in motion) and
    ``moving`` (per test, a row per method: RMSE against the truth, its ratio to raw, lag).
    """
    if isinstance(model, (str, os.PathLike)):
        with open(model, encoding="utf-8") as f:
            model = f.read()
    elif model is not None:
        model = json.dumps(model)
    if isinstance(methods, str):
        methods = [m.strip() for m in methods.split(",")]
    data_rate = None if data is None else _rate(data, rate)
    text = _native.compare_json(
        data,
        data_rate,
        simulate,
        int(seed),
        None if methods is None else [str(m) for m in methods],
        None if single is None else str(single),
        (float(sine[0]), float(sine[1])),
        os.fspath(broadband),
        None if moving is None else os.fspath(moving),
        model,
        None if bandwidth is None else float(bandwidth),
    )
    return json.loads(text)


def _option(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "none"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _select(data, columns, axis):
    """A Recording's columns picked by name or axis (an array takes neither)."""
    if columns is None and axis is None:
        return data
    if not isinstance(data, Recording):
        raise ValueError("columns, axis: pick an array's columns by indexing it")
    if isinstance(columns, str):
        columns = [c.strip() for c in columns.split(",")]
    return data.select(None if columns is None else [str(c) for c in columns], axis)


def denoise(
    data,
    rate=None,
    method="sage-husa",
    model=None,
    *,
    columns=None,
    axis=None,
    bandwidth=None,
    q_omega=None,
    each=False,
    screen=True,
    faults=False,
    **options,
):
    """The fused, filtered rate of an array recording, as ``gyroarray denoise``.

    ``data``: samples x gyros (or one gyro, 1-D) in deg/s and ``rate`` in Hz, or a
    ``Recording`` from ``read`` (the filters start again after each of its gaps; ``columns`` or
    ``axis`` pick its columns, as the CLI's flags); ``method``:
    ``average``, ``kalman``, ``sage-husa``, ``moving-average``, ``wavelet``, ``kalman-paper``,
    ``sage-husa-paper``; ``model``: a ``gyroarray.model/1`` dict from ``calibrate`` (or the
    paper filter's explicit matrices ``{"dt", "q", "r", "x0", "p0"}``), or a model file's path;
    without it the Kalman filters and the optimal weights are tuned from the data, which must
    then be at rest. ``bandwidth`` (Hz) and ``q_omega`` as the CLI's flags; ``each``: filter
    each column on its own (moving-average, wavelet). The other keywords are the method's
    parameters by the CLI's flag names, ``-`` written ``_`` (``FILTER_PARAMETERS`` lists each
    with its methods, default and help): {keywords}.

    ``screen``: set faulty gyros aside (the fault screen; ``False`` as ``--no-screen``).
    ``faults``: also return the faults it found, as ``--faults`` writes them: a list of dicts
    (``column``, ``kind``, ``from_s``, ``to_s``, ``set_aside``, ``text``, ...).

    Returns the fused rate (1-D), or with ``each`` samples x gyros; with ``faults``, the pair
    (rate, faults).
    """
    if isinstance(model, (str, os.PathLike)):
        with open(model, encoding="utf-8") as f:
            model = f.read()
    elif model is not None:
        model = json.dumps(model)
    opts = [(k, _option(v)) for k, v in options.items()]
    data = _select(data, columns, axis)
    out, found = _native.denoise(
        data, _rate(data, rate), method, model, opts, bandwidth, q_omega, bool(each), bool(screen)
    )
    return (out, json.loads(found)["faults"]) if faults else out


#: The filters' parameters, from the engine's table: key -> dict of ``methods``, ``scope``
#: (``"spec"``: a keyword of ``denoise``'s ``**options``; ``"tuning"``: one of its named
#: keywords), ``default`` (None: the method's own), ``help``.
FILTER_PARAMETERS = {
    key: {"methods": list(methods), "scope": scope, "default": default, "help": help_text}
    for key, methods, scope, default, help_text, _example in _native.filter_parameters()
}

denoise.__doc__ = denoise.__doc__.replace(
    "{keywords}",
    ", ".join(f"``{k}``" for k, p in FILTER_PARAMETERS.items() if p["scope"] == "spec"),
)
