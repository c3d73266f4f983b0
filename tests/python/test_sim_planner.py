"""Floor plans and the tour: deterministic, furniture only in the full world, collision-free, loops."""

from __future__ import annotations

import numpy as np
import pytest
from rangeslam.errors import InputError
from rangeslam.sim import floorplan, planner


def test_floorplans_are_deterministic_and_sized() -> None:
    a = floorplan.generate("apartment", 11, furniture=True)
    b = floorplan.generate("apartment", 11, furniture=True)
    c = floorplan.generate("apartment", 12, furniture=True)
    np.testing.assert_array_equal(a.full.grid, b.full.grid)
    assert a.full.grid.shape != c.full.grid.shape or (a.full.grid != c.full.grid).any()
    for seed in range(6):
        apt = floorplan.generate("apartment", seed)
        assert 40.0 <= apt.floor_area_m2 <= 120.0
        assert len(apt.rooms) >= 3 and len(apt.doors) >= len(apt.rooms) - 1
    office = floorplan.generate("office", 2)
    assert office.floor_area_m2 > 300.0 and any(r.kind == "corridor" for r in office.rooms)
    with pytest.raises(InputError, match="unknown procedural world"):
        floorplan.generate("castle", 1)


def test_offices_built_to_a_floor_area() -> None:
    default = floorplan.generate("office", 1)
    for area in (400.0, 1400.0, 2000.0):
        plan = floorplan.generate("office", 1, area_m2=area)
        assert abs(plan.floor_area_m2 - area) / area < 0.05  # the footprint snaps to the 5 cm grid
        assert len(plan.doors) >= len(plan.rooms) - 1
    big = floorplan.generate("office", 1, area_m2=2000.0)
    assert len(big.rooms) > len(default.rooms)
    # asking for no area keeps every existing plan as it was
    np.testing.assert_array_equal(floorplan.generate("office", 1).walls.grid, default.walls.grid)
    with pytest.raises(InputError, match="outside"):
        floorplan.generate("office", 1, area_m2=50.0)
    with pytest.raises(InputError, match="only be asked of an office"):
        floorplan.generate("apartment", 1, area_m2=100.0)


def test_furniture_is_in_the_full_world_only() -> None:
    plan = floorplan.generate("apartment", 4, furniture=True)
    walls = plan.walls.grid == 100
    full = plan.full.grid == 100
    assert plan.furniture_count > 0
    assert (full[walls]).all()                        # every wall is in the full world
    assert full.sum() > walls.sum() + 20               # plus furniture
    bare = floorplan.generate("apartment", 4)
    np.testing.assert_array_equal(bare.walls.grid, plan.walls.grid)
    np.testing.assert_array_equal(bare.full.grid, bare.walls.grid)


@pytest.mark.parametrize("kind,seed", [("apartment", 2), ("office", 3)])
def test_tour_stays_clear_and_closes_loops(kind: str, seed: int) -> None:
    plan = floorplan.generate(kind, seed, furniture=True)
    params = planner.PlannerParams()
    path, tour = planner.plan_tour(plan.full, params, plan.waypoints)
    traj = planner.drive(path, params, waypoints=tour)
    # Never in occupied (or unknown) space, and the whole robot disc stays clear.
    _, clear = planner.traversable(plan.full, 0.0)
    cr = np.floor(plan.full.world_to_cell(traj.pose[:, :2])).astype(int)
    assert (plan.full.grid[cr[:, 1], cr[:, 0]] == 0).all()
    assert clear[cr[:, 1], cr[:, 0]].min() >= params.robot_radius_m
    # Every room visited (within 0.3 m of its waypoint).
    d = np.hypot(traj.pose[:, None, 0] - tour[None, :, 0], traj.pose[:, None, 1] - tour[None, :, 1])
    assert (d.min(axis=0) < 0.3).all()
    # Returns to the start and re-enters visited places after driving elsewhere.
    assert np.hypot(*(traj.pose[-1, :2] - traj.pose[0, :2])) < 0.1
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(traj.pose[:, :2], axis=0).T))])
    sub = np.arange(0, len(s), 50)
    p, ss = traj.pose[sub, :2], s[sub]
    near = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1]) < 0.5
    far_apart = (ss[None, :] - ss[:, None]) > 15.0
    assert (near & far_apart).sum() >= 10
    # Robot speeds.
    assert traj.v.max() <= params.cruise_speed_mps + 1e-9 and traj.v.min() >= 0.0
    assert np.abs(traj.w).max() <= params.max_turn_rate_rps + 1e-9
    assert np.abs(np.diff(traj.v)).max() <= params.max_accel_mps2 * params.dt_s + 1e-9
    assert 0.25 < traj.length_m / traj.t[-1] < 0.6


def test_duration_repeats_and_cuts_the_tour() -> None:
    plan = floorplan.generate("apartment", 1)
    params = planner.PlannerParams()
    path, _tour = planner.plan_tour(plan.full, params, plan.waypoints)
    once = planner.drive(path, params)
    longer = planner.drive(path, params, duration_s=once.t[-1] * 1.5)
    assert longer.t[-1] == pytest.approx(once.t[-1] * 1.5, abs=0.02)
    np.testing.assert_array_equal(longer.pose[:100], once.pose[:100])
