"""Reference sources for the controller: the next p points of (x, y, z, psi).

A reference source maps (time, measured state) to a (p, 4) array whose row i
is the reference for time t + (i + 1) Ts. The planners (issue 3) are one kind
of source (:class:`quadbug_mj.mission.assembly.PlannerReference`); this module holds the
time-parametrised ones used to check the flight core: hold, step, line, circle.

Units: metres, radians, seconds; world frame, z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["ReferenceSource", "TimedReference", "hold", "step", "line", "circle"]


class ReferenceSource(Protocol):
    """What the flight loop asks for every control period."""

    def reference(self, time_s: float, state: np.ndarray) -> np.ndarray:
        """(p, 4) rows (x, y, z, psi) for times t + Ts, ..., t + p Ts."""
        ...


@dataclass
class TimedReference:
    """A reference given as a function of time, sampled over the horizon.

    Args:
        function: t [s] -> (x, y, z, psi) for an array of times, returning
            an array of shape (len(t), 4).
        horizon_steps, sample_time_s: p and Ts of the controller.
        name: for results and plots.
    """

    function: object
    horizon_steps: int = 20
    sample_time_s: float = 0.02
    name: str = "trajectory"

    def __post_init__(self) -> None:
        self._offsets = self.sample_time_s * np.arange(1, self.horizon_steps + 1)

    def reference(self, time_s: float, state: np.ndarray) -> np.ndarray:
        rows = np.asarray(self.function(time_s + self._offsets), float)
        if rows.shape != (self.horizon_steps, 4):
            raise ValueError(f"reference function of {self.name!r} returned shape {rows.shape}, "
                             f"expected ({self.horizon_steps}, 4)")
        return rows


def _point(p, name: str) -> np.ndarray:
    p = np.asarray(p, float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be three finite numbers (x, y, z) in metres, got {p!r}")
    return p


def hold(point_xyz, yaw_rad: float = 0.0, **kw) -> TimedReference:
    """Hover at a point."""
    p = np.append(_point(point_xyz, "hold point"), yaw_rad)
    return TimedReference(lambda t: np.tile(p, (len(t), 1)), name="hold", **kw)


def step(start_xyz, offset_xyz, at_time_s: float = 0.0, **kw) -> TimedReference:
    """Hold ``start_xyz`` and jump by ``offset_xyz`` at ``at_time_s``."""
    a = np.append(_point(start_xyz, "step start"), 0.0)
    b = a + np.append(_point(offset_xyz, "step offset"), 0.0)
    return TimedReference(lambda t: np.where((t >= at_time_s)[:, None], b, a), name="step", **kw)


def line(start_xyz, direction_xyz, speed_mps: float, start_time_s: float = 0.0,
         **kw) -> TimedReference:
    """Move from ``start_xyz`` along ``direction_xyz`` at ``speed_mps`` from
    ``start_time_s`` on (a standing start: the reference speed steps)."""
    a = _point(start_xyz, "line start")
    d = _point(direction_xyz, "line direction")
    if not np.linalg.norm(d) > 0 or not (math.isfinite(speed_mps) and speed_mps >= 0):
        raise ValueError(f"line needs a non-zero direction and a speed >= 0, got {d}, {speed_mps}")
    d = d / np.linalg.norm(d)

    def f(t):
        s = speed_mps * np.maximum(t - start_time_s, 0.0)
        return np.column_stack([a + s[:, None] * d, np.zeros(len(t))])

    return TimedReference(f, name="line", **kw)


def circle(center_xyz, radius_m: float, speed_mps: float, **kw) -> TimedReference:
    """A horizontal circle, counter-clockwise, starting at centre + (radius, 0)."""
    c = _point(center_xyz, "circle centre")
    if not (radius_m > 0 and speed_mps > 0):
        raise ValueError(f"circle needs radius > 0 and speed > 0, got {radius_m}, {speed_mps}")
    w = speed_mps / radius_m

    def f(t):
        return np.column_stack([c[0] + radius_m * np.cos(w * t), c[1] + radius_m * np.sin(w * t),
                                np.full(len(t), c[2]), np.zeros(len(t))])

    return TimedReference(f, name="circle", **kw)
