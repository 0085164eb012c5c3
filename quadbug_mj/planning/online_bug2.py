"""Online-Bug2, the paper's variant (section 2-2): the m-line is redrawn from
the current position every control period.

In free space the vehicle therefore flies straight at the goal; the paper's
pseudo-code leaves a boundary as soon as "the path to the goal is not blocked",
which alone can circle an obstacle forever. Here the leave rule carries a
progress condition that makes it terminate::

    m-line = segment x -> goal, redrawn every period
    GO_TO_GOAL: reference straight at the goal, cut short at the obstacle seen
        ahead (as in Bug2); free run <= hit_gap: hit point H (event "hit")
    FOLLOW_BOUNDARY: boundary-following arc at the standoff; leave (event
        "leave") when
            the free run toward the goal >= min(leave_free, |x - goal|)   and
            |x - goal| < min(|H - goal|, |L_prev - goal|) - delta
        (L_prev the previous leave point, delta = progress_margin_m);
        back at H after a lap: UNREACHABLE (event "unreachable").

Termination. Let ``T_k = min(|H_j - goal|, |L_j - goal| : j <= k) - delta`` be
the threshold in force during boundary episode ``k``. A leave at ``L_k``
requires ``|L_k - goal| < T_k``, and the next threshold is at most
``|L_k - goal| - delta``, so the leave distances strictly decrease by at least
delta: there are at most ``|start - goal| / delta + 1`` leaves. Each boundary
episode ends by a leave or by the return to its hit point: the vehicle follows
one finite boundary in one direction, so within one lap (one perimeter of the
grown obstacle) it either meets a leave point or comes back to H. Each
GO_TO_GOAL segment ends at the goal or at a hit after at most the distance to
the goal. Hence finitely many episodes of finite length: the planner ends at
AT_GOAL or UNREACHABLE. The followed boundary is the hit obstacle's (points
chained by links shorter than ``2 (R + c_min) + 4 cm``), so "one finite boundary"
holds: another obstacle across a passage is kept clear of, never followed. With
the adaptive standoff (the default) an episode may fly a tight lap at the
minimum standoff ``R + c_min`` when its first lap closed after an opening only
that standoff fits was seen, and a near lap when it passed a point closer than
H by less than delta with the way free (:mod:`quadbug_mj.planning.base`,
"Laps, the watchdog and the verdict"): still one finite boundary, one
direction, at most four laps; every threshold stays below ``T_k``.

Unreachability: if the vehicle comes back to H, no point of that boundary had a
free way toward the goal while being closer than ``T_k``. For a goal outside the
grown obstacle, the boundary point nearest to the goal has a free way toward
it and (the segment from H to the goal being blocked by the obstacle) lies
closer than H by more than delta for any reasonable delta, so a return to H
means the boundary encloses the goal.
"""

from __future__ import annotations

import numpy as np

from quadbug_mj.planning.base import BugPlannerBase, PlannerSettings

__all__ = ["OnlineBug2Planner"]


class OnlineBug2Planner(BugPlannerBase):
    """Online-Bug2: m-line from the current position each step (module docstring).

    Args:
        start_xy: (2,) start position [m].
        goal_xy: (2,) goal position [m].
        settings: :class:`PlannerSettings` (defaults: the paper's section 3).

    Attributes:
        mode: current :class:`Mode`.
        events: the :class:`PlannerEvent` list, in order.
    """

    def __init__(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                 settings: PlannerSettings | None = None) -> None:
        super().__init__(start_xy, goal_xy, settings)

    def _m_line(self, pos: complex):
        delta = self._goal_c - pos
        d = abs(delta)
        u = delta / d if d else complex(1.0)  # any d > 0 divides to a unit vector; at the goal: east
        return pos, u, d, (np.array((pos.real, pos.imag)), self.goal_xy.copy())

    def _may_leave(self, pos: complex) -> bool:
        # The progress part (distance below the threshold) and the free way
        # toward the goal are checked by the base class.
        return True
