"""`rangeslam sim` end to end: files, CARMEN layout, same seed same bytes, clear errors."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rangeslam.cli import main
from rangeslam.sim.worlds import load_map

FILES = ("log.carmen", "gt_traj.txt", "gt_walls.pgm", "gt_walls.yaml", "world_full.pgm", "world_full.yaml",
         "meta.json")


def _sim(out: Path, *extra: str) -> None:
    assert main(["sim", "--world", "procedural:apartment:1", "--out", str(out), "--duration", "12",
                 "--quiet", *extra]) == 0


def _digests(d: Path) -> dict[str, str]:
    return {f: hashlib.sha256((d / f).read_bytes()).hexdigest() for f in FILES}


def test_same_seed_same_bytes_other_seed_differs(tmp_path: Path) -> None:
    _sim(tmp_path / "a", "--sensor", "lidar", "--seed", "5", "--furniture")
    _sim(tmp_path / "b", "--sensor", "lidar", "--seed", "5", "--furniture")
    _sim(tmp_path / "c", "--sensor", "lidar", "--seed", "6", "--furniture")
    a, b, c = _digests(tmp_path / "a"), _digests(tmp_path / "b"), _digests(tmp_path / "c")
    assert a == b
    assert a["log.carmen"] != c["log.carmen"]
    assert a["gt_walls.pgm"] == c["gt_walls.pgm"]      # the world seed is fixed in the spec (:1)


def test_log_layout_and_ground_truth(tmp_path: Path) -> None:
    _sim(tmp_path / "l", "--sensor", "lidar", "--seed", "3")
    _sim(tmp_path / "i", "--sensor", "itof", "--seed", "3", "--itof-fov", "80")
    for name, beams in (("l", 450), ("i", 160)):
        d = tmp_path / name
        lines = [ln.split() for ln in (d / "log.carmen").read_text().splitlines() if not ln.startswith("#")]
        lasers = [ln for ln in lines if ln[0] == "ROBOTLASER1"]
        odoms = [ln for ln in lines if ln[0] == "ODOM"]
        gt = np.loadtxt(d / "gt_traj.txt")
        meta = json.loads((d / "meta.json").read_text())
        assert len(lasers) == len(gt) == meta["scans"] == 121
        assert len(odoms) == meta["odom_lines"] == 601 and all(len(o) == 10 for o in odoms)
        for ln, g in zip(lasers, gt):
            n = int(ln[8])
            assert n == beams and int(ln[9 + n]) == n and len(ln) == 10 + 2 * n + 14
            tail = ln[10 + 2 * n:]
            np.testing.assert_allclose([float(v) for v in tail[0:6]], [g[1], g[2], g[3]] * 2, atol=1e-6)
            assert float(tail[11]) == pytest.approx(g[0]) and tail[12] == "rangeslam-sim"
            ranges = np.array([float(v) for v in ln[9:9 + n]])
            assert (ranges >= 0).all() and (ranges > 0).mean() > 0.5
        _start, res, fov = float(lasers[0][2]), float(lasers[0][4]), float(lasers[0][3])
        assert fov == pytest.approx(res * (beams - 1), abs=5e-4)   # res is printed to 1e-6
        stamps = [float(ln[-3]) for ln in lines]
        assert stamps == sorted(stamps)
        assert meta["sensor"] == {"l": "lidar", "i": "itof"}[name] and meta["seed"] == 3
    assert float(lasers[0][3]) == pytest.approx(np.radians(80) * 159 / 160, abs=1e-5)
    walls, full = load_map(tmp_path / "l" / "gt_walls.yaml"), load_map(tmp_path / "l" / "world_full.yaml")
    assert walls.grid.shape == full.grid.shape


def test_gzip_log_name(tmp_path: Path) -> None:
    _sim(tmp_path / "run" / "x.carmen.gz", "--sensor", "lidar")
    import gzip

    text = gzip.decompress((tmp_path / "run" / "x.carmen.gz").read_bytes()).decode()
    assert "ROBOTLASER1" in text and (tmp_path / "run" / "gt_traj.txt").exists()


def test_map_server_world(tmp_path: Path) -> None:
    g = np.zeros((80, 120), dtype=np.int8)
    g[:2, :] = g[-2:, :] = g[:, :2] = g[:, -2:] = 100
    g[30:50, 50:60] = 100
    from rangeslam.sim.worlds import OccupancyGrid, save_map

    save_map(OccupancyGrid(g, 0.05, (0.0, 0.0, 0.0)), tmp_path / "w" / "room.pgm")
    assert main(["sim", "--world", str(tmp_path / "w" / "room.yaml"), "--sensor", "lidar", "--out",
                 str(tmp_path / "o"), "--duration", "5", "--quiet"]) == 0
    np.testing.assert_array_equal(load_map(tmp_path / "o" / "gt_walls.yaml").grid, g)


def test_bad_input_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["sim", "--world", str(tmp_path / "missing.yaml"), "--sensor", "lidar", "--out", str(tmp_path / "o")])
    assert rc == 1 and "map file not found" in capsys.readouterr().err
    (tmp_path / "bad.yaml").write_text("image: x.pgm\nresolution: 0.05\n")
    rc = main(["sim", "--world", str(tmp_path / "bad.yaml"), "--sensor", "lidar", "--out", str(tmp_path / "o")])
    assert rc == 1 and "missing key(s) origin" in capsys.readouterr().err
    rc = main(["sim", "--world", "procedural:apartment", "--sensor", "sonar", "--out", str(tmp_path / "o")])
    assert rc == 1 and "unknown sensor 'sonar'" in capsys.readouterr().err
    rc = main(["sim", "--world", "procedural:villa", "--sensor", "lidar", "--out", str(tmp_path / "o")])
    assert rc == 1 and "unknown procedural world" in capsys.readouterr().err
    rc = main(["sim", "--world", "procedural:apartment", "--sensor", "lidar", "--out", str(tmp_path / "o"),
               "--param", "lidar.nothing=1"])
    assert rc == 1 and "has no parameter 'nothing'" in capsys.readouterr().err
    # The real console entry point exits non-zero.
    proc = subprocess.run([sys.executable, "-m", "rangeslam.cli", "sim", "--world", "procedural:apartment",
                           "--sensor", "radar", "--out", str(tmp_path / "o")], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 1 and "unknown sensor" in proc.stderr
