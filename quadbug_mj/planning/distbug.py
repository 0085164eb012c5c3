"""DistBug (Kamon and Rivlin 1997): a range-sensor bug that leaves when the free
range toward the goal promises progress.

::

    GO_TO_GOAL: straight at the goal from where the vehicle is (as online-Bug2)
    FOLLOW_BOUNDARY: leave (event "leave") when the way is free (the follower's test)
        and
            F >= d(x, T)                      (the goal in free view), or
            d(x, T) - F <= d_min - step
        with F the free range toward the goal: how far the disc of the standoff can
        move toward T past everything the ring sees now and the memory holds, at
        most what the ring can prove (R + range - standoff); d_min the closest the
        vehicle has been to the goal; step = progress_margin_m
        back at the hit point after a lap: "fallback lap" under online-Bug2's rule
        (the hit point's threshold), whose closing is UNREACHABLE
        a hit farther from the goal than a second-rule leave promised: "broken
        promise", the episode leaves under online-Bug2's local test closer than the
        hit and d_min by delta; its lap closing flies the fallback lap

The range is the whole ring's: with a lookout ring (``sensor_range_m`` above the
follow range, :class:`~quadbug_mj.planning.settings.PlannerSettings`) F reaches up to
the ring's range, which is what range buys this planner; on the paper's 0.4 m ring
F is at most 0.2 m.

Termination (Kamon and Rivlin): after a leave by the second rule the vehicle flies F
toward T, so the next hit lies at most ``d_min - step`` from it: the hit distances fall
by ``step`` and there are at most ``|start - goal| / step + 1`` hits; a leave by the
first rule reaches the goal. The ring's 32 beams may miss a thin obstacle at range,
so F can promise too much: the next hit may then lie farther than ``d_min - step``;
the fallback lap keeps an episode finite, and a hit farther than the promise (d_min at
the leave less half the step) is a "broken promise": that episode leaves only closer than
the hit point and d_min by step (so d_min falls by at least half a step every episode),
under online-Bug2's local test (our completion: a ring that missed a door post's edge made
the same leave and hit for 25 minutes). Verdict: online-Bug2's (:mod:`.online_bug2`),
after the fallback lap; a lap that closes under the hit point's threshold directly is
the same proof. Path: Kamon and Rivlin bound it by Bug2's.
"""

from __future__ import annotations

import math

import numpy as np

from quadbug_mj.planning.com import FallbackLap
from quadbug_mj.planning.motion import free_range_m
from quadbug_mj.planning.online_bug2 import OnlineBug2Planner
from quadbug_mj.planning.settings import PlannerSettings

__all__ = ["DistBugPlanner", "free_range_m"]


class DistBugPlanner(FallbackLap, OnlineBug2Planner):
    """DistBug: leave when the free range toward the goal promises progress (module
    docstring).

    Args:
        start_xy, goal_xy: (2,) [m].
        settings: :class:`PlannerSettings`.
    """

    def __init__(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                 settings: PlannerSettings | None = None) -> None:
        super().__init__(start_xy, goal_xy, settings)
        # F of the last boundary step (for tests and overlays; set before it is read)
        self.free_range_m = 0.0  # pragma: no mutate
        self._by_range = False  # the last step's leave test passed by the second rule
        self._promise_m = math.inf  # the next hit's distance a second-rule leave promised
        self._broken = False  # this episode's hit broke that promise: online-Bug2's rule

    def _on_hit(self, pos: complex) -> None:
        super()._on_hit(pos)
        d_goal = abs(self._goal_c - pos)
        self._broken = d_goal > self._promise_m
        if self._broken:
            # F promised a hit at most d_min - step away and the ring missed what is here:
            # this episode leaves under online-Bug2's local test, closer than the hit and
            # than d_min by delta (d_min then falls by delta or half a step every episode:
            # termination); a lap closing without a leave flies the fallback lap
            self._leave_below_m = min(d_goal, self._closest_m) - self.settings.progress_margin_m
            self._event(self._now, "broken promise", pos, d_goal)
        self._promise_m = math.inf

    def _lap_is_proof(self) -> bool:
        return False  # F's rule is no threshold: the fallback lap first

    def _episode_threshold(self, d_goal: float) -> float:
        return math.inf  # the rule is F's (_may_leave); the fallback lap sets the hit point's

    def _leave_threshold(self, d_goal: float) -> float:
        if self._by_range and not (self._fallback or self._broken):
            # Kamon and Rivlin: the next hit lies at most d_min - step from the goal; held
            # to half the step (the hit is declared a little short of F's end)
            self._promise_m = self._closest_m - 0.5 * self.settings.progress_margin_m
        return math.inf

    def free_range(self, pos: complex) -> float:
        """F at ``pos`` (module docstring): from this step's scan and the memory."""
        return self._free_toward_goal(pos)[0]

    def _may_leave(self, pos: complex) -> bool:
        if self._fallback or self._broken:
            return True  # online-Bug2's rule: the threshold does the rest
        d = abs(self._goal_c - pos)
        f = self.free_range_m = self.free_range(pos)
        self._by_range = f < d  # the goal not in free view: a leave here makes a promise
        return f >= d or d - f <= self._closest_m - self.settings.progress_margin_m
