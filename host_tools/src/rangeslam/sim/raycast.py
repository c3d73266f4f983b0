"""Exact, vectorised ray casting on an occupancy grid.

Rays advance in cell units. Far from obstacles a ray jumps by a safe distance read from a Euclidean
distance transform (no occupied square can be closer than D - sqrt(2) cells from any point of a cell
whose centre is D cells from the nearest occupied centre); near obstacles it steps cell boundary by cell
boundary (Amanatides-Woo), so the returned range is the exact distance to the first occupied cell's
boundary. Thousands of rays are processed per numpy operation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .worlds import OccupancyGrid

_JUMP_MIN_CELLS = 3.0     # below this clearance, step cell by cell
_JUMP_SAFETY = 1.4143     # sqrt(2) rounded up: point-in-cell and square-extent slack
_CHUNK = 65536            # rays per vectorised batch
_EPS = 1e-7               # cells; picks the cell a ray is entering at a boundary


@dataclass
class RayHits:
    """Per ray: range in metres (inf = no hit within max range), the hit cell (col, row; -1 if none),
    the unit surface normal there (pointing into free space), and the axis of the boundary crossed."""

    range_m: np.ndarray
    cell_col: np.ndarray
    cell_row: np.ndarray
    normal: np.ndarray
    face_axis: np.ndarray


class RayCaster:
    """Casts rays in one world. Construction precomputes the distance field and surface normals."""

    def __init__(self, world: OccupancyGrid, *, occupied: np.ndarray | None = None,
                 normal_sigma_cells: float = 1.5) -> None:
        self.world = world
        self.res = float(world.resolution)
        occ = world.occupied_mask() if occupied is None else np.asarray(occupied, dtype=bool)
        self.occ = np.ascontiguousarray(occ)
        self.h, self.w = occ.shape
        self.occ_flat = self.occ.ravel()
        if occ.any():
            clear = ndimage.distance_transform_edt(~occ)
        else:
            clear = np.full(occ.shape, 1e9)
        self.clear_flat = np.ascontiguousarray(clear, dtype=np.float64).ravel()
        # Normals from the smoothed occupancy: smooth on staircased diagonal walls.
        smooth = ndimage.gaussian_filter(occ.astype(np.float64), normal_sigma_cells, mode="nearest")
        gy, gx = np.gradient(smooth)
        self.ngx = np.ascontiguousarray(-gx).ravel()
        self.ngy = np.ascontiguousarray(-gy).ravel()
        ox, oy, yaw = world.origin
        self._ox, self._oy = ox, oy
        self._cos, self._sin = np.cos(yaw), np.sin(yaw)
        self._yaw = yaw

    def cast(self, x_m: np.ndarray, y_m: np.ndarray, angle_rad: np.ndarray, max_range_m: float) -> RayHits:
        """Casts rays from world points along world angles (arrays broadcast to one shape S).

        BORROWS the inputs; returns new arrays. Cost: O(N * steps), steps ~ 10-40 for indoor worlds;
        about 1 M rays/s on one core. Rays go in chunks that stay in cache."""
        x_m, y_m, angle_rad = np.broadcast_arrays(np.asarray(x_m, np.float64), np.asarray(y_m, np.float64),
                                                  np.asarray(angle_rad, np.float64))
        shape = x_m.shape
        xs, ys, angs = x_m.ravel(), y_m.ravel(), angle_rad.ravel()
        parts = [self._cast_flat(xs[s:s + _CHUNK], ys[s:s + _CHUNK], angs[s:s + _CHUNK], max_range_m)
                 for s in range(0, max(xs.size, 1), _CHUNK)]
        rng_m = np.concatenate([p[0] for p in parts])
        col = np.concatenate([p[1] for p in parts])
        row = np.concatenate([p[2] for p in parts])
        normal = np.concatenate([p[3] for p in parts])
        axis = np.concatenate([p[4] for p in parts])
        return RayHits(rng_m.reshape(shape), col.reshape(shape), row.reshape(shape),
                       normal.reshape(shape + (2,)), axis.reshape(shape))

    def _cast_flat(self, x_m: np.ndarray, y_m: np.ndarray, angle_rad: np.ndarray, max_range_m: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        dxw, dyw = x_m - self._ox, y_m - self._oy
        x0 = (self._cos * dxw + self._sin * dyw) / self.res
        y0 = (-self._sin * dxw + self._cos * dyw) / self.res
        a = angle_rad - self._yaw
        dx, dy = np.cos(a), np.sin(a)
        # An exactly axis-parallel ray gets a negligible component, so no 0 * inf appears below.
        dx = np.where(dx == 0.0, 1e-12, dx)
        dy = np.where(dy == 0.0, 1e-12, dy)
        n = x0.size
        t_max = float(max_range_m) / self.res
        out_t = np.full(n, np.inf)
        out_col = np.full(n, -1, dtype=np.int64)
        out_row = np.full(n, -1, dtype=np.int64)
        out_axis = np.full(n, -1, dtype=np.int8)

        inv_x, inv_y = 1.0 / dx, 1.0 / dy
        step_x = (dx > 0).astype(np.float64)
        step_y = (dy > 0).astype(np.float64)

        # Live state of the rays still travelling; compacted when enough of them have finished.
        idx = np.arange(n)
        sx, sy = x0, y0
        ddx, ddy = dx, dy
        ivx, ivy = inv_x, inv_y
        stx, sty = step_x, step_y
        t = np.zeros(n)
        axis = np.full(n, -1, dtype=np.int8)
        alive = np.ones(n, dtype=bool)
        n_alive = n
        w, h = self.w, self.h
        self.iterations = 0
        while n_alive:
            self.iterations += 1
            ix = np.floor(sx + (t + _EPS) * ddx)
            iy = np.floor(sy + (t + _EPS) * ddy)
            inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h) & (t <= t_max)
            ci = np.where(inside, ix, 0).astype(np.int64)
            ri = np.where(inside, iy, 0).astype(np.int64)
            flat = ri * w + ci
            hit = self.occ_flat[flat] & inside & alive
            if hit.any():
                hi = idx[hit]
                out_t[hi] = t[hit]
                out_col[hi] = ci[hit]
                out_row[hi] = ri[hit]
                out_axis[hi] = axis[hit]
            alive &= inside & ~hit
            n_alive = int(np.count_nonzero(alive))
            if n_alive < 0.7 * alive.size:
                keep = alive
                idx, sx, sy, ddx, ddy = idx[keep], sx[keep], sy[keep], ddx[keep], ddy[keep]
                ivx, ivy, stx, sty, t = ivx[keep], ivy[keep], stx[keep], sty[keep], t[keep]
                ix, iy, flat = ix[keep], iy[keep], flat[keep]
                alive = np.ones(n_alive, dtype=bool)
            if not n_alive:
                break
            clear = self.clear_flat[flat]
            tx = (ix + stx - sx) * ivx
            ty = (iy + sty - sy) * ivy
            cross_x = tx < ty
            jump = clear >= _JUMP_MIN_CELLS
            t = np.where(jump, t + (clear - _JUMP_SAFETY), np.where(cross_x, tx, ty))
            axis = np.where(jump, np.int8(-1), np.where(cross_x, np.int8(0), np.int8(1))).astype(np.int8)

        hit = out_col >= 0
        range_m = np.where(hit & (out_t <= t_max), out_t * self.res, np.inf)
        hit = np.isfinite(range_m)
        normal = np.zeros((n, 2))
        if hit.any():
            normal[hit] = self._normals(out_col[hit], out_row[hit], out_axis[hit], dx[hit], dy[hit])
        # Back to the world frame.
        nx = self._cos * normal[:, 0] - self._sin * normal[:, 1]
        ny = self._sin * normal[:, 0] + self._cos * normal[:, 1]
        return range_m, out_col, out_row, np.stack([nx, ny], axis=-1), out_axis

    def _normals(self, col: np.ndarray, row: np.ndarray, axis: np.ndarray, dx: np.ndarray,
                 dy: np.ndarray) -> np.ndarray:
        """Smoothed-occupancy gradient at the hit cell, facing the ray; the crossed face if flat."""
        flat = row * self.w + col
        nx, ny = self.ngx[flat].copy(), self.ngy[flat].copy()
        norm = np.hypot(nx, ny)
        weak = norm < 1e-6
        if weak.any():
            fx = np.where(axis[weak] == 0, -np.sign(dx[weak]), 0.0)
            fy = np.where(axis[weak] == 1, -np.sign(dy[weak]), 0.0)
            none = (fx == 0) & (fy == 0)
            fx = np.where(none, -dx[weak], fx)
            fy = np.where(none, -dy[weak], fy)
            nx[weak], ny[weak] = fx, fy
            norm = np.hypot(nx, ny)
        nx, ny = nx / norm, ny / norm
        # A normal must face the incoming ray.
        back = nx * dx + ny * dy > 0
        nx[back], ny[back] = -nx[back], -ny[back]
        return np.stack([nx, ny], axis=1)


def march_reference(world: OccupancyGrid, x_m: float, y_m: float, angle_rad: float, max_range_m: float,
                    step_m: float | None = None) -> float:
    """Slow fixed-step ray marching (a baseline for the benchmark and a cross-check in tests)."""
    occ = world.occupied_mask()
    step = step_m if step_m is not None else world.resolution / 20.0
    ts = np.arange(0.0, max_range_m + step, step)
    pts = np.stack([x_m + ts * np.cos(angle_rad), y_m + ts * np.sin(angle_rad)], axis=1)
    cr = np.floor(world.world_to_cell(pts)).astype(np.int64)
    inside = (cr[:, 0] >= 0) & (cr[:, 0] < world.width) & (cr[:, 1] >= 0) & (cr[:, 1] < world.height)
    for k in range(ts.size):
        if not inside[k]:
            return float("inf")
        if occ[cr[k, 1], cr[k, 0]]:
            return float(ts[k])
    return float("inf")
