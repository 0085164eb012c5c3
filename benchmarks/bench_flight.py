"""Speed of the flight core and of a whole mission (issues 2 and 3).

Prints, on one core with OPENBLAS_NUM_THREADS=1:
* the controller's time per control step (median, p99) over a 20 s flight;
* the closed-loop real-time factor of that 20 s flight without video
  (sense-free: the vehicle alone, a line and a turn);
* the real-time factor of the paper's scenario 2 with each planner, and where
  a control period's time goes (sensing, planner, controller, physics), and
  within it the compiled arithmetic no rewrite of the Python around it removes
  (the controller's kernel, MuJoCo's mj_step): the real-time factor that would
  remain if everything else cost nothing (issue 13's floor).
Targets: median <= 0.2 ms a step, real-time factor >= 100 (issue 2 and 3);
with the constrained controller (issue 11, the default): median <= 0.2 ms and
p99 <= 1 ms a step with constraints active (the core flight at a 10 deg tilt
limit, which binds in every turn), scenario 2 real-time factor >= 50.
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

from quadbug_mj.mission import references  # noqa: E402
from quadbug_mj.control import ConstrainedController, ConstraintSettings  # noqa: E402
from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController  # noqa: E402
from quadbug_mj.sim.dynamics import QuadrotorModel  # noqa: E402
from quadbug_mj.mission.flight import FlightSettings, fly  # noqa: E402
from quadbug_mj.mission import reference as mission_module  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission  # noqa: E402
from quadbug_mj.sim.plant import Plant  # noqa: E402
from quadbug_mj.control import _kernels
from quadbug_mj.sim import plant as plant_module  # noqa: E402
from quadbug_mj.control.constrained import controller as constrained_controller  # noqa: E402
import mujoco  # noqa: E402


def core_flight(controller: str = "pfc", max_tilt_deg: float = 10.0):
    plant = Plant.from_vehicle()
    model = QuadrotorModel(plant.params)
    ctl = (PredictiveFunctionalController(model, PfcSettings()) if controller == "pfc" else
           ConstrainedController(model, PfcSettings(), ConstraintSettings(max_tilt_deg=max_tilt_deg)))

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
    core_flight("constrained")
    runs = [core_flight("constrained") for _ in range(repeats)]
    pfc_ms = np.concatenate([r.controller_time_s for r in [core_flight() for _ in range(2)]]) * 1e3
    print(f"  (the PFC on the same flight now: median {np.median(pfc_ms):.3f} ms, p99 "
          f"{np.percentile(pfc_ms, 99):.3f} ms: a p99 far above the median is the machine's load)")
    ctl_ms = np.concatenate([r.controller_time_s for r in runs]) * 1e3
    act = runs[0].extra["constraint_active_steps"]
    print(f"constrained controller step, 10 deg tilt limit ({act} of {runs[0].extra['steps']} steps with an "
          f"active constraint): median {np.median(ctl_ms):.3f} ms, p99 {np.percentile(ctl_ms, 99):.3f} ms "
          f"(targets 0.2 / 1 ms); peak tilt {max(r.max_tilt_deg for r in runs):.1f} deg")
    # the paper's method (its PFC, single rays, fixed standoff), then this round's defaults
    # one at a time: cones and adaptive standoff with the PFC, then the constrained controller
    for planner, controller, paper_style in (
            ("bug2", "pfc", True), ("online-bug2", "pfc", True), ("bug2", "pfc", False),
            ("online-bug2", "pfc", False), ("bug2", "constrained", False), ("online-bug2", "constrained", False)):
        vals, parts, cpu_rtf = [], None, []
        extra = dict(sensor_cones=False, adaptive_standoff=False) if paper_style else {}
        for _ in range(repeats):
            mission = prepare_mission("paper-2", MissionSettings(planner=planner, controller=controller, **extra))
            timers = _time_parts(mission)
            r = mission.fly()
            _untime()
            cpu = r.cpu_time_s  # the flight's clocked span, on its thread's CPU time
            cpu_rtf.append(r.sim_time_s / cpu)
            vals.append(r.realtime_factor)
            n = len(r.times_s)
            if parts is None or cpu_rtf[-1] == max(cpu_rtf):
                parts = {k: v / n * 1e6 for k, v in timers.items()}
                period_us = cpu / n * 1e6
        target = 100 if controller == "pfc" else 50
        tag = " (paper-style: single rays, fixed standoff)" if paper_style else " (cones, adaptive standoff)"
        print(f"paper-2 {planner} {controller}{tag}: real-time factor median {statistics.median(vals):.0f}, "
              f"best {max(vals):.0f} (sim {r.sim_time_s:.1f} s, outcome {r.outcome.value}; target >= {target}); "
              f"on the flight's CPU time (what it gets when not preempted): median "
              f"{statistics.median(cpu_rtf):.0f}, best {max(cpu_rtf):.0f}")
        inner = {k.strip(): v for k, v in parts.items() if k.startswith(" ") and v > 0}
        stages = {k: v for k, v in parts.items() if not k.startswith(" ")}
        other = period_us - sum(stages.values())
        print("  a control period in the best run (thread CPU time; the setup before the clock excluded): " + ", ".join(f"{k} {v:.0f} us" for k, v in stages.items())
              + f", flight loop and records {other:.0f} us; total {period_us:.0f} us")
        floor = sum(inner.values())
        print("  of which compiled arithmetic: " + ", ".join(f"{k} {v:.0f} us" for k, v in inner.items())
              + f"; if all else cost nothing the period would be {floor:.0f} us, a real-time factor of "
              f"{20000.0 / floor:.0f}")


_READ_SCAN = mission_module.read_scan
_PFC_KERNEL = _kernels.pfc_kernel
_ASSEMBLE_QP = constrained_controller.assemble_qp


def _time_parts(mission):
    """Wrap the parts of a mission's control period with timers (adds ~1 us each)."""
    timers = {"sensing": 0.0, "planner": 0.0, "controller": 0.0, "physics": 0.0,
              "  PFC kernel": 0.0, "  QP assembly kernel": 0.0, "  mj_step": 0.0}

    def timed(f, key):  # thread CPU time: what the stage costs, not what the machine's load adds
        def g(*a, **k):
            t = time.thread_time()
            out = f(*a, **k)
            timers[key] += time.thread_time() - t
            return out
        return g

    mission_module.read_scan = timed(_READ_SCAN, "sensing")  # looked up at every call
    mission.planner.step = timed(mission.planner.step, "planner")
    mission.controller.step = timed(mission.controller.step, "controller")
    mission.plant.step_period = timed(mission.plant.step_period, "physics")
    # inside those: the compiled arithmetic the stages cannot go below (the
    # controller's kernel, MuJoCo's mj_step), looked up by module at every call
    _kernels.pfc_kernel = timed(_PFC_KERNEL, "  PFC kernel")
    constrained_controller.assemble_qp = timed(_ASSEMBLE_QP, "  QP assembly kernel")
    plant_module.mujoco = _TimedMujoco(timed(mujoco.mj_step, "  mj_step"))
    return timers


class _TimedMujoco:
    """plant.py's ``mujoco`` with a timed mj_step (every other name passed through)."""

    def __init__(self, mj_step):
        self.mj_step = mj_step

    def __getattr__(self, name):
        return getattr(mujoco, name)


def _untime():
    _kernels.pfc_kernel = _PFC_KERNEL
    constrained_controller.assemble_qp = _ASSEMBLE_QP
    plant_module.mujoco = mujoco


if __name__ == "__main__":
    main()
