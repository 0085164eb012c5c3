"""Bug1 (Lumelsky and Stepanov 1987): go round the whole obstacle, then leave at the
point of it closest to the goal.

::

    GO_TO_GOAL: straight at the goal (the line from where the vehicle is), as online-Bug2
    FOLLOW_BOUNDARY from a hit point H:
        explore: follow a whole lap; remember the point L closest to the goal among
            those with the way toward the goal free and closer than H (and the
            previous leave) by delta; no leave
        the lap closes at H:
            no such point: UNREACHABLE (the shared verdicts first: a tight lap where
                an opening only the minimum standoff fits was seen, a near lap)
            else (event "closest"): follow on to L the shorter way round (turning
                back when L lies beyond half the lap), and leave there (event "leave")
        not able to leave within return_radius of L (noise, a way just shut): one
            more lap leaving at any point the rule allows (event "fallback lap");
            its closing is UNREACHABLE

Termination: each leave is closer to the goal than the hit point and the previous
leave by delta (at most ``|start - goal| / delta + 1`` episodes); an episode flies at
most a lap, the way to L (half a lap), a fallback lap and the shared extra laps of
:mod:`quadbug_mj.planning.base`. Verdict: a lap that found no point with the way free
closer than H proves the boundary encloses the goal (its point nearest a goal outside
has the way free and is closer than H). Path: Lumelsky and Stepanov's bound
``L <= D + 1.5 sum_i p_i`` over the grown obstacles met (a lap and at most half of one
each); the tight and fallback laps add their perimeters, as for Bug2 (:mod:`.bug2`).
"""

from __future__ import annotations

import numpy as np

from quadbug_mj.planning.online_bug2 import OnlineBug2Planner
from quadbug_mj.planning.settings import PlannerSettings

__all__ = ["Bug1Planner"]

_EXPLORE, _TO_CLOSEST, _ANY = 0, 1, 2


class Bug1Planner(OnlineBug2Planner):
    """Bug1: a whole lap, then leave at the closest point (module docstring).

    Args:
        start_xy, goal_xy: (2,) [m].
        settings: :class:`PlannerSettings`.
    """

    def __init__(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                 settings: PlannerSettings | None = None) -> None:
        super().__init__(start_xy, goal_xy, settings)
        self._phase = _EXPLORE
        self._best: tuple[float, complex, float] | None = None  # the lap's closest point: d_goal, where, lap [m]

    @property
    def leave_point_xy(self) -> np.ndarray | None:
        """(2,) the closest point the lap found (where Bug1 leaves), None before it."""
        return None if self._best is None else np.array((self._best[1].real, self._best[1].imag))

    def _on_hit(self, pos: complex) -> None:
        self._phase = _EXPLORE
        self._best = None
        self._set_turn(1.0 if self.settings.follow == "left" else -1.0)

    def _may_leave(self, pos: complex) -> bool:
        if self._phase == _EXPLORE:
            if self._best is None:
                return True  # a candidate: test its way
            d_goal = abs(self._goal_c - pos)
            return d_goal < self._best[0]  # pragma: no mutate (a tie is as close: either is Bug1's point)
        if self._phase == _TO_CLOSEST:
            off = abs(pos - self._best[1])
            return off < self.settings.return_radius_m  # pragma: no mutate (exactly on the radius: either)
        return True

    def _accept_leave(self, pos: complex, d_goal: float) -> bool:
        if self._phase == _EXPLORE:
            self._best = (d_goal, pos, self._lap_m)
            return False
        return True

    def _closed_lap(self, time_s: float, pos: complex, d_goal: float) -> bool:
        if self._phase == _EXPLORE:
            if self._best is None:
                return False  # nothing closer with the way free: the shared verdicts
            self._phase = _TO_CLOSEST
            self._event(time_s, "closest", pos, d_goal)
            lap = self._lap_m
            if self._best[2] > 0.5 * lap:  # pragma: no mutate (at exactly half a lap both ways are as short)
                self._set_turn(-self._turn)  # the shorter way back round (starts a lap here)
            else:
                self._new_lap_here(pos)
            return True
        if self._phase == _TO_CLOSEST:
            self._phase = _ANY
            self._event(time_s, "fallback lap", pos, d_goal)
            self._new_lap_here(pos)
            return True
        return False
