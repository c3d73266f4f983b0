"""Overlay picture: ground truth in red, the aligned SLAM map in blue."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_overlay(path: str | Path, gt_points: np.ndarray, map_points: np.ndarray, title: str,
                  dpi: int = 150) -> Path:
    """Writes a PNG; both point sets in ground-truth coordinates (metres)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lo = np.minimum(gt_points.min(axis=0), map_points.min(axis=0))
    hi = np.maximum(gt_points.max(axis=0), map_points.max(axis=0))
    span = np.maximum(hi - lo, 1.0)
    scale = 10.0 / float(span.max())
    fig, ax = plt.subplots(figsize=(max(3.0, span[0] * scale + 1.0), max(3.0, span[1] * scale + 1.0)))
    marker = float(np.clip(300.0 / max(gt_points.shape[0], 1) ** 0.5, 0.2, 4.0))
    ax.scatter(gt_points[:, 0], gt_points[:, 1], s=marker, c="#d62728", marker="s", linewidths=0,
               label="ground truth")
    ax.scatter(map_points[:, 0], map_points[:, 1], s=marker, c="#1f77b4", marker="s", linewidths=0,
               label="SLAM map (aligned)", alpha=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper right", fontsize=7, markerscale=max(1.0, 4.0 / marker))
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
