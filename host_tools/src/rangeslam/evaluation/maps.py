"""Occupancy maps in the ROS map_server convention (YAML + PGM/PNG image).

The YAML gives `image`, `resolution` (m/pixel), `origin` [x, y, yaw] (pose of the lower-left pixel),
`negate`, `occupied_thresh`, `free_thresh`. Image row 0 is the top (largest y). A pixel's occupancy
probability is (255 - value) / 255, or value / 255 when negate is set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ..errors import InputError

REQUIRED_KEYS = ("image", "resolution", "origin")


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


def _read_pgm(path: Path) -> np.ndarray:
    data = path.read_bytes()
    tokens: list[bytes] = []
    pos = 0
    # Header: magic, width, height, maxval, with '#' comments anywhere before the raster.
    while len(tokens) < 4:
        while pos < len(data) and data[pos : pos + 1].isspace():
            pos += 1
        if pos < len(data) and data[pos : pos + 1] == b"#":
            while pos < len(data) and data[pos : pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos : pos + 1].isspace() and data[pos : pos + 1] != b"#":
            pos += 1
        if start == pos:
            raise InputError(f"{path}: truncated PGM header")
        tokens.append(data[start:pos])
    magic = tokens[0]
    try:
        width, height, maxval = (int(t) for t in tokens[1:4])
    except ValueError:
        raise InputError(f"{path}: malformed PGM header") from None
    if magic not in (b"P5", b"P2") or width <= 0 or height <= 0 or not 0 < maxval < 65536:
        raise InputError(f"{path}: not a PGM image (magic {magic!r}, {width}x{height}, max {maxval})")
    if magic == b"P2":
        values = np.array(data[pos:].split(), dtype=np.int64)
        if values.size < width * height:
            raise InputError(f"{path}: truncated PGM raster")
        img = values[: width * height].reshape(height, width)
    else:
        pos += 1  # the single whitespace after maxval
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        need = width * height * dtype.itemsize
        if len(data) - pos < need:
            raise InputError(f"{path}: truncated PGM raster ({len(data) - pos} of {need} bytes)")
        img = np.frombuffer(data, dtype=dtype, count=width * height, offset=pos).reshape(height, width)
    # Scale to the full 8/16-bit range so that probabilities do not depend on maxval.
    if maxval not in (255, 65535):
        top = 255 if maxval < 256 else 65535
        img = np.rint(img.astype(np.float64) * (top / maxval))
        return img.astype(np.uint8 if top == 255 else np.uint16)
    return np.ascontiguousarray(img, dtype=np.uint8 if maxval == 255 else np.uint16)


def _read_image(path: Path) -> np.ndarray:
    if not path.exists():
        raise InputError(f"map image {path} does not exist")
    if path.suffix.lower() in (".pgm", ".pnm"):
        return _read_pgm(path)
    try:
        from PIL import Image
    except ImportError as exc:  # pragma: no cover - pillow comes with matplotlib
        raise InputError(f"{path}: reading non-PGM images needs pillow") from exc
    try:
        with Image.open(path) as im:
            if im.mode in ("RGB", "RGBA", "P", "LA"):
                im = im.convert("L")  # map_server averages colour channels too
            arr = np.array(im)
    except OSError as exc:
        raise InputError(f"{path}: cannot read image: {exc}") from None
    if arr.ndim != 2:
        raise InputError(f"{path}: expected a single-channel image")
    return arr.astype(np.uint16) if arr.dtype != np.uint8 else arr


def load_map(yaml_path: str | Path) -> OccupancyMap:
    """Loads a map_server YAML and its image; raises InputError naming what is wrong."""
    yaml_path = Path(yaml_path)
    if not yaml_path.exists():
        raise InputError(f"map YAML {yaml_path} does not exist")
    try:
        meta = yaml.safe_load(yaml_path.read_text())
    except yaml.YAMLError as exc:
        raise InputError(f"{yaml_path}: not valid YAML: {exc}") from None
    if not isinstance(meta, dict):
        raise InputError(f"{yaml_path}: expected a mapping with keys {', '.join(REQUIRED_KEYS)}")
    missing = [k for k in REQUIRED_KEYS if k not in meta]
    if missing:
        raise InputError(f"{yaml_path}: missing key(s) {', '.join(missing)}")
    try:
        resolution = float(meta["resolution"])
        origin = [float(v) for v in meta["origin"]]
        occ = float(meta.get("occupied_thresh", 0.65))
        free = float(meta.get("free_thresh", 0.196))
        negate = bool(int(meta.get("negate", 0)))
    except (TypeError, ValueError):
        raise InputError(f"{yaml_path}: resolution, origin, thresholds must be numbers") from None
    if not (resolution > 0.0 and math.isfinite(resolution)):
        raise InputError(f"{yaml_path}: resolution must be positive, got {meta['resolution']}")
    if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
        raise InputError(f"{yaml_path}: origin must be [x, y, yaw]")
    if not 0.0 <= free <= occ <= 1.0:
        raise InputError(f"{yaml_path}: need 0 <= free_thresh <= occupied_thresh <= 1")
    image_path = Path(str(meta["image"]))
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    image = _read_image(image_path)
    return OccupancyMap(image=image, resolution_m=resolution, origin=(origin[0], origin[1], origin[2]),
                        occupied_thresh=occ, free_thresh=free, negate=negate, source=str(yaml_path))


def save_map(occ_map: OccupancyMap, pgm_path: str | Path) -> Path:
    """Writes MAP.pgm (P5) and MAP.yaml beside it; returns the YAML path."""
    pgm_path = Path(pgm_path)
    pgm_path.parent.mkdir(parents=True, exist_ok=True)
    img = np.asarray(occ_map.image)
    maxval = 65535 if img.dtype == np.uint16 else 255
    raster = img.astype(">u2").tobytes() if maxval == 65535 else img.astype(np.uint8).tobytes()
    pgm_path.write_bytes(f"P5\n{img.shape[1]} {img.shape[0]}\n{maxval}\n".encode() + raster)
    yaml_path = pgm_path.with_suffix(".yaml")
    meta = {
        "image": pgm_path.name,
        "resolution": float(occ_map.resolution_m),
        "origin": [float(v) for v in occ_map.origin],
        "negate": int(occ_map.negate),
        "occupied_thresh": float(occ_map.occupied_thresh),
        "free_thresh": float(occ_map.free_thresh),
    }
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False))
    return yaml_path


def from_grid(grid: np.ndarray, resolution_m: float, origin: tuple[float, float, float]) -> OccupancyMap:
    """An OccupancyMap from a nav_msgs/OccupancyGrid-style int8 grid (row 0 = lowest y; 100 occupied,
    0 free, -1 unknown, 1..99 probabilities in percent), e.g. rangeslam.sim.worlds.OccupancyMap."""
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
