"""Memory and result size of a one-hour flight (issue 13, "Results that scale").

Flies, each in a fresh process (so its peak resident memory is its own):

* ``mission``: ``quadbug fly``'s flight, Bug2 and the constrained controller, on a
  generated corridor map: a straight 3.56 km route with a wall across it every 300 m
  (the planner follows each wall's boundary: hit and leave events), in a 2 m/s wind
  (a disturbance series recorded too), at 1 m/s: about an hour of simulated time
  (the default time limit, four times the Bug2 bound, is about four hours);
* ``circuit``: the vehicle alone (no sensors, no planner) on a timed reference, a
  rounded 40 m x 20 m circuit at 1 m/s, for exactly 3600 s.

For each it prints: the simulated and wall time; the resident memory before the
flight, at every simulated 10 minutes and at the end, and the process's peak
(``getrusage`` maxrss) and peak virtual size (VmPeak); the records' own bytes; the
size of result.json and series.npz and the time to write them (``quadbug fly``'s
writer, :mod:`quadbug_mj.outputs.files`) and to read them back (:func:`load_result`); and,
for comparison, the size and time of the old all-JSON result.json
(``FlightResult.to_dict(series=True)``) and the peak memory that writing it costs.

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bench_long_flight.py [--case mission|circuit|both]
        [--seconds 3600]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

MB = 1024.0 * 1024.0


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / MB


def _vm_peak_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmPeak:"):
                return int(line.split()[1]) / 1024.0
    return math.nan


def _max_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def corridor_map(folder: Path, length_m: float, wall_every_m: float) -> Path:
    """Ground, and a 4 m wide, 0.4 m thick wall across the route every ``wall_every_m``."""
    walls = "".join(
        f'<geom name="wall{i}" type="box" pos="{1 + wall_every_m * (i + 1):.1f} 1 5" size="0.2 2 5"/>'
        for i in range(int(length_m // wall_every_m)) if wall_every_m * (i + 1) < length_m - 5)
    text = (f'<mujoco><custom><numeric name="start" data="1 1 5"/>'
            f'<numeric name="goal" data="{1 + length_m:g} 1 5"/><numeric name="sensor_range" data="0.4"/>'
            f'</custom><worldbody><geom name="ground" type="plane" size="{length_m:g} 50 0.1"/>{walls}'
            "</worldbody></mujoco>")
    path = folder / "corridor.xml"
    path.write_text(text)
    return path


def _circuit_flight(seconds: float, progress):
    import numpy as np

    from quadbug_mj.mission import references
    from quadbug_mj.control import ConstrainedController, ConstraintSettings
    from quadbug_mj.control.pfc import PfcSettings
    from quadbug_mj.sim.dynamics import QuadrotorModel
    from quadbug_mj.mission.flight import FlightSettings, fly
    from quadbug_mj.sim.plant import Plant

    plant = Plant.from_vehicle()
    ctl = ConstrainedController(QuadrotorModel(plant.params), PfcSettings(), ConstraintSettings())
    x0 = plant.state()
    straight, radius, speed = 40.0, 10.0, 1.0  # m, m, m/s: two straights and two half circles
    lap = 2 * straight + 2 * math.pi * radius

    def circuit(t):
        s = (speed * np.maximum(t - 2.0, 0.0)) % lap  # hover 2 s, then lap after lap
        out = np.zeros((len(t), 4))
        out[:, 2] = x0[6]
        a = s < straight
        out[a, 0] = s[a]
        b = (s >= straight) & (s < straight + math.pi * radius)
        th = (s[b] - straight) / radius
        out[b, 0], out[b, 1] = straight + radius * np.sin(th), radius - radius * np.cos(th)
        c = (s >= straight + math.pi * radius) & (s < 2 * straight + math.pi * radius)
        out[c, 0], out[c, 1] = straight - (s[c] - straight - math.pi * radius), 2 * radius
        d = s >= 2 * straight + math.pi * radius
        th = (s[d] - 2 * straight - math.pi * radius) / radius
        out[d, 0], out[d, 1] = -radius * np.sin(th), radius + radius * np.cos(th)
        out[:, 0] += x0[8]
        out[:, 1] += x0[10]
        return out

    return fly(plant, ctl, references.TimedReference(circuit, name="circuit"),
               FlightSettings(max_time_s=seconds), progress=progress)


def _mission(seconds: float, folder: Path):
    from quadbug_mj.disturbances import DisturbanceSettings, WindSettings
    from quadbug_mj.mission.assembly import MissionSettings, prepare_mission

    # 1.02 s a metre at 1 m/s with the detours round the walls (measured: 3388 s for 3312 m)
    path = corridor_map(folder, length_m=seconds * 0.99, wall_every_m=300.0)
    ds = DisturbanceSettings(seed=1, wind=WindSettings(speed_mps=2.0, from_deg=90.0))
    return prepare_mission(path, MissionSettings(planner="bug2", disturbances=ds))


def worker(case: str, seconds: float) -> None:
    import numpy as np

    from quadbug_mj.mission.flight import FlightResult
    from quadbug_mj.outputs.files import load_result, series_arrays, summary_dict, write_series

    samples: list[tuple[float, float]] = []
    every = max(1.0, round(seconds / 6.0))

    def progress(sim_s: float) -> None:
        if sim_s % every < 1e-6 or abs(sim_s % every - every) < 1e-6:
            samples.append((sim_s, _rss_mb()))

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # a 2 s flight first: the compiled kernels loaded, so "before" is the process ready to fly
        if case == "mission":
            from quadbug_mj.mission.assembly import MissionSettings, prepare_mission
            prepare_mission("paper-2", MissionSettings(max_time_s=2.0)).fly()
            mission = _mission(seconds, tmp)
            limit = mission.max_time_s
            rss0, c = _rss_mb(), time.process_time()
            result: FlightResult = mission.fly(progress=progress)
        else:
            _circuit_flight(2.0, None)
            limit = seconds
            rss0, c = _rss_mb(), time.process_time()
            result = _circuit_flight(seconds, progress)
        fly_cpu = time.process_time() - c
        rss_flown = _rss_mb()
        peak_flown = _max_rss_mb()
        n = len(result.times_s)
        arrays = series_arrays(result)
        rec_bytes = sum(a.nbytes for a in arrays.values())
        print(f"[{case}] {result.outcome.value} after {result.sim_time_s:.0f} s simulated "
              f"({result.wall_time_s:.0f} s wall, {result.realtime_factor:.0f}x real time, "
              f"{result.sim_time_s / fly_cpu:.0f}x on the process's CPU time); time limit "
              f"{limit:.0f} s; {n} control periods; path {result.path_length_m:.0f} m; "
              f"contacts {result.contacts}; {len(result.extra.get('events', []))} planner events")
        print(f"[{case}] resident memory: {rss0:.0f} MB before the flight, "
              + ", ".join(f"{r:.0f} MB at {s / 60:.0f} min" for s, r in samples)
              + f", {rss_flown:.0f} MB at the end; process peak {peak_flown:.0f} MB "
              f"(VmPeak {_vm_peak_mb():.0f} MB)")
        print(f"[{case}] the series recorded: {rec_bytes / MB:.1f} MB in {len(arrays)} arrays "
              f"({rec_bytes / max(n, 1):.0f} bytes a period, {rec_bytes / max(n, 1) * 180000 / MB:.0f} MB "
              "an hour)")
        t, c = time.perf_counter(), time.process_time()
        d = summary_dict(result)
        d["series"] = write_series(tmp / "series.npz", arrays, n)
        text = json.dumps(d)
        (tmp / "result.json").write_text(text)
        write_s, write_cpu = time.perf_counter() - t, time.process_time() - c
        t, c = time.perf_counter(), time.process_time()
        back = load_result(tmp)
        read_s, read_cpu = time.perf_counter() - t, time.process_time() - c
        exact = all(np.array_equal(back[k.split("/")[0]][k.split("/")[1]], a) for k, a in arrays.items())
        print(f"[{case}] result.json {len(text) / 1024:.1f} kB + series.npz "
              f"{(tmp / 'series.npz').stat().st_size / MB:.2f} MB, written in {write_s:.2f} s "
              f"({write_cpu:.2f} s CPU), read back (load_result, checksum checked) in {read_s:.2f} s "
              f"({read_cpu:.2f} s CPU), equal bit for bit: {exact}; with the read-back copy "
              f"process peak now {_max_rss_mb():.0f} MB")
        del back
        t, c = time.perf_counter(), time.process_time()
        old = json.dumps(result.to_dict(series=True))
        old_s, old_cpu = time.perf_counter() - t, time.process_time() - c
        print(f"[{case}] the old all-JSON result.json: {len(old) / MB:.1f} MB, {old_s:.2f} s "
              f"({old_cpu:.2f} s CPU) to build; "
              f"process peak after it {_max_rss_mb():.0f} MB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", choices=("mission", "circuit", "both"), default="both")
    ap.add_argument("--seconds", type=float, default=3600.0, help="simulated seconds (default 3600)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.case, args.seconds)
        return
    for case in (("mission", "circuit") if args.case == "both" else (args.case,)):
        subprocess.run([sys.executable, __file__, "--worker", "--case", case, "--seconds", str(args.seconds)],
                       check=True)


if __name__ == "__main__":
    main()
