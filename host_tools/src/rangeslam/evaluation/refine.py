"""Refinement of the coarse hypotheses with Ceres (build/bin/ceres_align): point-to-distance-field
residuals on a bicubic ground-truth distance field, robust loss, annealed scale, then a small
neighbourhood search around each result. One process refines every hypothesis."""

from __future__ import annotations

import struct
import subprocess
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..errors import InputError, NativeError
from ..native import binary
from .transform import Transform2D, wrap_angle


@dataclass
class RefineOptions:
    loss: str = "cauchy"  # or "huber"
    loss_scales_m: tuple[float, ...] = (0.5, 0.15)
    max_iterations: int = 30  # per loss scale
    search_cells: int = 2  # neighbourhood: +- cells of the ground-truth grid ...
    search_angle_step_deg: float = 0.25  # ... times +- search_angle_steps rotation steps
    search_angle_steps: int = 2
    search_rounds: int = 2
    search_points: int = 1000  # points scoring the search candidates
    finalists: int = 2  # hypotheses (cheapest after the solve) that get the neighbourhood search
    max_points: int = 1500  # map points given to the solver (a uniform subsample)
    field_margin_m: float = 2.0  # distance field extends this far beyond the ground truth
    timeout_s: float = 120.0

    def validate(self) -> None:
        if self.loss not in ("cauchy", "huber"):
            raise InputError(f"refinement: loss must be cauchy or huber, got {self.loss!r}")
        if not self.loss_scales_m or min(self.loss_scales_m) <= 0:
            raise InputError("refinement: loss scales must be positive")
        if self.max_points < 10 or self.max_iterations < 1:
            raise InputError("refinement: need max_points >= 10 and max_iterations >= 1")

    def args(self) -> list[str]:
        return ["--loss", self.loss, "--loss-scales", ",".join(f"{s:.17g}" for s in self.loss_scales_m),
                "--max-iterations", str(self.max_iterations), "--search-cells", str(self.search_cells),
                "--search-angle-step-deg", f"{self.search_angle_step_deg:.17g}",
                "--search-angle-steps", str(self.search_angle_steps),
                "--search-rounds", str(self.search_rounds), "--search-points", str(self.search_points),
                "--finalists", str(self.finalists)]


@dataclass(frozen=True)
class Refined:
    initial: Transform2D
    transform: Transform2D
    initial_cost: float  # mean robust cost per point at the last loss scale
    cost: float
    iterations: int
    search_improvements: int


class DistanceField:
    """Distance (m) from every node of a grid to the nearest ground-truth point, row 0 = lowest y."""

    def __init__(self, gt_points: np.ndarray, resolution_m: float, margin_m: float):
        pad = int(np.ceil(margin_m / resolution_m)) + 2
        lo = gt_points.min(axis=0)
        self.resolution_m = resolution_m
        self.origin = lo - pad * resolution_m  # position of node (0, 0)
        ij = np.rint((gt_points - self.origin) / resolution_m).astype(np.int64)
        shape = (int(ij[:, 1].max()) + pad + 1, int(ij[:, 0].max()) + pad + 1)
        occ = np.zeros(shape, dtype=bool)
        occ[ij[:, 1], ij[:, 0]] = True
        self.values = (ndimage.distance_transform_edt(~occ) * resolution_m).astype(np.float32)

    def request(self, points: np.ndarray, hypotheses: list[Transform2D]) -> bytes:
        h, w = self.values.shape
        head = b"RSAL" + struct.pack("<III3dII", 1, w, h, self.resolution_m, float(self.origin[0]),
                                     float(self.origin[1]), points.shape[0], len(hypotheses))
        poses = np.array([[t.x_m, t.y_m, t.theta_rad] for t in hypotheses], dtype="<f8")
        return b"".join((head, self.values.astype("<f4").tobytes(), points.astype("<f8").tobytes(),
                         poses.tobytes()))


def subsample(points: np.ndarray, max_points: int) -> np.ndarray:
    """Every k-th point (points come in raster order, so this thins uniformly)."""
    if points.shape[0] <= max_points:
        return points
    step = int(np.ceil(points.shape[0] / max_points))
    return points[::step]


def refine(field: DistanceField, points: np.ndarray, hypotheses: list[Transform2D],
           opts: RefineOptions) -> list[Refined]:
    """Runs ceres_align once on all hypotheses; results in hypothesis order."""
    opts.validate()
    exe = binary("ceres_align")
    data = field.request(subsample(points, opts.max_points), hypotheses)
    try:
        proc = subprocess.run([str(exe), "--request", "-", *opts.args()], input=data, capture_output=True,
                              timeout=opts.timeout_s, check=False)
    except subprocess.TimeoutExpired:
        raise NativeError(f"ceres_align timed out after {opts.timeout_s} s") from None
    if proc.returncode != 0:
        raise NativeError(f"ceres_align failed (exit {proc.returncode}): "
                          f"{proc.stderr.decode(errors='replace').strip()}")
    results: list[Refined] = []
    for line in proc.stdout.decode().splitlines():
        f = line.split()
        if not f or f[0] != "hypothesis":
            continue
        i = int(f[1])
        results.append(Refined(initial=hypotheses[i],
                               transform=Transform2D(float(f[2]), float(f[3]), wrap_angle(float(f[4]))),
                               initial_cost=float(f[5]), cost=float(f[6]), iterations=int(f[7]),
                               search_improvements=int(f[8])))
    if len(results) != len(hypotheses):
        raise NativeError(f"ceres_align returned {len(results)} results for {len(hypotheses)} hypotheses")
    return results
