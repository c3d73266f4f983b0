"""An overview picture of a simulation run: world, ground truth, odometry and a few scans."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def overview(res: Any, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .worlds import load_map

    full = load_map(res.out_dir / "world_full.yaml")
    walls = load_map(res.out_dir / "gt_walls.yaml")
    img = np.where(walls.grid == 100, 0.0, np.where(full.grid == 100, 0.45, np.where(full.grid == 0, 1.0, 0.8)))
    ox, oy, _ = full.origin
    ext = [ox, ox + full.width * full.resolution, oy, oy + full.height * full.resolution]
    fig, ax = plt.subplots(figsize=(10, 10 * full.height / max(full.width, 1) + 0.8))
    ax.imshow(img, origin="lower", cmap="gray", extent=ext, vmin=0, vmax=1, interpolation="nearest")
    tr, odo = res.trajectory, res.odometry
    ax.plot(tr.pose[:, 0], tr.pose[:, 1], "-", color="tab:green", lw=1.2, label="ground truth")
    ax.plot(odo.pose[:, 0], odo.pose[:, 1], "-", color="tab:red", lw=0.8, label="odometry")
    meta = res.meta
    sp = meta["sensor_params"]
    if meta["sensor"] == "lidar":
        start, inc = -np.pi, 2 * np.pi / sp["beams"]
    else:
        inc = np.radians(sp["fov_deg"]) / sp["columns"]
        start = -np.radians(sp["fov_deg"]) / 2 + 0.5 * inc
    poses = np.loadtxt(res.out_dir / "gt_traj.txt", ndmin=2)[:, 1:]
    for i in np.linspace(0, len(poses) - 1, min(12, len(poses))).astype(int):
        r = res.scans.range_m[i]
        a = poses[i, 2] + start + inc * np.arange(r.size)
        ok = r > 0
        ax.plot(poses[i, 0] + r[ok] * np.cos(a[ok]), poses[i, 1] + r[ok] * np.sin(a[ok]), ".", ms=1.5,
                color="tab:blue")
    ax.set_title(f"{meta['world']} - {meta['sensor']} - seed {meta['seed']}: {meta['duration_s']:.0f} s, "
                 f"{meta['trajectory_length_m']:.0f} m")
    ax.legend(loc="upper right")
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
