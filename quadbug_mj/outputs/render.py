"""Off-screen video of a finished flight, replayed in its MuJoCo world.

:func:`render_video` replays a :class:`~quadbug_mj.mission.flight.FlightResult` in the
:class:`~quadbug_mj.sim.world.World` it was flown in: for every video frame the
recorded 12-state of the nearest control period is put into the free joint
(:func:`quadbug_mj.sim.dynamics.mujoco_from_state`), ``mj_forward`` places bodies and
sites, and ``mujoco.Renderer`` draws two views side by side:

* left, a chase view: a perspective free camera behind the vehicle, looking
  along its (smoothed) direction of travel; steeper or closer when a wall
  stands between it and the vehicle (``mj_ray``);
* right, a top view: an orthographic free camera straight down on the whole map
  (x to the right, y up, like the paper's Figs. 8, 11, 14, 17, 20, 23).

The top view's camera never moves, so MuJoCo draws the map in it once, without
the vehicle (:meth:`FlightRenderer._render_top_background`); each frame copies
that picture and draws the vehicle (rotor discs and hub, turned by its yaw) and
the overlays into it with numpy, in exact colours: half of each frame's
software rendering saved. In the chase view the overlays are user geoms added
to the renderer's scene after ``update_scene`` (``mjv_initGeom`` +
``mjv_connector``), drawn with ``emission = 1`` and no specular light so their
colours reach the image exactly (tests look for the m-line's exact colour).
The overlays:

* the m-line (pure yellow, :data:`M_LINE_RGBA`), the planner's current one;
* the path flown so far (blue), start (grey) and goal (dark green) markers;
* hit points (orange) and leave points (cyan) as they happen;
* the 32 infrared beams, red where the beam hit something within range, green
  where it saw nothing (the recorded ``planner_series['scan_m']``);
* the controller's predicted horizon (magenta), when the flight recorded it
  (``MissionSettings(record_prediction=True)``);
* in a disturbed world (:mod:`quadbug_mj.disturbances`): the state estimate the
  controller flew on (a white dot beside the true vehicle, and a white sphere in the
  chase view), and the wind as an arrow (pure blue, :data:`WIND_RGBA`) in the top
  view's upper left corner, 0.5 m of map per m/s, from the recorded
  ``disturbance_series``.

Video frames sample the 50 Hz control periods at ``fps`` (default 30): frame i
shows the period nearest to t = i / fps, for t below the flight's simulated
time (:func:`frame_indices`). MP4 (H.264, yuv420p) through mediapy with the
ffmpeg binary that imageio-ffmpeg ships; frame sizes are even.

Lean settings, because rendering is on the CPU (field notes: 113 ms a frame with
MuJoCo's defaults, about 7 ms without shadows and MSAA): on a *copy* of the
model, shadows off (``shadowsize = 0``), MSAA off (``offsamples = 0``),
reflections and skybox off, round shapes (rotor discs, arms, markers) with 16 x 8
facets instead of MuJoCo's 28 x 16 (under half a pixel from the circle at the chase
distance; a quarter of a frame), ground planes drawn with a 1 m grid instead of the
map's fine one (a 0.1 m grid on a 24 m plane is 57,600 quads; drawing them tripled
the frame time), nearest-texel texture sampling (crisp checkers; some aliasing far
away), and the top view drawn once (above). The flown path is a simplified polyline (each
overlay geom is a draw call). The world's own model is not changed.

Frames depend on nothing but the recorded flight and the chase camera's smoothed
pose (:meth:`FlightRenderer.chase_poses` replays it without drawing), so
``render_video(..., jobs=N)`` draws them in N processes and streams them, in
order, into one encoder: :mod:`quadbug_mj.outputs.render_jobs`.

OpenGL: see :mod:`quadbug_mj.outputs.gl_backend`. Without a usable backend,
:class:`~quadbug_mj.errors.RenderError` says what to install.

Units: metres, seconds; frames are (height, width, 3) uint8 RGB.
"""

from __future__ import annotations

import copy
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadbug_mj.errors import RenderError
from quadbug_mj.outputs.gl_backend import gl_failure, import_mujoco, probe_context

mujoco = import_mujoco()

from quadbug_mj.sim.dynamics import DX, DY, PSI as _PSI, X, Y, Z, mujoco_from_state  # noqa: E402

__all__ = ["M_LINE_RGBA", "PATH_RGBA", "PREDICTION_RGBA", "BEAM_HIT_RGBA", "BEAM_FREE_RGBA",
           "HIT_POINT_RGBA", "LEAVE_POINT_RGBA", "START_RGBA", "GOAL_RGBA", "ESTIMATE_RGBA", "WIND_RGBA",
           "VideoSettings", "VideoStats", "FlightRenderer", "frame_indices", "render_video", "check_rendering",
           "write_video", "read_video_info", "simplify_polyline"]

# Overlay colours (RGBA, 0..1). Pure primaries where a test looks for them.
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

_GROUND_GRID_M = 1.0
_ROUND_SLICES, _ROUND_STACKS = 16, 8


@dataclass(frozen=True)
class VideoSettings:
    """How a flight video looks.

    Attributes:
        width, height: size of the whole frame [px], both even (H.264 yuv420p);
            the two views are width / 2 each (default 640 x 480: two 320 x 480).
        fps: frames per second of the video (the 50 Hz periods are sampled).
        crf, preset: x264 quality (lower is better, 23 is x264's default) and speed.
        chase_distance_m, chase_elevation_deg: the chase camera's distance from the
            vehicle and its elevation (negative: looking down).
        heading_time_constant_s: smoothing of the chase camera's direction.
        top_margin_m: room around the map in the top view.
        overlays: draw m-line, path, markers, beams and prediction.
        path_tolerance_m: the flown path is drawn as a polyline simplified to this
            tolerance (Douglas-Peucker): far fewer segments, each one a draw call.
        progress: show a tqdm progress bar while rendering.
    """

    width: int = 640
    height: int = 480
    fps: float = 30.0
    crf: int = 23
    preset: str = "ultrafast"
    chase_distance_m: float = 3.5
    chase_elevation_deg: float = -30.0
    heading_time_constant_s: float = 0.8
    top_margin_m: float = 0.3
    overlays: bool = True
    path_tolerance_m: float = 0.01
    progress: bool = True

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 32 and v % 2 == 0):
                raise ValueError(f"VideoSettings.{name} must be an even number of pixels >= 32, got {v!r}")
        if not (math.isfinite(self.fps) and 0 < self.fps <= 240):
            raise ValueError(f"VideoSettings.fps must be in (0, 240], got {self.fps!r}")
        if not (0 <= self.crf <= 51):
            raise ValueError(f"VideoSettings.crf must be 0..51 (x264), got {self.crf!r}")
        if not (self.chase_distance_m > 0 and self.path_tolerance_m > 0 and self.heading_time_constant_s > 0):
            raise ValueError("VideoSettings: chase_distance_m, path_tolerance_m and "
                             "heading_time_constant_s must be > 0")


@dataclass(frozen=True)
class VideoStats:
    """What :func:`render_video` wrote and how long it took."""

    path: Path
    frames: int
    width: int
    height: int
    fps: float
    render_s: float  # scene update + rendering + pixel read-back
    encode_s: float  # handing frames to ffmpeg + waiting for it to finish
    wall_s: float
    jobs: int = 1    # processes that rendered the frames (1: this one)
    workers: tuple = ()  # with jobs > 1: each worker's frames, setup_s, wall_s, cpu_s

    @property
    def render_fps(self) -> float:
        return self.frames / self.render_s if self.render_s > 0 else math.inf

    @property
    def encode_fps(self) -> float:
        return self.frames / self.encode_s if self.encode_s > 0 else math.inf

    @property
    def fps_total(self) -> float:
        return self.frames / self.wall_s if self.wall_s > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        return {"path": str(self.path), "frames": self.frames, "width": self.width,
                "height": self.height, "fps": self.fps, "render_s": self.render_s,
                "encode_s": self.encode_s, "wall_s": self.wall_s,
                "render_fps": self.render_fps, "frames_per_second_total": self.fps_total,
                "jobs": self.jobs, "workers": [dict(w) for w in self.workers]}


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


def frame_indices(n_periods: int, sample_time_s: float, fps: float) -> np.ndarray:
    """Control period shown by each video frame: frame i shows the period nearest
    to t = i / fps, for the ``floor(n_periods * Ts * fps)`` frames (at least one)
    of a flight of ``n_periods`` periods."""
    if n_periods < 1:
        raise ValueError("the flight has no recorded control period: nothing to render")
    duration = n_periods * sample_time_s
    n_frames = max(1, int(math.floor(duration * fps + 1e-9)))
    t = np.arange(n_frames) / fps
    return np.minimum(np.rint(t / sample_time_s).astype(np.intp), n_periods - 1)


def _smoothed_heading(result, time_constant_s: float) -> np.ndarray:
    """Direction of travel [rad] per period, low-pass filtered (chase camera)."""
    v = result.states[:, [DX, DY]]
    n = len(v)
    out = np.empty(n)
    ts = result.sample_time_s
    a = 1.0 - math.exp(-ts / time_constant_s)
    goal = np.asarray(result.extra.get("goal", [0, 0, 0]), float)
    p0 = result.states[0, [X, Y]] if n else np.zeros(2)
    h = math.atan2(goal[1] - p0[1], goal[0] - p0[0])  # before moving: towards the goal
    for k in range(n):
        speed = math.hypot(v[k, 0], v[k, 1])
        if speed > 0.05:
            target = math.atan2(v[k, 1], v[k, 0])
            target = h + math.remainder(target - h, 2.0 * math.pi)
            h += a * min(1.0, speed / 0.2) * (target - h)
        out[k] = h
    return out


class FlightRenderer:
    """Renders the frames of one flight (see the module doc).

    Args:
        result: a finished flight (a mission's result: its ``extra`` holds the
            goal, events and ``planner_series``).
        world: the :class:`~quadbug_mj.sim.world.World` it was flown in.
        settings: :class:`VideoSettings`.

    Raises:
        RenderError: no usable OpenGL backend (the message says what to install).
    """

    def __init__(self, result, world, settings: VideoSettings = VideoSettings()) -> None:
        self.result, self.world, self.settings = result, world, settings
        self.half_width, self.height = settings.width // 2, settings.height
        m = copy.deepcopy(world.model)
        m.vis.quality.shadowsize = 0
        m.vis.quality.offsamples = 0
        # round shapes (rotor discs, arms, markers) with 16 x 8 facets instead of
        # MuJoCo's 28 x 16: a 0.15 m rotor 3.5 m away is ~25 px in radius, where a
        # 16-gon departs from the circle by under half a pixel; a quarter of a frame saved
        m.vis.quality.numslices = min(int(m.vis.quality.numslices), _ROUND_SLICES)
        m.vis.quality.numstacks = min(int(m.vis.quality.numstacks), _ROUND_STACKS)
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), self.half_width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), self.height)
        # a softer headlight: the maps' sun plus MuJoCo's default headlight wash out tops
        m.vis.headlight.ambient[:] = 0.35
        m.vis.headlight.diffuse[:] = 0.45
        m.vis.headlight.specular[:] = 0.0
        m.light_diffuse[:] *= 0.5
        plane = int(mujoco.mjtGeom.mjGEOM_PLANE)
        for g in range(m.ngeom):
            if int(m.geom_type[g]) == plane:
                m.geom_size[g, 2] = max(float(m.geom_size[g, 2]), _GROUND_GRID_M)
        self.model = m
        self.data = mujoco.MjData(m)
        self._chase_fovy = float(m.vis.global_.fovy)
        # One off-screen buffer of the whole frame; each view is drawn into its own
        # viewport and the frame is read back once (cheaper than two Renderers).
        self.width = 2 * self.half_width
        self._gl = self._con = None
        try:
            self._gl = mujoco.GLContext(self.width, self.height)
            self._gl.make_current()
            self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        except Exception as exc:  # GL backend missing or broken: FatalError, ImportError, ...
            raise gl_failure(exc) from exc
        _cheap_texture_filtering(self._con, m.ntex)
        self.scene = mujoco.MjvScene(m, maxgeom=10000)
        self.option = mujoco.MjvOption()
        self.option.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0  # beams are drawn below
        self._viewports = (mujoco.MjrRect(0, 0, self.half_width, self.height),
                           mujoco.MjrRect(self.half_width, 0, self.half_width, self.height))
        self._raw_chase = np.empty((self.height, self.half_width, 3), np.uint8)

        # cameras
        self.chase = mujoco.MjvCamera()
        self.chase.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.chase.distance = settings.chase_distance_m
        self._chase_dist: float | None = None
        self._chase_el: float | None = None
        self._ray_geom = np.zeros(1, np.int32)
        self.chase.elevation = settings.chase_elevation_deg
        self.top = mujoco.MjvCamera()
        self.top.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.top.orthographic = 1
        self.top.azimuth, self.top.elevation = 90.0, -90.0  # x right, y up
        x0, y0, x1, y1 = self._map_extent()
        altitude = float(np.asarray(result.extra.get("goal", result.states[0, [X, Y, Z]]))[2])
        self.altitude_m = altitude
        self.top.lookat[:] = ((x0 + x1) / 2, (y0 + y1) / 2, altitude)
        self.top.distance = 40.0
        # orthographic free camera: fovy is the view's height in metres
        self._top_fovy = max(y1 - y0, (x1 - x0) * self.height / self.half_width)
        self._heading = _smoothed_heading(result, settings.heading_time_constant_s)
        self._positions = np.ascontiguousarray(result.states[:, [X, Y, Z]])
        self._path_vertices = simplify_polyline(self._positions, settings.path_tolerance_m)
        series = result.extra.get("planner_series") or {}
        self._scan = None if series.get("scan_m") is None else np.asarray(series["scan_m"], float)
        self._m_line = None if series.get("m_line") is None else np.asarray(series["m_line"], float)
        self._events = [(float(e["time_s"]), e["kind"], e["position"]) for e in result.extra.get("events", [])]
        dist = result.extra.get("disturbance_series") or {}
        self._estimate = None if dist.get("estimate") is None else np.asarray(dist["estimate"], float)
        self._wind = None if dist.get("wind_mps") is None else np.asarray(dist["wind_mps"], float)
        self._ir_sites = np.asarray(world.ir_site_ids)
        self._range = float(world.sensor_range_m)
        self._qadr = world.qpos_adr
        from quadbug_mj.sim.vehicle import VehicleParams
        params = VehicleParams.from_model(world.model, world.vehicle_prefix)
        self.world_params_arm_m = params.arm_length_m
        self.world_params_prop_m = params.propeller_radius_m
        self._top_background = self._render_top_background()

    # -- geometry of the top view --------------------------------------------
    def _map_extent(self) -> tuple[float, float, float, float]:
        spec = self.world.map_spec
        area = getattr(spec, "area_xy", None)
        pts = [self.result.states[:, [X, Y]]]
        for key in ("start", "goal"):
            if key in self.result.extra:
                pts.append(np.asarray(self.result.extra[key], float)[None, :2])
        if area is not None:
            pts.append(np.array([[area[0], area[1]], [area[2], area[3]]], float))
        elif spec.bounds is not None:
            b = spec.bounds
            pts.append(np.array([[b[0], b[1]], [b[2], b[3]]], float))
        p = np.vstack(pts)
        mrg = self.settings.top_margin_m
        return (float(p[:, 0].min() - mrg), float(p[:, 1].min() - mrg),
                float(p[:, 0].max() + mrg), float(p[:, 1].max() + mrg))

    def top_view_pixel(self, xy) -> tuple[float, float]:
        """(column, row) in the whole frame of the world point ``xy`` in the top
        view (orthographic: exact up to half a pixel)."""
        cx, cy = self.top.lookat[0], self.top.lookat[1]
        scale = self.height / self._top_fovy  # px per metre
        col = self.half_width + self.half_width / 2 + (xy[0] - cx) * scale
        row = self.height / 2 - (xy[1] - cy) * scale
        return float(col), float(row)

    @property
    def n_frames(self) -> int:
        return len(frame_indices(len(self.result.times_s), self.result.sample_time_s, self.settings.fps))

    # -- one frame ------------------------------------------------------------
    def set_period(self, k: int) -> None:
        """Pose the vehicle at control period ``k`` (qpos from the 12-state)."""
        qpos, qvel = mujoco_from_state(self.result.states[k])
        a = self._qadr
        self.data.qpos[a:a + 7] = qpos
        self.data.qvel[self.world.qvel_adr:self.world.qvel_adr + 6] = qvel
        mujoco.mj_forward(self.model, self.data)

    def _clearance(self, pos: np.ndarray, heading_rad: float, elevation_deg: float) -> float:
        """Free distance from the vehicle back towards a camera at this elevation."""
        el = math.radians(elevation_deg)
        back = -np.array([math.cos(el) * math.cos(heading_rad), math.cos(el) * math.sin(heading_rad),
                          math.sin(el)])
        d = mujoco.mj_ray(self.model, self.data, pos, back, None, 1,
                          self.world.vehicle_body_id, self._ray_geom)
        return math.inf if d < 0 else d

    def _chase_pose(self, pos: np.ndarray, heading_rad: float) -> tuple[float, float]:
        """(distance, elevation) of the chase camera: the set ones when the view
        back from the vehicle is free (``mj_ray``); else steeper (looking down
        into a corridor), and closer if even that is blocked. Steeper and closer
        at once, back to the set pose gradually (60 deg/s, 1.5 m/s)."""
        want_d, base = self.settings.chase_distance_m, self.settings.chase_elevation_deg
        margin = 0.3
        pos = np.asarray(pos, float)
        best_el, best_clear = base, -1.0
        for el in [base] + [e for e in (-50.0, -70.0, -85.0) if e < base]:
            c = self._clearance(pos, heading_rad, el)
            if c >= want_d + margin:
                best_el, best_clear = el, c
                break
            if c > best_clear:
                best_el, best_clear = el, c
        prev_el, prev_d = self._chase_el, self._chase_dist
        fps = self.settings.fps
        el = best_el if (prev_el is None or best_el <= prev_el) else min(best_el, prev_el + 60.0 / fps)
        c = best_clear if el == best_el else self._clearance(pos, heading_rad, el)
        d = want_d if c >= want_d + margin else max(0.4, c - margin)
        d = d if (prev_d is None or d <= prev_d) else min(d, prev_d + 1.5 / fps)
        self._chase_el, self._chase_dist = el, d
        return d, el

    def chase_poses(self, periods) -> np.ndarray:
        """(n, 2) chase-camera (distance, elevation) of the frames showing
        ``periods``, in order, as :meth:`frame` called on them one after the other
        from a fresh renderer would choose them (the pose is smoothed from frame
        to frame, :meth:`_chase_pose`). Lets a worker render any subset of a
        video's frames exactly as the serial renderer does (:mod:`quadbug_mj.outputs.render_jobs`).
        Costs one ``mj_forward`` and a few ``mj_ray`` a frame, no rendering."""
        saved = self._chase_el, self._chase_dist
        self._chase_el = self._chase_dist = None
        out = np.empty((len(periods), 2))
        try:
            for i, k in enumerate(periods):
                k = int(k)
                self.set_period(k)
                out[i] = self._chase_pose(self._positions[k], self._heading[k])
        finally:
            self._chase_el, self._chase_dist = saved
        return out

    def frame(self, k: int, out: np.ndarray | None = None, pose=None) -> np.ndarray:
        """The (height, width, 3) frame of control period ``k``; ``pose``, the
        chase camera's (distance, elevation) from :meth:`chase_poses`, else chosen
        here from the previous frame's."""
        if out is None:
            out = np.empty((self.height, self.width, 3), np.uint8)
        self.set_period(k)
        pos = self.result.states[k, [X, Y, Z]]
        self.chase.lookat[:] = pos
        self.chase.azimuth = math.degrees(self._heading[k])
        if pose is None:
            self.chase.distance, self.chase.elevation = self._chase_pose(pos, self._heading[k])
        else:
            self.chase.distance, self.chase.elevation = float(pose[0]), float(pose[1])
            self._chase_dist, self._chase_el = float(pose[0]), float(pose[1])
        self._gl.make_current()
        scene = self.scene
        mujoco.mjv_updateScene(self.model, self.data, self.option, None, self.chase,
                               int(mujoco.mjtCatBit.mjCAT_ALL), scene)
        self._lean_flags(scene)
        if self.settings.overlays:
            self._add_overlays(scene, k)
        mujoco.mjr_render(self._viewports[0], scene, self._con)
        mujoco.mjr_readPixels(self._raw_chase, None, self._viewports[0], self._con)
        out[:, :self.half_width] = self._raw_chase[::-1]  # OpenGL rows run bottom-up
        top = out[:, self.half_width:]
        top[:] = self._top_background
        self._draw_top(top, k)
        return out

    def _lean_flags(self, scene) -> None:
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0

    def _render_top_background(self) -> np.ndarray:
        """The top view of the map without the vehicle, rendered once.

        The top view's camera never moves and nothing in it moves but the vehicle
        and the overlays, so the map is drawn by MuJoCo once and every frame only
        draws the vehicle and the overlays on a copy (:meth:`_draw_top`): half of
        each frame's software rendering saved.
        """
        m, d = self.model, self.data
        body = self.world.vehicle_body_id
        vehicle_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body]
        saved = m.geom_rgba[vehicle_geoms].copy()
        m.geom_rgba[vehicle_geoms, 3] = 0.0  # alpha 0: not drawn
        try:
            self.set_period(0)
            m.vis.global_.fovy = self._top_fovy
            mujoco.mjv_updateScene(m, d, self.option, None, self.top, int(mujoco.mjtCatBit.mjCAT_ALL),
                                   self.scene)
            self._lean_flags(self.scene)
            mujoco.mjr_render(self._viewports[1], self.scene, self._con)
            raw = np.empty((self.height, self.half_width, 3), np.uint8)
            mujoco.mjr_readPixels(raw, None, self._viewports[1], self._con)
        finally:
            m.geom_rgba[vehicle_geoms] = saved
            m.vis.global_.fovy = self._chase_fovy
        return raw[::-1].copy()

    def _top_px(self, xy: np.ndarray) -> np.ndarray:
        """(n, 2) (column, row) in the top view's own image of world points (n, 2)."""
        cx, cy = self.top.lookat[0], self.top.lookat[1]
        scale = self.height / self._top_fovy  # px per metre
        xy = np.asarray(xy, float).reshape(-1, 2)
        return np.column_stack([self.half_width / 2 + (xy[:, 0] - cx) * scale,
                                self.height / 2 - (xy[:, 1] - cy) * scale])

    def _draw_top(self, img: np.ndarray, k: int) -> None:
        """The vehicle and the overlays of period ``k`` onto the top view ``img``
        (its background already there), in exact colours (no lighting)."""
        r = self.result
        scale = self.height / self._top_fovy
        s = self.settings
        if s.overlays:
            v = self._path_vertices
            v = v[:np.searchsorted(v, k, side="right")]
            path = self._top_px(np.vstack([self._positions[v, :2], self._positions[k, :2]]))
            _draw_polyline(img, path, PATH_RGBA, 3)
            if self._m_line is not None and k < len(self._m_line):
                _draw_polyline(img, self._top_px(self._m_line[k]), M_LINE_RGBA, 2)
        # the vehicle: its four rotor discs and the hub, turned by its yaw
        pos = self._positions[k]
        yaw = float(r.states[k, _PSI])
        c, sn = math.cos(yaw), math.sin(yaw)
        arm = self.world_params_arm_m
        for dx, dy in ((-arm, 0.0), (0.0, -arm), (arm, 0.0), (0.0, arm)):
            centre = self._top_px((pos[0] + c * dx - sn * dy, pos[1] + sn * dx + c * dy))[0]
            _draw_disc(img, centre, self.world_params_prop_m * scale, _ROTOR_TOP_RGB)
        _draw_disc(img, self._top_px(pos[:2])[0], 0.06 * scale, _HUB_TOP_RGB)
        if not s.overlays:
            return
        for key, rgba in (("start", START_RGBA), ("goal", GOAL_RGBA)):
            if key in r.extra:
                _draw_disc(img, self._top_px(np.asarray(r.extra[key], float)[:2])[0], 0.08 * scale, rgba)
        t = r.times_s[k]
        for t_e, kind, xy in self._events:
            if t_e <= t + 1e-9 and kind in ("hit", "leave"):
                _draw_disc(img, self._top_px(xy)[0], 0.08 * scale,
                           HIT_POINT_RGBA if kind == "hit" else LEAVE_POINT_RGBA)
        if self._scan is not None and k < len(self._scan):
            d = self.data  # posed at period k by frame()
            origins = d.site_xpos[self._ir_sites][:, :2]
            dirs = d.site_xmat[self._ir_sites][:, [2, 5]]
            planar = np.hypot(dirs[:, 0], dirs[:, 1])
            scan = self._scan[k]
            hit = (scan > 0) & np.isfinite(scan) & (planar > 1e-9)
            length = np.where(hit, scan, self._range * planar)
            unit = dirs / np.maximum(planar, 1e-9)[:, None]
            ends = origins + length[:, None] * unit
            for mask, rgba in ((~hit, BEAM_FREE_RGBA), (hit, BEAM_HIT_RGBA)):
                if mask.any():
                    _draw_segments(img, self._top_px(origins[mask]), self._top_px(ends[mask]), rgba, 1)
        if r.predictions is not None and k < len(r.predictions):
            pred = r.predictions[k][:, :2]
            _draw_polyline(img, self._top_px(np.vstack([pos[:2], pred[3::4], pred[-1:]])),
                           PREDICTION_RGBA, 2)
        if self._estimate is not None and k < len(self._estimate):
            _draw_disc(img, self._top_px(self._estimate[k, [X, Y]])[0], max(0.04 * scale, 2.0), ESTIMATE_RGBA)
        if self._wind is not None and k < len(self._wind):
            self._draw_wind_arrow(img, self._wind[k], scale)

    def _draw_wind_arrow(self, img: np.ndarray, wind_mps: np.ndarray, scale: float) -> None:
        """The horizontal wind as an arrow from a fixed point near the top-left corner."""
        w = np.asarray(wind_mps[:2], float) * WIND_ARROW_M_PER_MPS * scale  # px, y up
        base = np.array([0.18 * self.half_width, 0.18 * self.height])
        tip = base + np.array([w[0], -w[1]])
        _draw_disc(img, base, 3.0, WIND_RGBA)
        n = float(np.hypot(*w))
        if n < 1.0:
            return
        _draw_segments(img, base, tip, WIND_RGBA, 3)
        u = (tip - base) / n
        side = np.array([-u[1], u[0]])
        head = min(10.0, 0.4 * n)
        _draw_segments(img, np.vstack([tip, tip]),
                       np.vstack([tip - head * u + 0.5 * head * side, tip - head * u - 0.5 * head * side]),
                       WIND_RGBA, 3)

    # -- overlays -------------------------------------------------------------
    def _add_overlays(self, scene, k: int) -> None:
        """The overlays of the chase view, as user geoms in the 3-D scene."""
        r = self.result
        z = self.altitude_m
        line = int(mujoco.mjtGeom.mjGEOM_LINE)
        sphere = int(mujoco.mjtGeom.mjGEOM_SPHERE)
        # the path flown so far
        v = self._path_vertices
        v = v[:np.searchsorted(v, k, side="right")]
        pts = np.vstack([self._positions[v], self._positions[k]])
        for a, b in zip(pts[:-1], pts[1:]):
            if not _connector(scene, line, 3.0, a, b, PATH_RGBA):
                return
        # the m-line, a little above the flight altitude so it stays visible on the path
        if self._m_line is not None and k < len(self._m_line):
            a, b = self._m_line[k]
            _connector(scene, line, 3.0, (a[0], a[1], z + 0.05), (b[0], b[1], z + 0.05),
                       M_LINE_RGBA)
        # start, goal, hit and leave points
        rad = 0.08
        for key, rgba in (("start", START_RGBA), ("goal", GOAL_RGBA)):
            if key in r.extra:
                _sphere(scene, sphere, rad, r.extra[key], rgba)
        t = r.times_s[k]
        for t_e, kind, xy in self._events:
            if t_e <= t + 1e-9 and kind in ("hit", "leave"):
                _sphere(scene, sphere, rad, (xy[0], xy[1], z),
                        HIT_POINT_RGBA if kind == "hit" else LEAVE_POINT_RGBA)
        # the beams: red where something is within range, green where free
        if self._scan is not None and k < len(self._scan):
            d = self.data
            origins = d.site_xpos[self._ir_sites]
            dirs = d.site_xmat[self._ir_sites][:, [2, 5, 8]]
            planar = np.hypot(dirs[:, 0], dirs[:, 1])
            for o, u, s, c in zip(origins, dirs, self._scan[k], planar):
                hit = s > 0 and math.isfinite(s) and c > 1e-9
                length = s / c if hit else self._range
                _connector(scene, line, 2.0, o, o + length * u, BEAM_HIT_RGBA if hit else BEAM_FREE_RGBA)
        # the controller's predicted horizon (every 4th point: a smooth short arc)
        if r.predictions is not None and k < len(r.predictions):
            pred = r.predictions[k][:, :3]
            p = np.vstack([r.states[k, [X, Y, Z]], pred[3::4], pred[-1:]])
            for a, b in zip(p[:-1], p[1:]):
                _connector(scene, line, 3.0, a, b, PREDICTION_RGBA)
        # the state estimate the controller flew on, beside the true vehicle
        if self._estimate is not None and k < len(self._estimate):
            _sphere(scene, sphere, 0.04, self._estimate[k, [X, Y, Z]] + (0.0, 0.0, 0.12), ESTIMATE_RGBA)

    def close(self) -> None:
        """Free the GL context (also on garbage collection)."""
        if self._gl is None:
            return
        self._gl.make_current()
        if self._con is not None:
            self._con.free()
            self._con = None
        self._gl.free()
        self._gl = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    def __enter__(self) -> FlightRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _cheap_texture_filtering(con, ntex: int) -> None:
    """Nearest-texel sampling, no mipmaps, no anisotropy: MuJoCo asks for
    trilinear + anisotropic filtering, which on Mesa's software renderer made the
    textured ground the most expensive thing in a frame (about a quarter of it).
    Best effort: skipped when PyOpenGL is not importable (the pictures only get
    slower)."""
    try:
        from OpenGL import GL
    except Exception:
        return
    try:
        for i in range(ntex):
            target = GL.GL_TEXTURE_2D if int(con.textureType[i]) == 0 else GL.GL_TEXTURE_CUBE_MAP
            GL.glBindTexture(target, int(con.texture[i]))
            GL.glTexParameteri(target, GL.GL_TEXTURE_MIN_FILTER, GL.GL_NEAREST)
            GL.glTexParameteri(target, GL.GL_TEXTURE_MAG_FILTER, GL.GL_NEAREST)
            GL.glTexParameterf(target, 0x84FE, 1.0)  # GL_TEXTURE_MAX_ANISOTROPY_EXT
            GL.glBindTexture(target, 0)
    except Exception:
        pass


_EYE = np.eye(3).ravel()
_ZERO3 = np.zeros(3)


_ROTOR_TOP_RGB = (0.55, 0.75, 0.95, 1.0)
_HUB_TOP_RGB = (0.2, 0.2, 0.22, 1.0)


_RGB8: dict[tuple, np.ndarray] = {}


def _rgb8(rgba) -> np.ndarray:
    key = tuple(rgba)
    c = _RGB8.get(key)
    if c is None:
        c = _RGB8[key] = np.round(np.asarray(key[:3], float) * 255).astype(np.uint8)
    return c


def _draw_segments(img: np.ndarray, a: np.ndarray, b: np.ndarray, rgba, width: int) -> None:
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


def _draw_polyline(img: np.ndarray, pts: np.ndarray, rgba, width: int) -> None:
    pts = np.asarray(pts, float)
    if len(pts) >= 2:
        _draw_segments(img, pts[:-1], pts[1:], rgba, width)


_DISC_STAMPS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _draw_disc(img: np.ndarray, centre, radius_px: float, rgba) -> None:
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


def _connector(scene, type_: int, width: float, a, b, rgba) -> bool:
    g = _new_geom(scene, type_, _ZERO3, _ZERO3, rgba)
    if g is None:
        return False
    mujoco.mjv_connector(g, type_, width, np.asarray(a, float), np.asarray(b, float))
    return True


def _sphere(scene, type_: int, radius: float, pos, rgba) -> bool:
    return _new_geom(scene, type_, (radius, radius, radius), pos, rgba, emission=0.5) is not None


def check_rendering() -> None:
    """Raise :class:`RenderError` (with the install hint) unless MuJoCo can make
    an off-screen OpenGL context here; cheap (a 16 x 16 buffer), for checking
    before a flight rather than after it."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    with probe_context():
        mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100).free()


# -- video files ---------------------------------------------------------------
def _ffmpeg() -> str:
    import imageio_ffmpeg
    import mediapy
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    mediapy.set_ffmpeg(exe)
    return exe


def write_video(frames, path: str | Path, *, fps: float, shape: tuple[int, int],
                crf: int = 23, preset: str = "ultrafast", count: int | None = None,
                progress: bool = False, desc: str = "video") -> tuple[int, float, float]:
    """Encode an iterable of (h, w, 3) uint8 frames to an MP4 at ``path``.

    Writes to a temporary file beside ``path`` and renames it only when ffmpeg
    finished and the file holds ``count`` frames (if given), so ``path`` is
    never a half-written video.

    Returns:
        (frames written, seconds producing frames, seconds encoding).

    Raises:
        RenderError: the encoder failed or the file is incomplete.
    """
    import mediapy
    from tqdm import tqdm

    _ffmpeg()
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    n = 0
    t_produce = t_encode = 0.0
    bar = tqdm(total=count, desc=desc, unit="frame", disable=not progress, leave=False)
    produce_error: BaseException | None = None
    try:
        writer = mediapy.VideoWriter(tmp, shape=shape, fps=fps, codec="h264", crf=crf,
                                     ffmpeg_args=["-preset", preset])
        with writer:
            it = iter(frames)
            while True:
                t0 = time.perf_counter()
                try:
                    img = next(it)
                except StopIteration:
                    t_produce += time.perf_counter() - t0
                    break
                except BaseException as exc:  # the frames failed: that is the error, not the encoder's
                    produce_error = exc
                    break
                t1 = time.perf_counter()
                writer.add_image(img)
                t2 = time.perf_counter()
                t_produce += t1 - t0
                t_encode += t2 - t1
                n += 1
                bar.update(1)
            t3 = time.perf_counter()
        t_encode += time.perf_counter() - t3  # closing waits for ffmpeg to finish
    except RenderError:
        _remove(tmp)
        raise produce_error or sys.exc_info()[1]
    except (RuntimeError, OSError, ValueError) as exc:
        _remove(tmp)
        if produce_error is not None:  # ffmpeg complaining about the frames that never came
            raise produce_error from None
        raise RenderError(f"encoding {path} failed: {' '.join(str(exc).split())[:400]}") from exc
    finally:
        bar.close()
    if produce_error is not None:
        _remove(tmp)
        raise produce_error
    if not tmp.is_file() or tmp.stat().st_size == 0:
        _remove(tmp)
        raise RenderError(f"encoding {path} failed: ffmpeg wrote no file")
    if count is not None and n != count:
        _remove(tmp)
        raise RenderError(f"encoding {path}: {n} frames written, {count} expected")
    os.replace(tmp, path)
    return n, t_produce, t_encode


def _remove(p: Path) -> None:
    try:
        p.unlink()
    except FileNotFoundError:
        pass


def read_video_info(path: str | Path) -> dict[str, Any]:
    """(frames, size, fps) of a video, read back with imageio-ffmpeg (mediapy's
    reader does not work with imageio-ffmpeg's ffmpeg build, field notes)."""
    import imageio_ffmpeg
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = gen.__next__()
    n = sum(1 for _ in gen)
    return {"frames": n, "size": tuple(meta["size"]), "fps": float(meta["fps"])}


def render_video(result, world, path: str | Path,
                 settings: VideoSettings = VideoSettings(), *, jobs: int = 1) -> VideoStats:
    """Render ``result`` (flown in ``world``) to an MP4 at ``path`` (module doc).

    ``jobs`` > 1: the frames are drawn by that many worker processes and
    streamed in order into the one encoder (:mod:`quadbug_mj.outputs.render_jobs`);
    the frames are the same, bit for bit. 1: all in this process.

    Raises:
        RenderError: no OpenGL backend, a worker failed, or the encoder failed
            (``path`` is then not written).
        ValueError: ``jobs`` is not a whole number >= 1.
    """
    from quadbug_mj.outputs.render_jobs import check_jobs, render_video_parallel

    if check_jobs(jobs) > 1:
        return render_video_parallel(result, world, path, settings, jobs)
    t0 = time.perf_counter()
    with FlightRenderer(result, world, settings) as fr:
        idx = frame_indices(len(result.times_s), result.sample_time_s, settings.fps)
        buf = np.empty((fr.height, 2 * fr.half_width, 3), np.uint8)

        def frames():
            for k in idx:
                yield fr.frame(int(k), out=buf)

        n, t_render, t_encode = write_video(
            frames(), path, fps=settings.fps, shape=(fr.height, 2 * fr.half_width),
            crf=settings.crf, preset=settings.preset, count=len(idx),
            progress=settings.progress, desc="render")
    return VideoStats(path=Path(path), frames=n, width=2 * fr.half_width, height=fr.height,
                      fps=settings.fps, render_s=t_render, encode_s=t_encode,
                      wall_s=time.perf_counter() - t0)
