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
the vehicle (:meth:`scene.FlightRenderer._render_top_background`); each frame copies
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
order, into one encoder: :mod:`quadbug_mj.outputs.render.parallel`.

OpenGL: see :mod:`quadbug_mj.outputs.gl_backend`. Without a usable backend,
:class:`~quadbug_mj.errors.RenderError` says what to install.

Where each part lives: :mod:`.scene` (the two views, :class:`FlightRenderer`),
:mod:`.overlays` (their colours and drawing), :mod:`.encoding` (MP4 files, written
whole or not at all, and read back), :mod:`.parallel` (frames and figures in worker
processes). This package owns the video; it imports the layers below ``outputs`` and
:mod:`quadbug_mj.outputs.gl_backend`.

Units: metres, seconds; frames are (height, width, 3) uint8 RGB.
"""

from quadbug_mj.lazy import lazy_exports

#: Public name -> the submodule that defines it; imported on first use, so that
#: importing :mod:`.parallel` or the colours does not load MuJoCo's OpenGL backend.
_EXPORTS = {
    **dict.fromkeys(("M_LINE_RGBA", "PATH_RGBA", "PREDICTION_RGBA", "BEAM_HIT_RGBA", "BEAM_FREE_RGBA",
                     "HIT_POINT_RGBA", "LEAVE_POINT_RGBA", "START_RGBA", "GOAL_RGBA", "ESTIMATE_RGBA",
                     "WIND_RGBA", "WIND_ARROW_M_PER_MPS", "simplify_polyline"), "overlays"),
    **dict.fromkeys(("VideoSettings", "FlightRenderer", "frame_indices", "check_rendering"), "scene"),
    **dict.fromkeys(("VideoStats", "write_video", "read_video_info"), "encoding"),
    **dict.fromkeys(("default_jobs", "check_jobs", "RenderPool", "FigureJob"), "parallel"),
    "render_video": "video",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
