"""The bad-input matrix: every command that reads a file or a link URL, fed each kind of wrong input
(a missing file, a directory, the wrong format, an empty file, binary junk, a truncated file, an
out-of-range value) must answer with one line that names the problem, exit non-zero, and never show
a Python traceback. Each command is called through the entry point its installed script calls
(rangeslamd: the binary)."""

from __future__ import annotations

import random
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest
import yaml
from _profiles_helpers import tool_path

BIN = Path(sys.executable).parent
CASES = ("missing", "directory", "wrong_format", "empty", "junk", "truncated", "out_of_range")


def _capture(path: Path, chunks: list[bytes]) -> None:
    """A capture file (docs/formats/capture.md) of byte-stream chunks."""
    out = bytearray(b"RSCAP\r\n\x1a" + struct.pack("<HHI", 1, 16, 0))
    for i, data in enumerate(chunks):
        head = b"RSR1" + struct.pack("<QBBHI", 1000 * i, 0, 0, 0, len(data))
        out += head + struct.pack("<I", zlib.crc32(head)) + data + struct.pack("<I", zlib.crc32(data))
    path.write_bytes(bytes(out))


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad_input")
    f: dict[str, Path] = {"dir": d / "adir", "missing": d / "does-not-exist.yaml", "out": d / "out"}
    f["dir"].mkdir()
    f["out"].mkdir()
    f["empty"] = d / "empty.yaml"
    f["empty"].write_bytes(b"")
    f["junk"] = d / "junk.bin"
    f["junk"].write_bytes(random.Random(20).randbytes(3000))
    sim = d / "apt"
    subprocess.run([str(BIN / "rangeslam"), "sim", "--world", "procedural:apartment", "--sensor", "lidar", "--out",
                    str(sim), "--duration", "6", "--quiet"], check=True, capture_output=True)
    f["log"], f["gt"], f["pgm"], f["traj"] = (sim / "log.carmen", sim / "gt_walls.yaml", sim / "gt_walls.pgm",
                                             sim / "gt_traj.txt")
    f["log_cut"] = d / "cut.carmen"
    f["log_cut"].write_bytes(f["log"].read_bytes()[:40])  # inside the first record
    f["traj_cut"] = d / "cut_traj.txt"
    f["traj_cut"].write_bytes(f["traj"].read_bytes()[:18])  # "stamp x" of the first pose
    pgm = f["pgm"].read_bytes()
    (d / "cut.pgm").write_bytes(pgm[: len(pgm) // 2])
    f["gt_cut"] = d / "cut_map.yaml"  # a map whose image ends half-way
    f["gt_cut"].write_text(f["gt"].read_text().replace(f["pgm"].name, str(d / "cut.pgm")))
    f["yaml_cut"] = d / "cut_world.yaml"
    f["yaml_cut"].write_text(f["gt"].read_text()[:20])
    raw = subprocess.run([str(BIN / "rangeslam"), "emulate", "--sensor", "ld06", "--log", str(f["log"]), "--out",
                          str(d / "ld06.bin"), "--limit", "5"], check=True, capture_output=True)
    assert raw.returncode == 0
    f["stream"] = d / "ld06.bin"
    f["stream_cut"] = d / "ld06_cut.bin"
    f["stream_cut"].write_bytes(f["stream"].read_bytes()[:30])  # inside the first packet
    f["cap"] = d / "ld06.cap"
    _capture(f["cap"], [f["stream"].read_bytes()[i:i + 500] for i in range(0, 8000, 500)])
    f["cap_cut"] = d / "cut.cap"
    f["cap_cut"].write_bytes(f["cap"].read_bytes()[:16 + 30])  # inside the first record
    f["profile"] = d / "p.yaml"
    f["profile"].write_text("format: rangeslam-profile/1\nsensor: ld06\nparams:\n  max_range: 7.5\n")
    f["profile_cut"] = d / "p_cut.yaml"
    f["profile_cut"].write_text("format: rangeslam-profile/1\nsensor: ld06\nparams:\n  max_ra")
    f["profile_oor"] = d / "p_oor.yaml"
    f["profile_oor"].write_text("format: rangeslam-profile/1\nsensor: ld06\nparams:\n  max_range: 1.0e9\n")
    f["space"] = d / "space.yaml"
    f["space"].write_text(yaml.safe_dump({"name": "s", "parameters": [
        {"name": "max_range", "low": 2.0, "high": 9.0, "type": "real"}]}))
    f["space_cut"] = d / "space_cut.yaml"
    f["space_cut"].write_text(f["space"].read_text()[:25])
    f["data"] = d / "data.yaml"
    f["data"].write_text(yaml.safe_dump({"sensor": "ld06", "datasets": [
        {"name": "a", "log": str(f["log"]), "gt": str(f["gt"])}]}))
    f["pub"] = d / "k.pub"
    f["pub"].write_text("ed25519:" + "11" * 32 + "\n")
    f["pub_cut"] = d / "k_cut.pub"
    f["pub_cut"].write_text("ed25519:1111")
    f["bag_cut"] = d / "cut.bag"
    f["bag_cut"].write_bytes(b"#ROSBAG V2.0\n" + b"\x45\x00\x00\x00")
    return f


def rs(*args: str) -> list[str]:
    return [str(BIN / "rangeslam"), *args]


def tool(name: str, *args: str) -> list[str]:
    return [str(BIN / name), *args]


def _matrix(f: dict[str, Path]) -> dict[tuple[str, str], tuple[list[str], str]]:
    """(command, case) -> (argv, a word the error line must contain). A case a command has no
    input for (keygen reads no file) is left out, never faked."""
    o = f["out"]
    m: dict[tuple[str, str], tuple[list[str], str]] = {}

    def files_of(cmd: str, argv, wrong: Path, cut: Path, oor: list[str], oor_word: str) -> None:
        for case, path in (("missing", f["missing"]), ("directory", f["dir"]), ("wrong_format", wrong),
                           ("empty", f["empty"]), ("junk", f["junk"]), ("truncated", cut)):
            m[(cmd, case)] = (argv(str(path)), path.name)
        m[(cmd, "out_of_range")] = (oor, oor_word)

    files_of("rangeslam run", lambda p: rs("run", "--log", p, "--map-out", str(o / "m.pgm")), f["pgm"],
             f["log_cut"], rs("run", "--log", str(f["log"]), "--map-out", str(o / "m.pgm"), "--resolution", "-1"),
             "resolution")
    files_of("rangeslam log-info", lambda p: rs("log-info", p), f["pgm"], f["log_cut"],
             rs("log-info", str(f["log"]), "--declared-max-range", "-3"), "declared-max-range")
    files_of("rangeslam eval", lambda p: rs("eval", "--map", p, "--gt", str(f["gt"])), f["log"], f["gt_cut"],
             rs("eval", "--map", str(f["gt"]), "--gt", str(f["gt"]), "--occupied-thresh", "7"), "threshold")
    m[("rangeslam eval", "truncated")] = (m[("rangeslam eval", "truncated")][0], "truncated PGM")
    files_of("rangeslam eval-traj", lambda p: rs("eval-traj", "--traj", p, "--ref", str(f["log"])), f["pgm"],
             f["traj_cut"], rs("eval-traj", "--traj", str(f["traj"]), "--ref", str(f["log"]), "--max-dt", "-1"),
             "max-dt")
    files_of("rangeslam decode", lambda p: rs("decode", "--sensor", "ld06", p), f["gt"], f["cap_cut"],
             rs("decode", "--sensor", "ld06", str(f["cap"]), "--max-range", "-1"), "max-range")
    files_of("rangeslam emulate", lambda p: rs("emulate", "--sensor", "ld06", "--log", p, "--out", str(o / "e.bin")),
             f["pgm"], f["log_cut"],
             rs("emulate", "--sensor", "ld06", "--log", str(f["log"]), "--out", str(o / "e.bin"), "--rate", "-2"),
             "rate")
    bag = ("--scan-topic", "/scan", "--out", str(o / "b.carmen"))
    files_of("rangeslam import-bag", lambda p: rs("import-bag", p, *bag), f["log"], f["bag_cut"],
             rs("import-bag", str(f["bag_cut"]), *bag, "--laser-offset", "0,0,nan"), "laser-offset")
    files_of("rangeslam sim", lambda p: rs("sim", "--world", p, "--sensor", "lidar", "--out", str(o / "s")),
             f["log"], f["yaml_cut"],
             rs("sim", "--world", "procedural:apartment", "--sensor", "lidar", "--out", str(o / "s"), "--duration",
                "-5"), "duration")
    files_of("rangeslam record", lambda p: rs("record", "--link", f"replay://{p}", "--out", str(o / "r.cap")),
             f["stream"], f["cap_cut"],
             rs("record", "--link", f"replay://{f['cap']}", "--out", str(o / "r.cap"), "--seconds", "-1"), "seconds")
    files_of("rangeslam provision-key", lambda p: rs("provision-key", "--link", "loop://", p), f["pgm"],
             f["pub_cut"], rs("provision-key", "--link", "loop://", str(f["pub"]), "--timeout", "-1"), "timeout")
    m[("rangeslam keygen", "missing")] = (rs("keygen", "--out", str(f["missing"].parent / "no" / "k.key")), "no")
    m[("rangeslam keygen", "directory")] = (rs("keygen", "--out", str(f["dir"])), f["dir"].name)
    files_of("tune-profile", lambda p: tool("tune-profile", "--space", p, "--data", str(f["data"]), "--budget", "2",
                                            "--out", str(o / "t.yaml"), "--runner", "synthetic", "--quiet"),
             f["pgm"], f["space_cut"],
             tool("tune-profile", "--space", str(f["space"]), "--data", str(f["data"]), "--budget", "0", "--out",
                  str(o / "t.yaml"), "--runner", "synthetic", "--quiet"), "budget")
    files_of("push-profile", lambda p: tool("push-profile", "--link", "loop://", p), f["pgm"], f["profile_cut"],
             tool("push-profile", "--link", "loop://", str(f["profile_oor"])), "max_range")
    # get-profile reads a link, and writes --out
    def g(*a: str) -> list[str]:
        return tool("get-profile", *a)

    m[("get-profile", "missing")] = (g("--link", "serial:///dev/does-not-exist"), "does-not-exist")
    m[("get-profile", "directory")] = (g("--link", f"serial://{f['dir']}"), f["dir"].name)
    m[("get-profile", "wrong_format")] = (g("--link", "ftp://host/x"), "ftp")
    m[("get-profile", "empty")] = (g("--link", ""), "link")
    m[("get-profile", "junk")] = (g("--link", "\x7f\x1b[0m%%%"), "link")
    m[("get-profile", "truncated")] = (g("--link", "serial://"), "serial")
    m[("get-profile", "out_of_range")] = (g("--link", "loop://", "--retries", "-1"), "retries")
    def d(p: str) -> list[str]:
        return [str(tool_path("rangeslamd")), "--no-store", "--control", "stdio://", "--sensor", f"replay://{p}"]

    files_of("rangeslamd", d, f["gt"], f["cap_cut"], [*d(f["cap"]), "--max-scans", "-5"], "max-scans")
    return m


def test_the_matrix_covers_every_command(files) -> None:
    m = _matrix(files)
    commands = sorted({c for c, _ in m})
    print(f"bad-input matrix: {len(commands)} commands x {len(CASES)} cases, {len(m)} runs "
          "(keygen only writes a file: 2 cases; `rangeslam profiles` reads no input and is not in it)")
    assert len(commands) == 15 and len(m) == 14 * len(CASES) + 2


def _ids() -> list[str]:
    return [f"{c}-{k}" for c in (
        "rangeslam run", "rangeslam log-info", "rangeslam eval", "rangeslam eval-traj", "rangeslam decode",
        "rangeslam emulate", "rangeslam import-bag", "rangeslam sim", "rangeslam record",
        "rangeslam provision-key", "tune-profile", "push-profile", "get-profile", "rangeslamd") for k in CASES] + [
        "rangeslam keygen-missing", "rangeslam keygen-directory"]


@pytest.mark.parametrize("key", _ids())
def test_bad_input_gives_one_line_naming_it_and_a_nonzero_exit(files, key: str, capsys) -> None:
    command, _, case = key.rpartition("-")
    if case in ("format", "range"):  # wrong_format, out_of_range
        command, _, first = command.rpartition("-")
        case = f"{first}-{case}".replace("-", "_")
    argv, word = _matrix(files)[(command, case)]
    rc, err, out = _run(argv, capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    shown = f"{argv}\nexit {rc}\nstderr:\n{err}\nstdout:\n{out[-2000:]}"
    assert "Traceback" not in err, shown
    assert rc != 0, shown
    assert len(lines) == 1, shown
    assert word in lines[0], shown


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    """The Python commands run in this process (their entry point's main, as the installed script
    calls it; importing the package once keeps the matrix fast); rangeslamd as a process."""
    name = Path(argv[0]).name
    entry = {"rangeslam": ("rangeslam.cli", "main"), "tune-profile": ("rangeslam.tuning.cli", "main"),
             "push-profile": ("rangeslam.profiles.push", "main_push"),
             "get-profile": ("rangeslam.profiles.push", "main_get")}.get(name)
    if entry is None:
        res = subprocess.run(argv, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL,
                             check=False)
        return res.returncode, res.stderr, res.stdout
    import importlib
    import traceback

    main = getattr(importlib.import_module(entry[0]), entry[1])
    capsys.readouterr()
    try:
        rc = main(argv[1:])
    except SystemExit as exc:  # argparse
        rc = exc.code if isinstance(exc.code, int) else 1
    except Exception:  # noqa: BLE001 - any escape is what the user would see as a traceback
        cap = capsys.readouterr()
        return 1, cap.err + "Traceback (most recent call last):\n" + traceback.format_exc(), cap.out
    cap = capsys.readouterr()
    return int(rc or 0), cap.err, cap.out
