#!/usr/bin/env python3
"""The paper's six flights in a real world (issue 9), for several seeds, as a table.

The world of scenarios/disturbances.toml without its gust (4 m/s wind, light Dryden
turbulence, 1 cm infrared noise with 2 % dropouts, a 2 cm position fix, a noisy
IMU), flown on the Kalman estimate; each flight scored on MuJoCo's true state.
With --rotor-fault, rotor 1 keeps 70 % of its thrust from mid-flight; --world NAME
flies a named world of scenarios/worlds/ instead (calm, breezy, gusty, degraded).

    python scenarios/disturbed_paper.py                 # seeds 1 and 2
    python scenarios/disturbed_paper.py --seeds 1 2 3 --rotor-fault
    python scenarios/disturbed_paper.py --world degraded
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from quadbug_mj.disturbances import RotorFault, load_disturbances
from quadbug_mj.disturbances.settings import WORLDS, world_file
from quadbug_mj.mission.assembly import MissionSettings, fly_mission

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rotor-fault", action="store_true", help="rotor 1 at 70 %% from mid-flight")
    ap.add_argument("--world", choices=WORLDS, default=None, help="a named world instead of the file's")
    args = ap.parse_args()
    if args.world:
        base = load_disturbances(world_file(args.world))
    else:
        base = load_disturbances(HERE / "disturbances.toml")
        base = dataclasses.replace(base, wind=dataclasses.replace(base.wind, gusts=()))
    print("| map | planner | seed | outcome | true final error (m) | contacts | min clearance (m) "
          "| peak tilt (deg) | estimation error median / max (m) | flight time (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for m in ("paper-1", "paper-2", "paper-3"):
        for planner in ("bug2", "online-bug2"):
            for seed in args.seeds:
                ds = dataclasses.replace(base, seed=seed)
                if args.rotor_fault:
                    calm = fly_mission(m, MissionSettings(planner=planner, disturbances=ds))
                    ds = dataclasses.replace(ds, vehicle=dataclasses.replace(
                        ds.vehicle, rotor_faults=(RotorFault(1, 0.7, 0.5 * calm.sim_time_s),)))
                r = fly_mission(m, MissionSettings(planner=planner, disturbances=ds))
                e = r.extra["estimation_error_m"]
                print(f"| {m} | {planner} | {seed} | {r.outcome.value} | {r.extra['final_error_m']:.4f} "
                      f"| {r.contacts} | {r.min_clearance_m:.3f} | {r.max_tilt_deg:.1f} "
                      f"| {e['median']:.4f} / {e['max']:.4f} | {r.sim_time_s:.1f} |", flush=True)


if __name__ == "__main__":
    main()
