"""Maps: MJCF scenes of static obstacles, the user's meshes, and the truth of any map.

Owns loading and validating a map (:mod:`.loading`: footprints at the flight altitude,
the map's custom numerics), the project's physics in place of a map's (:mod:`.physics`),
the endpoints' 3-D clearance (:mod:`.clearance`), obstacle meshes (:mod:`.meshes`:
validation, convex decomposition of concave ones, placement and footprints), and the
generated map families with the geometric truth of any map (:mod:`.generators`).

May import: :mod:`quadbug_mj.errors` and :mod:`quadbug_mj.planning` (the vehicle's
minimum clearance the truth judges). Nothing about the vehicle's simulation: the
world that attaches the vehicle to a map is :mod:`quadbug_mj.sim.world`.

Interface (loaded on first use): :func:`load_map`, :class:`MapSpec`,
:func:`builtin_maps`, :class:`MeshObstacle`, :class:`DecompositionSettings`,
:func:`generate_map`, :func:`map_truth`, :data:`FAMILIES`.
"""

from quadbug_mj.lazy import lazy_exports

_EXPORTS = {
    "load_map": "loading", "MapSpec": "loading", "builtin_maps": "loading", "check_endpoints": "loading",
    "MeshObstacle": "meshes", "DecompositionSettings": "meshes",
    "generate_map": "generators", "map_truth": "generators", "FAMILIES": "generators", "Truth": "generators",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
