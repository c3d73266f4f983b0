"""Rigid 2D transforms: p_gt = R(theta) p_map + (x, y)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(theta_rad: float | np.ndarray) -> float | np.ndarray:
    """Angle wrapped to [-pi, pi)."""
    return (theta_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Transform2D:
    """Maps SLAM-map coordinates to ground-truth coordinates."""

    x_m: float = 0.0
    y_m: float = 0.0
    theta_rad: float = 0.0

    @property
    def theta_deg(self) -> float:
        return math.degrees(self.theta_rad)

    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.theta_rad), math.sin(self.theta_rad)
        return np.array([[c, -s], [s, c]])

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transforms N x 2 points."""
        return points @ self.rotation().T + np.array([self.x_m, self.y_m])

    def compose(self, other: Transform2D) -> Transform2D:
        """self ∘ other: apply other first."""
        x, y = self.apply(np.array([[other.x_m, other.y_m]]))[0]
        return Transform2D(float(x), float(y), wrap_angle(self.theta_rad + other.theta_rad))

    def inverse(self) -> Transform2D:
        rt = self.rotation().T
        x, y = -(rt @ np.array([self.x_m, self.y_m]))
        return Transform2D(float(x), float(y), wrap_angle(-self.theta_rad))

    def as_dict(self) -> dict[str, float]:
        return {"x_m": self.x_m, "y_m": self.y_m, "theta_rad": self.theta_rad, "theta_deg": self.theta_deg}


def transform_error(estimate: Transform2D, truth: Transform2D, at: np.ndarray | None = None
                    ) -> tuple[float, float]:
    """(translation error m, |rotation error| deg). With `at` (a map-frame point, e.g. the map's
    centroid) the translation error is the displacement of that point, which does not grow with the
    distance between the frame origin and the map."""
    rot = abs(math.degrees(wrap_angle(estimate.theta_rad - truth.theta_rad)))
    p = np.zeros((1, 2)) if at is None else np.asarray(at, dtype=float).reshape(1, 2)
    trans = float(np.linalg.norm(estimate.apply(p) - truth.apply(p)))
    return trans, rot


def rigid_fit(source: np.ndarray, target: np.ndarray) -> Transform2D:
    """Least-squares rigid transform taking source onto target (corresponding rows; Kabsch)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    h = (source - cs).T @ (target - ct)
    theta = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    t = ct - rot @ cs
    return Transform2D(float(t[0]), float(t[1]), theta)
