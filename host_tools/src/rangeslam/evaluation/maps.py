"""Occupancy maps in the ROS map_server convention (YAML + PGM/PNG image), as images for evaluation;
the files are read and written by rangeslam.mapserver.

The YAML gives `image`, `resolution` (m/pixel), `origin` [x, y, yaw] (pose of the lower-left pixel),
`negate`, `occupied_thresh`, `free_thresh`. Image row 0 is the top (largest y). A pixel's occupancy
probability is (255 - value) / 255, or value / 255 when negate is set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import mapserver
from ..errors import InputError


@dataclass
class OccupancyMap:
    """A loaded map: the raw image plus the YAML metadata."""

    image: np.ndarray  # uint8 or uint16, shape (height, width), row 0 = top
    resolution_m: float
    origin: tuple[float, float, float]  # x_m, y_m, yaw_rad of the lower-left pixel's corner
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    negate: bool = False
    source: str = ""

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])

    def probability(self) -> np.ndarray:
        """Occupancy probability per pixel, float32 in [0, 1]."""
        top = 65535.0 if self.image.dtype == np.uint16 else 255.0
        p = self.image.astype(np.float32) / top
        return p if self.negate else 1.0 - p

    def occupied(self, occupied_thresh: float | None = None) -> np.ndarray:
        """Boolean mask of occupied pixels (probability > threshold, as map_server)."""
        thresh = self.occupied_thresh if occupied_thresh is None else occupied_thresh
        return self.probability() > thresh

    def free(self) -> np.ndarray:
        """Boolean mask of free pixels (probability < free_thresh)."""
        return self.probability() < self.free_thresh

    def cell_centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """World coordinates (N x 2, metres) of the centres of the given pixels, origin yaw applied."""
        lx = (cols.astype(np.float64) + 0.5) * self.resolution_m
        ly = (self.height - 1 - rows.astype(np.float64) + 0.5) * self.resolution_m
        ox, oy, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        return np.column_stack((ox + c * lx - s * ly, oy + s * lx + c * ly))


def _full_scale(img: np.ndarray, maxval: int) -> np.ndarray:
    """Values scaled to the full 8/16-bit range, so that probabilities do not depend on maxval."""
    if maxval in (255, 65535):
        return img
    top = 255 if maxval < 256 else 65535
    return np.rint(img.astype(np.float64) * (top / maxval)).astype(np.uint8 if top == 255 else np.uint16)


def load_map(yaml_path: str | Path) -> OccupancyMap:
    """Loads a map_server YAML and its image; raises InputError naming what is wrong."""
    meta = mapserver.read_yaml(yaml_path)
    image = _full_scale(*mapserver.read_image(meta.image))
    return OccupancyMap(image=image, resolution_m=meta.resolution, origin=meta.origin,
                        occupied_thresh=meta.occupied_thresh, free_thresh=meta.free_thresh, negate=meta.negate,
                        source=meta.source)


def save_map(occ_map: OccupancyMap, pgm_path: str | Path) -> Path:
    """Writes MAP.pgm (P5) and MAP.yaml beside it; returns the YAML path."""
    pgm_path = mapserver.write_pgm(pgm_path, np.asarray(occ_map.image))
    return mapserver.write_yaml(pgm_path.with_suffix(".yaml"), pgm_path.name, occ_map.resolution_m,
                                occ_map.origin, occ_map.negate, occ_map.occupied_thresh, occ_map.free_thresh)


def from_grid(grid: np.ndarray, resolution_m: float, origin: tuple[float, float, float]) -> OccupancyMap:
    """An OccupancyMap from a nav_msgs/OccupancyGrid-style int8 grid (row 0 = lowest y; 100 occupied,
    0 free, -1 unknown, 1..99 probabilities in percent), e.g. rangeslam.sim.worlds.OccupancyGrid."""
    g = np.flipud(np.asarray(grid)).astype(np.int16)
    img = np.where(g < 0, 205, np.rint(255.0 * (1.0 - np.clip(g, 0, 100) / 100.0))).astype(np.uint8)
    return OccupancyMap(image=img, resolution_m=float(resolution_m),
                        origin=(float(origin[0]), float(origin[1]), float(origin[2])))


def as_occupancy_map(m: object) -> OccupancyMap:
    """Accepts our OccupancyMap or any object with `grid`, `resolution`, `origin` (the simulator's)."""
    if isinstance(m, OccupancyMap):
        return m
    if all(hasattr(m, k) for k in ("grid", "resolution", "origin")):
        return from_grid(m.grid, m.resolution, m.origin)  # type: ignore[attr-defined]
    raise InputError(f"not a map: {type(m).__name__}")
