"""What a log holds, as the reader sees it (rs_log_info --json): the figures behind `rangeslam
log-info` and behind tuning ranges taken from the data."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .native import run_native


def log_info(log: str | Path, fmt: str = "auto", declared_max_range: float | None = None) -> dict[str, Any]:
    """The reader's figures of one log (see rs_log_info --json), with its warnings."""
    args = ["--json", "--format", fmt]
    if declared_max_range is not None:
        args += ["--declared-max-range", repr(float(declared_max_range))]
    proc = run_native("rs_log_info", [*args, str(log)])
    info: dict[str, Any] = json.loads(proc.stdout)
    info["warnings"] = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    return info
