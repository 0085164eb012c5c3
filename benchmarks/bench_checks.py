"""What the pre-flight checks of issue 12 add to a paper-2 flight.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_checks.py``

Times, median of 20 repeats (after one warm-up), on paper-2 with its own
start and goal:

* ``prepare_mission`` as a whole (load, validate, compose, compile);
* the parts issue 12 added to it: the map's physics options replaced
  (``enforce_project_physics``, done twice: map load and composition), the
  reserved-name scan, the 3-D endpoint clearance on the map (probe sphere,
  ``mj_geomDistance``) and on the composed world (a model copy);
* the output folder: create, check the output names, take and release the lock;
* with video, the framebuffer query behind the ``--video-size`` check (one
  16 x 16 OpenGL context).

The sum of the added parts is the figure the issue bounds (<= 0.2 s).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402

from quadbug_mj.maps import loading as maps  # noqa: E402
from quadbug_mj.mission.assembly import prepare_mission  # noqa: E402
from quadbug_mj.outputs.files import OutputFolder  # noqa: E402
from quadbug_mj.maps.physics import enforce_project_physics, reserved_names_used  # noqa: E402

REPEATS = 20


def median_s(fn) -> float:
    fn()
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    path = maps.builtin_maps()["paper-2"]
    mission = prepare_mission("paper-2")
    start, goal = tuple(mission.start_xyz), tuple(mission.goal_xyz)

    def physics():
        spec = mujoco.MjSpec.from_file(str(path))
        enforce_project_physics(spec, path)

    def parse_only():
        mujoco.MjSpec.from_file(str(path))

    spec = mujoco.MjSpec.from_file(str(path))
    _, model, _ = maps.compile_map_spec(path, probe=True)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)

    spec_map = maps.load_map(path)

    def map_clearance():  # the one judge of the endpoints, 3-D (maps.loading.judge_endpoints)
        maps.judge_endpoints(model, data, spec_map, [("start", start), ("goal", goal)],
                             maps.DEFAULT_VEHICLE_RADIUS_M)

    tmp = Path(tempfile.mkdtemp(prefix="bench-checks-"))

    def folder():
        f = OutputFolder(tmp / "out")
        (tmp / "out").mkdir(exist_ok=True)
        f.check_files()
        f.lock()
        f.release()

    t_prepare = median_s(lambda: prepare_mission("paper-2"))
    t_physics = 2 * max(median_s(physics) - median_s(parse_only), 0.0)
    t_names = median_s(lambda: reserved_names_used(spec))
    t_map = median_s(map_clearance)
    t_folder = median_s(folder)
    added = t_physics + t_names + t_map + t_folder
    try:  # the framebuffer query of --video-size (flights with video only)
        from quadbug_mj.cli.args import max_framebuffer_px
        t_gl = median_s(max_framebuffer_px)
        gl_line = f"video size vs framebuffer (video flights):    {1e3 * t_gl:8.2f} ms"
        added += t_gl
    except Exception as exc:  # no OpenGL here: flights without video do not pay it
        gl_line = f"video size vs framebuffer: not measured ({type(exc).__name__}: no OpenGL)"
    print(f"prepare_mission('paper-2'), whole:            {1e3 * t_prepare:8.2f} ms")
    print(f"  physics options replaced (x2):              {1e3 * t_physics:8.3f} ms")
    print(f"  reserved names:                             {1e3 * t_names:8.3f} ms")
    print(f"  endpoints judged (3-D, once):                {1e3 * t_map:8.3f} ms")
    print(f"output folder: create, check, lock, release:  {1e3 * t_folder:8.3f} ms")
    print(gl_line)
    print(f"added by the pre-flight checks, total:         {1e3 * added:8.2f} ms (target <= 200 ms)")


if __name__ == "__main__":
    main()
