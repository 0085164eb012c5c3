"""The simulated vehicle in its world: what MuJoCo integrates and what the sensors read.

Owns the vehicle model of the paper's Table 1 (:mod:`.vehicle`, read from
``models/quadrotor.xml``), the analytic 12-state model and its Jacobians
(:mod:`.dynamics`, eq. 6-9: the one place that states the frames and the state
layout), the infrared ring's geometry (:mod:`.ir_ring`), a map composed with the
vehicle and compiled (:mod:`.world`), the MuJoCo plant that holds rotor thrusts for
a control period (:mod:`.plant`), the rangefinders read into a planar scan
(:mod:`.sensing`), the compiled kernels of those (:mod:`._kernels`) and the records
that grow with the time flown (:mod:`.records`).

May import: :mod:`quadbug_mj.errors`, :mod:`quadbug_mj.planning` (the scan type) and
:mod:`quadbug_mj.maps` (what a world is built from). Nothing above.

Interface (loaded on first use): :class:`World`, :func:`build_world`, :class:`Plant`,
:class:`PlantDiverged`, :class:`QuadrotorModel`, :class:`VehicleParams`,
:class:`IrRing`, :func:`read_scan`, :func:`rays_needed`.
"""

from quadbug_mj.lazy import lazy_exports

_EXPORTS = {
    "World": "world", "build_world": "world",
    "Plant": "plant", "PlantDiverged": "plant", "DEFAULT_TIMESTEP_S": "plant",
    "QuadrotorModel": "dynamics", "VehicleParams": "vehicle", "IrRing": "ir_ring",
    "read_scan": "sensing", "rays_needed": "sensing",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
