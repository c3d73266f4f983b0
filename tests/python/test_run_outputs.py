"""`rangeslam run` outputs beyond the PGM: a progress bar on a terminal only, a real PNG for a .png
map name, and TUM poses of base_link from the laser mounting."""

from __future__ import annotations

import argparse
import fcntl
import math
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from rangeslam.bags import compose
from rangeslam.carmen import format_odom, format_robotlaser1
from rangeslam.commands import run as run_cmd
from rangeslam.errors import InputError
from rangeslam.mapserver import read_image, read_pgm, read_yaml
from rangeslam.tum import read_tum, tum_yaw

PY = [sys.executable, "-m", "rangeslam.cli"]


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "apt"
    subprocess.run([*PY, "sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", str(out),
                    "--seed", "4", "--duration", "30", "--quiet"], check=True)
    return out / "log.carmen"


def _run_on_pty(argv: list[str], timeout: float = 300) -> tuple[int, str, str]:
    """Runs argv with stderr on a pseudo-terminal (100 columns) and stdout on a pipe."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:  # EIO: the child closed its end
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    out = proc.stdout.read().decode() if proc.stdout else ""
    return proc.wait(timeout=timeout), out, b"".join(chunks).decode(errors="replace")


def test_progress_bar_on_a_terminal_only(sim_log: Path, tmp_path: Path) -> None:
    argv = [*PY, "run", "--log", str(sim_log), "--map-out", str(tmp_path / "t.pgm")]
    rc, out, term = _run_on_pty(argv)
    assert rc == 0, term
    scans = int(next(line.split()[1] for line in out.splitlines() if line.startswith("scans ")))
    assert "mapping:" in term and "scan/s" in term and "\r" in term
    assert f"/{scans} " in term  # the bar counts the log's scans
    assert "mapping:" not in out  # the report on stdout stays clean
    # piped: no bar anywhere, the same report
    piped = subprocess.run(argv, capture_output=True, text=True, timeout=300, check=False)
    assert piped.returncode == 0, piped.stderr
    assert "mapping" not in piped.stderr and "\r" not in piped.stderr + piped.stdout
    assert piped.stdout.splitlines()[0] == out.splitlines()[0]
    # --no-progress silences it on a terminal too
    rc, _, term = _run_on_pty([*argv, "--no-progress"])
    assert rc == 0 and "mapping:" not in term


def test_png_map_is_a_png_with_the_pgm_pixels(sim_log: Path, tmp_path: Path) -> None:
    for name in ("m.pgm", "m.png"):
        proc = subprocess.run([*PY, "run", "--log", str(sim_log), "--map-out", str(tmp_path / name), "--seed", "1"],
                              capture_output=True, text=True, timeout=300, check=False)
        assert proc.returncode == 0, proc.stderr
        if name == "m.pgm":
            (tmp_path / "m.yaml").rename(tmp_path / "m_pgm.yaml")
    png = tmp_path / "m.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(png) as im:
        im.verify()  # chunk CRCs and structure
    with Image.open(png) as im:
        assert im.format == "PNG" and im.mode == "L"
        pixels = np.asarray(im)
    pgm, _ = read_pgm(tmp_path / "m.pgm")
    assert np.array_equal(pixels, pgm)  # same run, same grey values
    meta, meta_pgm = read_yaml(tmp_path / "m.yaml"), read_yaml(tmp_path / "m_pgm.yaml")
    assert meta.image == png and (meta.resolution, meta.origin) == (meta_pgm.resolution, meta_pgm.origin)
    assert np.array_equal(read_image(meta.image)[0], pgm)


def test_tum_base_link_from_laser_offset(sim_log: Path, tmp_path: Path) -> None:
    offset = (0.12, -0.05, 0.3)
    base_args = [*PY, "run", "--log", str(sim_log), "--map-out", str(tmp_path / "m.pgm")]
    subprocess.run([*base_args, "--tum-out", str(tmp_path / "laser.tum")], check=True, capture_output=True)
    proc = subprocess.run([*base_args, "--tum-out", str(tmp_path / "base.tum"), "--tum-frame", "base_link",
                           "--laser-offset", ",".join(map(str, offset))], capture_output=True, text=True, check=True)
    assert "base_link, laser offset 0.120 -0.050 0.3000" in proc.stdout
    laser, base = read_tum(tmp_path / "laser.tum"), read_tum(tmp_path / "base.tum")
    assert np.array_equal(laser[:, 0], base[:, 0])
    # base (+) offset gives back the laser pose, and the base is where the offset says
    for lrow, brow in zip(laser, base):
        back = compose((brow[1], brow[2], float(tum_yaw(brow[None])[0])), offset)
        assert back[0] == pytest.approx(lrow[1], abs=2e-6) and back[1] == pytest.approx(lrow[2], abs=2e-6)
        assert math.remainder(back[2] - float(tum_yaw(lrow[None])[0]), math.tau) == pytest.approx(0.0, abs=1e-6)
    assert np.hypot(*(laser[:, 1:3] - base[:, 1:3]).T) == pytest.approx(math.hypot(0.12, 0.05), abs=2e-6)
    bad = subprocess.run([*base_args, "--tum-out", str(tmp_path / "x.tum"), "--tum-frame", "base_link",
                          "--laser-offset", "0.1,zero,0"], capture_output=True, text=True, check=False)
    assert bad.returncode == 1 and "--laser-offset expects X,Y,YAW" in bad.stderr


def test_laser_offset_default_is_the_logs_mounting(tmp_path: Path) -> None:
    mount = (0.2, 0.1, -0.4)
    log = tmp_path / "m.carmen"
    with log.open("w") as f:
        for i in range(5):
            robot = (0.1 * i, 0.05 * i, 0.2 * i)
            f.write(format_odom(10.0 + i, robot))
            f.write(format_robotlaser1(10.0 + i, [1.0] * 5, -0.5, 0.25, 8.0, compose(robot, mount), robot))
    got = run_cmd._laser_offset(argparse.Namespace(laser_offset=None, log=str(log)))
    assert got == pytest.approx(mount, abs=1e-5)
    laser = np.array([compose((1.0, 2.0, 0.7), mount)])
    assert run_cmd.to_base_link(laser, mount) == pytest.approx(np.array([[1.0, 2.0, 0.7]]), abs=1e-9)
    not_carmen = tmp_path / "x.log"
    not_carmen.write_text("garbage\n")
    with pytest.raises(InputError, match="give --laser-offset"):
        run_cmd._laser_offset(argparse.Namespace(laser_offset=None, log=str(not_carmen)))
