"""VisBug (Lumelsky and Skewis 1990): Bug2 that uses its range to cut to the m-line.

::

    Bug2 (the fixed m-line, its leave on the line: :mod:`.bug2`), and while following:
        among the points Q of the m-line segment closer to the goal than the leave
        threshold (the hit point's and the previous leave's, by delta), the one
        nearest the goal that the ring shows reachable in a straight line (the disc
        of the standoff moves from x to Q past everything the ring sees and the
        memory holds, within what the ring proves, R + range - standoff)
        found, and the way toward it free (the follower's test): leave toward Q
            (event "leave"; ``shortcuts`` records Q); GO_TO_GOAL flies x -> Q and the
            m-line from where it meets it
        back at the hit point after a lap: UNREACHABLE, as Bug2; a lap whose hit point
            lies off the m-line (a hit on the way to Q, which ends the cuts for the
            flight) first flies a fallback lap under online-Bug2's rule (the way free
            toward the goal, closer than that hit by delta; event "fallback lap"), since
            Bug2's proof needs its hit point on the line; a leave there off the line flies
            straight at the goal (online-Bug2's motion) until it meets the m-line

The candidates are :data:`SHORTCUT_SAMPLES` points of the qualifying part of the
segment within the ring's proof of the vehicle, nearest the goal first (VisBug-21's
"farthest visible point of the m-line"). On the paper's 0.4 m ring the proof reaches
0.2 m: VisBug is Bug2 with a look a little ahead; on a lookout ring it cuts corners
of 1.8 m.

A cut is taken only where the ring proves the straight way to Q free for the disc of
the standoff and the motion to it will not stop for what the memory holds (its own free
run reaches Q): a hit before the m-line was the way two false "unreachable" verdicts
came about (indoor seeds 29039 and 29046: the threshold, measured at a Q never reached,
was stricter than the hit point's).

Termination and verdict: Bug2's (:mod:`.bug2`): a leave's progress is measured at Q,
a point of the m-line closer than the threshold by delta, so the leave distances
fall by delta; the lap's return is Bug2's proof when its hit point is on the m-line,
online-Bug2's (:mod:`.online_bug2`) after the fallback lap when it is not; a failed cut
raises the threshold at most once a flight (to that hit point's), then no more cuts. Path:
at most Bug2's bound (Lumelsky and Skewis: a shortcut replaces a stretch of boundary
by a straight segment that the ring proves free).
"""

from __future__ import annotations

import math

import numpy as np

from quadbug_mj.planning.bug2 import Bug2Planner
from quadbug_mj.planning.com import FallbackLap
from quadbug_mj.planning.motion import free_range_m
from quadbug_mj.planning.settings import Mode, PlannerSettings

__all__ = ["VisBugPlanner", "SHORTCUT_SAMPLES"]

#: m-line points tried a boundary step (every 1/15 of the qualifying stretch in sight).
SHORTCUT_SAMPLES = 16


class VisBugPlanner(FallbackLap, Bug2Planner):
    """VisBug: Bug2 cutting to the m-line points it sees (module docstring).

    Args:
        start_xy, goal_xy: (2,) [m].
        settings: :class:`PlannerSettings`.

    Attributes:
        shortcuts: (time_s, (2,) Q) of every leave toward an m-line point off the line.
    """

    def __init__(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                 settings: PlannerSettings | None = None) -> None:
        super().__init__(start_xy, goal_xy, settings)
        self._q: complex | None = None  # the m-line point a leave would cut to, this step
        self._cut: complex | None = None  # the one GO_TO_GOAL flies to, after a leave
        self._cuts_off = False  # a cut ended in a hit before the m-line: Bug2 from then on
        self._offline_hit = False  # pragma: no mutate (read only after a hit sets it)
        self.shortcuts: list[tuple[float, np.ndarray]] = []

    def _on_hit(self, pos: complex) -> None:
        super()._on_hit(pos)
        if self._cut is not None:
            self._cuts_off = True  # a hit on the way to Q: no more cuts this flight
        self._cut = None
        # a hit off the m-line (on the way to a cut's point): Bug2's proof needs its hit
        # point on the line; its lap closing first flies a fallback lap under online-Bug2's
        # rule (the way free toward the goal, closer than this hit by delta)
        self._offline_hit = self._off_line(pos)

    def _lap_is_proof(self) -> bool:
        return not self._offline_hit  # Bug2's proof needs its hit point on the m-line

    def _visible_point(self, pos: complex) -> complex | None:
        """The m-line point nearest the goal, closer than the threshold, that the disc
        reaches straight from ``pos`` (module docstring), or None."""
        offset, along = self._offset_and_along(pos)
        reach = self._proof_m
        if abs(offset) >= reach:  # pragma: no mutate (at exactly the reach the stretch below is empty too)
            return None
        # the stretch of the segment in sight, and closer to the goal than the threshold
        half = math.sqrt(reach * reach - offset * offset)
        lo = max(along - half, self._line_len - self._leave_below_m, 0.0)
        hi = min(along + half, self._line_len)
        if not lo < hi:  # pragma: no mutate (lo == hi: a single point, a measure-zero tie)
            return None
        pts = self._seen_points(pos)
        rho = self.settings.standoff_m
        for a in np.linspace(hi, lo, SHORTCUT_SAMPLES):
            q = self._start_c + a * self._u
            v = q - pos
            dist = abs(v)
            if dist < 1e-9:
                return q
            # (relative 1e-12: a point at the proof's edge is in sight, the square root's rounding aside)
            if (free_range_m(pts, v / dist, rho, reach) >= dist * (1.0 - 1e-12)
                    and self._free_run(self._mem - pos, v / dist) >= dist):
                return q  # in sight, and the motion to it will not call it a hit (its own free run)
        return None

    def _may_leave(self, pos: complex) -> bool:
        on_line = super()._may_leave(pos)
        self._q = None
        if on_line or self._fallback:
            return True  # Bug2's leave, or online-Bug2's in a fallback lap
        if self._cuts_off:
            return False
        self._q = self._visible_point(pos)
        return self._q is not None

    def _leave_d(self, d_goal: float) -> float:
        return d_goal if self._q is None else abs(self._goal_c - self._q)

    def _leave_threshold(self, d_goal: float) -> float:
        if self._q is not None:
            self._cut = self._q
            self.shortcuts.append((self._now, np.array((self._q.real, self._q.imag))))
        elif self._fallback and self._off_line(self._here):
            # online-Bug2's leave off the m-line: straight at the goal as online-Bug2 (the
            # m-line from a projection far off would run through the walls between)
            self._cut = self._goal_c
        return self._leave_d(d_goal) - self.settings.progress_margin_m

    def _leave_line(self, pos: complex):
        if self._q is not None:
            return self._line_to(pos, self._q)
        offset, along = self._offset_and_along(pos)
        if self._fallback and not (abs(offset) <= self.settings.m_line_tolerance_m and 0.0 <= along):
            return self._line_to(pos, self._goal_c)  # online-Bug2's leave: toward the goal
        return super()._leave_line(pos)

    def _off_line(self, pos: complex) -> bool:
        """Farther from the m-line than its tolerance."""
        return abs(self._offset_and_along(pos)[0]) > self.settings.m_line_tolerance_m

    def _line_to(self, pos: complex, q: complex):
        v = q - pos
        dist = abs(v)
        u = self._u
        if dist > 1e-9:  # pragma: no mutate (dist exactly 1e-9 or 0: measure zero)
            u = v / dist
        return pos, u, dist + abs(self._goal_c - q), self._m_line_xy

    def _m_line(self, pos: complex):
        cut = self._cut
        if cut is not None and self.mode is Mode.GO_TO_GOAL:
            # the straight way from off the line meets it only at Q: to Q, then Bug2's (from
            # beyond the goal, the line back would start at a projection inside a wall)
            if self._off_line(pos):
                return self._line_to(pos, cut)
            self._cut = None  # on the m-line: Bug2's from here
        return super()._m_line(pos)
