"""Trajectory metrics: ATE after a rigid SE(2) fit, and Kümmerle-style relative (relation) errors.

- ATE: the estimate is aligned onto the reference by the closed-form least-squares rotation and
  translation (Umeyama / Kabsch without scale) over the matched positions; the residual distances
  give RMSE, mean, median and max (metres), plus the heading error after alignment (degrees).
- Relations (as Cartographer's compute_relations_metrics): for a pair (i, j) the error is
  e = (est_i^-1 est_j) (ref_i^-1 ref_j)^-1; reported are |t_e| (m) and |angle(e)| (deg), absolute
  and squared, as mean and sample standard deviation. Pair sets: consecutive scans, and for each i
  the first j whose path length along the reference from i reaches 1 m (10 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .carmen import read_carmen
from .errors import InputError
from .evaluation.transform import wrap_angle


@dataclass
class Trajectory:
    """stamps (s, may hold NaN when unknown) and poses (N x 3: x, y, theta)."""

    stamps: np.ndarray
    poses: np.ndarray
    source: str = ""

    def __len__(self) -> int:
        return int(self.poses.shape[0])


def load_trajectory(path: str | Path) -> Trajectory:
    """Reads `stamp x y theta` lines (one per scan, in scan order; `#` comments and blank lines allowed)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from exc
    rows: list[list[float]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        toks = s.split()
        if len(toks) != 4:
            raise InputError(f"{p}:{lineno}: expected `stamp x y theta`, got {len(toks)} fields")
        try:
            vals = [float(t) for t in toks]
        except ValueError as exc:
            raise InputError(f"{p}:{lineno}: not a number: {exc}") from exc
        if not all(math.isfinite(v) for v in vals[1:]):
            raise InputError(f"{p}:{lineno}: pose is not finite")
        rows.append(vals)
    if not rows:
        raise InputError(f"{p}: no pose in the trajectory file")
    a = np.array(rows, dtype=float)
    return Trajectory(stamps=a[:, 0], poses=a[:, 1:4], source=str(p))


def load_reference(path: str | Path) -> Trajectory:
    """The reference poses of a CARMEN log's scans (FLASER x y theta, ROBOTLASER1 robot pose)."""
    log = read_carmen(path)
    return Trajectory(stamps=log.stamps(), poses=log.reference_poses(), source=str(path))


def load_log_odometry(path: str | Path) -> Trajectory:
    """The log's own odometry at each scan (as the C reader pairs it); rows of NaN where none."""
    log = read_carmen(path)
    poses, _ = log.odometry_poses()
    return Trajectory(stamps=log.stamps(), poses=poses, source=f"{path} (odometry)")


def match(est: Trajectory, ref: Trajectory, by: str = "auto", max_dt: float = 0.05
          ) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i_est, i_ref). by="index" needs equal counts; by="stamp" takes, for each estimate,
    the nearest reference stamp within max_dt seconds (each reference used once); "auto" is index
    when the counts agree, else stamp."""
    if by not in ("auto", "index", "stamp"):
        raise InputError(f"unknown matching '{by}' (auto, index or stamp)")
    if by == "index" or (by == "auto" and len(est) == len(ref)):
        if len(est) != len(ref):
            raise InputError(f"cannot match by scan index: the trajectory has {len(est)} poses and the "
                             f"reference {len(ref)} scans (use --match stamp)")
        idx = np.arange(len(est))
        return idx, idx
    rs = ref.stamps
    ok = np.isfinite(rs)
    if not ok.any() or not np.isfinite(est.stamps).any():
        raise InputError(f"cannot match {len(est)} poses to {len(ref)} reference scans: no usable stamps")
    order = np.argsort(np.where(ok, rs, np.inf), kind="stable")
    order = order[: int(ok.sum())]
    sorted_t = rs[order]
    used = np.zeros(len(ref), dtype=bool)
    pairs = []
    for i, t in enumerate(est.stamps):
        if not math.isfinite(t):
            continue
        k = int(np.searchsorted(sorted_t, t))
        best, best_dt = -1, max_dt
        for c in (k - 1, k):
            if 0 <= c < len(sorted_t):
                dt = abs(sorted_t[c] - t)
                if dt <= best_dt and not used[order[c]]:
                    best, best_dt = int(order[c]), dt
        if best >= 0:
            used[best] = True
            pairs.append((i, best))
    if len(pairs) < 2:
        raise InputError(f"only {len(pairs)} of {len(est)} poses match a reference stamp within "
                         f"{max_dt} s (the trajectory has {len(est)} poses, the reference {len(ref)} scans)")
    a = np.array(pairs, dtype=int)
    return a[:, 0], a[:, 1]


def fit_se2(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray]:
    """(theta, t) minimising sum |R(theta) src_i + t - dst_i|^2 over N x 2 point sets (closed form)."""
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 2:
        raise InputError(f"point sets must both be N x 2, got {src.shape} and {dst.shape}")
    if src.shape[0] < 2:
        raise InputError("at least two matched poses are needed for an SE(2) fit")
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - ms, dst - md
    # 2D Kabsch: the optimal angle maximises sum a_i . R^T b_i, i.e. atan2 of the cross and dot sums.
    cross = float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))
    dot = float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]))
    theta = math.atan2(cross, dot)
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    t = md - rot @ ms
    return theta, t


def apply_se2(theta: float, t: np.ndarray, poses: np.ndarray) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    out = poses.copy()
    out[:, 0] = c * poses[:, 0] - s * poses[:, 1] + t[0]
    out[:, 1] = s * poses[:, 0] + c * poses[:, 1] + t[1]
    out[:, 2] = wrap_angle(poses[:, 2] + theta)
    return out


def ate_se2(est: np.ndarray, ref: np.ndarray) -> dict[str, Any]:
    """ATE of matched N x 3 pose arrays (rows of NaN in either are left out). Returns rmse_m, mean_m,
    median_m, max_m, rot_rmse_deg, n, and the fit (theta_rad, tx_m, ty_m) mapping est onto ref."""
    est = np.asarray(est, dtype=float)
    ref = np.asarray(ref, dtype=float)
    if est.shape != ref.shape:
        raise InputError(f"ATE needs equally many poses: {est.shape[0]} estimated, {ref.shape[0]} reference")
    ok = np.isfinite(est).all(axis=1) & np.isfinite(ref).all(axis=1)
    e, r = est[ok], ref[ok]
    theta, t = fit_se2(e[:, :2], r[:, :2])
    aligned = apply_se2(theta, t, e)
    d = np.hypot(aligned[:, 0] - r[:, 0], aligned[:, 1] - r[:, 1])
    dth = wrap_angle(aligned[:, 2] - r[:, 2])
    return {
        "n": int(ok.sum()),
        "rmse_m": float(np.sqrt(np.mean(d**2))),
        "mean_m": float(np.mean(d)),
        "median_m": float(np.median(d)),
        "max_m": float(np.max(d)),
        "rot_rmse_deg": float(np.degrees(np.sqrt(np.mean(dth**2)))),
        "fit": {"theta_rad": theta, "tx_m": float(t[0]), "ty_m": float(t[1])},
    }


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a_k^-1 b_k for rows of K x 3 arrays."""
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[:, 2] - a[:, 2])], axis=1)


def relation_pairs(ref: np.ndarray, spacing_m: float | None) -> np.ndarray:
    """K x 2 index pairs: consecutive (spacing None), or for each i the first j with reference path
    length from i to j >= spacing_m."""
    n = ref.shape[0]
    if spacing_m is None:
        return np.stack([np.arange(n - 1), np.arange(1, n)], axis=1) if n > 1 else np.zeros((0, 2), int)
    step = np.hypot(np.diff(ref[:, 0]), np.diff(ref[:, 1]))
    cum = np.concatenate([[0.0], np.cumsum(step)])
    j = np.searchsorted(cum, cum + spacing_m, side="left")
    i = np.arange(n)
    keep = j < n
    return np.stack([i[keep], j[keep]], axis=1)


def relation_errors(est: np.ndarray, ref: np.ndarray, pairs: np.ndarray) -> dict[str, Any]:
    """Cartographer-style relation metrics over the given pairs."""
    if pairs.shape[0] == 0:
        return {"pairs": 0}
    i, j = pairs[:, 0], pairs[:, 1]
    measured = _relative(est[i], est[j])
    expected = _relative(ref[i], ref[j])
    # e = measured * expected^-1
    inv = np.stack([-np.cos(expected[:, 2]) * expected[:, 0] - np.sin(expected[:, 2]) * expected[:, 1],
                    np.sin(expected[:, 2]) * expected[:, 0] - np.cos(expected[:, 2]) * expected[:, 1],
                    -expected[:, 2]], axis=1)
    c, s = np.cos(measured[:, 2]), np.sin(measured[:, 2])
    ex = measured[:, 0] + c * inv[:, 0] - s * inv[:, 1]
    ey = measured[:, 1] + s * inv[:, 0] + c * inv[:, 1]
    eth = wrap_angle(measured[:, 2] + inv[:, 2])
    trans = np.hypot(ex, ey)
    rot = np.degrees(np.abs(eth))

    def ms(v: np.ndarray) -> dict[str, float]:
        std = float(np.std(v, ddof=1)) if v.size > 1 else 0.0
        return {"mean": float(np.mean(v)), "std": std}

    return {"pairs": int(pairs.shape[0]), "trans_abs_m": ms(trans), "trans_sqr_m2": ms(trans**2),
            "rot_abs_deg": ms(rot), "rot_sqr_deg2": ms(rot**2)}


def evaluate(est: np.ndarray, ref: np.ndarray, spacings_m: tuple[float, ...] = (1.0, 10.0)) -> dict[str, Any]:
    """ATE plus relation errors for consecutive pairs and each spacing, on matched N x 3 arrays."""
    ok = np.isfinite(est).all(axis=1) & np.isfinite(ref).all(axis=1)
    e, r = est[ok], ref[ok]
    out: dict[str, Any] = {"ate": ate_se2(e, r), "relations": {}}
    out["relations"]["consecutive"] = relation_errors(e, r, relation_pairs(r, None))
    for d in spacings_m:
        out["relations"][f"{d:g}m"] = relation_errors(e, r, relation_pairs(r, d))
    return out


def to_base_link(poses: np.ndarray, offset: tuple[float, float, float]) -> np.ndarray:
    """Robot poses from laser poses: laser = base (+) offset, so base = laser (+) offset^-1."""
    ox, oy, oyaw = offset
    theta = poses[:, 2] - oyaw
    c, s = np.cos(theta), np.sin(theta)
    x = poses[:, 0] - (c * ox - s * oy)
    y = poses[:, 1] - (s * ox + c * oy)
    return np.column_stack([x, y, np.arctan2(np.sin(theta), np.cos(theta))])
