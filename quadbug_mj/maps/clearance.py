"""Endpoint clearance in 3-D, judged by MuJoCo's own geometry.

A start or goal is usable when the vehicle, at any attitude, fits there: the
sphere of the vehicle radius R (0.38 m, the circumscribed circle of arm +
propeller; a tilted vehicle stays inside it) around the endpoint meets no
colliding geom of the map. For a vertical prism (the paper's obstacles) that is
the old planar rule, "at least R from every footprint"; above and below it tells
apart an endpoint *inside* an obstacle, one *under* it (a bridge, with less than
R of headroom is refused, with more it is flown) and one *over* it.

How, per geom type:

* box, sphere, capsule, ellipsoid, cylinder, plane, mesh (its convex hull, which
  is what MuJoCo collides with; a concave map mesh collides through convex parts,
  :func:`quadbug_mj.maps.meshes.treat_map_meshes`, and those are what the composed
  world checks): ``mj_geomDistance`` between a probe sphere and the geom, the
  probe of radius R (too near when the distance is < 0) and of radius 1e-9 (the
  centre's own signed distance: < 0 inside; the nearest point says whether the
  geom is above, below or beside);
* height field: ``mj_rayHfield`` straight down at the centre and at 24 points of
  two rings (R/2, R; every 30 deg from +x) around it: the centre is inside when
  it lies below the surface there, too near when the highest sampled surface is
  above z - R.

A box test on the geoms' world AABBs (``geom_aabb``) skips geoms farther than R
in any axis, so thousands of obstacles beside the route cost little.

Units: metres. Frame: world, z up.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

import mujoco
import numpy as np

from quadbug_mj.errors import MapError

__all__ = ["check_clearance_3d", "world_aabbs"]

_TINY_M = 1e-9
_HFIELD = int(mujoco.mjtGeom.mjGEOM_HFIELD)
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
#: height fields are probed by rays cast down from this far above the field's top [m]
_RAY_START_ABOVE_M = 1.0  # pragma: no mutate (any start above the top meets the same surface first)


def world_aabbs(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """(centre (ngeom, 3), half extents (ngeom, 3)) of every geom's world AABB."""
    aabb = np.asarray(model.geom_aabb, float)
    rot = np.asarray(data.geom_xmat, float).reshape(model.ngeom, 3, 3)
    centre = np.asarray(data.geom_xpos, float) + np.einsum("gij,gj->gi", rot, aabb[:, :3])
    half = np.einsum("gij,gj->gi", np.abs(rot), aabb[:, 3:])
    return centre, half


def _fmt(v) -> str:
    return "(" + ", ".join(f"{float(x):g}" for x in v) + ")"


def _hfield_heights(model, data, g: int, xy_points: np.ndarray) -> np.ndarray:
    """Surface height of height field ``g`` under each (x, y); -inf off the field."""
    elevation = float(model.hfield_size[int(model.geom_dataid[g]), 2])  # not geom_size: 0 for a field
    top = float(data.geom_xpos[g, 2]) + elevation + _RAY_START_ABOVE_M
    down = np.array([0.0, 0.0, -1.0])
    out = np.full(len(xy_points), -math.inf)
    for i, (x, y) in enumerate(xy_points):
        d = mujoco.mj_rayHfield(model, data, g, np.array([x, y, top]), down)
        if d >= 0:  # pragma: no mutate (a miss is -1, a hit at least the start's 1 m above the top: > 0 alike)
            out[i] = top - d
    return out


def _ring_points(xy: np.ndarray, radius_m: float) -> np.ndarray:
    ang = np.linspace(0.0, 2 * math.pi, 12, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    # a half turn maps the 12 angles onto themselves: xy - r u samples the very points of xy + r u
    return np.concatenate([xy[None, :], xy + 0.5 * radius_m * ring, xy + radius_m * ring])  # pragma: no mutate (see above)


def check_clearance_3d(model: mujoco.MjModel, data: mujoco.MjData, probe_geom: int,
                       place_probe: Callable[[np.ndarray], None], geoms: Iterable[int],
                       endpoints: Sequence[tuple[str, Sequence[float]]], radius_m: float,
                       where: str) -> None:
    """Refuse an endpoint whose sphere of ``radius_m`` meets one of ``geoms``.

    Args:
        model, data: a compiled model holding ``probe_geom``, a sphere that
            collides with nothing (its size is changed here and restored).
        place_probe: moves the probe's centre to a point and runs kinematics.
        geoms: the geom ids to check against (colliding obstacles and ground).
        endpoints: (label, xyz) pairs, e.g. ("start", (1, 1, 5)).
        radius_m: R, the vehicle radius.
        where: the map's path, for the message.

    Raises:
        MapError: naming the endpoint, the geom, inside / under / over / beside,
            the distance and the fix.
    """
    geoms = np.fromiter(geoms, np.intp)
    size0, rbound0 = float(model.geom_size[probe_geom, 0]), float(model.geom_rbound[probe_geom])
    fromto = np.zeros(6)
    try:
        for label, xyz in endpoints:
            p = np.asarray(xyz, float)
            place_probe(p)
            centre, half = world_aabbs(model, data)
            offset, reach = np.abs(centre[geoms] - p), half[geoms] + radius_m
            # a geom exactly R beyond its box is at distance 0: the exact check accepts it as well
            within = offset <= reach  # pragma: no mutate (so < and <= alike)
            near = geoms[np.all(within, axis=1)]
            for g in near:
                name = model.geom(int(g)).name or f"geom{int(g)}"
                if int(model.geom_type[g]) == _HFIELD:
                    h = _hfield_heights(model, data, int(g), _ring_points(p[:2], radius_m))
                    if h[0] > p[2]:
                        raise MapError(
                            f"map {where}: {label} {_fmt(p)} is inside obstacle {name!r} (a height "
                            f"field whose surface there is at z = {h[0]:.3f} m); move the {label} at "
                            f"least {radius_m} m (the vehicle radius) above its surface")
                    if h.max() > p[2] - radius_m:
                        raise MapError(
                            f"map {where}: {label} {_fmt(p)} is over obstacle {name!r} (a height field) "
                            f"with only {p[2] - h.max():.3f} m to its surface, within the vehicle radius "
                            f"{radius_m} m; raise the {label} to z >= {h.max() + radius_m:.2f} m or move it")
                    continue
                model.geom_size[probe_geom, 0] = radius_m
                model.geom_rbound[probe_geom] = radius_m
                # distmax R: only the sign of this distance is read (a farther geom is capped at R)
                gap = mujoco.mj_geomDistance(model, data, probe_geom, int(g), radius_m, fromto)
                if gap >= 0:
                    continue
                model.geom_size[probe_geom, 0] = _TINY_M
                model.geom_rbound[probe_geom] = _TINY_M
                # the centre is within R of the geom here (the sphere of R meets it): distmax R caps nothing
                dist = mujoco.mj_geomDistance(model, data, probe_geom, int(g), radius_m, fromto)
                if dist < 0:  # pragma: no mutate (< and <= differ only for a centre exactly the probe's 1e-9 m out)
                    raise MapError(f"map {where}: {label} {_fmt(p)} is inside obstacle {name!r}; move "
                                   f"the {label} out of it, at least {radius_m} m (the vehicle radius) "
                                   "from every obstacle")
                v = fromto[3:] - p
                horizontal = math.hypot(v[0], v[1])
                if v[2] > horizontal:
                    raise MapError(
                        f"map {where}: {label} {_fmt(p)} is under obstacle {name!r} with {dist:.3f} m of "
                        f"headroom, within the vehicle radius {radius_m} m; lower the {label} or move it "
                        f"so that {radius_m} m stay free above it")
                if -v[2] > horizontal:
                    raise MapError(
                        f"map {where}: {label} {_fmt(p)} is over obstacle {name!r}, {dist:.3f} m above it, "
                        f"within the vehicle radius {radius_m} m; raise the {label} or move it")
                raise MapError(
                    f"map {where}: {label} {_fmt(p)} is {dist:.3f} m from obstacle {name!r}, within the "
                    f"vehicle radius {radius_m} m; move the {label} at least {radius_m} m from every obstacle")
    finally:
        model.geom_size[probe_geom, 0] = size0
        model.geom_rbound[probe_geom] = rbound0
