"""Bug2 and online-Bug2 planning on the infrared ring (paper section 2-2, 2-4),
and the protocol a user's planner follows to fly beside them.

A planner maps (vehicle position, :class:`RangeScan`) to the next
``horizon_steps`` reference points; it never sees the map (the protocol, plug-ins
``package.module:Class`` and their checks: :mod:`.protocol`). ``numpy`` only: this
package never imports mujoco (``sim2d`` is a pure-numpy 2-D world for tests and
dry runs).
"""

from quadbug_mj.planning.settings import Mode, PlannerEvent, PlannerSettings, PlanStep
from quadbug_mj.planning.bug2 import Bug2Planner
from quadbug_mj.planning.online_bug2 import OnlineBug2Planner
from quadbug_mj.planning.scan import RangeScan
from quadbug_mj.planning.protocol import (BUILTIN_PLANNERS, CheckedPlanner, Planner, check_planner_params, is_plugin,
                                          make_planner, planner_class, planner_label)

__all__ = [
    "BUILTIN_PLANNERS",
    "Bug2Planner",
    "CheckedPlanner",
    "Planner",
    "check_planner_params",
    "is_plugin",
    "make_planner",
    "planner_class",
    "planner_label",
    "Mode",
    "OnlineBug2Planner",
    "PlanStep",
    "PlannerEvent",
    "PlannerSettings",
    "RangeScan",
]
