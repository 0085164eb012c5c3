#!/usr/bin/env python3
"""The whole ``quadbug fly paper-2`` with video and figures: wall time and
real-time factor at --jobs 1 on one core and --jobs 2 on two.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_command.py [--map paper-2] [--repeat 3]

Each run is a fresh ``python -m quadbug_mj fly MAP -q --out TMP`` (imports,
numba cache load, mission, flight, figures, video, result.json: what a user
waits for), pinned with ``taskset -c 0`` (--jobs 1) or ``taskset -c 0,1``
(--jobs 2). Printed per configuration (best and median of --repeat):

* the command's wall time and RTF = simulated time / wall time (targets: >= 3
  on one core, >= 5 on two);
* the CPU seconds the command and all its children used (Python, render
  workers, the figure process, ffmpeg): on a shared machine this is the
  load-independent figure, wall time is not;
* the split from result.json: flight, figures, video (render = time the encoder
  waited for frames, encode = time handing them to ffmpeg and letting it finish;
  with --jobs 2 also the workers' own start-up and rendering times), and the
  rest (start-up, imports, mission, writing).

The machine's load (``os.getloadavg``) is printed before and after: other
processes on the same cores inflate every wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

CONFIGS = [("--jobs 1, one core", "0", 1), ("--jobs 2, two cores", "0,1", 2)]


def run_once(map_name: str, cores: str, jobs: int, extra: list[str]) -> dict:
    out = Path(tempfile.mkdtemp(prefix="bench-command-"))
    env = dict(os.environ, PYTHONPATH=str(REPO), OPENBLAS_NUM_THREADS="1")
    env.setdefault("MUJOCO_GL", "egl")
    cmd = ["taskset", "-c", cores, sys.executable, "-m", "quadbug_mj", "fly", map_name, "-q",
           "--jobs", str(jobs), "--out", str(out / "o"), *extra]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    d = json.loads((out / "o" / "result.json").read_text())
    shutil.rmtree(out, ignore_errors=True)
    v = d.get("video") or {}
    workers = v.get("workers") or []
    return {"wall_s": wall, "cpu_s": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
            "sim_s": d["sim_time_s"], "flight_s": d["wall_time_s"],
            "figures_s": d["outputs"].get("figures_s") or float("nan"),
            "render_s": v.get("render_s", float("nan")), "encode_s": v.get("encode_s", float("nan")),
            "video_s": v.get("wall_s", float("nan")), "frames": v.get("frames", 0),
            "worker_start_s": max((w["start_s"] for w in workers), default=float("nan")),
            "worker_render_s": max((w["setup_s"] + w["render_s"] for w in workers), default=float("nan")),
            "in_fly_to_folder_s": d["wall_time_with_outputs_s"]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--map", default="paper-2")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--video-size", default="640x480")
    args = p.parse_args()
    if shutil.which("taskset") is None:
        raise SystemExit("taskset (util-linux) is needed to pin the runs to cores")
    ncores = len(os.sched_getaffinity(0))
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {ncores} cores")
    run_once(args.map, "0", 1, ["--no-video", "--seconds", "1"])  # warm the numba cache and the file cache
    for label, cores, jobs in CONFIGS:
        if jobs > ncores:
            print(f"{label}: skipped ({ncores} core(s) here)")
            continue
        runs = [run_once(args.map, cores, jobs, ["--video-size", args.video_size]) for _ in range(args.repeat)]
        best = min(runs, key=lambda r: r["wall_s"])
        med = statistics.median(r["wall_s"] for r in runs)
        sim = best["sim_s"]
        print(f"{args.map}, {label}: {sim:.2f} s simulated, {best['frames']} frames {args.video_size}")
        print(f"  whole command  best {best['wall_s']:6.2f} s (RTF {sim / best['wall_s']:5.2f})   "
              f"median {med:6.2f} s (RTF {sim / med:5.2f})   CPU {best['cpu_s']:6.2f} s "
              f"(RTF if alone on {jobs} core(s): {sim / max(best['cpu_s'] / jobs, 1e-9):5.2f})")
        rest = best["wall_s"] - best["in_fly_to_folder_s"]
        print(f"  split (best run): flight {best['flight_s']:5.2f} s, figures {best['figures_s']:5.2f} s"
              f"{' (in their own process)' if jobs > 1 else ''}, video {best['video_s']:5.2f} s "
              f"(encoder waited {best['render_s']:5.2f} s for frames, encode {best['encode_s']:5.2f} s), "
              f"start-up/imports/mission {rest:5.2f} s")
        if jobs > 1:
            print(f"  workers: start-up (spawn, imports; during the flight) {best['worker_start_s']:5.2f} s, "
                  f"rendering {best['worker_render_s']:5.2f} s")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
