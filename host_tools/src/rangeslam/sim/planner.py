"""A tour through free space and a differential-drive robot that drives it.

1. Traversable cells: free and at least `robot_radius + margin` from anything not free (unknown counts
   as an obstacle).
2. Waypoints: the room centres of a procedural plan, else a coverage set (farthest-point sampling of
   the traversable cells, one every `waypoint_spacing_m`).
3. Geodesic distances and paths on a coarse grid (~0.1 m, each node represented by a traversable fine
   cell, edges only where the fine grid has line of sight), tour by nearest neighbour + 2-opt, closed
   back to the start: the way home crosses visited areas, so the log has loop closures.
4. The path is string-pulled on the fine grid and driven by a pure-pursuit controller with speed,
   acceleration and turn-rate limits (rotating in place at sharp corners).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..errors import InputError
from .worlds import OccupancyGrid


@dataclass
class PlannerParams:
    robot_radius_m: float = 0.18
    margin_m: float = 0.15
    waypoint_spacing_m: float = 3.0
    max_waypoints: int = 40
    cruise_speed_mps: float = 0.45      # 0.3 .. 0.6
    max_turn_rate_rps: float = 1.0
    max_accel_mps2: float = 0.5
    max_ang_accel_rps2: float = 2.0
    lookahead_m: float = 0.35
    dt_s: float = 0.01
    max_duration_s: float = 3600.0


@dataclass
class Trajectory:
    """Ground truth at the control rate: stamps (s from the start), poses (N, 3), commands v, w."""

    t: np.ndarray
    pose: np.ndarray
    v: np.ndarray
    w: np.ndarray
    path: np.ndarray          # the planned polyline (M, 2)
    waypoints: np.ndarray     # in tour order, start first

    @property
    def length_m(self) -> float:
        return float(np.sum(np.hypot(np.diff(self.pose[:, 0]), np.diff(self.pose[:, 1]))))


def traversable(world: OccupancyGrid, clearance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(mask, clearance in metres): free cells whose distance to any non-free cell is >= clearance_m."""
    free = world.free_mask()
    # The map border is an obstacle too (the distance transform would treat beyond it as free).
    padded = np.pad(free, 1, constant_values=False)
    clear = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * world.resolution - 0.5 * world.resolution
    return free & (clear >= clearance_m), clear


def coverage_waypoints(world: OccupancyGrid, trav: np.ndarray, clear: np.ndarray, spacing_m: float,
                       max_count: int, start: np.ndarray | None = None) -> np.ndarray:
    """Farthest-point sampling of the largest traversable region, starting at its most open cell."""
    lab, n = ndimage.label(trav)
    if n == 0:
        raise InputError("the world has no free space wide enough for the robot")
    sizes = np.bincount(lab.ravel())[1:]
    region = lab == (int(np.argmax(sizes)) + 1)
    rows, cols = np.nonzero(region)
    pts = world.cell_to_world(np.stack([cols + 0.5, rows + 0.5], axis=1))
    # Prefer open places (room middles) over corridor edges: penalise low clearance a little.
    open_bonus = np.minimum(clear[rows, cols], 1.0)
    first = int(np.argmax(open_bonus)) if start is None else int(np.argmin(np.hypot(*(pts - start).T)))
    chosen = [first]
    dmin = np.hypot(*(pts - pts[first]).T)
    while len(chosen) < max_count:
        score = np.minimum(dmin, 2 * spacing_m) + 0.5 * open_bonus
        k = int(np.argmax(score))
        if dmin[k] < spacing_m:
            break
        chosen.append(k)
        dmin = np.minimum(dmin, np.hypot(*(pts - pts[k]).T))
    return pts[chosen]


class _CoarseGraph:
    """Coarse nodes on the traversable fine grid, with line-of-sight edges."""

    def __init__(self, world: OccupancyGrid, trav: np.ndarray, clear: np.ndarray) -> None:
        self.world, self.trav = world, trav
        f = max(1, round(0.1 / world.resolution))
        h, w = trav.shape
        hc, wc = -(-h // f), -(-w // f)
        pad = np.zeros((hc * f, wc * f), dtype=bool)
        pad[:h, :w] = trav
        cl = np.full((hc * f, wc * f), -1.0)
        cl[:h, :w] = np.where(trav, clear, -1.0)
        # Representative fine cell per block: the most open traversable one.
        blocks = cl.reshape(hc, f, wc, f).transpose(0, 2, 1, 3).reshape(hc, wc, f * f)
        best = blocks.argmax(axis=2)
        ok = blocks.max(axis=2) >= 0
        br, bc = np.divmod(best, f)
        rr = np.arange(hc)[:, None] * f + br
        cc = np.arange(wc)[None, :] * f + bc
        self.node_id = np.full((hc, wc), -1, dtype=np.int64)
        self.node_id[ok] = np.arange(int(ok.sum()))
        self.node_rc = np.stack([rr[ok], cc[ok]], axis=1)
        self.node_xy = world.cell_to_world(np.stack([cc[ok] + 0.5, rr[ok] + 0.5], axis=1))
        src, dst, wts = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a = self.node_id[max(0, -dr):hc - max(0, dr), max(0, -dc):wc - max(0, dc)]
            b = self.node_id[max(0, dr):hc + min(0, dr) or None, max(0, dc):wc + min(0, dc) or None]
            both = (a >= 0) & (b >= 0)
            a, b = a[both], b[both]
            good = self.line_of_sight(self.node_xy[a], self.node_xy[b])
            a, b = a[good], b[good]
            d = np.hypot(*(self.node_xy[a] - self.node_xy[b]).T)
            src += [a, b]
            dst += [b, a]
            wts += [d, d]
        n = len(self.node_xy)
        self.graph = coo_matrix((np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))),
                                shape=(n, n)).tocsr()

    def line_of_sight(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Vectorised: True where the segments p->q stay on traversable cells (sampled at res/3)."""
        p = np.atleast_2d(p)
        q = np.atleast_2d(q)
        length = np.hypot(*(q - p).T)
        steps = max(2, math.ceil(float(length.max(initial=0.0)) / (self.world.resolution / 3)) + 1)
        s = np.linspace(0.0, 1.0, steps)
        pts = p[:, None, :] + (q - p)[:, None, :] * s[None, :, None]
        cr = np.floor(self.world.world_to_cell(pts.reshape(-1, 2))).astype(np.int64)
        h, w = self.trav.shape
        inside = (cr[:, 0] >= 0) & (cr[:, 0] < w) & (cr[:, 1] >= 0) & (cr[:, 1] < h)
        ok = np.zeros(cr.shape[0], dtype=bool)
        ok[inside] = self.trav[cr[inside, 1], cr[inside, 0]]
        return ok.reshape(p.shape[0], steps).all(axis=1)

    def nearest_node(self, xy: np.ndarray) -> int:
        return int(np.argmin(np.hypot(*(self.node_xy - xy).T)))


def _tour(dist: np.ndarray) -> list[int]:
    """Closed tour from node 0: nearest neighbour, then 2-opt."""
    n = dist.shape[0]
    order = [0]
    left = set(range(1, n))
    while left:
        last = order[-1]
        nxt = min(left, key=lambda j: (dist[last, j], j))
        order.append(nxt)
        left.remove(nxt)
    order.append(0)
    improved = True
    while improved:
        improved = False
        for i in range(1, len(order) - 2):
            for j in range(i + 1, len(order) - 1):
                a, b, c, d = order[i - 1], order[i], order[j], order[j + 1]
                if dist[a, c] + dist[b, d] < dist[a, b] + dist[c, d] - 1e-9:
                    order[i:j + 1] = order[i:j + 1][::-1]
                    improved = True
    return order


def plan_tour(world: OccupancyGrid, params: PlannerParams, waypoints: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(path polyline (M, 2), waypoints in tour order). Unreachable waypoints are skipped."""
    trav, clear = traversable(world, params.robot_radius_m + params.margin_m)
    if waypoints is None or len(waypoints) == 0:
        waypoints = coverage_waypoints(world, trav, clear, params.waypoint_spacing_m, params.max_waypoints)
    graph = _CoarseGraph(world, trav, clear)
    if len(graph.node_xy) == 0:
        raise InputError("the world has no free space wide enough for the robot")
    nodes = np.array([graph.nearest_node(p) for p in waypoints])
    dist, pred = dijkstra(graph.graph, directed=False, indices=nodes, return_predecessors=True)
    d = dist[:, nodes]
    # Keep the waypoints reachable from the first one (one connected region).
    reach = np.isfinite(d[0])
    if reach.sum() < 2:
        # The first waypoint may sit in a pocket; start from the best-connected one instead.
        k = int(np.argmax(np.isfinite(d).sum(axis=1)))
        reach = np.isfinite(d[k])
        order0 = [k] + [i for i in range(len(nodes)) if i != k and reach[i]]
    else:
        order0 = [i for i in range(len(nodes)) if reach[i]]
    if len(order0) < 2:
        raise InputError("the world has fewer than two reachable places: nothing to drive")
    sub = d[np.ix_(order0, order0)]
    tour = [order0[i] for i in _tour(sub)]
    pieces = [graph.node_xy[nodes[tour[0]]][None, :]]
    for a, b in itertools.pairwise(tour):
        # pred[a] is rooted at nodes[a]; walk back from nodes[b]. Each leg is shortened on its own,
        # so an excursion into a room is never cut off by the way back through the same door.
        chain = []
        v = int(nodes[b])
        while v != int(nodes[a]) and v >= 0:
            chain.append(v)
            v = int(pred[a, v])
        leg = graph.node_xy[np.array([int(nodes[a])] + chain[::-1])]
        if len(leg) > 1:
            pieces.append(_string_pull(graph, leg)[1:])
    path = np.concatenate(pieces)
    d = np.hypot(*np.diff(path, axis=0).T)
    path = path[np.concatenate([[True], d > 1e-6])]
    return path, waypoints[np.array(tour)]


def _string_pull(graph: _CoarseGraph, raw: np.ndarray) -> np.ndarray:
    """Greedy shortcutting: from each kept vertex, go to the last vertex before sight is lost."""
    keep = [0]
    i = 0
    n = len(raw)
    while i < n - 1:
        j = i + 1
        # Test a batch of candidates at once; stop at the first one out of sight.
        while j < n - 1:
            cand = np.arange(j + 1, min(j + 33, n))
            vis = graph.line_of_sight(np.repeat(raw[i][None, :], len(cand), axis=0), raw[cand])
            blocked = np.nonzero(~vis)[0]
            if blocked.size:
                j = int(cand[blocked[0]]) - 1
                break
            j = int(cand[-1])
        keep.append(j)
        i = j
    return raw[np.array(keep)]


def drive(path: np.ndarray, params: PlannerParams, duration_s: float | None = None,
          waypoints: np.ndarray | None = None) -> Trajectory:
    """Drives the closed path with a pure-pursuit controller; with `duration_s` the tour is driven
    back and forth until that time (and cut there). Deterministic: no randomness."""
    limit = params.max_duration_s if duration_s is None else float(duration_s)
    if duration_s is not None and duration_s <= 0:
        raise InputError(f"--duration must be positive, got {duration_s}")
    dt = params.dt_s
    seg0 = path[1] - path[0]
    x, y = float(path[0, 0]), float(path[0, 1])
    th = math.atan2(seg0[1], seg0[0])
    v = w = 0.0
    ts, poses, vs, ws = [0.0], [(x, y, th)], [0.0], [0.0]
    step = 0
    max_steps = round(limit / dt)
    leg_index = 0
    while step < max_steps:
        poly = path[::-1] if leg_index % 2 == 1 else path   # back and forth over the closed tour
        seglen = np.hypot(*np.diff(poly, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seglen)])
        total = float(cum[-1])
        # Corner speeds: slow for sharp turns so the robot can rotate without overshooting.
        turn = np.zeros(len(poly))
        if len(poly) > 2:
            hd = np.arctan2(np.diff(poly[:, 1]), np.diff(poly[:, 0]))
            turn[1:-1] = np.abs((np.diff(hd) + np.pi) % (2 * np.pi) - np.pi)
        v_corner = params.cruise_speed_mps * np.clip(1.0 - turn / (0.5 * np.pi), 0.05, 1.0)
        v_corner[-1] = 0.0
        # Sharp corners (cusps where the tour turns back): the lookahead may not pass one before the
        # robot has reached it, or the goal point would fold back onto the robot.
        sharp = [j for j in range(1, len(poly) - 1) if turn[j] > 1.0]
        # Plain lists: the control loop runs 100 times per simulated second.
        pxl, pyl = poly[:, 0].tolist(), poly[:, 1].tolist()
        cuml, segl, vcl = cum.tolist(), seglen.tolist(), v_corner.tolist()
        n_pts = len(pxl)
        cusp = 0
        s = 0.0
        seg = 0
        turning = False
        while step < max_steps:
            # Progress: project onto the current and next segments. It may step back a little (the
            # robot still rolls while it turns at a corner) but never jumps to a far segment.
            best_s, best_d, bseg = s, float("inf"), seg
            # Never project past a pending cusp (the way back runs beside the way in).
            k_end = min(seg + 3, n_pts - 1, sharp[cusp] if cusp < len(sharp) else n_pts - 1)
            for k in range(seg, max(k_end, seg + 1)):
                ax_, ay_ = pxl[k], pyl[k]
                abx, aby = pxl[k + 1] - ax_, pyl[k + 1] - ay_
                L2 = abx * abx + aby * aby
                u = 0.0 if L2 == 0 else min(1.0, max(0.0, ((x - ax_) * abx + (y - ay_) * aby) / L2))
                dd = (x - ax_ - u * abx) ** 2 + (y - ay_ - u * aby) ** 2
                sk = cuml[k] + u * segl[k]
                if dd < best_d - 1e-12 and sk >= s - 0.5 and (k == seg or dd < 0.25):
                    best_d, best_s, bseg = dd, sk, k
            if best_d < float("inf"):
                s, seg = best_s, bseg
            remaining = total - s
            if remaining < 0.03 and abs(v) < 0.02:
                break
            while cusp < len(sharp) and (cuml[sharp[cusp]] <= s + 0.02 or
                                         math.hypot(pxl[sharp[cusp]] - x, pyl[sharp[cusp]] - y) < 0.06):
                # Past a cusp the way back overlaps the way in: never project onto the way in again.
                seg = max(seg, sharp[cusp])
                s = max(s, cuml[sharp[cusp]])
                cusp += 1
            la = min(total, s + params.lookahead_m)
            if cusp < len(sharp):
                la = min(la, cuml[sharp[cusp]])
            k = seg
            while k < n_pts - 2 and cuml[k + 1] <= la:
                k += 1
            u = (la - cuml[k]) / segl[k] if segl[k] > 0 else 0.0
            gx, gy = pxl[k] + u * (pxl[k + 1] - pxl[k]), pyl[k] + u * (pyl[k + 1] - pyl[k])
            alpha = (math.atan2(gy - y, gx - x) - th + math.pi) % (2 * math.pi) - math.pi
            dist_goal = math.hypot(gx - x, gy - y)
            # Speed limit from the next corners within braking range.
            v_lim = params.cruise_speed_mps
            for j in range(seg + 1, min(seg + 4, n_pts)):
                dj = max(0.0, cuml[j] - s)
                v_lim = min(v_lim, math.sqrt(vcl[j] ** 2 + 2 * params.max_accel_mps2 * 0.8 * dj))
            # Rotate in place when far off the path direction, until nearly aligned (hysteresis).
            if abs(alpha) > 0.7 or (turning and abs(alpha) > 0.12):
                turning = True
                v_t = 0.0
                w_t = math.copysign(params.max_turn_rate_rps, alpha) * min(1.0, abs(alpha) / 0.7)
            else:
                turning = False
                kappa = 2.0 * math.sin(alpha) / max(dist_goal, 0.05)
                v_t = min(v_lim, params.max_turn_rate_rps / max(abs(kappa), 1e-9))
                v_t *= max(0.0, math.cos(alpha))
                w_t = v_t * kappa
                if remaining < 0.03:
                    v_t, w_t = 0.0, 0.0
            dv = max(-params.max_accel_mps2 * dt, min(params.max_accel_mps2 * dt, v_t - v))
            dw = max(-params.max_ang_accel_rps2 * dt, min(params.max_ang_accel_rps2 * dt, w_t - w))
            v += dv
            w += dw
            w = max(-params.max_turn_rate_rps, min(params.max_turn_rate_rps, w))
            # Exact unicycle integration over dt.
            if abs(w) > 1e-9:
                x += v / w * (math.sin(th + w * dt) - math.sin(th))
                y -= v / w * (math.cos(th + w * dt) - math.cos(th))
            else:
                x += v * dt * math.cos(th)
                y += v * dt * math.sin(th)
            th = (th + w * dt + math.pi) % (2 * math.pi) - math.pi
            step += 1
            ts.append(step * dt)
            poses.append((x, y, th))
            vs.append(v)
            ws.append(w)
        leg_index += 1
        if duration_s is None:
            break
    t = np.array(ts)
    return Trajectory(t, np.array(poses), np.array(vs), np.array(ws), path,
                      np.zeros((0, 2)) if waypoints is None else waypoints)
