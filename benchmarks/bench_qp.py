"""The constrained controller's QP: which solver, and what a step costs (issue 11).

1. Collects the QPs of a real flight (paper-2, Bug2, asked for 3 m/s at a 20 deg
   tilt limit: tilt, thrust and wall rows active) in their order, and solves the
   sequence with each candidate, warm-started where the solver allows it:
   DAQP (dual active-set, made for small dense MPC QPs; workspace and active set
   kept across steps), proxsuite (dense proxqp, warm start from the previous
   result), OSQP (ADMM, updated in place, warm-started, polished), quadprog
   (Goldfarb-Idnani, no warm start). Prints median / p99 per solve and the
   largest difference from quadprog's solution.
2. The controller's step on that flight, over all steps and over the steps with
   an active constraint.

    OPENBLAS_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_qp.py
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from quadbug_mj.control.constrained.qp import INF, DaqpSolver, solve_reference  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission  # noqa: E402


def collect(max_tilt_deg: float = 20.0, speed_mps: float = 3.0):
    mission = prepare_mission("paper-2", MissionSettings(max_tilt_deg=max_tilt_deg, speed_mps=speed_mps))
    c = mission.controller
    problems = []
    solve = c.solver.solve

    def recording(*args):
        problems.append(tuple(a.copy() for a in args))
        return solve(*args)

    c.solver.solve = recording
    step = c.step
    steps = []

    def timed(*a, **k):
        t, cpu = time.perf_counter(), time.thread_time()
        out = step(*a, **k)
        steps.append((time.perf_counter() - t, c.last_active, time.thread_time() - cpu))
        return out

    c.step = timed
    result = mission.fly()
    return result, problems, np.array(steps)


def time_sequence(name, solve_fn, problems, reference):
    ts, err = [], 0.0
    for prob, z_ref in zip(problems, reference):
        t = time.perf_counter()
        z = solve_fn(*prob)
        ts.append(time.perf_counter() - t)
        err = max(err, float(np.abs(z - z_ref).max()))
    ms = np.array(ts) * 1e3
    print(f"  {name:<22} median {np.median(ms):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms, "
          f"max |z - quadprog| {err:.1e}")


def daqp_warm():
    solver = DaqpSolver()
    return lambda *p: solver.solve(*p).z


def daqp_cold():
    return lambda *p: DaqpSolver().solve(*p).z


def proxsuite_solver(warm: bool):
    import proxsuite

    state = {}

    def solve(hess, f, a, bl, bu):
        n = len(f)
        lo, hi = np.maximum(bl, -1e20), np.minimum(bu, 1e20)
        c = np.vstack([np.eye(n), a])   # bounds as rows: proxqp's box option is optional
        if "qp" not in state or not warm:
            qp = proxsuite.proxqp.dense.QP(n, 0, c.shape[0])
            qp.settings.eps_abs = 1e-8
            qp.settings.verbose = False
            if warm:
                qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.init(hess, f, None, None, c, lo, hi)
            state["qp"] = qp
        else:
            state["qp"].update(H=hess, g=f, C=c, l=lo, u=hi)
        state["qp"].solve()
        return np.array(state["qp"].results.x)

    return solve


def osqp_warm():
    import osqp
    import scipy.sparse as sp

    state = {}

    def dense_csc(m):  # every entry stored, so the pattern never changes and update() applies
        rows, cols = np.indices(m.shape)
        keep = np.ones(m.shape, bool) if m.shape[0] != m.shape[1] else rows <= cols
        return sp.csc_matrix((m[keep] + 0.0, (rows[keep], cols[keep])), shape=m.shape)

    def solve(hess, f, a, bl, bu):
        n = len(f)
        full = np.vstack([np.eye(n), a])
        lo, hi = np.maximum(bl, -INF), np.minimum(bu, INF)
        if "o" not in state:
            o = osqp.OSQP()
            pm, am = dense_csc(hess), dense_csc(full)
            o.setup(pm, f, am, lo, hi, verbose=False, eps_abs=1e-7, eps_rel=1e-7, polishing=True,
                    warm_starting=True)
            state["o"], state["pm"], state["am"] = o, pm, am
        else:
            # csc data of a fully stored matrix: column-major order of the kept entries
            pm = state["pm"]
            pm.data[:] = hess.T[np.tril(np.ones_like(hess, bool))]
            state["o"].update(Px=pm.data, q=f, Ax=full.T.ravel(), l=lo, u=hi)
        return state["o"].solve().x

    return solve


def main() -> None:
    collect()  # compile / load the kernels
    result, problems, steps = collect()
    print(f"paper-2 bug2, asked 3 m/s at 20 deg: {result.outcome.value}, {len(result.times_s)} steps, "
          f"{len(problems)} QPs solved (steps with an active constraint), peak tilt {result.max_tilt_deg:.1f} deg")
    if not problems:
        return
    n, rows = len(problems[0][1]), problems[0][2].shape[0]
    print(f"QP size: {n} variables, {rows} rows + {n} bounds")
    reference = [solve_reference(*p) for p in problems]
    for name, make in (("DAQP warm-started", daqp_warm), ("DAQP cold", daqp_cold),
                       ("proxsuite warm", lambda: proxsuite_solver(True)),
                       ("proxsuite cold", lambda: proxsuite_solver(False)),
                       ("OSQP warm, polished", osqp_warm),
                       ("quadprog (cold)", lambda: solve_reference)):
        try:
            time_sequence(name, make(), problems, reference)
        except ImportError as exc:
            print(f"  {name:<22} not installed ({exc.name}); pip install -e '.[bench]'")
    active = steps[:, 1].astype(bool)
    for label, ms in (("wall clock", steps[:, 0] * 1e3), ("thread CPU time (no preemption)", steps[:, 2] * 1e3)):
        print(f"controller step, {label}, all {len(ms)} steps: median {np.median(ms):.3f} ms, p99 "
              f"{np.percentile(ms, 99):.3f} ms (targets 0.2 / 1 ms)")
        if active.any():
            a = ms[active]
            print(f"  the {active.sum()} steps with an active constraint (QP solved): median {np.median(a):.3f} ms, "
                  f"p99 {np.percentile(a, 99):.3f} ms; the others: median {np.median(ms[~active]):.3f} ms")
    print(f"flight real-time factor {result.realtime_factor:.0f}")


if __name__ == "__main__":
    main()
