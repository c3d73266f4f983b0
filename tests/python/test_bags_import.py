"""`rangeslam import-bag`: bags written here with rosbags' writers (ROS 1, ROS 2 SQLite3, MCAP)
import to CARMEN logs that the C reader and the core see exactly as the log they were made from."""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from _bags_helpers import KINDS, BagWriter, PoseMsg, ScanMsg, bag_path, write_log_as_bag
from rangeslam.carmen import CarmenLog, read_carmen
from rangeslam.cli import main
from rangeslam.native import binary

pytest.importorskip("rosbags")


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim")
    assert main(["sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", str(out),
                 "--seed", "1", "--duration", "20", "--quiet"]) == 0
    return out / "log.carmen"


def _import(bag: Path, out: Path, *extra: str) -> Path:
    assert main(["import-bag", str(bag), "--out", str(out), "--quiet", *extra]) == 0
    return out


def _c_view(log: Path) -> list[str]:
    """What the C reader makes of LOG: its summary (less the line count) and every scan's index,
    stamp, odometry, reference pose and beam count (less the line number)."""
    proc = subprocess.run([str(binary("rs_log_info")), "--scans", str(log)], capture_output=True, text=True,
                          check=True)
    lines = proc.stdout.splitlines()
    head = re.sub(r"lines \d+, ", "", lines[0])
    return [head] + [" ".join(t for i, t in enumerate(ln.split()) if i != 1) for ln in lines[1:]]


def _assert_same_scans(a: CarmenLog, b: CarmenLog) -> None:
    assert len(a.scans) == len(b.scans)
    for sa, sb in zip(a.scans, b.scans, strict=True):
        assert sa.stamp == sb.stamp
        assert sa.angle_min == sb.angle_min and sa.angle_increment == sb.angle_increment
        assert sa.max_range == sb.max_range
        assert np.array_equal(sa.ranges, sb.ranges, equal_nan=True)
        assert (sa.remissions is None) == (sb.remissions is None)
        if sa.remissions is not None:
            assert np.array_equal(sa.remissions, sb.remissions)
        assert sa.reference == sb.reference
    oa, pa = a.odometry_poses()
    ob, pb = b.odometry_poses()
    assert pa == pb == "stamps"
    assert np.array_equal(oa, ob)
    assert np.array_equal(a.sensor_offsets(), b.sensor_offsets())


@pytest.mark.parametrize("kind", KINDS)
def test_bag_of_a_carmen_log_imports_and_maps_to_the_same_trajectory(sim_log: Path, tmp_path: Path, kind: str):
    original = read_carmen(sim_log)
    assert len(original.scans) == 201 and len(original.odom) == 1001
    assert max(float(np.nanmax(s.ranges)) for s in original.scans) <= original.scans[0].max_range
    bag = bag_path(tmp_path, kind)
    write_log_as_bag(original, bag, kind)
    target = bag / f"{bag.name}.mcap" if kind == "mcap" else bag  # a bare .mcap file too
    log = _import(target, tmp_path / "imported.carmen", "--scan-topic", "/scan", "--odom-topic", "/odom",
                  "--gt-topic", "/ground_truth")
    imported = read_carmen(log)
    _assert_same_scans(original, imported)
    assert _c_view(log) == _c_view(sim_log)
    trajs = []
    for name, src in (("orig", sim_log), ("bag", log)):
        traj = tmp_path / f"{name}.txt"
        assert main(["run", "--log", str(src), "--map-out", str(tmp_path / f"{name}.pgm"),
                     "--traj-out", str(traj)]) == 0
        trajs.append(traj.read_bytes())
    assert trajs[0] == trajs[1]
    assert len(trajs[0].splitlines()) == 201


def test_tf_odometry_static_mounting_invalid_ranges_and_intensities(tmp_path: Path):
    bag = bag_path(tmp_path, "ros2")
    mount = (0.12, -0.03, 0.05)
    with BagWriter(bag, "ros2") as w:
        w.tf("/tf_static", 0.5, [("base_link", "laser", mount)])
        for i in range(6):
            t = 10.0 + 0.1 * i
            w.tf("/tf", t, [("odom", "base_link", (0.1 * i, 0.02 * i, 0.01 * i)), ("map", "odom", (5.0, 5.0, 1.0))])
            if i < 5:
                w.scan("/scan", ScanMsg(t + 0.05, [1.0, math.inf, 0.01, 2.5, 45.0, math.nan], -0.5, 0.2,
                                        range_min=0.05, range_max=40.0, intensities=[100, 200, 0, 300.5, 7, 8]))
    log = _import(bag, tmp_path / "tf.carmen", "--scan-topic", "/scan", "--odom-topic", "/tf")
    c = read_carmen(log)
    assert len(c.scans) == 5 and len(c.odom) == 6  # only odom -> base_link transforms
    s = c.scans[2]
    assert s.stamp == pytest.approx(10.25, abs=1e-9)
    assert s.angle_min == -0.5 and s.angle_increment == 0.2 and s.max_range == 40.0
    assert s.ranges[0] == 1.0 and s.ranges[3] == 2.5
    assert np.isnan(s.ranges[[1, 2, 4, 5]]).all()  # inf, below range_min, above range_max, NaN
    assert list(s.remissions) == [100, 200, 0, 300.5, 7, 8]
    assert np.allclose(c.sensor_offsets()[0], mount, atol=2e-6)
    odo, policy = c.odometry_poses()
    assert policy == "stamps"
    assert np.allclose(odo[2], (0.25, 0.05, 0.025), atol=1e-9)  # halfway between the 2nd and 3rd poses
    ref = c.reference_poses()  # no ground truth: the odometry at the scan
    assert np.allclose(ref[2], odo[2], atol=1e-6)
    info = _c_view(log)
    assert "invalid ranges 20" in info[0]


def test_laser_offset_option_and_bag_stamps(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    bag = bag_path(tmp_path, "ros1")
    with BagWriter(bag, "ros1") as w:
        for i in range(3):
            w.odometry("/odom", PoseMsg(2.0 + i, (float(i), 0.0, 0.0), tv=1.0, rv=0.5))
            w.scan("/scan", ScanMsg(2.0 + i, [1.0, 2.0, 3.0], -0.1, 0.1, frame="/laser", bag_time=2.5 + i,
                                    intensities=[5.0, 6.0] if i == 1 else ()))
    log = _import(bag, tmp_path / "o.carmen.gz", "--scan-topic", "/scan", "--odom-topic", "/odom",
                  "--laser-offset", "0.2,0,1.5707963", "--stamps", "bag")
    c = read_carmen(log)
    assert np.allclose(c.sensor_offsets(), [(0.2, 0.0, 1.5707963)] * 3, atol=2e-6)
    assert all(s.remissions is None for s in c.scans)
    assert "1 scans have intensities but not one per beam" in capsys.readouterr().err
    assert log.read_bytes()[:2] == b"\x1f\x8b"
    assert [s.stamp for s in c.scans] == [2.5, 3.5, 4.5]
    assert np.allclose(c.odometry_poses()[0][:2, 0], [0.5, 1.5])  # odometry at the bag times
    assert [o.pose for o in c.odom] == [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (2.0, 0.0, 0.0)]


def test_list_topics(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    bag = bag_path(tmp_path, "mcap")
    with BagWriter(bag, "mcap") as w:
        w.scan("/front/scan", ScanMsg(1.0, [1.0, 2.0], 0.0, 0.1))
    assert main(["import-bag", str(bag), "--list"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"/front/scan\s+sensor_msgs/msg/LaserScan\s+1", out)


def test_errors_are_clear(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    bag = bag_path(tmp_path, "ros1")
    with BagWriter(bag, "ros1") as w:
        w.scan("/scan", ScanMsg(1.0, [1.0, 2.0], 0.0, 0.1))
        w.odometry("/odom", PoseMsg(1.0, (0.0, 0.0, 0.0)))
    out = str(tmp_path / "x.carmen")
    cases = [
        ([str(bag), "--scan-topic", "/laser", "--out", out], "scan topic /laser is not in the bag; topics: /scan"),
        ([str(bag), "--scan-topic", "/odom", "--out", out], "carries nav_msgs/msg/Odometry, expected"),
        ([str(bag), "--scan-topic", "/scan", "--odom-topic", "/scan", "--out", out], "carries sensor_msgs/msg/LaserScan"),
        ([str(tmp_path / "none.bag"), "--scan-topic", "/scan", "--out", out], "does not exist"),
        ([str(bag), "--scan-topic", "/scan", "--out", out, "--laser-offset", "1,2"], "X,Y,YAW"),
        ([str(bag), "--out", out], "--scan-topic and --out are required"),
    ]
    not_a_bag = tmp_path / "log.txt"
    not_a_bag.write_text("ODOM 0 0 0 0 0 0 1 h 1\n")
    cases.append(([str(not_a_bag), "--scan-topic", "/scan", "--out", out], "not a ROS bag"))
    broken = tmp_path / "broken.bag"
    broken.write_bytes(bag.read_bytes()[:200])
    cases.append(([str(broken), "--scan-topic", "/scan", "--out", out], str(broken)))
    for argv, message in cases:
        assert main(["import-bag", *argv]) == 1, argv
        err = capsys.readouterr().err
        assert message in err, (argv, err)
    assert not Path(out).exists() and not Path(out + ".part").exists()
