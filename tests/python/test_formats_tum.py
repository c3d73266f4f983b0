"""`rangeslam run --tum-out`: the trajectory in TUM format, checked with evo's reading rules."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rangeslam.cli import main
from rangeslam.errors import InputError
from rangeslam.trajectory import load_trajectory
from rangeslam.tum import planar_to_tum, read_tum, tum_yaw


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tum")
    assert main(["sim", "--world", "procedural:office:2", "--sensor", "lidar", "--out", str(out), "--seed", "4",
                 "--duration", "12", "--quiet"]) == 0
    return out / "log.carmen"


def test_run_writes_an_evo_readable_tum_file_matching_the_trajectory(sim_log: Path, tmp_path: Path):
    traj, tum = tmp_path / "t.txt", tmp_path / "sub" / "t.tum"
    assert main(["run", "--log", str(sim_log), "--map-out", str(tmp_path / "m.pgm"), "--traj-out", str(traj),
                 "--tum-out", str(tum)]) == 0
    text = tum.read_text()
    rows = [ln for ln in text.splitlines() if not ln.startswith("#")]
    assert all(len(ln.split(" ")) == 8 and ln == ln.strip() for ln in rows)
    mat = read_tum(tum)
    ref = load_trajectory(traj)
    assert mat.shape == (len(ref), 8) and len(ref) == 121
    assert np.array_equal(mat[:, 0], ref.stamps)
    assert np.array_equal(mat[:, 1:3], ref.poses[:, :2])
    assert np.all(mat[:, 3:6] == 0.0)
    dyaw = np.angle(np.exp(1j * (tum_yaw(mat) - ref.poses[:, 2])))
    assert np.max(np.abs(dyaw)) < 1e-8
    assert abs(np.ptp(ref.poses[:, 2])) > 0.5  # the robot turned, so the quaternions differ


def test_tum_without_traj_out(sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    tum = tmp_path / "only.tum"
    assert main(["run", "--log", str(sim_log), "--map-out", str(tmp_path / "m.pgm"), "--tum-out", str(tum)]) == 0
    assert "tum trajectory" in capsys.readouterr().out
    assert read_tum(tum).shape == (121, 8)
    assert not list(tmp_path.glob("*.txt"))


def test_quaternion_of_a_planar_pose():
    rows = planar_to_tum(np.array([1.0, 2.0]), np.array([[1.0, 2.0, math.pi / 2], [0.0, 0.0, -math.pi]]))
    assert rows[0, 6:] == pytest.approx([math.sqrt(0.5), math.sqrt(0.5)])
    assert rows[1, 6:] == pytest.approx([-1.0, 0.0], abs=1e-12)
    with pytest.raises(InputError, match="strictly increasing"):
        planar_to_tum(np.array([1.0, 1.0]), np.zeros((2, 3)))


@pytest.mark.parametrize("body,message", [
    ("1 0 0 0 0 0 0 1 \n", "9 fields"),  # trailing delimiter
    ("1 0 0 0 0 0 0\n", "7 fields"),
    ("1  0 0 0 0 0 0 1\n", "9 fields"),  # double space: an empty field to csv
    ("1 0 0 0 0 0 0.5 0.5\n", "not 1"),
    ("2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", "do not increase"),
    ("1 0 0 0 0 0 x 1\n", "not a number"),
    ("# only a comment\n", "no pose"),
])
def test_reader_rejects_what_evo_rejects(tmp_path: Path, body: str, message: str):
    p = tmp_path / "bad.tum"
    p.write_text(body)
    with pytest.raises(InputError, match=message):
        read_tum(p)
