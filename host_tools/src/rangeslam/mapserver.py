"""Map files in the ROS map_server convention, read and written in one place.

A map is a YAML (`image`, `resolution` in m/pixel, `origin` [x, y, yaw] of the lower-left pixel,
`negate`, `occupied_thresh`, `free_thresh`, optional `mode`) and an image whose row 0 is the top
(largest y). Images: PGM (P5 binary or P2 ASCII, 8 or 16 bit) natively, others through pillow.
What the pixels mean is the caller's business: evaluation.maps keeps them as an image with
probabilities, sim.worlds turns them into a nav_msgs/OccupancyGrid-style grid.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .errors import InputError

REQUIRED_KEYS = ("image", "resolution", "origin")
MODES = ("trinary", "scale", "raw")


@dataclass(frozen=True)
class MapYaml:
    """A map_server YAML, checked; `image` resolved against the YAML's folder."""

    image: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool = False
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    mode: str = "trinary"
    source: str = ""


IMAGE_SUFFIXES = (".pgm", ".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def read_yaml(path: str | Path) -> MapYaml:
    """Reads and checks a map YAML; every problem is an InputError naming it."""
    p = Path(path)
    if p.suffix.lower() in IMAGE_SUFFIXES:
        # the picture alone has no resolution or origin: take the YAML beside it, as map_server pairs them
        beside = p.with_suffix(".yaml")
        if not beside.is_file():
            raise InputError(f"{p} is the map's picture; give its map_server YAML (resolution, origin): "
                             f"no {beside.name} beside it")
        p = beside
    if not p.is_file():
        raise InputError(f"map file not found: {p} does not exist")
    try:
        meta = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(meta, dict):
        raise InputError(f"{p}: expected a mapping with keys {', '.join(REQUIRED_KEYS)}")
    missing = [k for k in REQUIRED_KEYS if k not in meta]
    if missing:
        raise InputError(f"{p}: missing key(s) {', '.join(missing)} (a map_server YAML needs "
                         f"{', '.join(REQUIRED_KEYS)})")
    try:
        resolution = float(meta["resolution"])
        origin = [float(v) for v in meta["origin"]]
        occ = float(meta.get("occupied_thresh", 0.65))
        free = float(meta.get("free_thresh", 0.196))
        negate = bool(int(meta.get("negate", 0)))
    except (TypeError, ValueError):
        raise InputError(f"{p}: resolution, origin, negate and thresholds must be numbers") from None
    if not (resolution > 0.0 and math.isfinite(resolution)):
        raise InputError(f"{p}: resolution must be positive, got {meta['resolution']}")
    if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
        raise InputError(f"{p}: origin must be [x, y, yaw], got {meta['origin']}")
    if not 0.0 <= free <= occ <= 1.0:
        raise InputError(f"{p}: need 0 <= free_thresh <= occupied_thresh <= 1")
    mode = str(meta.get("mode", "trinary"))
    if mode not in MODES:
        raise InputError(f"{p}: unknown mode '{mode}' ({', '.join(MODES)})")
    image = Path(str(meta["image"]))
    return MapYaml(image if image.is_absolute() else p.parent / image, resolution,
                   (origin[0], origin[1], origin[2]), negate, occ, free, mode, str(p))


_PGM_TOKEN = re.compile(rb"(?:\s|#[^\n\r]*[\n\r])*([^\s#]+)")


def read_pgm(path: str | Path) -> tuple[np.ndarray, int]:
    """A PGM's raw values (uint8, or uint16 when maxval > 255; rows top to bottom) and its maxval."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"map image not found: {p} does not exist")
    data = p.read_bytes()
    magic = data[:2]
    fields: list[bytes] = []
    pos = 2
    for _ in range(3):
        m = _PGM_TOKEN.match(data, pos)
        if not m:
            raise InputError(f"{p}: truncated PGM header")
        fields.append(m.group(1))
        pos = m.end()
    try:
        width, height, maxval = (int(f) for f in fields)
    except ValueError:
        raise InputError(f"{p}: malformed PGM header {fields}") from None
    if magic not in (b"P5", b"P2") or width <= 0 or height <= 0 or not 0 < maxval < 65536:
        raise InputError(f"{p}: not a PGM image (magic {magic!r}, {width}x{height}, max {maxval})")
    dtype = np.dtype(np.uint16) if maxval > 255 else np.dtype(np.uint8)
    if magic == b"P2":
        values = np.array(data[pos:].split(), dtype=np.int64)
        if values.size < width * height:
            raise InputError(f"{p}: truncated PGM raster ({values.size} of {width * height} values)")
        return values[: width * height].reshape(height, width).astype(dtype), maxval
    pos += 1  # the single whitespace byte after maxval
    wire = np.dtype(">u2") if maxval > 255 else dtype
    need = width * height * wire.itemsize
    if len(data) - pos < need:
        raise InputError(f"{p}: truncated PGM raster ({len(data) - pos} of {need} bytes)")
    img = np.frombuffer(data, dtype=wire, count=width * height, offset=pos).reshape(height, width)
    return np.ascontiguousarray(img, dtype=dtype), maxval


def read_image(path: str | Path) -> tuple[np.ndarray, int]:
    """A map image's grey values (rows top to bottom) and their full-scale value: PGM natively,
    other formats through pillow (colour averaged over R, G, B as map_server does)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"map image not found: {p} does not exist")
    if p.read_bytes()[:2] in (b"P5", b"P2"):
        return read_pgm(p)
    try:
        from PIL import Image
    except ImportError as exc:  # pragma: no cover - pillow comes with matplotlib
        raise InputError(f"{p}: reading non-PGM images needs pillow") from exc
    try:
        with Image.open(p) as im:
            if im.mode in ("RGB", "RGBA", "P", "LA", "PA", "CMYK"):
                rgb = np.asarray(im.convert("RGB"), dtype=np.float64)
                return np.rint(rgb.mean(axis=2)).astype(np.uint8), 255
            arr = np.asarray(im)
    except OSError as exc:
        raise InputError(f"{p}: cannot read map image: {exc}") from None
    if arr.ndim != 2:
        raise InputError(f"{p}: expected a single-channel image")
    if arr.dtype == np.uint8:
        return arr, 255
    return np.clip(arr, 0, 65535).astype(np.uint16), 65535


def write_pgm(path: str | Path, pixels: np.ndarray, comment: str | None = None) -> Path:
    """Writes pixels (uint8, or uint16 as 16-bit) as a binary P5 PGM; parents are created."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    img = np.asarray(pixels)
    wide = img.dtype == np.uint16
    raster = img.astype(">u2").tobytes() if wide else img.astype(np.uint8).tobytes()
    note = f"# {comment}\n" if comment else ""
    p.write_bytes(f"P5\n{note}{img.shape[1]} {img.shape[0]}\n{65535 if wide else 255}\n".encode() + raster)
    return p


def write_yaml(path: str | Path, image: str, resolution: float, origin: tuple[float, float, float],
               negate: bool = False, occupied_thresh: float = 0.65, free_thresh: float = 0.196) -> Path:
    """Writes a map YAML as map_saver does (six decimals) unless a value needs more digits to read
    back as written."""

    def num(v: float) -> str:
        short = f"{float(v):.6f}"
        return short if float(short) == float(v) else repr(float(v))

    p = Path(path)
    p.write_text(f"image: {image}\nresolution: {num(resolution)}\n"
                 f"origin: [{', '.join(num(v) for v in origin)}]\nnegate: {int(negate)}\n"
                 f"occupied_thresh: {num(occupied_thresh)}\nfree_thresh: {num(free_thresh)}\n", encoding="utf-8")
    return p
