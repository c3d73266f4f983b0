"""Procedural floor plans and controlled map degradations, for tests and the alignment benchmark.

Maps are made from wall sample points: a ground truth is rendered from the samples as they are; a
"SLAM map" is rendered from degraded samples moved into another frame by a known rigid transform."""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial import cKDTree

from .maps import OccupancyMap
from .transform import Transform2D, rigid_fit

OCCUPIED, FREE = 0, 254
Segment = tuple[tuple[float, float], tuple[float, float]]


def floor_plan(rng: np.random.Generator, width_m: float = 12.0, height_m: float = 8.0) -> list[Segment]:
    """An outer box, a corridor along x, rooms of random widths on both sides with door gaps, and a
    stub wall; random enough that no rotation maps the plan onto itself."""
    w, h = width_m, height_m
    y1, y2 = 0.4 * h, 0.4 * h + 1.6
    segs: list[Segment] = [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]

    def side(y_wall: float, y_far: float) -> None:
        xs = [0.0]
        while w - xs[-1] > 6.5:  # rooms of 2.5 to 6.5 m
            xs.append(xs[-1] + float(rng.uniform(2.5, 4.0)))
        xs.append(w)
        for x in xs[1:-1]:
            segs.append(((x, y_wall), (x, y_far)))
        for a, b in itertools.pairwise(xs):
            door = float(rng.uniform(a + 0.4, b - 1.3))
            segs.append(((a, y_wall), (door, y_wall)))
            segs.append(((door + 0.9, y_wall), (b, y_wall)))

    side(y1, 0.0)
    side(y2, h)
    sx = float(rng.uniform(1.0, w - 3.0))
    segs.append(((sx, h - 0.8), (sx + 1.5, h - 0.8)))
    segs.append(((sx + 1.5, h - 0.8), (sx + 1.5, h - 1.6)))
    return segs


def sample_segments(segments: list[Segment], spacing_m: float) -> np.ndarray:
    pts = []
    for (ax, ay), (bx, by) in segments:
        n = max(1, math.ceil(math.hypot(bx - ax, by - ay) / spacing_m))
        t = np.linspace(0.0, 1.0, n + 1)
        pts.append(np.column_stack((ax + t * (bx - ax), ay + t * (by - ay))))
    return np.concatenate(pts)


def map_points(occ_map: OccupancyMap, supersample: int = 2, mask: np.ndarray | None = None) -> np.ndarray:
    """Occupied cells (or the cells of `mask`) of a raster map as sample points, supersample^2 per
    cell, so that a rotated re-rendering leaves no holes."""
    rows, cols = np.nonzero(occ_map.occupied() if mask is None else mask)
    offs = (np.arange(supersample) + 0.5) / supersample - 0.5
    pts = []
    for dr in offs:
        for dc in offs:
            pts.append(occ_map.cell_centres(rows + dr, cols + dc))
    return np.concatenate(pts)


def render(points: np.ndarray, resolution_m: float, margin_m: float = 1.0) -> OccupancyMap:
    """Rasterises sample points onto cells centred on multiples of the resolution, so walls at such
    coordinates are not shifted by half a cell, and the same points always give the same cells."""
    lo = (np.floor(points.min(axis=0) / resolution_m) - 0.5) * resolution_m - margin_m
    ij = np.floor((points - lo) / resolution_m + 1e-9).astype(np.int64)
    width = int(ij[:, 0].max()) + math.ceil(margin_m / resolution_m) + 1
    height = int(ij[:, 1].max()) + math.ceil(margin_m / resolution_m) + 1
    img = np.full((height, width), FREE, dtype=np.uint8)
    img[height - 1 - ij[:, 1], ij[:, 0]] = OCCUPIED
    return OccupancyMap(image=img, resolution_m=resolution_m, origin=(float(lo[0]), float(lo[1]), 0.0))


def add_noise(points: np.ndarray, sigma_m: float, rng: np.random.Generator) -> np.ndarray:
    return points + rng.normal(0.0, sigma_m, points.shape)


def drop_walls(points: np.ndarray, fraction: float, rng: np.random.Generator, tile_m: float = 1.0
               ) -> np.ndarray:
    """Removes whole tile_m tiles of wall (in random order) until `fraction` of the points are gone."""
    offset = rng.uniform(0.0, tile_m, 2)
    keys = np.floor((points + offset) / tile_m).astype(np.int64)
    _, tile, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    tile = tile.ravel()
    drop = np.zeros(counts.size, dtype=bool)
    removed, target = 0, fraction * points.shape[0]
    for t in rng.permutation(counts.size):
        if removed >= target:
            break
        drop[t] = True
        removed += counts[t]
    return points[~drop[tile]]


def add_furniture(points: np.ndarray, rng: np.random.Generator, count: int, spacing_m: float,
                  clearance_m: float = 0.5) -> np.ndarray:
    """Adds up to `count` furniture pieces (see furniture_pieces) to the wall samples."""
    pieces = furniture_pieces(points, rng, count, spacing_m, clearance_m)
    return np.concatenate([points, *pieces]) if pieces else points


def furniture_pieces(points: np.ndarray, rng: np.random.Generator, count: int, spacing_m: float,
                     clearance_m: float = 0.5) -> list[np.ndarray]:
    """Up to `count` rectangle outlines and discs (0.3-1.0 m), at least clearance_m from the walls and
    from each other."""
    tree = cKDTree(points)
    lo, hi = points.min(axis=0), points.max(axis=0)
    pieces = []
    for _ in range(200 * count):
        if len(pieces) == count:
            break
        c = rng.uniform(lo + 1.0, hi - 1.0)
        a, b = rng.uniform(0.3, 1.0, 2)
        if rng.random() < 0.5:
            th = rng.uniform(0, math.pi)
            rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
            box = [(-a / 2, -b / 2), (a / 2, -b / 2), (a / 2, b / 2), (-a / 2, b / 2)]
            segs = [(box[i], box[(i + 1) % 4]) for i in range(4)]
            piece = sample_segments(segs, spacing_m) @ rot.T + c
        else:
            n = max(8, int(math.pi * a / spacing_m))
            t = np.linspace(0, 2 * math.pi, n, endpoint=False)
            piece = c + 0.5 * a * np.column_stack((np.cos(t), np.sin(t)))
        if tree.query(piece, k=1)[0].min() >= clearance_m and all(
                cKDTree(p).query(piece, k=1)[0].min() >= clearance_m for p in pieces):
            pieces.append(piece)
    return pieces


def bend(points: np.ndarray, angle_deg: float) -> np.ndarray:
    """A bend in the middle: the half beyond the median x turns by angle_deg about the middle point;
    then the whole set is moved back by its least-squares rigid motion, so that the bend adds no net
    rotation or offset and the true alignment stays the unbent one."""
    pivot = np.median(points, axis=0)
    out = points.copy()
    sel = points[:, 0] >= pivot[0]
    th = math.radians(angle_deg)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    out[sel] = (points[sel] - pivot) @ rot.T + pivot
    return rigid_fit(out, points).apply(out)


def random_transform(rng: np.random.Generator, max_offset_m: float = 10.0) -> Transform2D:
    """Any rotation, offsets up to +-max_offset_m."""
    x, y = rng.uniform(-max_offset_m, max_offset_m, 2)
    return Transform2D(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))


def render_in_map_frame(gt_points: np.ndarray, truth: Transform2D, resolution_m: float) -> OccupancyMap:
    """Renders ground-truth-frame samples in the SLAM map frame, the frame that `truth` maps onto the
    ground truth."""
    return render(truth.inverse().apply(gt_points), resolution_m)


def degrade(points: np.ndarray, rng: np.random.Generator, *, noise_m: float = 0.0,
            missing_fraction: float = 0.0, furniture: int = 0, bend_deg: float = 0.0,
            spacing_m: float = 0.025) -> np.ndarray:
    """The degradations in a fixed order: missing walls, furniture, bend, noise."""
    if missing_fraction > 0:
        points = drop_walls(points, missing_fraction, rng)
    if furniture > 0:
        points = add_furniture(points, rng, furniture, spacing_m)
    if bend_deg:
        points = bend(points, bend_deg)
    if noise_m > 0:
        points = add_noise(points, noise_m, rng)
    return points
