"""The two views of a flight video, drawn by MuJoCo off-screen: chase and top.

:class:`FlightRenderer` replays a finished flight in a lean copy of its world's model
(no shadows or MSAA, coarse round shapes, a 1 m ground grid: the module doc of
:mod:`quadbug_mj.outputs.render`) and draws one frame a video frame: the chase view
through ``mujoco.Renderer``, the top view from a background drawn once, with the
vehicle and the overlays (:mod:`quadbug_mj.outputs.render.overlays`) drawn into a
copy of it with numpy.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from quadbug_mj.outputs.gl_backend import gl_failure, import_mujoco, probe_context

mujoco = import_mujoco()

from quadbug_mj.outputs.render.overlays import (BEAM_FREE_RGBA, BEAM_HIT_RGBA, ESTIMATE_RGBA,  # noqa: E402
                                                GOAL_RGBA, HIT_POINT_RGBA, LEAVE_POINT_RGBA, M_LINE_RGBA,
                                                PATH_RGBA, PREDICTION_RGBA, START_RGBA, WIND_ARROW_M_PER_MPS,
                                                WIND_RGBA, add_connector, add_sphere, draw_disc, draw_polyline,
                                                draw_segments, simplify_polyline)
from quadbug_mj.sim.dynamics import DX, DY, PSI as _PSI, X, Y, Z, mujoco_from_state  # noqa: E402

__all__ = ["VideoSettings", "FlightRenderer", "frame_indices", "check_rendering"]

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
        video's frames exactly as the serial renderer does (:mod:`quadbug_mj.outputs.render.parallel`).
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
            draw_polyline(img, path, PATH_RGBA, 3)
            if self._m_line is not None and k < len(self._m_line):
                draw_polyline(img, self._top_px(self._m_line[k]), M_LINE_RGBA, 2)
        # the vehicle: its four rotor discs and the hub, turned by its yaw
        pos = self._positions[k]
        yaw = float(r.states[k, _PSI])
        c, sn = math.cos(yaw), math.sin(yaw)
        arm = self.world_params_arm_m
        for dx, dy in ((-arm, 0.0), (0.0, -arm), (arm, 0.0), (0.0, arm)):
            centre = self._top_px((pos[0] + c * dx - sn * dy, pos[1] + sn * dx + c * dy))[0]
            draw_disc(img, centre, self.world_params_prop_m * scale, _ROTOR_TOP_RGB)
        draw_disc(img, self._top_px(pos[:2])[0], 0.06 * scale, _HUB_TOP_RGB)
        if not s.overlays:
            return
        for key, rgba in (("start", START_RGBA), ("goal", GOAL_RGBA)):
            if key in r.extra:
                draw_disc(img, self._top_px(np.asarray(r.extra[key], float)[:2])[0], 0.08 * scale, rgba)
        t = r.times_s[k]
        for t_e, kind, xy in self._events:
            if t_e <= t + 1e-9 and kind in ("hit", "leave"):
                draw_disc(img, self._top_px(xy)[0], 0.08 * scale,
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
                    draw_segments(img, self._top_px(origins[mask]), self._top_px(ends[mask]), rgba, 1)
        if r.predictions is not None and k < len(r.predictions):
            pred = r.predictions[k][:, :2]
            draw_polyline(img, self._top_px(np.vstack([pos[:2], pred[3::4], pred[-1:]])),
                           PREDICTION_RGBA, 2)
        if self._estimate is not None and k < len(self._estimate):
            draw_disc(img, self._top_px(self._estimate[k, [X, Y]])[0], max(0.04 * scale, 2.0), ESTIMATE_RGBA)
        if self._wind is not None and k < len(self._wind):
            self._draw_wind_arrow(img, self._wind[k], scale)

    def _draw_wind_arrow(self, img: np.ndarray, wind_mps: np.ndarray, scale: float) -> None:
        """The horizontal wind as an arrow from a fixed point near the top-left corner."""
        w = np.asarray(wind_mps[:2], float) * WIND_ARROW_M_PER_MPS * scale  # px, y up
        base = np.array([0.18 * self.half_width, 0.18 * self.height])
        tip = base + np.array([w[0], -w[1]])
        draw_disc(img, base, 3.0, WIND_RGBA)
        n = float(np.hypot(*w))
        if n < 1.0:
            return
        draw_segments(img, base, tip, WIND_RGBA, 3)
        u = (tip - base) / n
        side = np.array([-u[1], u[0]])
        head = min(10.0, 0.4 * n)
        draw_segments(img, np.vstack([tip, tip]),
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
            if not add_connector(scene, line, 3.0, a, b, PATH_RGBA):
                return
        # the m-line, a little above the flight altitude so it stays visible on the path
        if self._m_line is not None and k < len(self._m_line):
            a, b = self._m_line[k]
            add_connector(scene, line, 3.0, (a[0], a[1], z + 0.05), (b[0], b[1], z + 0.05),
                       M_LINE_RGBA)
        # start, goal, hit and leave points
        rad = 0.08
        for key, rgba in (("start", START_RGBA), ("goal", GOAL_RGBA)):
            if key in r.extra:
                add_sphere(scene, sphere, rad, r.extra[key], rgba)
        t = r.times_s[k]
        for t_e, kind, xy in self._events:
            if t_e <= t + 1e-9 and kind in ("hit", "leave"):
                add_sphere(scene, sphere, rad, (xy[0], xy[1], z),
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
                add_connector(scene, line, 2.0, o, o + length * u, BEAM_HIT_RGBA if hit else BEAM_FREE_RGBA)
        # the controller's predicted horizon (every 4th point: a smooth short arc)
        if r.predictions is not None and k < len(r.predictions):
            pred = r.predictions[k][:, :3]
            p = np.vstack([r.states[k, [X, Y, Z]], pred[3::4], pred[-1:]])
            for a, b in zip(p[:-1], p[1:]):
                add_connector(scene, line, 3.0, a, b, PREDICTION_RGBA)
        # the state estimate the controller flew on, beside the true vehicle
        if self._estimate is not None and k < len(self._estimate):
            add_sphere(scene, sphere, 0.04, self._estimate[k, [X, Y, Z]] + (0.0, 0.0, 0.12), ESTIMATE_RGBA)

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



_ROTOR_TOP_RGB = (0.55, 0.75, 0.95, 1.0)

_HUB_TOP_RGB = (0.2, 0.2, 0.22, 1.0)



def check_rendering() -> None:
    """Raise :class:`RenderError` (with the install hint) unless MuJoCo can make
    an off-screen OpenGL context here; cheap (a 16 x 16 buffer), for checking
    before a flight rather than after it."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    with probe_context():
        mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100).free()



