"""An example plug-in planner: an artificial potential field (Khatib 1986) on the ring.

Fly it with::

    quadbug fly paper-1 --planner examples.potential_field:PotentialFieldPlanner \
        --planner-param repulsion=0.6 --no-video

(run from the project's folder, or put this folder on PYTHONPATH). It follows the
planner protocol of :mod:`quadbug_mj.planning.protocol`: built as
``PotentialFieldPlanner(start_xy, goal_xy, settings, **params)``, asked every control
period for the reference over the horizon.

Each period the heading is the sum of a unit pull toward the goal and, from every
range hit within ``influence_m`` of the vehicle's circle, a push away from it of
``repulsion * (1/r - 1/influence_m) / r`` (r the reading beyond the circle, the
gradient of Khatib's FIRAS potential); the reference runs along that heading at the
mission's speed from the vehicle's position, cut at the goal. It knows nothing of
the map and cannot prove a goal unreachable: in a concave pocket it stops where the
two pulls balance (the local minimum every potential field has) and the flight ends
in a timeout. That is what it is for: a plain baseline beside the Bug planners.
"""

from __future__ import annotations

import numpy as np

from quadbug_mj.planning import Mode, PlannerEvent, PlanStep, PlannerSettings, RangeScan


class PotentialFieldPlanner:
    """Attractive goal, repulsive range hits (module doc).

    Args:
        start_xy, goal_xy: (2,) world positions [m].
        settings: the mission's planner settings (horizon, period, speed, range).
        repulsion: gain of the push of one hit against the goal's unit pull [m].
        influence_m: readings beyond the vehicle's circle farther than this push
            nothing [m]; default the sensor range.
    """

    def __init__(self, start_xy, goal_xy, settings: PlannerSettings, *, repulsion: float = 0.3,
                 influence_m: float | None = None) -> None:
        if not (isinstance(repulsion, (int, float)) and repulsion >= 0):
            raise ValueError(f"repulsion must be a number >= 0, got {repulsion!r}")
        self.settings = settings
        self.goal_xy = np.array(goal_xy, float)
        self.start_xy = np.array(start_xy, float)
        self.repulsion = float(repulsion)
        self.influence_m = float(settings.sensor_range_m if influence_m is None else influence_m)
        if not self.influence_m > 0:
            raise ValueError(f"influence_m must be > 0, got {influence_m!r}")
        self.mode = Mode.GO_TO_GOAL
        self.events: list[PlannerEvent] = []
        self._steps = np.arange(1, settings.horizon_steps + 1) * settings.effective_speed_mps * settings.sample_time_s

    def heading(self, position_xy: np.ndarray, scan: RangeScan) -> np.ndarray:
        """The unit heading of the field at ``position_xy`` (module doc)."""
        to_goal = self.goal_xy - position_xy
        pull = to_goal / max(float(np.linalg.norm(to_goal)), 1e-9)
        r = scan.distances_m
        near = np.isfinite(r) & (r < self.influence_m)
        r_near = np.maximum(r[near], 1e-3)
        push = -(self.repulsion * (1.0 / r_near - 1.0 / self.influence_m) / r_near)[:, None] * scan.directions_xy[near]
        total = pull + push.sum(axis=0)
        n = float(np.linalg.norm(total))
        return pull if n < 1e-9 else total / n

    def step(self, time_s: float, position_xy: np.ndarray, scan: RangeScan) -> PlanStep:
        pos = np.asarray(position_xy, float)
        d_goal = float(np.linalg.norm(self.goal_xy - pos))
        if self.mode is not Mode.AT_GOAL and d_goal <= self.settings.goal_tolerance_m:
            self.mode = Mode.AT_GOAL
            self.events.append(PlannerEvent(time_s=float(time_s), kind="goal", position_xy=pos.copy(),
                                            distance_to_goal_m=d_goal))
        if self.mode is Mode.AT_GOAL:
            ref = np.tile(self.goal_xy, (self.settings.horizon_steps, 1))
        else:
            u = self.heading(pos, scan)
            ref = pos + np.minimum(self._steps, d_goal)[:, None] * u
        return PlanStep(reference_xy=ref, mode=self.mode, m_line_xy=(pos.copy(), self.goal_xy.copy()))


__all__ = ["PotentialFieldPlanner"]
