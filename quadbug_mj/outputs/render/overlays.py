"""The overlays of a flight video: their colours, and how they are drawn.

Two ways, one per view (:mod:`quadbug_mj.outputs.render.scene`): into the top view's
picture with numpy (segments, polylines and discs in exact colours), and into the
chase view's MuJoCo scene as user geoms (``mjv_initGeom`` + ``mjv_connector``), drawn
with ``emission = 1`` and no specular light so their colours reach the image exactly
(tests look for the m-line's exact colour).
"""

from __future__ import annotations

import numpy as np

from quadbug_mj.outputs.gl_backend import import_mujoco

mujoco = import_mujoco()

__all__ = ["M_LINE_RGBA", "PATH_RGBA", "PREDICTION_RGBA", "BEAM_HIT_RGBA", "BEAM_FREE_RGBA",
           "HIT_POINT_RGBA", "LEAVE_POINT_RGBA", "START_RGBA", "GOAL_RGBA", "ESTIMATE_RGBA", "WIND_RGBA",
           "WIND_ARROW_M_PER_MPS", "simplify_polyline", "draw_segments", "draw_polyline", "draw_disc",
           "add_connector", "add_sphere"]

M_LINE_RGBA = (1.0, 1.0, 0.0, 1.0)        # pure yellow

PATH_RGBA = (0.0, 0.3, 1.0, 1.0)

PREDICTION_RGBA = (1.0, 0.0, 1.0, 1.0)    # magenta

BEAM_HIT_RGBA = (1.0, 0.0, 0.0, 1.0)      # red

BEAM_FREE_RGBA = (0.0, 1.0, 0.0, 1.0)     # green

HIT_POINT_RGBA = (1.0, 0.0, 0.0, 1.0)     # red sphere

LEAVE_POINT_RGBA = (0.0, 1.0, 1.0, 1.0)   # cyan sphere

START_RGBA = (0.45, 0.45, 0.45, 1.0)

GOAL_RGBA = (0.0, 0.5, 0.0, 1.0)

ESTIMATE_RGBA = (1.0, 1.0, 1.0, 1.0)      # white: the state estimate

WIND_RGBA = (0.0, 0.0, 1.0, 1.0)          # pure blue: the wind arrow

WIND_ARROW_M_PER_MPS = 0.5



def simplify_polyline(points: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Indices of the vertices that Douglas-Peucker keeps: every point of the
    polyline lies within ``tolerance_m`` of the simplified one. First and last
    are always kept; indices are increasing."""
    n = len(points)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:  # bounded: every pop either splits at a new kept vertex or ends
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = points[i], points[j]
        seg = points[i + 1:j] - a
        d = b - a
        L2 = float(d @ d)
        if L2 > 0:
            t = np.clip(seg @ d / L2, 0.0, 1.0)
            dist = np.linalg.norm(seg - t[:, None] * d, axis=1)
        else:
            dist = np.linalg.norm(seg, axis=1)
        m = int(np.argmax(dist))
        if dist[m] > tolerance_m:
            keep[i + 1 + m] = True
            stack.append((i, i + 1 + m))
            stack.append((i + 1 + m, j))
    return np.flatnonzero(keep)



# -- the top view: numpy into the picture --------------------------------------------
_RGB8: dict[tuple, np.ndarray] = {}


def _rgb8(rgba) -> np.ndarray:
    key = tuple(rgba)
    c = _RGB8.get(key)
    if c is None:
        c = _RGB8[key] = np.round(np.asarray(key[:3], float) * 255).astype(np.uint8)
    return c



def draw_segments(img: np.ndarray, a: np.ndarray, b: np.ndarray, rgba, width: int) -> None:
    """Segments a[i] -> b[i] (pixel coordinates: column, row) of ``width`` px: one
    sample per pixel along the longer axis (a DDA, no gaps), each widened to a
    width x width square."""
    a, b = np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2)
    if not len(a):
        return
    n = np.ceil(np.abs(b - a).max(axis=1)).astype(int) + 1
    seg = np.repeat(np.arange(len(a)), n)
    t = (np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n)) / np.maximum(n - 1, 1)[seg]
    pts = a[seg] + (b - a)[seg] * t[:, None]
    h, w = img.shape[:2]
    color = _rgb8(rgba)
    lo = -((width - 1) // 2)
    c0 = np.rint(pts[:, 0]).astype(int)
    r0 = np.rint(pts[:, 1]).astype(int)
    if width > 1:  # the width x width square around every sample, as one index array
        off = np.arange(lo, lo + width)
        c0 = (c0[:, None, None] + off[None, :, None]).repeat(width, axis=2).ravel()
        r0 = (r0[:, None, None] + off[None, None, :]).repeat(width, axis=1).ravel()
    ok = (r0 >= 0) & (r0 < h) & (c0 >= 0) & (c0 < w)
    img[r0[ok], c0[ok]] = color



def draw_polyline(img: np.ndarray, pts: np.ndarray, rgba, width: int) -> None:
    pts = np.asarray(pts, float)
    if len(pts) >= 2:
        draw_segments(img, pts[:-1], pts[1:], rgba, width)



_DISC_STAMPS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def draw_disc(img: np.ndarray, centre, radius_px: float, rgba) -> None:
    """A filled disc (pixel coordinates: column, row), radius rounded to 1/4 px."""
    key = max(int(round(4.0 * float(radius_px))), 4)
    stamp = _DISC_STAMPS.get(key)
    if stamp is None:  # the pixel offsets inside the disc, computed once per radius
        rad = key / 4.0
        rr, cc = np.mgrid[-int(rad) - 1:int(rad) + 2, -int(rad) - 1:int(rad) + 2]
        inside = rr ** 2 + cc ** 2 <= rad * rad
        stamp = _DISC_STAMPS[key] = (rr[inside], cc[inside])
    rows = stamp[0] + int(round(float(centre[1])))
    cols = stamp[1] + int(round(float(centre[0])))
    h, w = img.shape[:2]
    ok = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    img[rows[ok], cols[ok]] = _rgb8(rgba)



# -- the chase view: user geoms in MuJoCo's scene --------------------------------------
_EYE = np.eye(3).ravel()

_ZERO3 = np.zeros(3)
_RGBA_CACHE: dict[tuple, np.ndarray] = {}


def _rgba32(rgba) -> np.ndarray:
    key = tuple(rgba)
    a = _RGBA_CACHE.get(key)
    if a is None:
        a = _RGBA_CACHE[key] = np.asarray(key, np.float32)
    return a



def _new_geom(scene, type_: int, size, pos, rgba, emission: float = 1.0):
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, type_, np.asarray(size, float), np.asarray(pos, float), _EYE, _rgba32(rgba))
    g.emission = emission  # 1: lighting only adds, so pure colours reach the image exactly
    g.specular = 0.0
    g.shininess = 0.0
    g.reflectance = 0.0
    g.category = int(mujoco.mjtCatBit.mjCAT_DECOR)
    scene.ngeom += 1
    return g



def add_connector(scene, type_: int, width: float, a, b, rgba) -> bool:
    g = _new_geom(scene, type_, _ZERO3, _ZERO3, rgba)
    if g is None:
        return False
    mujoco.mjv_connector(g, type_, width, np.asarray(a, float), np.asarray(b, float))
    return True



def add_sphere(scene, type_: int, radius: float, pos, rgba) -> bool:
    return _new_geom(scene, type_, (radius, radius, radius), pos, rgba, emission=0.5) is not None



