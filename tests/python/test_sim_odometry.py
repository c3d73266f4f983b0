"""Wheel odometry: exact without errors, drifting more the farther it goes, gyro helps the heading."""

from __future__ import annotations

import math

import numpy as np
from rangeslam.sim import odometry


def loop_trajectory(laps: int = 6, dt: float = 0.01) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Drives a 4 x 3 m rectangle with rotations in place at the corners."""
    xs, ys, ths, vs, ws = [0.0], [0.0], [0.0], [0.0], [0.0]
    v, w = 0.4, 1.0
    for _ in range(laps):
        for side in (4.0, 3.0, 4.0, 3.0):
            for _ in range(round(side / v / dt)):
                xs.append(xs[-1] + v * dt * math.cos(ths[-1]))
                ys.append(ys[-1] + v * dt * math.sin(ths[-1]))
                ths.append(ths[-1]); vs.append(v); ws.append(0.0)
            for _ in range(round(math.pi / 2 / w / dt)):
                xs.append(xs[-1]); ys.append(ys[-1]); ths.append(ths[-1] + w * dt); vs.append(0.0); ws.append(w)
    t = np.arange(len(xs)) * dt
    return t, np.stack([xs, ys, ths], axis=1), np.array(vs), np.array(ws)


def _errors(odo: odometry.Odometry, t: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    gx, gy = np.interp(odo.t, t, pose[:, 0]), np.interp(odo.t, t, pose[:, 1])
    gth = np.interp(odo.t, t, pose[:, 2])
    pos = np.hypot(odo.pose[:, 0] - gx, odo.pose[:, 1] - gy)
    head = np.abs((odo.pose[:, 2] - gth + math.pi) % (2 * math.pi) - math.pi)
    return pos, head


def test_perfect_wheels_give_the_truth_within_one_tick() -> None:
    t, pose, v, w = loop_trajectory(laps=1)
    p = odometry.OdometryParams(left_radius_error=0.0, right_radius_error=0.0, axle_error=0.0, slip_sigma=0.0)
    odo = odometry.simulate(t, pose, v, w, p, np.random.default_rng(0))
    pos, head = _errors(odo, t, pose)
    assert pos.max() < 0.01 and head.max() < 0.01
    assert len(odo.t) == (len(t) - 1) // 2 + 1          # 50 Hz from a 100 Hz trajectory
    assert np.abs(odo.tv).max() < 0.41 and np.abs(odo.tv[10:]).max() > 0.39


def test_drift_grows_with_distance() -> None:
    t, pose, v, w = loop_trajectory(laps=6)
    odo = odometry.simulate(t, pose, v, w, odometry.OdometryParams(), np.random.default_rng(1))
    pos, _ = _errors(odo, t, pose)
    q = len(pos) // 4
    first, last = pos[:q].mean(), pos[-q:].mean()
    assert last > 3.0 * first and pos[-q:].mean() > 0.05
    # A larger wheel-radius mismatch drifts more.
    bad = odometry.simulate(t, pose, v, w, odometry.OdometryParams(left_radius_error=0.01),
                            np.random.default_rng(1))
    assert _errors(bad, t, pose)[0][-1] > 2.0 * pos[-1]


def test_gyro_fusion_limits_the_heading_error_of_a_bad_axle() -> None:
    t, pose, v, w = loop_trajectory(laps=4)
    wheels = odometry.OdometryParams(axle_error=0.05)
    fused = odometry.OdometryParams(axle_error=0.05, gyro=True)
    _, h_wheels = _errors(odometry.simulate(t, pose, v, w, wheels, np.random.default_rng(2)), t, pose)
    _, h_fused = _errors(odometry.simulate(t, pose, v, w, fused, np.random.default_rng(2)), t, pose)
    assert h_fused.max() < 0.3 * h_wheels.max()
