"""Video: frames of a replayed flight (overlay colours, views) and MP4s read back.

Independent checks: the MP4 is decoded by imageio-ffmpeg's reader (not by the
code that wrote it); overlay pixels are found where the top view's orthographic
projection puts the m-line, computed from the camera's centre and scale; a frame
rendered without overlays is the control (none of the overlay colours appear).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadbug_mj.outputs.gl_backend import configure_gl_backend

configure_gl_backend()

from quadbug_mj.errors import RenderError  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission  # noqa: E402
from quadbug_mj.outputs.render import (BEAM_FREE_RGBA, BEAM_HIT_RGBA, M_LINE_RGBA, PREDICTION_RGBA,  # noqa: E402
                               FlightRenderer, VideoSettings, frame_indices, read_video_info,
                               render_video, write_video)

REPO = Path(__file__).resolve().parent.parent


def _rgb(rgba) -> np.ndarray:
    return np.round(np.asarray(rgba[:3]) * 255).astype(np.uint8)


def _exact(img: np.ndarray, rgba) -> np.ndarray:
    return np.all(img == _rgb(rgba), axis=-1)


@pytest.fixture(scope="module")
def flight():
    """paper-2, Bug2, 3 s: meets rect_1 at about 1.7 s (a hit, red beams)."""
    mission = prepare_mission("paper-2", MissionSettings(planner="bug2", max_time_s=3.0,
                                                         record_prediction=True))
    result = mission.fly()
    assert any(e["kind"] == "hit" for e in result.extra["events"]), "the flight should meet rect_1"
    return mission, result


@pytest.fixture(scope="module")
def renderer(flight):
    mission, result = flight
    with FlightRenderer(result, mission.world, VideoSettings(progress=False)) as fr:
        yield fr


def _period_after_hit(result) -> int:
    t_hit = next(e["time_s"] for e in result.extra["events"] if e["kind"] == "hit")
    return min(len(result.times_s) - 1, int(round((t_hit + 0.2) / result.sample_time_s)))


def test_frame_indices_sample_the_periods_at_the_video_rate():
    ts, fps, n = 0.02, 30.0, 1000  # 20 s of flight
    idx = frame_indices(n, ts, fps)
    assert len(idx) == 600  # 20 s x 30 fps
    t = np.arange(len(idx)) / fps
    assert np.all(np.abs(idx * ts - t) <= ts / 2 + 1e-12)  # nearest period
    assert idx[-1] <= n - 1 and np.all(np.diff(idx) >= 1)
    assert len(frame_indices(1, ts, fps)) == 1
    with pytest.raises(ValueError, match="nothing to render"):
        frame_indices(0, ts, fps)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"width": 641}, "even"), ({"height": 15}, "even"), ({"fps": 0.0}, "fps"), ({"crf": 60}, "crf"),
])
def test_bad_video_settings(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        VideoSettings(**kwargs)


def test_frame_size_and_views(renderer, flight):
    _, result = flight
    img = renderer.frame(0)
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    left, right = img[:, :320], img[:, 320:]
    for half in (left, right):  # both views drawn, not blank
        assert half.std() > 10.0
    assert not np.array_equal(left, right)


def test_m_line_is_drawn_in_its_exact_colour_where_it_runs(renderer, flight):
    _, result = flight
    mission, _ = flight
    k = _period_after_hit(result)
    img = renderer.frame(k)
    yellow = _exact(img, M_LINE_RGBA)
    a, b = result.extra["planner_series"]["m_line"][k]
    pos = result.states[k, [8, 10]]
    from shapely.geometry import Point
    obstacles = mission.map_spec.obstacles
    checked = found = 0
    for s in np.linspace(0.0, 1.0, 80):
        xy = a + s * (b - a)
        # skip where the vehicle, its beams, the start/goal/hit markers or an obstacle
        # top (10 m high, above the line in the top view) may cover the line
        if np.linalg.norm(xy - pos) < 0.9 or obstacles.distance(Point(*xy)) < 0.15:
            continue
        if min(np.linalg.norm(xy - np.asarray(p[:2])) for p in
               [result.extra["start"], result.extra["goal"]] +
               [e["position"] for e in result.extra["events"]]) < 0.3:
            continue
        col, row = renderer.top_view_pixel(xy)
        r0, c0 = int(round(row)), int(round(col))
        if not (1 <= r0 < 479 and 321 <= c0 < 639):
            continue
        checked += 1
        found += bool(yellow[r0 - 1:r0 + 2, c0 - 1:c0 + 2].any())
    assert checked >= 20
    assert found >= 0.9 * checked, f"m-line colour at {found} of {checked} points on the line"
    # and nowhere far from it: the yellow pixels of the top view lie on the line
    rows, cols = np.nonzero(yellow[:, 320:])
    assert len(rows) > 0
    pa, pb = np.array(renderer.top_view_pixel(a)), np.array(renderer.top_view_pixel(b))
    d = pb - pa
    pts = np.stack([cols + 320, rows], axis=1) - pa
    dist = np.abs(d[0] * pts[:, 1] - d[1] * pts[:, 0]) / np.linalg.norm(d)
    assert np.percentile(dist, 99) < 3.0  # px: the line is 2 px wide


def test_overlays_present_and_absent(flight):
    mission, result = flight
    k = _period_after_hit(result)
    with FlightRenderer(result, mission.world, VideoSettings(progress=False)) as fr:
        img = fr.frame(k)
    with FlightRenderer(result, mission.world, VideoSettings(overlays=False, progress=False)) as fr:
        bare = fr.frame(k)
    scan = np.asarray(result.extra["planner_series"]["scan_m"][k])
    assert (scan > 0).any() and (scan <= 0).any(), "after the hit some beams hit, some are free"
    for rgba, what in ((M_LINE_RGBA, "m-line"), (BEAM_HIT_RGBA, "beam that hit"),
                       (BEAM_FREE_RGBA, "free beam"), (PREDICTION_RGBA, "predicted horizon")):
        assert _exact(img, rgba).sum() > 0, f"no {what} pixels"
        assert _exact(bare, rgba).sum() == 0, f"{what} colour without overlays"


@pytest.fixture(scope="module")
def video(flight, tmp_path_factory):
    mission, result = flight
    path = tmp_path_factory.mktemp("video") / "v.mp4"
    stats = render_video(result, mission.world, path, VideoSettings(progress=False))
    return path, stats, result


def test_video_reads_back_with_frame_count_size_and_rate(video):
    import imageio_ffmpeg
    path, stats, result = video
    n_expected = len(frame_indices(len(result.times_s), result.sample_time_s, 30.0))
    assert stats.frames == n_expected == math.floor(result.sim_time_s * 30 + 1e-9)
    info = read_video_info(path)
    assert info == {"frames": n_expected, "size": (640, 480), "fps": 30.0}
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    frames = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in gen]
    assert len(frames) == n_expected
    for f in frames[:: max(1, len(frames) // 10)]:
        assert 20 < f.mean() < 240 and f.std() > 10, "blank frame"
    # the m-line's yellow survives the encoding approximately in the top view
    last = frames[-1][:, 320:].astype(int)
    yellowish = (last[..., 0] > 170) & (last[..., 1] > 170) & (last[..., 2] < 110)
    assert yellowish.sum() > 50
    assert not list(path.parent.glob(".*partial*")), "temporary file left behind"


def test_encoder_failure_leaves_no_video(tmp_path, monkeypatch):
    import mediapy

    def broken(self, image):
        raise RuntimeError("Error writing: simulated encoder failure")

    monkeypatch.setattr(mediapy.VideoWriter, "add_image", broken)
    frames = (np.zeros((32, 32, 3), np.uint8) for _ in range(3))
    with pytest.raises(RenderError, match="simulated encoder failure"):
        write_video(frames, tmp_path / "v.mp4", fps=30.0, shape=(32, 32), count=3)
    assert list(tmp_path.iterdir()) == []


def test_configure_gl_backend_rules():
    env = {}
    assert configure_gl_backend(environ=env) == "egl"  # headless: EGL
    env = {"MUJOCO_GL": "osmesa"}
    assert configure_gl_backend(environ=env) == "osmesa"  # the user's choice stays
    env = {"DISPLAY": ":0"}
    assert configure_gl_backend(environ=env) is None and "MUJOCO_GL" not in env  # GLFW
    env = {"MUJOCO_GL": "egl"}
    assert configure_gl_backend(rendering=False, environ=env) == "disable"


def _osmesa_available() -> bool:
    import ctypes.util
    return ctypes.util.find_library("OSMesa") is not None


@pytest.mark.skipif(_osmesa_available(), reason="OSMesa is installed here: not a missing backend")
@pytest.mark.parametrize("pyopengl_platform", [None, "egl"])
def test_missing_gl_backend_gives_render_error_with_install_hint(pyopengl_platform):
    """MUJOCO_GL=osmesa without libOSMesa: ``import mujoco`` fails inside PyOpenGL
    (or, with PYOPENGL_PLATFORM=egl inherited from an EGL process, the context
    fails later); either way the project raises RenderError with the hint."""
    code = ("import sys\n"
            "from quadbug_mj.errors import RenderError\n"
            "try:\n"
            "    import quadbug_mj.outputs.render\n"
            "    quadbug_mj.outputs.render.check_rendering()\n"
            "except RenderError as e:\n"
            "    print('RenderError:', e); sys.exit(0)\n"
            "sys.exit(1)\n")
    env = dict(os.environ, MUJOCO_GL="osmesa")
    env.pop("DISPLAY", None)
    env.pop("PYOPENGL_PLATFORM", None)
    if pyopengl_platform:
        env["PYOPENGL_PLATFORM"] = pyopengl_platform
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       cwd=REPO, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    out = p.stdout
    assert "RenderError:" in out and "MUJOCO_GL=osmesa" in out
    for fragment in ("libegl1", "libosmesa6", "libgl1-mesa-dri", "MUJOCO_GL=egl", "--no-video"):
        assert fragment in out
