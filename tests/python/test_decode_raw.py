"""Raw serial dumps (`cat /dev/ttyUSB0 > dump.bin`): `rangeslam decode` reads them (raw://, picked
by the first bytes), the decode equals that of the same bytes as a capture file, rs_run maps them,
the sensor is detected, and a file in which nothing decodes is an error with a suggestion."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from rangeslam.carmen import read_carmen
from rangeslam.cli import main
from rangeslam.native import binary

PY = [sys.executable, "-m", "rangeslam.cli"]
BAUD, CHUNK = 230400, 256  # raw://'s defaults (rs_transport.h)


@pytest.fixture(scope="module")
def dumps(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A short simulated LiDAR log and its LD06 and RPLIDAR wire bytes, as a bare dump."""
    tmp = tmp_path_factory.mktemp("raw")
    subprocess.run([*PY, "sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", str(tmp / "sim"),
                    "--seed", "5", "--duration", "8", "--quiet"], check=True)
    out = {"log": tmp / "sim" / "log.carmen", "dir": tmp}
    for sensor in ("ld06", "rplidar"):
        out[sensor] = tmp / f"{sensor}.bin"
        assert main(["emulate", "--sensor", sensor, "--log", str(out["log"]), "--out", str(out[sensor])]) == 0
    assert out["ld06"].read_bytes()[:1] == b"\x54"  # LD06 packets start with 0x54: no capture header
    return out


def capture_of(raw: Path, cap: Path) -> Path:
    """The same bytes as a capture (docs/formats/capture.md), in raw://'s chunks with its stamps: the
    time each chunk's last byte arrives at BAUD, 10 bits a byte."""
    body = raw.read_bytes()
    parts = [b"RSCAP\r\n\x1a", struct.pack("<HHI", 1, 16, 0)]
    for off in range(0, len(body), CHUNK):
        data = body[off:off + CHUNK]
        stamp = (off + len(data)) * 10_000_000 // BAUD
        hdr = struct.pack("<IQBBHI", 0x31525352, stamp, 0, 0, 0, len(data))
        parts += [hdr, struct.pack("<I", zlib.crc32(hdr)), data, struct.pack("<I", zlib.crc32(data))]
    cap.write_bytes(b"".join(parts))
    return cap


def _decode(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*PY, "decode", *args], capture_output=True, text=True, timeout=120, check=False)


def _digest(source: str) -> str:
    proc = subprocess.run([str(binary("rs_decode")), "--sensor", "ld06", "--json", "--digest", source],
                          capture_output=True, text=True, check=True)
    return json.loads(proc.stdout)["digest"]


def test_raw_ld06_dump_decodes_as_the_same_bytes_in_a_capture(dumps: dict[str, Path]) -> None:
    tmp = dumps["dir"]
    cap = capture_of(dumps["ld06"], tmp / "same.cap")
    raw = _decode("--sensor", "ld06", str(dumps["ld06"]), "--out", str(tmp / "raw.carmen"), "--json")
    assert raw.returncode == 0, raw.stderr
    capd = _decode("--sensor", "ld06", str(cap), "--out", str(tmp / "cap.carmen"), "--json")
    assert capd.returncode == 0, capd.stderr
    raw_stats, cap_stats = json.loads(raw.stdout), json.loads(capd.stdout)
    assert (raw_stats.pop("format"), cap_stats.pop("format")) == ("raw", "replay")
    assert raw_stats == cap_stats  # every counter: units, scans, beams, bytes, CRC errors
    scans_in_log = len(read_carmen(dumps["log"]).scans)
    assert raw_stats["scans"] == scans_in_log - 1  # a turn is closed by the next one: the last stays open
    assert raw_stats["crc_errors"] == 0 and raw_stats["bytes_skipped"] == 0
    assert raw_stats["bytes_in"] == dumps["ld06"].stat().st_size
    assert (tmp / "raw.carmen").read_bytes() == (tmp / "cap.carmen").read_bytes()
    # bit for bit, stamps included (rs_decode's digest of every scan)
    assert _digest(f"raw://{dumps['ld06']}") == _digest(str(cap))
    # the ranges are the log's: the raw decode is a real decode, not just an equal one
    first, truth = read_carmen(tmp / "raw.carmen").scans[1], read_carmen(dumps["log"]).scans[1]
    assert np.nanmedian(first.ranges[first.ranges > 0]) == pytest.approx(
        np.nanmedian(truth.ranges[truth.ranges > 0]), rel=0.05)


def test_raw_stamps_follow_the_line_rate(dumps: dict[str, Path]) -> None:
    fast = read_carmen(_out(dumps, "fast", f"raw://{dumps['ld06']}?baud=460800"))
    slow = read_carmen(_out(dumps, "slow", f"raw://{dumps['ld06']}"))
    assert len(fast.scans) == len(slow.scans) > 5
    # twice the rate, half the time to the same byte (chunk stamps are whole microseconds)
    for a, b in zip(fast.scans, slow.scans):
        assert a.stamp == pytest.approx(b.stamp / 2, abs=2e-6)


def _out(dumps: dict[str, Path], name: str, source: str) -> Path:
    out = dumps["dir"] / f"{name}.carmen"
    proc = _decode("--sensor", "ld06", source, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "raw byte dump" in proc.stdout
    return out


def test_rs_run_maps_a_raw_dump_as_its_capture(dumps: dict[str, Path]) -> None:
    tmp = dumps["dir"]
    cap = capture_of(dumps["ld06"], tmp / "run.cap")
    for name, log in (("raw", f"raw://{dumps['ld06']}"), ("cap", str(cap))):
        proc = subprocess.run([*PY, "run", "--log", log, "--map-out", str(tmp / f"{name}.pgm"),
                               "--traj-out", str(tmp / f"{name}.txt")], capture_output=True, text=True, check=False)
        assert proc.returncode == 0, proc.stderr
    assert (tmp / "raw.txt").read_bytes() == (tmp / "cap.txt").read_bytes()
    assert (tmp / "raw.pgm").read_bytes() == (tmp / "cap.pgm").read_bytes()


def test_sensor_is_detected_without_sensor_option(dumps: dict[str, Path]) -> None:
    for sensor in ("ld06", "rplidar"):
        proc = _decode(str(dumps[sensor]))
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith(f"sensor: {sensor} "), proc.stdout


def test_nothing_decodes_is_an_error_that_suggests(dumps: dict[str, Path]) -> None:
    wrong = _decode("--sensor", "ld06", str(dumps["rplidar"]), "--out", str(dumps["dir"] / "w.carmen"))
    assert wrong.returncode == 1
    assert "nothing decoded: the ld06 parser found no scan" in wrong.stderr and "raw byte dump" in wrong.stderr
    assert "try --sensor rplidar" in wrong.stderr
    assert not (dumps["dir"] / "w.carmen").exists()
    noise = dumps["dir"] / "noise.bin"
    noise.write_bytes(np.random.default_rng(1).integers(0, 256, 20000, dtype=np.uint8).tobytes())
    proc = _decode("--sensor", "ld06", str(noise))
    assert proc.returncode == 1
    assert "no serial sensor's parser decodes it either" in proc.stderr and "baud" in proc.stderr
    proc = _decode(str(noise))
    assert proc.returncode == 1 and "nothing decodes in" in proc.stderr and "--sensor" in proc.stderr
    empty = dumps["dir"] / "empty.bin"
    empty.write_bytes(b"")
    proc = _decode("--sensor", "ld06", str(empty))
    assert proc.returncode == 1 and "0 bytes" in proc.stderr
