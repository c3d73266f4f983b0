"""The driver tools end to end: emulate a sensor from a scan log, decode it back with the real
parsers (to CARMEN, mappable by `rangeslam run`), record through a pty, and clear errors."""

from __future__ import annotations

import json
import math
import os
import struct
import subprocess
import threading
import time
import zlib
from pathlib import Path

import pytest
from rangeslam.carmen import format_robotlaser1, read_carmen
from rangeslam.cli import main
from rangeslam.native import repo_root

SENSORS = ["ld06", "rplidar", "rplidar_express", "ydlidar_x4", "itof", "tf03_can", "canscan"]


def _bin(name: str) -> Path:
    for d in (os.environ.get("RANGESLAM_BIN_DIR"), repo_root() / "build" / "bin"):
        if d and (Path(d) / name).exists():
            return Path(d) / name
    pytest.skip(f"{name} is not built (make build)")


@pytest.fixture(autouse=True)
def _bin_dir(monkeypatch):
    monkeypatch.setenv("RANGESLAM_BIN_DIR", str(_bin("rs_decode").parent))


def _room(x: float, y: float, a: float) -> float:
    """Range from (x, y) along a to the walls of a 6 x 4 m room centred on the origin."""
    dx, dy, t = math.cos(a), math.sin(a), 1e9
    if dx > 1e-9:
        t = min(t, (3 - x) / dx)
    if dx < -1e-9:
        t = min(t, (-3 - x) / dx)
    if dy > 1e-9:
        t = min(t, (2 - y) / dy)
    if dy < -1e-9:
        t = min(t, (-2 - y) / dy)
    return t


def _log(path: Path, n: int = 6) -> Path:
    """n 360-beam scans (1 deg) of the room from points along x."""
    lines = []
    for k in range(n):
        x = -1.0 + 0.1 * k
        ranges = [_room(x, 0.0, math.radians(i)) for i in range(360)]
        lines.append(format_robotlaser1(1.0 + 0.1 * k, ranges, 0.0, math.radians(1.0), 12.0,
                                        (x, 0.0, 0.0), (x, 0.0, 0.0)))
    path.write_text("".join(lines))
    return path


def _decode_json(sensor: str, capture: Path, *extra: str) -> dict:
    out = subprocess.run([str(_bin("rs_decode")), "--sensor", sensor, "--json", *extra, str(capture)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize("sensor", SENSORS)
def test_emulated_capture_decodes_to_one_scan_per_emulated_scan(tmp_path: Path, sensor: str):
    log = _log(tmp_path / "room.log")
    cap = tmp_path / f"{sensor}.cap"
    assert main(["emulate", "--sensor", sensor, "--log", str(log), "--out", str(cap)]) == 0
    stats = _decode_json(sensor, cap, "--digest")
    # rotating sensors close a turn when the next one starts: the last is still open
    rotating = sensor in ("ld06", "rplidar", "rplidar_express", "ydlidar_x4")
    assert stats["scans"] == (5 if rotating else 6)
    assert stats["crc_errors"] == 0 and stats["length_errors"] == 0 and stats["bytes_skipped"] == 0
    again = _decode_json(sensor, cap, "--digest")
    assert again["digest"] == stats["digest"]


def test_decoded_ld06_log_is_carmen_with_the_room_ranges(tmp_path: Path, capsys):
    log = _log(tmp_path / "room.log")
    cap = tmp_path / "ld06.cap"
    out = tmp_path / "ld06.carmen"
    assert main(["emulate", "--sensor", "ld06", "--log", str(log), "--out", str(cap)]) == 0
    assert main(["decode", "--sensor", "ld06", str(cap), "--out", str(out)]) == 0
    assert "5 scans (2280 beams)" in capsys.readouterr().out
    carmen = read_carmen(out)
    assert len(carmen.scans) == 5
    scan = carmen.scans[0]
    assert len(scan.ranges) == 456
    # beam i of the fan at angle_min + i * increment sees the room from x = -1.0
    for i in (0, 57, 114, 228, 300):
        a = scan.angle_min + i * scan.angle_increment
        want = _room(-1.0, 0.0, a)
        if want < 12.0:
            assert abs(scan.ranges[i] - want) < 0.02 * want + 0.01, (i, a)


def test_candump_log_of_the_can_scan_decodes(tmp_path: Path):
    log = _log(tmp_path / "room.log", n=3)
    bus = tmp_path / "bus.log"
    assert main(["emulate", "--sensor", "canscan", "--log", str(log), "--out", str(bus)]) == 0
    first = bus.read_text().splitlines()[0]
    assert first.startswith("(1.000000) can0 3E0#1") and len(first.split("#")[1]) == 16
    stats = _decode_json("canscan", bus)
    assert stats["scans"] == 3 and stats["beams"] == 3 * 360
    assert _decode_json("tf03_can", bus)["scans"] == 0  # no frame from 0x003 on this bus


def test_record_through_a_pty_matches_the_emulated_stream(tmp_path: Path):
    log = _log(tmp_path / "room.log")
    raw = tmp_path / "ld06.bin"
    assert main(["emulate", "--sensor", "ld06", "--log", str(log), "--out", str(raw)]) == 0
    data = raw.read_bytes()
    master, slave = os.openpty()
    path = os.ttyname(slave)
    cap = tmp_path / "rec.cap"
    rec = subprocess.Popen([str(_bin("rs_record")), "--link", f"serial://{path}?baud=230400", "--out", str(cap),
                            "--max-bytes", str(len(data)), "--seconds", "20"], stderr=subprocess.PIPE, text=True)

    def feed() -> None:
        time.sleep(0.3)  # the recorder opens and flushes the port first
        for off in range(0, len(data), 1000):
            os.write(master, data[off:off + 1000])
            time.sleep(0.002)

    writer = threading.Thread(target=feed)
    writer.start()
    writer.join()
    assert rec.wait(timeout=30) == 0, rec.stderr.read()
    os.close(master)
    os.close(slave)
    recorded = _decode_json("ld06", cap, "--digest")
    direct = _decode_json("ld06", _capture_of(raw, tmp_path / "direct.cap"), "--digest")
    assert recorded["packets_ok"] == len(data) // 47
    assert recorded["scans"] == direct["scans"] == 5
    assert recorded["beams"] == direct["beams"]


def _capture_of(raw: Path, cap: Path) -> Path:
    """The bare stream as a one-record capture, written from docs/formats/capture.md."""
    body = raw.read_bytes()
    hdr = struct.pack("<IQBBHI", 0x31525352, 0, 0, 0, 0, len(body))
    cap.write_bytes(b"RSCAP\r\n\x1a" + struct.pack("<HHI", 1, 16, 0) + hdr + struct.pack("<I", zlib.crc32(hdr))
                    + body + struct.pack("<I", zlib.crc32(body)))
    return cap


def test_errors_are_clear(tmp_path: Path, capsys):
    assert main(["decode", "--sensor", "ld06", str(tmp_path / "missing.cap")]) == 1
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "x.cap"
    bad.write_bytes(b"RSCAP\r\n\x1a" + b"\x09\x00\x10\x00\x00\x00\x00\x00")
    assert main(["decode", "--sensor", "ld06", str(bad)]) == 1
    assert "version" in capsys.readouterr().err
    assert main(["record", "--link", "nosuch://x", "--out", str(tmp_path / "o.cap")]) == 1
    assert "not found" in capsys.readouterr().err
    log = _log(tmp_path / "room.log", n=1)
    assert main(["emulate", "--sensor", "ld06", "--log", str(log), "--out", str(tmp_path / "a.log")]) == 1
    assert "needs a CAN sensor" in capsys.readouterr().err
