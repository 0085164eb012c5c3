"""Speed of a campaign (issue 10): the sweep's own overhead, and the speed-up of workers.

Prints:
* a paper-2 flight (Bug2) flown in this process: the reference time t_f;
* the campaign's fixed cost (spawning the pool, each worker importing the
  flight stack, the map phase, opening the CSV): a campaign of one flight minus
  that flight;
* the per-flight overhead of a campaign of N paper-2 flights on one worker: its
  wall time, minus the fixed cost, minus the flights' own wall time (measured
  inside the worker), over N: pickling a spec and a row, the CSV row, the
  progress callback. Target: (fixed / N + per-flight) < 10 % of t_f;
* the same N flights on 1 and on 2 workers: the speed-up. Target: >= 1.7x on
  two cores.

The machine is shared: run it when it is otherwise idle, and read the load
average it prints. The flights are the same paper-2 flight under N seeds (the
flights draw nothing from their seed yet), so each flight costs the same.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_campaign.py [--flights 16]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=16, help="flights in the timed campaigns (default 16)")
    args = ap.parse_args()
    from quadbug_mj.campaigns import LocalPool, campaign_from_options, fly_flight, run_campaign
    from quadbug_mj.campaigns.execute import flight_specs, make_map, map_jobs

    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    one = campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0")
    with tempfile.TemporaryDirectory() as d:
        entry = make_map(map_jobs(one, d)[0])
        spec = flight_specs(one, {"paper-2": entry})[0]
    fly_flight(spec)  # warm: numba cache, page cache
    walls = []
    for _ in range(3):
        t = time.perf_counter()
        fly_flight(spec)
        walls.append(time.perf_counter() - t)
    t_f = statistics.median(walls)
    print(f"paper-2 flight in process: {t_f:.3f} s (median of 3; {min(walls):.3f}-{max(walls):.3f})")

    def campaign(n: int, workers: int) -> tuple[float, float]:
        c = campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds=f"0-{n - 1}")
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            res = run_campaign(c, d, executor=LocalPool(workers))
            wall = time.perf_counter() - t
        assert res.flown_now == n and not res.errors
        return wall, sum(r["wall_time_s"] for r in res.rows)

    wall1, fl1 = campaign(1, 1)
    fixed = wall1 - fl1
    print(f"fixed cost of a campaign (pool, imports, maps): {fixed:.2f} s")
    n = args.flights
    wall, fl = campaign(n, 1)
    per = (wall - fixed - fl) / n
    frac = (fixed / n + per) / t_f
    print(f"{n} flights on 1 worker: {wall:.2f} s, flights {fl:.2f} s; overhead per flight {per * 1e3:.1f} ms "
          f"({per / t_f:.1%} of t_f), with the fixed cost spread over {n}: {frac:.1%} "
          f"(below 10 % from N = {max(1, round(fixed / max(1e-9, 0.1 * t_f - per)))} flights; target < 10 %)")
    wall2, _ = campaign(n, 2)
    print(f"{n} flights on 2 workers: {wall2:.2f} s; speed-up {wall / wall2:.2f}x (target >= 1.7x); "
          f"without the fixed cost {(wall - fixed) / max(1e-9, wall2 - fixed):.2f}x")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
