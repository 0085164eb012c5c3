"""User obstacle meshes: validated, placed, and made to collide where the rays see them.

A mesh obstacle is a triangle-mesh file (binary STL, Wavefront OBJ or MuJoCo's
legacy binary MSH: the formats MuJoCo 4.0.1 decodes, ``stl_decoder``,
``obj_decoder`` and the MSH reader) placed in a map, either from the command line
(:class:`MeshObstacle`, :func:`mesh_edit_spec`) or inside the map's own MJCF
(``<asset><mesh file=.../></asset>`` and ``<geom type="mesh" .../>``,
:func:`treat_map_meshes`, called by :func:`quadbug_mj.sim.world.build_world`).

Concave meshes, truthfully. MuJoCo collides with a mesh's *convex hull*, while
its rangefinders (``mj_ray``) hit the *real triangles* (field notes). A U-shaped
building would then "collide" in its open courtyard while every sensor reports
free space there. So a concave mesh becomes two kinds of geom:

* the original mesh: ``contype = conaffinity = 0`` (it never collides), visible,
  and hit by the rays (``mj_ray`` does not look at contype/conaffinity; measured
  and tested: a rangefinder reads a contype-0 box exactly);
* its convex parts (CoACD, Wei et al., SIGGRAPH 2022): collision-only geoms with
  ``rgba`` alpha 0 and no material (MuJoCo's ray and its scene ignore geoms whose
  alpha is 0, but a *material's* alpha overrides the geom's for rays, measured:
  so the parts carry no material), ``contype``/``conaffinity`` those of the
  original (1/1 for user meshes), in geom group 3.

A mesh whose volume is within ``convex_tolerance`` (1 %) of its hull's is
convex: it keeps one geom that collides and is seen, no decomposition.

Fidelity of the decomposition (:func:`decomposition_fidelity`; the worked
example ``models/meshes/u_building.stl``, a 6 x 5 x 10 m U with a 2.4 x 3.8 m
courtyard, CoACD 1.0.x threshold 0.05, measured on the project's machine with
``benchmarks/bench_meshes.py``): 3 parts; sum of the parts' volumes / mesh
volume 1.0006; Monte-Carlo union volume / mesh volume 1.001, IoU 0.9994 (20000
samples); the parts' surfaces reach at most 3.9 mm outside the mesh (CoACD's
cut planes land a few mm off the inner corners) and the mesh surface lies at
most 0.2 mm outside the parts. Thresholds 0.02 and 0.2 give the same 3 parts
for this shape. Cold decomposition 1.2-2.7 s, cached 5-7 ms. Curved concave
shapes are cut less exactly: the union of the parts' hulls over-approximates
the shape by up to about ``threshold`` times the mesh's size (CoACD's
concavity metric is a Hausdorff-type distance on the normalised mesh).
Tune ``DecompositionSettings.threshold`` (coacd's
``threshold``, 0.01..1): smaller is more faithful, more parts, slower (the time
grows about linearly with the number of parts); check with
:func:`decomposition_fidelity`, and see ``benchmarks/bench_meshes.py``.

The cache: the parts of a file are stored in
``<mesh>.coacd-cache/<sha256>.npz`` next to the mesh, the key being the SHA-256
of the file's bytes and of the CoACD parameters and version, so a second run
does not decompose again and an edited file is decomposed again. If the mesh's
folder is not writable the cache is ``$XDG_CACHE_HOME/quadbug_mj/coacd``
(``~/.cache/quadbug_mj/coacd``).

Placement (:class:`MeshObstacle`): ``pos_xyz`` is where the mesh file's own
origin goes in the world, ``yaw_deg`` rotates the mesh about the world z axis
through that origin, ``scale`` scales it uniformly about it. MuJoCo re-centres
mesh vertices at compile time (field notes) and moves the geom frame by the
same offset (measured: ``geom_pos = pos + mesh_pos``), so the vertices land at
``pos + Rz(yaw) (scale v)``, which a test checks against the compiled model.

Footprints (:func:`footprint`, :func:`triangle_footprint`): the true xy shape
of the mesh within the altitude band (cross-sections at five heights in the band,
plus the projection of the non-vertical triangles in it), not the convex hull,
so a start inside the U's courtyard is allowed and a start inside its walls is
refused before flying.

Units: metres, degrees only in ``yaw_deg``. Frame: world, z up.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np
import shapely
from shapely.geometry import MultiPoint, Polygon
from shapely.ops import unary_union

from quadbug_mj.errors import MeshError

__all__ = [
    "MESH_FORMATS", "MAX_FACES", "MAX_EXTENT_M", "MIN_EXTENT_M",
    "MeshInfo", "MeshObstacle", "DecompositionSettings", "MeshError",
    "read_mesh", "validate_mesh", "decompose", "decomposition_fidelity",
    "mesh_edit_spec", "footprint", "triangle_footprint", "treat_map_meshes",
    "validate_map_meshes", "map_mesh_roots", "add_mesh_footprints", "footprint_polygons",
    "write_binary_stl", "cache_paths",
    "prism_mesh",
]

#: Suffix -> format: what MuJoCo 4.0.1 decodes for ``<mesh file=...>`` (its
#: decoders are stl, obj and msh; ``.ply``, ``.glb``, ``.off`` give "no decoder found").
MESH_FORMATS = {".stl": "binary STL", ".obj": "Wavefront OBJ", ".msh": "MuJoCo legacy binary MSH"}
#: Face limit: MuJoCo 4.0.1's STL decoder refuses more than 200000 faces ("number of
#: faces should be between 1 and 200000"), and CoACD on a mesh that large takes minutes.
MAX_FACES = 200_000
#: Extents (after scale) beyond which the units are probably wrong [m]: the flight
#: arena is ~10 m and the vehicle 0.76 m across; a 500 m mesh is a mesh in mm or cm
#: read as metres, a mesh under 1 cm one in km (or a typo in --mesh-scale).
MAX_EXTENT_M = 500.0
MIN_EXTENT_M = 0.01
#: Default colour of user mesh obstacles (the paper maps' obstacle material).
OBSTACLE_RGBA = (0.62, 0.52, 0.42, 1.0)
#: Geom group of the collision-only parts (MuJoCo's viewer hides group 3 by default).
PART_GROUP = 3

_CACHE_SUFFIX = ".coacd-cache"
_STL_HEADER = 80


@dataclass(frozen=True)
class DecompositionSettings:
    """How concave meshes are cut into convex parts (CoACD's parameters).

    Attributes:
        threshold: CoACD's concavity threshold (0.01..1; coacd's default 0.05):
            the largest concavity a part may keep, relative to the normalised mesh.
            Smaller: more faithful, more parts, slower.
        max_convex_hull: at most this many parts (-1: no limit).
        preprocess_resolution: CoACD's manifold-remeshing resolution ("auto"
            remeshes only non-manifold input).
        resolution: CoACD's sampling resolution for the concavity metric.
        seed: CoACD's random seed (its tree search is randomised).
        convex_tolerance: a mesh whose volume is at least (1 - this) times its
            hull's is convex and not decomposed.
    """

    threshold: float = 0.05
    max_convex_hull: int = -1
    preprocess_resolution: int = 50
    resolution: int = 2000
    seed: int = 0
    convex_tolerance: float = 0.01

    def __post_init__(self) -> None:
        if not (isinstance(self.threshold, (int, float)) and 0.01 <= self.threshold <= 1.0):
            raise ValueError(f"threshold must be in 0.01..1 (CoACD's range), got {self.threshold!r}")
        if not (isinstance(self.convex_tolerance, (int, float)) and 0.0 <= self.convex_tolerance < 1.0):
            raise ValueError(f"convex_tolerance must be in [0, 1), got {self.convex_tolerance!r}")
        for name in ("preprocess_resolution", "resolution"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        if not (isinstance(self.max_convex_hull, int) and (self.max_convex_hull == -1 or self.max_convex_hull > 0)):
            raise ValueError(f"max_convex_hull must be -1 or a positive integer, got {self.max_convex_hull!r}")


@dataclass(frozen=True)
class MeshInfo:
    """What :func:`validate_mesh` found.

    Attributes:
        path: the resolved file.
        format: one of :data:`MESH_FORMATS`' values.
        n_vertices, n_faces: counts in the file.
        extent_m: (3,) bounding-box size after ``scale`` [m].
        area_m2, volume_m3, hull_volume_m3: after ``scale``; ``volume_m3`` is
            meaningful only when ``watertight``.
        watertight: every edge shared by exactly two faces.
        convex: volume within ``convex_tolerance`` of the hull's (watertight only).
        sha256: of the file's bytes (the decomposition cache key's first part).
    """

    path: Path
    format: str
    n_vertices: int
    n_faces: int
    extent_m: tuple[float, float, float]
    area_m2: float
    volume_m3: float
    hull_volume_m3: float
    watertight: bool
    convex: bool
    sha256: str


def _finite_number(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class MeshObstacle:
    """A mesh file placed in the world.

    Attributes:
        path: the mesh file (STL binary, OBJ, MSH).
        pos_xyz: where the file's origin goes [m] (world frame).
        scale: uniform scale of the file's coordinates (0.001 for millimetres).
        yaw_deg: rotation about the world z axis through ``pos_xyz`` [deg].
    """

    path: Path
    pos_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: float = 1.0
    yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.path, (str, os.PathLike)) or str(self.path) == "":
            raise ValueError(f"path must be a mesh file path, got {self.path!r}")
        object.__setattr__(self, "path", Path(self.path).expanduser())
        try:
            pos = tuple(_finite_number("pos_xyz", v) for v in self.pos_xyz)
        except TypeError:
            raise ValueError(f"pos_xyz must be three finite numbers (x, y, z) [m], got {self.pos_xyz!r}") from None
        if len(pos) != 3:
            raise ValueError(f"pos_xyz must be three finite numbers (x, y, z) [m], got {self.pos_xyz!r}")
        object.__setattr__(self, "pos_xyz", pos)
        scale = _finite_number("scale", self.scale)
        if scale <= 0:
            raise ValueError(f"scale must be > 0, got {self.scale!r}")
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "yaw_deg", _finite_number("yaw_deg", self.yaw_deg))

    @property
    def quat_wxyz(self) -> tuple[float, float, float, float]:
        half = math.radians(self.yaw_deg) / 2.0
        return (math.cos(half), 0.0, 0.0, math.sin(half))

    def transform(self, vertices: np.ndarray) -> np.ndarray:
        """World coordinates of file coordinates: pos + Rz(yaw) (scale v)."""
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return np.asarray(self.pos_xyz) + (self.scale * np.asarray(vertices, float)) @ rot.T


# ----------------------------------------------------------------------------- reading

def _fail(path: Path, what: str, fix: str) -> MeshError:
    return MeshError(f"mesh {path}: {what}; {fix}")


def _read_stl(path: Path, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    if data[:5].lower() == b"solid" and (len(data) < 84 or len(data) != 84 + 50 * int.from_bytes(data[80:84], "little")):
        raise _fail(path, "is an ASCII STL file, and MuJoCo reads binary STL only",
                    "convert it, e.g. with trimesh: trimesh.load(p).export(q) writes binary STL")
    if len(data) < 84:
        raise _fail(path, f"is not a binary STL file ({len(data)} bytes, shorter than its 84-byte header)",
                    "export the mesh again as binary STL")
    n = int.from_bytes(data[80:84], "little")
    if len(data) != 84 + 50 * n:
        raise _fail(path, f"is a broken binary STL: the header says {n} faces, i.e. {84 + 50 * n} bytes, "
                    f"the file has {len(data)}", "export the mesh again as binary STL")
    rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                        count=n, offset=84)
    tri = rec["v"].astype(float).reshape(-1, 3)
    # STL stores triangle soups: weld identical corners (MuJoCo's decoder does too)
    verts, inv = np.unique(tri, axis=0, return_inverse=True)
    return verts, inv.reshape(-1, 3).astype(np.int64)


def _read_obj(path: Path, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    verts, faces = [], []
    for lineno, raw in enumerate(data.decode("utf-8", errors="replace").splitlines(), 1):
        parts = raw.split("#", 1)[0].split()
        if not parts:
            continue
        try:
            if parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]])
                if len(verts[-1]) != 3:
                    raise ValueError("needs x y z")
            elif parts[0] == "f":
                idx = [int(p.split("/")[0]) for p in parts[1:]]
                if len(idx) not in (3, 4):
                    raise _fail(path, f"line {lineno} has a face with {len(idx)} vertices, and MuJoCo "
                                "reads triangles and quads only",
                                "triangulate it, e.g. trimesh.load(p).export(q)")
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]  # OBJ: 1-based, negatives relative
                faces.append(idx[:3])
                if len(idx) == 4:
                    faces.append([idx[0], idx[2], idx[3]])
        except ValueError as e:
            if isinstance(e, MeshError):
                raise
            raise _fail(path, f"line {lineno} ({raw.strip()[:40]!r}) is not valid OBJ: {e}",
                        "export the mesh again as OBJ") from None
    return np.asarray(verts, float).reshape(-1, 3), np.asarray(faces, np.int64).reshape(-1, 3)


def _read_msh(path: Path, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    # MuJoCo's legacy binary MSH (mujoco/msh2obj.py): 4 int32 counts, then float32
    # vertices, normals, texcoords and int32 faces
    if len(data) < 16:
        raise _fail(path, "is not a MuJoCo MSH file (shorter than its 16-byte header)",
                    "convert it to binary STL or OBJ")
    nv, nn, nt, nf = (int(x) for x in np.frombuffer(data, "<i4", 4))
    if min(nv, nn, nt, nf) < 0 or len(data) != 16 + 4 * (3 * nv + 3 * nn + 2 * nt + 3 * nf):
        raise _fail(path, "is not a MuJoCo legacy binary MSH file (its counts do not match its size; "
                    "a gmsh .msh is for flexcomp, not <mesh>)", "convert it to binary STL or OBJ")
    verts = np.frombuffer(data, "<f4", 3 * nv, 16).astype(float).reshape(-1, 3)
    faces = np.frombuffer(data, "<i4", 3 * nf, 16 + 4 * (3 * nv + 3 * nn + 2 * nt)).astype(np.int64)
    return verts, faces.reshape(-1, 3)


def _read_bytes(path: Path) -> bytes:
    if not path.exists():
        raise _fail(path, "no such file", "check the path (relative paths in a map are relative to "
                    "the map file's folder, or its <compiler meshdir>)")
    if not path.is_file():
        raise _fail(path, "is not a file", "give a mesh file (.stl, .obj, .msh)")
    try:
        return path.read_bytes()
    except OSError as e:
        raise _fail(path, f"cannot be read ({e.strerror})", "check the file's permissions") from e


def _format(path: Path) -> str:
    fmt = MESH_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise _fail(path, f"has an unknown mesh format {path.suffix or '(no suffix)'!r}: MuJoCo "
                    f"{mujoco.__version__} reads {', '.join(MESH_FORMATS)} ({', '.join(MESH_FORMATS.values())})",
                    "convert it, e.g. with trimesh: trimesh.load(p).export('mesh.stl')")
    return fmt


def read_mesh(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) float, faces (m, 3) int) of a mesh file in its own coordinates.

    Raises:
        MeshError: missing, unreadable, unknown format, ASCII STL, not parseable.
    """
    path = Path(path)
    data = _read_bytes(path)
    _format(path)
    return _read_known(path, data)


def _read_known(path: Path, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    suffix = path.suffix.lower()
    reader = {".stl": _read_stl, ".obj": _read_obj, ".msh": _read_msh}[suffix]
    return reader(path, data)


def _check_inside(path: Path, roots: Sequence[Path]) -> None:
    resolved = path.resolve()
    for root in roots:
        if resolved.is_relative_to(Path(root).resolve()):
            return
    where = " or ".join(str(Path(r).resolve()) for r in roots)
    raise _fail(path, f"leaves the map's folder (resolves to {resolved}, outside {where})",
                "put the mesh in the map's folder (or a sibling meshes/ folder) and refer to it "
                "relative to the map; meshes from anywhere may be given on the command line (--mesh)")


# ----------------------------------------------------------------------------- geometry

def _tri_area(v: np.ndarray, f: np.ndarray) -> float:
    return float(0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum())


def _signed_volume(v: np.ndarray, f: np.ndarray) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _watertight(f: np.ndarray) -> bool:
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return bool(len(counts) and np.all(counts == 2))


def _hull_volume(v: np.ndarray) -> float:
    from scipy.spatial import ConvexHull, QhullError
    try:
        return float(ConvexHull(v).volume)
    except (QhullError, ValueError):
        return 0.0  # flat or too few points


def validate_mesh(path: str | os.PathLike, *, base_dir: str | os.PathLike | Sequence | None = None,
                  scale: float = 1.0, convex_tolerance: float = DecompositionSettings.convex_tolerance) -> MeshInfo:
    """Check that a mesh file is one MuJoCo reads and that makes a sensible obstacle.

    Args:
        path: the file; relative paths are relative to ``base_dir`` when given.
        base_dir: for meshes referenced from a map file: the folder (or folders)
            the mesh must stay inside (``..`` may not escape it). None: any path.
        scale: the uniform scale it will get (extents are checked after it).
        convex_tolerance: see :class:`DecompositionSettings`.

    Raises:
        MeshError: naming the file and the fix, for a missing or unreadable file,
            an unknown format, ASCII STL, a broken file, no faces, face indices out
            of range, non-finite vertices, more than :data:`MAX_FACES` faces, zero
            area or volume, an extent after scale above :data:`MAX_EXTENT_M` or
            below :data:`MIN_EXTENT_M`, a path leaving ``base_dir``.
    """
    path = Path(path).expanduser()
    if base_dir is not None:
        roots = [Path(base_dir)] if isinstance(base_dir, (str, os.PathLike)) else [Path(r) for r in base_dir]
        if not path.is_absolute():
            path = roots[0] / path
        _check_inside(path, roots)
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise _fail(path, f"scale {scale!r} is not a positive number", "pass e.g. --mesh-scale 0.001 for millimetres")
    data = _read_bytes(path)
    fmt = _format(path)
    verts, faces = _read_known(path, data)
    if len(faces) == 0:
        raise _fail(path, "has no faces (an empty mesh)", "export a mesh with triangles")
    if len(faces) > MAX_FACES:
        raise _fail(path, f"has {len(faces)} faces, more than {MAX_FACES} (MuJoCo {mujoco.__version__}'s STL "
                    "decoder limit; collision, rays and convex decomposition get slow far earlier)",
                    "simplify it, e.g. trimesh's simplify_quadric_decimation(face_count=20000)")
    if faces.min() < 0 or faces.max() >= len(verts):
        raise _fail(path, f"has face indices outside its {len(verts)} vertices", "export the mesh again")
    if not np.all(np.isfinite(verts)):
        bad = int((~np.isfinite(verts)).any(axis=1).sum())
        raise _fail(path, f"has {bad} non-finite (NaN or infinite) vertices", "repair or export the mesh again")
    v = verts * scale
    extent = v.max(axis=0) - v.min(axis=0)
    biggest = float(extent.max())
    if biggest > MAX_EXTENT_M:
        raise _fail(path, f"is {biggest:.4g} m across at scale {scale:g}, more than {MAX_EXTENT_M:g} m: its "
                    "units are probably not metres", "millimetres? pass --mesh-scale 0.001 (centimetres: 0.01)")
    if biggest < MIN_EXTENT_M:
        raise _fail(path, f"is {biggest:.3g} m across at scale {scale:g}, less than {MIN_EXTENT_M:g} m: its "
                    "units are probably not metres", "pass a larger --mesh-scale (e.g. 1000 for kilometres), "
                    "or check the scale you gave")
    area = _tri_area(v, faces)
    hull = _hull_volume(v)
    if area <= 1e-12 * biggest ** 2 or hull <= 1e-9 * biggest ** 3:
        raise _fail(path, f"is degenerate (area {area:.3g} m^2, hull volume {hull:.3g} m^3): it is flat or "
                    "a line, and an obstacle needs a volume to collide with",
                    "give the mesh thickness (a closed solid)")
    watertight = _watertight(faces)
    volume = abs(_signed_volume(v, faces)) if watertight else 0.0
    if watertight and volume <= 1e-9 * biggest ** 3:
        raise _fail(path, f"encloses no volume ({volume:.3g} m^3)", "give the mesh thickness (a closed solid)")
    convex = watertight and volume >= (1.0 - convex_tolerance) * hull
    return MeshInfo(path=path.resolve(), format=fmt, n_vertices=len(verts), n_faces=len(faces),
                    extent_m=tuple(float(x) for x in extent), area_m2=area, volume_m3=volume,
                    hull_volume_m3=hull, watertight=watertight, convex=bool(convex),
                    sha256=hashlib.sha256(data).hexdigest())


def prism_mesh(polygon: Polygon, z_min_m: float, z_max_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of a closed vertical prism over a simple polygon (no holes),
    outward normals. For examples and tests (trimesh's extrusion needs a
    triangulation package this project does not install; shapely's constrained
    Delaunay triangulation does the caps)."""
    poly = shapely.geometry.polygon.orient(polygon, 1.0)  # counter-clockwise exterior
    if poly.interiors:
        raise ValueError("prism_mesh: polygons with holes are not supported")
    ring = np.asarray(poly.exterior.coords[:-1], float)
    n = len(ring)
    lookup = {tuple(p): i for i, p in enumerate(ring)}
    caps = []
    for t in shapely.constrained_delaunay_triangles(poly).geoms:
        tri = [lookup[tuple(p)] for p in np.asarray(t.exterior.coords[:-1])]
        a, b, c = ring[tri]
        if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) < 0:
            tri = [tri[0], tri[2], tri[1]]
        caps.append(tri)
    caps = np.asarray(caps, np.int64)
    verts = np.concatenate([np.c_[ring, np.full(n, z_min_m)], np.c_[ring, np.full(n, z_max_m)]])
    i = np.arange(n)
    j = (i + 1) % n
    sides = np.concatenate([np.c_[i, j, j + n], np.c_[i, j + n, i + n]])
    faces = np.concatenate([caps[:, ::-1], caps + n, sides])  # bottom faces down, top up
    return verts, faces


def _binary_stl(verts: np.ndarray, faces: np.ndarray) -> bytes:
    tri = verts[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    rec = np.zeros(len(faces), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    rec["n"], rec["v"] = normal, tri
    return b"quadbug_mj binary STL".ljust(_STL_HEADER, b" ") + len(faces).to_bytes(4, "little") + rec.tobytes()


def write_binary_stl(path: str | os.PathLike, verts: np.ndarray, faces: np.ndarray) -> None:
    """Write a binary STL (what MuJoCo reads)."""
    Path(path).write_bytes(_binary_stl(np.asarray(verts, float), np.asarray(faces, np.int64)))


# ----------------------------------------------------------------------------- decomposition

def _coacd_version() -> str:
    try:
        return importlib.metadata.version("coacd")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _cache_key(data: bytes, settings: DecompositionSettings) -> str:
    params = {k: v for k, v in asdict(settings).items() if k != "convex_tolerance"}
    h = hashlib.sha256(data)
    h.update(json.dumps({"coacd": _coacd_version(), **params}, sort_keys=True).encode())
    return h.hexdigest()


def _user_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "quadbug_mj" / "coacd"


def cache_paths(path: str | os.PathLike, settings: DecompositionSettings = DecompositionSettings()) -> list[Path]:
    """Where the decomposition of ``path`` is looked up, in order (next to the mesh,
    then the user cache)."""
    path = Path(path).resolve()
    key = _cache_key(path.read_bytes(), settings)
    return [path.parent / (path.name + _CACHE_SUFFIX) / f"{key}.npz", _user_cache_dir() / f"{key}.npz"]


def _load_parts(file: Path) -> list[tuple[np.ndarray, np.ndarray]] | None:
    try:
        with np.load(file) as z:
            verts, faces, vo, fo = z["vertices"], z["faces"], z["vertex_offsets"], z["face_offsets"]
    except (OSError, KeyError, ValueError):
        return None  # missing or corrupt: decompose again
    return [(verts[vo[k]:vo[k + 1]], faces[fo[k]:fo[k + 1]]) for k in range(len(vo) - 1)]


def _store_parts(candidates: Sequence[Path], parts) -> Path | None:
    vo = np.cumsum([0] + [len(v) for v, _ in parts])
    fo = np.cumsum([0] + [len(f) for _, f in parts])
    buf = io.BytesIO()
    np.savez(buf, vertices=np.concatenate([v for v, _ in parts]), faces=np.concatenate([f for _, f in parts]),
             vertex_offsets=vo, face_offsets=fo)
    for target in candidates:
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".tmp")
            with os.fdopen(fd, "wb") as f:
                f.write(buf.getvalue())
            os.replace(tmp, target)  # atomic: a concurrent reader sees all or nothing
            return target
        except OSError:
            continue  # not writable: try the next place
    return None


def decompose(path: str | os.PathLike, settings: DecompositionSettings = DecompositionSettings(),
              ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Convex parts [(vertices, faces), ...] of a mesh file, in the file's coordinates,
    from the cache when the same bytes were decomposed with the same settings.

    Raises:
        MeshError: the file cannot be read (see :func:`read_mesh`) or CoACD fails.
    """
    path = Path(path).resolve()
    data = _read_bytes(path)
    candidates = cache_paths(path, settings)
    for file in candidates:
        if file.is_file():
            parts = _load_parts(file)
            if parts:
                return parts
    verts, faces = _read_known(path, data)
    parts = _run_coacd(path, verts, faces, settings)
    _store_parts(candidates, parts)
    return parts


def _run_coacd(path: Path, verts: np.ndarray, faces: np.ndarray, settings: DecompositionSettings):
    import coacd  # imported here: only concave meshes need it
    coacd.set_log_level("error")
    try:
        result = coacd.run_coacd(coacd.Mesh(verts, faces.astype(np.int32)), threshold=float(settings.threshold),
                                 max_convex_hull=settings.max_convex_hull,
                                 preprocess_resolution=settings.preprocess_resolution,
                                 resolution=settings.resolution, seed=settings.seed)
    except Exception as e:  # coacd raises bare exceptions from C++
        raise _fail(path, f"convex decomposition (coacd) failed: {e}", "repair the mesh (a closed, "
                    "consistently oriented solid) or try another DecompositionSettings.threshold") from e
    parts = [(np.asarray(v, float), np.asarray(f, np.int64)) for v, f in result if len(f) >= 4]
    if not parts:
        raise _fail(path, "convex decomposition (coacd) returned no parts", "repair the mesh (a closed solid)")
    return parts


def _winding_number(points: np.ndarray, verts: np.ndarray, faces: np.ndarray, batch: int = 2048) -> np.ndarray:
    """Generalised winding number (Jacobson et al. 2013) of each point: ~1 inside a
    closed, outward-oriented mesh, ~0 outside. O(points x faces)."""
    out = np.empty(len(points))
    tri = verts[faces]
    for s in range(0, len(points), batch):
        p = points[s:s + batch, None, None, :]
        a, b, c = (tri[None, :, k, :] - p[:, :, 0, :] for k in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", b, c) * la
               + np.einsum("ijk,ijk->ij", c, a) * lb)
        out[s:s + batch] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


def _point_mesh_distance(points: np.ndarray, verts: np.ndarray, faces: np.ndarray,
                         batch: int = 1024) -> np.ndarray:
    """Exact unsigned distance of each point to a triangle mesh. O(points x faces)."""
    tri = verts[faces]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    nn = np.maximum(np.einsum("ij,ij->i", n, n), 1e-300)

    def seg(p, u, w):  # distance from p (k,1,3) to segments u-w (F,3)
        d = w - u
        t = np.clip(np.einsum("kfj,fj->kf", p - u, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
        return np.linalg.norm(p - (u + t[..., None] * d), axis=-1)

    out = np.empty(len(points))
    for s in range(0, len(points), batch):
        p = points[s:s + batch, None, :]
        h = np.einsum("kfj,fj->kf", p - a, n) / nn  # plane offset in units of n
        q = p - h[..., None] * n  # projection onto the plane
        inside = ((np.einsum("kfj,fj->kf", np.cross(b - a, q - a), n) >= 0)
                  & (np.einsum("kfj,fj->kf", np.cross(c - b, q - b), n) >= 0)
                  & (np.einsum("kfj,fj->kf", np.cross(a - c, q - c), n) >= 0))
        plane = np.abs(h) * np.sqrt(nn)
        edge = np.minimum(np.minimum(seg(p, a, b), seg(p, b, c)), seg(p, c, a))
        out[s:s + batch] = np.where(inside, plane, edge).min(axis=1)
    return out


def _sample_surface(verts: np.ndarray, faces: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    tri = verts[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    k = rng.choice(len(faces), size=n, p=area / area.sum())
    u, w = rng.random(n), rng.random(n)
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    t = tri[k]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + w[:, None] * (t[:, 2] - t[:, 0])


def _outside_distance(points: np.ndarray, parts) -> np.ndarray:
    """Lower bound of each point's distance outside the union of the convex parts
    (max over a part's facet planes, min over parts; 0 inside)."""
    from scipy.spatial import ConvexHull
    best = np.full(len(points), np.inf)
    for v, _ in parts:
        eq = ConvexHull(v).equations  # n . x + d <= 0 inside, |n| = 1
        best = np.minimum(best, (points @ eq[:, :3].T + eq[:, 3]).max(axis=1))
    return np.maximum(best, 0.0)


def decomposition_fidelity(path: str | os.PathLike, settings: DecompositionSettings = DecompositionSettings(),
                           *, samples: int = 20000, seed: int = 0) -> dict[str, float]:
    """How faithful the collision parts are to a (closed) mesh, in its own units.

    Returns:
        ``parts``; ``volume_ratio`` (sum of the parts' hull volumes / mesh volume:
        >= the union's ratio, parts may overlap); ``union_volume_ratio`` and
        ``iou`` (Monte Carlo, ``samples`` points in the bounding box; standard
        error about sqrt(p (1 - p) / samples)); ``excess_m`` (largest distance of
        point sampled on the parts' surfaces outside the mesh to the mesh (exact
        point-triangle distance): how far collisions reach beyond the true
        shape); ``deficit_m`` (largest distance of the mesh's
        surface samples outside every part: how far the true shape sticks out of
        what collides).
    """
    verts, faces = read_mesh(path)
    parts = decompose(path, settings)
    rng = np.random.default_rng(seed)
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    box = lo + rng.random((samples, 3)) * (hi - lo)
    inside = _winding_number(box, verts, faces) > 0.5
    in_parts = _outside_distance(box, parts) <= 0.0
    vol_box = float(np.prod(hi - lo))
    volume = abs(_signed_volume(verts, faces))
    surf = _sample_surface(verts, faces, samples, rng)
    part_surf = np.concatenate([_sample_surface(v, f, max(64, samples // len(parts)), rng) for v, f in parts])
    # the parts' surface points outside the mesh, and their exact distance to it
    outside = _winding_number(part_surf, verts, faces) < 0.5
    excess = float(_point_mesh_distance(part_surf[outside], verts, faces).max()) if outside.any() else 0.0
    return {
        "parts": float(len(parts)),
        "volume_ratio": sum(_hull_volume(v) for v, _ in parts) / volume,
        "union_volume_ratio": float(in_parts.mean()) * vol_box / volume,
        "iou": float((inside & in_parts).sum() / max(1, (inside | in_parts).sum())),
        "excess_m": excess,
        "deficit_m": float(_outside_distance(surf, parts).max()),
    }


# ----------------------------------------------------------------------------- footprints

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


# ----------------------------------------------------------------------------- MjSpec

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
                   rgba: Sequence[float] = OBSTACLE_RGBA) -> Callable[[mujoco.MjSpec], None]:
    """An ``edit_spec`` for :func:`quadbug_mj.sim.world.build_world` that adds the meshes.

    Every mesh is validated now (MeshError before any other work) and decomposed
    (or read from the cache) now if concave. Each becomes a mesh asset
    ``mesh<i>`` with ``scale`` and a world-body geom ``mesh<i>`` at ``pos_xyz`` with
    the yaw; a concave one collides through ``mesh<i>__part<k>`` (module doc).
    """
    obstacles = tuple(obstacles)
    for ob in obstacles:
        if not isinstance(ob, MeshObstacle):
            raise TypeError(f"expected MeshObstacle, got {type(ob).__name__}")
    infos = [validate_mesh(ob.path, scale=ob.scale, convex_tolerance=settings.convex_tolerance)
             for ob in obstacles]
    parts = [None if info.convex else decompose(info.path, settings) for info in infos]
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
