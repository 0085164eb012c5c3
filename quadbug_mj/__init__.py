"""quadbug_mj: a quadrotor meets obstacles it did not know about, in MuJoCo.

Bug2 and online-Bug2 plan from 32 infrared rangefinders alone; predictive functional
control, re-linearised on the paper's 12-state model every step, flies the path; the
vehicle of the paper's Table 1 is a free body MuJoCo integrates. The public API::

    from quadbug_mj import fly_mission, MissionSettings, load_result
    result = fly_mission("paper-2", MissionSettings(planner="online-bug2"))

The package is laid out by layer, lowest first (each subpackage's docstring says what
it owns and what it may import; docs/architecture.md): ``planning``, ``maps``,
``sim``, ``control``, ``estimation``, ``disturbances``, ``mission``, ``outputs``,
``campaigns``, ``cli``. The names below are re-exported from them and load on first
use, so ``import quadbug_mj`` imports no MuJoCo (the command line chooses its OpenGL
backend first).
"""

from quadbug_mj._version import __version__
from quadbug_mj.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("MissionSettings", "Mission", "prepare_mission", "fly_mission", "PLANNERS"),
                    "quadbug_mj.mission.assembly"),
    **dict.fromkeys(("FlightResult", "Outcome", "Arrival"), "quadbug_mj.mission.flight"),
    **dict.fromkeys(("load_map", "MapSpec", "builtin_maps"), "quadbug_mj.maps.loading"),
    **dict.fromkeys(("MeshObstacle", "DecompositionSettings"), "quadbug_mj.maps.meshes"),
    **dict.fromkeys(("generate_map", "map_truth", "FAMILIES"), "quadbug_mj.maps.generators"),
    **dict.fromkeys(("DisturbanceSettings", "load_disturbances"), "quadbug_mj.disturbances.settings"),
    **dict.fromkeys(("PlannerSettings", "Bug2Planner", "OnlineBug2Planner", "RangeScan"), "quadbug_mj.planning"),
    **dict.fromkeys(("PfcSettings", "ConstraintSettings"), "quadbug_mj.control"),
    **dict.fromkeys(("load_result", "flight_result"), "quadbug_mj.outputs.files"),
    **dict.fromkeys(("MapError", "MeshError", "RenderError"), "quadbug_mj.errors"),
}
__all__ = ["__version__", *sorted(_EXPORTS)]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
