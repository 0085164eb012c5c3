"""Cost of the infrared ring per control period: the paper's 32 single rays
against the 32 cones of 9 rays (issue 8).

Prints, per control period, the time MuJoCo takes to cast the ring's rays
(``mj_sensorPos`` in the period's last physics step, the only one that
computes sensors) and the time ``read_scan`` takes to fold them into the
planner's scan, on scenario 2 at its start and next to a wall.

    OPENBLAS_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_sensing.py
"""

from __future__ import annotations

import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import mujoco  # noqa: E402

from quadbug_mj.sim.sensing import rays_needed, read_scan  # noqa: E402
from quadbug_mj.sim.world import build_world  # noqa: E402


def per_call_us(f, n: int = 3000, repeats: int = 5) -> float:
    best = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(n):
            f()
        best.append((time.perf_counter() - t) / n * 1e6)
    return min(best)


def main() -> None:
    # "near a wall": 0.22 m from a wall of paper-2 (tests/test_composition.py's pose)
    for place, start in (("open", (1.0, 1.0, 5.0)), ("near a wall", (3.0, 4.2, 5.0))):
        for cones in (False, True):
            world = build_world("paper-2", start_xyz=start, sensor_cones=cones)
            m, d = world.model, world.data
            mujoco.mj_forward(m, d)
            cast = per_call_us(lambda: mujoco.mj_sensorPos(m, d))
            fold = per_call_us(lambda: read_scan(world))
            rays = world.ir_ring.ray_count
            hits = int(read_scan(world).hit.sum())
            label = "cones" if cones else "rays "
            gate = per_call_us(lambda: rays_needed(world))
            print(f"{place:12s} {label}: {rays:3d} rays, {hits:2d} sensors hit: cast {cast:5.1f} us, "
                  f"read_scan {fold:4.1f} us, gate {gate:3.1f} us; per control period {cast + fold + gate:5.1f} us "
                  "(cast only where the gate lets it)")


if __name__ == "__main__":
    main()
