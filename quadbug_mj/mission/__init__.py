"""A mission: a map, a planner that sees only its sensors, a controller, and the flight.

Owns the mission's settings (:mod:`.settings`), its assembly as one pipeline (load the
map, check the endpoints, build the world, the controller, the planner and the
disturbances: :mod:`.assembly`), the reference a planner gives the controller every
period (:mod:`.reference`), the flight loop with its outcome and result
(:mod:`.flight`) and timed references for flights without a planner
(:mod:`.references`).

May import every layer below: planning, maps, sim, control, estimation, disturbances.

Interface (loaded on first use): :class:`MissionSettings`, :func:`prepare_mission`,
:func:`fly_mission`, :class:`Mission`, :data:`PLANNERS`, :class:`FlightResult`,
:class:`Outcome`, :class:`Arrival`, :class:`FlightSettings`, :func:`fly`.
"""

from quadbug_mj.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("MissionSettings", "prepare_mission", "fly_mission", "Mission", "PLANNERS"), "assembly"),
    **dict.fromkeys(("FlightResult", "Outcome", "Arrival", "FlightSettings", "fly", "MAX_FLIGHT_TIME_S"),
                    "flight"),
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
