"""Shared machinery of the Bug planners: settings, results, perception memory,
m-line motion and boundary following.

The planners work in the horizontal plane at the paper's constant altitude
(section 2-2): positions are world ``(x, y)`` in metres, x east, y north. A
planner sees only the vehicle position (the paper's GPS, section 2-4) and one
:class:`~quadbug_mj.planning.scan.RangeScan` a step; it never sees the map.
``numpy`` only: nothing here imports mujoco.

Geometry of the vehicle and sensors
-----------------------------------
The vehicle is a disc of radius ``R = vehicle_radius_m`` (the circle that
circumscribes rotors and arms). The 32 infrared sensors sit ON that circle and
point outwards, so a reading ``r`` is the free distance beyond the vehicle's
outermost part and a hit lies ``R + r`` from the vehicle centre. Every planner
keeps the vehicle centre at least the *standoff* ``rho = R + c``
(``c = clearance_m``) from every obstacle point it has seen; ``c < range`` so a
wall followed at the standoff stays in view.

Perception memory
-----------------
The hits of the last scans are kept in a ring buffer of ``memory_size`` points
(complex numbers ``x + iy``, oldest overwritten first; empty slots hold a
far-away sentinel so they never matter). With 32 beams 11.25 deg apart a single
scan samples a wall every ``~0.11 m`` at the standoff; the memory fills the
gaps between beams as the vehicle moves and remembers a corner after it has
left the beams' view, which is what makes orbiting a convex corner possible.

Reference on the m-line (GO_TO_GOAL)
------------------------------------
With ``u`` the m-line direction and ``b`` the point of the m-line the reference
starts from, reference point ``k = 1..N`` is ``b + min(k v Ts, s_max) u`` with
``v`` the flight speed, ``Ts`` the sample time, ``N`` the horizon, so the
look-ahead ``N v Ts`` equals the sensor range (the paper's rule, section 2-4).
``s_max`` is the smaller of the distance left to the goal (the vehicle
decelerates and settles there) and the *free run* ``f``: the distance the centre
can move along ``u`` before coming within the standoff of a remembered point.
For a point at ``(a, b)`` in the line's frame (``a`` along ``u``, ``b`` across)
with ``|b| < rho`` the blocked interval is ``a +- sqrt(rho^2 - b^2)``, so
``f = max(0, min(a - sqrt(rho^2 - b^2)))`` over the points in the corridor
ahead (``a > 0``; moving along ``u`` only takes the centre away from points
behind). The corridor is ``|b| < rho - clearance/4``: a wall that runs
alongside at about the standoff (typically the one just left) is not "ahead";
if such side points lie within ``rho`` of the line, the keep-clear pass (below)
bends the reference out to the standoff. A *hit* is declared when
``f <= hit_gap_m`` while the goal lies beyond: the reference has been cut short
at the obstacle over the last ``range - clearance`` metres, so the vehicle slows
before the hit point.

Boundary following (FOLLOW_BOUNDARY)
------------------------------------
1. ``q`` = nearest remembered point, ``d = |x - q|``, outward normal
   ``n = (x - q)/d``.
2. Tangent ``t``: ``n`` turned by -90 deg when following "left" (the vehicle
   turned left at the hit, the obstacle is on its right), +90 deg for "right".
3. Base point ``p0 = q + (rho + 0.02 m) n``: the projection of the vehicle onto
   the followed offset curve, as Bug2's reference starts from the projection
   onto the m-line. Starting there is the proportional correction toward the
   standoff: a vehicle that lags inside or outside is pulled back onto it by
   the tracker. (The extra 2 cm let the look-up table below prove the
   standoff along a straight wall.)
4. A fan of constant-curvature arcs leaves ``p0`` along ``t``; curvature times
   ``rho`` in (1, 0.6, 0.3, 0.1, 0, -0.3, -0.7, -1.2, -2, -3, -4.5), positive
   toward the obstacle. ``kappa = 1/rho`` is the orbit of ``q``: the path round a
   convex corner. Each arc runs at ``min(v, sqrt(a_lat / |kappa|))``
   (``a_lat = max_lateral_accel_mps2``), so the tightest turns are flown slower.
   Arc points in the frame (``t``, toward the obstacle):
   ``(sin(kappa s)/kappa, (1 - cos(kappa s))/kappa)``, ``s = k v_j Ts``.
5. The first (most inward) arc whose ``N`` reference points are all proven at
   least ``rho`` from every remembered point is taken. The most inward safe arc
   hugs a straight wall (``kappa ~ 0``), orbits a convex corner
   (``kappa = 1/rho``) and at a concave corner, seen ``range - clearance`` ahead,
   turns away early (``kappa < 0``). If none is proven clear (deep in a concave
   corner) the first arc clear of ``rho - clearance/4`` (else the most outward)
   is taken and pushed out by the keep-clear pass.

Fan look-up table
-----------------
The arcs are fixed in their own frame, so "is arc ``j`` clear of a point at
``(xi, eta)``" is a property of that frame's cell: a table over a 1 cm grid
covering look-ahead + standoff holds, per cell, a bit per arc set when some
point of the cell may lie within ``rho`` of the polyline through the arc's
reference points (distance from the cell centre minus half the cell diagonal,
so it is conservative), and a second bit for ``rho - clearance/4``. A step maps
the memory into the arc frame (one complex multiply), looks its cells up and
ORs the bits: about eight numpy calls whatever the memory size. Points outside
the grid are clipped onto its border, which is all clear (they are farther than
the look-ahead + standoff from every arc point). Tables are cached per
geometry (``functools.lru_cache``); building one takes about 0.2 s.

Keep-clear pass
---------------
Reference points closer than ``rho`` to their nearest remembered point are
pushed radially out to ``rho`` from it (at most three vectorised passes, for
points between two walls). It runs only when needed (no arc proven clear, or
side points near the m-line). So, except where the free space is narrower than
``2 rho``, no reference point is closer than the standoff to any seen obstacle
point.

Adaptive standoff (tight places)
--------------------------------
Two geometries (fan, tables, speed) are built: the standoff ``rho = R + c``
at the flight speed and, with ``adaptive_standoff``, the minimum standoff
``rho_min = R + c_min`` at ``tight_speed_mps`` (half the flight speed). One is
in force at a time:

* GO_TO_GOAL runs at ``rho``; when that free run is blocked short of the goal,
  ``rho_min`` is put in force if its free run reaches a goal within look-ahead
  + standoff (a *final approach* to a goal nearer a wall than ``rho``).
* FOLLOW_BOUNDARY runs at ``rho`` and watches for an opening in the followed
  wall with ``2 rho_min <= width < 2 rho + 0.1 m`` (two remembered points that
  far apart, a disc of ``rho_min`` fitting at their midpoint, the wall going on
  beyond). If the lap closes and such an opening was seen, a second lap is
  flown at ``rho_min`` from there (its own return test); only its closing is
  "unreachable". So the verdict holds for a disc of ``rho_min``.
* After a leave from a lap at ``rho_min``, GO_TO_GOAL keeps ``rho_min`` while
  obstacle points lie within ``rho`` beside the line or block it at ``rho``, so
  a hit inside a passage starts a lap its follower can close.

Speed
-----
About 30-45 us a step on the project machine (benchmarks/bench_planner.py):
a numpy call costs 1-2 us there, so the step is written as about 20 calls
on complex arrays; no Python loop runs over the horizon or the memory.

References
----------
V. J. Lumelsky and A. A. Stepanov, "Path-planning strategies for a point mobile
automaton moving amidst unknown obstacles of arbitrary shape", Algorithmica 2
(1987) 403-430.
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass

import numpy as np

from quadbug_mj.planning.scan import RangeScan

__all__ = [
    "Mode",
    "PlanStep",
    "PlannerEvent",
    "PlannerSettings",
]

# Curvatures of the boundary-following fan, times the standoff; most inward
# first (see the module docstring, step 4).
_FAN_CURVATURE_TIMES_STANDOFF = (1.0, 0.6, 0.3, 0.1, 0.0, -0.3, -0.7, -1.2, -2.0, -3.0, -4.5)
# Cell of the fan's clearance look-up table; the followed offset curve lies
# _FOLLOW_EXTRA_M beyond the standoff so that the table, conservative by half a
# cell diagonal twice (point to cell centre, cell centre to arc), can prove the
# standoff for an arc running along a straight wall: 2 * 0.0071 < 0.02.
_CELL_M = 0.01
_FOLLOW_EXTRA_M = 0.02
_KEEP_CLEAR_PASSES = 3
_FAR_M = 1.0e9  # sentinel position of empty memory slots
# Passage detection (BugPlannerBase._passage_across): openings up to 2 (R + c)
# plus this count (the standoff's follower needs its 2 cm offset and a table
# cell each side, and tracks with some lag); the wall must go on 0.12 m beyond
# the opening's edge, seen within 5 cm of that point (memory points lie every
# few cm along a followed wall; a corner's other leg lies >= 7.6 cm off it).
_PASSAGE_MARGIN_M = 0.1
_PASSAGE_PROBE_M = 0.12
_PASSAGE_NEAR_M = 0.05


def _positive(name: str, value: float, fix: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"PlannerSettings.{name} must be a finite number > 0, got {value!r}; {fix}")


@dataclass(frozen=True)
class PlannerSettings:
    """Parameters shared by :class:`Bug2Planner` and :class:`OnlineBug2Planner`.

    Attributes:
        sample_time_s: control period Ts; the reference has one point per Ts
            (paper section 3: 0.02 s).
        horizon_steps: number N of reference points, the PFC prediction horizon
            (paper section 3: 20).
        sensor_range_m: range of the infrared sensors beyond the vehicle circle
            (paper section 3: 0.4 m, scenario 1; 0.2 m "obstacle prediction
            distance").
        speed_mps: flight speed along the planned path. ``None``: the paper's
            rule "sensor look-ahead equals the prediction horizon" (section
            2-4), ``sensor_range_m / (horizon_steps * sample_time_s)``: 1 m/s at
            0.4 m, 0.5 m/s at 0.2 m.
        vehicle_radius_m: radius of the circle circumscribing the vehicle; the
            sensors sit on it, so readings are free distance beyond it.
        clearance_m: gap kept between that circle and the obstacle while
            following a boundary. ``None``: half the sensor range. Must be below
            the range so the followed wall stays visible.
        follow: ``"left"`` or ``"right"``: the way the vehicle turns at a hit
            point (``"left"`` keeps the obstacle on its right).
        hit_gap_m: a hit is declared when the free run along the m-line is at
            most this. ``None``: a quarter of ``range - clearance`` (the longest
            free run the sensors can report straight ahead), 0.05 m by default;
            small, so the vehicle has nearly stopped at the standoff, large
            enough that it never has to reach a zero-speed point exactly.
        leave_free_m: the way toward the goal counts as free when the free run
            along it is at least ``min(this, distance to goal)``. ``None``: half
            of ``range - clearance`` (0.1 m). Must exceed ``hit_gap_m`` (the
            hysteresis keeps leave and hit apart) and not exceed
            ``range - clearance`` (the sensors cannot prove more).
        m_line_tolerance_m: Bug2 counts the vehicle on the m-line when within
            this of it (a crossing between two steps counts too). 0.05 m: 2.5
            steps of travel at 1 m/s, so a crossing is never missed.
        progress_margin_m: delta: a leave point must be at least this much
            closer to the goal than the hit point and the previous leave point;
            makes the number of boundary episodes finite (at most D / delta).
        return_radius_m: back within this of the hit point (after having been
            more than twice as far) means the boundary closed on itself: goal
            unreachable. Must exceed ``hit_gap_m`` plus the tracking error,
            since the hit point lies ``hit_gap_m`` off the followed path.
        goal_tolerance_m: report AT_GOAL within this of the goal ("a few cm").
        max_lateral_accel_mps2: boundary-following arcs of curvature kappa run
            at ``min(speed, sqrt(this / kappa))`` so a tight concave turn stays
            trackable (4 m/s^2, about 22 deg of tilt).
        memory_size: number of remembered obstacle points (ring buffer); bounds
            the work per step. At least 16 points (half a scan of the 32 beams;
            a wall followed at the standoff shows on about half of them).
        min_clearance_m: c_min, the least gap the adaptive planner keeps between
            the vehicle circle and a seen obstacle point: 0.05 m, a bit more
            than the tracker's cross-track error at the lowered tight speed
            (the property and doorway tests fly it). The verdict
            "unreachable" is then claimed only when a disc of radius
            ``R + c_min`` cannot get from start to goal. At most 0.1 m and
            below the clearance.
        adaptive_standoff: True (default): where the standoff ``R + c`` does
            not fit, the planner flies at the minimum standoff ``R + c_min``
            and ``tight_speed_mps`` (a second boundary lap after a lap at the
            standoff closed without a leave; a final approach to a goal nearer
            a wall than the standoff; the way out of a passage). False: the
            paper's planner, one fixed standoff (its verdicts hold for a disc
            of radius ``R + c``).
        tight_speed_mps: flight speed at the minimum standoff; ``None``: half
            the flight speed.
        speed_ramp_s: on the m-line after the start and after every leave, the
            reference speed ramps up over this time, from the part of the
            previous heading that lies along the new m-line (0 at the start):
            a leave can turn the path by up to 180 deg, and a reference that
            jumps to full speed the other way costs a hard tilt (0.5 s from
            rest to 1 m/s is 2 m/s^2, about 12 deg). 0 turns it off.
    """

    sample_time_s: float = 0.02
    horizon_steps: int = 20
    sensor_range_m: float = 0.4
    speed_mps: float | None = None
    vehicle_radius_m: float = 0.38
    clearance_m: float | None = None
    follow: str = "left"
    hit_gap_m: float | None = None
    leave_free_m: float | None = None
    m_line_tolerance_m: float = 0.05
    progress_margin_m: float = 0.1
    return_radius_m: float = 0.25
    goal_tolerance_m: float = 0.05
    max_lateral_accel_mps2: float = 4.0
    memory_size: int = 160
    speed_ramp_s: float = 0.5
    min_clearance_m: float = 0.05
    adaptive_standoff: bool = True
    tight_speed_mps: float | None = None

    def __post_init__(self) -> None:
        _positive("sample_time_s", self.sample_time_s, "the paper uses 0.02")
        if not (isinstance(self.horizon_steps, int) and not isinstance(self.horizon_steps, bool)
                and self.horizon_steps >= 1):
            raise ValueError(
                f"PlannerSettings.horizon_steps must be an int >= 1, got {self.horizon_steps!r}; "
                "the paper uses 20")
        _positive("sensor_range_m", self.sensor_range_m, "the paper uses 0.4 or 0.2")
        if self.speed_mps is not None:
            _positive("speed_mps", self.speed_mps, "or pass None for range / (N * Ts)")
        if not (isinstance(self.vehicle_radius_m, (int, float)) and math.isfinite(self.vehicle_radius_m)
                and self.vehicle_radius_m >= 0):
            raise ValueError(
                f"PlannerSettings.vehicle_radius_m must be finite and >= 0, got {self.vehicle_radius_m!r}")
        if self.clearance_m is not None:
            _positive("clearance_m", self.clearance_m, "or pass None for half the sensor range")
        if not self.effective_clearance_m < self.sensor_range_m:
            raise ValueError(
                f"PlannerSettings.clearance_m={self.clearance_m!r} must be < sensor_range_m="
                f"{self.sensor_range_m!r} so the followed wall stays in view; pick a smaller "
                "clearance or None")
        if self.follow not in ("left", "right"):
            raise ValueError(f"PlannerSettings.follow must be 'left' or 'right', got {self.follow!r}")
        visible_m = self.sensor_range_m - self.effective_clearance_m
        if self.hit_gap_m is not None:
            _positive("hit_gap_m", self.hit_gap_m, "or pass None")
        if self.leave_free_m is not None:
            _positive("leave_free_m", self.leave_free_m, "or pass None")
        if not self.effective_hit_gap_m < self.effective_leave_free_m <= visible_m + 1e-12:
            raise ValueError(
                f"PlannerSettings: need hit_gap_m ({self.effective_hit_gap_m:g}) < leave_free_m "
                f"({self.effective_leave_free_m:g}) <= sensor_range_m - clearance_m ({visible_m:g}); "
                "pass None for both to get 1/4 and 1/2 of that range")
        _positive("m_line_tolerance_m", self.m_line_tolerance_m, "0.05 m is 2.5 steps at 1 m/s")
        _positive("progress_margin_m", self.progress_margin_m, "e.g. 0.1")
        _positive("return_radius_m", self.return_radius_m, "e.g. 0.25")
        if not self.return_radius_m > self.effective_hit_gap_m:
            raise ValueError(
                f"PlannerSettings.return_radius_m={self.return_radius_m!r} must exceed hit_gap_m="
                f"{self.effective_hit_gap_m:g}: the hit point lies that far off the followed path")
        _positive("goal_tolerance_m", self.goal_tolerance_m, "e.g. 0.05")
        _positive("max_lateral_accel_mps2", self.max_lateral_accel_mps2, "e.g. 4")
        if not (isinstance(self.speed_ramp_s, (int, float)) and math.isfinite(self.speed_ramp_s)
                and self.speed_ramp_s >= 0):
            raise ValueError(f"PlannerSettings.speed_ramp_s must be >= 0 s, got {self.speed_ramp_s!r}")
        _positive("min_clearance_m", self.min_clearance_m, "0.05 m is the default")
        if not (self.min_clearance_m <= 0.1 and self.min_clearance_m < self.effective_clearance_m):
            raise ValueError(
                f"PlannerSettings.min_clearance_m={self.min_clearance_m!r} must be at most 0.1 m and below "
                f"the clearance ({self.effective_clearance_m:g} m); the default is 0.05 m")
        if not isinstance(self.adaptive_standoff, bool):
            raise ValueError(f"PlannerSettings.adaptive_standoff must be True or False, got {self.adaptive_standoff!r}")
        if self.tight_speed_mps is not None:
            _positive("tight_speed_mps", self.tight_speed_mps, "or pass None for half the flight speed")
        if not (isinstance(self.memory_size, int) and self.memory_size >= 16):
            raise ValueError(
                f"PlannerSettings.memory_size must be an int >= 16 (half a scan), got {self.memory_size!r}")

    @property
    def effective_speed_mps(self) -> float:
        """Flight speed: ``speed_mps`` or range / (N Ts) [m/s]."""
        if self.speed_mps is not None:
            return float(self.speed_mps)
        return self.sensor_range_m / (self.horizon_steps * self.sample_time_s)

    @property
    def min_standoff_m(self) -> float:
        """The least kept distance from the vehicle centre: R + c_min [m]."""
        return self.vehicle_radius_m + self.min_clearance_m

    @property
    def effective_tight_speed_mps(self) -> float:
        """Speed at the minimum standoff: ``tight_speed_mps`` or half the flight speed [m/s]."""
        if self.tight_speed_mps is not None:
            return min(float(self.tight_speed_mps), self.effective_speed_mps)
        return 0.5 * self.effective_speed_mps

    @property
    def effective_clearance_m(self) -> float:
        """Clearance beyond the vehicle circle: ``clearance_m`` or range / 2 [m]."""
        return float(self.clearance_m) if self.clearance_m is not None else 0.5 * self.sensor_range_m

    @property
    def standoff_m(self) -> float:
        """Kept distance from the vehicle centre to obstacle points: R + clearance [m]."""
        return self.vehicle_radius_m + self.effective_clearance_m

    @property
    def effective_hit_gap_m(self) -> float:
        """``hit_gap_m`` or (range - clearance) / 4 [m]."""
        if self.hit_gap_m is not None:
            return float(self.hit_gap_m)
        return 0.25 * (self.sensor_range_m - self.effective_clearance_m)

    @property
    def effective_leave_free_m(self) -> float:
        """``leave_free_m`` or (range - clearance) / 2 [m]."""
        if self.leave_free_m is not None:
            return float(self.leave_free_m)
        return 0.5 * (self.sensor_range_m - self.effective_clearance_m)


class Mode(enum.Enum):
    """What the planner is doing."""

    GO_TO_GOAL = "go_to_goal"
    FOLLOW_BOUNDARY = "follow_boundary"
    AT_GOAL = "at_goal"
    UNREACHABLE = "unreachable"


@dataclass(frozen=True)
class PlannerEvent:
    """A change of mode.

    Attributes:
        time_s: time of the step that made the change [s].
        kind: ``"hit"``, ``"leave"``, ``"unreachable"`` or ``"goal"``.
        position_xy: (2,) vehicle position then [m].
        distance_to_goal_m: its distance to the goal [m].
    """

    time_s: float
    kind: str
    position_xy: np.ndarray
    distance_to_goal_m: float


@dataclass(frozen=True)
class PlanStep:
    """The planner's answer for one control period.

    Attributes:
        reference_xy: (horizon_steps, 2) reference positions for the next
            horizon_steps sample times, at the flight speed along the path [m].
        mode: the mode after this step.
        m_line_xy: the current m-line as (start_xy, goal_xy), for overlays.
            Bug2: the fixed start-goal line; online-Bug2: from the current
            position.
    """

    reference_xy: np.ndarray
    mode: Mode
    m_line_xy: tuple[np.ndarray, np.ndarray]


# Module-level aliases of the modes: member access on an Enum class costs a
# descriptor lookup, and step() tests the mode several times.
_GO = Mode.GO_TO_GOAL
_FOLLOW = Mode.FOLLOW_BOUNDARY
_AT_GOAL = Mode.AT_GOAL
_UNREACHABLE = Mode.UNREACHABLE
_F64 = np.dtype(np.float64)


def _as_complex(xy: np.ndarray) -> np.ndarray:
    """(n, 2) float array as an (n,) complex view x + iy (a copy only if needed)."""
    if xy.dtype != _F64:
        xy = np.ascontiguousarray(xy, dtype=np.float64)
    try:
        return xy.view(np.complex128).ravel()
    except ValueError:  # last axis not contiguous
        return np.ascontiguousarray(xy).view(np.complex128).ravel()


def check_point_xy(name: str, value: object) -> np.ndarray:
    """Return ``value`` as a finite float (2,) array or raise ValueError naming it."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (x, y) pair of numbers, got {value!r}") from exc
    if arr.shape != (2,):
        raise ValueError(f"{name} must have shape (2,) (x, y in metres), got shape {arr.shape}")
    if not (math.isfinite(arr[0]) and math.isfinite(arr[1])):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr.copy()


@functools.lru_cache(maxsize=16)
def _fan_table(arcs_key: tuple, half_width_m: float, cell_m: float, standoff_m: float,
               relaxed_m: float) -> np.ndarray:
    """Bit-mask look-up table of the fan (module docstring, "Fan look-up table").

    Returns an (n*n,) int64 array over the cells centred at
    ``(-W + ix*cell, -W + iy*cell)`` of the arc frame, index ``iy*n + ix``. Bit
    ``j`` is set when some point of the cell may lie closer than ``standoff_m``
    to the polyline through the reference points of arc ``j`` (distance from
    the cell centre minus half the cell diagonal); bit ``16 + j`` the same for
    ``relaxed_m``. The outermost ring of cells is all clear: points clipped onto
    it lie farther than ``W - look-ahead`` (> standoff) from every arc point.
    """
    arcs = np.asarray(arcs_key, dtype=complex)  # (K, N)
    n = int(round(2 * half_width_m / cell_m)) + 1
    axis = -half_width_m + cell_m * np.arange(n)
    cells = (axis[None, :] + 1j * axis[:, None]).ravel()  # row = iy
    bits = np.zeros(n * n, dtype=np.int64)
    for j in range(arcs.shape[0]):  # bounded: K candidates
        a = arcs[j, :-1]
        e = arcs[j, 1:] - a
        ee = np.maximum((e * e.conj()).real, 1e-30)
        dist = np.abs(cells - arcs[j, -1])
        ca = cells[:, None] - a[None, :]
        t = np.clip((ca * e.conj()[None, :]).real / ee[None, :], 0.0, 1.0)
        dist = np.minimum(dist, np.abs(ca - t * e[None, :]).min(axis=1))
        low = dist - cell_m * math.sqrt(0.5)
        bits |= (low < standoff_m).astype(np.int64) << j
        bits |= (low < relaxed_m).astype(np.int64) << (16 + j)
    grid = bits.reshape(n, n)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 0
    bits.setflags(write=False)
    return bits


@functools.lru_cache(maxsize=16)
def _leave_table(half_width_m: float, cell_m: float, standoff_m: float, corridor_m: float,
                 leave_free_m: float) -> np.ndarray:
    """Look-up table of the leave test's blocking region, line frame (a quick
    reject only: when it finds nothing the exact free run decides).

    (n*n,) bool over the same kind of grid as :func:`_fan_table` (``x`` along
    the goal direction, ``y`` across): True where a remembered point would make
    the free run shorter than ``leave_free_m``, i.e. ``x > 0``, ``|y| <
    corridor`` and ``x - sqrt(standoff^2 - y^2) < leave_free``, tested at the
    cell centre and its four corners (so a cell touching the region counts).
    """
    n = int(round(2 * half_width_m / cell_m)) + 1
    axis = -half_width_m + cell_m * np.arange(n)
    blocked = np.zeros((n, n), dtype=bool)
    for dx, dy in ((0, 0), (-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5)):  # 5 samples
        x = axis[None, :] + dx * cell_m
        y = axis[:, None] + dy * cell_m
        inside = (x > 0) & (y * y < corridor_m ** 2)
        first = x - np.sqrt(np.maximum(standoff_m ** 2 - y * y, 0.0))
        blocked |= inside & (first < leave_free_m)
    blocked[0, :] = blocked[-1, :] = blocked[:, 0] = blocked[:, -1] = False
    out = blocked.ravel()
    out.setflags(write=False)
    return out


class BugPlannerBase:
    """Memory, m-line motion, boundary following and the mode machine.

    Subclasses define the m-line (:meth:`_m_line`) and the leave rule
    (:meth:`_may_leave`); everything else is shared.
    """

    def __init__(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                 settings: PlannerSettings | None = None) -> None:
        if settings is None:
            settings = PlannerSettings()
        if not isinstance(settings, PlannerSettings):
            raise ValueError(f"settings must be a PlannerSettings, got {type(settings).__name__}")
        self.settings = settings
        self.start_xy = check_point_xy("start_xy", start_xy)
        self.goal_xy = check_point_xy("goal_xy", goal_xy)
        gap = float(np.hypot(*(self.goal_xy - self.start_xy)))
        if gap < 1e-9:
            raise ValueError(
                f"start_xy {self.start_xy.tolist()} equals goal_xy {self.goal_xy.tolist()}: nothing to plan")
        s = settings
        self._goal_c = complex(self.goal_xy[0], self.goal_xy[1])
        self._n = s.horizon_steps
        self._hit_gap = s.effective_hit_gap_m
        self._leave_free = s.effective_leave_free_m
        self._turn = 1.0 if s.follow == "left" else -1.0
        # speed ramp on the m-line (settings.speed_ramp_s): phase in control steps
        self._ramp_steps = s.speed_ramp_s / s.sample_time_s
        self._ramp_phase = 0.0  # the start: from rest
        self._step_index = np.arange(1, self._n + 1, dtype=float)
        # Two geometries: the standoff at the flight speed, and (adaptive) the
        # minimum standoff at the tight speed; one is in force at a time.
        self._nominal = self._geometry(s.standoff_m, s.effective_clearance_m, s.effective_speed_mps)
        self._tight_geometry = (self._geometry(s.min_standoff_m, s.min_clearance_m, s.effective_tight_speed_mps)
                                if s.adaptive_standoff else None)
        self._tight = False
        self._tight_go = False  # GO_TO_GOAL may stay at the minimum standoff (out of a passage)
        self._passage_seen = False  # this lap passed an opening only the minimum standoff fits
        self._use(self._nominal)
        self._reach_m = self._look_m + self._rho
        # Perception memory: ring buffer of complex points x + iy.
        self._mem = np.full(s.memory_size, complex(_FAR_M, _FAR_M))
        self._mem_head = 0
        self._ring = np.arange(s.memory_size)
        # Mode machine.
        self.mode = Mode.GO_TO_GOAL
        self.events: list[PlannerEvent] = []
        self._hit_c = complex(self.start_xy[0], self.start_xy[1])
        self._hit_heading = 0j
        self._departed = False
        self._leave_below_m = math.inf  # leave only closer to the goal than this
        self._hold_xy = self.goal_xy.copy()
        self._new_episode = False
        self._clear_at = 0j
        self._side_points = False
        self._dist = np.full(s.memory_size, math.inf)
        self._clear_radius_m = -1.0

    def _geometry(self, standoff_m: float, clearance_m: float, speed_mps: float) -> dict:
        """Everything that depends on the standoff and the speed (fan, tables)."""
        s = self.settings
        rho = standoff_m
        look_m = speed_mps * self._n * s.sample_time_s
        steps_m = np.arange(1, self._n + 1) * (speed_mps * s.sample_time_s)
        # Fan of arcs in the arc frame (x along the tangent, y to the left of
        # it); the obstacle is on the right when following "left".
        kappa = np.asarray(_FAN_CURVATURE_TIMES_STANDOFF) / rho
        speed = np.minimum(speed_mps, np.sqrt(s.max_lateral_accel_mps2 / np.maximum(np.abs(kappa), 1e-12)))
        arc_s = speed[:, None] * np.arange(0, self._n + 1)[None, :] * s.sample_time_s  # (K, N+1)
        ks = kappa[:, None] * arc_s
        along = arc_s * np.sinc(ks / np.pi)
        toward = 0.5 * kappa[:, None] * arc_s ** 2 * np.sinc(ks / (2 * np.pi)) ** 2
        side = -self._turn  # +1: obstacle to the left of the tangent
        fan = (along + 1j * side * toward)[:, 1:].copy()  # (K, N) reference points, s > 0
        half_width = look_m + rho + _FOLLOW_EXTRA_M + 0.05
        key = tuple(tuple(complex(round(z.real, 12), round(z.imag, 12)) for z in row) for row in fan)
        return {
            "_v": speed_mps, "_rho": rho, "_rho2": rho ** 2,
            "_corridor2": (rho - 0.25 * clearance_m) ** 2,
            "_look_m": look_m, "_steps_m": steps_m, "_steps_c": steps_m.astype(complex),
            "_fan": fan,
            "_table": _fan_table(key, round(half_width, 9), _CELL_M, rho, rho - 0.25 * clearance_m),
            "_cells": int(round(2 * half_width / _CELL_M)) + 1,
            "_grid_offset": half_width / _CELL_M + 0.5,
            "_fan_count": kappa.size,
            "_leave_blocked": _leave_table(round(half_width, 9), _CELL_M, rho, rho - 0.25 * clearance_m,
                                           self._leave_free),
            "_follow_r": rho + _FOLLOW_EXTRA_M,
        }

    def _use(self, geometry: dict) -> None:
        """Put a geometry in force (its fields become the planner's)."""
        self.__dict__.update(geometry)

    def _go_tight(self, tight: bool) -> None:
        if tight != self._tight:
            self._tight = tight
            self._use(self._tight_geometry if tight else self._nominal)
            self._clear_radius_m = -1.0  # the cached "way is clear" was for the other standoff

    @property
    def tight(self) -> bool:
        """True while the planner flies at the minimum standoff (adaptive only)."""
        return self._tight

    # ----------------------------------------------------------------- public
    @property
    def memory_xy(self) -> np.ndarray:
        """(k, 2) copy of the remembered obstacle points (for tests and overlays)."""
        m = self._mem[self._mem.real < 0.5 * _FAR_M]
        return np.stack([m.real, m.imag], axis=1)

    @property
    def hit_point_xy(self) -> np.ndarray:
        """(2,) the last hit point H (the start before any hit)."""
        return np.array((self._hit_c.real, self._hit_c.imag))

    def step(self, time_s: float, position_xy: np.ndarray, scan: RangeScan) -> PlanStep:
        """Plan one control period.

        Args:
            time_s: current time [s] (recorded in events).
            position_xy: (2,) vehicle position, world frame [m] (the GPS).
            scan: this period's :class:`RangeScan`.

        Returns:
            The :class:`PlanStep`: horizon_steps reference points, mode, m-line.

        Raises:
            ValueError: position not a finite (2,) vector, time not finite.
        """
        if type(position_xy) is not np.ndarray or position_xy.shape != (2,):
            position_xy = check_point_xy("position_xy", position_xy)
        x, y = position_xy.tolist()
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"position_xy must be finite, got {[x, y]}")
        if not math.isfinite(time_s):
            raise ValueError(f"time_s must be finite, got {time_s!r}")
        pos = complex(x, y)
        added = self._remember(scan)

        if self.mode is _AT_GOAL or self.mode is _UNREACHABLE:
            return self._hold(pos)
        d_goal = abs(self._goal_c - pos)
        if d_goal <= self.settings.goal_tolerance_m:
            self._event(time_s, "goal", pos, d_goal)
            self.mode = _AT_GOAL
            self._hold_xy = self.goal_xy.copy()
            return self._hold(pos)

        reach = self._reach_m  # the nominal geometry's (the larger): valid for both
        if (self.mode is _GO and not added
                and abs(pos - self._clear_at) < self._clear_radius_m):
            # Nothing new seen and the memory was farther than look-ahead +
            # standoff by more than the distance moved since: still clear.
            clear_way, rel, i_near, d_near = True, None, 0, math.inf
        else:
            rel = self._mem - pos
            dist = self._dist = np.abs(rel)
            i_near = int(dist.argmin())
            d_near = float(dist[i_near])
            # Nothing within look-ahead + standoff: no reference point can come
            # near a remembered point, the way is free.
            clear_way = d_near > reach
            self._clear_at = pos
            self._clear_radius_m = d_near - reach

        ref = None
        if self.mode is _GO:
            base, u, remaining, m_line = self._m_line(pos)
            free = self._go_free_run(rel, u, remaining, clear_way)
            if free <= self._hit_gap and free < remaining:
                self._start_episode(time_s, pos, d_goal)
            else:
                ref = self._line_reference(base, u, min(remaining, free + ((pos - base) * u.conjugate()).real))
                if not clear_way and self._side_points:
                    ref = self._keep_clear(ref, pos)
        if self.mode is _FOLLOW:
            ref, heading = self._boundary_reference(pos, rel, i_near, d_near)
            if self._tight_geometry is not None and not self._tight and not self._passage_seen:
                self._passage_seen = self._passage_across(rel, i_near, d_near)
            if self._new_episode:
                self._hit_heading = heading
                self._new_episode = False
            elif self._returned(pos, heading) and self._passage_seen and not self._tight:
                # A lap at the standoff closed without a leave: the standoff does
                # not fit somewhere. One more lap at the minimum standoff, from
                # here; only if that one closes too is the goal unreachable.
                self._go_tight(True)
                self._hit_c = pos
                self._departed = False
                self._new_episode = True
            elif self._returned(pos, heading):
                self._event(time_s, "unreachable", pos, d_goal)
                self.mode = _UNREACHABLE
                self._hold_xy = np.array((x, y))
                return self._hold(pos)
            on_line = self._may_leave(pos)  # called every step: tracks the m-line side
            if on_line and d_goal < self._leave_below_m:
                base, u, remaining, m_line = self._m_line(pos)
                if clear_way:
                    free = math.inf
                elif remaining > self._leave_free and (
                        self._free_run_near_bound(rel[i_near], u) < self._leave_free
                        or self._leave_blocked_by(rel, u)):
                    free = 0.0  # blocked before leave_free: no leave (cheap tests)
                else:
                    free = self._free_run(rel, u)
                if free >= min(self._leave_free, remaining):
                    self._event(time_s, "leave", pos, d_goal)
                    self._tight_go = self._tight  # out of a tight lap: GO stays tight while needed
                    self._leave_below_m = d_goal - self.settings.progress_margin_m
                    self.mode = _GO
                    # ramp from the speed already along the new m-line
                    along = (heading * u.conjugate()).real / max(abs(heading), 1e-12)
                    self._ramp_phase = max(along, 0.0) * self._ramp_steps
                    ref = self._line_reference(
                        base, u, min(remaining, free + ((pos - base) * u.conjugate()).real))
                    if not clear_way and self._side_points:
                        ref = self._keep_clear(ref, pos)
        if self.mode is not _GO:
            m_line = self._m_line_xy_at(pos)
        return PlanStep(reference_xy=ref.view(np.float64).reshape(self._n, 2), mode=self.mode,
                        m_line_xy=m_line)

    # ------------------------------------------------------- subclass hooks
    def _m_line(self, pos: complex):
        """Return (base point, unit direction, length base->goal, (start_xy, goal_xy)); complex points."""
        raise NotImplementedError

    def _m_line_xy_at(self, pos: complex) -> tuple[np.ndarray, np.ndarray]:
        """The m-line (start_xy, goal_xy) for the overlay."""
        return self._m_line(pos)[3]

    def _may_leave(self, pos: complex) -> bool:
        """The leave rule's geometric part (progress and free way are checked by
        the caller); called once every boundary-following step."""
        raise NotImplementedError

    def _on_hit(self, pos: complex) -> None:
        """Extra bookkeeping at a hit."""

    # ---------------------------------------------------------- internals
    def _event(self, time_s: float, kind: str, pos: complex, d_goal: float) -> None:
        self.events.append(PlannerEvent(time_s=float(time_s), kind=kind,
                                        position_xy=np.array((pos.real, pos.imag)),
                                        distance_to_goal_m=float(d_goal)))

    def _start_episode(self, time_s: float, pos: complex, d_goal: float) -> None:
        self._event(time_s, "hit", pos, d_goal)
        self.mode = Mode.FOLLOW_BOUNDARY
        self._hit_c = pos
        self._departed = False
        self._new_episode = True
        self._passage_seen = False
        # Leave only closer than H and than the previous leave point, by delta:
        # the leave distances then strictly decrease by >= delta (termination).
        self._leave_below_m = min(self._leave_below_m, d_goal - self.settings.progress_margin_m)
        self._on_hit(pos)

    def _returned(self, pos: complex, heading: complex) -> bool:
        r = self.settings.return_radius_m
        dist = abs(pos - self._hit_c)
        if not self._departed:
            self._departed = dist > 2.0 * r
            return False
        # Same place, same direction of travel as just after the hit: a lap.
        return dist < r and (heading * self._hit_heading.conjugate()).real > 0.0

    def _hold(self, pos: complex) -> PlanStep:
        ref = np.broadcast_to(self._hold_xy, (self._n, 2)).copy()
        return PlanStep(reference_xy=ref, mode=self.mode, m_line_xy=self._m_line_xy_at(pos))

    def _remember(self, scan: RangeScan) -> int:
        d = scan.distances_m
        idx = (d < math.inf).nonzero()[0]
        k = idx.size
        if k == 0:
            return 0
        pts = _as_complex(scan.origins_xy)[idx] + d[idx] * _as_complex(scan.directions_xy)[idx]
        cap = self._mem.shape[0]
        if k > cap:
            pts = pts[-cap:]
            k = cap
        head = self._mem_head
        end = head + k
        if end <= cap:  # pragma: no mutate (equivalent: at end == cap the else branch fills the same slots)
            self._mem[head:end] = pts
        else:
            self._mem[head:] = pts[:cap - head]
            self._mem[:end - cap] = pts[cap - head:]
        self._mem_head = end % cap
        return k

    def _passage_across(self, rel: np.ndarray, i_near: int, d_near: float) -> bool:
        """Is there an opening next to the followed point ``q`` that only the
        minimum standoff fits? A remembered point ``m`` with
        ``2 (R + c_min) <= |m - q| < 2 (R + c) + 0.1 m`` whose midpoint with ``q`` is at
        least ``R + c_min`` from every remembered point: a disc of the minimum
        standoff fits between them (a doorway), the standoff's does not. If
        this lap closes, a lap at the minimum standoff is owed before the
        verdict. Pairs on one straight wall have their midpoint on the wall;
        across a corner the wall does not go on beyond ``q`` along ``q - m``
        (that way lies inside the wall), which the last test rejects: neither
        counts. A false "passage" costs a lap, never a verdict."""
        # hi: 2 (R + c) and the follow-curve offset and a table cell each side,
        # the narrowest opening the standoff's follower is sure to pass
        lo, hi = 2.0 * self._tight_geometry["_rho"], 2.0 * self._rho + _PASSAGE_MARGIN_M
        q_rel = rel[i_near]
        width = np.abs(rel - q_rel)
        cand = np.flatnonzero((width >= lo) & (width < hi))
        if cand.size == 0:
            return False
        mid = 0.5 * (rel[cand] + q_rel)  # (k,) relative to the vehicle
        near = np.abs(mid[:, None] - rel[None, :]).min(axis=1)
        ok = near >= 0.5 * lo
        if not ok.any():
            return False
        # the wall goes on beyond q, away from m (a doorway in a wall, not a corner)
        away = (q_rel - rel[cand[ok]]) / width[cand[ok]]
        beyond = q_rel + _PASSAGE_PROBE_M * away
        return bool((np.abs(beyond[:, None] - rel[None, :]).min(axis=1) < _PASSAGE_NEAR_M).any())

    def _go_free_run(self, rel, u: complex, remaining: float, clear_way: bool) -> float:
        """Free run along the m-line, choosing the standoff (adaptive).

        At the standoff first. When that is blocked short of the goal, the
        minimum standoff is put in force if its free run reaches the goal (the
        final approach to a goal nearer a wall than the standoff) or, just out
        of a tight lap, still allows progress (the way out of a passage).
        Sets the geometry in force and ``self._side_points``.
        """
        if clear_way:
            self._go_tight(False)
            self._tight_go = False
            return math.inf
        self._go_tight(False)
        free = self._free_run(rel, u)
        if free > self._hit_gap or free >= remaining or self._tight_geometry is None:
            if not (self._tight_go and self._side_points):
                self._tight_go = False
                return free
            # out of a tight lap and still between walls closer than the
            # standoff: stay at the minimum standoff until clear of them (a hit
            # in here must start a lap its follower can close)
            self._go_tight(True)
            return self._free_run(rel, u)
        self._go_tight(True)
        free_t = self._free_run(rel, u)
        # final approach: the goal is near (within look-ahead + standoff) and
        # the minimum standoff reaches it; far goals keep the standoff (a hit)
        if (free_t >= remaining and remaining <= self._reach_m) or (self._tight_go and free_t > self._hit_gap):
            return free_t
        if self._tight_go:
            return free_t  # blocked at the minimum standoff too: the hit is a tight one
        self._go_tight(False)
        return self._free_run(rel, u)  # (restores _side_points of the standoff)

    def _free_run_near_bound(self, q_rel: complex, u: complex) -> float:
        """Upper bound of the free run along ``u`` from the nearest point alone
        (scalar; spares the vectorised check when that point already blocks)."""
        loc = q_rel * u.conjugate()
        b2 = loc.imag * loc.imag
        if loc.real <= 0.0 or b2 >= self._corridor2:
            return math.inf
        return max(0.0, loc.real - math.sqrt(max(self._rho2 - b2, 0.0)))

    def _leave_blocked_by(self, rel: np.ndarray, u: complex) -> bool:
        """Table test: does a remembered point block the first leave_free metres along u?"""
        g = (rel * (u.conjugate() / _CELL_M) + self._grid_offset * (1 + 1j)).view(np.float64)
        gi = np.minimum(g.astype(np.int64).view(np.uint64), self._cells - 1)
        return bool(self._leave_blocked.take(gi[1::2] * self._cells + gi[0::2]).any())

    def _free_run(self, rel: np.ndarray, u: complex) -> float:
        """Distance the centre can move along unit ``u`` keeping the standoff
        from the remembered points in the corridor ahead. Sets
        ``self._side_points`` when points beside the corridor lie within the
        standoff of the line (then the keep-clear pass must run)."""
        loc = rel * u.conjugate()  # real: along u, imag: across
        along = loc.real
        b2 = np.square(loc.imag)
        first = along - np.sqrt(np.maximum(self._rho2 - b2, 0.0))
        side = b2 >= self._corridor2
        self._side_points = bool(((b2 < self._rho2) & side).any())
        # Only points in the corridor and ahead block; points behind
        # (along <= 0) never do: moving along u takes the centre away from them.
        first[side | (along <= 0.0)] = math.inf
        return max(0.0, float(first.min()))

    def _line_reference(self, base: complex, u: complex, s_max: float) -> np.ndarray:
        steps = self._steps_m
        if self._ramp_phase < self._ramp_steps:
            # distances of a speed rising linearly to v over speed_ramp_s
            frac = np.minimum((self._ramp_phase + self._step_index) / self._ramp_steps, 1.0)
            steps = np.cumsum(frac) * (self._v * self.settings.sample_time_s)
            self._ramp_phase += 1.0
        elif s_max >= self._look_m:
            return self._steps_c * u + base
        return (np.minimum(steps, max(s_max, 0.0)) * u) + base

    def _boundary_reference(self, pos: complex, rel: np.ndarray, i_near: int, d_near: float):
        """Boundary-following reference (module docstring); returns (ref, heading)."""
        q_rel = complex(rel[i_near])
        normal = -q_rel / d_near if d_near > 1e-9 else 1.0 + 0j  # outward, from q to the vehicle
        tangent = normal * (-1j * self._turn)  # -90 deg for "left", +90 deg for "right"
        base = pos + q_rel + self._follow_r * normal  # on the followed offset curve
        # Memory in grid units of the arc frame, clipped onto the table.
        scale = tangent.conjugate() / _CELL_M
        g = (rel * scale + ((pos - base) * scale + self._grid_offset * (1 + 1j))).view(np.float64)
        # Clip both sides in one call: negative cells wrap to huge unsigned
        # values, and both ends land on the (all-clear) last cell.
        gi = np.minimum(g.astype(np.int64).view(np.uint64), self._cells - 1)
        mask = int(np.bitwise_or.reduce(self._table.take(gi[1::2] * self._cells + gi[0::2])))
        strict = mask & 0xFFFF
        j = (~strict & (strict + 1)).bit_length() - 1  # first arc proven clear
        if j < self._fan_count:
            ref = base + self._fan[j] * tangent
        else:  # no arc proven clear (a concave corner): best relaxed one, pushed out
            relaxed = mask >> 16
            j = min((~relaxed & (relaxed + 1)).bit_length() - 1, self._fan_count - 1)
            ref = self._keep_clear(base + self._fan[j] * tangent, pos)
        return ref, tangent

    def _keep_clear(self, ref: np.ndarray, pos: complex) -> np.ndarray:
        """Push reference points out to the standoff from their nearest remembered point."""
        # Only points within (farthest reference point + standoff) of the
        # vehicle can be within the standoff of a reference point; one more
        # standoff covers points moved by the push-out itself.
        mem = self._mem[self._dist < float(np.abs(ref - pos).max()) + 2.0 * self._rho]
        if mem.size == 0:
            return ref
        for _ in range(_KEEP_CLEAR_PASSES):  # bounded: a few passes suffice between two walls
            diff = ref[:, None] - mem[None, :]
            dist = np.abs(diff)
            j = dist.argmin(axis=1)
            rows = np.arange(ref.shape[0])
            dmin = dist[rows, j]
            bad = np.flatnonzero(dmin < self._rho * (1.0 - 1e-9))
            if bad.size == 0:
                break
            off = diff[bad, j[bad]]
            dm = np.maximum(dmin[bad], 1e-12)
            ref = ref.copy()
            ref[bad] = mem[j[bad]] + off * (self._rho / dm)
        return ref
