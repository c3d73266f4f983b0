"""The host tools outside the checkout: `make wheel` into a fresh venv in a temporary folder, run from
another temporary folder with no checkout in reach (no RANGESLAM_* variables, PATH without build/bin
or the project venv): `rangeslam sim`, `run`, `eval` and `tune-profile --budget 4` work on the
bundled programs. The same commands find a `make install PREFIX` on PATH. And the search order of
rangeslam.native, rule by rule (docs/install.md).

The fresh venv gets the wheel with `pip install --no-deps --no-index` (offline, so the test does not
depend on the package index); its third-party dependencies (numpy, scipy, ...) come from the project
venv's site-packages through a .pth line, which adds that folder's modules but runs none of its .pth
files, so the checkout's editable rangeslam stays out of reach (checked: `rangeslam` is imported from
the fresh venv)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
import yaml
from rangeslam import native
from rangeslam.errors import NativeError
from rangeslam.profiles.text import read_profile

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("RANGESLAM_BUILD", ROOT / "build"))


def _make_env() -> dict[str, str]:
    # a sub-make must not join the jobserver of the make that runs pytest
    return {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}


def _bare_env(path: list[Path]) -> dict[str, str]:
    """An environment with nothing of the checkout: no RANGESLAM_*, PYTHON* or VIRTUAL_ENV, PATH given."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("RANGESLAM_", "PYTHON", "VIRTUAL_ENV", "MAKE", "MFLAGS"))}
    env["PATH"] = os.pathsep.join([*map(str, path), "/usr/bin", "/bin"])
    return env


@pytest.fixture(scope="module")
def outside(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A venv with the wheel installed, in a temporary folder, and an empty working folder."""
    proc = subprocess.run(["make", "-s", "--no-print-directory", f"BUILD={BUILD}", "wheel"], cwd=ROOT,
                          env=_make_env(), capture_output=True, text=True, timeout=900, check=False)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    wheels = sorted((BUILD / "wheel").glob("rangeslam-*.whl"))
    assert len(wheels) == 1, wheels
    base = tmp_path_factory.mktemp("outside")
    wheel = Path(shutil.copy(wheels[0], base))
    assert wheel.name.endswith(f"-py3-none-{sysconfig.get_platform().replace('-', '_').replace('.', '_')}.whl")
    venv = base / "venv"
    base_python = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base_python, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    proc = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                          env=_bare_env([venv / "bin"]), capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (Path(site) / "rangeslam_test_deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    work = base / "work"
    work.mkdir()
    return {"venv": venv, "work": work, "base": base}


def _run(argv: list[str], cwd: Path, env: dict[str, str], timeout: float = 600) -> str:
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False)
    assert proc.returncode == 0, f"{argv}: exit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def test_wheel_in_fresh_venv_sim_run_eval_tune(outside: dict[str, Path]) -> None:
    venv, work = outside["venv"], outside["work"]
    env = _bare_env([venv / "bin"])
    probe = "import rangeslam, rangeslam.native as n; print(rangeslam.__file__); print(n.checkout_root())"
    where = _run([str(venv / "bin" / "python"), "-c", probe], work, env).split("\n")
    assert where[0].startswith(str(venv)) and where[1] == "None"
    found = json.loads(_run([str(venv / "bin" / "rangeslam"), "programs", "--json"], work, env))
    assert set(found) == set(native.PROGRAMS)
    for name, row in found.items():
        assert row["rule"] == "wheel" and row["path"].startswith(str(venv)), (name, row)
    # the bundled programs start (ceres_align is exercised by eval below)
    for name in ("rs_run", "rs_log_info", "rs_decode"):
        proc = subprocess.run([found[name]["path"], "--help"], capture_output=True, text=True, env=env,
                              timeout=30, check=False)
        assert (proc.stdout or proc.stderr).startswith(f"usage: {name}")

    rs = str(venv / "bin" / "rangeslam")
    _run([rs, "sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", "sim", "--seed", "1",
          "--duration", "40", "--quiet"], work, env)
    out = _run([rs, "run", "--log", "sim/log.carmen", "--map-out", "out/map.pgm", "--traj-out", "out/traj.txt"],
               work, env)
    assert re.search(r"^health +ok", out, re.MULTILINE), out
    assert (work / "out" / "map.pgm").read_bytes()[:2] == b"P5" and (work / "out" / "map.yaml").is_file()
    assert len((work / "out" / "traj.txt").read_text().splitlines()) > 300
    _run([rs, "eval", "--map", "out/map.yaml", "--gt", "sim/gt_walls.yaml", "--json", "out/eval.json"], work, env)
    figures = json.loads((work / "out" / "eval.json").read_text())
    assert 0.0 < figures["chamfer_mean_m"] < 0.10, figures

    (work / "data.yaml").write_text(yaml.safe_dump({"sensor": "sim_lidar", "datasets": [
        {"name": "apt", "log": str(work / "sim" / "log.carmen"), "gt": str(work / "sim" / "gt_walls.yaml")}]}))
    out = _run([str(venv / "bin" / "tune-profile"), "--space", "paper5", "--data", "data.yaml", "--budget", "4",
                "--out", "tuned.yaml", "--quiet", "--no-baseline", "--seed", "3"], work, env, timeout=900)
    tuned = read_profile(work / "tuned.yaml")
    meta = tuned.metadata["tuning"]
    assert meta["trials"] == 4 and meta["space"] == "paper5"
    assert 0.0 < meta["error"]["observed_m"] < 0.5, meta
    assert {"constraint_builder.min_score", "max_range", "submaps.num_range_data"} <= set(tuned.params)
    # the same tool as a subcommand
    assert "--budget" in _run([rs, "tune-profile", "--help"], work, env)


@pytest.fixture(scope="module")
def prefix(outside: dict[str, Path]) -> Path:
    dest = outside["base"] / "prefix"
    proc = subprocess.run(["make", "-s", "--no-print-directory", f"BUILD={BUILD}", "install", f"PREFIX={dest}"],
                          cwd=ROOT, env=_make_env(), capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return dest


def test_installed_prefix_on_path_comes_first(outside: dict[str, Path], prefix: Path) -> None:
    venv, work = outside["venv"], outside["work"]
    assert sorted(p.name for p in (prefix / "bin").iterdir()) == sorted(native.PROGRAMS)
    env = _bare_env([venv / "bin", prefix / "bin"])
    found = json.loads(_run([str(venv / "bin" / "rangeslam"), "programs", "--json"], work, env))
    assert all(row == {"path": str(prefix / "bin" / name), "rule": "PATH"} for name, row in found.items()), found
    # not on PATH but named by RANGESLAM_PREFIX: before the wheel's own
    env = {**_bare_env([venv / "bin"]), "RANGESLAM_PREFIX": str(prefix)}
    found = json.loads(_run([str(venv / "bin" / "rangeslam"), "programs", "--json"], work, env))
    assert found["ceres_align"] == {"path": str(prefix / "bin" / "ceres_align"), "rule": "RANGESLAM_PREFIX"}
    sim = work / "prefix-sim"
    rs = str(venv / "bin" / "rangeslam")
    _run([rs, "sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", str(sim), "--seed", "2",
          "--duration", "20", "--quiet"], work, env)
    _run([rs, "run", "--log", str(sim / "log.carmen"), "--map-out", str(sim / "map.pgm")], work, env)
    out = _run([rs, "eval", "--map", str(sim / "map.yaml"), "--gt", str(sim / "gt_walls.yaml")], work, env)
    assert "chamfer" in out.lower()


def _isolate(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> dict[str, Path]:
    """A world with one fake program per rule's folder; nothing of the real checkout or install."""
    dirs = {rule: tmp_path / rule for rule in ("override", "path", "prefix", "wheel", "env", "checkout")}
    for d in dirs.values():
        d.mkdir()
    checkout = dirs["checkout"]
    (checkout / "Makefile").write_text("")
    (checkout / "lib" / "include" / "rangeslam").mkdir(parents=True)
    (checkout / "build" / "bin").mkdir(parents=True)
    for key in ("RANGESLAM_BIN_DIR", "RANGESLAM_PREFIX"):
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("RANGESLAM_ROOT", str(checkout))
    monkeypatch.setenv("PATH", str(dirs["path"]))
    monkeypatch.setattr(native, "BUNDLED_DIR", dirs["wheel"])
    monkeypatch.setattr(native.sys, "prefix", str(dirs["env"]))
    (dirs["prefix"] / "bin").mkdir()
    (dirs["env"] / "bin").mkdir()
    return dirs


def _fake(folder: Path, name: str = "rs_run") -> Path:
    path = folder / name
    path.write_text("#!/bin/sh\n")
    path.chmod(0o755)
    return path


def test_search_order_rule_by_rule(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    d = _isolate(monkeypatch, tmp_path)
    with pytest.raises(NativeError) as err:
        native.binary("rs_run")
    text = str(err.value)
    assert "rs_run not found" in text and "PATH" in text and str(d["wheel"]) in text
    assert f"run `make build` in {d['checkout']}" in text
    layers = [(d["checkout"] / "build" / "bin", "checkout"), (d["env"] / "bin", "environment"),
              (d["wheel"], "wheel")]
    for folder, rule in layers:  # each rule beats the ones after it
        _fake(folder)
        assert native.locate("rs_run") == native.Found(folder / "rs_run", rule)
    monkeypatch.setenv("RANGESLAM_PREFIX", str(d["prefix"]))
    _fake(d["prefix"] / "bin")
    assert native.locate("rs_run").rule == "RANGESLAM_PREFIX"
    _fake(d["path"])
    assert native.locate("rs_run") == native.Found(d["path"] / "rs_run", "PATH")
    # the override is exclusive: a program missing there is an error, not a fall-through
    monkeypatch.setenv("RANGESLAM_BIN_DIR", str(d["override"]))
    with pytest.raises(NativeError, match="only place looked in"):
        native.binary("rs_run")
    _fake(d["override"])
    assert native.locate("rs_run").rule == "RANGESLAM_BIN_DIR"


def test_not_a_checkout_suggests_install(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    _isolate(monkeypatch, tmp_path)
    monkeypatch.setenv("RANGESLAM_ROOT", str(tmp_path / "venv" / "lib"))  # what an installed package sees
    assert native.checkout_root() is None
    with pytest.raises(NativeError, match=r"make install PREFIX=P.*make wheel"):
        native.binary("ceres_align")


def test_every_program_the_tools_run_is_listed() -> None:
    """Each name the sources pass to binary/run_native/run_driver_tool is in native.PROGRAMS, which
    `make install` and `make wheel` ship (the prefix test checks the installed list)."""
    src = ROOT / "host_tools" / "src" / "rangeslam"
    pattern = re.compile(r"""(?:binary|run_native|run_driver_tool|locate)\(\s*["']([a-z_]+)["']""")
    called = {m.group(1) for f in src.rglob("*.py") for m in pattern.finditer(f.read_text())}
    solver = (src / "benchmarks" / "solver.py").read_text()
    called |= set(re.findall(r'CORE, CERES = "(\w+)", "(\w+)"', solver)[0])
    assert {"rs_run", "ceres_align", "rs_decode", "rs_log_info", "rs_pgo", "ceres_pgsolve"} <= called
    assert called <= set(native.PROGRAMS), called - set(native.PROGRAMS)


def test_tune_profile_help_names_every_shipped_space() -> None:
    from rangeslam.tuning.cli import EPILOG, build_parser
    from rangeslam.tuning.space import SPACES_DIR

    shipped = sorted(p.stem for p in SPACES_DIR.glob("*.yaml"))
    assert len(shipped) >= 4
    space_help = next(a.help for a in build_parser()._actions if "--space" in a.option_strings)
    for name in shipped:
        assert re.search(rf"\b{name}\b", EPILOG.split("Search spaces shipped:")[1]), name
        assert name in space_help, name
