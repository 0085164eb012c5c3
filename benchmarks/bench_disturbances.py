"""Speed of a disturbed flight against the calm one.

Scenario 2 with Bug2, flown calm (the paper's world) and in each named world
(``--world breezy|gusty|degraded``: measured drag, MIL-F-8785C turbulence, the
error-state Kalman filter with the IMU read at each period's end, drifting sensors),
and in the earlier disturbed set (4 m/s, light turbulence, infrared noise, a 2 cm fix)
with the error-state filter and with the earlier position filter: the real-time
factor of each, interleaved, and the cost of a simulated second against the calm
flight's. Target: a disturbed flight costs at most 25 % more than a calm one.

    OPENBLAS_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_disturbances.py [--repeats N]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from quadbug_mj.disturbances import (DisturbanceSettings, InfraredFaults,  # noqa: E402
                                     PositionFixSettings, WindSettings)
from quadbug_mj.disturbances.settings import settings_from_options  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, fly_mission  # noqa: E402

EARLIER = DisturbanceSettings(
    seed=1, wind=WindSettings(speed_mps=4.0, turbulence="light"),
    infrared=InfraredFaults(noise_m=0.01, dropout=0.02),
    position_fix=PositionFixSettings(noise_m=0.02))
WORLDS = {"calm": None,
          **{name: settings_from_options(world=name, seed=1) for name in ("breezy", "gusty", "degraded")},
          "earlier set, eskf": EARLIER,
          "earlier set, position filter": dataclasses.replace(EARLIER, estimator="position")}


def flight(disturbances) -> float:
    """Simulated seconds per second of this process's CPU time (robust to a shared
    machine's scheduling, unlike the wall clock's real-time factor)."""
    t = time.process_time()
    r = fly_mission("paper-2", MissionSettings(planner="bug2", disturbances=disturbances))
    return r.sim_time_s / (time.process_time() - t)


def main(repeats: int) -> None:
    for w in WORLDS.values():
        flight(w)  # compiled kernels loaded before timing
    rtf = {name: [] for name in WORLDS}
    for _ in range(repeats):  # interleaved: every world sees the machine's same states
        for name, w in WORLDS.items():
            rtf[name].append(flight(w))
    calm = max(rtf["calm"])
    print(f"scenario 2, bug2, no video, {repeats} runs each (simulated s per CPU s, mission set-up "
          "included: median, best; the cost of a simulated second against the calm flight's, "
          "from the best)")
    for name, values in rtf.items():
        best = max(values)
        print(f"  {name:30s} {statistics.median(values):6.1f} {best:6.1f}   cost x{calm / best:4.2f}")
    print("  target: a disturbed world's cost at most x1.25")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    main(p.parse_args().repeats)
