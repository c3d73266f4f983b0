"""Locating and running the native programs built by `make build`."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from .errors import NativeError


def repo_root() -> Path:
    """The rangeslam checkout (RANGESLAM_ROOT, else the tree this editable package lives in)."""
    env = os.environ.get("RANGESLAM_ROOT")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3]


def shared_data() -> Path:
    """Where the public datasets live (read-only); may not exist."""
    env = os.environ.get("RANGESLAM_SHARED_DATA")
    return Path(env) if env else repo_root().parent / "shared" / "data"


def binary(name: str) -> Path:
    """Path of a built native program; raises NativeError with the fix when it is missing."""
    path = Path(os.environ.get("RANGESLAM_BIN_DIR", repo_root() / "build" / "bin")) / name
    if not path.exists():
        raise NativeError(f"{path} is not built: run `make build` in {repo_root()}")
    return path


def run_native(name: str, args: list[str], *, capture: bool = True, timeout: float | None = None
               ) -> subprocess.CompletedProcess[str]:
    """Runs a native program; raises NativeError with its stderr when it fails."""
    cmd = [str(binary(name)), *args]
    proc = subprocess.run(cmd, capture_output=capture, text=True, timeout=timeout, check=False)
    if proc.returncode != 0:
        detail = (proc.stderr or proc.stdout or "").strip()
        raise NativeError(f"{name} failed (exit {proc.returncode}): {detail}")
    return proc
