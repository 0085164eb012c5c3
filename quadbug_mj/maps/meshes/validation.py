"""Obstacle mesh files: read, checked, and placed (:class:`MeshObstacle`).

A mesh obstacle is a triangle-mesh file (binary STL, Wavefront OBJ or MuJoCo's
legacy binary MSH: the formats MuJoCo decodes). :func:`validate_mesh` reads it and
refuses, naming the file and the fix, what MuJoCo cannot read or what makes no
sensible obstacle (ASCII STL, broken, empty or flat meshes, non-finite vertices, too
many faces, too small or too large after scaling, a path that leaves its map's
folder). Also the geometry of meshes (volumes, watertightness, convexity) and two
writers (:func:`prism_mesh`, :func:`write_binary_stl`).

Placement (:class:`MeshObstacle`): ``pos_xyz`` is where the mesh file's own origin
goes in the world, ``yaw_deg`` rotates the mesh about the world z axis through that
origin, ``scale`` scales it uniformly about it.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import shapely
from shapely.geometry import Polygon

from quadbug_mj.errors import MeshError

__all__ = ["MESH_FORMATS", "MAX_FACES", "MAX_EXTENT_M", "MIN_EXTENT_M", "CONVEX_TOLERANCE", "MeshInfo",
           "MeshObstacle", "read_mesh", "validate_mesh", "prism_mesh", "write_binary_stl"]

#: A mesh whose volume is at least (1 - this) times its hull's is convex (1 %).
CONVEX_TOLERANCE = 0.01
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
_STL_HEADER = 80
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


# -- reading --------------------------------------------------------------------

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
    return np.asarray(verts, float).reshape(len(verts), 3), np.asarray(faces, np.int64).reshape(len(faces), 3)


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
    verts = np.frombuffer(data, "<f4", 3 * nv, 16).astype(float).reshape(nv, 3)
    faces = np.frombuffer(data, "<i4", 3 * nf, 16 + 4 * (3 * nv + 3 * nn + 2 * nt)).astype(np.int64)
    return verts, faces.reshape(nf, 3)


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


# -- geometry -------------------------------------------------------------------

def _tri_area(v: np.ndarray, f: np.ndarray) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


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
                  scale: float = 1.0, convex_tolerance: float = CONVEX_TOLERANCE) -> MeshInfo:
    """Check that a mesh file is one MuJoCo reads and that makes a sensible obstacle.

    Args:
        path: the file; relative paths are relative to ``base_dir`` when given.
        base_dir: for meshes referenced from a map file: the folder (or folders)
            the mesh must stay inside (``..`` may not escape it). None: any path.
        scale: the uniform scale it will get (extents are checked after it).
        convex_tolerance: see :data:`CONVEX_TOLERANCE` (:class:`~quadbug_mj.maps.meshes.DecompositionSettings` carries it).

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
    # counter-clockwise exterior (orient takes any sign >= 0 for it: 0.0 and 2.0 alike)
    poly = shapely.geometry.polygon.orient(polygon, 1.0)  # pragma: no mutate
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
