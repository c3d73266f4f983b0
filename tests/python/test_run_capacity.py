"""A scan refused for capacity is never silent: non-zero exit, the key named, a size that fits."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from rangeslam.native import binary


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    d = tmp_path_factory.mktemp("capacity")
    subprocess.run([sys.executable, "-m", "rangeslam.cli", "sim", "--world", "procedural:apartment:3",
                    "--sensor", "lidar", "--out", str(d), "--seed", "5", "--duration", "60", "--quiet"],
                   check=True)
    return d / "log.carmen"


def _rs_run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(binary("rs_run")), *args], capture_output=True, text=True, check=False)


def test_a_full_point_pool_fails_the_run_and_names_the_key(log, tmp_path):
    p = _rs_run("--log", str(log), "--map-out", str(tmp_path / "m.pgm"), "--quiet",
                "--set", "capacity.max_stored_points=4096")
    assert p.returncode == 3
    m = re.search(r"capacity\.max_stored_points = 4096 ran out; capacity\.max_stored_points=(\d+) fits this log",
                  p.stderr)
    assert m, p.stderr
    fit = int(m.group(1))
    # the suggested value does fit: the same log with it refuses nothing
    ok = _rs_run("--log", str(log), "--map-out", str(tmp_path / "m2.pgm"), "--quiet",
                 "--set", f"capacity.max_stored_points={fit}")
    assert ok.returncode == 0, ok.stderr


def test_a_full_node_pool_names_its_own_key(log, tmp_path):
    p = _rs_run("--log", str(log), "--map-out", str(tmp_path / "m.pgm"), "--quiet",
                "--set", "capacity.max_nodes=16")
    assert p.returncode == 3
    assert "capacity.max_nodes = 16 ran out" in p.stderr


def test_size_for_log_sizes_every_capacity_from_a_pre_pass(log, tmp_path):
    p = _rs_run("--log", str(log), "--map-out", str(tmp_path / "m.pgm"), "--json", str(tmp_path / "r.json"),
                "--set", "capacity.max_stored_points=4096", "--set", "capacity.max_nodes=16", "--size-for-log")
    assert p.returncode == 0, p.stderr
    assert "sized for this log: --set capacity.max_nodes=" in p.stderr
    assert '"refused": 0' in (tmp_path / "r.json").read_text()
