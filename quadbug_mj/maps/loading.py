"""Maps: MJCF scenes of static obstacles, and their 2-D footprints at flight altitude.

A map is an MJCF file whose worldbody holds static geoms only (no joints): the
obstacles, a ground plane, lights. It may carry three custom numerics:

* ``start`` (3 numbers) and ``goal`` (3 numbers): the flight's endpoints [m];
* ``sensor_range`` (1 number): the infrared sensors' range, i.e. the MuJoCo
  rangefinder cutoff [m].

The built-in maps, ``models/maps/paper-{1,2,3}.xml``, are the paper's three
scenarios (section 3); their XML comments explain the designs, since the paper's
figures are not in its text.

Footprints. The planners work in the plane (the paper flies at constant altitude,
section 2-2), so every obstacle geom that reaches into the flight altitude band is
projected onto the xy plane: the footprint is the convex hull of the projected
geom, computed from the compiled model (world poses after ``mj_kinematics``, so
static child bodies and rotated geoms are handled):

* box: its 8 corners (exact, any orientation);
* cylinder: two 32-gons circumscribing the end circles;
* capsule: 32-gons circumscribing the discs around both segment ends (the
  projection of a capsule is the hull of the projected end spheres);
* sphere: a 32-gon circumscribing its disc; ellipsoid: hull of a 32 x 16 surface
  grid scaled by 1 / cos(pi / 32) (a slight over-approximation);
* mesh: its true xy shape within the band (cross-sections and projected
  triangles, :func:`quadbug_mj.maps.meshes.triangle_footprint`), not its hull: a
  concave mesh collides through convex parts that follow its shape
  (:func:`quadbug_mj.maps.meshes.treat_map_meshes`), so a U's courtyard is free space.
  A mesh footprint may be non-convex, or several polygons (each listed with
  the geom's name).

A geom is in the band when the z range of those points overlaps the band;
the footprint is the projection of the whole geom, exact for vertical prisms (the
paper's obstacles are uniform in height) and conservative otherwise. Circles are
circumscribed, so footprints never under-state an obstacle. A height field's
footprint is where it rises above the band's floor (its grid cells); a plane that
is not horizontal is drawn as its rectangle with a 5 cm slab behind it, while
horizontal planes are floors or ceilings and have none; geoms with ``contype = conaffinity = 0``
are visual only and are skipped too.

Units: metres. Frame: world, z up.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.ops import unary_union

from quadbug_mj.errors import MapError
from quadbug_mj.maps.physics import RESERVED_PREFIX, enforce_project_physics, reserved_names_used

__all__ = [
    "MAPS_DIR", "DEFAULT_VEHICLE_RADIUS_M", "ALTITUDE_BAND_HALF_HEIGHT_M",
    "MapSpec", "MapError", "builtin_maps", "load_map", "check_endpoints", "judge_endpoints", "judge_point",
    "MIN_ALTITUDE_M",
]

MAPS_DIR = Path(__file__).resolve().parents[2] / "models" / "maps"
#: Circumscribed radius of models/quadrotor.xml: arm 0.23 m + propeller 0.15 m.
DEFAULT_VEHICLE_RADIUS_M = 0.38
#: The flight altitude band is the start altitude +- this [m] (or 5 +- this).
ALTITUDE_BAND_HALF_HEIGHT_M = 0.5
_DEFAULT_ALTITUDE_M = 5.0  # the paper's flight altitude (section 3)
_CIRCLE_SIDES = 32

_PROBE_NAME = "vehicle/clearance_probe"  # in the reserved prefix: no map can use it


@dataclass(frozen=True)
class MapSpec:
    """A loaded, validated map.

    Attributes:
        name: built-in name, or the file's stem.
        path: the MJCF file.
        start_xyz, goal_xyz: the endpoints the map was loaded for [m]: the ``start`` /
            ``goal`` numerics unless :func:`load_map` was given others; None if
            neither. Both were judged in 3-D when the map was loaded.
        sensor_range_m: the ``sensor_range`` numeric [m], None if absent.
        altitude_band_m: (z_min, z_max) [m]: geoms overlapping it are obstacles.
        obstacle_names: names of the obstacle geoms (``geom<i>`` if unnamed), in
            the order of ``footprints``.
        footprints: 2-D polygons, one per obstacle geom (see module doc), convex
            except those of meshes.
        bounds: (x_min, y_min, x_max, y_max) of the footprints [m], None if the
            map has no obstacles.
        area_xy: (x_min, y_min, x_max, y_max) of the ``area`` numeric [m]: where
            start and goal may lie (the paper's maps: 0..10 m); None if absent.
        follow: the map's ``follow`` custom text, "left" or "right": the
            boundary-following direction its designer chose (a Bug planner turns
            one way at every hit); None if absent.
        physics_notices: one line per option of the map replaced by the
            project's physics (:mod:`quadbug_mj.maps.physics`).
    """

    name: str
    path: Path
    start_xyz: tuple[float, float, float] | None
    goal_xyz: tuple[float, float, float] | None
    sensor_range_m: float | None
    altitude_band_m: tuple[float, float]
    obstacle_names: tuple[str, ...]
    footprints: tuple[Polygon, ...]
    bounds: tuple[float, float, float, float] | None
    area_xy: tuple[float, float, float, float] | None = None
    follow: str | None = None
    physics_notices: tuple[str, ...] = ()

    @cached_property
    def obstacles(self):
        """Union of the footprints (a shapely geometry; empty without obstacles)."""
        return unary_union(self.footprints)

    def nearest_obstacle(self, xy: Sequence[float]) -> tuple[str | None, float]:
        """(name, distance [m]) of the footprint nearest to ``xy``; 0 inside.
        (None, inf) when the map has no obstacles."""
        p = Point(float(xy[0]), float(xy[1]))
        best: tuple[str | None, float] = (None, math.inf)
        for name, poly in zip(self.obstacle_names, self.footprints):
            d = poly.distance(p)
            if d < best[1]:
                best = (name, d)
        return best


def builtin_maps() -> dict[str, Path]:
    """Name -> file of every map shipped in ``models/maps/``."""
    return {p.stem: p for p in sorted(MAPS_DIR.glob("*.xml"))}


def resolve_map_path(source: str | Path) -> tuple[str, Path]:
    """(name, path) of a built-in name or a file path; MapError if neither."""
    builtins = builtin_maps()
    if isinstance(source, str) and source in builtins:
        return source, builtins[source]
    path = Path(source).expanduser()
    if not path.is_file():
        raise MapError(
            f"map {str(source)!r}: no such file and not a built-in map; "
            f"give an MJCF file path or one of {sorted(builtins)}")
    return path.stem, path.resolve()


def compile_map_spec(path: Path, *, probe: bool = False, edit: Callable[[mujoco.MjSpec], None] | None = None
                     ) -> tuple[mujoco.MjSpec, mujoco.MjModel, tuple[str, ...]]:
    """Parse and compile a map file, turning MuJoCo's errors into MapError.

    Names the vehicle reserves are refused, and options that would change what a
    flight means are replaced by the project's (:mod:`quadbug_mj.maps.physics`);
    ``edit`` (user meshes, a caller's ``edit_spec``) changes the spec before it is
    compiled: returns (spec, model, the notices of those replacements)."""
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as e:
        raise MapError(
            f"map {path}: not a readable MJCF file; MuJoCo says: {str(e).strip()} "
            f"-- fix the XML (a <mujoco> root with a <worldbody> of static geoms)") from e
    from quadbug_mj.maps.meshes import validate_map_meshes  # here: meshes imports nothing of maps
    validate_map_meshes(spec, path)  # MeshError with the fix, before MuJoCo's terser errors
    reserved = reserved_names_used(spec)
    if reserved:
        raise MapError(
            f"map {path}: uses {', '.join(reserved)}, reserved for the vehicle: the composition names "
            f"every vehicle element '{RESERVED_PREFIX}...' and adds the frame 'vehicle_start' and the "
            "keyframe 'hover'; rename them in the map")
    notices = enforce_project_physics(spec, path)
    if edit is not None:
        edit(spec)
    if probe:  # a sphere that collides with nothing, for the 3-D endpoint checks (clearance.py)
        body = spec.worldbody.add_body(name=_PROBE_NAME, mocap=True, pos=[0.0, 0.0, -1e3])
        body.add_geom(name=_PROBE_NAME, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0],
                      contype=0, conaffinity=0, rgba=[0, 0, 0, 0])
    try:
        model = spec.compile()
    except ValueError as e:
        raise MapError(f"map {path}: MJCF does not compile; MuJoCo says: {str(e).strip()} "
                       f"-- fix the element it names") from e
    return spec, model, notices


def _numeric(model: mujoco.MjModel, path: Path, name: str, size: int) -> tuple[float, ...] | None:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        return None
    adr, n = int(model.numeric_adr[i]), int(model.numeric_size[i])
    values = tuple(float(v) for v in model.numeric_data[adr:adr + n])
    if n != size:
        raise MapError(f"map {path}: custom numeric {name!r} has {n} numbers {values}, needs "
                       f"{size}; write <numeric name=\"{name}\" data=\"...\"/> with {size}")
    if not all(math.isfinite(v) for v in values):
        raise MapError(f"map {path}: custom numeric {name!r} = {values} is not finite; "
                       f"give finite numbers")
    return values


def _text(model: mujoco.MjModel, path: Path, name: str) -> str | None:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, name)
    if i < 0:
        return None
    adr, n = int(model.text_adr[i]), int(model.text_size[i])
    return bytes(model.text_data[adr:adr + n]).split(b"\0", 1)[0].decode().strip()


def _geom_points(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray | None:
    """(k, 3) world points whose xy convex hull is the geom's footprint (module doc)."""
    gtype = int(model.geom_type[g])
    size = model.geom_size[g]
    pos = data.geom_xpos[g]
    rot = data.geom_xmat[g].reshape(3, 3)
    grow = 1.0 / math.cos(math.pi / _CIRCLE_SIDES)  # circumscribe, never under-state
    ang = np.linspace(0.0, 2.0 * np.pi, _CIRCLE_SIDES, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1) * grow
    G = mujoco.mjtGeom
    if gtype == int(G.mjGEOM_BOX):
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
        local = signs * size
    elif gtype == int(G.mjGEOM_CYLINDER):
        r, h = size[0], size[1]
        local = np.concatenate([ring * r + [0, 0, -h], ring * r + [0, 0, h]])
    elif gtype in (int(G.mjGEOM_CAPSULE), int(G.mjGEOM_SPHERE)):
        r = size[0]
        h = size[1] if gtype == int(G.mjGEOM_CAPSULE) else 0.0
        ends = pos + np.array([[0, 0, -h], [0, 0, h]]) @ rot.T
        # a sphere projects to a disc of the same radius: build the discs in world xy
        pts = [e + ring * r for e in ends]
        pts += [e + np.array([[0, 0, -r], [0, 0, r]]) for e in ends]  # z extent
        return np.concatenate(pts)
    elif gtype == int(G.mjGEOM_ELLIPSOID):
        u, v = np.meshgrid(ang, np.linspace(0.0, np.pi, _CIRCLE_SIDES // 2 + 1))
        local = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
        local = local.reshape(-1, 3) * size * grow
    elif gtype == int(G.mjGEOM_MESH):
        mesh = model.geom_dataid[g]
        adr, n = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = np.asarray(model.mesh_vert[adr:adr + n], float)
    else:
        return None
    return pos + local @ rot.T


def _hfield_footprint(model: mujoco.MjModel, data: mujoco.MjData, g: int, band: tuple[float, float]):
    """Where height field ``g`` rises above the band's floor: the union of the grid
    cells (one per sample, centred on it; max-pooled to at most 128 x 128 cells)
    whose sample is above ``band[0]``; None when it stays below."""
    h = int(model.geom_dataid[g])
    nrow, ncol = int(model.hfield_nrow[h]), int(model.hfield_ncol[h])
    adr = int(model.hfield_adr[h])
    rx, ry, top, _ = (float(v) for v in model.hfield_size[h])
    z = float(data.geom_xpos[g, 2]) + top * np.asarray(model.hfield_data[adr:adr + nrow * ncol], float).reshape(nrow, ncol)
    step = max(1, math.ceil(max(nrow, ncol) / 128))
    rows, cols = math.ceil(nrow / step), math.ceil(ncol / step)
    pooled = np.full((rows * step, cols * step), -np.inf)
    pooled[:nrow, :ncol] = z
    pooled = pooled.reshape(rows, step, cols, step).max(axis=(1, 3))
    above = np.argwhere(pooled > band[0])
    if len(above) == 0:
        return None
    dx, dy = 2 * rx / max(ncol - 1, 1), 2 * ry / max(nrow - 1, 1)
    rot = data.geom_xmat[g].reshape(3, 3)
    pos = data.geom_xpos[g]
    cells = []
    for i, j in above:  # cell (i, j) of the pooled grid covers samples i*step.., j*step..
        x0, x1 = -rx + dx * (j * step - 0.5), -rx + dx * ((j + 1) * step - 0.5)
        y0, y1 = -ry + dy * (i * step - 0.5), -ry + dy * ((i + 1) * step - 0.5)
        # the cell's corners in the field's plane, (x, y, 0) rotated: their world x, y
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) @ rot[:2, :2].T + pos[:2]
        cells.append(Polygon(corners))
    return unary_union(cells)


def _plane_points(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray | None:
    """Corners of a non-horizontal plane's rectangle (50 m where its size is 0) and
    of that rectangle moved 0.05 m behind it (MuJoCo's plane is a half-space: a
    thin slab behind the face stands for it in the figures). None for a
    horizontal plane (a floor or a ceiling, not drawn)."""
    rot = data.geom_xmat[g].reshape(3, 3)
    if abs(rot[2, 2]) > 0.99:
        return None
    sx, sy = (float(v) if v > 0 else 50.0 for v in model.geom_size[g, :2])
    local = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (0.0, -0.05)])
    return data.geom_xpos[g] + local @ rot.T


def _footprints(model: mujoco.MjModel, path: Path, band: tuple[float, float], data=None):
    if data is None:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
    names, polys = [], []
    for g in range(model.ngeom):
        gtype = int(model.geom_type[g])
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue  # visual only
        if gtype == int(mujoco.mjtGeom.mjGEOM_HFIELD):
            shape = _hfield_footprint(model, data, g, band)
            for poly in getattr(shape, "geoms", [shape] if shape is not None else []):
                if isinstance(poly, Polygon) and poly.area > 0:
                    names.append(model.geom(g).name or f"geom{g}")
                    polys.append(poly)
            continue
        if gtype == int(mujoco.mjtGeom.mjGEOM_PLANE):
            pts = _plane_points(model, data, g)
            if pts is None:
                continue
        else:
            pts = _geom_points(model, data, g)
        name = model.geom(g).name or f"geom{g}"
        if pts is None:
            raise MapError(f"map {path}: geom {name!r} has type "
                           f"{mujoco.mjtGeom(gtype).name}, which has no footprint here; "
                           f"use a box, cylinder, capsule, sphere, ellipsoid or mesh")
        if pts[:, 2].max() < band[0] or pts[:, 2].min() > band[1]:
            continue
        if gtype == int(mujoco.mjtGeom.mjGEOM_MESH):
            # the true shape, not the hull: a concave mesh collides through its convex
            # parts (quadbug_mj.maps.meshes.treat_map_meshes), so its courtyard is free
            from quadbug_mj.maps.meshes import footprint_polygons, triangle_footprint
            mesh = int(model.geom_dataid[g])
            fa, fn = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
            for poly in footprint_polygons(triangle_footprint(pts, model.mesh_face[fa:fa + fn], band)):
                names.append(name)
                polys.append(poly)
            continue
        hull = shapely.convex_hull(shapely.multipoints(pts[:, :2]))  # vectorised: 2000 geoms in 0.1 s
        if not isinstance(hull, Polygon) or hull.area <= 0.0:
            continue  # degenerate (zero-area) geom: nothing to fly into
        names.append(name)
        polys.append(hull)
    return tuple(names), tuple(polys)


#: Lowest start or goal altitude [m]: the vehicle stands 0.06 m above its centre
#: (rotor discs) and sinks while it starts; 0.5 m keeps it clear of the ground.
MIN_ALTITUDE_M = 0.5


def load_map(source: str | Path, *, vehicle_radius_m: float = DEFAULT_VEHICLE_RADIUS_M,
             altitude_band_m: tuple[float, float] | None = None,
             start_xyz: Sequence[float] | None = None, goal_xyz: Sequence[float] | None = None,
             meshes: Sequence = (), edit_spec: Callable[[mujoco.MjSpec], None] | None = None,
             endpoints_required: bool = False) -> MapSpec:
    """Load and validate a map, and judge the endpoints that will be flown.

    This is the one place a mission's start and goal are judged (:func:`judge_endpoints`):
    finite, at least :data:`MIN_ALTITUDE_M` high, inside the map's ``area``, apart in the
    plane, and clear in 3-D of everything the vehicle could touch there: the map's
    geoms, the user's ``meshes`` and the geoms ``edit_spec`` adds.

    Args:
        source: a built-in name (see :func:`builtin_maps`) or an MJCF file path.
        vehicle_radius_m: the endpoints need a free sphere of this radius.
        altitude_band_m: (z_min, z_max) of the flight; default from the lower to
            the higher of the flown start and goal altitudes (5 m without them),
            widened by ``ALTITUDE_BAND_HALF_HEIGHT_M``.
        start_xyz, goal_xyz: the endpoints that will be flown, when they are not
            the map's own (``--start``/``--goal``); the spec's ``start_xyz`` /
            ``goal_xyz`` are then these.
        meshes: :class:`~quadbug_mj.maps.meshes.MeshObstacle` added to the map (already
            validated): their true footprints join the map's, and the endpoints are
            judged against them.
        edit_spec: a change of the map's MjSpec (its geoms are judged too; not in the
            footprints).
        endpoints_required: a missing start or goal is an error (a mission's); else
            the spec carries None for it (``quadbug list``).

    Raises:
        MapError: file missing, not XML/MJCF, does not compile (MuJoCo's message is
            quoted), bodies with joints, numerics of the wrong length or not finite,
            a non-positive sensor range; an endpoint missing (when required), too low,
            outside the area, inside, under, over or within ``vehicle_radius_m`` of
            an obstacle, or start and goal at one point of the plane.
    """
    name, path = resolve_map_path(source)
    map_mj, model, notices = compile_map_spec(path, probe=True)
    if model.njnt > 0:
        bodies = sorted({model.body(int(b)).name or f"body{int(b)}" for b in model.jnt_bodyid})
        raise MapError(f"map {path}: bodies {bodies} have joints; a map must be static: "
                       f"remove the joints (put obstacles in the worldbody)")
    start = _numeric(model, path, "start", 3)
    goal = _numeric(model, path, "goal", 3)
    sensor = _numeric(model, path, "sensor_range", 1)
    area = _numeric(model, path, "area", 4)
    if area is not None and not (area[0] < area[2] and area[1] < area[3]):
        raise MapError(f"map {path}: area {area} must be x_min y_min x_max y_max with min < max")
    follow = _text(model, path, "follow")
    if follow is not None and follow not in ("left", "right"):
        raise MapError(f"map {path}: custom text 'follow' is {follow!r}; write \"left\" or \"right\"")
    if sensor is not None and not sensor[0] > 0:
        raise MapError(f"map {path}: sensor_range = {sensor[0]} m must be > 0")
    flown = [(label, own if given is None else given)
             for label, own, given in (("start", start, start_xyz), ("goal", goal, goal_xyz))]
    for label, xyz in flown:
        if xyz is None and endpoints_required:
            option = "--start" if label == "start" else "--goal"
            raise MapError(f"{path}: the map has no '{label}' numeric; add <numeric name=\"{label}\" "
                           f"data=\"x y z\"/> to its <custom> or pass a {label} ({option})")
    flown = [(label, xyz) for label, xyz in flown if xyz is not None]
    for label, xyz in flown:
        v = np.asarray(xyz, dtype=float).ravel()
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise MapError(f"map {path}: {label} {tuple(np.ravel(xyz))} must be 3 finite numbers (x, y, z) [m]")
    flown = [(label, tuple(float(c) for c in np.ravel(xyz))) for label, xyz in flown]
    if altitude_band_m is None:  # the altitudes flown: from the start's to the goal's
        zs = [float(xyz[2]) for _, xyz in flown] or [_DEFAULT_ALTITUDE_M]
        altitude_band_m = (min(zs) - ALTITUDE_BAND_HALF_HEIGHT_M, max(zs) + ALTITUDE_BAND_HALF_HEIGHT_M)
    band = (float(altitude_band_m[0]), float(altitude_band_m[1]))
    if not (all(math.isfinite(b) for b in band) and band[0] <= band[1]):
        raise ValueError(f"altitude_band_m must be finite (z_min, z_max), got {altitude_band_m}")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    names, polys = _footprints(model, path, band, data)
    bounds = None
    if polys:
        b = np.array([p.bounds for p in polys])
        bounds = (float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max()))
    ends = dict(flown)
    spec = MapSpec(name=name, path=path, start_xyz=ends.get("start"), goal_xyz=ends.get("goal"),
                   sensor_range_m=None if sensor is None else sensor[0],
                   altitude_band_m=band, obstacle_names=names, footprints=polys, bounds=bounds,
                   area_xy=area, follow=follow, physics_notices=notices)
    if meshes:
        from quadbug_mj.maps.meshes import add_mesh_footprints
        spec = add_mesh_footprints(spec, meshes)
    if meshes or edit_spec is not None:  # judged on the map with them (the meshes whole, not decomposed)
        from quadbug_mj.maps.meshes import mesh_edit_spec
        add_meshes = mesh_edit_spec(meshes, decompose_concave=False) if meshes else None

        def edit(s: mujoco.MjSpec) -> None:
            if add_meshes is not None:
                add_meshes(s)
            if edit_spec is not None:
                edit_spec(s)
        _, model, _ = compile_map_spec(path, probe=True, edit=edit)
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
    judge_endpoints(model, data, spec, flown, vehicle_radius_m)
    return spec


def judge_point(spec: MapSpec, label: str, xyz: Sequence[float],
                radius_m: float = DEFAULT_VEHICLE_RADIUS_M) -> None:
    """One point judged as an endpoint (:func:`judge_endpoints`) against the map's own
    geoms: a world built at another start than the one its spec was loaded for."""
    _, model, _ = compile_map_spec(spec.path, probe=True)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    judge_endpoints(model, data, spec, [(label, tuple(float(c) for c in xyz))], radius_m)


def judge_endpoints(model: mujoco.MjModel, data: mujoco.MjData, spec: MapSpec,
                    endpoints: Sequence[tuple[str, Sequence[float]]], radius_m: float) -> None:
    """The one judge of a flight's endpoints (module doc of :mod:`quadbug_mj.maps.clearance`).

    ``model`` is the map compiled with the clearance probe and everything flown among
    (user meshes, edits). Each endpoint must be at least :data:`MIN_ALTITUDE_M` high and
    inside the map's area; the pair apart in the plane; and the sphere of ``radius_m``
    about each clear, in 3-D, of every colliding geom: boxes, spheres, capsules,
    ellipsoids, cylinders, planes, height fields and convex meshes by MuJoCo's own
    distance (:func:`quadbug_mj.maps.clearance.check_clearance_3d`), concave meshes by
    their true footprint over the endpoint's z +- R (their hull would fill a courtyard
    that their convex parts leave free).
    """
    from quadbug_mj.maps.clearance import check_clearance_3d
    from quadbug_mj.maps.meshes import footprint_polygons, mesh_is_convex, triangle_footprint

    path = spec.path
    for label, xyz in endpoints:
        if xyz[2] < MIN_ALTITUDE_M:
            option = "--start" if label == "start" else "--goal"
            raise MapError(f"{path}: the {label} altitude z = {xyz[2]:g} m is below {MIN_ALTITUDE_M} m "
                           f"({option}): the rotor discs would touch the ground; fly higher (the paper "
                           "flies at 5 m)")
        if spec.area_xy is not None:
            xmin, ymin, xmax, ymax = spec.area_xy
            if not (xmin <= xyz[0] <= xmax and ymin <= xyz[1] <= ymax):
                raise MapError(f"{path}: the {label} {list(xyz)} lies outside the map's area "
                               f"x {xmin:g}..{xmax:g}, y {ymin:g}..{ymax:g} m; pass a point inside it")
    ends = dict(endpoints)
    if "start" in ends and "goal" in ends and math.dist(ends["start"][:2], ends["goal"][:2]) < 1e-6:
        raise MapError(f"{path}: start {list(ends['start'])} and goal {list(ends['goal'])} are the same point "
                       "in the plane; move one of them (--start, --goal)")
    probe = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, _PROBE_NAME)
    colliding = [g for g in range(model.ngeom) if g != probe
                 and (model.geom_contype[g] or model.geom_conaffinity[g])]
    mesh = int(mujoco.mjtGeom.mjGEOM_MESH)
    concave = [g for g in colliding if model.geom_type[g] == mesh and not mesh_is_convex(model, g)]
    mocap = int(model.body_mocapid[model.geom_bodyid[probe]])

    def place(p):
        data.mocap_pos[mocap] = p
        mujoco.mj_kinematics(model, data)

    check_clearance_3d(model, data, probe, place, [g for g in colliding if g not in concave],
                       endpoints, radius_m, str(path))
    for label, xyz in endpoints if concave else ():
        z = float(xyz[2])
        band = (z - radius_m, z + radius_m)
        place(np.asarray(xyz, float))
        names, polys = [], []
        for g in concave:
            pts = _geom_points(model, data, g)
            m = int(model.geom_dataid[g])
            fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
            for poly in footprint_polygons(triangle_footprint(pts, model.mesh_face[fa:fa + fn], band)):
                names.append(model.geom(g).name or f"geom{g}")
                polys.append(poly)
        only = MapSpec(name="", path=path, start_xyz=None, goal_xyz=None, sensor_range_m=None,
                       altitude_band_m=band, obstacle_names=tuple(names), footprints=tuple(polys), bounds=None)
        check_endpoints(only, xyz if label == "start" else None, xyz if label == "goal" else None, radius_m)


def check_endpoints(map_spec: MapSpec, start: Sequence[float] | None, goal: Sequence[float] | None,
                    vehicle_radius_m: float = DEFAULT_VEHICLE_RADIUS_M) -> None:
    """Refuse a start or goal that is not finite, not (x, y, z), inside an obstacle's
    footprint, or nearer than ``vehicle_radius_m`` to one. None skips that endpoint.

    Raises:
        MapError: naming the endpoint, the obstacle, the distance and the fix.
    """
    def fmt(v):
        return "(" + ", ".join(f"{float(x):g}" for x in v) + ")"

    for label, xyz in (("start", start), ("goal", goal)):
        if xyz is None:
            continue
        v = np.asarray(xyz, dtype=float).ravel()
        if v.shape != (3,):
            raise MapError(f"map {map_spec.path}: {label} {fmt(v)} must have 3 numbers (x, y, z) [m]")
        if not np.all(np.isfinite(v)):
            raise MapError(f"map {map_spec.path}: {label} {fmt(v)} is not finite")
        obstacle, dist = map_spec.nearest_obstacle(v[:2])
        if obstacle is None:
            continue
        if dist <= 0.0:
            raise MapError(f"map {map_spec.path}: {label} {fmt(v)} is inside obstacle "
                           f"{obstacle!r}; move the {label} out of it, at least "
                           f"{vehicle_radius_m} m (the vehicle radius) from every obstacle")
        if dist < vehicle_radius_m:
            raise MapError(f"map {map_spec.path}: {label} {fmt(v)} is {dist:.3f} m from obstacle "
                           f"{obstacle!r}, within the vehicle radius {vehicle_radius_m} m; move the "
                           f"{label} at least {vehicle_radius_m} m from every obstacle")
