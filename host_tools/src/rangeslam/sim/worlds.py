"""The simulator's world: an occupancy grid with nav_msgs/OccupancyGrid semantics, read and written
as ROS map_server files through rangeslam.mapserver (the one reader and writer of that format).

Two in-memory forms serve two jobs: this int8 grid (row 0 at the lowest y, 100 / 0 / -1) is what
the ray caster, the planner and the floor-plan generator index; rangeslam.evaluation.OccupancyMap
keeps a map's raw image and its thresholds, as evaluation must score exactly what a SLAM map file
says. Both come from and go to the same files.

Conventions (map_server): image pixel 0 = occupied, 254 = free, 205 = unknown when saved;
`origin` = (x, y, yaw) of the lower-left pixel; image row 0 is the top (largest y).

In memory, `OccupancyGrid.grid` follows nav_msgs/OccupancyGrid instead: int8, row 0 = the lowest y,
values 100 = occupied, 0 = free, -1 = unknown (0..100 in between only for `mode: scale` maps).
Cell (row i, col j) covers x in origin_x + [j, j+1) * resolution and y in origin_y + [i, i+1) * resolution
(before the origin yaw, which is almost always 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import mapserver
from ..errors import InputError

OCCUPIED = 100
FREE = 0
UNKNOWN = -1

PGM_OCCUPIED = 0
PGM_FREE = 254
PGM_UNKNOWN = 205


@dataclass
class OccupancyGrid:
    """A 2D occupancy grid: `grid` int8 (H, W), row 0 = lowest y; `origin` = (x, y, yaw) of cell (0, 0)."""

    grid: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        grid = np.asarray(self.grid)
        if grid.ndim != 2 or grid.size == 0:
            raise InputError(f"occupancy grid must be a non-empty 2D array, got shape {grid.shape}")
        self.grid = grid.astype(np.int8, copy=False)
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise InputError(f"map resolution must be a positive number, got {self.resolution}")
        if len(self.origin) == 2:
            self.origin = (float(self.origin[0]), float(self.origin[1]), 0.0)
        if len(self.origin) != 3:
            raise InputError(f"map origin must be [x, y, yaw], got {self.origin}")
        self.origin = (float(self.origin[0]), float(self.origin[1]), float(self.origin[2]))

    @property
    def height(self) -> int:
        return int(self.grid.shape[0])

    @property
    def width(self) -> int:
        return int(self.grid.shape[1])

    @property
    def extent_m(self) -> tuple[float, float]:
        """(width, height) of the map in metres."""
        return self.width * self.resolution, self.height * self.resolution

    def occupied_mask(self, thresh: int = 65) -> np.ndarray:
        """Cells at or above `thresh` (0..100); trinary maps are exactly the 100 cells."""
        return self.grid >= thresh

    def free_mask(self, thresh: int = 20) -> np.ndarray:
        """Known cells below `thresh` (0..100)."""
        return (self.grid >= 0) & (self.grid < thresh)

    def unknown_mask(self) -> np.ndarray:
        return self.grid < 0

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """Continuous (col, row) coordinates in cells of world points (N, 2); floor() gives the index."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        ox, oy, yaw = self.origin
        dx, dy = xy[:, 0] - ox, xy[:, 1] - oy
        c, s = math.cos(yaw), math.sin(yaw)
        return np.stack([(c * dx + s * dy), (-s * dx + c * dy)], axis=1) / self.resolution

    def cell_to_world(self, colrow: np.ndarray) -> np.ndarray:
        """World coordinates of continuous cell coordinates (N, 2) = (col, row); cell centres are +0.5."""
        cr = np.asarray(colrow, dtype=np.float64).reshape(-1, 2) * self.resolution
        ox, oy, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        return np.stack([ox + c * cr[:, 0] - s * cr[:, 1], oy + s * cr[:, 0] + c * cr[:, 1]], axis=1)

    def occupied_points(self, thresh: int = 65) -> np.ndarray:
        """World coordinates (N, 2) of the centres of the occupied cells."""
        rows, cols = np.nonzero(self.occupied_mask(thresh))
        return self.cell_to_world(np.stack([cols + 0.5, rows + 0.5], axis=1))

    def copy(self) -> OccupancyGrid:
        return OccupancyGrid(self.grid.copy(), self.resolution, self.origin)


# --- reading and writing (the files are rangeslam.mapserver's) -----------------------------------

def load_map(yaml_path: str | Path) -> OccupancyGrid:
    """Reads a map_server YAML and its image (PGM P2/P5, or PNG); raises InputError with the reason."""
    meta = mapserver.read_yaml(yaml_path)
    pixels = read_image(meta.image)
    grid = _pixels_to_grid(pixels, int(meta.negate), meta.occupied_thresh, meta.free_thresh, meta.mode)
    return OccupancyGrid(np.flipud(grid).copy(), meta.resolution, meta.origin)


def _pixels_to_grid(pixels: np.ndarray, negate: int, occ_th: float, free_th: float, mode: str) -> np.ndarray:
    """map_server's interpretation of pixel values (image row order kept)."""
    if mode == "raw":
        return np.clip(pixels.astype(np.int16), -1, 100).astype(np.int8)
    value = pixels.astype(np.float64)
    p = value / 255.0 if negate else (255.0 - value) / 255.0
    grid = np.full(pixels.shape, UNKNOWN, dtype=np.int8)
    grid[p > occ_th] = OCCUPIED
    grid[p < free_th] = FREE
    if mode == "scale":
        between = (p >= free_th) & (p <= occ_th)
        grid[between] = np.rint(99.0 * (p[between] - free_th) / max(occ_th - free_th, 1e-9)).astype(np.int8)
    return grid


def read_image(path: Path) -> np.ndarray:
    """Greyscale image as uint8 (rows top to bottom), 16-bit and odd maxvals scaled to 0..255."""
    img, top = mapserver.read_image(path)
    if top != 255:
        img = np.rint(img.astype(np.float64) * (255.0 / top))
    return img.astype(np.uint8)


# --- writing ---------------------------------------------------------------------------------------

def map_to_pixels(m: OccupancyGrid, occupied_thresh: float = 0.65, free_thresh: float = 0.196) -> np.ndarray:
    """map_saver's trinary pixels (0 / 254 / 205), image row order (row 0 = top)."""
    g = m.grid
    pixels = np.full(g.shape, PGM_UNKNOWN, dtype=np.uint8)
    known = g >= 0
    pixels[known & (g >= occupied_thresh * 100.0)] = PGM_OCCUPIED
    pixels[known & (g <= free_thresh * 100.0)] = PGM_FREE
    return np.flipud(pixels)


def save_map(m: OccupancyGrid, path: str | Path, *, comment: str = "rangeslam") -> Path:
    """Writes `<stem>.pgm` (P5) and `<stem>.yaml` for a path ending in .pgm, .yaml or nothing.

    The output is byte-for-byte deterministic. Returns the YAML path."""
    path = Path(path)
    stem = path.with_suffix("") if path.suffix in (".pgm", ".yaml", ".yml") else path
    pgm_path = stem.with_name(stem.name + ".pgm")
    yaml_path = stem.with_name(stem.name + ".yaml")
    mapserver.write_pgm(pgm_path, map_to_pixels(m), comment=f"{comment} {m.resolution:.6f} m/pix")
    return mapserver.write_yaml(yaml_path, pgm_path.name, m.resolution, m.origin)
