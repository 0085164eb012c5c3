"""Meshes in the world: their footprints at the flight altitude, and in the MjSpec.

Footprints (:func:`footprint`, :func:`triangle_footprint`): the true xy shape of a
mesh within the altitude band (cross-sections at five heights in the band, plus the
projection of the non-vertical triangles in it), not its convex hull, so a start
inside a U's courtyard is allowed and a start inside its walls is refused.

In the MjSpec: :func:`mesh_edit_spec` adds the user's meshes to a map, and
:func:`treat_map_meshes` makes a map's own concave mesh geoms collide through their
convex parts (:mod:`.decomposition`) while the rays still hit the original triangles.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

import mujoco
import numpy as np
import shapely
from shapely.geometry import MultiPoint, Polygon
from shapely.ops import unary_union

from quadbug_mj.errors import MeshError
from quadbug_mj.maps.meshes.decomposition import DecompositionSettings, decompose
from quadbug_mj.maps.meshes.validation import (MeshInfo, MeshObstacle, _hull_volume, _signed_volume, _watertight,
                                               read_mesh, validate_mesh)

__all__ = ["OBSTACLE_RGBA", "PART_GROUP", "triangle_footprint", "footprint", "footprint_polygons",
           "add_mesh_footprints", "mesh_edit_spec", "mesh_is_convex", "map_mesh_roots", "validate_map_meshes",
           "treat_map_meshes"]


#: Default colour of user mesh obstacles (the paper maps' obstacle material).
OBSTACLE_RGBA = (0.62, 0.52, 0.42, 1.0)
#: Geom group of the collision-only parts (MuJoCo's viewer hides group 3 by default).
PART_GROUP = 3
# -- footprints ------------------------------------------------------------------

def _clip_slab(tri: np.ndarray, z0: float, z1: float) -> np.ndarray:
    """Sutherland-Hodgman clip of one triangle (3, 3) to z0 <= z <= z1."""
    poly = list(tri)
    for zc, sign in ((z0, 1.0), (z1, -1.0)):  # keep sign * (z - zc) >= 0
        out = []
        for k in range(len(poly)):
            a, b = poly[k], poly[(k + 1) % len(poly)]
            ia, ib = sign * (a[2] - zc) >= 0, sign * (b[2] - zc) >= 0
            if ia:
                out.append(a)
            if ia != ib:
                out.append(a + (zc - a[2]) / (b[2] - a[2]) * (b - a))
        poly = out
        if not poly:
            break
    return np.asarray(poly).reshape(-1, 3)


def _section_polygons(verts: np.ndarray, faces: np.ndarray, z: float, snap: float):
    """Regions of the plane z inside the mesh (even-odd over polygonised section loops)."""
    tri = verts[faces]
    d = tri[:, :, 2] - z
    lo, hi = d.min(axis=1), d.max(axis=1)
    cross = (lo < 0) & (hi > 0)
    segs = []
    for t, dd in zip(tri[cross], d[cross]):
        pts = []
        for a, b in ((0, 1), (1, 2), (2, 0)):
            if (dd[a] < 0) != (dd[b] < 0):
                s = dd[a] / (dd[a] - dd[b])
                pts.append(t[a, :2] + s * (t[b, :2] - t[a, :2]))
        if len(pts) == 2:
            segs.append(np.round(np.asarray(pts) / snap) * snap)
    if not segs:
        return []
    faces2d = list(shapely.polygonize(shapely.linestrings(np.asarray(segs))).geoms)
    shells = [Polygon(f.exterior) for f in faces2d]
    inside = []
    for k, f in enumerate(faces2d):
        p = f.representative_point()
        depth = sum(1 for j, s in enumerate(shells) if j != k and s.contains(p))
        if depth % 2 == 0:
            inside.append(f)
    return inside


def triangle_footprint(vertices_world: np.ndarray, faces: np.ndarray, altitude_band_m: tuple[float, float]):
    """The xy region a triangle mesh (world coordinates) occupies within the band.

    The union of its cross-sections at five heights across the band (exact for
    vertical prisms, the paper's obstacles) and of the xy projections of its
    non-vertical triangles clipped to the band. A mesh that is not closed gives
    no sections: then the convex hull of its in-band points (conservative).
    Returns an empty Polygon when the mesh does not reach into the band.
    """
    v = np.asarray(vertices_world, float)
    f = np.asarray(faces, np.int64)
    z0, z1 = (float(b) for b in altitude_band_m)
    zmin, zmax = float(v[:, 2].min()), float(v[:, 2].max())
    lo, hi = max(z0, zmin), min(z1, zmax)
    if lo > hi:
        return Polygon()
    size = float(np.ptp(v, axis=0).max())
    snap = 1e-9 * max(size, 1.0)
    eps = 1e-7 * max(size, 1.0)
    pieces = []
    for z in np.linspace(lo + eps, hi - eps, 5) if hi - lo > 2 * eps else [0.5 * (lo + hi)]:
        pieces += _section_polygons(v, f, float(z), snap)
    tri = v[f]
    e1, e2 = tri[:, 1, :2] - tri[:, 0, :2], tri[:, 2, :2] - tri[:, 0, :2]
    flat_area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    tz = tri[:, :, 2]
    in_band = (tz.max(axis=1) >= z0) & (tz.min(axis=1) <= z1) & (flat_area > 1e-12 * max(size, 1.0) ** 2)
    whole = in_band & (tz.min(axis=1) >= z0) & (tz.max(axis=1) <= z1)
    if whole.any():
        pieces += list(shapely.polygons(tri[whole][:, :, :2]))
    for t in tri[in_band & ~whole]:
        c = _clip_slab(t, z0, z1)
        if len(c) >= 3:
            pieces.append(Polygon(c[:, :2]))
    shape = unary_union([p.buffer(0) for p in pieces if p.is_valid or p.buffer(0).area > 0]) if pieces else Polygon()
    if shape.is_empty or shape.area <= 0:
        near = v[(v[:, 2] >= z0) & (v[:, 2] <= z1), :2]
        shape = MultiPoint([tuple(p) for p in near]).convex_hull if len(near) >= 3 else Polygon()
        if not isinstance(shape, Polygon):
            shape = Polygon()
    return shape


def footprint(obstacle: MeshObstacle, altitude_band_m: tuple[float, float] = (4.5, 5.5)):
    """The xy region (shapely Polygon or MultiPolygon) the placed mesh occupies
    within the altitude band: its true shape, not its hull (module doc)."""
    verts, faces = read_mesh(obstacle.path)
    return triangle_footprint(obstacle.transform(verts), faces, altitude_band_m)


def footprint_polygons(shape) -> list[Polygon]:
    """The non-empty polygons of a shapely geometry (for MapSpec.footprints)."""
    if shape.is_empty:
        return []
    geoms = list(shape.geoms) if hasattr(shape, "geoms") else [shape]
    return [g for g in geoms if isinstance(g, Polygon) and g.area > 0]


def add_mesh_footprints(map_spec, obstacles: Sequence[MeshObstacle]):
    """A copy of a :class:`quadbug_mj.maps.loading.MapSpec` whose footprints include the
    obstacles' true footprints in its altitude band (named ``mesh<i>``, the geom
    names of :func:`mesh_edit_spec`), with the bounds grown to match."""
    from dataclasses import replace

    names, polys = list(map_spec.obstacle_names), list(map_spec.footprints)
    for i, ob in enumerate(obstacles):
        for poly in footprint_polygons(footprint(ob, map_spec.altitude_band_m)):
            names.append(f"mesh{i}")
            polys.append(poly)
    bounds = None
    if polys:
        b = np.array([p.bounds for p in polys])
        bounds = (float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max()))
    return replace(map_spec, obstacle_names=tuple(names), footprints=tuple(polys), bounds=bounds)


# -- in the MjSpec -------------------------------------------------------------------

def _add_parts(spec: mujoco.MjSpec, body, mesh_name: str, parts, scale, place: Callable, *,
               contype: int, conaffinity: int, name_prefix: str) -> None:
    """Collision-only convex part geoms (alpha 0, no material) beside a mesh geom."""
    for k, (v, f) in enumerate(parts):
        part_mesh = f"{mesh_name}__part{k}"
        if spec.mesh(part_mesh) is None:
            spec.add_mesh(name=part_mesh, uservert=v.ravel().tolist(), userface=f.ravel().tolist(),
                          scale=list(scale))
        g = body.add_geom(name=f"{name_prefix}__part{k}" if name_prefix else "",
                          type=mujoco.mjtGeom.mjGEOM_MESH, meshname=part_mesh)
        place(g)
        g.material = ""  # a material's alpha would override rgba for rays (module doc)
        g.rgba = [0.0, 0.0, 0.0, 0.0]  # rays and the renderer ignore alpha-0 geoms
        g.group = PART_GROUP
        g.contype, g.conaffinity = contype, conaffinity


def mesh_edit_spec(obstacles: Sequence[MeshObstacle], *,
                   settings: DecompositionSettings = DecompositionSettings(),
                   rgba: Sequence[float] = OBSTACLE_RGBA,
                   decompose_concave: bool = True) -> Callable[[mujoco.MjSpec], None]:
    """An ``edit_spec`` for :func:`quadbug_mj.sim.world.build_world` that adds the meshes.

    Every mesh is validated now (MeshError before any other work) and decomposed
    (or read from the cache) now if concave. Each becomes a mesh asset
    ``mesh<i>`` with ``scale`` and a world-body geom ``mesh<i>`` at ``pos_xyz`` with
    the yaw; a concave one collides through ``mesh<i>__part<k>`` (module doc).
    ``decompose_concave=False``: every mesh is one colliding geom, nothing decomposed
    (the endpoints' judge, :func:`quadbug_mj.maps.loading.judge_endpoints`, reads a
    concave mesh by its true footprint).
    """
    obstacles = tuple(obstacles)
    for ob in obstacles:
        if not isinstance(ob, MeshObstacle):
            raise TypeError(f"expected MeshObstacle, got {type(ob).__name__}")
    infos = [validate_mesh(ob.path, scale=ob.scale, convex_tolerance=settings.convex_tolerance)
             for ob in obstacles]
    parts = [None if info.convex or not decompose_concave else decompose(info.path, settings) for info in infos]
    color = [float(c) for c in rgba]

    def edit(spec: mujoco.MjSpec) -> None:
        for i, (ob, info, pp) in enumerate(zip(obstacles, infos, parts)):
            name = f"mesh{i}"
            scale = [ob.scale] * 3
            spec.add_mesh(name=name, file=str(info.path), scale=scale)
            quat = list(ob.quat_wxyz)

            def place(g, pos=list(ob.pos_xyz), quat=quat):
                g.pos, g.quat = pos, quat

            g = spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name)
            place(g)
            g.material, g.rgba = "", color
            if pp is None:
                g.contype, g.conaffinity = 1, 1
            else:
                g.contype, g.conaffinity = 0, 0  # seen by rays and renders, collides through its parts
                _add_parts(spec, spec.worldbody, name, pp, scale, place, contype=1, conaffinity=1,
                           name_prefix=name)

    return edit


def mesh_is_convex(model: mujoco.MjModel, geom: int,
                   convex_tolerance: float = DecompositionSettings.convex_tolerance) -> bool:
    """Whether a compiled mesh geom is convex: watertight, and its volume within
    ``convex_tolerance`` of its hull's (the rule of :func:`validate_mesh`)."""
    m = int(model.geom_dataid[geom])
    va, vn = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
    fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
    verts, faces = np.asarray(model.mesh_vert[va:va + vn], float), np.asarray(model.mesh_face[fa:fa + fn])
    if not _watertight(faces):
        return False
    return abs(_signed_volume(verts, faces)) >= (1.0 - convex_tolerance) * _hull_volume(verts)


def map_mesh_roots(map_path: str | os.PathLike) -> list[Path]:
    """Folders a map's mesh files may live in: the map's folder (and below), and a
    sibling ``meshes/`` folder (the layout of ``models/``: maps/x.xml refers to
    ../meshes/y.stl). Anything else (``../../elsewhere``) is refused."""
    folder = Path(map_path).resolve().parent
    return [folder, folder.parent / "meshes"]


def _mesh_file_path(spec: mujoco.MjSpec, mesh, map_path: Path) -> Path:
    file = Path(mesh.file)
    if file.is_absolute():
        return file
    base = Path(spec.modelfiledir or Path(map_path).resolve().parent)
    meshdir = Path(spec.meshdir) if spec.meshdir else Path()
    return (base / meshdir / file) if not meshdir.is_absolute() else (meshdir / file)


def _map_mesh_geoms(spec: mujoco.MjSpec):
    for g in spec.geoms:
        if g.type == mujoco.mjtGeom.mjGEOM_MESH and g.meshname:
            mesh = spec.mesh(g.meshname)
            if mesh is not None and mesh.file:
                yield g, mesh


def validate_map_meshes(spec: mujoco.MjSpec, map_path: str | os.PathLike) -> dict[str, MeshInfo]:
    """Validate every mesh file a map's geoms use (relative to the map file and its
    ``meshdir``, inside :func:`map_mesh_roots`). Returns mesh name -> info.

    Raises:
        MeshError: as :func:`validate_mesh`, naming the map too.
    """
    map_path = Path(map_path)
    roots = map_mesh_roots(map_path)
    infos: dict[str, MeshInfo] = {}
    for _, mesh in _map_mesh_geoms(spec):
        if mesh.name in infos:
            continue
        scale = np.asarray(mesh.scale, float)
        if not np.allclose(scale, scale[0]):
            s = float(np.abs(scale).max())  # non-uniform scale: check the largest
        else:
            s = float(abs(scale[0]))
        try:
            infos[mesh.name] = validate_mesh(_mesh_file_path(spec, mesh, map_path), base_dir=roots, scale=s)
        except MeshError as e:
            raise MeshError(f"map {map_path}, <mesh name={mesh.name!r}>: {e}") from None
    return infos


def treat_map_meshes(spec: mujoco.MjSpec, map_path: str | os.PathLike, *,
                     settings: DecompositionSettings = DecompositionSettings()) -> int:
    """Give the concave mesh geoms of a map's spec collision parts (module doc).

    Every colliding ``type="mesh"`` geom whose mesh comes from a file is
    validated; concave ones stop colliding themselves (contype = conaffinity = 0)
    and get collision-only convex parts in the same body and frame, at the same
    pose, with the geom's contype/conaffinity/friction/condim. Visual-only geoms
    (contype = conaffinity = 0) are left alone. Returns how many geoms were treated.
    """
    infos = validate_map_meshes(spec, map_path)
    treated = 0
    for idx, (g, mesh) in enumerate(list(_map_mesh_geoms(spec))):
        info = infos[mesh.name]
        if info.convex or (g.contype == 0 and g.conaffinity == 0):
            continue
        parts = decompose(info.path, settings)
        contype, conaffinity = int(g.contype), int(g.conaffinity)
        friction, condim = list(g.friction), int(g.condim)

        def place(p, g=g):
            p.pos, p.quat, p.alt = list(g.pos), list(g.quat), g.alt
            if g.frame is not None:
                p.set_frame(g.frame)
            p.friction, p.condim = friction, condim

        _add_parts(spec, g.parent, mesh.name, parts, list(mesh.scale), place, contype=contype,
                   conaffinity=conaffinity, name_prefix=g.name or f"{mesh.name}__geom{idx}")
        g.contype, g.conaffinity = 0, 0
        treated += 1
    return treated
