"""`rangeslam export-ros`: a run's map and trajectory written into a ROS 2 bag and read back with
rosbags' own reader: the OccupancyGrid is the map_server map cell for cell (latched), the Path
and the tf transforms are the trajectory pose for pose."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rangeslam.cli import main
from rangeslam.mapserver import read_yaml
from rangeslam.sim.worlds import load_map
from rangeslam.trajectory import load_trajectory, to_base_link

PY = [sys.executable, "-m", "rangeslam.cli"]


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("ros")
    subprocess.run([*PY, "sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", str(tmp / "sim"),
                    "--seed", "6", "--duration", "15", "--quiet"], check=True)
    subprocess.run([*PY, "run", "--log", str(tmp / "sim" / "log.carmen"), "--map-out", str(tmp / "map.pgm"),
                    "--traj-out", str(tmp / "traj.txt")], check=True, capture_output=True)
    return tmp


def _read(bag: Path) -> dict[str, list[tuple[int, object, object]]]:
    """topic -> [(bag time ns, message, connection)] through rosbags' reader."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    out: dict[str, list[tuple[int, object, object]]] = {}
    with Reader(bag) as reader:
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, ts.deserialize_cdr(raw, conn.msgtype), conn))
    return out


def _yaw(q: object) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _ns(t: object) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_map_path_and_tf_read_back(result: Path, storage: str, capsys: pytest.CaptureFixture[str]) -> None:
    from rosbags.interfaces import QosDurability

    bag = result / f"bag_{storage}"
    assert main(["export-ros", "--map", str(result / "map.yaml"), "--traj", str(result / "traj.txt"), "--out", str(bag),
                 "--storage", storage, "--laser-offset", "0.1,0.02,0.05"]) == 0
    traj = load_trajectory(result / "traj.txt")
    assert f"{len(traj.poses)} poses of base_link" in capsys.readouterr().out
    mount = (0.1, 0.02, 0.05)
    base = to_base_link(traj.poses, mount)
    assert np.abs(base[:, :2] - traj.poses[:, :2]).max() > 0.09  # the mounting moves the poses
    topics = _read(bag)
    assert {t: len(v) for t, v in topics.items()} == {"/map": 1, "/trajectory": 1, "/tf": len(traj.poses),
                                                      "/tf_static": 1}
    last_ns = round(traj.stamps[-1] * 1e9)

    stamp, grid_msg, conn = topics["/map"][0]
    assert conn.msgtype == "nav_msgs/msg/OccupancyGrid" and stamp == last_ns
    assert conn.ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL  # latched, as map_server
    meta, grid = read_yaml(result / "map.yaml"), load_map(result / "map.yaml")
    info = grid_msg.info
    assert (info.width, info.height) == (grid.width, grid.height)
    assert info.resolution == pytest.approx(meta.resolution, rel=1e-6)
    assert (info.origin.position.x, info.origin.position.y) == pytest.approx(meta.origin[:2])
    data = np.asarray(grid_msg.data, dtype=np.int8).reshape(info.height, info.width)
    assert np.array_equal(data, grid.grid)
    assert {int(v) for v in np.unique(data)} == {-1, 0, 100}
    # row 0 is the lowest y: the PGM's bottom row (image rows run top down)
    pgm = (result / "map.pgm").read_bytes()
    w, h = info.width, info.height
    raster = np.frombuffer(pgm[len(pgm) - w * h:], dtype=np.uint8).reshape(h, w)
    assert np.array_equal(data[0] == 100, raster[-1] < 0.35 * 255)
    assert grid_msg.header.frame_id == "map"

    _, path, _ = topics["/trajectory"][0]
    assert len(path.poses) == len(traj.poses) and path.header.frame_id == "map"
    for ps, t, (x, y, yaw) in zip(path.poses, traj.stamps, base):
        assert _ns(ps.header.stamp) == round(t * 1e9)
        assert (ps.pose.position.x, ps.pose.position.y) == pytest.approx((x, y), abs=1e-9)
        assert math.remainder(_yaw(ps.pose.orientation) - yaw, math.tau) == pytest.approx(0.0, abs=1e-9)

    for (stamp, tf, _), t, (x, y, yaw) in zip(topics["/tf"], traj.stamps, base):
        (tr,) = tf.transforms
        assert stamp == _ns(tr.header.stamp) == round(t * 1e9)
        assert (tr.header.frame_id, tr.child_frame_id) == ("map", "base_link")
        assert (tr.transform.translation.x, tr.transform.translation.y) == pytest.approx((x, y), abs=1e-9)
        assert math.remainder(_yaw(tr.transform.rotation) - yaw, math.tau) == pytest.approx(0.0, abs=1e-9)
    (static,) = topics["/tf_static"][0][1].transforms
    assert (static.header.frame_id, static.child_frame_id) == ("base_link", "laser")
    assert (static.transform.translation.x, static.transform.translation.y) == pytest.approx(mount[:2])
    assert _yaw(static.transform.rotation) == pytest.approx(mount[2])


def test_without_mounting_the_laser_poses_are_exported_as_they_are(result: Path) -> None:
    bag = result / "laser_bag"
    assert main(["export-ros", "--traj", str(result / "traj.txt"), "--out", str(bag), "--frame", "world"]) == 0
    traj = load_trajectory(result / "traj.txt")
    topics = _read(bag)
    assert set(topics) == {"/tf", "/trajectory"}
    for (_, tf, _), (x, y, _) in zip(topics["/tf"], traj.poses):
        (tr,) = tf.transforms
        assert (tr.header.frame_id, tr.child_frame_id) == ("world", "laser")
        assert (tr.transform.translation.x, tr.transform.translation.y) == pytest.approx((x, y), abs=1e-9)


def test_map_alone_and_bad_input(result: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = result / "map_only"
    assert main(["export-ros", "--map", str(result / "map.yaml"), "--out", str(bag)]) == 0
    assert set(_read(bag)) == {"/map"}
    assert main(["export-ros", "--map", str(result / "map.yaml"), "--out", str(bag)]) == 1
    assert "exists" in capsys.readouterr().err
    assert main(["export-ros", "--out", str(result / "none")]) == 1
    assert "give --map, --traj or both" in capsys.readouterr().err
    assert main(["export-ros", "--traj", str(result / "traj.txt"), "--out", str(result / "x"),
                 "--laser-offset", "1,2"]) == 1
    assert "--laser-offset expects X,Y,YAW" in capsys.readouterr().err
    assert not (result / "x").exists()
