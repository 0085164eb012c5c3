#!/usr/bin/env python3
"""Video speed: frames per second of rendering and of encoding at 640 x 480, and
the real-time factor of a paper-2 flight with video on.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_video.py [--map paper-2] [--planner bug2]

Measured, for one flight (record_prediction on, as ``quadbug fly`` does):

* render: ``FlightRenderer.frame`` for every video frame (scene update, overlays,
  both views, pixel read-back), no encoder running;
* encode: the same frames, pre-rendered, handed to ffmpeg (x264, preset
  veryfast, crf 23) until it has finished the file;
* with video: what ``quadbug fly`` does: flight, then render and encode
  streamed together (ffmpeg runs in its own process, beside the renderer).

RTF with video = simulated time / (flight wall time + render + encode). The
target is at least 3. Wall times on a shared machine vary; the CPU time of
this process (the renderer's Mesa threads included, ffmpeg not) is printed
too. Best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from quadbug_mj.outputs.gl_backend import configure_gl_backend  # noqa: E402

configure_gl_backend()

import numpy as np  # noqa: E402

from quadbug_mj.mission.assembly import MissionSettings, prepare_mission  # noqa: E402
from quadbug_mj.outputs.render import (FlightRenderer, VideoSettings, frame_indices, render_video,  # noqa: E402
                               write_video)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--map", default="paper-2")
    p.add_argument("--planner", default="bug2")
    p.add_argument("--repeat", type=int, default=2)
    args = p.parse_args()
    if os.environ.get("OPENBLAS_NUM_THREADS") != "1":
        print("note: set OPENBLAS_NUM_THREADS=1 (field notes)")
    settings = VideoSettings(progress=False)

    best = {}
    for rep in range(args.repeat):
        mission = prepare_mission(args.map, MissionSettings(planner=args.planner, record_prediction=True))
        t0 = time.perf_counter()
        result = mission.fly()
        t_fly = time.perf_counter() - t0
        idx = frame_indices(len(result.times_s), result.sample_time_s, settings.fps)
        with FlightRenderer(result, mission.world, settings) as fr:
            fr.frame(0)  # first frame: GL warm-up
            frames = np.empty((len(idx), fr.height, fr.width, 3), np.uint8)
            c0, t0 = time.process_time(), time.perf_counter()
            for i, k in enumerate(idx):
                fr.frame(int(k), out=frames[i])
            t_render, c_render = time.perf_counter() - t0, time.process_time() - c0
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            write_video(iter(frames), Path(d) / "e.mp4", fps=settings.fps, shape=frames.shape[1:3],
                        count=len(frames))
            t_encode = time.perf_counter() - t0
            mission = prepare_mission(args.map, MissionSettings(planner=args.planner, record_prediction=True))
            t0 = time.perf_counter()
            result = mission.fly()
            stats = render_video(result, mission.world, Path(d) / "v.mp4", settings)
            t_total = time.perf_counter() - t0
        run = {"frames": len(idx), "sim_s": result.sim_time_s, "fly_s": t_fly, "render_s": t_render,
               "render_cpu_s": c_render, "encode_s": t_encode, "total_s": t_total,
               "stream_render_s": stats.render_s, "stream_encode_s": stats.encode_s}
        for k, v in run.items():
            best[k] = v if k in ("frames", "sim_s") else min(best.get(k, v), v)
    n = best["frames"]
    print(f"{args.map} / {args.planner}: {best['sim_s']:.2f} s simulated, {n} frames at "
          f"{settings.width}x{settings.height}, {settings.fps:g} fps (best of {args.repeat})")
    print(f"  flight alone         {best['fly_s']:7.2f} s   RTF {best['sim_s'] / best['fly_s']:6.1f}")
    print(f"  render only          {best['render_s']:7.2f} s   {n / best['render_s']:6.1f} frames/s "
          f"({1e3 * best['render_s'] / n:.1f} ms a frame; CPU {1e3 * best['render_cpu_s'] / n:.1f} ms)")
    print(f"  encode only          {best['encode_s']:7.2f} s   {n / best['encode_s']:6.1f} frames/s "
          f"({1e3 * best['encode_s'] / n:.1f} ms a frame)")
    print(f"  flight + video       {best['total_s']:7.2f} s   {n / (best['total_s'] - best['fly_s']):6.1f} "
          f"frames/s render+encode streamed; RTF with video {best['sim_s'] / best['total_s']:.2f} "
          f"(target >= 3)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
