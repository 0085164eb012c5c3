"""Alg1 and Alg2 (Sankaranarayanan and Vidyasagar 1990, 1991, as McGuire, de Croon and
Tuyls 2019 fly them): Bug2 and Com1 that remember their hit and leave points and turn
back at one they meet again.

::

    stored = the hit and leave points of the earlier episodes
    at a hit within return_radius of a stored point: follow the other way this episode
    following, back within return_radius of a stored point (once an episode, after
        leaving the hit point): turn back (event "reverse"); the lap starts again
        there, its return test against that point
    leave: Alg1 as Bug2 (on the m-line, closer than the hit point and the previous
        leave by delta); Alg2 as Com1 (the way free, closer than ever by delta)

A stored point met again means the vehicle is about to go round what it went round
before: turning back takes the other way round, which is what shortens Bug2's and
Com1's long detours in McGuire et al.'s maps (their Alg2: 95 % success, the best of
the five). At the next hit the following side is the settings' again.

Termination and verdicts: the leave rules are Bug2's and Com1's, so are the bounds on
the number of leaves; an episode turns back at most twice (at its hit and once while
following), each turn starting a lap that closes at its own start, so an episode is a
finite number of laps of one grown obstacle. A lap closed after a turn went round
the whole boundary the other way without a leave: Bug2's and (after Com1's fallback
lap, :mod:`.com`) online-Bug2's verdicts hold. Path: Bug2's bound
``D + 1/2 sum n_i p_i`` plus at most one perimeter an episode for the way back.
"""

from __future__ import annotations

import numpy as np

from quadbug_mj.planning.bug2 import Bug2Planner
from quadbug_mj.planning.com import Com1Planner
from quadbug_mj.planning.settings import PlannerSettings

__all__ = ["Alg1Planner", "Alg2Planner"]


class _TurnsBack:
    """Mixin: the stored hit and leave points and the turn back (module docstring)."""

    def __init__(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                 settings: PlannerSettings | None = None) -> None:
        super().__init__(start_xy, goal_xy, settings)
        self._init_turns()

    def _on_hit(self, pos: complex) -> None:
        super()._on_hit(pos)
        self._turn_at_hit(pos)

    def _accept_leave(self, pos: complex, d_goal: float) -> bool:
        self._store_leave(pos)
        return True

    def _init_turns(self) -> None:
        self._stored = np.zeros(0, complex)  # hit and leave points of the earlier episodes
        self._home_turn = self._turn
        self._turned = False  # pragma: no mutate (this episode turned back while following; each hit sets it)
        self._episode_h = 0j  # pragma: no mutate (this episode's hit point; each hit sets it before a leave)

    def _near_stored(self, pos: complex) -> bool:
        if not self._stored.size:
            return False
        off = np.abs(self._stored - pos)
        return bool((off < self.settings.return_radius_m).any())  # pragma: no mutate (a tie at the radius)

    def _turn_at_hit(self, pos: complex) -> None:
        self._turned = False
        revisit = self._near_stored(pos)
        self._set_turn(-self._home_turn if revisit else self._home_turn)
        if revisit:
            self._event(self._now, "reverse", pos, abs(self._goal_c - pos))
        self._episode_h = pos  # stored with the leave point when this episode leaves

    def _store_leave(self, pos: complex) -> None:
        self._stored = np.append(self._stored, (self._episode_h, pos))

    def _turn_while_following(self, pos: complex) -> None:
        if self._turned or not self._departed or self._new_episode:
            return
        if not self._near_stored(pos):
            return
        self._turned = True
        self._event(self._now, "reverse", pos, abs(self._goal_c - pos))
        self._set_turn(-self._turn)


class Alg1Planner(_TurnsBack, Bug2Planner):
    """Alg1: Bug2 that turns back at a stored point (module docstring).

    Args:
        start_xy, goal_xy: (2,) [m].
        settings: :class:`PlannerSettings`.
    """

    def _may_leave(self, pos: complex) -> bool:
        on_line = super()._may_leave(pos)
        self._turn_while_following(pos)
        return on_line


class Alg2Planner(_TurnsBack, Com1Planner):
    """Alg2: Com1 that turns back at a stored point (module docstring).

    Args:
        start_xy, goal_xy: (2,) [m].
        settings: :class:`PlannerSettings`.
    """

    def _may_leave(self, pos: complex) -> bool:
        self._turn_while_following(pos)
        return super()._may_leave(pos)  # Com1's: the way clear as far as the ring reads
