"""Ray casting and the LiDAR / iToF models on small synthetic worlds with known geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rangeslam.sim.raycast import RayCaster, march_reference
from rangeslam.sim.sensors import Itof, ItofParams, Lidar, LidarParams, multipath_map
from rangeslam.sim.worlds import OccupancyGrid

RES = 0.05


def box_world(width_m: float, height_m: float, boxes: list[tuple[float, float, float, float]] = ()) -> OccupancyGrid:
    """Free interior [0, w] x [0, h] (world metres), 0.1 m walls outside it; extra solid boxes."""
    wc, hc = round(width_m / RES) + 4, round(height_m / RES) + 4
    g = np.full((hc, wc), 100, dtype=np.int8)
    g[2:-2, 2:-2] = 0
    for x0, y0, x1, y1 in boxes:
        g[2 + round(y0 / RES):2 + round(y1 / RES), 2 + round(x0 / RES):2 + round(x1 / RES)] = 100
    return OccupancyGrid(g, RES, (-2 * RES, -2 * RES, 0.0))


def exact_box_range(x: float, y: float, a: float, w: float, h: float) -> float:
    c, s = math.cos(a), math.sin(a)
    tx = (w - x) / c if c > 1e-12 else (-x / c if c < -1e-12 else math.inf)
    ty = (h - y) / s if s > 1e-12 else (-y / s if s < -1e-12 else math.inf)
    return min(tx, ty)


def test_raycast_is_exact_in_a_box_and_matches_marching() -> None:
    world = box_world(8.0, 5.0)
    rc = RayCaster(world)
    ang = np.linspace(-math.pi, math.pi, 721)
    hits = rc.cast(np.full_like(ang, 2.3), np.full_like(ang, 1.7), ang, 20.0)
    expect = np.array([exact_box_range(2.3, 1.7, a, 8.0, 5.0) for a in ang])
    np.testing.assert_allclose(hits.range_m, expect, atol=1e-6)
    # An irregular world against slow fixed-step marching.
    world2 = box_world(6.0, 6.0, [(1.0, 1.0, 1.7, 2.3), (3.3, 4.0, 3.45, 5.2), (4.1, 0.5, 5.0, 1.4)])
    rc2 = RayCaster(world2)
    rng = np.random.default_rng(3)
    for _ in range(40):
        x, y, a = rng.uniform(0.2, 0.9), rng.uniform(2.5, 5.8), rng.uniform(-math.pi, math.pi)
        got = rc2.cast(np.array([x]), np.array([y]), np.array([a]), 10.0).range_m[0]
        assert got == pytest.approx(march_reference(world2, x, y, a, 10.0), abs=RES / 20 + 1e-9)
    # Beyond max range: no hit.
    assert np.isinf(rc.cast(np.array([0.5]), np.array([0.5]), np.array([0.0]), 3.0).range_m[0])


def test_lidar_ranges_equal_the_wall_distance_within_noise() -> None:
    w, h = 9.0, 6.0
    world = box_world(w, h)
    p = LidarParams(dropout_prob=0.0)
    lidar = Lidar(p, RayCaster(world), np.random.default_rng(5))
    pose = np.array([[3.1, 2.2, 0.4]])
    scans = lidar.simulate(np.array([0.0]), np.array([0.0, 1.0]), np.repeat(pose, 2, axis=0))
    r = scans.range_m[0]
    ang = 0.4 + lidar.angles
    expect = np.array([exact_box_range(3.1, 2.2, a, w, h) for a in ang])
    sigma = p.range_sigma_m + p.range_sigma_per_m * expect
    valid = r > 0
    assert valid.mean() > 0.97                      # only grazing beams into the corners drop
    err = (r - expect)[valid]
    assert np.all(np.abs(err) <= 5 * sigma[valid] + 0.001)
    assert abs(np.mean(err)) < 0.002                  # unbiased
    assert 0.5 < np.std(err / sigma[valid]) < 1.5     # noise of the stated size
    assert np.all(np.abs(r[valid] * 1000 - np.round(r[valid] * 1000)) < 1e-6)   # mm quantised
    assert len(r) == 450 and lidar.p.angle_increment_rad == pytest.approx(2 * math.pi / 450)


def test_lidar_drops_grazing_returns() -> None:
    # A long corridor seen from one end: the side walls are hit at grazing incidence far away.
    world = box_world(30.0, 1.2)
    p = LidarParams(dropout_prob=0.0, max_range_m=12.0)
    lidar = Lidar(p, RayCaster(world), np.random.default_rng(1))
    pose = np.array([[0.5, 0.6, 0.0]] * 2)
    scans = lidar.simulate(np.zeros(20), np.array([0.0, 1.0]), pose)
    ang = lidar.angles
    # Side-wall hits at incidence > grazing_full_deg never come back; head-on ones always do.
    inc = np.degrees(np.arccos(np.abs(np.sin(ang))))    # incidence on the y walls
    side = (np.abs(np.sin(ang)) > 1e-3) & (np.cos(ang) > 0)   # forward: the side walls, not the near end
    dist = np.abs(0.6 / np.sin(ang[side]))
    graze = side.copy()
    graze[side] = (inc[side] > p.grazing_full_deg) & (dist < 11.0)
    assert graze.sum() >= 3
    assert (scans.range_m[:, graze] == 0).all()
    steep = side & (inc < 60.0)
    assert (scans.range_m[:, steep] > 0).mean() > 0.99


def _itof_frame(world: OccupancyGrid, pose: tuple[float, float, float], **kw: float) -> tuple[Itof, np.ndarray, np.ndarray]:
    p = ItofParams(invalid_prob=0.0, **kw)
    cam = Itof(p, RayCaster(world), np.random.default_rng(2))
    poses = np.array([pose, pose])
    s = cam.simulate(np.array([0.0]), np.array([0.0, 1.0]), poses)
    return cam, s.range_m[0], s.amplitude[0]


def test_itof_ghosts_beyond_the_unambiguous_range() -> None:
    # A wide hall, the far wall 8.4 m ahead: it appears at 8.4 - 7.49 m with a tiny amplitude.
    world = box_world(9.0, 8.0)
    cam, r, amp = _itof_frame(world, (0.6, 4.0, 0.0), fov_deg=30.0)
    ru = cam.p.unambiguous_range_m
    assert ru == pytest.approx(7.4948, abs=1e-3)
    centre = np.abs(cam.angles) < math.radians(5.0)
    ghost = 8.4 / np.cos(cam.angles[centre]) - ru
    assert (r[centre] > 0).all()
    # Low amplitude means large noise (sigma ~ 0.06 m here): check the mean and a 4-sigma band.
    assert np.mean(r[centre] - ghost) == pytest.approx(0.0, abs=0.03)
    np.testing.assert_allclose(r[centre], ghost, atol=0.25)
    # A real surface that near would return ~1000 / ghost^2; the ghost is ~80 times weaker.
    assert (amp[centre] < 20.0).all()
    assert (amp[centre] < 0.02 * cam.p.amplitude_1m / ghost ** 2).all()


def test_itof_flying_pixels_at_depth_edges() -> None:
    # A box 2 m in front of a wall 4 m away: the edge columns mix both and land in between.
    world = box_world(5.0, 6.0, [(2.4, 2.7, 2.9, 3.3)])
    pose = (0.4, 3.0, 0.0)
    _cam, r, _ = _itof_frame(world, pose, fov_deg=40.0, columns=200, multipath_gain_m=0.0)
    fg, bg = 2.0, 4.6
    between = (r > fg + 0.25) & (r < bg / 1.0 - 0.5) & (r > 0)
    # Columns fully on the box or the wall read near their surfaces; a few in-between ones exist.
    assert 2 <= between.sum() <= 12
    idx = np.nonzero(between)[0]
    edge_cols = np.nonzero(np.abs(np.diff((r > 0) & (r < 2.2))) > 0)[0]
    assert all(np.min(np.abs(edge_cols - i)) <= 3 for i in idx)
    # Without the pixel footprint (one ray per column) there are none.
    _, r1, _ = _itof_frame(world, pose, fov_deg=40.0, columns=200, multipath_gain_m=0.0, subpixels=1)
    assert (((r1 > fg + 0.25) & (r1 < bg - 0.5)).sum()) == 0


def test_itof_noise_grows_with_distance_and_multipath_biases_corners() -> None:
    world = box_world(7.0, 7.0)
    p = ItofParams(invalid_prob=0.0, multipath_gain_m=0.0, fov_deg=10.0, columns=8, subpixels=1)
    for dist, lo, hi in ((1.0, 0.005, 0.02), (5.0, 0.03, 0.09)):
        cam = Itof(p, RayCaster(world), np.random.default_rng(4))
        pose = np.array([[7.0 - dist, 3.5, 0.0]] * 2)
        s = cam.simulate(np.zeros(300), np.array([0.0, 1.0]), pose)
        centre = s.range_m[:, 3:5]
        sd = np.std(centre - s.true_range_m[:, 3:5])
        assert lo < sd < hi
        assert np.mean(s.amplitude[:, 3:5]) == pytest.approx(1000.0 / dist ** 2, rel=0.1)
    mp = multipath_map(RayCaster(world), 1.0)
    # The cell in front of a corner faces the other wall; the middle of a wall faces open space.
    corner = mp[2, 2 + 0] if mp[2, 2] > 0 else mp[3, 3]
    wall_mid = mp[2, 70]
    assert corner > 0.2 and wall_mid < 0.05
