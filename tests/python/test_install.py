"""`make install PREFIX=...` into a temporary prefix; docs/examples/minimal_slam.c builds there with
pkg-config (shared and static) and runs; the installed programs run."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "examples" / "minimal_slam.c"
PROGRAMS = ("rs_run", "rs_log_info", "rs_pgo", "rangeslamd", "ceres_align")
HEADERS = ("rs_slam.h", "rs_config.h", "rs_types.h", "rs_pgsolve.h")


def _clean_env() -> dict[str, str]:
    # a sub-make must not join the jobserver of the make that runs pytest
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    env.pop("PKG_CONFIG_PATH", None)
    return env


@pytest.fixture(scope="module")
def prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("pkg-config") is None:
        pytest.skip("pkg-config is not installed (make deps installs it)")
    build = os.environ.get("RANGESLAM_BUILD", str(ROOT / "build"))
    dest = tmp_path_factory.mktemp("install") / "prefix"
    proc = subprocess.run(["make", "-s", "--no-print-directory", f"BUILD={build}", "install",
                           f"PREFIX={dest}"], cwd=ROOT, env=_clean_env(), capture_output=True, text=True,
                          timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return dest


def _pkg_config(prefix: Path, *args: str) -> list[str]:
    env = {**_clean_env(), "PKG_CONFIG_PATH": str(prefix / "lib" / "pkgconfig")}
    out = subprocess.run(["pkg-config", *args, "rangeslam"], env=env, capture_output=True, text=True,
                         check=True).stdout
    return out.split()


def test_layout(prefix: Path) -> None:
    lib = prefix / "lib"
    assert (lib / "librangeslam.a").is_file()
    real = sorted(lib.glob("librangeslam.so.*.*.*"))
    assert len(real) == 1
    assert os.readlink(lib / "librangeslam.so") == real[0].name
    assert os.readlink(lib / "librangeslam.so.0") == real[0].name
    for h in HEADERS:
        assert (prefix / "include" / "rangeslam" / h).is_file(), h
    # every program the host tools run, the Ceres ones included (eval and tune-profile need ceres_align)
    assert sorted(p.name for p in (prefix / "bin").iterdir()) == sorted(
        ["rangeslamd", "rs_decode", "rs_emulate", "rs_log_info", "rs_pgo", "rs_profile_tool",
         "rs_record", "rs_run", "ceres_align", "ceres_pgsolve"])
    soname = subprocess.run(["objdump", "-p", str(real[0])], capture_output=True, text=True,
                            check=True).stdout
    assert re.search(r"SONAME\s+librangeslam\.so\.0\b", soname)
    # the shared library references no heap either
    undef = subprocess.run(["nm", "-D", "--undefined-only", str(real[0])], capture_output=True,
                           text=True, check=True).stdout.split()
    assert not {"malloc", "calloc", "realloc", "free"} & set(undef)


def test_pkg_config_fields(prefix: Path) -> None:
    assert _pkg_config(prefix, "--modversion") == ["0.1.0"]
    assert _pkg_config(prefix, "--cflags") == [f"-I{prefix}/include"]
    assert _pkg_config(prefix, "--libs") == [f"-L{prefix}/lib", "-lrangeslam"]
    assert _pkg_config(prefix, "--static", "--libs") == [f"-L{prefix}/lib", "-lrangeslam", "-lm"]


def _run_example(exe: Path, prefix: Path) -> tuple[int, float, tuple[float, float, float]]:
    env = {**_clean_env(), "LD_LIBRARY_PATH": str(prefix / "lib")}
    proc = subprocess.run([str(exe)], env=env, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    nodes = int(re.search(r"^nodes (\d+)$", proc.stdout, re.MULTILINE).group(1))
    m = re.search(r"^pose x_m (\S+) y_m (\S+) yaw_rad (\S+)$", proc.stdout, re.MULTILINE)
    err = float(re.search(r"^error_m (\S+)$", proc.stdout, re.MULTILINE).group(1))
    return nodes, err, (float(m.group(1)), float(m.group(2)), float(m.group(3)))


def test_example_builds_and_runs_shared_and_static(prefix: Path, tmp_path: Path) -> None:
    cc = ["cc", "-std=c11", "-Wall", "-Wextra", "-Werror", str(EXAMPLE)]
    shared, static = tmp_path / "minimal_slam", tmp_path / "minimal_slam_static"
    subprocess.run([*cc, "-o", str(shared), *_pkg_config(prefix, "--cflags", "--libs"), "-lm"], check=True)
    subprocess.run([*cc, "-o", str(static), "-static", *_pkg_config(prefix, "--static", "--cflags", "--libs")],
                   check=True)
    needed = subprocess.run(["objdump", "-p", str(shared)], capture_output=True, text=True, check=True).stdout
    assert re.search(r"NEEDED\s+librangeslam\.so\.0\b", needed)
    ldd = subprocess.run(["ldd", str(shared)], env={**_clean_env(), "LD_LIBRARY_PATH": str(prefix / "lib")},
                         capture_output=True, text=True, check=True).stdout
    assert str(prefix / "lib" / "librangeslam.so.0") in ldd
    nodes, err, pose = _run_example(shared, prefix)
    # 1 m of straight driving along x in a rectangular room
    assert nodes >= 3
    assert err < 0.10
    assert pose[0] == pytest.approx(1.0, abs=0.1)
    assert abs(pose[2]) < 0.02
    # the static build runs the same code: bit-identical printout
    assert _run_example(static, prefix) == (nodes, err, pose)


@pytest.mark.parametrize("program", PROGRAMS)
def test_installed_programs_run(prefix: Path, program: str) -> None:
    proc = subprocess.run([str(prefix / "bin" / program), "--help"], capture_output=True, text=True,
                          timeout=30, check=False)
    # some programs print their usage to stderr with status 2 (argument error convention)
    assert proc.returncode in (0, 2), proc.stderr
    assert (proc.stdout or proc.stderr).startswith(f"usage: {program}")
