"""The ``quadbug`` command: fly a map, fly the paper's six flights, list the maps.

``quadbug fly MAP`` validates everything (map, start, goal, numbers, the output
folder, OpenGL when a video is wanted) *before* it flies or writes anything, then
flies, and writes into the output folder::

    video.mp4     chase view | top view, 30 fps (not with --no-video)
    path.png      top view: obstacles, reference, flown path, hit/leave points
    xyz.png       reference and flown x, y, z over time
    angles.png    roll, pitch, yaw over time
    series.npz    every per-period series (state, reference, inputs, thrusts, controller
                  time, saturation; the planner's scans, modes, m-lines; wind and estimate),
                  compressed NPZ, float64 exact (keys and schema: quadbug_mj.outputs.files)
    result.json   the summary: FlightResult.to_dict(series=False) + outputs, video timing,
                  and ``series``: {"file": "series.npz", "format": "npz", "rows", "keys",
                  "shapes", "sha256"}; read both back with quadbug_mj.outputs.files.load_result

``--json PATH`` writes a copy of result.json whose ``series.file`` is the absolute
path of the folder's series.npz (no second copy of the series).

Exit status: 0 the vehicle reached the goal and every output was written;
1 the flight ended otherwise (collision, unreachable, timeout, diverged: see
``outcome`` in result.json); 2 bad arguments, an unusable map, an output folder
that cannot be written, or no OpenGL for the video (one line on stderr, nothing
written); 3 an output is incomplete (e.g. the video encoder failed; result.json
says which under ``output_errors``).

The mission is built from the arguments in one place
(:func:`add_mission_arguments`, :func:`mission_settings_from_args`,
:func:`edit_spec_from_args`, :func:`mission_from_args`), so options that change
the world (e.g. ``--mesh FILE``) are a small addition there.

mujoco and the flight stack are imported inside :func:`main`, after
:func:`quadbug_mj.outputs.gl_backend.configure_gl_backend` has chosen MuJoCo's OpenGL
backend (MuJoCo reads ``MUJOCO_GL`` once, at import).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from quadbug_mj.errors import MapError, RenderError
from quadbug_mj.outputs.gl_backend import configure_gl_backend, import_mujoco
from quadbug_mj.cli.mesh_args import add_mesh_arguments
from quadbug_mj.cli.disturbance_args import (DISTURBANCE_DESTS, add_disturbance_arguments,
    disturbance_settings_from_args)

__all__ = ["main", "build_parser", "add_mission_arguments", "mission_settings_from_args",
           "edit_spec_from_args", "mission_from_args", "fly_to_folder", "format_summary", "ensure_writable_dir", "EXIT_REACHED",
           "EXIT_NOT_REACHED", "EXIT_USAGE", "EXIT_INCOMPLETE", "PAPER_MAPS"]

EXIT_REACHED = 0
EXIT_NOT_REACHED = 1
EXIT_USAGE = 2
EXIT_INCOMPLETE = 3
PAPER_MAPS = ("paper-1", "paper-2", "paper-3")
PAPER_PLANNERS = ("bug2", "online-bug2")
DEFAULT_RENDERS = Path("renders")


class UsageError(Exception):
    """A bad command line, an unusable map or output folder: exit 2, one line."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing the usage and exiting."""

    def error(self, message: str):  # noqa: D401 (argparse's name)
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


# -- building a mission from arguments ---------------------------------------------
def add_mission_arguments(p: argparse.ArgumentParser) -> None:
    """The options that define a mission (shared by ``fly``; extend here)."""
    p.add_argument("map", metavar="MAP",
                   help="a built-in map (paper-1, paper-2, paper-3; see 'quadbug list') or the "
                        "path of an MJCF file whose worldbody holds static obstacle geoms")
    p.add_argument("--planner", choices=PAPER_PLANNERS, default="bug2",
                   help="the path planner: Bug2 (Lumelsky & Stepanov) or online-Bug2 "
                        "(default: %(default)s)")
    p.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "Z"),
                   help="start position [m] (default: the map's 'start' numeric)")
    p.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "Z"),
                   help="goal position [m] (default: the map's 'goal' numeric)")
    p.add_argument("--sensor-range", type=float, metavar="M", dest="sensor_range_m",
                   help="range of the 32 infrared sensors beyond the vehicle [m], 0.05 to 1.5 (default: the "
                        "map's 'sensor_range' numeric, else the vehicle model's ir_range, 0.4 as in "
                        "the paper)")
    _add_sensing_arguments(p)
    p.add_argument("--speed", type=float, metavar="MPS", dest="speed_mps",
                   help="flight speed [m/s], 0.02 to 5 (default: sensor range / prediction horizon time, "
                        "the paper's look-ahead). A speed from which the vehicle cannot stop within "
                        "its sensor range under --max-tilt is capped (printed; result.json records "
                        "speed_requested_mps and speed_mps flown)")
    _add_controller_arguments(p)
    p.add_argument("--no-speed-governor", action="store_false", dest="speed_governor",
                   help="fly --speed as asked, even when the vehicle cannot stop within its sensor "
                        "range (the paper's behaviour)")
    p.add_argument("--follow", choices=("left", "right"), default=None,
                   help="which way to turn at an obstacle (default: the map's 'follow' "
                        "choice, else left)")
    p.add_argument("--seconds", type=float, metavar="S", dest="max_time_s",
                   help="simulated time limit [s], 0.02 to 86400 (default: generous, from the "
                        "map's size and the speed, at most 86400)")
    add_mesh_arguments(p)  # --mesh FILE [--mesh-pos X Y Z] [--mesh-scale S] [--mesh-yaw DEG]
    add_disturbance_arguments(p)  # --seed, --wind, ..., --disturbances FILE.toml


def _add_sensing_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sensors", choices=("cones", "rays"), default="cones",
                   help="cones: each infrared sensor is a cone of rays (models/quadrotor.xml: "
                        "half-angle, rays per cone) reporting its nearest hit, so thin poles are "
                        "seen; rays: the paper's single ray per sensor (default: %(default)s)")
    p.add_argument("--standoff", choices=("adaptive", "fixed"), default="adaptive",
                   help="adaptive: where the standoff does not fit (doorways, goals near walls) "
                        "fly at the minimum standoff R + c_min at half speed, so 'unreachable' "
                        "holds for the real vehicle; fixed: the paper's one standoff "
                        "(default: %(default)s)")


def _add_controller_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", choices=("constrained", "pfc"), default="constrained",
                   help="constrained: the predictive controller with rotor-thrust, tilt and "
                        "sensed-wall constraints, a QP every step; pfc: the paper's unconstrained "
                        "PFC, rotor commands clipped afterwards (default: %(default)s)")
    p.add_argument("--max-tilt", type=float, metavar="DEG", dest="max_tilt_deg", default=30.0,
                   help="tilt limit [deg] of the constrained controller and the speed governor, "
                        "in (0, 60] (default: %(default)g)")


def mission_settings_from_args(args: argparse.Namespace, *, record_prediction: bool):
    """:class:`~quadbug_mj.mission.assembly.MissionSettings` of the parsed options (ValueError if bad)."""
    from quadbug_mj.mission.assembly import MissionSettings

    return MissionSettings(
        planner=args.planner,
        start_xyz=None if args.start is None else tuple(args.start),
        goal_xyz=None if args.goal is None else tuple(args.goal),
        sensor_range_m=args.sensor_range_m,
        speed_mps=args.speed_mps,
        follow=args.follow,
        max_time_s=args.max_time_s,
        record_prediction=record_prediction,
        controller=args.controller,
        max_tilt_deg=args.max_tilt_deg,
        speed_governor=args.speed_governor,
        disturbances=disturbance_settings_from_args(args),
        sensor_cones=getattr(args, "sensors", "cones") == "cones",
        adaptive_standoff=getattr(args, "standoff", "adaptive") == "adaptive",
    )


def edit_spec_from_args(args: argparse.Namespace) -> Callable | None:
    """The change to the map's MjSpec that the options ask for (none yet; the
    ``--mesh`` obstacles go to ``prepare_mission(meshes=...)``, which also adds
    their footprints to the endpoint checks)."""
    return None


def mission_from_args(args: argparse.Namespace, *, record_prediction: bool):
    """Validate and compile the mission of the options; UsageError if unusable."""
    from quadbug_mj.maps.meshes import mesh_obstacles_from_args
    from quadbug_mj.mission.assembly import prepare_mission

    try:
        settings = mission_settings_from_args(args, record_prediction=record_prediction)
        meshes = mesh_obstacles_from_args(args)  # MeshError (a ValueError) names file and fix
        return prepare_mission(args.map, settings, edit_spec=edit_spec_from_args(args), meshes=meshes)
    except (MapError, ValueError, TypeError) as exc:
        raise UsageError(_one_line(exc)) from exc


def _video_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT (e.g. 640x480), got {text!r}") from None
    if w < 32 or h < 32 or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"video size {text!r}: both numbers even and >= 32")
    return w, h


def _jobs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1 or str(n) != text.strip():
        from quadbug_mj.outputs.render_jobs import default_jobs
        raise argparse.ArgumentTypeError(f"expected a whole number of processes >= 1, got {text!r} "
                                         f"(this machine: {default_jobs()} cores available)")
    return n


def _add_jobs_argument(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--jobs", "-j", type=_jobs, metavar="N", default=None,
                   help=f"processes to use: {what}; 1 keeps everything in this process "
                        "(default: the cores this process may run on, os.sched_getaffinity; "
                        "e.g. 'taskset -c 0' makes it 1)")


def _jobs_of(args) -> int:
    from quadbug_mj.outputs.render_jobs import default_jobs
    jobs = getattr(args, "jobs", None)
    return default_jobs() if jobs is None else jobs


def _add_video_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-video", action="store_true",
                   help="skip the video (no OpenGL needed; figures and result.json are still written)")
    p.add_argument("--video-size", type=_video_size, default=(640, 480), metavar="WxH",
                   help="size of the whole video frame, chase and top view side by side "
                        "(default: 640x480; both even, >= 32; each view at most the renderer's maximum "
                        "framebuffer, 16384 px with Mesa, checked before flying)")
    p.add_argument("--fps", type=float, default=30.0, help="video frames per second, above 0 and at most 240 (default: 30)")


def _video_settings(args, progress: bool):
    from quadbug_mj.outputs.render import VideoSettings
    try:
        return VideoSettings(width=args.video_size[0], height=args.video_size[1], fps=args.fps,
                             progress=progress)
    except ValueError as exc:
        text = _one_line(exc)
        for field, option in (("VideoSettings.fps", "--fps"), ("VideoSettings.width", "--video-size width"),
                              ("VideoSettings.height", "--video-size height")):
            text = text.replace(field, option)
        raise UsageError(text) from exc


def max_framebuffer_px() -> int:
    """The renderer's largest off-screen framebuffer side [px] (OpenGL's
    GL_MAX_RENDERBUFFER_SIZE and GL_MAX_VIEWPORT_DIMS, the smaller), read from a
    16 x 16 context of MuJoCo's backend; RenderError without one."""
    from quadbug_mj.outputs.gl_backend import probe_context

    with probe_context():
        from OpenGL import GL  # PyOpenGL: a dependency of the mujoco package
        size = int(GL.glGetIntegerv(GL.GL_MAX_RENDERBUFFER_SIZE))
        viewport = [int(v) for v in GL.glGetIntegerv(GL.GL_MAX_VIEWPORT_DIMS)]
        return min([size] + viewport)


def _check_video_limits(vs) -> None:
    """UsageError naming --video-size when a view exceeds the renderer's framebuffer."""
    limit = max_framebuffer_px()
    half = vs.width // 2  # chase | top, side by side
    if max(half, vs.height) > limit:
        raise UsageError(
            f"--video-size {vs.width}x{vs.height}: each view is {half}x{vs.height} px, beyond this renderer's "
            f"maximum framebuffer of {limit} px a side; choose at most {2 * limit}x{limit}")


# -- output folders ---------------------------------------------------------------
def ensure_writable_dir(path: Path, option: str = "--out") -> list[Path]:
    """Create ``path`` (and parents) and test-write a file in it; UsageError naming
    the folder and ``option`` if that fails (folders created by the attempt are
    removed). Returns the folders it created, deepest first."""
    path = Path(path)
    created = []
    p = path
    while not p.exists() and p != p.parent:
        created.append(p)
        p = p.parent
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".quadbug-write-test-", dir=path)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        for d in created:  # deepest first
            try:
                d.rmdir()
            except OSError:
                pass
        reason = exc.strerror or type(exc).__name__
        raise UsageError(f"{option}: output folder {path} is not writable ({reason}); "
                         f"choose another with {option}") from exc
    return created


def _remove_created(created: Sequence[Path]) -> None:
    for d in created:  # deepest first; only if still empty
        try:
            d.rmdir()
        except OSError:
            pass


def _open_folder(path: Path, option: str = "--out"):
    """Create, check and lock an output folder (:class:`quadbug_mj.outputs.files.OutputFolder`);
    UsageError naming ``option`` (and nothing left behind) if it cannot be used."""
    from quadbug_mj.outputs.files import OutputFolder, OutputPathError

    created = ensure_writable_dir(path, option)
    folder = OutputFolder(path, option)
    try:
        folder.check_files()
        folder.lock()
    except (OutputPathError, OSError) as exc:
        _remove_created(created)
        raise UsageError(_one_line(exc)) from exc
    folder.created = created
    return folder


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text(text)
    os.replace(tmp, path)


def _json_safe(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    return v


# -- progress ---------------------------------------------------------------------
def _show_progress(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


class _FlightBar:
    """A tqdm bar over simulated seconds (MissionSettings' fly calls back every second)."""

    def __init__(self, label: str, max_time_s: float, enabled: bool) -> None:
        from tqdm import tqdm
        self.bar = tqdm(total=int(math.ceil(max_time_s)), desc=f"fly {label}", unit="sim s",
                        disable=not enabled, leave=False)

    def __call__(self, sim_time_s: float) -> None:
        self.bar.update(int(sim_time_s) - self.bar.n)

    def close(self) -> None:
        self.bar.close()


# -- one flight into a folder ------------------------------------------------------------
def fly_to_folder(mission, out_dir: Path, *, video: bool, json_path: Path | None = None,
                  progress: bool = False, label: str | None = None,
                  video_settings=None, jobs: int = 1) -> tuple[int, Any, dict[str, Any]]:  # pragma: no mutate (the outputs are the same for any jobs: tests/test_render_jobs.py)
    """Fly a prepared mission and write its outputs into ``out_dir`` (module doc).

    The folder must exist and be writable (:func:`ensure_writable_dir`).
    ``jobs`` > 1 with a video: the video's frames are rendered by ``jobs`` worker
    processes and the figures drawn by one more while they render, all started
    before the flight so that their imports overlap it (:mod:`quadbug_mj.outputs.render_jobs`).

    Returns:
        (exit status, FlightResult, the dictionary written to result.json).
    """
    from quadbug_mj.mission.flight import Outcome
    from quadbug_mj.outputs.files import SERIES_NAME, series_arrays, summary_dict, write_series

    label = label or f"{mission.map_spec.name}-{mission.settings.planner}"
    t0 = time.perf_counter()
    files: dict[str, str] = {}
    errors: list[str] = []
    video_stats = None
    figures_s = None
    pool = figure_job = None
    try:
        if video and jobs > 1:
            from quadbug_mj.outputs.render_jobs import FigureJob, RenderPool
            pool, figure_job = RenderPool(jobs), FigureJob()
        bar = _FlightBar(label, mission.max_time_s, progress)
        try:
            result = mission.fly(progress=bar)
        finally:
            bar.close()
        if figure_job is not None:
            try:
                figure_job.draw(result, mission.map_spec, out_dir)
            except RuntimeError as exc:
                errors.append(f"figures: {_one_line(exc)}")
                figure_job = None
        else:
            try:
                from quadbug_mj.outputs import plots
                t_fig = time.perf_counter()
                for key, p in plots.flight_figures(result, mission.map_spec, out_dir).items():
                    files[key] = p.name
                figures_s = time.perf_counter() - t_fig
            except Exception as exc:  # a figure that cannot be drawn must not lose the flight
                errors.append(f"figures: {_one_line(exc)}")
        if video:
            from quadbug_mj.outputs.render import VideoSettings, render_video

            vs = video_settings or VideoSettings(progress=progress)
            try:
                if pool is not None:
                    video_stats = pool.render(result, mission.world, out_dir / "video.mp4", vs)
                else:
                    video_stats = render_video(result, mission.world, out_dir / "video.mp4", vs)
                files["video"] = "video.mp4"
            except (RenderError, ValueError) as exc:
                if _interrupted():  # Ctrl-C also stops ffmpeg: that is the interrupt, not the encoder
                    raise KeyboardInterrupt from exc
                errors.append(f"video: {_one_line(exc)}")
        if figure_job is not None:
            try:
                files = {**figure_job.result(), **files}  # the figures first, as drawn in-process
                figures_s = figure_job.seconds
            except RuntimeError as exc:
                errors.append(f"figures: {_one_line(exc)}")
    finally:
        if pool is not None:
            pool.close()
        if figure_job is not None:
            figure_job.close()
    d = summary_dict(result)
    try:  # the series first: result.json names the file and its checksum
        d["series"] = write_series(out_dir / SERIES_NAME, series_arrays(result), len(result.times_s))
        files["series"] = SERIES_NAME
    except OSError as exc:
        d["series"] = None
        errors.append(f"{SERIES_NAME}: {_one_line(exc)}")
    wall_total = time.perf_counter() - t0
    d["outputs"] = {"folder": str(out_dir), "files": files, "complete": not errors,
                    "figures_s": figures_s, "jobs": jobs}
    d["output_errors"] = errors
    d["video"] = None if video_stats is None else video_stats.to_dict()
    d["wall_time_with_outputs_s"] = wall_total
    d["realtime_factor_with_outputs"] = result.sim_time_s / wall_total if wall_total > 0 else None
    d["quadbug_version"] = _version()
    text = json.dumps(_json_safe(d), allow_nan=False)  # pragma: no mutate (equivalent: _json_safe has made every non-finite float None)
    if json_path is not None:  # the same summary; its series is the folder's series.npz
        copy = dict(d, series=None if d["series"] is None else
                    dict(d["series"], file=os.path.abspath(out_dir / SERIES_NAME)))
        copy_text = json.dumps(_json_safe(copy), allow_nan=False)
    try:
        _atomic_write_text(out_dir / "result.json", text)
        files["json"] = "result.json"
        if json_path is not None:
            _atomic_write_text(json_path, copy_text)
    except OSError as exc:
        errors.append(f"result.json: {_one_line(exc)}")
        if files.pop("series", None):  # its checksum was in the JSON: without it, an orphan
            try:
                os.unlink(out_dir / SERIES_NAME)
            except OSError:
                pass
    if errors:
        code = EXIT_INCOMPLETE
    else:
        code = EXIT_REACHED if result.outcome is Outcome.REACHED else EXIT_NOT_REACHED
    return code, result, d


class _SigintFlag:
    """Records that SIGINT arrived (then raises KeyboardInterrupt as Python does), so a
    failure that Ctrl-C causes in a child process (ffmpeg) is told from a real one."""

    def __init__(self) -> None:
        self.seen = False

    def __call__(self, signum, frame) -> None:
        self.seen = True
        raise KeyboardInterrupt


_SIGINT: list[_SigintFlag] = []  # the handler installed by main(), if any (a stack, never global state)


def _interrupted() -> bool:
    return bool(_SIGINT) and _SIGINT[-1].seen


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("quadbug_mj")
    except Exception:  # not installed: the package's own attribute
        from quadbug_mj import __version__
        return __version__


def format_summary(d: dict[str, Any], out_dir: Path) -> str:
    fp = d["final_position"]
    lines = [
        f"{d['map']} / {d['planner']}: {d['outcome']} after {d['sim_time_s']:.2f} s simulated "
        f"({d['wall_time_s']:.2f} s wall, {d['realtime_factor']:.0f}x real time)",
        f"  final position ({fp[0]:.3f}, {fp[1]:.3f}, {fp[2]:.3f}) m, error {d['final_error_m']:.4f} m; "
        f"path {d['path_length_m']:.2f} m; peak tilt {d['max_tilt_deg']:.1f} deg; contacts {d['contacts']}; "
        f"controller {d['controller_ms']['median']:.3f} ms median",
    ]
    if d.get("controller") == "constrained":
        lines.append(f"  constrained controller: tilt limit {d['max_tilt_limit_deg']:g} deg, "
                     f"{d['constraint_active_steps']} steps with an active constraint, "
                     f"{d['slack_steps']} with slack, {d['qp_failures']} solver failures; "
                     f"speed {d['speed_mps']:.2f} m/s (asked {d['speed_requested_mps']:.2f})")
    if d.get("state_source") == "estimate":
        e = d["estimation_error_m"]
        lines.append(f"  flown on the Kalman estimate (seed {d['seed']}): estimation error median "
                     f"{e['median']:.4f} m, max {e['max']:.4f} m; the final error is the truth's")
    if d.get("video"):
        v = d["video"]
        lines.append(f"  video: {v['frames']} frames {v['width']}x{v['height']} at {v['fps']:g} fps, "
                     f"{v['wall_s']:.1f} s to render and encode "
                     f"({v['frames_per_second_total']:.0f} frames/s)")
    files = ", ".join(d["outputs"]["files"].values())
    lines.append(f"  wrote {out_dir}{os.sep}: {files}")
    for e in d.get("output_errors", []):
        lines.append(f"  INCOMPLETE: {e}")
    if d["outcome"] != "reached":
        lines.append(f"  {d.get('message', '')}")
    return "\n".join(lines)


def _check_rendering() -> None:
    from quadbug_mj.outputs.render import check_rendering
    check_rendering()


# -- commands ---------------------------------------------------------------------
def _print_notices(mission, command: str) -> None:
    for line in mission.world.physics_notices:
        print(f"quadbug {command}: notice: {_one_line(line)}", file=sys.stderr)


def _check_json_path(json_path: Path) -> None:
    from quadbug_mj.outputs.files import OutputPathError, check_output_file

    if json_path.is_dir() and not json_path.is_symlink():
        raise UsageError(f"--json {json_path} is a folder; give a file name with --json")
    try:
        check_output_file(json_path, "--json")
    except OutputPathError as exc:
        raise UsageError(_one_line(exc)) from exc


def _report_folder(folder, written: Sequence[str]) -> None:
    removed, kept = folder.finish(written)
    if removed:
        print(f"  removed from {folder.path}{os.sep} (an earlier run's, not written by this one): "
              + ", ".join(removed))
    if kept:
        print(f"  kept other files in {folder.path}{os.sep}: " + ", ".join(kept[:8])
              + (f" (+{len(kept) - 8} more)" if len(kept) > 8 else ""))


def _cmd_fly(args) -> int:
    video = not args.no_video
    mission = mission_from_args(args, record_prediction=video)
    vs = _video_settings(args, _show_progress(args))  # --fps and --video-size checked even without video
    if video:
        _check_rendering()  # RenderError: before anything is written
        _check_video_limits(vs)
    name = f"{mission.map_spec.name}-{mission.settings.planner}"
    if mission.speed is not None and mission.speed.capped:
        print(mission.speed.message(mission.sensor_range_m, mission.settings.max_tilt_deg))
    out_dir = Path(args.out) if args.out else DEFAULT_RENDERS / name
    json_path = Path(args.json) if args.json else None
    json_created: list[Path] = []
    if json_path is not None:  # every check before the first folder is made
        _check_json_path(json_path)
        from quadbug_mj.outputs.files import OUTPUT_NAMES
        clash = [n for n in OUTPUT_NAMES if n != "result.json" and json_path.resolve() == (out_dir / n).resolve()]
        if clash:
            raise UsageError(f"--json {json_path} is {clash[0]} in the output folder, which the run writes; "
                             "choose another path with --json")
        if json_path.resolve() in {(out_dir / n).resolve() for n in ("result.json",)}:
            json_path = None  # the folder's own result.json: written once
    folder = _open_folder(out_dir, "--out")
    try:
        if json_path is not None:
            json_created = ensure_writable_dir(json_path.parent if str(json_path.parent) else Path("."),
                                               "--json")
    except UsageError:
        folder.abandon()
        _remove_created(folder.created)
        raise
    _print_notices(mission, "fly")
    try:
        code, _, d = fly_to_folder(mission, out_dir, video=video, json_path=json_path,
                                   progress=_show_progress(args), label=name, video_settings=vs,
                                   jobs=_jobs_of(args))
    except BaseException:
        folder.abandon()
        if json_path is not None:
            for tmp in (json_path.with_name(f".{json_path.name}.partial"),):
                if tmp.exists():
                    tmp.unlink()
        _remove_created(folder.created)
        _remove_created(json_created)
        raise
    print(format_summary(d, out_dir))
    _report_folder(folder, d["outputs"]["files"].values())
    return code


def _cmd_paper(args) -> int:
    from quadbug_mj.outputs import plots
    from quadbug_mj.outputs import tables

    video = not args.no_video
    root = Path(args.out) if args.out else DEFAULT_RENDERS / "paper"
    missions, namespaces = {}, {}
    for m in PAPER_MAPS:  # validate all six before flying any
        for planner in PAPER_PLANNERS:
            ns = argparse.Namespace(map=m, planner=planner, start=None, goal=None,
                                    sensor_range_m=None, speed_mps=None, follow=None,
                                    max_time_s=None, controller=args.controller,
                                    max_tilt_deg=args.max_tilt_deg, speed_governor=True,
                                    sensors=args.sensors, standoff=args.standoff,
                                    **{k: getattr(args, k, None) for k in DISTURBANCE_DESTS})
            missions[(m, planner)] = mission_from_args(ns, record_prediction=video)
            namespaces[(m, planner)] = ns
    show = _show_progress(args)
    vs = _video_settings(args, show)  # --fps and --video-size checked even without video
    if video:
        _check_rendering()
        _check_video_limits(vs)
    from quadbug_mj.outputs.files import OutputPathError, check_output_file

    folders = {}
    try:  # every folder checked and locked before the first flight
        root_folder = _open_folder(root, "--out")
        folders[None] = root_folder
        for name in ([f"{m}-comparison.png" for m in PAPER_MAPS]
                     + [f"table{k}.{ext}" for k in (2, 3) for ext in ("md", "csv")]):
            try:
                check_output_file(root / name, f"--out (its {name})")
            except OutputPathError as exc:
                raise UsageError(_one_line(exc)) from exc
        for key in missions:
            folders[key] = _open_folder(root / f"{key[0]}-{key[1]}", "--out")
    except BaseException:
        for f in reversed(list(folders.values())):
            f.abandon()
            _remove_created(f.created)
        raise
    codes, results, dicts = {}, {}, []
    jobs = min(_jobs_of(args), len(missions))
    try:
        for (m, planner), (code, result, d) in _paper_flights(missions, namespaces, root, video, show, vs,
                                                             jobs):
            out_dir = root / f"{m}-{planner}"
            print(format_summary(d, out_dir))
            _report_folder(folders[(m, planner)], d["outputs"]["files"].values())
            codes[(m, planner)] = code
            results[(m, planner)] = (result, missions[(m, planner)].map_spec)
            dicts.append(d)
    except BaseException:
        for key, f in folders.items():
            if key is None or key not in codes:
                f.abandon()
        raise
    incomplete = []
    for m in PAPER_MAPS:
        pair = [results[(m, p)][0] for p in PAPER_PLANNERS]
        try:
            plots.comparison_figure(pair, results[(m, PAPER_PLANNERS[0])][1], root / f"{m}-comparison.png")
        except Exception as exc:
            incomplete.append(f"{m}-comparison.png: {_one_line(exc)}")
    try:
        paths = tables.write_tables(dicts, root)
    except OSError as exc:
        incomplete.append(f"tables: {_one_line(exc)}")
        paths = {}
    print(f"paper: {sum(c == EXIT_REACHED for c in codes.values())} of {len(codes)} flights reached; "
          f"wrote {root}{os.sep}: " + ", ".join(sorted(paths)) + ", "
          + ", ".join(f"{m}-comparison.png" for m in PAPER_MAPS))
    for e in incomplete:
        print(f"  INCOMPLETE: {e}")
    root_folder.release()  # the root holds no per-flight files: nothing to tidy
    if incomplete or any(c == EXIT_INCOMPLETE for c in codes.values()):
        return EXIT_INCOMPLETE
    return EXIT_REACHED if all(c == EXIT_REACHED for c in codes.values()) else EXIT_NOT_REACHED


def _paper_flights(missions, namespaces, root: Path, video: bool, show: bool, vs, jobs: int):
    """Yield ((map, planner), (code, FlightResult, result dict)) of the paper's
    flights in their order. jobs = 1: flown here, one after the other; more: N
    at a time in worker processes (spawn), each rebuilding its mission from the
    same options (the missions are deterministic: the same numbers as here) and
    writing its own folder; the summaries still come out in order."""
    if jobs <= 1:
        for key, mission in missions.items():
            yield key, fly_to_folder(mission, root / f"{key[0]}-{key[1]}", video=video, progress=show,
                                     video_settings=vs)  # the bar's label: the map and planner
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from quadbug_mj.outputs.render_jobs import sigint_blocked

    quiet_vs = _without_progress(vs)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        with sigint_blocked():  # the workers start with SIGINT blocked (they are stopped by SIGTERM)
            futures = {key: pool.submit(_paper_flight_worker, namespaces[key], root / f"{key[0]}-{key[1]}",
                                        video, quiet_vs)
                       for key in missions}
        try:
            for key, fut in futures.items():
                yield key, fut.result()
        except BaseException:  # Ctrl-C or a failure: stop the flights still flying
            for fut in futures.values():
                fut.cancel()
            procs = list(getattr(pool, "_processes", {}).values())
            for proc in procs:
                proc.terminate()  # SIGTERM: the flight stops as on Ctrl-C, its temporaries removed
            for proc in procs:
                proc.join(timeout=30)
            raise


def _terminated(signum, frame) -> None:
    raise KeyboardInterrupt  # unwinds the flight like Ctrl-C: the video's temporary is removed


def _without_progress(vs):
    """A worker's video settings: no progress bar (N workers' bars would
    interleave on one terminal)."""
    import dataclasses
    return None if vs is None else dataclasses.replace(vs, progress=False)


def _paper_flight_worker(ns: argparse.Namespace, out_dir: Path, video: bool, vs):
    """One paper flight in a worker process (:func:`_paper_flights`)."""
    signal.signal(signal.SIGTERM, _terminated)  # the parent stops the pool on Ctrl-C with SIGTERM
    configure_gl_backend(rendering=video)
    import_mujoco()
    mission = mission_from_args(ns, record_prediction=video)
    return fly_to_folder(mission, out_dir, video=video, progress=False, video_settings=vs)


def _cmd_list(args) -> int:
    from quadbug_mj.maps.loading import builtin_maps, load_map

    def fmt(v):
        return "-" if v is None else "(" + ", ".join(f"{x:g}" for x in v) + ")"

    print(f"{'map':10s} {'start [m]':16s} {'goal [m]':16s} {'range [m]':9s} {'follow':7s} file")
    status = 0
    for name, path in builtin_maps().items():
        try:
            spec = load_map(name)
        except MapError as exc:
            print(f"{name:10s} unusable: {_one_line(exc)}")
            status = 1
            continue
        rng = "-" if spec.sensor_range_m is None else f"{spec.sensor_range_m:g}"
        follow = getattr(spec, "follow", None) or "-"
        print(f"{name:10s} {fmt(spec.start_xyz):16s} {fmt(spec.goal_xyz):16s} {rng:9s} {follow:7s} {path}")
    return status


# -- parser -----------------------------------------------------------------------
_DESCRIPTION = """\
Quadrotor obstacle avoidance in MuJoCo: 32 infrared rangefinders feed Bug2 or
online-Bug2, and re-linearised predictive functional control (PFC) flies the
path, as in "Path Planning and Tracking for a Quadrotor with the Aim of Obstacle
Avoidance Using the BUG2 and Predictive Control" (see README.md). A flight is
simulated in about a second; its video takes five to fifteen seconds more (--jobs).
"""

_EPILOG = """\
examples:
  quadbug list                                  the built-in maps
  quadbug fly paper-2                           Bug2 on scenario 2, video + figures in renders/paper-2-bug2/
  quadbug fly paper-2 --planner online-bug2 --no-video
  quadbug fly my_map.xml --start 1 1 5 --goal 9 9 5 --sensor-range 0.4
  quadbug paper --no-video                      all six flights of the paper and Tables 2-3
  quadbug fly paper-2 --wind 4 --turbulence light --ir-noise 0.01 --ir-dropout 0.02 --gps-noise 0.02 --seed 3
  quadbug fly paper-2 --disturbances scenarios/disturbances.toml --rotor-fault 1 0.7 9
  quadbug generate city --seed 3 --out city3.xml  a generated map, and whether its goal is reachable
  quadbug sweep --maps gen:boxes gen:city --seeds 0-99 --sensor-range 0.3 0.4 --out renders/sweep
                                                a campaign: runs.csv, summary.md, plots (see 'sweep --help')

exit status: 0 reached (and every output written), 1 the flight ended otherwise,
2 bad arguments / unusable map / unwritable or busy folder / no OpenGL (nothing written),
3 an output is incomplete (e.g. the video encoder failed), 130 interrupted (Ctrl-C:
the run's partial outputs are removed).

A map's physics options that would change what a flight means (<flag>, gravity,
wind, integrator, <size memory>, obstacle collision bits and margins) are replaced
by the project's, each with a notice on stderr.
"""

_FLY_EPILOG = """\
outputs (in --out, default renders/<map>-<planner>/):
  video.mp4    chase view | top view at 30 fps, with the m-line (yellow), path (blue),
               hit (red) / leave (cyan) points, IR beams (red: hit, green: free) and the
               controller's predicted horizon (magenta); not with --no-video
  path.png     top view (paper Fig. 8)    xyz.png  reference vs flown x, y, z (Fig. 9)
  angles.png   roll, pitch, yaw (Fig. 10)
  result.json  the summary (with disturbances: seed, every effective setting, estimation
               error) and the name and checksum of series.npz
  series.npz   every time series (compressed; read both with quadbug_mj.outputs.files.load_result)

A map of your own: an MJCF file with static geoms in its worldbody; give
--start X Y Z --goal X Y Z, or put <custom><numeric name="start" data="x y z"/>
<numeric name="goal" data="x y z"/></custom> in it. The sensor range is the
vehicle's (0.4 m, models/quadrotor.xml) unless the map has a 'sensor_range'
numeric or --sensor-range is given; see scenarios/README.md.
Start and goal are judged in 3-D at the altitude flown: each needs a free sphere of
the vehicle radius (0.38 m), so a start under a bridge flies with 0.38 m of headroom.
The map's physics options that would change what a flight means (<flag>, gravity,
wind, integrator, timestep, <size memory>, obstacle collision bits and margins) are
replaced by the project's, each with a notice on stderr. Names beginning 'vehicle/',
the frame 'vehicle_start' and the key 'hover' are reserved for the vehicle.

Ctrl-C exits 130 and removes this run's partial outputs.
"""


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="quadbug", description=_DESCRIPTION, epilog=_EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"quadbug_mj {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    fly = sub.add_parser("fly", help="fly one map with one planner; write video, figures, result.json",
                         description="Fly one mission: validate it, fly it, write its outputs.",
                         epilog=_FLY_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_mission_arguments(fly)
    fly.add_argument("--out", metavar="DIR",
                     help="output folder (default: renders/<map>-<planner>/); locked while the run "
                          "lasts (a second run into it is refused); files of an earlier run that this "
                          "one does not write again (e.g. video.mp4 with --no-video) are removed, "
                          "other files kept and listed")
    _add_video_arguments(fly)
    _add_jobs_argument(fly, "with a video, N worker processes render its frames while one more "
                            "draws the figures")
    fly.add_argument("--json", metavar="PATH",
                     help="also write result.json to PATH (its series entry names the --out "
                          "folder's series.npz by absolute path); PATH must be absent or a regular file "
                          "(a symbolic link, FIFO or device is refused, not written through)")
    fly.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    fly.set_defaults(func=_cmd_fly)

    paper = sub.add_parser("paper", help="the paper's six flights (3 maps x 2 planners) and Tables 2-3",
                           description="Fly paper-1..3 with Bug2 and online-Bug2; write each flight's "
                                       "outputs to <out>/<map>-<planner>/, a comparison figure per map "
                                       "(<out>/<map>-comparison.png) and the paper's Tables 2 and 3 "
                                       "(<out>/table2.md/.csv, table3.md/.csv). Exit 0 only if all six "
                                       "reached the goal.")
    paper.add_argument("--out", metavar="DIR", help="output folder (default: renders/paper/)")
    _add_sensing_arguments(paper)
    _add_controller_arguments(paper)
    _add_video_arguments(paper)
    _add_jobs_argument(paper, "the six flights are flown N at a time in worker processes "
                              "(each flight's outputs as with 'fly --jobs 1')")
    paper.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    add_disturbance_arguments(paper)  # the six flights in the same disturbed world
    paper.set_defaults(func=_cmd_paper)

    lst = sub.add_parser("list", help="the built-in maps with start, goal and sensor range",
                         description="List the built-in maps (models/maps/).")
    lst.set_defaults(func=_cmd_list, no_video=True)

    from quadbug_mj.cli.campaigns import add_campaign_commands  # generate, truth, sweep
    add_campaign_commands(sub, _Parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``quadbug`` command line; returns the exit status (module doc)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(f"quadbug: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USAGE  # pragma: no mutate (--help and --version exit with 0 or None: 'or' and 'and' give 0 alike)
    configure_gl_backend(rendering=not args.no_video)  # every command sets no_video (build_parser)
    flag = _SigintFlag()
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, flag)
    _SIGINT.append(flag)
    try:
        import_mujoco()
        return args.func(args)
    except UsageError as exc:
        print(f"quadbug {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except RenderError as exc:
        print(f"quadbug {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"quadbug {args.command}: interrupted; the partial outputs of this run were removed",
              file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. 'quadbug list | head': stop quietly (Python docs' recipe)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    finally:
        _SIGINT.remove(flag)
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
