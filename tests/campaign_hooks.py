"""Fault-injecting flight functions for tests/test_campaigns.py.

They run in worker processes (spawned local workers, Dask workers), so they live
in a module of their own, importable there, and keep their state in files: a
worker process cannot share memory with the test.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from quadbug_mj.campaigns import fly_flight


def _mark(marker_dir: str, spec) -> Path:
    return Path(marker_dir) / f"{spec.run_id}.flown"


def counting(spec, *, marker_dir: str):
    """Fly, and leave a file per flight (the test counts what was flown)."""
    p = _mark(marker_dir, spec)
    p.write_text(str(int(p.read_text()) + 1) if p.exists() else "1")
    return fly_flight(spec)


def refuse(spec):
    """A resumed campaign that has nothing to fly must not call this."""
    raise AssertionError(f"flew {spec.run_id} again")


def raise_on(spec, *, planner: str, sensor_range_m: float):
    """Raise inside the flight for one planner and range (an injected failing flight)."""
    if spec.planner == planner and dict(spec.params).get("sensor_range_m") == sensor_range_m:
        raise RuntimeError(f"injected failure in {spec.planner} at {sensor_range_m} m")
    return fly_flight(spec)


def die_once(spec, *, marker_dir: str, planner: str, sensor_range_m: float):
    """Kill the worker process (no exception, no cleanup) the first time the chosen
    flight is flown; fly it normally afterwards."""
    if spec.planner == planner and dict(spec.params).get("sensor_range_m") == sensor_range_m:
        p = Path(marker_dir) / f"{spec.run_id}.died"
        if not p.exists():
            p.write_text("died")
            os._exit(17)
    return fly_flight(spec)


def die_always(spec, *, planner: str, sensor_range_m: float):
    """Kill the worker every time the chosen flight is flown."""
    if spec.planner == planner and dict(spec.params).get("sensor_range_m") == sensor_range_m:
        os._exit(17)
    return fly_flight(spec)


#: Set by a test in its own process before a campaign: a worker forked from that process
#: starts with the value set, a spawned one (a fresh interpreter) with this default.
PARENT_STATE = "a fresh interpreter"


def report_state(spec):
    """No flight: a row whose message is the state this worker started with, and its pid."""
    from quadbug_mj.campaigns.execute import error_row
    return error_row(spec, f"{PARENT_STATE} pid {os.getpid()}")


def die_always_counted(spec, *, marker_dir: str, planner: str, sensor_range_m: float):
    """die_always, leaving one line in a file per death (the test counts them)."""
    if spec.planner == planner and dict(spec.params).get("sensor_range_m") == sensor_range_m:
        with open(Path(marker_dir) / f"{spec.run_id}.deaths", "a") as f:
            f.write("died\n")
        os._exit(17)
    return fly_flight(spec)


@dataclass(frozen=True)
class Job:
    """A bare job for an executor's run(): only its id (which may hold a dot, as a map
    label from a file name such as paper.v2.xml does)."""

    job_id: str


def die_counted_upto(job, *, marker_dir: str, dying: str, upto: int):
    """Kill the worker while flying job ``dying``, at most ``upto`` times (one line a death
    in a file); any other job, or that one afterwards, returns its id."""
    p = Path(marker_dir) / "deaths"
    if job.job_id == dying and (p.read_text().count("died") if p.exists() else 0) < upto:
        with open(p, "a") as f:
            f.write("died\n")
        os._exit(17)
    return job.job_id


def hold_until(spec, *, release: str, sensor_range_m: float):
    """The flight at ``sensor_range_m`` waits (up to a minute) for the file ``release``;
    the others return at once (an error row, no flight)."""
    import time

    from quadbug_mj.campaigns.execute import error_row

    if dict(spec.params).get("sensor_range_m") == sensor_range_m:
        t0 = time.monotonic()
        while not Path(release).exists() and time.monotonic() - t0 < 60:
            time.sleep(0.05)
    return error_row(spec, "no flight (a test)")


def raise_for(job, *, failing: str):
    if job.job_id == failing:
        raise RuntimeError(f"injected failure in {job.job_id}")
    return job.job_id


def pid_of_worker(job):
    """The worker's pid (a short pause, so that both workers of a pool take jobs)."""
    import time

    time.sleep(0.05)
    return os.getpid()
