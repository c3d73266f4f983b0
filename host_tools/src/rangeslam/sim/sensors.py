"""Sensor models: a 2D LiDAR like the LDROBOT LD06/LD19 and an iToF camera turned into a scan.

Both take ground-truth poses and a RayCaster over the full world, and return ranges in metres
(0 = invalid, as the drivers report it) plus a per-beam amplitude. All randomness comes from the
numpy Generator handed in, so a seed fixes every bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .raycast import RayCaster

SPEED_OF_LIGHT_MPS = 299_792_458.0


@dataclass
class LidarParams:
    """LD06/LD19-like: 4500 samples/s at 10 Hz = 450 beams over 360 degrees, 0.02-12 m, mm steps."""

    beams: int = 450
    rate_hz: float = 10.0
    min_range_m: float = 0.02
    max_range_m: float = 12.0
    range_sigma_m: float = 0.008            # noise = sigma + sigma_per_m * range
    range_sigma_per_m: float = 0.002
    quantum_m: float = 0.001
    grazing_start_deg: float = 70.0         # incidence where dropouts begin ...
    grazing_full_deg: float = 86.0          # ... and where nothing returns any more
    dropout_prob: float = 0.002             # random lost samples
    motion_distortion: bool = False         # cast each beam from the pose at its own time

    @property
    def angle_increment_rad(self) -> float:
        return 2.0 * math.pi / self.beams

    @property
    def start_angle_rad(self) -> float:
        return -math.pi


@dataclass
class ItofParams:
    """An iToF camera's middle row as a scan: one beam per image column, columns equally spaced in angle."""

    fov_deg: float = 70.0
    columns: int = 160
    rate_hz: float = 10.0
    min_range_m: float = 0.1
    max_range_m: float = 6.0
    modulation_hz: float = 20e6             # unambiguous range c / (2 f) = 7.49 m
    amplitude_1m: float = 1000.0            # head-on return at 1 m (falls with 1/r^2 and cos incidence)
    amplitude_min: float = 10.0             # below: invalid pixel (0)
    amplitude_saturation: float = 60000.0   # above: saturated, invalid
    sigma_floor_m: float = 0.003            # noise = floor + per_m * r + amp / sqrt(amplitude)
    sigma_per_m: float = 0.004
    sigma_amp_m: float = 0.2
    quantum_m: float = 0.001
    subpixels: int = 4                      # sub-rays per column, spread over psf_width_px
    psf_width_px: float = 1.5
    multipath_gain_m: float = 0.06          # bias at a fully concave spot
    multipath_radius_m: float = 1.0
    invalid_prob: float = 0.002

    @property
    def unambiguous_range_m(self) -> float:
        return SPEED_OF_LIGHT_MPS / (2.0 * self.modulation_hz)

    @property
    def angle_increment_rad(self) -> float:
        return math.radians(self.fov_deg) / self.columns

    @property
    def start_angle_rad(self) -> float:
        # Column centres: -fov/2 + (i + 0.5) * inc.
        return -math.radians(self.fov_deg) / 2.0 + 0.5 * self.angle_increment_rad

    @property
    def cast_range_m(self) -> float:
        """Farthest surface that can still return more than amplitude_min (ghosts come from there)."""
        return 1.05 * math.sqrt(self.amplitude_1m / self.amplitude_min)


@dataclass
class Scans:
    """Frames of one sensor: ranges (F, B) in metres, 0 = invalid; amplitude (F, B); true ranges."""

    range_m: np.ndarray
    amplitude: np.ndarray
    true_range_m: np.ndarray


Progress = Callable[[int], None]
_FRAMES_PER_BATCH = 64


def _interp_poses(t: np.ndarray, pose: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Linear interpolation of (x, y, theta) with theta unwrapped."""
    th = np.unwrap(pose[:, 2])
    return np.stack([np.interp(tq, t, pose[:, 0]), np.interp(tq, t, pose[:, 1]), np.interp(tq, t, th)], axis=-1)


class Lidar:
    def __init__(self, params: LidarParams, caster: RayCaster, rng: np.random.Generator) -> None:
        if params.beams < 8 or params.rate_hz <= 0 or not 0 < params.min_range_m < params.max_range_m:
            raise ValueError(f"bad LiDAR parameters: {params}")
        self.p, self.caster, self.rng = params, caster, rng
        self.angles = params.start_angle_rad + params.angle_increment_rad * np.arange(params.beams)

    def simulate(self, stamps: np.ndarray, traj_t: np.ndarray, traj_pose: np.ndarray,
                 progress: Progress | None = None) -> Scans:
        """Scans at `stamps` (s) along a trajectory sampled at traj_t. Cost: one ray per beam."""
        p = self.p
        out_r, out_a, out_t = [], [], []
        for s in range(0, len(stamps), _FRAMES_PER_BATCH):
            st = stamps[s:s + _FRAMES_PER_BATCH]
            if p.motion_distortion:
                tq = st[:, None] + np.arange(p.beams)[None, :] / (p.beams * p.rate_hz)
                pose = _interp_poses(traj_t, traj_pose, tq.ravel()).reshape(len(st), p.beams, 3)
            else:
                pose = np.repeat(_interp_poses(traj_t, traj_pose, st)[:, None, :], p.beams, axis=1)
            ang = pose[..., 2] + self.angles[None, :]
            hits = self.caster.cast(pose[..., 0], pose[..., 1], ang, p.max_range_m)
            r_true = hits.range_m
            dirx, diry = np.cos(ang), np.sin(ang)
            cos_inc = np.abs(dirx * hits.normal[..., 0] + diry * hits.normal[..., 1])
            inc = np.degrees(np.arccos(np.clip(cos_inc, 0.0, 1.0)))
            finite = np.isfinite(r_true)
            r_safe = np.where(finite, r_true, 0.0)
            sigma = p.range_sigma_m + p.range_sigma_per_m * r_safe
            r = r_safe + sigma * self.rng.standard_normal(r_true.shape)
            r = np.round(r / p.quantum_m) * p.quantum_m
            # Grazing returns fade out linearly between the two incidence angles.
            p_graze = np.clip((inc - p.grazing_start_deg) / max(p.grazing_full_deg - p.grazing_start_deg, 1e-6),
                              0.0, 1.0)
            u = self.rng.random(r_true.shape)
            drop = (u < p_graze) | (self.rng.random(r_true.shape) < p.dropout_prob)
            valid = finite & ~drop & (r >= p.min_range_m) & (r <= p.max_range_m)
            intensity = np.clip(np.round(40.0 + 200.0 * cos_inc / (1.0 + (r_safe / 8.0) ** 2)), 0, 255)
            out_r.append(np.where(valid, r, 0.0))
            out_a.append(np.where(valid, intensity, 0.0))
            out_t.append(np.where(finite, r_true, np.inf))
            if progress:
                progress(len(st))
        return Scans(np.concatenate(out_r), np.concatenate(out_a), np.concatenate(out_t))


class Itof:
    def __init__(self, params: ItofParams, caster: RayCaster, rng: np.random.Generator) -> None:
        if not 10.0 <= params.fov_deg <= 120.0:
            raise ValueError(f"iToF field of view must be 10-120 degrees, got {params.fov_deg}")
        if params.columns < 4 or params.subpixels < 1 or not 0 < params.min_range_m < params.max_range_m:
            raise ValueError(f"bad iToF parameters: {params}")
        self.p, self.caster, self.rng = params, caster, rng
        inc = params.angle_increment_rad
        self.angles = params.start_angle_rad + inc * np.arange(params.columns)
        if params.subpixels == 1:
            offs, wts = np.zeros(1), np.ones(1)
        else:
            offs = np.linspace(-0.5, 0.5, params.subpixels) * params.psf_width_px
            wts = 1.0 - 0.6 * np.abs(offs) / max(np.abs(offs).max(), 1e-9)   # a soft triangular PSF
        self.sub_offsets = offs * inc
        self.sub_weights = wts / wts.sum()
        self.multipath = multipath_map(caster, params.multipath_radius_m)

    def simulate(self, stamps: np.ndarray, traj_t: np.ndarray, traj_pose: np.ndarray,
                 progress: Progress | None = None) -> Scans:
        p = self.p
        ru = p.unambiguous_range_m
        cw = self.caster
        out_r, out_a, out_t = [], [], []
        for s in range(0, len(stamps), _FRAMES_PER_BATCH):
            st = stamps[s:s + _FRAMES_PER_BATCH]
            pose = _interp_poses(traj_t, traj_pose, st)
            f = len(st)
            ang = (pose[:, 2][:, None, None] + self.angles[None, :, None] + self.sub_offsets[None, None, :])
            xs = np.broadcast_to(pose[:, 0][:, None, None], ang.shape)
            ys = np.broadcast_to(pose[:, 1][:, None, None], ang.shape)
            hits = cw.cast(xs, ys, ang, p.cast_range_m)
            r = hits.range_m
            finite = np.isfinite(r)
            r0 = np.where(finite, r, 0.0)
            dirx, diry = np.cos(ang), np.sin(ang)
            cos_inc = np.abs(dirx * hits.normal[..., 0] + diry * hits.normal[..., 1])
            amp = np.where(finite, p.amplitude_1m * cos_inc / np.maximum(r0, 0.05) ** 2, 0.0)
            amp = amp * self.sub_weights[None, None, :]
            # Multipath: light reaching the spot over a second surface arrives late (a positive bias).
            bias = np.zeros_like(r0)
            if finite.any():
                back = np.maximum(r0 - 0.75 * cw.res, 0.0)
                px, py = xs + back * dirx, ys + back * diry
                cr = np.floor(cw.world.world_to_cell(np.stack([px[finite], py[finite]], axis=1))).astype(np.int64)
                cr[:, 0] = np.clip(cr[:, 0], 0, cw.w - 1)
                cr[:, 1] = np.clip(cr[:, 1], 0, cw.h - 1)
                bias[finite] = p.multipath_gain_m * self.multipath[cr[:, 1], cr[:, 0]]
            # The pixel sums the phasors of everything it sees (mixed / flying pixels, phase wrap).
            phase = 2.0 * math.pi * (r0 + bias) / ru
            re = np.sum(amp * np.cos(phase), axis=2)
            im = np.sum(amp * np.sin(phase), axis=2)
            a_tot = np.hypot(re, im)
            rm = (np.arctan2(im, re) % (2.0 * math.pi)) * ru / (2.0 * math.pi)
            sigma = p.sigma_floor_m + p.sigma_per_m * rm + p.sigma_amp_m / np.sqrt(np.maximum(a_tot, 1e-6))
            rm = rm + sigma * self.rng.standard_normal(rm.shape)
            rm = np.round(rm / p.quantum_m) * p.quantum_m
            bad = self.rng.random(rm.shape) < p.invalid_prob
            valid = ((a_tot >= p.amplitude_min) & (a_tot <= p.amplitude_saturation) & ~bad
                     & (rm >= p.min_range_m) & (rm <= p.max_range_m))
            out_r.append(np.where(valid, rm, 0.0))
            out_a.append(np.where(valid, np.round(a_tot, 1), 0.0))
            centre = self.sub_offsets.size // 2
            out_t.append(np.where(finite[..., centre], r[..., centre], np.inf).reshape(f, -1))
            if progress:
                progress(f)
        return Scans(np.concatenate(out_r), np.concatenate(out_a), np.concatenate(out_t))


def multipath_map(caster: RayCaster, radius_m: float, n_dirs: int = 8) -> np.ndarray:
    """Per free cell next to a surface: how much other surface it faces within radius_m (0..1).

    A flat wall faces open space (0); a concave corner faces the other wall (up to ~0.5). Rays go out
    over the half-plane around the surface normal, weighted by cos(angle) and 1 - distance/radius."""
    from scipy import ndimage

    occ = caster.occ
    near = ndimage.binary_dilation(occ, iterations=2) & ~occ
    rows, cols = np.nonzero(near)
    out = np.zeros(occ.shape, dtype=np.float64)
    if rows.size == 0:
        return out
    flat = rows * caster.w + cols
    nx, ny = caster.ngx[flat], caster.ngy[flat]
    norm = np.hypot(nx, ny)
    ok = norm > 1e-9
    rows, cols, nx, ny = rows[ok], cols[ok], nx[ok] / norm[ok], ny[ok] / norm[ok]
    offs = np.radians(np.linspace(-80.0, 80.0, n_dirs))
    base = np.arctan2(ny, nx)
    # Normals are in the grid frame; rays are cast in the world frame.
    world_yaw = caster.world.origin[2]
    xy = caster.world.cell_to_world(np.stack([cols + 0.5, rows + 0.5], axis=1))
    ang = base[:, None] + offs[None, :] + world_yaw
    hits = caster.cast(np.repeat(xy[:, 0:1], n_dirs, axis=1), np.repeat(xy[:, 1:2], n_dirs, axis=1), ang,
                       radius_m)
    d = np.where(np.isfinite(hits.range_m), hits.range_m, radius_m)
    w = np.cos(offs)[None, :]
    score = np.sum(w * np.clip(1.0 - d / radius_m, 0.0, 1.0), axis=1) / np.sum(w)
    out[rows, cols] = score
    return out
