"""Running the native core on a log: the Python face of build/bin/rs_run."""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .errors import NativeError
from .native import binary, run_native

#: called with (scans done, scans in the log) while the core maps
ProgressFn = Callable[[int, int], None]
from .profiles.text import format_value


@dataclass
class RunResult:
    """Figures of one run, as rs_run reports them (see its --json output)."""

    map_pgm: Path | None
    map_yaml: Path | None
    trajectory: Path | None
    figures: dict[str, object] = field(default_factory=dict)
    stdout: str = ""
    stderr: str = ""


def run_slam(log: str | Path, *, map_out: str | Path | None = None, traj_out: str | Path | None = None,
             params: Mapping[str, float] | None = None, seed: int | None = None,
             algorithm: int | None = None, fmt: str = "auto", repeat: int = 1,
             resolution: float | None = None, no_odom: bool = False, quiet: bool = True,
             timeout: float | None = None, declared_max_range: float | None = None,
             size_for_log: bool = False, sensor: str | None = None,
             progress: ProgressFn | None = None, live_dir: str | Path | None = None,
             pace: float | None = None) -> RunResult:
    """Runs the core once (or `repeat` times for timing) and returns its figures.

    declared_max_range overrides the maximum range the log declares (-1: none); size_for_log sizes
    the capacities from a pre-pass; sensor names the driver parser of a capture log (default: the one
    that decodes it); progress, when given, is fed the scan count as the core maps; live_dir gets
    rs_run's live snapshots (rangeslam.live); pace maps at that many times the log's speed. Raises NativeError when the program fails (bad parameter,
    unreadable log, scans refused for capacity: exit 3, ...)."""
    merged = dict(params or {})
    if seed is not None:
        merged["seed"] = float(seed)
    if algorithm is not None:
        merged["algorithm"] = float(algorithm)
    with tempfile.TemporaryDirectory() as tmp:
        json_path = Path(tmp) / "run.json"
        args = ["--log", str(log), "--json", str(json_path), "--format", fmt, "--repeat", str(repeat)]
        for key, value in sorted(merged.items()):
            args += ["--set", f"{key}={format_value(value)}"]
        if map_out is not None:
            args += ["--map-out", str(map_out)]
        if traj_out is not None:
            args += ["--traj-out", str(traj_out)]
        if resolution is not None:
            args += ["--resolution", repr(float(resolution))]
        if no_odom:
            args.append("--no-odom")
        if declared_max_range is not None:
            args += ["--declared-max-range", repr(float(declared_max_range))]
        if size_for_log:
            args.append("--size-for-log")
        if sensor is not None:
            args += ["--sensor", sensor]
        if live_dir is not None:
            args += ["--live-dir", str(live_dir)]
        if pace:
            args += ["--pace", repr(float(pace))]
        if quiet:
            args.append("--quiet")
        proc = (run_native("rs_run", args, timeout=timeout) if progress is None
                else _run_with_progress(args, progress, timeout))
        figures = json.loads(json_path.read_text())
    pgm = Path(map_out) if map_out is not None else None
    return RunResult(map_pgm=pgm, map_yaml=pgm.with_suffix(".yaml") if pgm else None,
                     trajectory=Path(traj_out) if traj_out is not None else None, figures=figures,
                     stdout=proc.stdout, stderr=proc.stderr)


def _run_with_progress(args: list[str], progress: ProgressFn, timeout: float | None
                       ) -> subprocess.CompletedProcess[str]:
    """rs_run with --progress-fd on a pipe whose `DONE TOTAL` lines a thread hands to progress."""
    read_fd, write_fd = os.pipe()
    try:
        proc = subprocess.Popen([str(binary("rs_run")), *args, "--progress-fd", str(write_fd)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, pass_fds=(write_fd,))
    finally:
        os.close(write_fd)  # the child holds its own copy: EOF comes when it exits

    def feed() -> None:
        with os.fdopen(read_fd, encoding="ascii") as pipe:
            for line in pipe:
                done, _, total = line.partition(" ")
                if total.strip().isdigit() and done.isdigit():
                    progress(int(done), int(total))

    reader = threading.Thread(target=feed, daemon=True)
    reader.start()
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise
    reader.join()
    if proc.returncode != 0:
        raise NativeError(f"rs_run failed (exit {proc.returncode}): {(err or out or '').strip()}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
