"""`rangeslam run` end to end on a simulated log: accuracy, determinism, profiles and bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from rangeslam.commands.eval_traj import evaluate_files

PY = [sys.executable, "-m", "rangeslam.cli"]


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "apt"
    subprocess.run([*PY, "sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", str(out),
                    "--seed", "2", "--duration", "60", "--quiet"], check=True)
    return out


def run(log: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*PY, "run", "--log", str(log), "--map-out", str(out / "map.pgm"),
                           "--traj-out", str(out / "traj.txt"), *extra], capture_output=True, text=True)


def test_run_maps_a_simulated_apartment_within_5cm_ate(sim_log: Path, tmp_path: Path) -> None:
    proc = run(sim_log / "log.carmen", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "scans/s" in proc.stdout and "arena bytes" in proc.stdout
    yaml = (tmp_path / "map.yaml").read_text()
    assert "image: map.pgm" in yaml and "resolution: 0.05" in yaml
    result = evaluate_files(str(tmp_path / "traj.txt"), str(sim_log / "log.carmen"), ref_frame="laser")
    slam, odom = result["slam"]["ate"]["rmse_m"], result["odometry"]["ate"]["rmse_m"]
    assert slam < 0.05
    assert odom > 2 * slam  # the log's odometry alone is clearly worse: the check can fail


def test_rerun_gives_identical_bytes_and_a_profile_changes_them(sim_log: Path, tmp_path: Path) -> None:
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    for d in (a, b, c):
        d.mkdir()
    assert run(sim_log / "log.carmen", a).returncode == 0
    assert run(sim_log / "log.carmen", b).returncode == 0
    profile = tmp_path / "p.yaml"
    profile.write_text("sensor: test\nparameters:\n  submaps:\n    num_range_data: 12\n")
    assert run(sim_log / "log.carmen", c, "--profile", str(profile)).returncode == 0
    assert (a / "traj.txt").read_bytes() == (b / "traj.txt").read_bytes()
    assert (a / "map.pgm").read_bytes() == (b / "map.pgm").read_bytes()
    assert (a / "traj.txt").read_bytes() != (c / "traj.txt").read_bytes()


def test_bad_parameters_and_logs_fail_with_a_clear_message(sim_log: Path, tmp_path: Path) -> None:
    proc = run(sim_log / "log.carmen", tmp_path, "--set", "no.such.key=1")
    assert proc.returncode != 0 and "unknown parameter 'no.such.key'" in proc.stderr
    proc = run(sim_log / "log.carmen", tmp_path, "--set", "constraint_builder.min_score=2")
    assert proc.returncode != 0 and "outside [0.1, 0.99]" in proc.stderr
    empty = tmp_path / "empty.log"
    empty.write_text("")
    proc = run(empty, tmp_path)
    assert proc.returncode != 0 and "empty log" in proc.stderr
