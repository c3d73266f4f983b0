"""Wheel odometry of a differential-drive robot, optionally fused with a gyro.

The true motion (per control step) is split into left/right wheel ground distances with the TRUE axle.
Wheels turn by that distance times (1 + slip) over their TRUE radius (slip: a slowly varying random
factor per wheel); encoders count whole ticks of that rotation. The odometry converts tick differences
back with the NOMINAL radius and axle, so a radius or axle mismatch drifts systematically. A gyro
(yaw rate + bias + white noise) may replace most of the wheel heading change (complementary blend).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter


@dataclass
class OdometryParams:
    rate_hz: float = 50.0
    wheel_radius_m: float = 0.035          # nominal
    axle_m: float = 0.23                   # nominal wheel separation
    ticks_per_rev: int = 1440
    left_radius_error: float = 0.0008      # true radius = nominal * (1 + error)
    right_radius_error: float = 0.0003
    axle_error: float = 0.01               # true axle = nominal * (1 + error)
    slip_sigma: float = 0.004              # stationary std of the per-wheel slip factor
    slip_tau_s: float = 1.0                # its correlation time
    gyro: bool = False
    gyro_noise_rps: float = 0.003          # white noise per sample
    gyro_bias_rps: float = 0.0005          # initial bias
    gyro_bias_walk_rps: float = 2e-5       # bias random walk per sqrt(s)
    gyro_weight: float = 0.98              # share of the heading change taken from the gyro


@dataclass
class Odometry:
    """Odometry at its own rate: stamps (s, same clock as the trajectory), poses (N, 3), tv, rv, accel."""

    t: np.ndarray
    pose: np.ndarray
    tv: np.ndarray
    rv: np.ndarray
    accel: np.ndarray


def simulate(traj_t: np.ndarray, traj_pose: np.ndarray, v: np.ndarray, w: np.ndarray,
             params: OdometryParams, rng: np.random.Generator) -> Odometry:
    """Odometry along a trajectory sampled at a fixed dt with commands v, w (used over each step).

    Starts at the true start pose. Vectorised; cost O(N)."""
    p = params
    dt = float(traj_t[1] - traj_t[0])
    n = len(traj_t) - 1
    # Ground motion per step from the true poses (exact for the unicycle integration used by the planner).
    dth = np.diff(np.unwrap(traj_pose[:, 2]))
    dxy = np.diff(traj_pose[:, :2], axis=0)
    heading = traj_pose[:-1, 2] + 0.5 * dth
    ds = dxy[:, 0] * np.cos(heading) + dxy[:, 1] * np.sin(heading)
    b_true = p.axle_m * (1.0 + p.axle_error)
    d_left = ds - 0.5 * b_true * dth
    d_right = ds + 0.5 * b_true * dth
    # Slip: an Ornstein-Uhlenbeck factor per wheel.
    a = math.exp(-dt / p.slip_tau_s)
    q = p.slip_sigma * math.sqrt(1.0 - a * a)
    noise = rng.standard_normal((2, n)) * q
    slip = np.zeros((2, n))
    for wheel in range(2):
        start = p.slip_sigma * float(rng.standard_normal())
        slip[wheel] = lfilter([1.0], [1.0, -a], noise[wheel], zi=[a * start])[0]
    r_left = p.wheel_radius_m * (1.0 + p.left_radius_error)
    r_right = p.wheel_radius_m * (1.0 + p.right_radius_error)
    rot_left = np.concatenate([[0.0], np.cumsum(d_left * (1.0 + slip[0]) / r_left)])
    rot_right = np.concatenate([[0.0], np.cumsum(d_right * (1.0 + slip[1]) / r_right)])
    ticks_left = np.floor(rot_left * p.ticks_per_rev / (2.0 * math.pi))
    ticks_right = np.floor(rot_right * p.ticks_per_rev / (2.0 * math.pi))

    step = max(1, round(1.0 / (p.rate_hz * dt)))
    idx = np.arange(0, n + 1, step)
    m_per_tick = 2.0 * math.pi * p.wheel_radius_m / p.ticks_per_rev
    dl = np.diff(ticks_left[idx]) * m_per_tick
    dr = np.diff(ticks_right[idx]) * m_per_tick
    dsw = 0.5 * (dl + dr)
    dthw = (dr - dl) / p.axle_m
    if p.gyro:
        bias = p.gyro_bias_rps + np.cumsum(rng.standard_normal(n)) * p.gyro_bias_walk_rps * math.sqrt(dt)
        rate = dth / dt + bias + p.gyro_noise_rps * rng.standard_normal(n)
        gyro_cum = np.concatenate([[0.0], np.cumsum(rate * dt)])
        dthg = np.diff(gyro_cum[idx])
        dthw = p.gyro_weight * dthg + (1.0 - p.gyro_weight) * dthw
    th0 = float(traj_pose[0, 2])
    th = th0 + np.concatenate([[0.0], np.cumsum(dthw)])
    mid = th[:-1] + 0.5 * dthw
    x = traj_pose[0, 0] + np.concatenate([[0.0], np.cumsum(dsw * np.cos(mid))])
    y = traj_pose[0, 1] + np.concatenate([[0.0], np.cumsum(dsw * np.sin(mid))])
    period = step * dt
    tv = np.concatenate([[0.0], dsw / period])
    rv = np.concatenate([[0.0], dthw / period])
    accel = np.concatenate([[0.0], np.diff(tv) / period])
    th_wrapped = (th + math.pi) % (2.0 * math.pi) - math.pi
    return Odometry(traj_t[idx], np.stack([x, y, th_wrapped], axis=1), tv, rv, accel)
