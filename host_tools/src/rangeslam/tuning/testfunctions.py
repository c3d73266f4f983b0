"""Standard optimisation test functions on the unit cube (for the benchmark)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


def branin(u: np.ndarray) -> np.ndarray:
    """Branin-Hoo with x1 in [-5, 10], x2 in [0, 15]; three global minima of 0.397887."""
    u = np.atleast_2d(u)
    x1, x2 = 15.0 * u[:, 0] - 5.0, 15.0 * u[:, 1]
    b, c, t = 5.1 / (4.0 * math.pi ** 2), 5.0 / math.pi, 1.0 / (8.0 * math.pi)
    return (x2 - b * x1 ** 2 + c * x1 - 6.0) ** 2 + 10.0 * (1.0 - t) * np.cos(x1) + 10.0


_H6_A = np.array([[10, 3, 17, 3.5, 1.7, 8], [0.05, 10, 17, 0.1, 8, 14],
                  [3, 3.5, 1.7, 10, 17, 8], [17, 8, 0.05, 10, 0.1, 14]])
_H6_P = 1e-4 * np.array([[1312, 1696, 5569, 124, 8283, 5886], [2329, 4135, 8307, 3736, 1004, 9991],
                         [2348, 1451, 3522, 2883, 3047, 6650], [4047, 8828, 8732, 5743, 1091, 381]])
_H6_ALPHA = np.array([1.0, 1.2, 3.0, 3.2])


def hartmann6(u: np.ndarray) -> np.ndarray:
    """Hartmann 6-D; global minimum -3.32237 at (0.2017, 0.1500, 0.4769, 0.2753, 0.3117, 0.6573)."""
    u = np.atleast_2d(u)
    inner = -np.sum(_H6_A[None] * (u[:, None, :] - _H6_P[None]) ** 2, axis=-1)
    return -np.sum(_H6_ALPHA[None] * np.exp(inner), axis=-1)


@dataclass(frozen=True)
class Problem:
    name: str
    f: Callable[[np.ndarray], np.ndarray]
    dim: int
    fstar: float
    noise_sd: float = 0.0


PROBLEMS = {
    "branin": Problem("branin", branin, 2, 0.397887),
    "hartmann6": Problem("hartmann6", hartmann6, 6, -3.32237),
    "hartmann6_noisy": Problem("hartmann6_noisy", hartmann6, 6, -3.32237, 0.1),
}
