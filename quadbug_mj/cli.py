"""The ``quadbug`` command: fly a map, fly the paper's six flights, list the maps.

``quadbug fly MAP`` validates everything (map, start, goal, numbers, the output
folder, OpenGL when a video is wanted) *before* it flies or writes anything, then
flies, and writes into the output folder::

    video.mp4     chase view | top view, 30 fps (not with --no-video)
    path.png      top view: obstacles, reference, flown path, hit/leave points
    xyz.png       reference and flown x, y, z over time
    angles.png    roll, pitch, yaw over time
    result.json   FlightResult.to_dict(series=True) + outputs, video timing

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
:func:`quadbug_mj.gl_backend.configure_gl_backend` has chosen MuJoCo's OpenGL
backend (MuJoCo reads ``MUJOCO_GL`` once, at import).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from .errors import MapError, RenderError
from .gl_backend import configure_gl_backend, import_mujoco
from .mesh_args import add_mesh_arguments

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
                   help="range of the 32 infrared sensors beyond the vehicle [m] (default: the "
                        "map's 'sensor_range' numeric, else the vehicle model's ir_range, 0.4 as in "
                        "the paper)")
    p.add_argument("--sensors", choices=("cones", "rays"), default="cones",
                   help="cones: each infrared sensor is a cone of rays (models/quadrotor.xml: "
                        "half-angle, rays per cone) reporting its nearest hit, so thin poles are "
                        "seen; rays: the paper's single ray per sensor (default: %(default)s)")
    p.add_argument("--standoff", choices=("adaptive", "fixed"), default="adaptive",
                   help="adaptive: where the standoff does not fit (doorways, goals near walls) "
                        "fly at the minimum standoff R + c_min at half speed, so 'unreachable' "
                        "holds for the real vehicle; fixed: the paper's one standoff "
                        "(default: %(default)s)")
    p.add_argument("--speed", type=float, metavar="MPS", dest="speed_mps",
                   help="flight speed [m/s] (default: sensor range / prediction horizon time, "
                        "the paper's look-ahead)")
    p.add_argument("--follow", choices=("left", "right"), default=None,
                   help="which way to turn at an obstacle (default: the map's 'follow' "
                        "choice, else left)")
    p.add_argument("--seconds", type=float, metavar="S", dest="max_time_s",
                   help="simulated time limit [s] (default: generous, from the map's size)")
    add_mesh_arguments(p)  # --mesh FILE [--mesh-pos X Y Z] [--mesh-scale S] [--mesh-yaw DEG]


def mission_settings_from_args(args: argparse.Namespace, *, record_prediction: bool):
    """:class:`~quadbug_mj.mission.MissionSettings` of the parsed options (ValueError if bad)."""
    from .mission import MissionSettings

    return MissionSettings(
        planner=args.planner,
        start_xyz=None if args.start is None else tuple(args.start),
        goal_xyz=None if args.goal is None else tuple(args.goal),
        sensor_range_m=args.sensor_range_m,
        speed_mps=args.speed_mps,
        follow=args.follow,
        max_time_s=args.max_time_s,
        record_prediction=record_prediction,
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
    from .meshes import mesh_obstacles_from_args
    from .mission import prepare_mission

    try:
        settings = mission_settings_from_args(args, record_prediction=record_prediction)
        meshes = mesh_obstacles_from_args(args)  # MeshError (a ValueError) names file and fix
        return prepare_mission(args.map, settings, edit_spec=edit_spec_from_args(args), meshes=meshes)
    except (MapError, ValueError) as exc:
        raise UsageError(_one_line(exc)) from exc


def _video_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT (e.g. 640x480), got {text!r}") from None
    if w < 32 or h < 32 or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"video size {text!r}: both numbers even and >= 32")
    return w, h


def _add_video_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-video", action="store_true",
                   help="skip the video (no OpenGL needed; figures and result.json are still written)")
    p.add_argument("--video-size", type=_video_size, default=(640, 480), metavar="WxH",
                   help="size of the whole video frame, chase and top view side by side "
                        "(default: 640x480; both even)")
    p.add_argument("--fps", type=float, default=30.0, help="video frames per second (default: 30)")


def _video_settings(args, progress: bool):
    from .render import VideoSettings
    try:
        return VideoSettings(width=args.video_size[0], height=args.video_size[1], fps=args.fps,
                             progress=progress)
    except ValueError as exc:
        raise UsageError(_one_line(exc)) from exc


# -- output folders ---------------------------------------------------------------
def ensure_writable_dir(path: Path) -> None:
    """Create ``path`` (and parents) and test-write a file in it; UsageError naming
    the folder if that fails (folders created by the attempt are removed)."""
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
        raise UsageError(f"output folder {path} is not writable ({reason}); "
                         "choose another with --out") from exc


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
                  video_settings=None) -> tuple[int, Any, dict[str, Any]]:
    """Fly a prepared mission and write its outputs into ``out_dir`` (module doc).

    The folder must exist and be writable (:func:`ensure_writable_dir`).

    Returns:
        (exit status, FlightResult, the dictionary written to result.json).
    """
    from . import plots
    from .flight import Outcome

    label = label or f"{mission.map_spec.name}-{mission.settings.planner}"
    t0 = time.perf_counter()
    bar = _FlightBar(label, mission.max_time_s, progress)
    try:
        result = mission.fly(progress=bar)
    finally:
        bar.close()
    files: dict[str, str] = {}
    errors: list[str] = []
    try:
        for key, p in plots.flight_figures(result, mission.map_spec, out_dir).items():
            files[key] = p.name
    except Exception as exc:  # a figure that cannot be drawn must not lose the flight
        errors.append(f"figures: {_one_line(exc)}")
    video_stats = None
    if video:
        from .render import VideoSettings, render_video

        vs = video_settings or VideoSettings(progress=progress)
        try:
            video_stats = render_video(result, mission.world, out_dir / "video.mp4", vs)
            files["video"] = "video.mp4"
        except (RenderError, ValueError) as exc:
            errors.append(f"video: {_one_line(exc)}")
    wall_total = time.perf_counter() - t0
    d = result.to_dict(series=True)
    d["outputs"] = {"folder": str(out_dir), "files": files, "complete": not errors}
    d["output_errors"] = errors
    d["video"] = None if video_stats is None else video_stats.to_dict()
    d["wall_time_with_outputs_s"] = wall_total
    d["realtime_factor_with_outputs"] = result.sim_time_s / wall_total if wall_total > 0 else None
    d["quadbug_version"] = _version()
    text = json.dumps(_json_safe(d), allow_nan=False)
    try:
        _atomic_write_text(out_dir / "result.json", text)
        files["json"] = "result.json"
        if json_path is not None:
            _atomic_write_text(json_path, text)
    except OSError as exc:
        errors.append(f"result.json: {_one_line(exc)}")
    if errors:
        code = EXIT_INCOMPLETE
    else:
        code = EXIT_REACHED if result.outcome is Outcome.REACHED else EXIT_NOT_REACHED
    return code, result, d


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("quadbug_mj")
    except Exception:  # not installed: the package's own attribute
        from . import __version__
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
    from .render import check_rendering
    check_rendering()


# -- commands ---------------------------------------------------------------------
def _cmd_fly(args) -> int:
    video = not args.no_video
    mission = mission_from_args(args, record_prediction=video)
    vs = _video_settings(args, _show_progress(args)) if video else None
    if video:
        _check_rendering()  # RenderError: before anything is written
    name = f"{mission.map_spec.name}-{mission.settings.planner}"
    out_dir = Path(args.out) if args.out else DEFAULT_RENDERS / name
    json_path = Path(args.json) if args.json else None
    ensure_writable_dir(out_dir)
    if json_path is not None:
        ensure_writable_dir(json_path.parent if str(json_path.parent) else Path("."))
        if json_path.is_dir():
            raise UsageError(f"--json {json_path} is a folder; give a file name")
    code, _, d = fly_to_folder(mission, out_dir, video=video, json_path=json_path,
                               progress=_show_progress(args), label=name, video_settings=vs)
    print(format_summary(d, out_dir))
    return code


def _cmd_paper(args) -> int:
    from . import plots, tables

    video = not args.no_video
    root = Path(args.out) if args.out else DEFAULT_RENDERS / "paper"
    missions = {}
    for m in PAPER_MAPS:  # validate all six before flying any
        for planner in PAPER_PLANNERS:
            ns = argparse.Namespace(map=m, planner=planner, start=None, goal=None,
                                    sensor_range_m=None, speed_mps=None, follow=None,
                                    max_time_s=None)
            missions[(m, planner)] = mission_from_args(ns, record_prediction=video)
    show = _show_progress(args)
    vs = _video_settings(args, show) if video else None
    if video:
        _check_rendering()
    ensure_writable_dir(root)
    codes, results, dicts = {}, {}, []
    for (m, planner), mission in missions.items():
        out_dir = root / f"{m}-{planner}"
        ensure_writable_dir(out_dir)
        code, result, d = fly_to_folder(mission, out_dir, video=video, progress=show,
                                        label=f"{m}-{planner}", video_settings=vs)
        print(format_summary(d, out_dir))
        codes[(m, planner)] = code
        results[(m, planner)] = (result, mission.map_spec)
        dicts.append(d)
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
    if incomplete or any(c == EXIT_INCOMPLETE for c in codes.values()):
        return EXIT_INCOMPLETE
    return EXIT_REACHED if all(c == EXIT_REACHED for c in codes.values()) else EXIT_NOT_REACHED


def _cmd_list(args) -> int:
    from .maps import builtin_maps, load_map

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
simulated in about a second; its video takes ten to twenty seconds more.
"""

_EPILOG = """\
examples:
  quadbug list                                  the built-in maps
  quadbug fly paper-2                           Bug2 on scenario 2, video + figures in renders/paper-2-bug2/
  quadbug fly paper-2 --planner online-bug2 --no-video
  quadbug fly my_map.xml --start 1 1 5 --goal 9 9 5 --sensor-range 0.4
  quadbug paper --no-video                      all six flights of the paper and Tables 2-3

exit status: 0 reached (and every output written), 1 the flight ended otherwise,
2 bad arguments / unusable map / unwritable folder / no OpenGL (nothing written),
3 an output is incomplete (e.g. the video encoder failed).
"""

_FLY_EPILOG = """\
outputs (in --out, default renders/<map>-<planner>/):
  video.mp4    chase view | top view at 30 fps, with the m-line (yellow), path (blue),
               hit (red) / leave (cyan) points, IR beams (red: hit, green: free) and the
               controller's predicted horizon (magenta); not with --no-video
  path.png     top view (paper Fig. 8)    xyz.png  reference vs flown x, y, z (Fig. 9)
  angles.png   roll, pitch, yaw (Fig. 10) result.json  everything, time series included

A map of your own: an MJCF file with static geoms in its worldbody; give
--start X Y Z --goal X Y Z, or put <custom><numeric name="start" data="x y z"/>
<numeric name="goal" data="x y z"/></custom> in it. The sensor range is the
vehicle's (0.4 m, models/quadrotor.xml) unless the map has a 'sensor_range'
numeric or --sensor-range is given; see scenarios/README.md.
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
    fly.add_argument("--out", metavar="DIR", help="output folder (default: renders/<map>-<planner>/)")
    _add_video_arguments(fly)
    fly.add_argument("--json", metavar="PATH", help="also write result.json to PATH")
    fly.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    fly.set_defaults(func=_cmd_fly)

    paper = sub.add_parser("paper", help="the paper's six flights (3 maps x 2 planners) and Tables 2-3",
                           description="Fly paper-1..3 with Bug2 and online-Bug2; write each flight's "
                                       "outputs to <out>/<map>-<planner>/, a comparison figure per map "
                                       "(<out>/<map>-comparison.png) and the paper's Tables 2 and 3 "
                                       "(<out>/table2.md/.csv, table3.md/.csv). Exit 0 only if all six "
                                       "reached the goal.")
    paper.add_argument("--out", metavar="DIR", help="output folder (default: renders/paper/)")
    _add_video_arguments(paper)
    paper.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    paper.set_defaults(func=_cmd_paper)

    lst = sub.add_parser("list", help="the built-in maps with start, goal and sensor range",
                         description="List the built-in maps (models/maps/).")
    lst.set_defaults(func=_cmd_list, no_video=True)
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
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USAGE
    configure_gl_backend(rendering=not getattr(args, "no_video", True))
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
        print(f"quadbug {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. 'quadbug list | head': stop quietly (Python docs' recipe)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
