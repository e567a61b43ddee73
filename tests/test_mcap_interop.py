"""MCAP interoperability with real clients.

* A session written by ``sins simulate`` is read by the Python ``mcap`` and
  ``mcap-ros2-support`` packages; the decoded ``sensor_msgs/msg/Imu`` values equal the
  project's samples (rates = increments / dt, exactly, as IEEE division is deterministic).
* An MCAP with ``sensor_msgs/msg/Imu`` written by ``mcap_ros2.writer.Writer`` is read by the
  project (``sins info --json --samples``), and its samples are the rates times the stamp
  intervals.

The ``sins`` binary: ``$SINS_BIN``, else ``cargo build --release -p sins-cli --bin sins``
(respecting ``$CARGO_TARGET_DIR``).
"""

import json
import subprocess
from pathlib import Path

import pytest

mcap_reader = pytest.importorskip("mcap.reader")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")
mcap_ros2_writer = pytest.importorskip("mcap_ros2.writer")

ROOT = Path(__file__).resolve().parent.parent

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


def sins_json(sins_bin, path, *extra):
    out = subprocess.run(
        [sins_bin, "info", str(path), "--json", "--samples", *extra],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)


def test_python_reads_what_sins_writes(sins_bin, tmp_path):
    path = tmp_path / "session.mcap"
    subprocess.run(
        [sins_bin, "simulate", "--duration", "3", "--seed", "11", "-o", str(path), "-q"],
        check=True,
    )
    project = sins_json(sins_bin, path)["imu"]
    assert project["lossless"]
    samples = project["data"]
    assert len(samples) == 300

    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.chunk_indexes, "chunked, indexed file"
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert topics["/imu/data"] == "sensor_msgs/msg/Imu"
        assert topics["/imu/increments"] == "sins_msgs/msg/ImuIncrement"
        assert topics["/rig/table"] == "sins_msgs/msg/TableState"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert "scenario" in meta["sins.scenario"]
        assert json.loads(meta["sins.scenario"]["scenario"])["seed"] == 11
        imu = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/imu/data"])]
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        inc = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/imu/increments"])]

    assert len(imu) == len(samples) == len(inc)
    for m, k, s in zip(imu, inc, samples):
        dt = s["dt_s"]
        assert m.header.frame_id == "imu"
        assert m.orientation_covariance[0] == -1.0
        stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        assert abs(stamp - s["t_s"]) < 1e-9
        w = [m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
        a = [m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z]
        assert w == [x / dt for x in s["dtheta_rad"]]
        assert a == [x / dt for x in s["dv_m_s"]]
        # The increments channel decodes to the very samples the project reads.
        assert k.t_s == s["t_s"] and k.dt_s == dt
        assert [k.dtheta_rad.x, k.dtheta_rad.y, k.dtheta_rad.z] == s["dtheta_rad"]
        assert [k.dv_m_s.x, k.dv_m_s.y, k.dv_m_s.z] == s["dv_m_s"]


def test_sins_reads_what_python_writes(sins_bin, tmp_path):
    path = tmp_path / "foreign.mcap"
    rates = []
    with open(path, "wb") as f:
        w = mcap_ros2_writer.Writer(f)
        schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU_MSGDEF)
        for k in range(50):
            t_ns = 1_000_000_000 + k * 5_000_000  # 200 Hz from t = 1 s
            wv = [1e-5 * k, -2e-5, 7.3e-5]
            av = [0.01, -0.02 * k, 9.81]
            rates.append((t_ns, wv, av))
            msg = {
                "header": {
                    "stamp": {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000},
                    "frame_id": "imu_link",
                },
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                "orientation_covariance": [-1.0] + [0.0] * 8,
                "angular_velocity": dict(zip("xyz", wv)),
                "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": dict(zip("xyz", av)),
                "linear_acceleration_covariance": [0.0] * 9,
            }
            w.write_message("/sensors/imu", schema, msg, log_time=t_ns, publish_time=t_ns)
        w.finish()

    info = sins_json(sins_bin, path)
    chans = {c["topic"]: c for c in info["channels"]}
    assert chans["/sensors/imu"]["schema"] == "sensor_msgs/msg/Imu"
    assert chans["/sensors/imu"]["messages"] == 50
    assert abs(chans["/sensors/imu"]["rate_hz"] - 200.0) < 1e-6
    imu = info["imu"]
    assert imu["topic"] == "/sensors/imu" and not imu["lossless"]
    assert abs(imu["rate_hz"] - 200.0) < 1e-6
    data = imu["data"]
    assert len(data) == 50
    for k, (s, (t_ns, wv, av)) in enumerate(zip(data, rates)):
        assert abs(s["t_s"] - t_ns * 1e-9) < 1e-12
        dt = s["dt_s"]
        assert abs(dt - 0.005) < 1e-12, k
        for got, rate in zip(s["dtheta_rad"], wv):
            assert abs(got - rate * dt) <= 1e-15 + 1e-12 * abs(rate * dt)
        for got, f in zip(s["dv_m_s"], av):
            assert abs(got - f * dt) <= 1e-15 + 1e-12 * abs(f * dt)
    # Naming the topic works too; a wrong topic is a clear error.
    assert len(sins_json(sins_bin, path, "--topic", "/sensors/imu")["imu"]["data"]) == 50
    bad = subprocess.run(
        [sins_bin, "info", str(path), "--topic", "/nope"], capture_output=True, text=True
    )
    assert bad.returncode != 0 and "/nope" in bad.stderr
