"""`rangeslam eval-traj` end to end on a log and trajectory written by the test."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from rangeslam.carmen import format_odom, format_robotlaser1
from rangeslam.cli import main


def _square_log(path: Path, n: int = 40) -> list[tuple[float, float, float]]:
    """A robot driving round a 4 x 4 m square; odometry over-reads distance by 5 %."""
    lines, truth = [], []
    for i in range(n):
        s = 16.0 * i / n
        side, u = int(s // 4), s % 4
        x, y = [(u, 0.0), (4.0, u), (4.0 - u, 4.0), (0.0, 4.0 - u)][side]
        th = [0.0, math.pi / 2, math.pi, -math.pi / 2][side]
        truth.append((x, y, th))
        t = 1.0 + i
        lines.append(format_odom(t, (1.05 * x, 1.05 * y, th)))
        lines.append(format_robotlaser1(t, [2.0] * 9, -1.0, 0.25, 10.0, (x, y, th), (x, y, th)))
    path.write_text("".join(lines))
    return truth


def test_eval_traj_prints_the_table_and_writes_json(tmp_path: Path, capsys):
    log = tmp_path / "sq.log"
    truth = _square_log(log)
    traj = tmp_path / "traj.txt"
    # the SLAM estimate: truth rotated by 30 deg and shifted, plus +2 cm in x on every 4th pose
    c, s = math.cos(0.5236), math.sin(0.5236)
    with traj.open("w") as f:
        for i, (x, y, th) in enumerate(truth):
            f.write(f"{1.0 + i} {c * x - s * y + 3.0} {s * x + c * y - 1.0} {th + 0.5236}\n")
    out_json = tmp_path / "m.json"
    assert main(["eval-traj", "--traj", str(traj), "--ref", str(log), "--json", str(out_json),
                 "--plot", str(tmp_path / "p.png")]) == 0
    text = capsys.readouterr().out
    assert "matched 40 poses (index)" in text and "ATE rmse m" in text and "odometry" in text
    m = json.loads(out_json.read_text())
    assert m["slam"]["ate"]["rmse_m"] < 1e-4  # only the rounding of the written numbers
    assert m["odometry"]["pairing"] == "stamps"
    # odometry scaled by 1.05 about the start corner: a clear, non-zero ATE
    assert 0.05 < m["odometry"]["ate"]["rmse_m"] < 0.2
    assert m["odometry"]["relations"]["consecutive"]["trans_abs_m"]["mean"] == pytest.approx(0.02, abs=1e-5)
    assert (tmp_path / "p.png").stat().st_size > 1000


def test_eval_traj_refuses_mismatched_counts(tmp_path: Path, capsys):
    log = tmp_path / "sq.log"
    _square_log(log)
    traj = tmp_path / "short.txt"
    traj.write_text("".join(f"{1.0 + i} 0 0 0\n" for i in range(10)))
    assert main(["eval-traj", "--traj", str(traj), "--ref", str(log), "--match", "index"]) == 1
    err = capsys.readouterr().err
    assert "trajectory has 10 poses and the reference 40 scans" in err
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n")
    assert main(["eval-traj", "--traj", str(bad), "--ref", str(log)]) == 1
    assert "bad.txt:1: expected `stamp x y theta`, got 3 fields" in capsys.readouterr().err


def test_laser_frame_reference_follows_the_laser_pose(tmp_path: Path, capsys):
    # laser 0.5 m ahead of the robot; the trajectory is of the laser frame
    lines, traj = [], []
    for i in range(12):
        th = 0.4 * i
        rx, ry = math.cos(0.2 * i), math.sin(0.2 * i)
        lx, ly = rx + 0.5 * math.cos(th), ry + 0.5 * math.sin(th)
        lines.append(format_odom(1.0 + i, (rx, ry, th)))
        lines.append(format_robotlaser1(1.0 + i, [1.0] * 3, -0.5, 0.5, 5.0, (lx, ly, th), (rx, ry, th)))
        traj.append(f"{1.0 + i} {lx} {ly} {th}\n")
    log, tr = tmp_path / "l.log", tmp_path / "t.txt"
    log.write_text("".join(lines))
    tr.write_text("".join(traj))
    out = tmp_path / "m.json"
    assert main(["eval-traj", "--traj", str(tr), "--ref", str(log), "--ref-frame", "laser", "--json", str(out)]) == 0
    m = json.loads(out.read_text())
    assert m["slam"]["ate"]["rmse_m"] < 1e-5 and m["odometry"]["ate"]["rmse_m"] < 1e-5
    assert main(["eval-traj", "--traj", str(tr), "--ref", str(log), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["slam"]["ate"]["rmse_m"] > 0.1  # robot frame: the lever arm shows
    capsys.readouterr()
