"""Campaigns (quadbug_mj.campaigns, quadbug sweep): the grid, the store, resuming,
errors and lost workers, local pool against a Dask cluster, and summary.md
recomputed from runs.csv with scipy's own Wilson interval.

The flights are short (a 3.5 m hop past one box) so that a campaign of a few
flights costs seconds; every row of every campaign flown here is checked
against the invariants in :func:`_check_row`.
"""

from __future__ import annotations

import csv
import functools
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import binomtest

import campaign_hooks as hooks
from quadbug_mj import cli
from quadbug_mj.campaigns import (AXES, LocalPool, campaign_from_options, parse_seeds, read_rows,
                                  run_campaign, write_summary)
from quadbug_mj.campaigns.store import CsvStore, run_columns
from quadbug_mj.maps.generators.truth import _GROW

OUTCOMES = {"reached", "unreachable", "collision", "timeout", "diverged", "error"}
TINY = """<mujoco><custom>
  <numeric name="start" data="1 1 5"/><numeric name="goal" data="4.5 1 5"/>
  <numeric name="sensor_range" data="0.4"/></custom>
  <worldbody><geom type="plane" size="10 10 0.1"/>
  <geom name="post" type="box" pos="2.75 1.1 5" size="0.3 0.3 5"/></worldbody></mujoco>"""


@pytest.fixture(scope="module")
def tiny_map(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("maps") / "tiny.xml"
    p.write_text(TINY)
    return p


def _campaign(tiny_map, ranges=(0.3, 0.4)):
    return campaign_from_options(maps=[str(tiny_map)], planners=["bug2", "online-bug2"], seeds="0",
                                 axes={"sensor_range_m": list(ranges)})


def _check_row(r: dict) -> None:
    """What every flown row must satisfy (runs.csv columns, truth, figures)."""
    assert r["outcome"] in OUTCOMES
    if r["outcome"] == "error":
        assert r["message"]
        return
    assert r["reachable"] in (True, False) and r["sim_time_s"] > 0 and r["contacts"] >= 0
    # the map's 8-connected grid path is a way the disc can fly (truth.py's module doc, (i))
    assert r["grid_path_m"] is not None
    if r["reachable"] and math.isfinite(r["grid_path_m"]):
        assert r["grid_path_m"] >= r["shortest_path_m"] / _GROW - 1e-9
    if r["outcome"] == "reached":
        # Arrival: within the radius that judged it (the paper's 1 cm unless given), read
        # at the end of the hold, on the true state
        assert r["final_error_m"] <= r["arrival_radius_m"] and r["hold_error_max_m"] <= r["arrival_radius_m"]
        # the truth's polygons over-state the true shortest path by at most _GROW: a flown
        # path can be shorter than the truth by at most that factor, never more
        assert r["path_ratio"] >= 1 / _GROW - 1e-9
        assert r["path_ratio"] == pytest.approx(r["path_length_m"] / r["shortest_path_m"])
        assert r["contacts"] == 0


def _rows(d: Path) -> dict[str, dict]:
    return {r["run_id"]: r for r in read_rows(d / "runs.csv")}


@pytest.fixture(scope="module")
def pool_run(tiny_map, tmp_path_factory):
    """The small campaign flown once on a local pool of 2 (shared by several tests)."""
    out = tmp_path_factory.mktemp("pool")
    res = run_campaign(_campaign(tiny_map), out, executor=LocalPool(2))
    return out, res


# -- the grid ------------------------------------------------------------------------
@pytest.mark.parametrize("text, seeds", [("0-3", (0, 1, 2, 3)), ("1,4,7", (1, 4, 7)), ("0-2,9", (0, 1, 2, 9)),
                                         ("5", (5,)), (3, (3,)), ("2,2,1", (1, 2))])
def test_seed_lists(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["", "a", "3-1", "-2", "1-", "0-99999999", True])
def test_bad_seed_lists(text):
    with pytest.raises(ValueError, match="seeds"):
        parse_seeds(text)


def test_grid_is_the_product_and_run_ids_are_unique(tiny_map):
    c = campaign_from_options(maps=[str(tiny_map), "gen:boxes"], planners=["bug2", "online-bug2"],
                              seeds="0-2", axes={"sensor_range_m": [0.3, 0.4], "speed_mps": ["0.5", 1]})
    assert c.size == 2 * 3 * 2 * 2 * 2
    assert c.axis_names == ("sensor_range_m", "speed_mps")
    assert c.conditions()[1] == (("sensor_range_m", 0.3), ("speed_mps", 1.0))
    from quadbug_mj.campaigns.execute import flight_specs, map_jobs
    jobs = map_jobs(c, Path("/nonexistent"))
    assert [j.label for j in jobs] == ["tiny", "boxes-0000", "boxes-0001", "boxes-0002"]
    entries = {j.label: {"family": j.family or "file", "map_file": j.map_file, "reachable": True,
                         "shortest_path_m": 1.0, "error": ""} for j in jobs}
    specs = flight_specs(c, entries)
    assert len(specs) == c.size == len({s.run_id for s in specs})
    s = next(s for s in specs if s.planner == "online-bug2" and s.params[1][1] == 0.5)
    m = s.mission_settings()  # every axis reaches its MissionSettings field
    assert (m.planner, m.sensor_range_m, m.speed_mps) == ("online-bug2", s.params[0][1], 0.5)


def test_a_noisy_condition_judges_marginal_with_the_band_its_noise_widens(tmp_path):
    """One map whose only door is 0.92 m (6 cm over the disc's 0.86 m): firm in the calm
    condition (the 4 cm band), marginal at 1 cm of infrared noise (4 + 6 cm), as the
    truth with that noise says; maps.csv's calm truth is what the calm rows carry."""
    from quadbug_mj.campaigns.execute import flight_specs, make_map, map_jobs
    h, lo, hi = 0.05, 5 - 0.46, 5 + 0.46
    geoms = (f'<geom type="box" pos="5 3 5" size="2 {h} 5"/><geom type="box" pos="5 7 5" size="2 {h} 5"/>'
             f'<geom type="box" pos="3 5 5" size="{h} 2 5"/>'
             f'<geom type="box" pos="7 {(3 + lo) / 2} 5" size="{h} {(lo - 3) / 2} 5"/>'
             f'<geom type="box" pos="7 {(hi + 7) / 2} 5" size="{h} {(7 - hi) / 2} 5"/>')
    path = tmp_path / "door.xml"
    path.write_text(f"""<mujoco><custom><numeric name="start" data="5 5 5"/><numeric name="goal" data="10 5 5"/>
      </custom><worldbody>{geoms}</worldbody></mujoco>""")
    c = campaign_from_options(maps=[str(path)], planners=["bug2"], seeds="0",
                              axes={"ir_noise_m": [0.0, 0.01]})
    (job,) = map_jobs(c, tmp_path)
    row = make_map(job)
    assert row["reachable"] is True and row["marginal"] is False and not row["error"]
    specs = {dict(s.params)["ir_noise_m"]: s for s in flight_specs(c, {job.label: row})}
    assert (specs[0.0].marginal, specs[0.01].marginal) == (False, True)
    assert specs[0.01].reachable is True
    # a named world brings its own noise: degraded's 1 cm time-of-flight rangers widen the
    # band as ir_noise_m = 0.01 does, breezy's 5 mm to 4 + 3 cm (the door's 6 cm inside it);
    # calm has none
    w = campaign_from_options(maps=[str(path)], planners=["bug2"], seeds="0",
                              axes={"world": ["calm", "breezy", "degraded"]})
    worlds = {dict(s.params)["world"]: s.marginal for s in flight_specs(w, {job.label: row})}
    assert worlds == {"calm": False, "breezy": True, "degraded": True}


def test_every_axis_is_a_mission_settings_field_and_a_fly_option():
    from dataclasses import fields
    from quadbug_mj.cli.disturbance_args import DISTURBANCE_DESTS
    from quadbug_mj.mission.assembly import MissionSettings
    names = {f.name for f in fields(MissionSettings)}
    fly = cli.build_parser()._subparsers._group_actions[0].choices["fly"]
    flags = {o: a.dest for a in fly._actions for o in a.option_strings}
    for a in AXES.values():
        assert a.flag in flags and flags[a.flag] == a.field  # the same name as fly's parsed option
        assert (a.field in DISTURBANCE_DESTS) if a.disturbance else (a.field in names)


def test_disturbance_axes_build_the_fly_options_settings_seeded_from_the_row():
    """A swept disturbance is what `quadbug fly --seed N --wind ... ` would fly: the
    same builder, the row's seed; without one the flight is the paper's calm world."""
    from quadbug_mj.campaigns.grid import FlightSpec
    params = (("controller", "pfc"), ("max_tilt_deg", 25.0), ("wind_mps", 3.5),
              ("turbulence", "light"), ("ir_dropout", 0.03), ("gps_noise_m", 0.02))
    ms = FlightSpec("m", "file", "m.xml", 7, "bug2", params).mission_settings()
    d = ms.disturbances
    assert (ms.controller, ms.max_tilt_deg) == ("pfc", 25.0)
    assert (d.seed, d.wind.speed_mps, d.wind.turbulence) == (7, 3.5, "light")
    assert (d.infrared.dropout, d.position_fix.noise_m) == (0.03, 0.02)
    assert FlightSpec("m", "file", "m.xml", 7, "bug2", (("speed_mps", 0.8),)).mission_settings().disturbances is None
    # 0 is a value of a disturbance axis (calm against windy), not of a mission one
    campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0", axes={"wind_mps": [0, 4]})
    with pytest.raises(ValueError, match="positive"):
        campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0", axes={"max_tilt_deg": [0]})
    with pytest.raises(ValueError, match="must be one of"):
        campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0", axes={"turbulence": ["gale"]})
    with pytest.raises(ValueError, match="not a valid flight"):  # DisturbanceSettings refuses p > 1
        campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0", axes={"ir_dropout": [1.5]})


def test_a_turbulent_sweep_draws_per_seed_and_replays_per_seed(tiny_map, tmp_path):
    """Seeds 0 and 1 in light turbulence fly different flights; flown again, each
    seed gives its row bit for bit (wall time aside)."""
    def camp():
        return campaign_from_options(maps=[str(tiny_map)], planners=["bug2"], seeds="0,1",
                                     axes={"wind_mps": [3.0], "turbulence": ["light"]})
    run_campaign(camp(), tmp_path / "a", executor=LocalPool(1))
    run_campaign(camp(), tmp_path / "b", executor=LocalPool(1))
    a, b = _rows(tmp_path / "a"), _rows(tmp_path / "b")
    assert len(a) == 2 and set(a) == set(b)
    for k in a:
        _check_row(a[k])
        assert a[k]["outcome"] == "reached" and a[k]["turbulence"] == "light" and a[k]["wind_mps"] == 3.0
        assert {c: v for c, v in a[k].items() if c != "wall_time_s"} == \
            {c: v for c, v in b[k].items() if c != "wall_time_s"}
    s0, s1 = sorted(a.values(), key=lambda r: r["seed"])
    assert (s0["path_length_m"], s0["sim_time_s"]) != (s1["path_length_m"], s1["sim_time_s"])


def test_the_arrival_tolerance_is_an_axis_of_triples():
    """--arrival R S H in a sweep: one triple for every flight, several in a campaign file;
    kept as text in the row, given to MissionSettings as three floats, checked as fly
    checks it."""
    from quadbug_mj.campaigns.grid import FlightSpec
    one = campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0", axes={"arrival": [0.03, 0.02, 1.5]})
    assert one.axes == (("arrival", ("0.03 0.02 1.5",)),)
    two = campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0",
                                axes={"arrival": [[0.03, 0.02, 1.5], "0.05,0.01,2"]})
    assert two.axes == (("arrival", ("0.03 0.02 1.5", "0.05 0.01 2")),) and len(two.conditions()) == 2
    ms = FlightSpec("m", "file", "m.xml", 7, "bug2", (("arrival", "0.05 0.01 2"),)).mission_settings()
    assert ms.arrival == (0.05, 0.01, 2.0) and ms.disturbances is None
    for bad, fragment in (([5.0, 0.01, 1.0], "radius 5 is outside"), ([0.03, 0.02], "three numbers"),
                          (["a", "b", "c"], "three numbers|could not convert")):
        with pytest.raises(ValueError, match=fragment):
            campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0", axes={"arrival": bad})


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(maps=["nowhere.xml"]), "no such file"),
    (dict(maps=["gen:hills"]), "unknown generator family"),
    (dict(maps=["paper-2"], planners=["bug3"]), "planner 'bug3' is not one of"),
    (dict(maps=["paper-2"], axes={"speed_mps": [0]}), "positive"),
    (dict(maps=["paper-2"], axes={"follow": ["up"]}), "must be one of"),
    (dict(maps=["paper-2"], axes={"max_time_s": [1e9]}), "not a valid flight"),
    (dict(maps=[]), "at least one map"),
])
def test_bad_campaigns_are_refused(kwargs, fragment):
    kw = dict(planners=["bug2"], seeds="0") | kwargs
    with pytest.raises(ValueError, match=fragment):
        campaign_from_options(**kw)


# -- the store -------------------------------------------------------------------------
def test_store_round_trips_and_drops_a_torn_line(tmp_path):
    cols = ("k", "x", "reachable", "message")
    with CsvStore(tmp_path / "s.csv", cols, key="k") as s:
        s.append({"k": "a", "x": 0.1 + 0.2, "reachable": True, "message": "two\nlines"})
        s.append({"k": "b", "x": math.inf, "reachable": None, "message": ""})
    with open(tmp_path / "s.csv", "a") as f:
        f.write("c,1.5")  # a process killed while writing
    s = CsvStore(tmp_path / "s.csv", cols, key="k")
    s.close()
    assert set(s.rows) == {"a", "b"}
    assert s.rows["a"]["x"] == 0.1 + 0.2 and s.rows["a"]["reachable"] is True  # exact float round trip
    assert s.rows["a"]["message"] == "two lines" and s.rows["b"]["x"] == math.inf
    assert s.rows["b"]["reachable"] is None
    with pytest.raises(ValueError, match="another campaign"):
        CsvStore(tmp_path / "s.csv", ("k", "y"), key="k")


def _drop_last_column(path: Path) -> None:
    """The file as a campaign wrote it before grid_path_m (ADDED_COLUMNS) was its last column."""
    rows = list(csv.reader(open(path, newline="")))
    assert rows[0][-1] == "grid_path_m"
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows([r[:-1] for r in rows])


def test_a_folder_from_before_the_grid_path_resumes_without_flying_again(pool_run, tiny_map, tmp_path):
    """runs.csv and maps.csv without their grid_path_m column (an older campaign's): read as
    they are (the column empty), and resumed: nothing flown again, maps.csv given the grid
    path, runs.csv rewritten with the column (empty for its flights: they were flown
    before it)."""
    import shutil

    from quadbug_mj.campaigns.store import read_runs

    out = tmp_path / "old"
    shutil.copytree(pool_run[0], out)
    for name in ("runs.csv", "maps.csv"):
        _drop_last_column(out / name)
    cols, rows = read_runs(out)
    assert cols == run_columns(("sensor_range_m",)) and {r["grid_path_m"] for r in rows} == {None}
    notes = []
    res = run_campaign(_campaign(tiny_map), out, executor=LocalPool(1), flight_fn=hooks.refuse,
                       on_notice=notes.append)
    assert res.flown_now == 0 and res.resumed == 4
    assert any("runs.csv: written before its column(s) grid_path_m" in n for n in notes)
    assert next(csv.reader(open(out / "runs.csv")))[-1] == "grid_path_m"
    (m,) = read_rows(out / "maps.csv")
    assert m["grid_path_m"] >= m["shortest_path_m"] / _GROW - 1e-9  # made again, with its grid path
    assert {r["grid_path_m"] for r in read_rows(out / "runs.csv")} == {None}


# -- flying ------------------------------------------------------------------------------
def test_small_sweep_rows(pool_run, tiny_map):
    out, res = pool_run
    rows = _rows(out)
    assert res.flown_now == 4 and res.resumed == 0 and len(rows) == 4
    for r in rows.values():
        _check_row(r)
        assert r["map"] == "tiny" and r["family"] == "file" and r["reachable"] is True
        assert Path(r["map_file"]) == tiny_map.resolve()
    assert {r["outcome"] for r in rows.values()} == {"reached"}
    header = next(csv.reader(open(out / "runs.csv")))
    assert tuple(header) == run_columns(("sensor_range_m",))
    # the two ranges fly differently (the option reached the flight)
    by = {(r["planner"], r["sensor_range_m"]): r["path_length_m"] for r in rows.values()}
    assert by[("bug2", 0.3)] != by[("bug2", 0.4)]


def test_resumed_sweep_flies_nothing_twice(pool_run, tiny_map, tmp_path):
    out, _ = pool_run
    before = _rows(out)
    res = run_campaign(_campaign(tiny_map), out, executor=LocalPool(2), flight_fn=hooks.refuse)
    assert res.flown_now == 0 and res.resumed == 4 and _rows(out) == before
    # drop two rows: exactly those two are flown again, once each
    keep = list(before)[:2]
    with CsvStore(out / "runs.csv", run_columns(("sensor_range_m",)), key="run_id") as s:
        pass
    lines = open(out / "runs.csv").read().splitlines()
    (out / "runs.csv").write_text("\n".join([lines[0]] + [l for l in lines[1:] if l.split(",")[0] in keep]) + "\n")
    fn = functools.partial(hooks.counting, marker_dir=str(tmp_path))
    res = run_campaign(_campaign(tiny_map), out, executor=LocalPool(2), flight_fn=fn)
    flown = {p.name.split(".")[0]: int(p.read_text()) for p in tmp_path.glob("*.flown")}
    assert res.flown_now == 2 and set(flown) == set(before) - set(keep) and set(flown.values()) == {1}
    after = _rows(out)
    assert set(after) == set(before)
    for k in after:  # the same deterministic flights
        assert after[k]["path_length_m"] == before[k]["path_length_m"]


def test_local_pool_and_dask_give_the_same_rows(pool_run, tiny_map, tmp_path):
    distributed = pytest.importorskip("distributed", reason="the 'cluster' extra (dask[distributed])")
    from quadbug_mj.campaigns import DaskCluster

    out, _ = pool_run
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        res = run_campaign(_campaign(tiny_map), tmp_path, executor=DaskCluster(client=client))
    assert res.flown_now == 4
    a, b = _rows(out), _rows(tmp_path)
    assert set(a) == set(b)
    for k in a:
        _check_row(b[k])
        ra = {c: v for c, v in a[k].items() if c != "wall_time_s"}
        rb = {c: v for c, v in b[k].items() if c != "wall_time_s"}
        assert ra == rb  # MuJoCo is deterministic: the same flight gives the same row, bit for bit


def test_a_failing_flight_becomes_an_error_row_and_the_campaign_goes_on(tiny_map, tmp_path):
    fn = functools.partial(hooks.raise_on, planner="online-bug2", sensor_range_m=0.4)
    res = run_campaign(_campaign(tiny_map), tmp_path, executor=LocalPool(2), flight_fn=fn)
    rows = list(_rows(tmp_path).values())
    assert len(rows) == 4 and res.errors == 1
    err = [r for r in rows if r["outcome"] == "error"]
    assert err[0]["planner"] == "online-bug2" and err[0]["sensor_range_m"] == 0.4
    assert "RuntimeError: injected failure" in err[0]["message"]
    for r in rows:
        _check_row(r)
    # the CLI reports it: exit 1 (resuming: nothing flown, the error row is there)
    code = cli.main(["sweep", "--maps", str(tiny_map), "--sensor-range", "0.3", "0.4", "--seeds", "0",
                     "--out", str(tmp_path), "--quiet", "--workers", "1"])
    assert code == 1


def test_a_worker_killed_mid_campaign_leaves_no_row_missing(tiny_map, tmp_path):
    fn = functools.partial(hooks.die_once, marker_dir=str(tmp_path), planner="bug2", sensor_range_m=0.4)
    res = run_campaign(_campaign(tiny_map), tmp_path / "out", executor=LocalPool(2), flight_fn=fn)
    rows = _rows(tmp_path / "out")
    assert list(tmp_path.glob("*.died"))  # the worker did die
    assert len(rows) == 4 and res.errors == 0  # and its flight was flown again elsewhere
    for r in rows.values():
        _check_row(r)


def test_a_flight_that_always_kills_its_worker_becomes_an_error_row(tiny_map, tmp_path):
    marks = tmp_path / "marks"
    marks.mkdir()
    fn = functools.partial(hooks.die_always_counted, marker_dir=str(marks), planner="online-bug2",
                           sensor_range_m=0.3)
    res = run_campaign(_campaign(tiny_map), tmp_path / "out", executor=LocalPool(2), flight_fn=fn)
    rows = list(_rows(tmp_path / "out").values())
    assert len(rows) == 4
    err = [r for r in rows if r["outcome"] == "error"]
    assert len(err) == 1 and (err[0]["planner"], err[0]["sensor_range_m"]) == ("online-bug2", 0.3)
    assert "worker process died 2 times" in err[0]["message"]
    # flown exactly MAX_WORKER_LOSSES times (2), as the message says: not once more
    assert (marks / f"{err[0]['run_id']}.deaths").read_text().count("died") == 2


def test_dask_reruns_the_flight_of_a_lost_worker(tiny_map, tmp_path):
    distributed = pytest.importorskip("distributed", reason="the 'cluster' extra (dask[distributed])")
    import cloudpickle
    from quadbug_mj.campaigns import DaskCluster

    cloudpickle.register_pickle_by_value(hooks)  # the workers need not import tests/
    fn = functools.partial(hooks.die_once, marker_dir=str(tmp_path), planner="online-bug2", sensor_range_m=0.4)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        res = run_campaign(_campaign(tiny_map), tmp_path / "out", executor=DaskCluster(client=client),
                           flight_fn=fn)
    assert list(tmp_path.glob("*.died"))
    rows = _rows(tmp_path / "out")
    assert len(rows) == 4 and res.errors == 0
    for r in rows.values():
        _check_row(r)


def test_interrupt_keeps_finished_rows_and_resume_completes(tiny_map, tmp_path):
    seen = []

    def stop_after_two(row):
        seen.append(row["run_id"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(_campaign(tiny_map), tmp_path, executor=LocalPool(1), progress=stop_after_two)
    kept = _rows(tmp_path)
    assert set(seen) <= set(kept) and len(kept) >= 2
    fn = functools.partial(hooks.counting, marker_dir=str(tmp_path))
    res = run_campaign(_campaign(tiny_map), tmp_path, executor=LocalPool(2), flight_fn=fn)
    assert res.resumed == len(kept) and res.flown_now == 4 - len(kept) and len(_rows(tmp_path)) == 4
    assert not set(p.name.split(".")[0] for p in tmp_path.glob("*.flown")) & set(kept)


def test_interrupt_stops_the_flights_in_the_air(tiny_map, tmp_path):
    """Ctrl-C (here: the caller's KeyboardInterrupt at the first row) stops the worker
    processes at once: the flight a worker holds (at 0.4 m it waits up to a minute for a
    file no one writes) is not flown on for rows no one takes, and no worker outlives
    the sweep. Waited for up to 20 s, a third of the held flight's minute."""
    import multiprocessing
    import time

    release = tmp_path / "never"
    fn = functools.partial(hooks.hold_until, release=str(release), sensor_range_m=0.4)

    def stop_at_once(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(_campaign(tiny_map), tmp_path, executor=LocalPool(1), flight_fn=fn, progress=stop_at_once)
    t0 = time.monotonic()
    while multiprocessing.active_children() and time.monotonic() - t0 < 20.0:
        time.sleep(0.05)
    assert not multiprocessing.active_children()
    assert len(_rows(tmp_path)) == 1  # the row taken before the interrupt is kept


# -- summary.md against runs.csv ----------------------------------------------------------
def _parse_tables(text: str) -> list[list[dict[str, str]]]:
    tables, cur, head = [], None, None
    for line in text.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if cur is None:
                cur, head = [], cells
            else:
                cur.append(dict(zip(head, cells)))
        elif cur is not None and not line.startswith("|---"):
            tables.append(cur)
            cur = None
    if cur is not None:
        tables.append(cur)
    return tables


def _expected(rows: list[dict]) -> dict[str, float]:
    """The summary figures, recomputed independently: scipy's Wilson interval,
    numpy percentiles, plain counting."""
    every = [r for r in rows if r["outcome"] != "error"]
    ok = [r for r in every if not r.get("marginal")]  # marginal maps: apart
    reach = [r for r in ok if r["reachable"]]
    k = sum(r["outcome"] == "reached" for r in reach)
    ci = binomtest(k, len(reach)).proportion_ci(0.95, method="wilson") if reach else None
    ratios = [r["path_ratio"] for r in reach if r["outcome"] == "reached"]
    grid = [r["path_length_m"] / r["grid_path_m"] for r in reach
            if r["outcome"] == "reached" and np.isfinite(r["grid_path_m"])]
    return {"flights": len(ok), "reachable": len(reach), "reached": k,
            "success": k / len(reach) if reach else math.nan,
            "ci95_low": ci.low if ci else math.nan, "ci95_high": ci.high if ci else math.nan,
            "false_unreachable": sum(r["outcome"] == "unreachable" for r in reach),
            "missed_unreachable": sum((not r["reachable"]) and r["outcome"] != "unreachable" for r in ok),
            "timeouts": sum(r["outcome"] == "timeout" for r in ok),
            "contact_rate": np.mean([r["contacts"] > 0 for r in every]) if every else math.nan,
            "marginal": len(every) - len(ok),
            "path_ratio_median": np.median(ratios) if ratios else math.nan,
            "path_ratio_p90": np.percentile(ratios, 90) if ratios else math.nan,
            "errors": sum(r["outcome"] == "error" for r in rows),  # marginal rows are not errors
            "grid_ratio_median": np.median(grid) if grid else math.nan}


def _synthetic_rows(n: int = 60, seed: int = 5) -> list[dict]:
    """Rows with every case: unreachable maps called or missed, false unreachable,
    contacts, errors, two planners, two ranges, two families."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        reachable = bool(rng.random() < 0.7)
        outcome = rng.choice(["reached", "unreachable", "collision", "timeout", "error"],
                             p=[0.55, 0.2, 0.1, 0.1, 0.05])
        ratio = float(rng.uniform(1.0, 2.0)) if outcome == "reached" and reachable else None
        length = float(rng.uniform(5.0, 15.0)) if outcome == "reached" else None
        grid = (float(rng.uniform(4.0, 12.0)) if rng.random() < 0.8 else math.inf) if reachable else math.inf
        rows.append({"run_id": f"r{i}", "map": f"m{i % 7}", "family": ["boxes", "city"][i % 2],
                     "planner": ["bug2", "online-bug2"][(i // 2) % 2], "seed": i,
                     "sensor_range_m": [0.3, 0.4][(i // 4) % 2], "outcome": str(outcome),
                     "reachable": reachable, "marginal": bool(i % 9 == 4), "path_ratio": ratio,
                     "path_length_m": length, "grid_path_m": grid,
                     "contacts": None if outcome == "error" else int(rng.random() < 0.2)})
    return rows


@pytest.mark.parametrize("source", ["flown", "synthetic"])
def test_summary_numbers_agree_with_runs_csv(source, pool_run, tmp_path):
    if source == "flown":
        out, _ = pool_run
        rows = read_rows(out / "runs.csv")
    else:
        rows = _synthetic_rows()
    path = write_summary(rows, ["sensor_range_m"], tmp_path / "summary.md")
    tables = _parse_tables(path.read_text())
    assert len(tables) == 2
    n_checked = 0
    for table, keys in zip(tables, (["planner", "sensor_range_m"], ["planner", "sensor_range_m", "family"])):
        groups = {tuple(str(r[k]) for k in keys) for r in rows}
        assert len(table) == len(groups)
        for line in table:
            group = [r for r in rows if tuple(str(r[k]) for k in keys) == tuple(line[k] for k in keys)]
            want = _expected(group)
            for col, v in want.items():
                got = line[col]
                if isinstance(v, float) and math.isnan(v):
                    assert got == "-", (col, line)
                elif col in ("flights", "reachable", "reached", "false_unreachable", "missed_unreachable",
                             "timeouts", "marginal", "errors"):
                    assert int(got) == v, (col, line)
                else:
                    # printed to 3 decimals: half the last digit, and a hair for the float of a tie (0.0625)
                    assert float(got) == pytest.approx(v, abs=5e-4 + 1e-9), (col, line)
                n_checked += 1
    assert n_checked > 50
    if source == "synthetic":  # the synthetic rows exercise every counter
        b = _expected(rows)
        assert b["false_unreachable"] and b["missed_unreachable"] and b["errors"] and b["contact_rate"] > 0
        assert b["timeouts"] and b["marginal"]


@pytest.mark.parametrize("outcome", ["reached", "unreachable"])
def test_plots_of_a_sweep_where_everything_reached_or_everything_failed(outcome, tmp_path):
    """10 of 10 reached: the Wilson interval's upper end is 0.99999... in floating point,
    a hair below the rate; 0 of 10 the lower one a hair above. The error bars are drawn
    (no negative length), every plot is written."""
    from quadbug_mj.campaigns import write_plots

    rows = [{"run_id": f"r{i}", "map": f"m{i}", "family": "boxes", "planner": "bug2", "seed": i,
             "speed_mps": [0.5, 1.0][i % 2], "outcome": outcome, "reachable": True, "marginal": False,
             "path_ratio": 1.2 if outcome == "reached" else None, "contacts": 0} for i in range(20)]
    paths = write_plots(rows, ["speed_mps"], tmp_path)
    assert {p.name for p in paths} == {"success_vs_speed_mps.png", "path_ratio_vs_speed_mps.png",
                                       "success_vs_family.png", "path_ratio_vs_family.png"}
    assert all(p.stat().st_size > 0 for p in paths)


# -- the command line -------------------------------------------------------------------
def test_sweep_command_writes_every_output(tiny_map, tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text(f'maps = ["{tiny_map}"]\nplanners = ["bug2"]\nseeds = "0"\nsensor_range_m = [0.3, 0.4]\n'
                    f'out = "run"\nworkers = 1\n')
    assert cli.main(["sweep", "--campaign", str(toml), "--quiet"]) == 0
    out = tmp_path / "run"
    for name in ("runs.csv", "maps.csv", "summary.md", "success_vs_sensor_range_m.png",
                 "path_ratio_vs_sensor_range_m.png", "success_vs_family.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    rows = read_rows(out / "runs.csv")
    assert len(rows) == 2 and {r["sensor_range_m"] for r in rows} == {0.3, 0.4}
    for r in rows:
        _check_row(r)
    m = read_rows(out / "maps.csv")
    assert m[0]["map"] == "tiny" and m[0]["reachable"] is True and m[0]["shortest_path_m"] > 3.5


def test_sweep_arrival_judges_every_flight_with_the_given_tolerance(tiny_map, tmp_path):
    """`quadbug sweep --arrival 0.04 0.02 0.5`: each row says the radius that judged it,
    its true hold stayed inside it, and the column replays as fly's option."""
    out = tmp_path / "arr"
    assert cli.main(["sweep", "--maps", str(tiny_map), "--planners", "bug2", "--arrival", "0.04", "0.02", "0.5",
                     "--workers", "1", "--out", str(out), "--quiet"]) == 0
    rows = read_rows(out / "runs.csv")
    assert len(rows) == 1 and rows[0]["arrival"] == "0.04 0.02 0.5" and rows[0]["arrival_radius_m"] == 0.04
    _check_row(rows[0])
    assert rows[0]["outcome"] == "reached" and 0.0 <= rows[0]["goal_first_entered_s"] < rows[0]["sim_time_s"]


@pytest.mark.parametrize("argv, fragment", [
    (["sweep"], "give the maps"),
    (["sweep", "--maps", "paper-2", "--arrival", "2", "0.01", "1"], "radius 2 is outside"),
    (["paper", "--arrival", "0.01", "0.9", "1"], "speed 0.9 is outside"),
    (["sweep", "--maps", "nowhere.xml"], "no such file"),
    (["sweep", "--maps", "gen:hills"], "unknown generator family"),
    (["sweep", "--maps", "paper-2", "--seeds", "9-1"], "seeds"),
    (["sweep", "--maps", "paper-2", "--speed", "fast"], "takes numbers"),
    (["sweep", "--maps", "paper-2", "--workers", "0"], "workers"),
    (["sweep", "--campaign", "/nonexistent.toml"], "cannot be read"),
    (["generate", "hills"], "invalid choice"),
])
def test_bad_sweep_arguments_exit_2_before_any_work(argv, fragment, tmp_path, capsys):
    out = tmp_path / "never"
    argv = argv + (["--out", str(out)] if argv[0] in ("sweep", "paper") else [])
    assert cli.main(argv) == cli.EXIT_USAGE
    assert fragment in capsys.readouterr().err
    assert not out.exists()


def test_bad_campaign_file_and_foreign_folder(tmp_path, capsys, tiny_map):
    toml = tmp_path / "c.toml"
    toml.write_text('maps = ["paper-2"]\nsensor_rang = 0.3\n')
    assert cli.main(["sweep", "--campaign", str(toml)]) == 2
    assert "unknown keys ['sensor_rang']" in capsys.readouterr().err
    (tmp_path / "runs.csv").write_text("a,b\n1,2\n")
    assert cli.main(["sweep", "--maps", str(tiny_map), "--out", str(tmp_path)]) == 2
    assert "another campaign" in capsys.readouterr().err
    assert not (tmp_path / "maps.csv").exists()  # refused before any work


def test_generate_and_truth_commands(tmp_path, capsys):
    out = tmp_path / "c.xml"
    assert cli.main(["generate", "city", "--seed", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert out.is_file() and "reachable, shortest path" in text
    assert cli.main(["truth", str(out)]) == 0
    got = re.search(r"shortest path ([0-9.]+) m", capsys.readouterr().out).group(1)
    assert got in text
    assert cli.main(["truth", str(out), "--clearance", "5"]) == 0  # a huge disc cannot pass
    assert "NOT reachable" in capsys.readouterr().out
    for bad in ("-0.01", "nan"):  # refused before the map is judged, naming the option
        assert cli.main(["truth", str(out), "--ir-noise", bad]) == 2
        assert "--ir-noise must be" in capsys.readouterr().err
