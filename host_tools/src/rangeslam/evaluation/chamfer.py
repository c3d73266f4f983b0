"""Symmetric nearest-neighbour (Chamfer) distances between two point sets, via KD-trees."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

PERCENTILES = (50, 90, 95, 99)


@dataclass(frozen=True)
class DirectionStats:
    """Distances from each point of one set to the nearest point of the other."""

    mean_m: float
    median_m: float
    percentiles_m: dict[str, float]
    count: int

    @classmethod
    def of(cls, d: np.ndarray) -> DirectionStats:
        q = np.percentile(d, PERCENTILES)
        return cls(float(d.mean()), float(np.median(d)), {f"p{p}": float(v) for p, v in zip(PERCENTILES, q)},
                   int(d.size))

    def as_dict(self) -> dict[str, object]:
        return {"mean_m": self.mean_m, "median_m": self.median_m, "percentiles_m": self.percentiles_m,
                "count": self.count}


@dataclass(frozen=True)
class ChamferStats:
    map_to_gt: DirectionStats
    gt_to_map: DirectionStats

    @property
    def mean_m(self) -> float:
        return 0.5 * (self.map_to_gt.mean_m + self.gt_to_map.mean_m)

    @property
    def median_m(self) -> float:
        return 0.5 * (self.map_to_gt.median_m + self.gt_to_map.median_m)

    @property
    def percentiles_m(self) -> dict[str, float]:
        a, b = self.map_to_gt.percentiles_m, self.gt_to_map.percentiles_m
        return {k: 0.5 * (a[k] + b[k]) for k in a}


def chamfer(map_points: np.ndarray, gt_points: np.ndarray, gt_tree: cKDTree | None = None) -> ChamferStats:
    """Both directions; pass gt_tree to reuse a tree built on gt_points."""
    tree = gt_tree if gt_tree is not None else cKDTree(gt_points)
    d_map, _ = tree.query(map_points, k=1)
    d_gt, _ = cKDTree(map_points).query(gt_points, k=1)
    return ChamferStats(DirectionStats.of(d_map), DirectionStats.of(d_gt))
