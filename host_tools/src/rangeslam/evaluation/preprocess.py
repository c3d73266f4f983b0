"""Map preprocessing for evaluation: occupancy threshold, spurious fragment removal, wall surfaces,
resolution matching. Every rule is a field of PreprocessOptions (documented in docs/evaluation.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ..errors import InputError
from .maps import OccupancyMap

_EIGHT = np.ones((3, 3), dtype=bool)
_FOUR = ndimage.generate_binary_structure(2, 1)


@dataclass
class PreprocessOptions:
    """Rules applied to one map before alignment and scoring."""

    occupied_thresh: float | None = None  # None: the YAML's occupied_thresh
    # Components: occupied cells closer than link_distance_m (centre to centre, about) belong to one
    # component, so a noisy, speckled wall stays one piece; 0 means plain 8-connectivity.
    link_distance_m: float = 0.1
    # Rule 1: drop components smaller than this (specks, single noisy hits).
    min_component_area_m2: float = 0.0075
    # Rule 2 (furniture): a component is dropped when (a) its bounding-box diagonal is at most
    # furniture_max_extent_m, (b) it lies farther than wall_support_gap_m from every larger component
    # ("wall"), and (c) it spreads in 2D: its width across its principal axis, sqrt(12 * minor
    # variance), is at least furniture_min_width_m. (c) keeps line-like pieces of broken walls.
    furniture_filter: bool = True
    furniture_max_extent_m: float = 1.5
    wall_support_gap_m: float = 0.3
    furniture_min_width_m: float = 0.25
    # Rule 2 is skipped when it would drop more than this fraction of the occupied cells: the map is
    # then too fragmented to tell furniture from walls.
    max_furniture_fraction: float = 0.35
    # Rule 3: keep only occupied cells 4-adjacent to a free cell (the surfaces a range sensor sees),
    # so thick ground-truth walls do not count their hidden interior. Maps without free cells use
    # adjacency to any non-occupied cell.
    surface_only: bool = False

    @classmethod
    def for_map(cls) -> PreprocessOptions:
        """Defaults for the SLAM map: fragments and furniture removed, walls kept as mapped."""
        return cls()

    @classmethod
    def for_ground_truth(cls) -> PreprocessOptions:
        """Defaults for the ground truth: specks removed, surfaces only, furniture kept."""
        return cls(furniture_filter=False, surface_only=True)

    def validate(self, what: str) -> None:
        if self.occupied_thresh is not None and not 0.0 <= self.occupied_thresh < 1.0:
            raise InputError(f"{what}: occupied threshold must be in [0, 1), got {self.occupied_thresh}")
        for name in ("link_distance_m", "min_component_area_m2", "furniture_min_width_m", "furniture_max_extent_m", "wall_support_gap_m"):
            if not getattr(self, name) >= 0.0:
                raise InputError(f"{what}: {name} must be >= 0")
        if not 0.0 <= self.max_furniture_fraction <= 1.0:
            raise InputError(f"{what}: max_furniture_fraction must be in [0, 1]")


@dataclass
class PreparedMap:
    """Occupied-cell centres that survive preprocessing, plus what each rule did."""

    points: np.ndarray  # N x 2, metres, in the map's world frame (origin yaw applied)
    mask: np.ndarray  # kept occupied cells, image layout
    counts: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def occupied_surface(occupied: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Occupied cells with a free 4-neighbour (or any non-occupied one when nothing is free)."""
    open_space = free if free.any() else ~occupied
    touching = ndimage.binary_dilation(open_space, structure=_FOUR)
    return occupied & touching


def component_labels(mask: np.ndarray, resolution_m: float, link_distance_m: float) -> tuple[np.ndarray, int]:
    """Labels of the occupied cells (0 elsewhere): 8-connected after a dilation by half the link
    distance, so that cells up to about link_distance_m apart share a label."""
    k = round(0.5 * link_distance_m / resolution_m)
    grown = ndimage.binary_dilation(mask, structure=_EIGHT, iterations=k) if k > 0 else mask
    labels, n = ndimage.label(grown, structure=_EIGHT)
    labels[~mask] = 0
    return labels, int(n)


def component_widths(labels: np.ndarray, n: int, resolution_m: float) -> np.ndarray:
    """Per component (label 1..n): sqrt(12 * the smaller eigenvalue of its cells' covariance), the
    width of a uniform strip with that spread, in metres."""
    rows, cols = np.nonzero(labels)
    lab = labels[rows, cols]
    cnt = np.bincount(lab, minlength=n + 1)[1:].astype(float)
    cnt[cnt == 0] = 1.0
    x, y = cols * resolution_m, rows * resolution_m

    def mean(v: np.ndarray) -> np.ndarray:
        return np.bincount(lab, weights=v, minlength=n + 1)[1:] / cnt

    mx, my = mean(x), mean(y)
    sxx, syy, sxy = mean(x * x) - mx * mx, mean(y * y) - my * my, mean(x * y) - mx * my
    half_trace = 0.5 * (sxx + syy)
    minor = half_trace - np.sqrt(np.maximum(0.25 * (sxx - syy) ** 2 + sxy * sxy, 0.0))
    return np.sqrt(12.0 * np.maximum(minor, 0.0))


def remove_fragments(mask: np.ndarray, resolution_m: float, opts: PreprocessOptions,
                     counts: dict[str, int], notes: list[str]) -> np.ndarray:
    """Rules 1 and 2 on a boolean occupancy mask; returns the kept mask."""
    labels, n = component_labels(mask, resolution_m, opts.link_distance_m)
    if n == 0:
        return mask
    index = np.arange(1, n + 1)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    cell_area = resolution_m * resolution_m
    keep = (sizes * cell_area >= opts.min_component_area_m2 - 1e-12)
    counts["speck_cells_removed"] = int(sizes[~keep].sum())
    counts["speck_components_removed"] = int((~keep).sum())
    counts["components"] = int(n)

    if opts.furniture_filter:
        slices = ndimage.find_objects(labels, max_label=n)
        extent = np.array([0.0 if s is None else
                           math.hypot(s[0].stop - s[0].start, s[1].stop - s[1].start) * resolution_m
                           for s in slices])
        wall = keep & (extent > opts.furniture_max_extent_m)
        small = keep & ~wall
        if not wall.any():
            notes.append("furniture rule skipped: no component is longer than furniture_max_extent_m")
        elif small.any():
            wall_lut = np.concatenate(([False], wall))
            gap_cells = ndimage.distance_transform_edt(~wall_lut[labels])
            nearest = ndimage.minimum(gap_cells, labels, index)
            # Distance between cell centres, minus one cell: the gap between the cells' edges.
            unsupported = small & ((nearest - 1.0) * resolution_m > opts.wall_support_gap_m)
            unsupported &= component_widths(labels, n, resolution_m) >= opts.furniture_min_width_m
            removed = int(sizes[unsupported].sum())
            total = int(sizes[keep].sum())
            if total and removed > opts.max_furniture_fraction * total:
                notes.append(f"furniture rule skipped: it would remove {removed} of {total} cells "
                             f"(> max_furniture_fraction {opts.max_furniture_fraction})")
            else:
                keep &= ~unsupported
                counts["furniture_cells_removed"] = removed
                counts["furniture_components_removed"] = int(unsupported.sum())
    keep_lut = np.concatenate(([False], keep))
    return keep_lut[labels]


def prepare_map(occ_map: OccupancyMap, opts: PreprocessOptions, what: str) -> PreparedMap:
    """Thresholds, filters and converts a map to occupied-cell centre points."""
    opts.validate(what)
    occupied = occ_map.occupied(opts.occupied_thresh)
    free = occ_map.free()
    counts: dict[str, int] = {"cells": int(occupied.size), "occupied_cells": int(occupied.sum()),
                              "free_cells": int(free.sum())}
    notes: list[str] = []
    if counts["occupied_cells"] == 0:
        if counts["free_cells"] == 0:
            raise InputError(f"{what} ({occ_map.source or 'in memory'}): the map is all unknown")
        raise InputError(f"{what} ({occ_map.source or 'in memory'}): the map has no occupied cells "
                         f"(occupied_thresh {opts.occupied_thresh or occ_map.occupied_thresh})")
    mask = remove_fragments(occupied, occ_map.resolution_m, opts, counts, notes)
    if opts.surface_only:
        surface = occupied_surface(mask, free & ~occupied)
        counts["interior_cells_removed"] = int(mask.sum() - surface.sum())
        mask = surface
    counts["kept_cells"] = int(mask.sum())
    if counts["kept_cells"] < 10:
        raise InputError(f"{what} ({occ_map.source or 'in memory'}): only {counts['kept_cells']} "
                         "occupied cells survive preprocessing; nothing to evaluate")
    rows, cols = np.nonzero(mask)
    return PreparedMap(points=occ_map.cell_centres(rows, cols), mask=mask, counts=counts, notes=notes)


def resample_points(points: np.ndarray, resolution_m: float) -> np.ndarray:
    """One point (the centroid) per occupied cell of a grid at resolution_m: brings a map of another
    resolution to the ground truth's point density so that both Chamfer directions weigh alike."""
    keys = np.floor(points / resolution_m).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    sums = np.zeros((counts.size, 2))
    np.add.at(sums, inverse, points)
    return sums / counts[:, None]
