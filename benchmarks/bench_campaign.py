"""Speed of a campaign: the sweep's own overhead, the speed-up of workers, a resume.

Prints:
* a paper-2 flight (Bug2) flown in this process: the reference time t_f;
* the sweep's own cost, measured with flights that do nothing (a row made at
  once): campaigns of N1 and N2 such flights on one worker give the cost per
  flight (the slope: pickling a spec and a row, the CSV row, the progress
  callback) and the fixed cost of a campaign (the intercept: spawning the pool,
  each worker's start, the map phase). Target: fixed / N + per flight < 5 % of
  t_f, from the N it prints on;
* the same N flights on 1 and on 2 workers: the speed-up. Target: >= 1.8x on
  two cores over 12 flights;
* a resume that flies nothing, of a folder of 1000 rows: in this process
  (run_campaign) and as the command a user types (quadbug sweep, a new process:
  the interpreter, the imports, the campaign checked, the folder read). Target:
  < 1 s.

The machine is shared: run it when it is otherwise idle, and read the load
average it prints. The flights are the same paper-2 flight under N seeds (the
flights draw nothing from their seed yet), so each flight costs the same.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_campaign.py [--flights 12] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def no_flight(spec):
    """A flight that flies nothing: its row at once (the sweep's own cost alone)."""
    from quadbug_mj.campaigns.execute import error_row
    return error_row(spec, "") | {"outcome": "reached", "path_length_m": 1.0, "path_ratio": 1.0,
                                  "final_error_m": 0.0, "contacts": 0, "min_clearance_m": 0.1,
                                  "max_tilt_deg": 0.0, "sim_time_s": 1.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=12, help="flights in the timed campaigns (default 12)")
    ap.add_argument("--repeats", type=int, default=3, help="1-vs-2-worker pairs to time (default 3)")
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

    def campaign(n: int, workers: int, fn=fly_flight) -> tuple[float, float]:
        c = campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds=f"0-{n - 1}")
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            res = run_campaign(c, d, executor=LocalPool(workers), flight_fn=fn)
            wall = time.perf_counter() - t
        assert res.flown_now == n and not res.errors
        return wall, sum(r["wall_time_s"] for r in res.rows)

    n1, n2 = 20, 400
    t1, _ = campaign(n1, 1, no_flight)
    t2, _ = campaign(n2, 1, no_flight)
    per = (t2 - t1) / (n2 - n1)
    fixed = t1 - n1 * per
    print(f"sweep cost per flight {per * 1e3:.2f} ms ({per / t_f:.2%} of t_f); fixed cost of a campaign "
          f"{fixed:.2f} s (from {n1} and {n2} empty flights)")
    for n in (20, 100, 400):
        print(f"  overhead with {n} flights: {(fixed / n + per) / t_f:.1%} of a paper-2 flight (target < 5 %)")
    print(f"  below 5 % from N = {math.ceil(fixed / max(1e-9, 0.05 * t_f - per))} flights")
    n = args.flights
    ratios = []
    for rep in range(args.repeats):  # alternate 1 and 2 workers: a drift in the machine's load hits both
        wall, fl = campaign(n, 1)
        wall2, _ = campaign(n, 2)
        ratios.append(wall / wall2)
        print(f"{n} paper-2 flights: 1 worker {wall:.2f} s (the flights themselves {fl:.2f} s), "
              f"2 workers {wall2:.2f} s: speed-up {wall / wall2:.2f}x")
    print(f"speed-up, median of {len(ratios)}: {statistics.median(ratios):.2f}x (target >= 1.8x on two idle cores)")
    cold(n, t_f, args.repeats)
    resume_1000()
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


def cold(n: int, t_f: float, repeats: int) -> None:
    """The same N flights as the command a user types (a new process each time: the
    interpreter, the imports, the campaign checked, each worker loading the numba
    kernels from their cache on its first flight), on 1 and on 2 workers."""
    import subprocess
    import sys

    ratios, fixed = [], []
    for _ in range(repeats):
        walls = {}
        for w in (1, 2):
            with tempfile.TemporaryDirectory() as d:
                argv = [sys.executable, "-m", "quadbug_mj", "sweep", "--maps", "paper-2", "--planners", "bug2",
                        "--seeds", f"0-{n - 1}", "--workers", str(w), "--out", d, "-q"]
                t = time.perf_counter()
                subprocess.run(argv, check=True, capture_output=True)
                walls[w] = time.perf_counter() - t
        ratios.append(walls[1] / walls[2])
        fixed.append(walls[1] - n * t_f)
    f = statistics.median(fixed)
    print(f"{n} paper-2 flights as 'quadbug sweep' (a new process): speed-up {statistics.median(ratios):.2f}x "
          f"(median of {repeats}); its fixed cost {f:.2f} s (1 worker's wall less {n} in-process flights), "
          f"below 5 % of a flight from N = {math.ceil(f / (0.05 * t_f))} flights")


def resume_1000() -> None:
    """A folder of 1000 rows (paper-2 x 500 seeds x 2 planners, empty flights), resumed."""
    import subprocess
    import sys

    from quadbug_mj.campaigns import LocalPool, campaign_from_options, run_campaign

    kw = dict(maps=["paper-2"], planners=["bug2", "online-bug2"], seeds="0-499")
    with tempfile.TemporaryDirectory() as d:
        c = campaign_from_options(**kw)
        run_campaign(c, d, executor=LocalPool(2), flight_fn=no_flight)
        argv = [sys.executable, "-m", "quadbug_mj", "sweep", "--maps", "paper-2", "--seeds", "0-499", "--out", d, "-q"]
        subprocess.run(argv, check=True, capture_output=True)  # draws the report once
        lib, cmd = [], []
        for _ in range(3):
            t = time.perf_counter()
            res = run_campaign(campaign_from_options(**kw), d, executor=LocalPool(2), flight_fn=no_flight)
            lib.append(time.perf_counter() - t)
            assert res.flown_now == 0 and len(res.rows) == 1000
            t = time.perf_counter()
            out = subprocess.run(argv, check=True, capture_output=True, text=True).stdout
            cmd.append(time.perf_counter() - t)
            assert "0 flown now" in out and "already drawn" in out
    print(f"resume of 1000 rows, nothing to fly: run_campaign {statistics.median(lib):.3f} s, "
          f"'quadbug sweep' (a new process) {statistics.median(cmd):.3f} s (medians of 3; target < 1 s)")


if __name__ == "__main__":
    main()
