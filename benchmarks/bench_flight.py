"""Speed of the flight core and of a whole mission (issues 2 and 3).

Prints, on one core with OPENBLAS_NUM_THREADS=1:
* the controller's time per control step (median, p99) over a 20 s flight;
* the closed-loop real-time factor of that 20 s flight without video
  (sense-free: the vehicle alone, a line and a turn);
* the real-time factor of the paper's scenario 2 with each planner, and where
  a control period's time goes (sensing, planner, controller, physics).
Targets: median <= 0.2 ms a step, real-time factor >= 100 (issue 2 and 3).
The project's machines switch between a fast and a slow state (the same step
takes up to 1.7x longer in the slow one); the best of the repeats shows the fast
state, the median what a run usually gets.

    OPENBLAS_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_flight.py
"""

from __future__ import annotations

import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from quadbug_mj import references  # noqa: E402
from quadbug_mj.control import PfcSettings, PredictiveFunctionalController  # noqa: E402
from quadbug_mj.dynamics import QuadrotorModel  # noqa: E402
from quadbug_mj.flight import FlightSettings, fly  # noqa: E402
from quadbug_mj import mission as mission_module  # noqa: E402
from quadbug_mj.mission import MissionSettings, prepare_mission  # noqa: E402
from quadbug_mj.plant import Plant  # noqa: E402


def core_flight():
    plant = Plant.from_vehicle()
    ctl = PredictiveFunctionalController(QuadrotorModel(plant.params), PfcSettings())

    def path(t):  # 10 s east at 1 m/s, then a 2 m radius turn
        out = np.zeros((len(t), 4))
        out[:, 2] = 5.0
        a = t < 10
        out[a, 0] = t[a]
        th = (t[~a] - 10) / 2.0
        out[~a, 0] = 10 + 2 * np.sin(th)
        out[~a, 1] = 2 - 2 * np.cos(th)
        return out

    return fly(plant, ctl, references.TimedReference(path, name="line+turn"),
               FlightSettings(max_time_s=20.0))


def main(repeats: int = 5) -> None:
    core_flight()  # load the compiled kernels (numba cache) before timing
    runs = [core_flight() for _ in range(repeats)]
    ctl_ms = np.concatenate([r.controller_time_s for r in runs]) * 1e3
    rtf = [r.realtime_factor for r in runs]
    print(f"controller step: median {np.median(ctl_ms):.3f} ms, p99 {np.percentile(ctl_ms, 99):.3f} ms "
          f"({len(ctl_ms)} steps; target median <= 0.2 ms)")
    print(f"20 s flight without video: real-time factor median {statistics.median(rtf):.0f} "
          f"(min {min(rtf):.0f}, max {max(rtf):.0f}; target >= 100)")
    for planner, paper_style in (("bug2", False), ("online-bug2", False), ("bug2", True), ("online-bug2", True)):
        vals, parts = [], None
        # paper_style: the paper's 32 single rays and fixed standoff (issue 8's defaults off)
        extra = dict(sensor_cones=False, adaptive_standoff=False) if paper_style else {}
        for _ in range(repeats):
            mission = prepare_mission("paper-2", MissionSettings(planner=planner, **extra))
            timers = _time_parts(mission)
            r = mission.fly()
            vals.append(r.realtime_factor)
            n = len(r.times_s)
            if parts is None or r.realtime_factor == max(vals):
                parts = {k: v / n * 1e6 for k, v in timers.items()}
                period_us = r.wall_time_s / n * 1e6
        tag = " (paper-style: single rays, fixed standoff)" if paper_style else ""
        print(f"paper-2 {planner}{tag}: real-time factor median {statistics.median(vals):.0f}, best {max(vals):.0f} "
              f"(sim {r.sim_time_s:.1f} s, outcome {r.outcome.value}; target >= 100)")
        other = period_us - sum(parts.values())
        print("  a control period in the best run: " + ", ".join(f"{k} {v:.0f} us" for k, v in parts.items())
              + f", flight loop and records {other:.0f} us; total {period_us:.0f} us")


_READ_SCAN = mission_module.read_scan


def _time_parts(mission):
    """Wrap the parts of a mission's control period with timers (adds ~1 us each)."""
    timers = {"sensing": 0.0, "planner": 0.0, "controller": 0.0, "physics": 0.0}

    def timed(f, key):
        def g(*a, **k):
            t = time.perf_counter()
            out = f(*a, **k)
            timers[key] += time.perf_counter() - t
            return out
        return g

    mission_module.read_scan = timed(_READ_SCAN, "sensing")  # looked up at every call
    mission.planner.step = timed(mission.planner.step, "planner")
    mission.controller.step = timed(mission.controller.step, "controller")
    mission.plant.step_period = timed(mission.plant.step_period, "physics")
    return timers


if __name__ == "__main__":
    main()
