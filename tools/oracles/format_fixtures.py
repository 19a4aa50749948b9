#!/usr/bin/env python3
"""Builds the recording fixtures of crates/gyroarray-cli/tests/data/formats/ with each
format's own tooling, and beside each one the equivalent CSV (the same numbers, rad/s):

  imu3.mcap      ROS 2 MCAP, 3 topics /imu0 /imu1 /imu2 of sensor_msgs/msg/Imu (CDR, zstd
                 chunks), written by mcap-ros2-support
  imu3.bag       ROS 1 bag, the same 3 topics of sensor_msgs/Imu (LZ4 chunks), written by
                 rosbags; imu3_bz2.bag and imu3_plain.bag the same with bz2 and
                 uncompressed chunks
  imu3.ulg       PX4 ULog, 3 instances of sensor_gyro (float32), written by pyulog
                 (ULog.write_ulog)
  combined.ulg   PX4 ULog, sensor_combined (one IMU, gyro_rad[3]), written by pyulog
  imu3.csv       the MCAP's and the bag's data
  *_ulg.csv      the ULogs' data
                 time_ns plus one column per topic and axis, `{topic}:{axis}`, the values
                 repr()-exact (float32 widened to double for ULog)

The data: 3 gyro triads at 200 Hz for 600 samples, white noise 0.01 rad/s plus a slow
random walk and a constant bias per axis (numpy seed 7); each IMU's stamps are offset by a
few microseconds, as separate drivers stamp them. Versions are pinned in requirements.txt.

  python3 tools/oracles/format_fixtures.py crates/gyroarray-cli/tests/data/formats
"""
import struct
import sys
from pathlib import Path

import numpy as np

RATE = 200.0
N = 600
IMUS = 3
T0_NS = 1_700_000_000_000_000_000
OFFSET_NS = [0, 37_000, -21_000]


def data():
    rng = np.random.default_rng(7)
    w = rng.normal(0.0, 0.01, (IMUS, N, 3))
    w += np.cumsum(rng.normal(0.0, 2e-4, (IMUS, N, 3)), axis=1)
    w += rng.uniform(-0.02, 0.02, (IMUS, 1, 3))
    step = int(round(1e9 / RATE))
    stamps = [[T0_NS + k * step + OFFSET_NS[i] for k in range(N)] for i in range(IMUS)]
    return w, stamps


def write_csv(path, names, stamps, columns):
    with open(path, "w") as f:
        f.write("time_ns," + ",".join(names) + "\n")
        for k, t in enumerate(stamps):
            f.write(str(t) + "," + ",".join(repr(float(c[k])) for c in columns) + "\n")


IMU_MSGDEF = """std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""


def imu_dict(t, v, frame):
    return {
        "header": {"stamp": {"sec": t // 1_000_000_000, "nanosec": t % 1_000_000_000}, "frame_id": frame},
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        "orientation_covariance": [-1.0] + [0.0] * 8,
        "angular_velocity": {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])},
        "angular_velocity_covariance": [0.0] * 9,
        "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 9.81},
        "linear_acceleration_covariance": [0.0] * 9,
    }


def mcap_fixture(out, w, stamps):
    from mcap_ros2.writer import Writer

    with open(out / "imu3.mcap", "wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef("sensor_msgs/msg/Imu", IMU_MSGDEF)
        # A topic of another type, which the reader passes over.
        other = writer.register_msgdef("std_msgs/msg/String", "string data\n")
        writer.write_message("/status", other, {"data": "armed"}, log_time=T0_NS, publish_time=T0_NS)
        # Messages in time order across topics, as a recorder writes them.
        events = sorted((stamps[i][k], i, k) for i in range(IMUS) for k in range(N))
        for t, i, k in events:
            msg = imu_dict(t, w[i, k], f"imu{i}_link")
            writer.write_message(f"/imu{i}", schema, msg, log_time=t + 150_000, publish_time=t)
        writer.finish()
    names = [f"/imu{i}:{a}" for i in range(IMUS) for a in "xyz"]
    write_csv(out / "imu3.csv", names, stamps[0], [w[i, :, a] for i in range(IMUS) for a in range(3)])


def bag_fixture(out, w, stamps):
    from rosbags.rosbag1 import Writer

    # LZ4 chunks, as `rosbag record --lz4` writes them (and small in the repository); bz2
    # (`--bz2`) and none, the recorder's other choices.
    for name, compression in [
        ("imu3.bag", Writer.CompressionFormat.LZ4),
        ("imu3_bz2.bag", Writer.CompressionFormat.BZ2),
        ("imu3_plain.bag", None),
    ]:
        bag_file(out / name, compression, w, stamps)


def bag_file(path, compression, w, stamps):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    Imu = store.types["sensor_msgs/msg/Imu"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    Quaternion = store.types["geometry_msgs/msg/Quaternion"]
    Vector3 = store.types["geometry_msgs/msg/Vector3"]
    if path.exists():
        path.unlink()
    writer = Writer(path)
    if compression is not None:
        writer.set_compression(compression)
    with writer:
        conns = [writer.add_connection(f"/imu{i}", Imu.__msgtype__, typestore=store) for i in range(IMUS)]
        events = sorted((stamps[i][k], i, k) for i in range(IMUS) for k in range(N))
        for t, i, k in events:
            v = w[i, k]
            msg = Imu(
                header=Header(seq=k, stamp=Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000), frame_id=f"imu{i}_link"),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.array([-1.0] + [0.0] * 8),
                angular_velocity=Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2])),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=Vector3(x=0.0, y=0.0, z=9.81),
                linear_acceleration_covariance=np.zeros(9),
            )
            writer.write(conns[i], t + 150_000, store.serialize_ros1(msg, Imu.__msgtype__))


# ULog, written by hand only as far as pyulog needs to load it; the fixture itself is what
# pyulog's ULog.write_ulog writes from the loaded log.
def ulog_msg(kind, payload):
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def ulog_bytes(formats, subs, rows):
    """formats: [(name, "type field;...")]; subs: [(msg_id, multi_id, name)];
    rows: [(msg_id, payload bytes)] in order."""
    b = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", T0_NS // 1000))
    b += ulog_msg("B", bytes(8) + bytes(8) + struct.pack("<QQQ", 0, 0, 0))
    for name, fields in formats:
        b += ulog_msg("F", f"{name}:{fields}".encode())
    info = b"char[9] sys_name" + b"PX4_SITL!"[:9]
    b += ulog_msg("I", bytes([len(b"char[9] sys_name")]) + info)
    for msg_id, multi, name in subs:
        b += ulog_msg("A", struct.pack("<BH", multi, msg_id) + name.encode())
    for msg_id, payload in rows:
        b += ulog_msg("D", struct.pack("<H", msg_id) + payload)
    return bytes(b)


def ulog_write(out_path, raw):
    from pyulog import ULog

    tmp = out_path.with_suffix(".raw.ulg")
    tmp.write_bytes(raw)
    log = ULog(str(tmp))
    out_path.unlink(missing_ok=True)
    log.write_ulog(str(out_path))
    tmp.unlink()
    return ULog(str(out_path))


def ulog_fixtures(out, w, stamps):
    # sensor_gyro as PX4 v1.14 logs it (timestamp first, then timestamp_sample; the logger
    # drops the trailing padding of the struct).
    gyro_fields = (
        "uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float y;float z;"
        "float temperature;uint32_t error_count;uint8_t[3] clip_counter;uint8_t samples;"
    )
    rows = []
    events = sorted((stamps[i][k], i, k) for i in range(IMUS) for k in range(N))
    f32 = np.float32
    for t, i, k in events:
        ts = (t - T0_NS) // 1000 + 1_000_000  # microseconds since boot
        v = w[i, k].astype(f32)
        payload = struct.pack("<QQI3ffI3BB", ts + 120, ts, 0x2A0000 + i, v[0], v[1], v[2], 45.0, 0, 0, 0, 0, 1)
        rows.append((i, payload))
    log = ulog_write(out / "imu3.ulg", ulog_bytes([("sensor_gyro", gyro_fields)], [(i, i, "sensor_gyro") for i in range(IMUS)], rows))
    # The CSV from what pyulog reads back: sensor time (timestamp_sample) in ns, float32 rates.
    names, columns, stamps_ns = [], [], None
    for i in range(IMUS):
        d = log.get_dataset("sensor_gyro", i).data
        if stamps_ns is None:
            stamps_ns = [int(t) * 1000 for t in d["timestamp_sample"]]
        for a in "xyz":
            names.append(f"sensor_gyro.{i}:{a}")
            columns.append([float(x) for x in d[a]])
    write_csv(out / "imu3_ulg.csv", names, stamps_ns, columns)

    # sensor_combined: one IMU, gyro_rad[3], with the timestamp_sample of the gyro implicit
    # (PX4 logs the timestamp of the sample).
    comb_fields = (
        "uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;int32_t accelerometer_timestamp_relative;"
        "float[3] accelerometer_m_s2;uint32_t accelerometer_integral_dt;uint8_t accelerometer_clipping;"
        "uint8_t gyro_clipping;uint8_t accel_calibration_count;uint8_t gyro_calibration_count;"
    )
    rows = []
    for k in range(N):
        ts = (stamps[0][k] - T0_NS) // 1000 + 1_000_000
        v = w[0, k].astype(f32)
        rows.append((0, struct.pack("<Q3fIi3fI4B", ts, v[0], v[1], v[2], 5000, 0, 0.0, 0.0, -9.81, 5000, 0, 0, 1, 1)))
    log = ulog_write(out / "combined.ulg", ulog_bytes([("sensor_combined", comb_fields)], [(0, 0, "sensor_combined")], rows))
    d = log.get_dataset("sensor_combined", 0).data
    write_csv(
        out / "combined_ulg.csv",
        [f"sensor_combined:{a}" for a in "xyz"],
        [int(t) * 1000 for t in d["timestamp"]],
        [[float(x) for x in d[f"gyro_rad[{a}]"]] for a in range(3)],
    )


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "crates/gyroarray-cli/tests/data/formats")
    out.mkdir(parents=True, exist_ok=True)
    w, stamps = data()
    mcap_fixture(out, w, stamps)
    bag_fixture(out, w, stamps)
    ulog_fixtures(out, w, stamps)
    for p in sorted(out.iterdir()):
        print(f"{p.stat().st_size:>9}  {p}")


if __name__ == "__main__":
    main()
