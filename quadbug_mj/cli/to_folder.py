"""One flight into an output folder: what ``quadbug fly`` and ``quadbug paper`` write.

:func:`fly_to_folder` flies a prepared mission and writes, into the folder::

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

A ``json_path`` copy of result.json names the folder's series.npz by absolute path
(no second copy of the series). :func:`format_summary` is the text the commands print.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

from quadbug_mj.cli.common import (EXIT_INCOMPLETE, EXIT_NOT_REACHED, EXIT_REACHED, atomic_write_text,
                                   interrupted, json_safe, one_line, package_version)
from quadbug_mj.errors import RenderError

__all__ = ["FlightBar", "fly_to_folder", "format_summary", "check_rendering"]


class FlightBar:
    """A tqdm bar over simulated seconds (MissionSettings' fly calls back every second)."""

    def __init__(self, label: str, max_time_s: float, enabled: bool) -> None:
        from tqdm import tqdm
        self.bar = tqdm(total=int(math.ceil(max_time_s)), desc=f"fly {label}", unit="sim s",
                        disable=not enabled, leave=False)

    def __call__(self, sim_time_s: float) -> None:
        self.bar.update(int(sim_time_s) - self.bar.n)

    def close(self) -> None:
        self.bar.close()



def fly_to_folder(mission, out_dir: Path, *, video: bool, json_path: Path | None = None,
                  progress: bool = False, label: str | None = None,
                  video_settings=None, jobs: int = 1) -> tuple[int, Any, dict[str, Any]]:  # pragma: no mutate (the outputs are the same for any jobs: tests/test_render_jobs.py)
    """Fly a prepared mission and write its outputs into ``out_dir`` (module doc).

    The folder must exist and be writable (:func:`ensure_writable_dir`).
    ``jobs`` > 1 with a video: the video's frames are rendered by ``jobs`` worker
    processes and the figures drawn by one more while they render, all started
    before the flight so that their imports overlap it (:mod:`quadbug_mj.outputs.render.parallel`).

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
            from quadbug_mj.outputs.render.parallel import FigureJob, RenderPool
            pool, figure_job = RenderPool(jobs), FigureJob()
        bar = FlightBar(label, mission.max_time_s, progress)
        try:
            result = mission.fly(progress=bar)
        finally:
            bar.close()
        if figure_job is not None:
            try:
                figure_job.draw(result, mission.map_spec, out_dir)
            except RuntimeError as exc:
                errors.append(f"figures: {one_line(exc)}")
                figure_job = None
        else:
            try:
                from quadbug_mj.outputs import plots
                t_fig = time.perf_counter()
                for key, p in plots.flight_figures(result, mission.map_spec, out_dir).items():
                    files[key] = p.name
                figures_s = time.perf_counter() - t_fig
            except Exception as exc:  # a figure that cannot be drawn must not lose the flight
                errors.append(f"figures: {one_line(exc)}")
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
                if interrupted():  # Ctrl-C also stops ffmpeg: that is the interrupt, not the encoder
                    raise KeyboardInterrupt from exc
                errors.append(f"video: {one_line(exc)}")
        if figure_job is not None:
            try:
                files = {**figure_job.result(), **files}  # the figures first, as drawn in-process
                figures_s = figure_job.seconds
            except RuntimeError as exc:
                errors.append(f"figures: {one_line(exc)}")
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
        errors.append(f"{SERIES_NAME}: {one_line(exc)}")
    wall_total = time.perf_counter() - t0
    d["outputs"] = {"folder": str(out_dir), "files": files, "complete": not errors,
                    "figures_s": figures_s, "jobs": jobs}
    d["output_errors"] = errors
    d["video"] = None if video_stats is None else video_stats.to_dict()
    d["wall_time_with_outputs_s"] = wall_total
    d["realtime_factor_with_outputs"] = result.sim_time_s / wall_total if wall_total > 0 else None
    d["quadbug_version"] = package_version()
    text = json.dumps(json_safe(d), allow_nan=False)  # pragma: no mutate (equivalent: json_safe has made every non-finite float None)
    if json_path is not None:  # the same summary; its series is the folder's series.npz
        copy = dict(d, series=None if d["series"] is None else
                    dict(d["series"], file=os.path.abspath(out_dir / SERIES_NAME)))
        copy_text = json.dumps(json_safe(copy), allow_nan=False)
    try:
        atomic_write_text(out_dir / "result.json", text)
        files["json"] = "result.json"
        if json_path is not None:
            atomic_write_text(json_path, copy_text)
    except OSError as exc:
        errors.append(f"result.json: {one_line(exc)}")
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



def check_rendering() -> None:
    from quadbug_mj.outputs.render import check_rendering
    check_rendering()



