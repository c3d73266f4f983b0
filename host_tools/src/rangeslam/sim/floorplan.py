"""Procedural floor plans: apartments (40-120 m2) and office floors, deterministic per seed.

A plan is a set of axis-aligned rooms (a corridor is a room made of several rectangles). It is
rasterised as a label image; walls are drawn where labels change (thin inside, thick on the outside),
doors are cut into shared walls (a spanning tree of the room adjacency plus a few extra doors, so
the robot can drive loops), and an optional furniture layer is added to the full world only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ..errors import InputError
from .worlds import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

RESOLUTION_M = 0.05
MARGIN_M = 1.0
INNER_WALL_M = 0.10
OUTER_WALL_M = 0.20
DOOR_CLEAR_M = 0.30          # door edge to the nearest perpendicular wall
ROBOT_CLEARANCE_M = 0.33     # furniture must leave this much clearance on the robot's routes
KINDS = ("apartment", "office")


@dataclass
class Room:
    name: str
    rects: list[tuple[float, float, float, float]]   # (x0, y0, x1, y1) in metres, plan frame
    kind: str = "room"

    @property
    def area_m2(self) -> float:
        return sum((r[2] - r[0]) * (r[3] - r[1]) for r in self.rects)

    @property
    def centre(self) -> tuple[float, float]:
        r = max(self.rects, key=lambda q: (q[2] - q[0]) * (q[3] - q[1]))
        return (0.5 * (r[0] + r[2]), 0.5 * (r[1] + r[3]))


@dataclass
class Door:
    a: int
    b: int
    x: float            # centre, world frame
    y: float
    axis: int           # 0: the wall runs along y (door crossed in x); 1: the wall runs along x
    width_m: float


@dataclass
class FloorPlan:
    """Walls-only map, the full world (walls + furniture), rooms and doors, one waypoint per room."""

    kind: str
    seed: int
    walls: OccupancyGrid
    full: OccupancyGrid
    rooms: list[Room]
    doors: list[Door]
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    furniture_count: int = 0

    @property
    def floor_area_m2(self) -> float:
        return float(sum(r.area_m2 for r in self.rooms))


# Offices built to a requested size: the ring-corridor layout needs a depth of about 15 m.
OFFICE_AREA_RANGE_M2 = (400.0, 5000.0)


def generate(kind: str, seed: int, *, furniture: bool = False, area_m2: float | None = None) -> FloorPlan:
    """A floor plan of `kind` ('apartment' or 'office'); the same (kind, seed, area) gives the same plan.

    area_m2 (offices only): the footprint to build, in OFFICE_AREA_RANGE_M2; None draws it (about
    420-880 m^2)."""
    if kind not in KINDS:
        raise InputError(f"unknown procedural world '{kind}' (choose from {', '.join(KINDS)})")
    if area_m2 is not None:
        lo, hi = OFFICE_AREA_RANGE_M2
        if kind != "office":
            raise InputError(f"a floor area can only be asked of an office, not of '{kind}'")
        if not lo <= area_m2 <= hi:
            raise InputError(f"office floor area {area_m2:g} m^2 is outside [{lo:g}, {hi:g}]")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, KINDS.index(kind), 7]))
    rooms = _apartment_rooms(rng) if kind == "apartment" else _office_rooms(rng, area_m2)
    return _build(kind, int(seed), rooms, rng, furniture)


# --- layouts ---------------------------------------------------------------------------------------

def _snap(v: float) -> float:
    return round(v / RESOLUTION_M) * RESOLUTION_M


def _apartment_rooms(rng: np.random.Generator) -> list[Room]:
    for _ in range(50):
        area = rng.uniform(40.0, 120.0)
        aspect = rng.uniform(1.1, 1.8)
        w = _snap(math.sqrt(area * aspect))
        h = _snap(area / w)
        target = int(np.clip(round(area / 15.0) + 1, 3, 9))
        leaves = [(0.0, 0.0, w, h)]
        while len(leaves) < target:
            leaves.sort(key=lambda r: -(r[2] - r[0]) * (r[3] - r[1]))
            for i, (x0, y0, x1, y1) in enumerate(leaves):
                horiz = (x1 - x0) >= (y1 - y0)
                span = (x1 - x0) if horiz else (y1 - y0)
                if span < 2 * 2.4:
                    continue
                cut = _snap((x0 if horiz else y0) + span * rng.uniform(0.35, 0.65))
                a, b = ((x0, y0, cut, y1), (cut, y0, x1, y1)) if horiz else ((x0, y0, x1, cut), (x0, cut, x1, y1))
                leaves[i:i + 1] = [a, b]
                break
            else:
                break
        # Sometimes an L-shaped flat: drop a corner room when the rest stays connected and big enough.
        if len(leaves) >= 5 and rng.uniform() < 0.4:
            corners = [i for i, r in enumerate(leaves)
                       if (r[0] == 0.0 or r[2] == w) and (r[1] == 0.0 or r[3] == h)]
            i = corners[int(rng.integers(len(corners)))] if corners else -1
            rest = [r for k, r in enumerate(leaves) if k != i]
            if i >= 0 and sum((r[2] - r[0]) * (r[3] - r[1]) for r in rest) >= 40.0 and _connected(rest):
                leaves = rest
        total = sum((r[2] - r[0]) * (r[3] - r[1]) for r in leaves)
        if 40.0 <= total <= 120.0 and _connected(leaves):
            leaves.sort(key=lambda r: -(r[2] - r[0]) * (r[3] - r[1]))
            names = ["living"] + [f"room{k}" for k in range(1, len(leaves))]
            return [Room(n, [r]) for n, r in zip(names, leaves)]
    raise RuntimeError("apartment layout did not converge")  # not reachable with the ranges above


def _office_rooms(rng: np.random.Generator, area_m2: float | None = None) -> list[Room]:
    length = _snap(rng.uniform(28.0, 42.0))
    depth = _snap(rng.uniform(15.0, 21.0))
    if area_m2 is not None:  # same draws, then the footprint scaled to the area (aspect kept >= 1)
        depth = _snap(min(max(math.sqrt(area_m2 / 2.0), 15.0), 40.0))
        length = _snap(area_m2 / depth)
    cw = _snap(rng.uniform(1.6, 2.2))          # corridor width
    d1 = _snap(rng.uniform(4.0, 5.5))          # office row depths
    d2 = _snap(rng.uniform(4.0, 5.5))
    a = _snap(rng.uniform(3.5, 5.0))           # end-zone depth
    yb, yt = d1, depth - d2                    # the ring corridor spans y in [yb, yt]
    rooms: list[Room] = [Room("corridor", [(a, yb, length - a, yb + cw), (a, yt - cw, length - a, yt),
                                           (a, yb, a + cw, yt), (length - a - cw, yb, length - a, yt)],
                              kind="corridor")]

    def row(x0: float, x1: float, y0: float, y1: float, prefix: str, horiz: bool) -> None:
        pos = x0 if horiz else y0
        end = x1 if horiz else y1
        k = 0
        while end - pos > 1e-6:
            width = _snap(rng.uniform(6.0, 9.0) if rng.uniform() < 0.2 else rng.uniform(3.0, 5.0))
            if end - pos - width < 3.0:
                width = end - pos
            r = (pos, y0, pos + width, y1) if horiz else (x0, pos, x1, pos + width)
            rooms.append(Room(f"{prefix}{k}", [r]))
            pos += width
            k += 1

    row(a, length - a, 0.0, yb, "south", True)
    row(a, length - a, yt, depth, "north", True)
    row(0.0, a, 0.0, depth, "west", False)
    row(length - a, length, 0.0, depth, "east", False)
    row(a + cw, length - a - cw, yb + cw, yt - cw, "core", True)
    return rooms


def _touch(r: tuple[float, float, float, float], q: tuple[float, float, float, float]
           ) -> tuple[int, float, float, float] | None:
    """A shared wall of two rectangles: (axis, line, lo, hi), or None."""
    eps = 1e-6
    for axis in (0, 1):
        lo_i, hi_i = (1, 3) if axis == 0 else (0, 2)
        a0, a1 = (0, 2) if axis == 0 else (1, 3)
        for line in (r[a1],):
            if abs(line - q[a0]) < eps:
                lo, hi = max(r[lo_i], q[lo_i]), min(r[hi_i], q[hi_i])
                if hi - lo > eps:
                    return axis, line, lo, hi
        if abs(r[a0] - q[a1]) < eps:
            lo, hi = max(r[lo_i], q[lo_i]), min(r[hi_i], q[hi_i])
            if hi - lo > eps:
                return axis, r[a0], lo, hi
    return None


def _connected(rects: list[tuple[float, float, float, float]]) -> bool:
    seen = {0}
    todo = [0]
    while todo:
        i = todo.pop()
        for j in range(len(rects)):
            if j not in seen and _touch(rects[i], rects[j]) is not None:
                seen.add(j)
                todo.append(j)
    return len(seen) == len(rects)


# --- rasterisation ----------------------------------------------------------------------------------

def _build(kind: str, seed: int, rooms: list[Room], rng: np.random.Generator, furniture: bool) -> FloorPlan:
    res = RESOLUTION_M
    xmax = max(r[2] for room in rooms for r in room.rects)
    ymax = max(r[3] for room in rooms for r in room.rects)
    wc = round((xmax + 2 * MARGIN_M) / res)
    hc = round((ymax + 2 * MARGIN_M) / res)
    m = round(MARGIN_M / res)
    label = np.full((hc, wc), -1, dtype=np.int32)
    for k, room in enumerate(rooms):
        for (x0, y0, x1, y1) in room.rects:
            label[m + round(y0 / res):m + round(y1 / res), m + round(x0 / res):m + round(x1 / res)] = k

    # Walls where labels change: both cells beside a change (0.10 m), thicker towards the outside.
    wall = np.zeros_like(label, dtype=bool)
    dx = label[:, 1:] != label[:, :-1]
    dy = label[1:, :] != label[:-1, :]
    wall[:, 1:] |= dx
    wall[:, :-1] |= dx
    wall[1:, :] |= dy
    wall[:-1, :] |= dy
    inside = label >= 0
    near_outside = ndimage.binary_dilation(~inside, iterations=round(OUTER_WALL_M / 2 / res))
    near_inside = ndimage.binary_dilation(inside, iterations=round(OUTER_WALL_M / 2 / res))
    wall |= near_outside & near_inside

    # Doors: every room reaches the others (random spanning tree over the shared walls), plus loops.
    pairs = []
    for i in range(len(rooms)):
        for j in range(i + 1, len(rooms)):
            best = None
            for r in rooms[i].rects:
                for q in rooms[j].rects:
                    t = _touch(r, q)
                    if t is not None and t[3] - t[2] >= 0.9 + 2 * DOOR_CLEAR_M and (best is None or t[3] - t[2] > best[3] - best[2]):
                        best = t
            if best is not None:
                pairs.append((i, j, best))
    order = rng.permutation(len(pairs))
    corridor = [k for k, room in enumerate(rooms) if room.kind == "corridor"]
    # Office rooms open onto the corridor first; the rest join through a neighbour.
    ranked = sorted(order, key=lambda k: 0 if (pairs[k][0] in corridor or pairs[k][1] in corridor) else 1)
    parent = list(range(len(rooms)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    chosen = []
    for k in ranked:
        i, j, _ = pairs[k]
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[ri] = rj
            chosen.append(k)
        elif rng.uniform() < (0.25 if kind == "apartment" else 0.12):
            chosen.append(k)
    if len({find(i) for i in range(len(rooms))}) != 1:
        raise RuntimeError("floor plan rooms are not connected")  # layouts above are connected by design

    ox, oy = -MARGIN_M, -MARGIN_M   # plan (0, 0) sits at world (0, 0)
    doors: list[Door] = []
    for k in sorted(chosen):
        i, j, (axis, line, lo, hi) = pairs[k]
        width = _snap(rng.uniform(0.85, 1.0))
        c = _snap(rng.uniform(lo + DOOR_CLEAR_M + width / 2, hi - DOOR_CLEAR_M - width / 2))
        half_t = 2 * res + 1e-9
        if axis == 0:   # wall is the vertical line x = line
            xs, xe, ys, ye = line - half_t, line + half_t, c - width / 2, c + width / 2
            door = Door(i, j, line, c, 0, width)
        else:
            xs, xe, ys, ye = c - width / 2, c + width / 2, line - half_t, line + half_t
            door = Door(i, j, c, line, 1, width)
        c0, c1 = m + round(xs / res), m + round(xe / res)
        r0, r1 = m + round(ys / res), m + round(ye / res)
        wall[r0:r1, c0:c1] &= ~inside[r0:r1, c0:c1]
        doors.append(door)

    walls_grid = np.full(label.shape, UNKNOWN, dtype=np.int8)
    walls_grid[inside] = FREE
    walls_grid[wall] = OCCUPIED
    walls = OccupancyGrid(walls_grid, res, (ox, oy, 0.0))
    full_grid = walls_grid.copy()
    count = 0
    if furniture:
        count = _furnish(full_grid, label, rooms, doors, kind, rng, m)
    full = OccupancyGrid(full_grid, res, (ox, oy, 0.0))
    plan = FloorPlan(kind, seed, walls, full, rooms, doors, furniture_count=count)
    plan.waypoints = _room_waypoints(full, label, rooms)
    return plan


def _traversable(grid: np.ndarray) -> np.ndarray:
    free = grid == FREE
    clear = ndimage.distance_transform_edt(free) * RESOLUTION_M - RESOLUTION_M / 2
    return free & (clear >= ROBOT_CLEARANCE_M)


def _room_waypoints(full: OccupancyGrid, label: np.ndarray, rooms: list[Room]) -> np.ndarray:
    """Per room, the traversable cell of the most clearance near its centre (corridors: several)."""
    free = full.grid == FREE
    clear = ndimage.distance_transform_edt(free) * RESOLUTION_M - RESOLUTION_M / 2
    trav = free & (clear >= ROBOT_CLEARANCE_M)
    # Only the main connected region counts (a spot boxed in by furniture is not a place to visit).
    lab, n = ndimage.label(trav)
    if n > 1:
        trav = lab == (int(np.argmax(np.bincount(lab.ravel())[1:])) + 1)
    m = round(MARGIN_M / RESOLUTION_M)
    pts = []
    for k, room in enumerate(rooms):
        targets = [room.centre]
        if room.kind == "corridor":
            targets = [(0.5 * (r[0] + r[2]), 0.5 * (r[1] + r[3])) for r in room.rects]
        rows, cols = np.nonzero(trav & (label == k))
        if rows.size == 0:
            continue
        for cx, cy in targets:
            pc = (cols - m + 0.5) * RESOLUTION_M
            pr = (rows - m + 0.5) * RESOLUTION_M
            score = np.hypot(pc - cx, pr - cy) - 0.5 * np.minimum(clear[rows, cols], 0.8)
            b = int(np.argmin(score))
            pts.append(full.cell_to_world(np.array([[cols[b] + 0.5, rows[b] + 0.5]]))[0])
    return np.array(pts)


# --- furniture ---------------------------------------------------------------------------------------

_APARTMENT_ITEMS = [("bed", (1.9, 2.1), (1.0, 1.6), "wall"), ("sofa", (1.8, 2.4), (0.8, 0.95), "wall"),
                    ("cabinet", (0.8, 2.0), (0.35, 0.6), "wall"), ("table", (0.8, 1.6), (0.7, 0.9), "legs"),
                    ("plant", (0.3, 0.4), (0.3, 0.4), "free")]
_OFFICE_ITEMS = [("desk", (1.2, 1.6), (0.6, 0.8), "panels"), ("cabinet", (0.8, 1.6), (0.4, 0.6), "wall"),
                 ("table", (1.6, 2.6), (0.8, 1.1), "legs"), ("plant", (0.3, 0.4), (0.3, 0.4), "free")]


def _furnish(grid: np.ndarray, label: np.ndarray, rooms: list[Room], doors: list[Door], kind: str,
             rng: np.random.Generator, m: int) -> int:
    """Adds furniture room by room; an item that would cut the robot's routes is not placed."""
    res = RESOLUTION_M
    items = _APARTMENT_ITEMS if kind == "apartment" else _OFFICE_ITEMS
    placed = 0
    for k, room in enumerate(rooms):
        if room.kind == "corridor":
            continue
        x0, y0, x1, y1 = room.rects[0]
        # Keep-clear points: door mouths on this room's side and the room centre.
        keys = []
        for d in doors:
            if k not in (d.a, d.b):
                continue
            for s in (-1.0, 1.0):
                px = d.x + (s * 0.5 if d.axis == 0 else 0.0)
                py = d.y + (s * 0.5 if d.axis == 1 else 0.0)
                if x0 < px < x1 and y0 < py < y1:
                    keys.append((px, py))
        cx, cy = room.centre
        n_items = int(rng.integers(2, 5 if room.area_m2 < 15 else 7))
        for _ in range(n_items):
            _name, (la, lb), (wa, wb), style = items[int(rng.integers(len(items)))]
            length, width = _snap(rng.uniform(la, lb)), _snap(rng.uniform(wa, wb))
            rects = _item_rects(rng, style, length, width, (x0, y0, x1, y1))
            if rects is None:
                continue
            trial = grid.copy()
            ok = True
            for (ax0, ay0, ax1, ay1) in rects:
                c0, c1 = m + round(ax0 / res), m + round(ax1 / res)
                r0, r1 = m + round(ay0 / res), m + round(ay1 / res)
                c1, r1 = max(c1, c0 + 1), max(r1, r0 + 1)
                cell = trial[r0:r1, c0:c1]
                if (label[r0:r1, c0:c1] != k).any() or (cell == OCCUPIED).any() and style != "wall":
                    ok = False
                    break
                cell[...] = OCCUPIED
            if ok and _routes_kept(trial, keys + [(cx, cy)], (x0, y0, x1, y1), m):
                grid[...] = trial
                placed += 1
    return placed


def _item_rects(rng: np.random.Generator, style: str, length: float, width: float,
                room: tuple[float, float, float, float]) -> list[tuple[float, float, float, float]] | None:
    x0, y0, x1, y1 = room
    inset = INNER_WALL_M / 2
    if style == "wall":
        side = int(rng.integers(4))
        horiz = side in (0, 1)
        span = (x1 - x0) if horiz else (y1 - y0)
        if span < length + 0.4:
            return None
        a = _snap(rng.uniform((x0 if horiz else y0) + 0.2, (x1 if horiz else y1) - 0.2 - length))
        if side == 0:
            return [(a, y0 + inset, a + length, y0 + inset + width)]
        if side == 1:
            return [(a, y1 - inset - width, a + length, y1 - inset)]
        if side == 2:
            return [(x0 + inset, a, x0 + inset + width, a + length)]
        return [(x1 - inset - width, a, x1 - inset, a + length)]
    if x1 - x0 < length + 1.2 or y1 - y0 < width + 1.2:
        return None
    ax = _snap(rng.uniform(x0 + 0.6, x1 - 0.6 - length))
    ay = _snap(rng.uniform(y0 + 0.6, y1 - 0.6 - width))
    leg = 0.05
    if style == "legs":
        return [(ax, ay, ax + leg, ay + leg), (ax + length - leg, ay, ax + length, ay + leg),
                (ax, ay + width - leg, ax + leg, ay + width), (ax + length - leg, ay + width - leg, ax + length, ay + width)]
    if style == "panels":
        return [(ax, ay, ax + leg, ay + width), (ax + length - leg, ay, ax + length, ay + width)]
    return [(ax, ay, ax + length, ay + width)]


def _routes_kept(grid: np.ndarray, keys: list[tuple[float, float]],
                 room: tuple[float, float, float, float], m: int) -> bool:
    """True if all keep-clear points of the room lie in one traversable region (checked on a crop)."""
    res = RESOLUTION_M
    x0, y0, x1, y1 = room
    c0, c1 = max(m + round(x0 / res) - 20, 0), min(m + round(x1 / res) + 20, grid.shape[1])
    r0, r1 = max(m + round(y0 / res) - 20, 0), min(m + round(y1 / res) + 20, grid.shape[0])
    trav = _traversable(grid[r0:r1, c0:c1])
    lab, _ = ndimage.label(trav)
    ids = set()
    for px, py in keys:
        c, r = m + int(px / res) - c0, m + int(py / res) - r0
        win = lab[max(r - 3, 0):r + 4, max(c - 3, 0):c + 4]
        vals = win[win > 0]
        if vals.size == 0:
            return False
        ids.add(int(np.bincount(vals).argmax()))
    return len(ids) == 1


def scatter_furniture(world: OccupancyGrid, seed: int, *, per_m2: float = 0.04) -> tuple[OccupancyGrid, int]:
    """Furniture for a loaded map: boxes, table legs and pillars in open free space only (at least
    1.2 m from anything), so the routes of the map stay open. Returns (new map, number of items)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 99, 7]))
    res = world.resolution
    grid = world.grid.copy()
    free = grid == FREE
    clear = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * res
    rows, cols = np.nonzero(clear >= 1.2)
    count = 0
    target = int(free.sum() * res * res * per_m2)
    for _ in range(target * 4):
        if count >= target or rows.size == 0:
            break
        k = int(rng.integers(rows.size))
        r, c = int(rows[k]), int(cols[k])
        if clear[r, c] < 1.2:
            continue
        kind = int(rng.integers(3))
        if kind == 0:     # a box (cabinet, armchair)
            hw, hh = rng.uniform(0.2, 0.5, size=2)
            cells = [(r - int(hh / res), r + int(hh / res) + 1, c - int(hw / res), c + int(hw / res) + 1)]
        elif kind == 1:   # table legs
            hw, hh = rng.uniform(0.3, 0.6, size=2)
            dr, dc = int(hh / res), int(hw / res)
            cells = [(r + a, r + a + 1, c + b, c + b + 1) for a in (-dr, dr) for b in (-dc, dc)]
        else:             # a pillar or plant
            rad = int(rng.uniform(0.1, 0.2) / res)
            cells = [(r - rad, r + rad + 1, c - rad, c + rad + 1)]
        for r0, r1, c0, c1 in cells:
            grid[max(r0, 0):r1, max(c0, 0):c1] = OCCUPIED
        # Nothing else goes near it: recompute the clearance locally.
        free_now = grid == FREE
        win = (slice(max(r - 40, 0), r + 41), slice(max(c - 40, 0), c + 41))
        clear[win] = np.minimum(clear[win], ndimage.distance_transform_edt(free_now[win]) * res)
        count += 1
    return OccupancyGrid(grid, res, world.origin), count
