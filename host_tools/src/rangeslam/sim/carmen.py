"""Writing CARMEN logs: ROBOTLASER1 (scan + ground-truth poses) and ODOM (the noisy odometry) lines."""

from __future__ import annotations

import gzip
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HOSTNAME = "rangeslam-sim"
LASER_TYPE = {"lidar": 0, "itof": 1}


@dataclass
class LaserConfig:
    laser_type: int
    start_angle_rad: float
    fov_rad: float
    angular_resolution_rad: float
    max_range_m: float
    accuracy_m: float
    remission_format: str       # "{:.0f}" for integer intensities, "{:.1f}" for amplitudes


_MM_TEXT: list[str] = []


def _mm_text(mm: int) -> str:
    """'1.234' for 1234 mm, '0' for an invalid beam (a lookup: logs hold millions of ranges)."""
    global _MM_TEXT
    if mm >= len(_MM_TEXT):
        _MM_TEXT = ["0"] + [f"{k / 1000:.3f}" for k in range(1, max(mm + 1, 20001))]
    return _MM_TEXT[mm]


def robotlaser1_line(cfg: LaserConfig, ranges: np.ndarray, remissions: np.ndarray, pose: np.ndarray,
                     tv: float, rv: float, stamp: float) -> str:
    """One ROBOTLASER1 line; laser pose = robot pose (the sensor sits on the rotation axis).
    Ranges must be whole millimetres (the sensor models quantise them)."""
    n = len(ranges)
    mm = np.rint(np.asarray(ranges) * 1000.0).astype(np.int64)
    _mm_text(int(mm.max(initial=0)))
    rs = " ".join(map(_MM_TEXT.__getitem__, mm.tolist()))
    fmt = cfg.remission_format
    es = " ".join("0" if e == 0.0 else fmt.format(e) for e in remissions.tolist())
    x, y, th = (float(v) for v in pose)
    return (f"ROBOTLASER1 {cfg.laser_type} {cfg.start_angle_rad:.6f} {cfg.fov_rad:.6f} "
            f"{cfg.angular_resolution_rad:.6f} {cfg.max_range_m:.3f} {cfg.accuracy_m:.3f} 1 "
            f"{n} {rs} {n} {es} "
            f"{x:.6f} {y:.6f} {th:.6f} {x:.6f} {y:.6f} {th:.6f} {tv:.6f} {rv:.6f} "
            f"0.500 0.300 1000000.000 {stamp:.6f} {HOSTNAME} {stamp:.6f}")


def odom_line(pose: np.ndarray, tv: float, rv: float, accel: float, stamp: float) -> str:
    x, y, th = (float(v) for v in pose)
    return f"ODOM {x:.6f} {y:.6f} {th:.6f} {tv:.6f} {rv:.6f} {accel:.6f} {stamp:.6f} {HOSTNAME} {stamp:.6f}"


def write_text(path: Path, text: str) -> None:
    """Plain or gzip (by suffix); gzip without a time stamp or name, so the bytes are reproducible."""
    data = text.encode()
    if path.suffix == ".gz":
        buf = io.BytesIO()
        with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0) as gz:
            gz.write(data)
        data = buf.getvalue()
    path.write_bytes(data)
