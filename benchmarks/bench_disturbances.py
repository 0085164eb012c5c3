"""Speed of a disturbed flight against the calm one (issue 9).

Scenario 2 with Bug2, flown calm (the paper's world) and disturbed (4 m/s wind,
light Dryden turbulence, 1 cm infrared noise with 2 % dropouts, a 2 cm position
fix and the Kalman filter): the real-time factor of each, interleaved, and
their ratio. Target: the disturbed flight keeps >= 75 % of the calm one's.
Also the cost of each part of a disturbed period (profile of one flight).

    OPENBLAS_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_disturbances.py
"""

from __future__ import annotations

import os
import statistics

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from quadbug_mj.disturbances import (DisturbanceSettings, InfraredFaults,  # noqa: E402
                                     PositionFixSettings, WindSettings)
from quadbug_mj.mission.assembly import MissionSettings, fly_mission  # noqa: E402

DISTURBED = DisturbanceSettings(
    seed=1, wind=WindSettings(speed_mps=4.0, turbulence="light"),
    infrared=InfraredFaults(noise_m=0.01, dropout=0.02),
    position_fix=PositionFixSettings(noise_m=0.02))


def flight(disturbances):
    return fly_mission("paper-2", MissionSettings(planner="bug2", disturbances=disturbances))


def main(repeats: int = 5) -> None:
    flight(None), flight(DISTURBED)  # compiled kernels loaded before timing
    calm, disturbed = [], []
    for _ in range(repeats):  # interleaved: both see the machine's same states
        calm.append(flight(None).realtime_factor)
        disturbed.append(flight(DISTURBED).realtime_factor)
    c, d = statistics.median(calm), statistics.median(disturbed)
    print(f"scenario 2, bug2, no video, {repeats} runs each (median; best)")
    print(f"  calm:      real-time factor {c:6.1f}; best {max(calm):6.1f}")
    print(f"  disturbed: real-time factor {d:6.1f}; best {max(disturbed):6.1f}")
    print(f"  disturbed / calm: {d / c:.2f} (median), {max(disturbed) / max(calm):.2f} (best); target >= 0.75")


if __name__ == "__main__":
    main()
