"""The Python CARMEN reader and writer, and its agreement with the C reader."""

from __future__ import annotations

import gzip
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rangeslam.carmen import format_odom, format_robotlaser1, read_carmen
from rangeslam.errors import InputError
from rangeslam.native import repo_root


def _flaser(n: int, r: float, ref: tuple, odo: tuple, t: float) -> str:
    rs = " ".join([str(r)] * n)
    return f"FLASER {n} {rs} {' '.join(map(str, ref))} {' '.join(map(str, odo))} {t:.6f} h {t:.6f}\n"


def test_written_robotlaser1_and_odom_read_back(tmp_path: Path):
    ranges = [1.0, 2.5, float("nan"), 4.0]
    text = (format_odom(1.0, (0.0, 0.0, 0.0)) + format_odom(2.0, (1.0, 0.5, 3.0))
            + format_robotlaser1(1.5, ranges, -0.5, 0.25, 8.0, (0.6, 0.25, 0.1), (0.5, 0.25, 0.1),
                                 remissions=[10, 20, 30, 40])
            + format_odom(3.0, (2.0, 0.5, -3.0)))
    p = tmp_path / "sim.log"
    p.write_text(text)
    log = read_carmen(p)
    assert len(log.scans) == 1 and len(log.odom) == 3 and not log.skipped
    s = log.scans[0]
    assert s.kind == "ROBOTLASER1" and s.line == 3 and s.stamp == 1.5
    assert s.angle_min == -0.5 and s.angle_increment == 0.25 and s.max_range == 8.0
    assert s.ranges[:2].tolist() == [1.0, 2.5] and math.isnan(s.ranges[2])
    assert s.remissions is not None and s.remissions.tolist() == [10, 20, 30, 40]
    assert s.reference == (0.5, 0.25, 0.1) and s.laser_pose == (0.6, 0.25, 0.1)
    odo, policy = log.odometry_poses()
    assert policy == "stamps"
    assert odo[0].tolist() == pytest.approx([0.5, 0.25, 1.5])
    # exact layout: 10 + n + m + 14 tokens
    line = text.splitlines()[2].split()
    assert len(line) == 10 + 4 + 4 + 14 and line[8] == "4" and line[13] == "4"


def test_gzip_by_magic_and_line_order_fallback(tmp_path: Path):
    text = ("ODOM 0 0 0 0 0 0 1.0 h 1.0\n" + _flaser(180, 1.0, (9, 9, 9), (0.25, 0.5, 0.1), 2.0)
            + "ODOM 1 0 0 0 0 0 0 h 0\n" + _flaser(181, 1.0, (8, 8, 8), (1.5, 0.5, 0.2), 3.0))
    p = tmp_path / "noext"
    with gzip.open(p, "wt") as f:
        f.write(text)
    log = read_carmen(p)
    odo, policy = log.odometry_poses()
    assert policy == "line-order"  # an ODOM stamp is missing
    assert odo.tolist() == [[0.25, 0.5, 0.1], [1.5, 0.5, 0.2]]
    assert log.reference_poses().tolist() == [[9, 9, 9], [8, 8, 8]]
    assert log.scans[0].angle_increment == pytest.approx(math.pi / 180)
    assert log.scans[1].angle_increment == pytest.approx(math.pi / 180)


def test_malformed_lines_are_skipped_and_listed(tmp_path: Path):
    text = (_flaser(3, 1.0, (0, 0, 0), (0, 0, 0), 1.0) + "garbage here\n" + "FLASER 180 1 2\n"
            + "FLASER 3 1 2 x 0 0 0 0 0 0 2 h 2\n" + "NEFF 12\nWEIRD 1\n" + _flaser(3, -1.0, (1, 0, 0), (0, 0, 0), 3.0))
    p = tmp_path / "bad.log"
    p.write_text(text)
    log = read_carmen(p)
    assert [s.line for s in log.scans] == [1, 7]
    assert [ln for ln, _ in log.skipped] == [2, 3, 4]
    assert np.isnan(log.scans[1].ranges).all()


def test_no_scan_and_missing_file_are_clear_errors(tmp_path: Path):
    p = tmp_path / "odom.log"
    p.write_text("ODOM 0 0 0 0 0 0 1 h 1\n")
    with pytest.raises(InputError, match="no usable scan"):
        read_carmen(p)
    with pytest.raises(InputError, match="cannot open"):
        read_carmen(tmp_path / "nope.log")
    raw = tmp_path / "raw.log"
    raw.write_text("RAWLASER1 0 -1 2 0.5 8 0.01 0 3 1 2 3 0 1.0 h 1.0\n")
    with pytest.raises(InputError, match="carry no reference pose"):
        read_carmen(raw).reference_poses()


def _c_reader() -> Path | None:
    for d in (os.environ.get("RANGESLAM_BIN_DIR"), repo_root() / "build" / "bin"):
        if d and (Path(d) / "rs_log_info").exists():
            return Path(d) / "rs_log_info"
    return None


def test_python_and_c_readers_agree_on_a_messy_log(tmp_path: Path):
    exe = _c_reader()
    if exe is None:
        pytest.skip("build/bin/rs_log_info is not built (make build)")
    text = ("ODOM 0 0 0 0 0 0 1.0 h 1.0\n" + _flaser(180, 1.0, (9, 9, 9), (0.25, 0.5, 0.1), 2.0) + "junk\n"
            + "ODOM 1 0 0.5 0 0 0 2.5 h 2.5\n" + "FLASER 10 1 2 3\n"
            + format_robotlaser1(2.7, [1.0] * 5, -1.0, 0.5, 8.0, (1, 2, 3), (4, 5, 6))
            + "ODOM 2 0 1.0 0 0 0 3.0 h\n" + _flaser(361, 2.0, (7, 7, 7), (2.0, 0.0, 1.0), 3.5))
    p = tmp_path / "messy.log"
    p.write_text(text)
    out = subprocess.run([str(exe), "--scans", str(p)], capture_output=True, text=True, check=True).stdout
    rows = [ln.split() for ln in out.splitlines() if not ln.startswith("#")]
    log = read_carmen(p)
    odo, _ = log.odometry_poses()
    assert [int(r[1]) for r in rows] == [s.line for s in log.scans] == [2, 6, 8]
    for r, s, o in zip(rows, log.scans, odo):
        assert [float(v) for v in r[3:6]] == pytest.approx(o.tolist(), abs=1e-6)
        assert [float(v) for v in r[7:10]] == pytest.approx(list(s.reference), abs=1e-6)


def test_shared_logs_match_the_c_reader_when_present():
    data = Path(os.environ.get("RANGESLAM_SHARED_DATA", repo_root().parent / "shared" / "data"))
    p = data / "radish" / "intel-noisy.log.gz"
    if not p.exists():
        pytest.skip(f"{p} not present (set RANGESLAM_SHARED_DATA)")
    log = read_carmen(p)
    assert len(log.scans) == 910 and len(log.odom) == 14541 and not log.skipped
    odo, policy = log.odometry_poses()
    assert policy == "line-order"
    # The first FLASER's own odom fields (0.700521 0.020415 -0.476332) copy the ODOM line before it;
    # the unstamped ODOM line after it (line 177) is the odometry at the scan, as in the C reader.
    assert odo[0].tolist() == pytest.approx([0.603797, -0.001865, -0.371531])
    assert log.reference_poses()[0].tolist() == pytest.approx([0.600266, -0.0320327, -0.354665])
