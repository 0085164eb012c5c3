"""Sweep the PFC weights on the MuJoCo plant: the evidence behind PfcSettings.

For each combination of (reference time constant, tilt weight, velocity weight,
input weight on U1..U3) it flies a 1 m step in x and in z, a 1 m/s line and a
2 m circle at 1 m/s (quadbug_mj.mission.references) and prints overshoot, settling time,
peak tilt, line and circle tracking errors, or "diverged". The paper's plain
design is the row with tilt and velocity weights 0.

    OPENBLAS_NUM_THREADS=1 python benchmarks/tune_pfc.py            # a small grid, ~1 min
    OPENBLAS_NUM_THREADS=1 python benchmarks/tune_pfc.py --full     # the grid of the README, ~10 min
"""

from __future__ import annotations

import argparse
import itertools
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from quadbug_mj.mission import references  # noqa: E402
from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController  # noqa: E402
from quadbug_mj.sim.dynamics import QuadrotorModel  # noqa: E402
from quadbug_mj.mission.flight import FlightSettings, Outcome, fly  # noqa: E402
from quadbug_mj.sim.plant import Plant  # noqa: E402

HOME = np.array([0.0, 0.0, 5.0])


def _fly(settings, source, seconds, state=None):
    plant = Plant.from_vehicle()
    if state is not None:
        plant.set_state(state)
    ctl = PredictiveFunctionalController(QuadrotorModel(plant.params), settings)
    r = fly(plant, ctl, source, FlightSettings(max_time_s=seconds))
    bad = r.outcome is Outcome.DIVERGED or not np.isfinite(r.states).all() or r.max_tilt_deg > 80
    return None if bad else r


def step_figures(settings, axis):
    offset = np.zeros(3)
    offset[axis] = 1.0
    r = _fly(settings, references.step(HOME, offset, 0.0), 6.0)
    if r is None:
        return None
    pos = r.positions[:, axis] - HOME[axis]
    outside = np.nonzero(np.abs(pos - 1.0) > 0.02)[0]
    settle = r.times_s[outside[-1] + 1] if len(outside) and outside[-1] + 1 < len(pos) else (
        np.inf if len(outside) else 0.0)
    return 100 * (pos.max() - 1.0), settle, r.max_tilt_deg


def line_error(settings):
    r = _fly(settings, references.line(HOME, [1, 0, 0], 1.0), 8.0)
    if r is None:
        return None
    late = r.times_s > 3.0
    return float(r.tracking_errors_m[late].max())


def circle_error(settings):
    start = np.zeros(12)
    start[[8, 10, 6]] = 2.0, 0.0, 5.0
    start[11] = 1.0
    r = _fly(settings, references.circle(HOME, 2.0, 1.0), 10.0, start)
    if r is None:
        return None
    late = r.times_s > 4.0
    return float(r.tracking_errors_m[late].max())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--full", action="store_true", help="the full grid")
    args = p.parse_args()
    if args.full:
        grid = itertools.product([0.0, 0.3, 0.6, 1.0], [0.0, 1.0, 3.0], [0.0, 0.3, 1.0], [1e-3, 0.1, 1.0])
    else:
        grid = [(0.0, 0.0, 0.0, 1e-3), (0.0, 0.0, 0.0, 0.1), (0.6, 0.0, 0.0, 1e-3),
                (0.6, 1.0, 0.3, 1.0), (0.6, 1.0, 1.0, 0.3), (0.6, 1.0, 1.0, 1.0), (0.6, 1.0, 1.0, 3.0)]
    print("tau_s tilt_w vel_w R   | x step: overshoot %, settle s, tilt deg | z step: overshoot %, settle s "
          "| line err m | circle err m")
    for tau, tilt, vel, r in grid:
        s = PfcSettings(reference_time_constant_s=tau, tilt_weight=tilt, velocity_weight=vel,
                        input_weights=(r, r, r, 1.0))
        sx, sz = step_figures(s, 0), step_figures(s, 2)
        ln, ci = line_error(s), circle_error(s)
        fx = "diverged" if sx is None else f"{sx[0]:6.1f} {sx[1]:5.2f} {sx[2]:5.1f}"
        fz = "diverged" if sz is None else f"{sz[0]:6.1f} {sz[1]:5.2f}"
        fl = "diverged" if ln is None else f"{ln:.4f}"
        fc = "diverged" if ci is None else f"{ci:.4f}"
        print(f"{tau:4.1f} {tilt:5.1f} {vel:5.1f} {r:6.0e} | {fx:>22s} | {fz:>14s} | {fl:>8s} | {fc:>8s}",
              flush=True)


if __name__ == "__main__":
    main()
