"""gyroarray.allan, simulate, calibrate and denoise against the CLI on the same data: fresh
seeded inputs each case, written to CSV in shortest round-trip form (so the CLI reads the very
same doubles), the CLI's outputs read back with float()."""

import json
import subprocess

import numpy as np
import pytest

import gyroarray

REL = 1e-12


def run(cli, *args):
    done = subprocess.run([cli, "-q", *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, f"gyroarray {' '.join(map(str, args))}: {done.stderr}"
    return done.stdout


def parse_csv(text):
    lines = text.strip().split("\n")
    return lines[0].split(","), np.array([[float(v) for v in line.split(",")] for line in lines[1:]])


def write_csv(path, data, names):
    """Rates without a time column (the CLI is given --rate), every double as repr() writes it."""
    data = np.atleast_2d(np.asarray(data, dtype=float).T).T
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for row in data:
            f.write(",".join(repr(float(v)) for v in row) + "\n")


def close(got, want, where="", rel=REL):
    """Equal structure, strings and booleans equal, numbers to `rel` relative."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), f"{where}: keys {got.keys()} vs {want.keys()}"
        for k in want:
            close(got[k], want[k], f"{where}.{k}", rel)
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{where}: lengths {len(got)} vs {len(want)}"
        for i, (g, w) in enumerate(zip(got, want)):
            close(g, w, f"{where}[{i}]", rel)
    elif isinstance(want, float) and not isinstance(want, bool):
        assert isinstance(got, (int, float)), f"{where}: {got!r} vs {want!r}"
        assert abs(got - want) <= rel * abs(want), f"{where}: {got!r} vs {want!r}"
    else:
        assert got == want, f"{where}: {got!r} vs {want!r}"


def array(seed, n, gyros, motion=False):
    """A correlated array of `gyros` rates at rest (or on a sine), deg/s, with bias drift."""
    rng = np.random.default_rng(seed)
    common = 0.05 * rng.standard_normal(n)
    white = 0.2 * rng.standard_normal((n, gyros)) + common[:, None]
    drift = np.cumsum(2e-4 * rng.standard_normal((n, gyros)), axis=0) + rng.uniform(-0.5, 0.5, gyros)
    truth = 20.0 * np.sin(2 * np.pi * 0.1 * np.arange(n) / 100.0) if motion else np.zeros(n)
    return white + drift + truth[:, None]


# --- simulate: bit for bit ---------------------------------------------------------------


@pytest.mark.parametrize(
    "preset,seed,profile",
    [("paper", 1, None), ("paper", 7, "sine:20:0.1"), ("mpu6050", 3, "static:5"), ("mpu6050", 11, "sine:3:2:45")],
)
def test_simulate_bit_for_bit(cli, preset, seed, profile):
    args = ["simulate", "--preset", preset, "--seed", seed, "--samples", 4000]
    if profile:
        args += ["--profile", profile]
    header, table = parse_csv(run(cli, *args))
    sim = gyroarray.simulate(preset=preset, seed=seed, samples=4000, profile=profile)
    assert header == ["time_s"] + [f"gyro_{i + 1}" for i in range(sim["gyros"].shape[1])] + ["truth"]
    assert np.array_equal(table[:, 0], sim["time_s"])
    assert np.array_equal(table[:, 1:-1], sim["gyros"])
    assert np.array_equal(table[:, -1], sim["truth"])


def test_simulate_defaults_and_config(cli, tmp_path):
    # No arguments: the paper preset, seed 1, 72,000 samples at 150 Hz, as `gyroarray simulate`.
    sim = gyroarray.simulate()
    assert sim["gyros"].shape == (72000, 4) and sim["rate_hz"] == 150.0
    _, table = parse_csv(run(cli, "simulate"))
    assert np.array_equal(table[:, 1:-1], sim["gyros"])
    # A config as a TOML file and as a dict of its keys give the CLI's --config bytes.
    toml = tmp_path / "sim.toml"
    toml.write_text('preset = "mpu6050"\ngyros = 3\nrate_hz = 200.0\nsamples = 3000\nseed = 5\n')
    _, table = parse_csv(run(cli, "simulate", "--config", toml, "--seed", 9))
    for config in (toml, str(toml), {"preset": "mpu6050", "gyros": 3, "rate_hz": 200.0, "samples": 3000, "seed": 5}):
        sim = gyroarray.simulate(config=config, seed=9)
        assert np.array_equal(table[:, 1:-1], sim["gyros"])
    with pytest.raises(ValueError, match="profile"):
        gyroarray.simulate(profile="ramp:3")


# --- allan: the CLI's JSON channels ------------------------------------------------------


@pytest.mark.parametrize(
    "seed,taus,deviation,extra",
    [
        (0, "octave", "oadev", {}),
        (1, "decade", "adev", {"ci": 0.95}),
        (2, "per-decade:7", "oadev", {"tau_max": "full"}),
        (3, "octave", "mdev", {}),
        (4, "all", "ohdev", {"tau_max": 5.0}),
        (5, [0.02, 0.1, 0.5, 2.0], "oadev", {"fit_tau_min": 0.05}),
    ],
)
def test_allan_equals_cli(cli, tmp_path, seed, taus, deviation, extra):
    rate = 100.0
    data = array(seed, [20000, 15000, 30000, 9000, 4000, 12000][seed], 3)
    names = ["ga", "gb", "gc"]
    path = tmp_path / "a.csv"
    write_csv(path, data, names)
    args = ["allan", path, "--rate", rate, "--format", "json", "--deviation", deviation]
    args += ["--taus", taus if isinstance(taus, str) else ",".join(map(repr, taus))]
    flags = {"ci": "--ci", "tau_max": "--tau-max", "fit_tau_min": "--fit-tau-min"}
    for k, v in extra.items():
        args += [flags[k], v]
    want = json.loads(run(cli, *args))
    got = gyroarray.allan(data, rate, taus=taus, deviation=deviation, names=names, **extra)
    assert isinstance(got, list) and len(got) == 3
    close(got, want["channels"], "channels")
    assert want["ci_level"] == extra.get("ci", gyroarray.ONE_SIGMA)
    # One column: the dict of one channel.
    one = gyroarray.allan(data[:, 1], rate, taus=taus, deviation=deviation, names="gb", **extra)
    close(one, want["channels"][1], "one channel")
    if deviation in ("oadev", "adev"):
        assert one["noise"]["arw_deg_sqrt_h"]["value"] > 0


def test_allan_errors():
    with pytest.raises(ValueError, match="deviation"):
        gyroarray.allan(np.zeros(100), 10.0, deviation="tdev")
    with pytest.raises(ValueError, match="taus"):
        gyroarray.allan(np.zeros(100), 10.0, taus="weekly")
    with pytest.raises(ValueError, match="rate"):
        gyroarray.allan(np.zeros(100), 0.0)
    with pytest.raises(ValueError, match="dimensions"):
        gyroarray.allan(np.zeros((2, 2, 2)), 10.0)


# --- calibrate: the model file ------------------------------------------------------------


@pytest.mark.parametrize("seed,extra", [(0, {}), (1, {"sensor_bandwidth": 30.0, "bandwidth": 1.0})])
def test_calibrate_equals_cli(cli, tmp_path, seed, extra):
    rate = 100.0
    data = array(seed, 30000, 4)
    names = [f"imu{i}_gz" for i in range(4)]
    path = tmp_path / "static.csv"
    write_csv(path, data, names)
    args = ["calibrate", path, "--rate", rate]
    if "sensor_bandwidth" in extra:
        args += ["--sensor-bandwidth", extra["sensor_bandwidth"], "--bandwidth", extra["bandwidth"]]
    want = json.loads(run(cli, *args))
    got = gyroarray.calibrate(data, rate, names=names, **extra)
    assert want.pop("source").startswith("gyroarray calibrate")
    assert got.pop("source").startswith("gyroarray.calibrate: samples 0..30000")
    close(got, want, "model")
    assert got["schema"] == "gyroarray.model/1" and got["gyros"] == names


def test_calibrate_from_motion_equals_cli_and_filters(cli, tmp_path):
    """A moving array is calibrated from its gyros' differences, as the CLI does it, and the
    model it gives filters the motion better than the raw mean; one moving gyro is refused."""
    sim = gyroarray.simulate(preset="paper", seed=4, duration=60, profile="sine:20:0.1")
    names = [f"gyro_{i + 1}" for i in range(4)]
    path = tmp_path / "moving.csv"
    write_csv(path, sim["gyros"], names)
    want = json.loads(run(cli, "calibrate", path, "--rate", sim["rate_hz"]))
    got = gyroarray.calibrate(sim["gyros"], sim["rate_hz"], names=names)
    assert want.pop("source").startswith("gyroarray calibrate")
    got.pop("source")
    close(got, want, "model")
    assert got["method"] == "differences" and len(got["scale"]) == 4
    assert got["differences"]["leak"] < got["differences"]["leak_limit"]
    fused = gyroarray.denoise(sim["gyros"], sim["rate_hz"], method="kalman", model=got)
    truth, k = sim["truth"], 300
    rms = lambda y: float(np.sqrt(np.mean((np.asarray(y)[k:] - truth[k:]) ** 2)))
    assert rms(fused) < 0.8 * rms(sim["gyros"].mean(axis=1))
    with pytest.raises(ValueError, match="the recording moves"):
        gyroarray.calibrate(sim["gyros"][:, :1], sim["rate_hz"])


# --- denoise: the fused rate --------------------------------------------------------------

CASES = [
    ("average", {}, {}),
    ("average", {"weights": "equal"}, {}),
    ("kalman", {}, {}),
    ("kalman", {"motion": "cj"}, {"bandwidth": 5.0}),
    ("kalman", {"smooth": True}, {}),
    ("sage-husa", {}, {}),
    ("sage-husa", {"forgetting": 0.97}, {}),
    ("kalman-paper", {}, {"q_omega": 0.5}),
    ("sage-husa-paper", {"adapt": "rq"}, {}),
    ("moving-average", {"window": 15}, {}),
    ("moving-average", {"window": 9, "centered": True}, {}),
    ("wavelet", {}, {}),
    ("wavelet", {"wavelet": "sym8", "threshold": "sure", "transform": "swt"}, {}),
    ("wavelet", {"causal_window": 256, "causal_delay": 32}, {}),
]


def flags(options):
    out = []
    for k, v in options.items():
        flag = "--" + k.replace("_", "-")
        if v is True:
            out.append(flag)
        else:
            out += [flag, v]
    return out


@pytest.mark.parametrize("case", range(len(CASES)))
def test_denoise_equals_cli(cli, tmp_path, case):
    method, options, tuning = CASES[case]
    rate, n = 100.0, 6000
    static, moving = array(100 + case, n, 4), array(200 + case, n, 4, motion=True)
    names = [f"g{i}" for i in range(4)]
    write_csv(tmp_path / "static.csv", static, names)
    write_csv(tmp_path / "moving.csv", moving, names)
    model = gyroarray.calibrate(static, rate, names=names)
    (tmp_path / "model.json").write_text(json.dumps(model))
    # In motion with the calibration; at rest tuned from the data itself.
    for data, file, with_model in ((moving, "moving.csv", True), (static, "static.csv", False)):
        args = ["denoise", tmp_path / file, "--rate", rate, "--method", method, *flags(options), *flags(tuning)]
        if with_model:
            args += ["--model", tmp_path / "model.json"]
        header, table = parse_csv(run(cli, *args))
        assert header == ["time_s", "rate"]
        got = gyroarray.denoise(data, rate, method, model=model if with_model else None, **options, **tuning)
        assert got.shape == (n,)
        np.testing.assert_allclose(got, table[:, 1], rtol=REL, atol=1e-13, err_msg=f"{method} {options} {file}")
    # A model file's path does what the dict does.
    if method != "average" or options:
        by_path = gyroarray.denoise(moving, rate, method, model=tmp_path / "model.json", **options, **tuning)
        by_dict = gyroarray.denoise(moving, rate, method, model=model, **options, **tuning)
        assert np.array_equal(by_path, by_dict)


@pytest.mark.parametrize("method,options", [("wavelet", {"wavelet": "db2"}), ("moving-average", {"window": 7})])
def test_denoise_each_equals_cli(cli, tmp_path, method, options):
    rate, data = 100.0, array(7, 3000, 3)
    names = ["x1", "x2", "x3"]
    write_csv(tmp_path / "a.csv", data, names)
    header, table = parse_csv(run(cli, "denoise", tmp_path / "a.csv", "--rate", rate, "--method", method,
                                  "--each", *flags(options)))
    assert header == ["time_s", *names]
    got = gyroarray.denoise(data, rate, method, each=True, **options)
    assert got.shape == data.shape
    np.testing.assert_allclose(got, table[:, 1:], rtol=REL, atol=1e-13)


def test_denoise_errors():
    data = array(1, 2000, 3)
    with pytest.raises(ValueError, match="method"):
        gyroarray.denoise(data, 100.0, "median")
    with pytest.raises(ValueError, match="forgetting"):
        gyroarray.denoise(data, 100.0, "sage-husa", forgetting=1.5)
    with pytest.raises(ValueError, match="wavelet: not a parameter of kalman"):
        gyroarray.denoise(data, 100.0, "kalman", wavelet="db4")
    with pytest.raises(ValueError, match="each"):
        gyroarray.denoise(data, 100.0, "kalman", each=True)
    model = gyroarray.calibrate(data, 100.0)
    with pytest.raises(ValueError, match="model: for 3 gyros, the data has 2 columns"):
        gyroarray.denoise(data[:, :2], 100.0, "kalman", model=model)
    with pytest.raises(ValueError, match="calibrated at 100"):
        gyroarray.denoise(data, 50.0, "kalman", model=model)
