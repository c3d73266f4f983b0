"""A stand-in for an external SLAM system, for tune-profile's command runner tests.

    box_slam.py CONFIG WORLD MAP_BASE [--traj TRAJ]

CONFIG is a Lua-style file of `name = value` lines (as --render-template writes it); WORLD is a JSON
"log" holding the walls of a room ({"walls": [[x0, y0, x1, y1], ...]}). The "map" it writes
(MAP_BASE.pgm + MAP_BASE.yaml, map_server format) is the room distorted by the configuration:
x' = map_scale * x + tan(skew_deg) * y, y' = map_scale * y. map_scale = 1 and skew_deg = 0 give the
undistorted room. iterations above 18 "diverge" (exit 3), like a SLAM run that fails.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

RESOLUTION_M = 0.05
MARGIN_M = 0.5


def read_config(path: Path) -> dict[str, float]:
    out: dict[str, float] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\s*([A-Za-z_]\w*)\s*=\s*([-+0-9.eE]+)\s*,?\s*(--.*)?$", line)
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


def draw(walls: list[list[float]], scale: float = 1.0, skew_deg: float = 0.0) -> tuple[np.ndarray, float, float]:
    """Rasterises the transformed walls: (cells top row first, 0 occupied / 254 free, origin x, y)."""
    shear = math.tan(math.radians(skew_deg))
    segs = [((scale * x0 + shear * y0, scale * y0), (scale * x1 + shear * y1, scale * y1))
            for x0, y0, x1, y1 in walls]
    xs = [p[0] for s in segs for p in s]
    ys = [p[1] for s in segs for p in s]
    ox, oy = min(xs) - MARGIN_M, min(ys) - MARGIN_M
    w = math.ceil((max(xs) + MARGIN_M - ox) / RESOLUTION_M)
    h = math.ceil((max(ys) + MARGIN_M - oy) / RESOLUTION_M)
    cells = np.full((h, w), 254, np.uint8)
    for (ax, ay), (bx, by) in segs:
        n = max(2, int(math.hypot(bx - ax, by - ay) / (0.25 * RESOLUTION_M)))
        t = np.linspace(0.0, 1.0, n)
        cx = ((ax + t * (bx - ax) - ox) / RESOLUTION_M).astype(int)
        cy = ((ay + t * (by - ay) - oy) / RESOLUTION_M).astype(int)
        cells[h - 1 - cy, cx] = 0
    return cells, ox, oy


def save(cells: np.ndarray, ox: float, oy: float, base: Path) -> None:
    h, w = cells.shape
    base.with_suffix(".pgm").write_bytes(f"P5\n{w} {h}\n255\n".encode() + cells.tobytes())
    base.with_suffix(".yaml").write_text(
        f"image: {base.name}.pgm\nresolution: {RESOLUTION_M}\norigin: [{ox}, {oy}, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("config", type=Path)
    ap.add_argument("world", type=Path)
    ap.add_argument("map_base", type=Path)
    ap.add_argument("--traj", type=Path)
    a = ap.parse_args(argv)
    cfg = read_config(a.config)
    for key in ("map_scale", "skew_deg", "iterations"):
        if key not in cfg:
            print(f"box_slam: {a.config}: no {key}", file=sys.stderr)
            return 2
    if cfg["iterations"] > 18:
        print("box_slam: optimisation diverged", file=sys.stderr)
        return 3
    walls = json.loads(a.world.read_text(encoding="utf-8"))["walls"]
    save(*draw(walls, cfg["map_scale"], cfg["skew_deg"]), a.map_base)
    if a.traj:
        a.traj.write_text("0.0 0.0 0.0 0.0\n", encoding="utf-8")
    print(f"box_slam: map {a.map_base}.yaml")
    return 0


if __name__ == "__main__":
    sys.exit(main())
