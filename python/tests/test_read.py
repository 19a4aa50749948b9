"""gyroarray.read: every format the CLI reads, as one Recording that allan, calibrate and
denoise take; the results the CLI's on the same file. And the filter keywords: the engine's
parameter table, nothing more, nothing less."""

import json
import subprocess

import numpy as np
import pytest

import gyroarray
from gyroarray import _native

from conftest import ROOT
from test_cli import close

FORMATS = ROOT / "crates" / "gyroarray-cli" / "tests" / "data" / "formats"
KTH = ROOT / "tests" / "data" / "kth_mimu4444_exp1_static_gz.csv"


def cli_csv(cli, *args):
    done = subprocess.run([cli, "-q", *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, f"gyroarray {' '.join(map(str, args))}: {done.stderr}"
    lines = done.stdout.strip().split("\n")
    return lines[0].split(","), np.array([[float(v) for v in line.split(",")] for line in lines[1:]])


def test_one_recording_in_every_format_reads_the_same():
    csv = gyroarray.read(FORMATS / "imu3.csv", units="rads")
    assert csv.names == [f"/imu{i}:{a}" for i in range(3) for a in "xyz"]
    assert csv.roles == ["gyro"] * 9 and csv.axes == list("xyz") * 3
    for name in ["imu3.mcap", "imu3.bag"]:
        rec = gyroarray.read(FORMATS / name)
        assert rec.names == csv.names, name
        assert rec.rate_hz == csv.rate_hz, name
        np.testing.assert_array_equal(rec.rates, csv.rates, err_msg=name)
        np.testing.assert_allclose(rec.time_s, csv.time_s, rtol=0, atol=1e-6, err_msg=name)
    # The ULog holds the same rates as float32 (and its own names and clock).
    ulg = gyroarray.read(FORMATS / "imu3.ulg")
    np.testing.assert_array_equal(ulg.rates, gyroarray.read(FORMATS / "imu3_ulg.csv", units="rads").rates)
    np.testing.assert_allclose(ulg.rates, csv.rates, rtol=1e-6, atol=1e-9)
    assert ulg.rates.shape == csv.rates.shape == (len(csv), 9)
    z = gyroarray.read(FORMATS / "imu3.bag", axis="z")
    assert z.names == ["/imu0:z", "/imu1:z", "/imu2:z"]
    assert gyroarray.read(FORMATS / "imu3.bag").select(axis="z").names == z.names


def test_denoise_of_a_recording_is_the_clis(cli):
    bag = FORMATS / "imu3.bag"
    got = gyroarray.denoise(gyroarray.read(bag), method="average", axis="z")
    names, want = cli_csv(cli, "denoise", bag, "--axis", "z", "--method", "average")
    assert names == ["time_s", "rate"]
    np.testing.assert_allclose(got, want[:, 1], rtol=1e-12, atol=0)
    # The KTH board's z gyros, tuned from the data, the default filter.
    rec = gyroarray.read(KTH, axis="z")
    got = gyroarray.denoise(rec)
    _, want = cli_csv(cli, "denoise", KTH, "--axis", "z")
    np.testing.assert_allclose(got, want[:, 1], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rec.time_s, want[:, 0], rtol=1e-15)


def test_calibrate_and_allan_of_a_recording_are_the_clis(cli, tmp_path):
    rec = gyroarray.read(KTH, axis="z")
    model = gyroarray.calibrate(rec)
    subprocess.run([cli, "-q", "calibrate", KTH, "--axis", "z", "-o", tmp_path / "m.json"], check=True)
    want = json.loads((tmp_path / "m.json").read_text())
    assert want.pop("source").endswith(model.pop("source").split(":", 1)[1])
    close(model, want, "model")
    got = gyroarray.allan(rec)
    done = subprocess.run([cli, "-q", "allan", KTH, "--axis", "z", "--format", "json"], capture_output=True, text=True)
    channels = json.loads(done.stdout)["channels"]
    assert [c["name"] for c in got] == [c["name"] for c in channels]
    for g, w in zip(got, channels):
        assert [p["dev"] for p in g["points"]] == pytest.approx([p["dev"] for p in w["points"]], rel=1e-12)


def test_read_errors_name_the_file_and_the_keyword(tmp_path):
    with pytest.raises(OSError, match="nothing.csv"):
        gyroarray.read(tmp_path / "nothing.csv")
    with pytest.raises(ValueError, match="gaps: one of error, split, interpolate"):
        gyroarray.read(KTH, gaps="fill")
    with pytest.raises(ValueError, match="no gyro column about axis"):
        gyroarray.read(FORMATS / "imu3.csv", columns=["/imu0:x"]).select(axis="z")
    raw = tmp_path / "one.f64"
    np.arange(10, dtype="<f8").tofile(raw)
    with pytest.raises(ValueError, match="carry no time stamps"):
        gyroarray.read(raw, input_format="f64")
    assert gyroarray.read(raw, input_format="f64", rate=10).rates[:, 0].tolist() == list(range(10))
    with pytest.raises(ValueError, match="different axes"):
        gyroarray.denoise(gyroarray.read(FORMATS / "imu3.csv"))


def test_the_filter_keywords_are_the_engines_table():
    table = _native.filter_parameters()
    spec_keys = [k for k, _, scope, *_ in table if scope == "spec"]
    tuning_keys = {k for k, _, scope, *_ in table if scope == "tuning"}
    # The named keywords of denoise are the table's tuning settings (and the data's).
    import inspect

    named = set(inspect.signature(gyroarray.denoise).parameters) - {"data", "rate", "method", "model", "options"}
    assert named - {"columns", "axis", "screen", "faults"} == tuning_keys
    assert ", ".join(f"``{k}``" for k in spec_keys) in gyroarray.denoise.__doc__
    assert set(gyroarray.FILTER_PARAMETERS) == {k for k, *_ in table}
    data = np.random.default_rng(7).normal(0.0, 0.1, (3000, 2))
    for key, methods, scope, default, _help, example in table:
        if scope != "spec":
            continue
        for method in methods:
            value = {"true": True}.get(example, example)
            extra = {"window": 9} if method == "moving-average" and key != "window" else {}
            if key == "causal_delay":
                extra["causal_window"] = 128
            if method == "sage-husa" and key in ("adapt", "r_update"):
                extra["motion"] = "rw"  # the adaptive form estimates R one way only
            out = gyroarray.denoise(data, 100.0, method, **{key: value}, **extra)
            assert np.all(np.isfinite(out)), (method, key)
        if "average" not in methods:
            with pytest.raises(ValueError, match=f"{key}: not a parameter of average"):
                gyroarray.denoise(data, 100.0, "average", **{key: example})


def test_compare_is_the_clis(cli):
    """gyroarray.compare gives the CLI's gyroarray.compare/2 report: on the paper's
    simulation, and on a recording at rest."""

    def cli_json(*args):
        done = subprocess.run([cli, "-q", "compare", *map(str, args), "--format", "json"], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    got = gyroarray.compare(methods=["raw", "kalman", "moving-average:window=15"], broadband="none")
    close(got, cli_json("--methods", "raw,kalman,moving-average:window=15", "--broadband", "none"), "paper")
    # The sine and the same with one gyro stuck.
    assert got["schema"] == "gyroarray.compare/2" and len(got["moving"]) == 2
    rec = gyroarray.read(KTH, axis="z")
    got = gyroarray.compare(rec, methods="raw,average,sage-husa", single=3)
    want = cli_json(KTH, "--axis", "z", "--methods", "raw,average,sage-husa", "--single", 3)
    close(got, want, "kth")
    with pytest.raises(ValueError, match="no column `imu9_gz_dps` for the single gyro"):
        gyroarray.compare(rec, methods=["raw"], single="imu9_gz_dps")


def test_denoise_names_a_stuck_gyro():
    # Four gyros in a sine; the second sticks at 30%: set aside, named, and the output keeps
    # following the motion.
    rng = np.random.default_rng(11)
    t = np.arange(6000) / 150.0
    truth = 40.0 * np.sin(2 * np.pi * 0.5 * t)
    data = truth[:, None] + rng.normal(0.0, 0.1, (6000, 4))
    data[1800:, 1] = data[1799, 1]
    out, faults = gyroarray.denoise(data, 150.0, "average", weights="equal", faults=True)
    assert [(f["gyro"], f["kind"], f["set_aside"]) for f in faults] == [(1, "stuck", True)]
    assert abs(faults[0]["from_s"] - 1800 / 150.0) < 0.1
    assert np.sqrt(np.mean((out[100:] - truth[100:]) ** 2)) < 0.1
    kept = gyroarray.denoise(data, 150.0, "average", weights="equal", screen=False)
    assert np.sqrt(np.mean((kept[100:] - truth[100:]) ** 2)) > 5.0


def test_a_map_turns_rotated_sensors_as_the_cli_does(cli, tmp_path):
    """A board with IMU 2 turned 90 degrees about z: `map` reads imu2_gy as the board's -x and
    imu2_gx as its y, `axis="x"` picks imu1_gx and imu2_gy, `calibrate` keeps the map and
    equals the CLI's `--map`, and `denoise` refuses the model on a recording read without it."""
    rng = np.random.default_rng(5)
    n = 20000
    bx, by = 0.1 * rng.standard_normal((2, n, 2))
    cols = [bx[:, 0], by[:, 0], by[:, 1], -bx[:, 1]]  # imu1_gx, imu1_gy, imu2_gx, imu2_gy
    path = tmp_path / "rotated.csv"
    with open(path, "w") as f:
        f.write("time_s,imu1_gx,imu1_gy,imu2_gx,imu2_gy\n")
        for k in range(n):
            f.write(f"{k / 100:.2f}," + ",".join(repr(float(c[k])) for c in cols) + "\n")
    entries = "imu2_gy=-x,imu2_gx=y"
    rec = gyroarray.read(path, map={"imu2_gy": "-x", "imu2_gx": "y"})
    assert sorted(rec.map) == sorted(entries.split(","))
    assert rec.axes == ["x", "y", "y", "x"]
    np.testing.assert_array_equal(rec.rates[:, 3], bx[:, 1])
    x = rec.select(axis="x")
    assert x.names == ["imu1_gx", "imu2_gy"] and sorted(x.map) == sorted(rec.map)
    model = gyroarray.calibrate(x)
    assert sorted(model["map"]) == sorted(rec.map)
    subprocess.run([cli, "-q", "calibrate", path, "--map", entries, "--axis", "x", "-o", tmp_path / "m.json"], check=True)
    want = json.loads((tmp_path / "m.json").read_text())
    assert want.pop("source").endswith(model.pop("source").split(":", 1)[1])
    close(model, want, "model")
    with pytest.raises(ValueError, match="another unit|different axes|map"):
        gyroarray.denoise(gyroarray.read(path, columns=["imu1_gx", "imu2_gy"]), model=model)
    with pytest.raises(ValueError, match="map: "):
        gyroarray.read(path, map="imu2_gy=-w")


def test_logger_files_as_they_come(tmp_path):
    # phyphox quotes its header and writes rad/s: read as deg/s, the time column found.
    p = tmp_path / "phyphox.csv"
    rows = "".join(f"{k / 100:.9E},{0.01 * k:.9E},0.0,0.0\r\n" for k in range(50))
    p.write_text('"Time (s)","Gyroscope x (rad/s)","Gyroscope y (rad/s)","Gyroscope z (rad/s)"\r\n' + rows)
    rec = gyroarray.read(p, axis="x")
    assert rec.names == ["Gyroscope x (rad/s)"]
    assert abs(rec.rate_hz - 100.0) < 1e-9
    assert np.allclose(rec.rates[:, 0], np.degrees(0.01 * np.arange(50)))
    assert rec.notes == []
    # A logger's row written twice is dropped and said; a repeated stamp with other values
    # takes `duplicates`.
    d = tmp_path / "mpu.csv"
    d.write_text("time_s,gyro_z\n0,1\n0.5,2\n0.5,2\n1.0,3\n")
    rec = gyroarray.read(d)
    assert rec.rates[:, 0].tolist() == [1.0, 2.0, 3.0]
    assert rec.notes == [f"{d}: 1 row written twice (stamp and values as the row before) dropped"]
    d.write_text("time_s,gyro_z\n0,1\n0.5,2\n0.5,7\n1.0,3\n")
    with pytest.raises(ValueError, match="repeats with other values"):
        gyroarray.read(d)
    assert gyroarray.read(d, duplicates="last").rates[:, 0].tolist() == [1.0, 7.0, 3.0]
