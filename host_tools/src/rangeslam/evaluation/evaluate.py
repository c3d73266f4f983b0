"""Map-vs-ground-truth evaluation: preprocessing, coarse alignment, Ceres refinement, Chamfer."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from .chamfer import ChamferStats, DirectionStats, chamfer
from .coarse import CoarseField, CoarseOptions, coarse_align
from .maps import OccupancyMap, as_occupancy_map, load_map
from .preprocess import PreparedMap, PreprocessOptions, prepare_map, resample_points
from .refine import DistanceField, Refined, RefineOptions, refine, subsample
from .transform import Transform2D, rigid_fit, wrap_angle


@dataclass
class EvalOptions:
    map_rules: PreprocessOptions = field(default_factory=PreprocessOptions.for_map)
    gt_rules: PreprocessOptions = field(default_factory=PreprocessOptions.for_ground_truth)
    coarse: CoarseOptions = field(default_factory=CoarseOptions)
    refine: RefineOptions = field(default_factory=RefineOptions)
    # Maps whose resolutions differ by more than this factor are refused; closer ones are resampled.
    max_resolution_ratio: float = 4.0
    # An extra hypothesis (SLAM map frame -> ground-truth frame), e.g. identity when frames agree.
    initial_guess: Transform2D | None = None
    # Refine only initial_guess, no global search (for maps known to be roughly aligned).
    skip_coarse: bool = False
    # Polish: when the map's points sit on the ground truth's lattice (median nearest-neighbour
    # distance after Ceres below polish_below_cells cells: the same raster), up to polish_iterations
    # trimmed point-to-point ICP steps (pairs within polish_max_distance_m) remove the interpolated
    # field's sub-millimetre bias, so a map scored against itself gives 0. On maps that do not share
    # the lattice, ICP snaps to the lattice and is less accurate than Ceres, so it is not run.
    polish_iterations: int = 5
    polish_max_distance_m: float = 0.1
    polish_below_cells: float = 0.1
    # Refined hypotheses farther apart than this are "distinct" for the ambiguity ratio.
    distinct_m: float = 0.5
    distinct_deg: float = 5.0


@dataclass(frozen=True)
class HypothesisResult:
    coarse_score: float | None
    initial: Transform2D
    refined: Transform2D
    cost: float

    def as_dict(self) -> dict[str, object]:
        return {"coarse_score": self.coarse_score, "initial": self.initial.as_dict(),
                "refined": self.refined.as_dict(), "cost": self.cost}


@dataclass
class EvalResult:
    """Numbers of one evaluation. `transform` maps SLAM-map coordinates to ground-truth coordinates."""

    chamfer_mean_m: float
    chamfer_median_m: float
    percentiles: dict[str, float]  # p50/p90/p95/p99, metres, averaged over both directions
    transform: Transform2D
    timings: dict[str, float]
    map_to_gt: DirectionStats
    gt_to_map: DirectionStats
    robust_cost: float
    ambiguity: float  # best cost / best distinct alternative's cost; near 1 = ambiguous alignment
    hypotheses: list[HypothesisResult]
    map_counts: dict[str, int]
    gt_counts: dict[str, int]
    notes: list[str]
    map_resolution_m: float
    gt_resolution_m: float
    aligned_map_points: np.ndarray = field(repr=False)  # ground-truth frame
    gt_points: np.ndarray = field(repr=False)  # ground-truth frame

    def to_dict(self) -> dict[str, object]:
        """Everything but the point sets, JSON-ready."""
        return {
            "chamfer_mean_m": self.chamfer_mean_m,
            "chamfer_median_m": self.chamfer_median_m,
            "percentiles_m": self.percentiles,
            "transform": self.transform.as_dict(),
            "map_to_gt": self.map_to_gt.as_dict(),
            "gt_to_map": self.gt_to_map.as_dict(),
            "robust_cost": self.robust_cost,
            "ambiguity": self.ambiguity,
            "hypotheses": [h.as_dict() for h in self.hypotheses],
            "preprocessing": {"map": self.map_counts, "gt": self.gt_counts, "notes": self.notes},
            "resolution_m": {"map": self.map_resolution_m, "gt": self.gt_resolution_m},
            "timings_s": self.timings,
        }


class GroundTruth:
    """A ground-truth map prepared once (points, KD-tree, fields) and reusable across evaluations."""

    def __init__(self, gt_map: OccupancyMap, rules: PreprocessOptions | None = None):
        self.map = gt_map
        self.rules = rules or PreprocessOptions.for_ground_truth()
        self.prepared: PreparedMap = prepare_map(gt_map, self.rules, "ground truth")
        ox, oy, yaw = gt_map.origin
        # Work in the image-aligned frame; the origin's yaw is put back on the reported transform.
        c, s = math.cos(yaw), math.sin(yaw)
        self.world_from_image = Transform2D(ox - (c * ox - s * oy), oy - (s * ox + c * oy), yaw)
        self.points_world = self.prepared.points
        self.points = self.world_from_image.inverse().apply(self.points_world) if yaw else self.points_world
        self.tree = cKDTree(self.points)
        self._coarse: dict[tuple[float, float], CoarseField] = {}
        self._fields: dict[float, DistanceField] = {}

    @property
    def resolution_m(self) -> float:
        return self.map.resolution_m

    def coarse_field(self, resolution_m: float, blur_cells: float) -> CoarseField:
        key = (resolution_m, blur_cells)
        if key not in self._coarse:
            self._coarse[key] = CoarseField(self.points, resolution_m, blur_cells)
        return self._coarse[key]

    def distance_field(self, margin_m: float) -> DistanceField:
        if margin_m not in self._fields:
            self._fields[margin_m] = DistanceField(self.points, self.resolution_m, margin_m)
        return self._fields[margin_m]


def _trimmed_mean(tree: cKDTree, points: np.ndarray, tr: Transform2D, cap_m: float) -> float:
    d, _ = tree.query(tr.apply(points), k=1, distance_upper_bound=cap_m)
    return float(np.minimum(d, cap_m).mean())


def polish(tree: cKDTree, gt_points: np.ndarray, points: np.ndarray, start: Transform2D,
           iterations: int, cap_m: float) -> Transform2D:
    """Trimmed ICP from `start`; returns start unless the trimmed mean distance drops."""
    tr = start
    for _ in range(iterations):
        moved = tr.apply(points)
        d, idx = tree.query(moved, k=1, distance_upper_bound=cap_m)
        ok = np.isfinite(d)
        if ok.sum() < 10:
            break
        step = rigid_fit(moved[ok], gt_points[idx[ok]])
        tr = step.compose(tr)
        if math.hypot(step.x_m, step.y_m) < 1e-9 and abs(step.theta_rad) < 1e-10:
            break
    before = _trimmed_mean(tree, points, start, cap_m)
    return tr if _trimmed_mean(tree, points, tr, cap_m) < before else start


def _distinct(a: Transform2D, b: Transform2D, centroid: np.ndarray, opts: EvalOptions) -> bool:
    da = abs(math.degrees(wrap_angle(a.theta_rad - b.theta_rad)))
    dt = float(np.linalg.norm(a.apply(centroid[None]) - b.apply(centroid[None])))
    return da > opts.distinct_deg or dt > opts.distinct_m


def evaluate_occupancy_maps(slam_map: OccupancyMap, gt: OccupancyMap | GroundTruth,
                            options: EvalOptions | None = None) -> EvalResult:
    """Aligns slam_map to the ground truth and scores it; see evaluate_maps."""
    opts = options or EvalOptions()
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    if not isinstance(gt, GroundTruth):
        gt = GroundTruth(gt, opts.gt_rules)
    ratio = max(slam_map.resolution_m, gt.resolution_m) / min(slam_map.resolution_m, gt.resolution_m)
    if ratio > opts.max_resolution_ratio:
        raise InputError(f"map resolution {slam_map.resolution_m} m and ground truth {gt.resolution_m} m "
                         f"differ by {ratio:.1f}x (more than max_resolution_ratio "
                         f"{opts.max_resolution_ratio}); re-render one of them")
    prepared = prepare_map(slam_map, opts.map_rules, "SLAM map")
    points = prepared.points
    notes = list(gt.prepared.notes) + list(prepared.notes)
    if abs(ratio - 1.0) > 1e-6:
        points = resample_points(points, gt.resolution_m)
        notes.append(f"SLAM map resampled from {slam_map.resolution_m} m to {gt.resolution_m} m cells "
                     f"({prepared.points.shape[0]} -> {points.shape[0]} points)")
    timings["preprocess_s"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    image_from_world = gt.world_from_image.inverse()
    hypotheses: list[Transform2D] = []
    scores: list[float | None] = []
    if not opts.skip_coarse:
        copts = opts.coarse
        res = max(copts.resolution_m, 2.0 * gt.resolution_m)
        pyramid = None
        if copts.pyramid_resolution_m > res:
            pyramid = gt.coarse_field(copts.pyramid_resolution_m, copts.blur_cells)
        for h in coarse_align(points, gt.coarse_field(res, copts.blur_cells), copts, pyramid):
            hypotheses.append(h.transform)
            scores.append(h.score)
    if opts.initial_guess is not None:
        hypotheses.append(image_from_world.compose(opts.initial_guess))
        scores.append(None)
    if not hypotheses:
        raise InputError("no alignment hypothesis: skip_coarse needs an initial_guess")
    timings["coarse_s"] = time.perf_counter() - t1

    t2 = time.perf_counter()
    refined: list[Refined] = refine(gt.distance_field(opts.refine.field_margin_m), points, hypotheses,
                                    opts.refine)
    best_i = min(range(len(refined)), key=lambda i: refined[i].cost)
    best = refined[best_i]
    centroid = points.mean(axis=0)
    final = best.transform
    if opts.polish_iterations > 0:
        thin = subsample(points, opts.refine.max_points)
        d, _ = gt.tree.query(final.apply(thin), k=1)
        if float(np.median(d)) < opts.polish_below_cells * gt.resolution_m:
            final = polish(gt.tree, gt.points, thin, final, opts.polish_iterations, opts.polish_max_distance_m)
            notes.append("polished by ICP: the map shares the ground truth's lattice")
    others = [r.cost for r in refined if _distinct(r.transform, best.transform, centroid, opts)]
    ambiguity = best.cost / min(others) if others and min(others) > 0 else 0.0
    timings["refine_s"] = time.perf_counter() - t2

    t3 = time.perf_counter()
    aligned = final.apply(points)
    stats: ChamferStats = chamfer(aligned, gt.points, gt.tree)
    timings["chamfer_s"] = time.perf_counter() - t3
    timings["total_s"] = time.perf_counter() - t0

    world = gt.world_from_image
    return EvalResult(
        chamfer_mean_m=stats.mean_m,
        chamfer_median_m=stats.median_m,
        percentiles=stats.percentiles_m,
        transform=world.compose(final),
        timings=timings,
        map_to_gt=stats.map_to_gt,
        gt_to_map=stats.gt_to_map,
        robust_cost=best.cost,
        ambiguity=float(ambiguity),
        hypotheses=[HypothesisResult(s, world.compose(r.initial), world.compose(r.transform), r.cost)
                    for s, r in zip(scores, refined)],
        map_counts=prepared.counts,
        gt_counts=gt.prepared.counts,
        notes=notes,
        map_resolution_m=slam_map.resolution_m,
        gt_resolution_m=gt.resolution_m,
        aligned_map_points=world.apply(aligned),
        gt_points=gt.points_world,
    )


def evaluate_maps(map_yaml: str | Path | OccupancyMap | object,
                  gt_yaml: str | Path | OccupancyMap | GroundTruth | object,
                  options: EvalOptions | None = None) -> EvalResult:
    """Aligns a SLAM map to its ground truth and returns the symmetric Chamfer figures.

    Either argument may be a map_server YAML path, a loaded OccupancyMap, or a grid-style map such as
    rangeslam.sim.worlds.OccupancyGrid; the ground truth may also be a GroundTruth prepared once for
    many evaluations. Raises InputError on bad input and
    NativeError when ceres_align is missing or fails."""
    t0 = time.perf_counter()
    slam_map = load_map(map_yaml) if isinstance(map_yaml, (str, Path)) else as_occupancy_map(map_yaml)
    gt = gt_yaml if isinstance(gt_yaml, GroundTruth) else (
        load_map(gt_yaml) if isinstance(gt_yaml, (str, Path)) else as_occupancy_map(gt_yaml))
    load_s = time.perf_counter() - t0
    result = evaluate_occupancy_maps(slam_map, gt, options)
    result.timings["load_s"] = load_s
    result.timings["total_s"] += load_s
    return result
