"""A tiny pure-numpy 2-D world for tests and dry runs of the planners.

Obstacles are simple polygons (list of (k, 2) vertex arrays, either winding).
The sensor ring is cast exactly: 32 beams whose origins sit on the vehicle
circle of radius ``vehicle_radius_m``, every 11.25 deg starting at +x, pointing
radially outwards (the vehicle keeps its yaw at 0, as the paper's quadrotor
does), with the :class:`RangeScan` semantics: distance from the origin to the
nearest polygon edge along the beam, ``np.inf`` when there is none within the
range. With ``cones=True`` each sensor is a cone as on the MuJoCo vehicle
(``models/quadrotor.xml``): :data:`CONE_RAYS` rays from the sensor's point spread
evenly over +-:data:`CONE_HALF_ANGLE_DEG` about the radial axis, each reaching to the
circle ``R + range``; the sensor reports its nearest hit, distance and direction, so
``origin + distance * direction`` is the hit point (``quadbug_mj.sim.sensing``'s rule).

The vehicle is a point with a lagged tracker standing in for the PFC loop, so it
does not follow the reference perfectly: every period ``Ts`` it wants the
velocity that reaches reference point ``LEAD`` on time,
``v_des = (ref[LEAD] - x) / ((LEAD + 1) Ts)``, and its velocity approaches that
with a first-order lag of time constant ``tau`` (0.1 s) under an acceleration
limit (6 m/s^2, about 31 deg of tilt) and a speed limit (1.5 times the flight
speed). The vehicle collides when its circle of radius ``vehicle_radius_m``
meets a polygon (edge closer than the radius, or centre inside).

Units: metres, seconds; world frame x east, y north.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from quadbug_mj.planning.settings import Mode, PlannerEvent
from quadbug_mj.planning.scan import RangeScan

__all__ = ["Outcome", "SimResult", "World2D", "ring_directions", "run"]

BEAM_COUNT = 32
#: The MuJoCo vehicle's infrared cones (models/quadrotor.xml: ir_cone_half_angle, ir_cone_rays).
CONE_HALF_ANGLE_DEG = 12.0
CONE_RAYS = 9
LEAD = 4  # reference point the tracker aims at (0.1 s ahead at Ts = 0.02 s)
TAU_S = 0.1
MAX_ACCEL_MPS2 = 6.0
SPEED_LIMIT_FACTOR = 1.5


def ring_directions(beam_count: int = BEAM_COUNT) -> np.ndarray:
    """(beam_count, 2) unit beam directions, beam i at i * 360/beam_count deg from +x."""
    ang = np.arange(beam_count) * (2.0 * np.pi / beam_count)
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


class Outcome(enum.Enum):
    """How a 2-D run ended."""

    REACHED = "reached"
    UNREACHABLE = "unreachable"
    TIMEOUT = "timeout"
    COLLISION = "collision"


@dataclass(frozen=True)
class SimResult:
    """Result of :func:`run`.

    Attributes:
        outcome: how the run ended.
        path_xy: (k, 2) vehicle positions, one per period, start included [m].
        events: the planner's events.
        time_s: simulated time at the end [s].
        min_clearance_m: smallest distance from the vehicle circle to any
            polygon during the run (negative: penetration) [m].
        path_length_m: length of ``path_xy`` [m].
    """

    outcome: Outcome
    path_xy: np.ndarray
    events: tuple[PlannerEvent, ...]
    time_s: float
    min_clearance_m: float
    path_length_m: float


class World2D:
    """Polygonal obstacles with exact ray casting and distance queries.

    Args:
        polygons: list of (k, 2) vertex arrays (k >= 3), closed implicitly.
    """

    def __init__(self, polygons: list[np.ndarray]) -> None:
        starts, ends = [], []
        self.polygons = []
        for i, poly in enumerate(polygons):
            p = np.asarray(poly, dtype=float)
            if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3 or not np.all(np.isfinite(p)):
                raise ValueError(f"polygon {i} must be a finite (k>=3, 2) array, got shape {p.shape}")
            self.polygons.append(p)
            starts.append(p)
            ends.append(np.roll(p, -1, axis=0))
        if starts:
            self._a = np.concatenate(starts)
            self._b = np.concatenate(ends)
        else:
            self._a = np.zeros((0, 2))
            self._b = np.zeros((0, 2))
        self._e = self._b - self._a
        self._ee = np.maximum((self._e ** 2).sum(1), 1e-300)

    def cast(self, origins_xy: np.ndarray, directions_xy: np.ndarray, range_m: float) -> np.ndarray:
        """(n,) exact distance along each ray to the nearest edge; inf beyond range_m."""
        n = origins_xy.shape[0]
        if self._a.shape[0] == 0:
            return np.full(n, np.inf)
        # origin + t d = a + s e  ->  t = cross(a - o, e) / cross(d, e), s = cross(a - o, d) / cross(d, e)
        ao = self._a[None, :, :] - origins_xy[:, None, :]  # (n, S, 2)
        d = directions_xy[:, None, :]
        e = self._e[None, :, :]
        den = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ao[..., 0] * e[..., 1] - ao[..., 1] * e[..., 0]) / den
            s = (ao[..., 0] * d[..., 1] - ao[..., 1] * d[..., 0]) / den
        ok = (np.abs(den) > 1e-15) & (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
        t = np.where(ok, t, np.inf).min(axis=1)
        t[t > range_m] = np.inf
        return t

    def scan(self, center_xy: np.ndarray, vehicle_radius_m: float, range_m: float,
             beam_count: int = BEAM_COUNT, cones: bool = False) -> RangeScan:
        """The ring's :class:`RangeScan` with the vehicle centre at ``center_xy``
        (single radial rays, or the cones of the module doc)."""
        dirs = ring_directions(beam_count)
        origins = center_xy[None, :] + vehicle_radius_m * dirs
        if not cones:
            return RangeScan(origins_xy=origins, directions_xy=dirs,
                             distances_m=self.cast(origins, dirs, range_m), range_m=float(range_m))
        delta = np.radians(np.linspace(-CONE_HALF_ANGLE_DEG, CONE_HALF_ANGLE_DEG, CONE_RAYS))
        ang = np.arctan2(dirs[:, 1], dirs[:, 0])[:, None] + delta[None, :]  # (beams, rays)
        ray_dirs = np.stack([np.cos(ang), np.sin(ang)], axis=-1).reshape(-1, 2)
        ray_origins = np.repeat(origins, CONE_RAYS, axis=0)
        # reach to the circle R + range from a point on the circle R, delta off the radial
        r, big = vehicle_radius_m, vehicle_radius_m + range_m
        reach = -r * np.cos(delta) + np.sqrt(big * big - (r * np.sin(delta)) ** 2)
        t = self.cast(ray_origins, ray_dirs, float(reach.max())).reshape(-1, CONE_RAYS)
        t[t > reach[None, :]] = np.inf
        best = t.argmin(axis=1)
        rows = np.arange(beam_count)
        dist = t[rows, best]
        out_dirs = np.where(np.isfinite(dist)[:, None], ray_dirs.reshape(-1, CONE_RAYS, 2)[rows, best], dirs)
        return RangeScan(origins_xy=origins, directions_xy=out_dirs, distances_m=dist, range_m=float(range_m))

    def distance(self, points_xy: np.ndarray) -> np.ndarray:
        """(m,) signed distance from points to the obstacles (negative inside)."""
        pts = np.atleast_2d(points_xy)
        if self._a.shape[0] == 0:
            return np.full(pts.shape[0], np.inf)
        ap = pts[:, None, :] - self._a[None, :, :]
        s = np.clip((ap * self._e[None]).sum(-1) / self._ee[None], 0.0, 1.0)
        off = ap - s[..., None] * self._e[None]
        dist = np.sqrt((off ** 2).sum(-1)).min(axis=1)
        # Even-odd rule over all edges: polygons do not overlap, so "inside
        # any" is the parity over all of them per polygon; count per polygon.
        inside = np.zeros(pts.shape[0], dtype=bool)
        for poly in self.polygons:  # bounded by the number of polygons
            a, b = poly, np.roll(poly, -1, axis=0)
            y = pts[:, 1:2]
            cond = (a[None, :, 1] > y) != (b[None, :, 1] > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                xint = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (
                    b[None, :, 1] - a[None, :, 1])
            inside ^= (cond & (pts[:, 0:1] < xint)).sum(1) % 2 == 1
        return np.where(inside, -dist, dist)


def run(planner, polygons: list[np.ndarray], start_xy, goal_xy, max_time_s: float,
        reach_tolerance_m: float = 0.05, cones: bool = False) -> SimResult:
    """Fly ``planner`` in the 2-D world from start to goal.

    Args:
        planner: a :class:`Bug2Planner` or :class:`OnlineBug2Planner` built
            for the same start and goal (its ``settings`` give Ts, range and
            vehicle radius).
        polygons: obstacles, list of (k, 2) vertex arrays.
        start_xy, goal_xy: (2,) [m].
        max_time_s: simulated time budget [s]; ``TIMEOUT`` after it.
        reach_tolerance_m: ``REACHED`` once the vehicle is this close to the
            goal (the flight loop, not the planner, judges arrival).
        cones: the sensors as the MuJoCo vehicle's cones (module doc); False: the
            paper's single rays.

    Returns:
        A :class:`SimResult`. The run stops at the first of: reached,
        collision, planner UNREACHABLE, timeout.
    """
    s = planner.settings
    world = World2D(polygons)
    dt = s.sample_time_s
    radius = s.vehicle_radius_m
    speed_cap = SPEED_LIMIT_FACTOR * s.effective_speed_mps
    pos = np.asarray(start_xy, dtype=float).copy()
    goal = np.asarray(goal_xy, dtype=float)
    vel = np.zeros(2)
    path = [pos.copy()]
    min_clear = float(world.distance(pos)[0]) - radius
    outcome = Outcome.TIMEOUT
    steps = int(math.ceil(max_time_s / dt))
    lead = min(LEAD, s.horizon_steps - 1)
    t = 0.0
    for k in range(steps):  # bounded by max_time_s
        t = k * dt
        if min_clear < 0.0:
            outcome = Outcome.COLLISION
            break
        if math.hypot(*(pos - goal)) <= reach_tolerance_m:
            outcome = Outcome.REACHED
            break
        plan = planner.step(t, pos, world.scan(pos, radius, s.sensor_range_m, cones=cones))
        if plan.mode is Mode.UNREACHABLE:
            outcome = Outcome.UNREACHABLE
            break
        v_des = (plan.reference_xy[lead] - pos) / ((lead + 1) * dt)
        acc = (v_des - vel) / TAU_S
        a_norm = math.hypot(*acc)
        if a_norm > MAX_ACCEL_MPS2:
            acc *= MAX_ACCEL_MPS2 / a_norm
        vel = vel + acc * dt
        v_norm = math.hypot(*vel)
        if v_norm > speed_cap:
            vel *= speed_cap / v_norm
        pos = pos + vel * dt
        path.append(pos.copy())
        min_clear = min(min_clear, float(world.distance(pos)[0]) - radius)
    else:
        t = steps * dt
    path_xy = np.asarray(path)
    if min_clear < 0.0:
        outcome = Outcome.COLLISION
    length = float(np.sqrt((np.diff(path_xy, axis=0) ** 2).sum(1)).sum())
    return SimResult(outcome=outcome, path_xy=path_xy, events=tuple(planner.events), time_s=t,
                     min_clearance_m=min_clear, path_length_m=length)
