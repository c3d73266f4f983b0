"""TUM trajectory files (`stamp x y z qx qy qz qw`, what `evo` and the TUM RGB-D tools read).

Written the way evo's reader wants them: one pose per line, fields separated by one space, no
trailing space, no blank line, `#` only at the start of a comment line, stamps strictly increasing,
unit quaternions. A planar pose (x, y, theta) is (x, y, 0) with the rotation theta about z:
(0, 0, sin(theta/2), cos(theta/2)).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .errors import InputError
from .trajectory import load_trajectory


def planar_to_tum(stamps: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """N x 8 rows from N stamps and N x 3 poses; InputError unless stamps strictly increase."""
    stamps = np.asarray(stamps, dtype=float)
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if stamps.shape[0] != poses.shape[0]:
        raise InputError(f"{stamps.shape[0]} stamps for {poses.shape[0]} poses")
    if not np.all(np.isfinite(stamps)) or np.any(np.diff(stamps) <= 0.0):
        raise InputError("TUM needs finite, strictly increasing stamps")
    half = poses[:, 2] / 2.0
    zeros = np.zeros_like(half)
    return np.column_stack([stamps, poses[:, 0], poses[:, 1], zeros, zeros, zeros, np.sin(half), np.cos(half)])


def write_tum(path: str | Path, rows: np.ndarray) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        f.writelines(f"{r[0]:.6f} {r[1]:.6f} {r[2]:.6f} {r[3]:.6f} {r[4]:.9f} {r[5]:.9f} {r[6]:.9f} {r[7]:.9f}\n"
                     for r in rows)


def convert_trajectory(traj_path: str | Path, tum_path: str | Path) -> int:
    """`stamp x y theta` file -> TUM file; returns the pose count."""
    traj = load_trajectory(traj_path)
    rows = planar_to_tum(traj.stamps, traj.poses)
    write_tum(tum_path, rows)
    return len(rows)


def read_tum(path: str | Path) -> np.ndarray:
    """N x 8 array, by evo's rules (csv rows split on single spaces, lines starting with `#`
    skipped, exactly 8 numeric fields per row), plus the checks of its trajectory type: stamps
    increasing and unit quaternions. InputError on any violation."""
    p = Path(path)
    with open(p, encoding="utf-8") as f:
        rows = list(csv.reader((line for line in f if not line.startswith("#")), delimiter=" "))
    if not rows:
        raise InputError(f"{p}: no pose")
    for i, row in enumerate(rows, start=1):
        if len(row) != 8:
            raise InputError(f"{p}: row {i} has {len(row)} fields, TUM needs 8 and no trailing delimiter")
    try:
        mat = np.array(rows).astype(float)
    except ValueError as exc:
        raise InputError(f"{p}: not a number: {exc}") from exc
    if np.any(np.diff(mat[:, 0]) <= 0.0):
        raise InputError(f"{p}: stamps do not increase")
    norms = np.linalg.norm(mat[:, 4:8], axis=1)
    if not np.allclose(norms, 1.0, atol=1e-6):
        raise InputError(f"{p}: quaternion norm {norms[np.argmax(np.abs(norms - 1.0))]:.6f} is not 1")
    return mat


def tum_yaw(mat: np.ndarray) -> np.ndarray:
    """Yaw of each TUM row's quaternion (rad)."""
    qx, qy, qz, qw = mat[:, 4], mat[:, 5], mat[:, 6], mat[:, 7]
    return np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

