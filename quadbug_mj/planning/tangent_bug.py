"""TangentBug (Kamon, Rimon and Rivlin 1998): a range-sensor bug that heads for the
tangent points of what it sees and leaves a boundary when the free space it sees
reaches closer to the goal than the boundary does.

::

    motion to goal (GO_TO_GOAL), every period:
        F_T = the free range toward the goal T (as DistBug's, from the whole ring)
        the way to T free as far as the ring proves: head for T
        else: the endpoints O_i of the obstacles the ring sees (a beam that hits
            beside one that does not, or beside a hit farther than the follower's
            link), each pushed off the obstacle by the standoff, sideways toward the
            free beam; head for the one minimising d(x, O_i) + d(O_i, T)
        no delta nearer the goal over 2 pi (R + range) of path (the circumference of
            the ring's reach: going round what it sees) is a local minimum too
        d(x, O) + d(O, T) back up by delta from its least since the last hit (a local
            minimum, the trap Kamon et al. switch to boundary following at): straight
            at the goal from there, to the hit the follower needs (it follows what it
            remembers, within the follow range)
        blocked on that heading: a hit (the shared rule), boundary following
    boundary following, toward the endpoint the motion to goal headed for (the side of
    the line to the goal it lies on; none seen: the settings' side):
        d_followed = the least distance to T of the followed boundary grown by the
            standoff, over the episode (its remembered points, minus the standoff)
        d_reach = d(x, T) - F_T: the point toward T that the ring proves reachable
        leave (event "leave") when the way is free, d_reach < d_followed - delta and
            (our addition, for termination) closer than the hit point and the previous
            leave by delta, as online-Bug2
        back at the hit point after a lap: "fallback lap" under online-Bug2's rule
        (the hit point's threshold), whose closing is UNREACHABLE

With a range near zero F_T is near zero and no endpoint lies farther than the ring's
reach: the motion to goal runs straight at the goal until a hit, and the leave
becomes ``d(x, T) < d_followed - delta``, the contact bug Kamon et al. say TangentBug
reduces to (a leave only closer to the goal than every point of the followed
boundary).

Termination (Kamon et al.): a leave reaches a point closer to T than the followed
boundary's closest point by delta, so each obstacle is left for good and the leaves
make progress; the endpoint heading decreases d(x, O) + d(O, T) while no hit happens.
As for DistBug, the ring's 32 beams may miss a thin obstacle at range; the fallback
lap keeps an episode finite, and its closing is online-Bug2's proof
(:mod:`.online_bug2`). Path: no closed-form bound is published; Ng and Braunl (2007)
found it the shortest of the family in three of their four environment types.
"""

from __future__ import annotations

import math

import numpy as np

from quadbug_mj.planning.com import FallbackLap
from quadbug_mj.planning.memory import as_complex
from quadbug_mj.planning.online_bug2 import OnlineBug2Planner
from quadbug_mj.planning.settings import Mode, PlannerSettings

__all__ = ["TangentBugPlanner"]

#: An endpoint within this of the last step's subgoal is the same one, followed as it
#: moves (the vehicle moves 2 cm a period; the end of a wall's visible part moves with
#: it by about as much, a corner not at all).
SUBGOAL_TRACK_M = 0.3


class TangentBugPlanner(FallbackLap, OnlineBug2Planner):
    """TangentBug: tangent-point motion to goal, d_reach / d_followed leaves (module
    docstring).

    Args:
        start_xy, goal_xy: (2,) [m].
        settings: :class:`PlannerSettings`.

    Attributes:
        subgoal_xy: (2,) the point the last motion-to-goal step headed for (the goal, or
            a pushed-off endpoint).
    """

    def __init__(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                 settings: PlannerSettings | None = None) -> None:
        super().__init__(start_xy, goal_xy, settings)
        s = self.settings
        self._d_followed = math.inf
        self.subgoal_xy = self.goal_xy.copy()
        self.d_reach_m = math.inf  # of the last boundary step (for tests)
        self._h_min = math.inf  # the heuristic distance of the heading kept: its least
        self._subgoal_c = self._goal_c
        self._straight = False  # past a local minimum: straight at the goal until the next hit
        # the watchdog of the motion to goal: its nearest to the goal, the path since, the last position
        self._go_best_d, self._go_path_m, self._go_prev = math.inf, 0.0, complex(*self.start_xy)
        self._go_budget_m = 2.0 * math.pi * (s.vehicle_radius_m + s.sensor_range_m)  # the ring's reach round

    def _lap_is_proof(self) -> bool:
        return False  # d_reach's rule is no threshold: the fallback lap first

    def _on_hit(self, pos: complex) -> None:
        super()._on_hit(pos)
        self._d_followed = math.inf
        # follow toward the endpoint the motion to goal headed for (Kamon et al.): the side
        # it lies on of the line to the goal; none seen: the settings' side
        target = self._subgoal_c
        if target == self._goal_c:
            target = self._best_heading(pos)[0]
        side = ((target - pos) * (self._goal_c - pos).conjugate()).imag
        home = 1.0 if self.settings.follow == "left" else -1.0
        self._set_turn(home if target == self._goal_c or side == 0.0 else math.copysign(1.0, side))
        self._h_min = math.inf  # a new motion to goal after the next leave
        self._straight = False
        self._go_best_d, self._go_path_m, self._go_prev = math.inf, 0.0, pos

    def _subgoal(self, pos: complex) -> complex:
        """The goal, or the endpoint minimising d(x, O) + d(O, T) (module docstring)."""
        if self._straight:
            return self._goal_c
        # the progress watchdog of the motion to goal: no delta nearer the goal over the
        # circumference of the ring's reach (going round what it sees, endpoint after
        # endpoint, the heuristic never rising by delta on any one of them)
        d = abs(self._goal_c - pos)
        self._go_path_m += abs(pos - self._go_prev)
        self._go_prev = pos
        if d < self._go_best_d - self.settings.progress_margin_m:
            self._go_best_d, self._go_path_m = d, 0.0
        elif self._go_path_m > self._go_budget_m:
            self._straight = True
            return self._goal_c
        target, h = self._best_heading(pos)
        # the heuristic of the heading kept since it was taken (the same endpoint, moved
        # less than SUBGOAL_TRACK_M, or the goal): back up by delta from its least is a
        # local minimum (Kamon et al.'s switch to boundary following)
        if abs(target - self._subgoal_c) >= SUBGOAL_TRACK_M:
            self._h_min = h
        elif h > self._h_min + self.settings.progress_margin_m:
            self._straight = True  # straight on at the goal, to the hit the follower needs
            return self._goal_c
        else:
            self._h_min = min(self._h_min, h)
        return target

    def _best_heading(self, pos: complex) -> tuple[complex, float]:
        """(subgoal, its d(x, O) + d(O, T)): the goal when its way is free as far as the
        ring proves or no endpoint is seen, else the best endpoint's tangent point."""
        f, d, _ = self._free_toward_goal(pos)
        limit = self._proof_m
        scan = self._scan
        if f >= min(d, limit) - 1e-9 or scan is None:
            return self._goal_c, d
        dist = scan.distances_m
        hit = np.isfinite(dist)
        dirs = as_complex(scan.directions_xy)
        order = np.argsort(np.angle(dirs))
        dirs, dist, hit = dirs[order], dist[order], hit[order]
        reach = np.where(hit, dist, 0.0)  # pragma: no mutate (a beam without a hit is no endpoint)
        pts = as_complex(scan.origins_xy)[order] + reach * dirs
        rho = self.settings.standoff_m
        cands = []
        for step in (1, -1):  # the neighbour after (counter-clockwise) and before each beam
            nb = np.roll(np.arange(dist.size), -step)
            edge = hit & (~hit[nb] | (np.abs(pts - pts[nb]) > self._link_m))
            # the tangent from the vehicle to the endpoint's disc of the standoff, on the
            # free side: the heading that passes the endpoint at the standoff
            v = pts[edge] - pos
            length = np.abs(v)
            ok = length > rho * (1.0 + 1e-9)
            v, length = v[ok], length[ok]
            turn = np.exp(step * 1j * np.arcsin(rho / length))
            cands.append(pos + v / length * turn * np.sqrt(length * length - rho * rho))
        cand = np.concatenate(cands)
        if cand.size == 0:
            return self._goal_c, d
        h = np.abs(cand - pos) + np.abs(self._goal_c - cand)
        i = int(h.argmin())
        # keep heading for the endpoint of the last step (moved less than SUBGOAL_TRACK_M)
        # unless another is shorter by delta: two endpoints of about equal heuristic would
        # otherwise take turns and hold the vehicle still between them
        j = int(np.abs(cand - self._subgoal_c).argmin())
        if abs(cand[j] - self._subgoal_c) < SUBGOAL_TRACK_M and h[j] <= h[i] + self.settings.progress_margin_m:
            i = j
        return complex(cand[i]), float(h[i])

    def _m_line(self, pos: complex):
        if self.mode is not Mode.GO_TO_GOAL:
            return OnlineBug2Planner._m_line(self, pos)
        target = self._subgoal(pos)
        self._subgoal_c = target
        self.subgoal_xy = np.array((target.real, target.imag))
        if target == self._goal_c:
            return OnlineBug2Planner._m_line(self, pos)
        delta = target - pos
        d = abs(delta)
        u = complex(1.0)  # pragma: no mutate (at its subgoal exactly, any heading: measure zero)
        if d:
            u = delta / d
        return pos, u, d + abs(self._goal_c - target), (np.array((pos.real, pos.imag)), self.subgoal_xy.copy())

    def _leave_line(self, pos: complex):
        return OnlineBug2Planner._m_line(self, pos)  # a leave heads for the goal

    def _m_line_xy_at(self, pos: complex):
        return OnlineBug2Planner._m_line(self, pos)[3]

    def _may_leave(self, pos: complex) -> bool:
        followed = self._mem[self._followed]
        if followed.size:
            near = float(np.abs(followed - self._goal_c).min()) - self.settings.standoff_m
            if near < self._d_followed:
                self._d_followed = near
        if self._fallback:
            return True  # online-Bug2's rule: the threshold does the rest
        d = abs(self._goal_c - pos)
        if d - self._proof_m >= self._d_followed - self.settings.progress_margin_m:
            self.d_reach_m = math.inf  # (not computed) even F at the ring's proof would not do
            return False
        f, d, _ = self._free_toward_goal(pos)
        self.d_reach_m = d - f
        return self.d_reach_m < self._d_followed - self.settings.progress_margin_m
