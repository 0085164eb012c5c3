"""Concave meshes cut into convex parts (CoACD), cached, and how faithful the parts are.

MuJoCo collides with a mesh's convex hull while its rays hit the real triangles; so
a concave mesh collides through the convex parts :func:`decompose` makes (CoACD, Wei
et al., SIGGRAPH 2022), and :func:`decomposition_fidelity` measures how closely they
follow it (the package doc of :mod:`quadbug_mj.maps.meshes` gives the figures). The
parts are cached next to the mesh, keyed by its SHA-256 and the CoACD settings.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import io
import json
import os
import tempfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from quadbug_mj.maps.meshes.validation import (CONVEX_TOLERANCE, _fail, _hull_volume, _read_bytes, _read_known,
                                               _signed_volume, read_mesh)

__all__ = ["DecompositionSettings", "decompose", "decomposition_fidelity", "cache_paths"]
_CACHE_SUFFIX = ".coacd-cache"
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
    convex_tolerance: float = CONVEX_TOLERANCE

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
