"""Locating and running the native programs (rs_run, ceres_align, ...).

Where a program is looked for, first match wins (docs/install.md):

0. ``$RANGESLAM_BIN_DIR`` when set: an explicit override, and then the only place looked in;
1. ``PATH`` (``make install PREFIX=P`` with ``P/bin`` on PATH, or a system install);
2. an installed prefix: ``$RANGESLAM_PREFIX/bin``, the programs bundled in the wheel
   (``rangeslam/_bin``), the Python environment's own ``bin`` directory;
3. the checkout this package was installed from in editable mode: ``build/bin`` (``make build``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from .errors import NativeError

#: every native program the host tools run (`make install` and `make wheel` ship them all)
PROGRAMS = ("rs_run", "rs_log_info", "rs_decode", "rs_emulate", "rs_record", "rs_pgo", "rs_profile_tool",
            "rangeslamd", "ceres_align", "ceres_pgsolve")

BUNDLED_DIR = Path(__file__).resolve().parent / "_bin"


def repo_root() -> Path:
    """The rangeslam checkout (RANGESLAM_ROOT, else the tree this editable package lives in)."""
    env = os.environ.get("RANGESLAM_ROOT")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3]


def checkout_root() -> Path | None:
    """repo_root() when it is a checkout (an installed package's parents are not), else None."""
    root = repo_root()
    return root if (root / "Makefile").is_file() and (root / "lib" / "include" / "rangeslam").is_dir() else None


def shared_data() -> Path:
    """Where the public datasets live (read-only); may not exist."""
    env = os.environ.get("RANGESLAM_SHARED_DATA")
    return Path(env) if env else repo_root().parent / "shared" / "data"


@dataclass(frozen=True)
class Found:
    """Where a program was found and by which rule of the search order."""

    path: Path
    rule: str  # RANGESLAM_BIN_DIR, PATH, RANGESLAM_PREFIX, wheel, environment, checkout


def _candidates() -> list[tuple[str, Path]]:
    """The directories of rules 2 and 3, in order."""
    dirs: list[tuple[str, Path]] = []
    prefix = os.environ.get("RANGESLAM_PREFIX")
    if prefix:
        dirs.append(("RANGESLAM_PREFIX", Path(prefix) / "bin"))
    dirs.append(("wheel", BUNDLED_DIR))
    dirs.append(("environment", Path(sys.prefix) / "bin"))
    root = checkout_root()
    if root is not None:
        dirs.append(("checkout", root / "build" / "bin"))
    return dirs


def _runnable(path: Path) -> bool:
    return path.is_file() and os.access(path, os.X_OK)


def locate(name: str) -> Found:
    """Finds a native program by the documented order; NativeError lists where it looked."""
    override = os.environ.get("RANGESLAM_BIN_DIR")
    if override:
        path = Path(override) / name
        if _runnable(path):
            return Found(path, "RANGESLAM_BIN_DIR")
        raise NativeError(f"{name} is not in RANGESLAM_BIN_DIR={override} (that variable, when set, is the "
                          f"only place looked in: unset it to search PATH, the install and the checkout)")
    on_path = shutil.which(name)
    if on_path:
        return Found(Path(on_path), "PATH")
    looked = ["PATH"]
    for rule, folder in _candidates():
        if _runnable(folder / name):
            return Found(folder / name, rule)
        looked.append(str(folder))
    root = checkout_root()
    fix = (f"run `make build` in {root}" if root is not None else
           "install the programs (`make install PREFIX=P` in a checkout, then put P/bin on PATH or set "
           "RANGESLAM_PREFIX=P), or `pip install` the rangeslam wheel that bundles them (`make wheel`)")
    raise NativeError(f"{name} not found (looked in: {', '.join(looked)}): {fix}")


def binary(name: str) -> Path:
    """Path of a native program; raises NativeError with the fix when it is missing."""
    return locate(name).path


def run_native(name: str, args: list[str], *, capture: bool = True, timeout: float | None = None
               ) -> subprocess.CompletedProcess[str]:
    """Runs a native program; raises NativeError with its stderr when it fails."""
    cmd = [str(binary(name)), *args]
    proc = subprocess.run(cmd, capture_output=capture, text=True, timeout=timeout, check=False)
    if proc.returncode != 0:
        detail = (proc.stderr or proc.stdout or "").strip()
        raise NativeError(f"{name} failed (exit {proc.returncode}): {detail}")
    return proc
