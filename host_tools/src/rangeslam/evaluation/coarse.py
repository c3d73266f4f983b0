"""Coarse global alignment: rotation search x translation by FFT cross-correlation of the SLAM map's
occupied points against a blurred ground truth (a likelihood field), keeping several hypotheses.

Works on any rotation and any offset: every rotation step is tried, and for each one the best
translations over the whole ground-truth extent come out of one correlation."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft
from scipy import ndimage

from ..errors import InputError
from .transform import Transform2D, wrap_angle


@dataclass
class CoarseOptions:
    resolution_m: float = 0.3  # correlation grid cell (at least twice the ground truth's)
    rotation_step_deg: float = 3.0
    blur_cells: float = 1.0  # sigma of the Gaussian likelihood field, in correlation cells
    num_hypotheses: int = 8
    peaks_per_rotation: int = 2
    nms_angle_deg: float = 8.0  # hypotheses closer than both of these are duplicates
    nms_distance_m: float = 1.0
    # The map's centroid must land within the ground truth's bounding box grown by this much.
    centroid_margin_m: float = 2.0
    rotations_per_batch: int = 24
    # Pyramid: every rotation is first scored on a pyramid_resolution_m grid (0: off); the best
    # pyramid_keep_rotations are searched at resolution_m.
    pyramid_resolution_m: float = 0.6
    pyramid_keep_rotations: int = 24
    workers: int = 1  # FFT threads

    def validate(self) -> None:
        if not (self.resolution_m > 0 and 0 < self.rotation_step_deg <= 90 and self.blur_cells > 0):
            raise InputError("coarse alignment: resolution, rotation step (0, 90] and blur must be > 0")
        if self.num_hypotheses < 1 or self.peaks_per_rotation < 1:
            raise InputError("coarse alignment: need at least one hypothesis and one peak per rotation")


@dataclass(frozen=True)
class Hypothesis:
    transform: Transform2D
    score: float  # fraction of the map's coarse cells that fall on ground-truth walls (blurred)


class CoarseField:
    """The ground truth's likelihood field and its spectrum cache (reused across evaluations)."""

    def __init__(self, gt_points: np.ndarray, resolution_m: float, blur_cells: float):
        self.resolution_m = resolution_m
        margin = 2
        lo = gt_points.min(axis=0)
        self.origin = lo - margin * resolution_m
        ij = np.floor((gt_points - self.origin) / resolution_m).astype(np.int64)
        shape = (int(ij[:, 1].max()) + margin + 1, int(ij[:, 0].max()) + margin + 1)
        occ = np.zeros(shape, dtype=bool)
        occ[ij[:, 1], ij[:, 0]] = True
        d = ndimage.distance_transform_edt(~occ)
        self.field = np.exp(-0.5 * (d / blur_cells) ** 2).astype(np.float32)
        self._spectra: dict[tuple[int, int], np.ndarray] = {}

    def spectrum(self, shape: tuple[int, int], workers: int) -> np.ndarray:
        if shape not in self._spectra:
            self._spectra[shape] = sfft.rfft2(self.field, s=shape, workers=workers)
        return self._spectra[shape]


def _refine_peak(c: np.ndarray, u: int, v: int) -> tuple[float, float]:
    """Sub-cell peak position by a parabola through the peak and its neighbours on each axis."""
    h, w = c.shape
    if not (0 < u < h - 1 and 0 < v < w - 1):
        return float(u), float(v)

    def offset(a: float, b: float, m: float) -> float:
        den = a - 2.0 * m + b
        if not (np.isfinite(den) and den < 0):  # flat, or a neighbour already suppressed
            return 0.0
        return float(np.clip(0.5 * (a - b) / den, -0.5, 0.5))

    du = offset(c[u - 1, v], c[u + 1, v], c[u, v])
    dv = offset(c[u, v - 1], c[u, v + 1], c[u, v])
    return u + du, v + dv


def _thin(points: np.ndarray, cell_m: float) -> np.ndarray:
    """One point per occupied cell_m cell (its centre)."""
    lo = points.min(axis=0)
    cells = np.floor((points - lo) / cell_m).astype(np.int64)
    span = int(cells[:, 1].max()) + 1
    flat = np.unique(cells[:, 0] * span + cells[:, 1])
    return (np.column_stack((flat // span, flat % span)) + 0.5) * cell_m + lo


def _correlate(points: np.ndarray, centroid: np.ndarray, angles: np.ndarray, gt_field: CoarseField,
               opts: CoarseOptions, peaks: int) -> list[tuple[float, float, float, float]]:
    """(score, theta, tx, ty) of the best `peaks` translations at each angle."""
    r = gt_field.resolution_m
    q0 = _thin(points, r / 3.0) - centroid  # a third of a cell: nothing lost at this resolution
    radius = float(np.sqrt((q0 ** 2).sum(axis=1)).max()) + r
    n = math.ceil(2.0 * radius / r) + 1
    gh, gw = gt_field.field.shape
    shape = (sfft.next_fast_len(gh + n - 1, real=True), sfft.next_fast_len(gw + n - 1, real=True))
    spec = gt_field.spectrum(shape, opts.workers)
    suppress = max(1, round(opts.nms_distance_m / r))
    # Shift (u, v) puts the centroid at origin + radius + (v, u) * r; keep the plausible ones only.
    m = opts.centroid_margin_m
    u_idx = np.arange(math.floor((-radius - m) / r), math.ceil((gh * r + m - radius) / r) + 1)
    v_idx = np.arange(math.floor((-radius - m) / r), math.ceil((gw * r + m - radius) / r) + 1)
    u_idx = u_idx[(u_idx > -n) & (u_idx < gh)]
    v_idx = v_idx[(v_idx > -n) & (v_idx < gw)]
    out: list[tuple[float, float, float, float]] = []
    for start in range(0, angles.size, opts.rotations_per_batch):
        batch = angles[start:start + opts.rotations_per_batch]
        c, s = np.cos(batch)[:, None], np.sin(batch)[:, None]
        j = np.floor((c * q0[None, :, 0] - s * q0[None, :, 1] + radius) / r).astype(np.int64)
        i = np.floor((s * q0[None, :, 0] + c * q0[None, :, 1] + radius) / r).astype(np.int64)
        stack = np.zeros((batch.size, n, n), dtype=np.float32)
        stack[np.arange(batch.size)[:, None], i, j] = 1.0
        cells = stack.reshape(batch.size, -1).sum(axis=1)
        spectra = sfft.rfft2(stack, s=shape, workers=opts.workers)
        corr = sfft.irfft2(spec[None] * np.conj(spectra), s=shape, workers=opts.workers)
        window = corr[:, u_idx % shape[0]][:, :, v_idx % shape[1]]
        for k, theta in enumerate(batch):
            ck = window[k]  # a copy: peaks are suppressed in place
            for _ in range(peaks):
                a, b = divmod(int(np.argmax(ck)), ck.shape[1])
                score = float(ck[a, b])
                if not score > 0:
                    break
                fa, fb = _refine_peak(ck, a, b)
                tq = gt_field.origin + radius + np.array([v_idx[0] + fb, u_idx[0] + fa]) * r
                rc = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
                t = tq - rc @ centroid
                out.append((float(score / cells[k]), float(theta), float(t[0]), float(t[1])))
                ck[max(0, a - suppress):a + suppress + 1, max(0, b - suppress):b + suppress + 1] = -np.inf
    return out


def coarse_align(map_points: np.ndarray, gt_field: CoarseField, opts: CoarseOptions,
                 pyramid_field: CoarseField | None = None) -> list[Hypothesis]:
    """Hypotheses (best first) of the transform that puts map_points onto the ground truth. With a
    pyramid_field (a coarser likelihood field), every rotation is screened there first and only the
    best pyramid_keep_rotations go through the full-resolution correlation."""
    opts.validate()
    centroid = map_points.mean(axis=0)
    steps = max(1, round(360.0 / opts.rotation_step_deg))
    angles = np.arange(steps) * (2.0 * math.pi / steps)
    if pyramid_field is not None and opts.pyramid_keep_rotations < steps:
        screened = _correlate(map_points, centroid, angles, pyramid_field, opts, peaks=1)
        screened.sort(key=lambda c: -c[0])
        angles = np.array(sorted(c[1] for c in screened[:opts.pyramid_keep_rotations]))
    candidates = _correlate(map_points, centroid, angles, gt_field, opts, opts.peaks_per_rotation)
    candidates.sort(key=lambda c: -c[0])
    chosen: list[Hypothesis] = []
    nms_angle = math.radians(opts.nms_angle_deg)
    for score, theta, tx, ty in candidates:
        tr = Transform2D(tx, ty, wrap_angle(theta))
        moved = tr.apply(centroid[None])[0]
        duplicate = False
        for h in chosen:
            if abs(wrap_angle(theta - h.transform.theta_rad)) < nms_angle and \
                    np.linalg.norm(moved - h.transform.apply(centroid[None])[0]) < opts.nms_distance_m:
                duplicate = True
                break
        if not duplicate:
            chosen.append(Hypothesis(tr, score))
            if len(chosen) == opts.num_hypotheses:
                break
    return chosen
