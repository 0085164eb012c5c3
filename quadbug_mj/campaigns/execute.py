"""Flying a campaign: the map phase, the flights, and where they run.

:func:`run_campaign` makes every map first (generated ones written to
``DIR/maps/``; the truth of each map computed once, :func:`make_map`), then
flies every flight not yet in ``DIR/runs.csv`` (:func:`fly_flight`), on

* :class:`LocalPool`: a ``ProcessPoolExecutor`` of ``workers`` processes,
  forked on Linux from this one once it has imported the flight stack (spawned
  elsewhere, each importing the stack once, at start). A worker that dies
  (a crash, the OOM killer, ``os._exit``) breaks the pool: the flights that were
  in progress then (each worker marks its flight in ``DIR/.inflight/``) are flown
  again one at a time in a fresh pool, the others in a fresh pool as before; a
  flight whose worker dies again becomes an "error" row.
* :class:`DaskCluster`: a Dask distributed scheduler; Dask itself re-runs the
  tasks of a lost worker elsewhere (its ``allowed-failures``, 3 by default); a
  task that still cannot finish becomes an "error" row.

A flight that raises becomes an "error" row with the exception's message
(:func:`fly_flight` catches it in the worker), and the campaign goes on. Rows are
written as they arrive, so Ctrl-C keeps every finished one, and running the same
command again flies only what is missing.

The folder is locked for the campaign (the lock ``quadbug fly`` takes,
:class:`quadbug_mj.outputs.files.OutputFolder`): a second campaign or a flight
started into it is refused, naming the first one's pid.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from quadbug_mj.campaigns.grid import CampaignSpec, FlightSpec
from quadbug_mj.campaigns.store import MAP_COLUMNS, CsvStore, check_runs_file, run_columns

__all__ = ["MapJob", "campaign_folder", "make_map", "fly_flight", "error_row", "LocalPool", "DaskCluster", "CampaignResult",
           "run_campaign", "map_jobs", "flight_specs"]

#: A flight whose worker process died this many times becomes an error row.
MAX_WORKER_LOSSES = 2
#: Workers are forked from this process on Linux (they start with the flight stack
#: this process imported, in milliseconds, where a spawned one imports it again for a
#: second); spawned elsewhere (fork is unsafe on macOS). A campaign makes no OpenGL
#: context and starts no thread before its pool, which is what makes the fork safe.
_FORK = sys.platform == "linux" and "fork" in multiprocessing.get_all_start_methods()


@dataclass(frozen=True)
class MapJob:
    """One map to make: ``family`` "" for a fixed map (``source`` its name or
    file), else a generator family and ``seed``; ``map_file`` where it lives."""

    label: str
    family: str
    seed: int
    source: str
    map_file: str

    @property
    def job_id(self) -> str:
        return self.label


def make_map(job: MapJob) -> dict[str, Any]:
    """Write (if generated) and load the map, compute its truth: a maps.csv row.
    Never raises: a failure is the row's ``error``."""
    from quadbug_mj.maps.generators import generate_map, map_truth
    from quadbug_mj.maps.loading import load_map

    row = {"map": job.label, "family": job.family or "file", "seed": job.seed, "map_file": job.map_file,
           "reachable": None, "marginal": None, "shortest_path_m": None, "straight_m": None, "error": "",
           "grid_path_m": None}
    try:
        if job.family:
            _, truth = generate_map(job.family, job.seed, job.map_file)
        else:
            truth = map_truth(load_map(job.source))
        row.update(reachable=truth.reachable, marginal=truth.marginal, shortest_path_m=truth.shortest_path_m,
                   straight_m=truth.straight_m, grid_path_m=truth.grid_path_m)
    except Exception as exc:  # a map that cannot be made: its flights become error rows
        row["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    return row


def error_row(spec: FlightSpec, message: str, wall_time_s: float = 0.0) -> dict[str, Any]:
    """The runs.csv row of a flight that ended in an error (no flight figures)."""
    return _base_row(spec) | {
        "outcome": "error", "path_length_m": None, "path_ratio": None, "final_error_m": None,
        "contacts": None, "min_clearance_m": None, "max_tilt_deg": None, "arrival_radius_m": None,
        "goal_first_entered_s": None, "hold_error_max_m": None, "hold_mean_speed_mps": None, "sim_time_s": None,
        "wall_time_s": wall_time_s, "message": message}


def _base_row(spec: FlightSpec) -> dict[str, Any]:
    return {"run_id": spec.run_id, "map": spec.map_label, "family": spec.family, "planner": spec.planner,
            "seed": spec.seed, **dict(spec.params), "reachable": spec.reachable, "marginal": spec.marginal,
            "shortest_path_m": spec.shortest_path_m, "map_file": spec.map_file, "grid_path_m": spec.grid_path_m}


def fly_flight(spec: FlightSpec) -> dict[str, Any]:
    """Fly one campaign flight and return its runs.csv row (no video, no files).

    Scored on MuJoCo's true state (:class:`~quadbug_mj.mission.flight.FlightResult`);
    ``path_ratio`` = path length / the map's shortest path, for reached flights
    on reachable maps. Never raises an Exception: it becomes an "error" row.
    """
    t0 = time.perf_counter()
    if spec.map_error:
        return error_row(spec, f"map not made: {spec.map_error}")
    try:
        from quadbug_mj.mission.assembly import fly_mission

        result = fly_mission(spec.map_file, spec.mission_settings())
        d = result.extra
        reached = result.outcome.value == "reached"
        ratio = None
        if reached and spec.shortest_path_m and math.isfinite(spec.shortest_path_m):
            ratio = result.path_length_m / spec.shortest_path_m
        row = _base_row(spec) | {
            "outcome": result.outcome.value, "path_length_m": result.path_length_m, "path_ratio": ratio,
            "final_error_m": float(d["final_error_m"]), "contacts": int(result.contacts),
            "min_clearance_m": result.min_clearance_m, "max_tilt_deg": result.max_tilt_deg,
            "arrival_radius_m": d["arrival"]["radius_m"], "goal_first_entered_s": d["goal_first_entered_s"],
            "hold_error_max_m": d["arrival_hold"]["error_max_m"],
            "hold_mean_speed_mps": d["arrival_hold"]["mean_speed_mps"],
            "sim_time_s": result.sim_time_s, "message": result.message}
    except Exception as exc:
        return error_row(spec, f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                         time.perf_counter() - t0)
    row["wall_time_s"] = time.perf_counter() - t0
    return row


# -- where the work runs ------------------------------------------------------------
def _warm_worker() -> None:
    """Import the flight stack once per worker process (not once per flight)."""
    from quadbug_mj.mission import assembly as mission  # noqa: F401  (mujoco, numba kernels, planners)
    from quadbug_mj.maps import generators  # noqa: F401


def _tracked(fn: Callable, job, marker_dir: str):
    """Run ``fn(job)`` with a marker file naming the job while it runs: what a
    dead worker leaves behind says which flight it was flying."""
    marker = Path(marker_dir) / f"{job.job_id}.{os.getpid()}"
    marker.write_text(str(os.getpid()))
    try:
        return fn(job)
    finally:
        try:
            marker.unlink()
        except OSError:
            pass


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Shut a pool down and stop its worker processes: a worker otherwise flies on the
    flight it holds and the one queued behind it, whose rows no one will take, and the
    interpreter waits for them at exit (a Ctrl-C'd sweep stayed a flight or two).
    ``terminate_workers`` from Python 3.14; before it, the pool's processes (read
    before the shutdown, which forgets them)."""
    stop = getattr(pool, "terminate_workers", None)
    if stop is not None:  # pragma: no cover - Python >= 3.14
        stop()
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=5.0)


class LocalPool:
    """Processes on this machine (module doc). ``workers`` default: all cores."""

    def __init__(self, workers: int | None = None) -> None:
        n = (os.cpu_count() or 1) if workers is None else workers  # pragma: no mutate (the 1 is for a platform that cannot count its cores)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"workers must be a positive whole number, got {workers!r}")
        self.workers = n
        self._pool: ProcessPoolExecutor | None = None  # kept across run() calls (the map phase, the flights)

    def describe(self) -> str:
        return f"a local pool of {self.workers} process{'' if self.workers == 1 else 'es'}"

    def _new_pool(self, n: int) -> ProcessPoolExecutor:
        if _FORK:  # the stack imported here once; every worker starts with it (no second import)
            _warm_worker()
            return ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"))
        return ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_warm_worker)

    def close(self) -> None:
        """Stop the worker processes (a later run() starts new ones)."""
        if self._pool is not None:
            # run() returns with its futures done, or has shut the pool itself: none is queued here
            self._pool.shutdown(wait=True, cancel_futures=True)  # pragma: no mutate (so cancel_futures alike)
            self._pool = None

    def run(self, fn: Callable, jobs: Sequence, on_result: Callable, on_lost: Callable, work_dir: Path) -> None:
        """Call ``on_result(job, fn(job))`` for every job as it finishes, or
        ``on_lost(job, message)`` for one whose worker died MAX_WORKER_LOSSES times."""
        marker_dir = Path(work_dir) / ".inflight"
        marker_dir.mkdir(parents=True, exist_ok=True)
        for m in marker_dir.iterdir():
            m.unlink()
        pending = {j.job_id: j for j in jobs}
        losses: dict[str, int] = {}
        while pending:  # bounded: every round finishes a job or adds a loss to one
            suspects = [j for j in pending.values() if losses.get(j.job_id, 0) > 0]
            if suspects:  # one at a time in a pool of its own: a death then names its flight
                batch = suspects[:1]
                pool = self._new_pool(len(batch))
            else:
                batch = list(pending.values())
                if self._pool is None:
                    self._pool = self._new_pool(self.workers)
                pool = self._pool
            broken = False
            try:
                futures = {pool.submit(_tracked, fn, j, str(marker_dir)): j for j in batch}
                for f in as_completed(futures):
                    j = futures[f]
                    try:
                        result = f.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    except Exception as exc:  # the job or its result could not travel (pickling)
                        pending.pop(j.job_id, None)
                        on_lost(j, f"{type(exc).__name__}: {' '.join(str(exc).split())}")
                        continue
                    pending.pop(j.job_id, None)
                    on_result(j, result)
            except BaseException:  # Ctrl-C, or a row the caller could not take: stop the flights in the air
                _stop_workers(pool)
                if pool is self._pool:
                    self._pool = None
                raise
            if broken or pool is not self._pool:
                pool.shutdown(wait=True, cancel_futures=True)
                if pool is self._pool:
                    self._pool = None
            if not broken:
                continue
            dead = {m.name.rsplit(".", 1)[0] for m in marker_dir.iterdir()}
            for m in marker_dir.iterdir():
                m.unlink()
            if not dead and not suspects:  # the pool broke before any flight began
                raise RuntimeError("the local process pool broke before flying anything "
                                   "(out of memory?); try fewer --workers")
            for jid in (dead or {batch[0].job_id}):
                if jid not in pending:
                    continue
                losses[jid] = losses.get(jid, 0) + 1
                if losses[jid] >= MAX_WORKER_LOSSES:
                    on_lost(pending.pop(jid), f"the worker process died {losses[jid]} times while flying "
                                               f"this flight (a crash in MuJoCo, or out of memory)")
        try:
            marker_dir.rmdir()  # empty once every job has ended
        except OSError:
            pass


class DaskCluster:
    """A Dask distributed scheduler at ``address`` (``tcp://host:port``, or a
    scheduler file ``.json``); ``client`` instead to reuse an open Client."""

    def __init__(self, address: str | None = None, client=None) -> None:
        try:
            import distributed  # noqa: F401
        except ImportError as exc:
            raise ValueError("--scheduler needs Dask distributed: pip install 'quadbug_mj[cluster]' "
                             "(or 'dask[distributed]')") from exc
        if (address is None) == (client is None):
            raise ValueError("give a scheduler address or a client")
        self.address, self._client, self._own = address, client, False

    def describe(self) -> str:
        return f"the Dask scheduler at {self.address or self._client.scheduler.address}"

    def open(self) -> "DaskCluster":
        """Connect now (ValueError naming the address and the fix if nothing answers)."""
        from distributed import Client
        if self._client is not None:
            return self
        by_file = str(self.address).endswith(".json")
        if by_file and not Path(self.address).is_file():  # Dask would wait for it to appear, for ever
            raise ValueError(f"--scheduler {self.address}: no such scheduler file; give the file that "
                             "'dask scheduler --scheduler-file FILE.json' wrote, or tcp://HOST:8786")
        try:
            if by_file:
                self._client = Client(scheduler_file=self.address, timeout="20s")
            else:
                self._client = Client(self.address, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f"--scheduler {self.address}: cannot connect to a Dask scheduler there "
                             f"({' '.join(str(exc).split())}); start one with 'dask scheduler' and "
                             f"give its address (tcp://HOST:8786)") from exc
        self._own = True
        return self

    def close(self) -> None:
        if self._own and self._client is not None:
            self._client.close()
            self._client, self._own = None, False

    def run(self, fn: Callable, jobs: Sequence, on_result: Callable, on_lost: Callable, work_dir: Path) -> None:
        from distributed import as_completed as dask_completed

        client = self.open()._client
        futures = {}
        try:
            for j in jobs:
                f = client.submit(fn, j, key=f"quadbug-{type(j).__name__}-{j.job_id}-{os.getpid()}",
                                  pure=False)
                futures[f] = j
            for f in dask_completed(list(futures)):
                j = futures[f]
                try:
                    result = f.result()
                except Exception as exc:  # KilledWorker after Dask's retries, or a lost connection
                    on_lost(j, f"Dask could not finish this flight: {type(exc).__name__}: "
                               f"{' '.join(str(exc).split())}")
                    continue
                on_result(j, result)
        except BaseException:
            client.cancel(list(futures))
            raise
        finally:
            for f in futures:
                f.release()


# -- the campaign -------------------------------------------------------------------
def map_jobs(campaign: CampaignSpec, out_dir: Path) -> list[MapJob]:
    """The maps a campaign needs: one per generated (family, seed), one per fixed map.

    Raises:
        ValueError: two fixed maps with the same name (their rows could not be told apart).
    """
    from quadbug_mj.maps.loading import resolve_map_path

    jobs, labels = [], {}
    for m in campaign.maps:
        if m.generated:
            for s in campaign.seeds:
                label = f"{m.family}-{s:04d}"
                jobs.append(MapJob(label, m.family, s, m.source, str(Path(out_dir) / "maps" / f"{label}.xml")))
        else:
            label, path = resolve_map_path(m.source)
            if label in labels and labels[label] != path:
                raise ValueError(f"two maps are both named {label!r} ({labels[label]} and {path}); rename one")
            labels[label] = path
            jobs.append(MapJob(label, "", 0, m.source, str(path)))
    return list({j.label: j for j in jobs}.values())


def flight_specs(campaign: CampaignSpec, maps: dict[str, dict[str, Any]],
                 done: set[str] | frozenset[str] = frozenset()) -> list[FlightSpec]:
    """Every flight of the campaign, with its map's truth (``maps``: maps.csv rows by label).
    A condition with noisy infrared readings (its ``ir_noise_m``, or its named world's)
    judges ``marginal`` with the band that noise widens (:func:`quadbug_mj.maps.generators.marginal_band_m`); maps.csv holds the calm one.
    That judgement (a truth computed again) is made only for flights whose run_id is
    not in ``done`` (their rows hold it already): a resume stays a read of the folder."""
    specs = []
    noisy: dict[tuple[str, float], bool | None] = {}
    noises: dict[tuple, float] = {}

    def ir_noise(combo) -> float:
        """The condition's infrared noise (sigma): its world's, with the axes on top (a
        named world brings its own noise, as `quadbug fly --world` flies it)."""
        if combo not in noises:
            from quadbug_mj.campaigns.grid import AXES
            world = {AXES[k].field: v for k, v in combo if AXES[k].disturbance}
            if not world:
                noises[combo] = 0.0
            else:
                from quadbug_mj.disturbances.settings import settings_from_options
                noises[combo] = float(settings_from_options(**world).infrared.noise_m)
        return noises[combo]

    def marginal(label: str, e: dict[str, Any], combo, run_id: str) -> bool | None:
        noise = ir_noise(combo)
        if noise <= 0.0 or e["reachable"] is None or e["error"] or run_id in done:
            return e.get("marginal")
        if (label, noise) not in noisy:
            from quadbug_mj.maps.generators import map_truth
            from quadbug_mj.maps.loading import load_map
            noisy[label, noise] = map_truth(load_map(e["map_file"]), ir_noise_m=noise).marginal
        return noisy[label, noise]

    for m in campaign.maps:
        for seed in campaign.seeds:
            label = f"{m.family}-{seed:04d}" if m.generated else _fixed_label(m.source)
            e = maps[label]
            for planner in campaign.planners:
                for combo in campaign.conditions():
                    spec = FlightSpec(map_label=label, family=e["family"], map_file=e["map_file"],
                                      seed=seed, planner=planner, params=combo,
                                      planner_params=campaign.params_of(planner),
                                      reachable=e["reachable"], marginal=e.get("marginal"),
                                      shortest_path_m=e["shortest_path_m"], map_error=e["error"] or "",
                                      grid_path_m=e.get("grid_path_m"))
                    judged = marginal(label, e, combo, spec.run_id)
                    specs.append(spec if judged == spec.marginal else dataclasses.replace(spec, marginal=judged))
    return list({s.run_id: s for s in specs}.values())


def _fixed_label(source: str) -> str:
    from quadbug_mj.maps.loading import resolve_map_path
    return resolve_map_path(source)[0]


@dataclass
class CampaignResult:
    """What :func:`run_campaign` did: the rows of runs.csv (all of them, old and
    new), how many were flown now, how many were already there."""

    rows: list[dict[str, Any]]
    flown_now: int
    resumed: int
    columns: tuple[str, ...]

    @property
    def errors(self) -> int:
        return sum(r["outcome"] == "error" for r in self.rows)


def run_campaign(campaign: CampaignSpec, out_dir: str | Path, *, executor=None,
                 flight_fn: Callable[[FlightSpec], dict] = fly_flight,
                 progress: Callable[[dict[str, Any]], None] | None = None,
                 on_start: Callable[[int, int], None] | None = None,
                 on_notice: Callable[[str], None] | None = None) -> CampaignResult:
    """Make the maps, fly every flight not yet in ``out_dir/runs.csv``, append rows.

    Args:
        campaign: what to fly (:class:`~quadbug_mj.campaigns.grid.CampaignSpec`).
        out_dir: the campaign folder (created; resumable).
        executor: :class:`LocalPool` (default, all cores) or :class:`DaskCluster`.
        flight_fn: flies one FlightSpec into a row (a picklable function; tests
            inject faults through it).
        progress: called with every new row, in the parent process.
        on_start: called with (flights to fly now, flights already done).
        on_notice: called with each sentence the campaign has to say before flying
            (a torn row repaired); default: none said.

    Raises:
        ValueError: the folder holds another campaign's runs.csv, or another
            campaign or flight is running in it (its pid named); nothing done.
    """
    executor = executor or LocalPool()
    out = Path(out_dir)
    try:
        check_runs_file(out / "runs.csv", run_columns(campaign.axis_names))  # another campaign's folder
        with campaign_folder(out):  # a second campaign into the folder is refused here, before any work
            return _run_campaign(campaign, out, executor, flight_fn, progress, on_start,
                                 on_notice or (lambda text: None))
    finally:
        executor.close()  # a LocalPool's processes; a Dask client only if the executor opened it


_HELD: dict[Path, int] = {}  # the campaign folders this process holds locked, and how many times


@contextlib.contextmanager
def campaign_folder(out_dir: str | Path):
    """Hold a campaign folder's lock (created if missing) for the block: the lock
    ``quadbug fly`` takes. Re-entrant within a process (a command that holds it
    while it flies and then writes the summary calls :func:`run_campaign` inside).

    Raises:
        ValueError: another process holds it (its pid named, and the fix).
    """
    from quadbug_mj.outputs.files import OutputFolder

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    key = out.resolve()
    folder = None
    if key not in _HELD:
        folder = OutputFolder(out, "--out")
        folder.lock()
    _HELD[key] = _HELD.get(key, 0) + 1
    try:
        yield out
    finally:
        _HELD[key] -= 1
        if not _HELD[key]:
            del _HELD[key]
            if folder is not None:
                folder.release()


def _run_campaign(campaign, out, executor, flight_fn, progress, on_start, on_notice) -> CampaignResult:
    columns = run_columns(campaign.axis_names)
    (out / "maps").mkdir(parents=True, exist_ok=True)
    jobs = map_jobs(campaign, out)
    with CsvStore(out / "maps.csv", MAP_COLUMNS, key="map") as maps:
        for text in maps.repairs:
            on_notice(text)
        made_before = set(maps.rows)
        # made again: missing, lost, failed, or made before the grid path was kept
        todo = [j for j in jobs if j.label not in maps or not Path(maps.rows[j.label]["map_file"]).is_file()
                or maps.rows[j.label]["error"] or maps.rows[j.label]["grid_path_m"] is None]
        if todo:
            def map_lost(job, message):
                maps.append({"map": job.label, "family": job.family or "file", "seed": job.seed,
                             "map_file": job.map_file, "reachable": None, "marginal": None, "shortest_path_m": None,
                             "straight_m": None, "error": message, "grid_path_m": None})
            executor.run(make_map, todo, lambda job, row: maps.append(row), map_lost, out)
            if any(j.label in made_before for j in todo):  # their new rows replace the old ones in the file
                maps.rewrite()
        entries = dict(maps.rows)
    with CsvStore(out / "runs.csv", columns, key="run_id") as runs:
        for text in runs.repairs:
            on_notice(text)
        specs = flight_specs(campaign, entries, done=set(runs.rows))
        todo = [s for s in specs if s.run_id not in runs]
        resumed = len(specs) - len(todo)
        if on_start is not None:
            on_start(len(todo), resumed)

        def done(spec, row):
            runs.append(row)
            if progress is not None:
                progress(row)

        def lost(spec, message):
            done(spec, error_row(spec, message))

        # FlightSpec has no job_id: wrap it so both executors can track it by run_id
        executor.run(_FlightJob.run, [_FlightJob(s, flight_fn) for s in todo],
                     lambda j, row: done(j.spec, row), lambda j, msg: lost(j.spec, msg), out)
        wanted = {s.run_id for s in specs}
        rows = [r for k, r in runs.rows.items() if k in wanted]
    return CampaignResult(rows=rows, flown_now=len(todo), resumed=resumed, columns=columns)


@dataclass(frozen=True)  # pragma: no mutate (frozen or not: a job is never changed or hashed)
class _FlightJob:
    spec: FlightSpec
    fn: Callable

    @property
    def job_id(self) -> str:
        return self.spec.run_id

    @staticmethod
    def run(job: "_FlightJob") -> dict[str, Any]:
        """The flight's row; an exception in any flight function becomes an error row."""
        t0 = time.perf_counter()
        try:
            return job.fn(job.spec)
        except Exception as exc:
            return error_row(job.spec, f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                             time.perf_counter() - t0)
