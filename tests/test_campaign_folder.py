"""A campaign folder as a dataset (quadbug_mj.campaigns.store, .execute, .summary;
quadbug sweep and quadbug report): rows written whole and torn ones repaired, the
folder's lock shared with 'quadbug fly', the grid's repeats and counts said and
bounded, runs.parquet read back, summary.md redrawn byte for byte from the rows, a
resume that draws nothing again.

The flights are the 3.5 m hop of tests/test_campaigns.py (seconds each); the store
tests write rows by hand.
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadbug_mj import cli
from quadbug_mj.campaigns import LocalPool, campaign_from_options, read_rows, run_campaign
from quadbug_mj.campaigns.execute import DaskCluster, campaign_folder
from quadbug_mj.campaigns.grid import MAX_FLIGHTS, MAX_SEEDS, CampaignSpec, MapSource, parse_seeds
from quadbug_mj.campaigns.store import MAX_TEXT_CHARS, CsvStore, merge_runs, run_columns, write_parquet
from quadbug_mj.campaigns.summary import REPORT_STAMP

from test_campaigns import TINY, _check_row

COLS = ("k", "x", "reachable", "message")


@pytest.fixture(scope="module")
def tiny_map(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("maps") / "tiny.xml"
    p.write_text(TINY)
    return p


def _store_with_two_rows(path: Path) -> None:
    with CsvStore(path, COLS, key="k") as s:
        s.append({"k": "a", "x": 0.5, "reachable": True, "message": "first"})
        s.append({"k": "b", "x": 1.5, "reachable": False, "message": "second"})


# -- the store ----------------------------------------------------------------------------
def test_a_last_row_without_its_line_end_is_dropped_named_and_the_next_row_stands_alone(tmp_path):
    """A row is written with its line end in one write, so a last line without one was
    cut short, however many fields it happens to hold (here all four: the torn cell is
    the message). Reading it as a row would glue the next append onto it."""
    p = tmp_path / "s.csv"
    _store_with_two_rows(p)
    p.write_bytes(p.read_bytes()[:-1])  # the newline lost, every field still there
    with CsvStore(p, COLS, key="k") as s:
        assert set(s.rows) == {"a"}
        assert len(s.repairs) == 1 and "cut short" in s.repairs[0] and "s.csv" in s.repairs[0]
        assert "'b,1.5,false,second'" in s.repairs[0]  # the torn text quoted, from its first byte
        s.append({"k": "c", "x": 2.5, "reachable": None, "message": "third"})
    assert p.read_text().splitlines() == ["k,x,reachable,message", "a,0.5,true,first", "c,2.5,,third"]
    assert [r["k"] for r in read_rows(p)] == ["a", "c"]
    assert CsvStore(p, COLS, key="k").repairs == []  # repaired on disk: nothing to say the next time


def test_a_row_with_too_few_fields_and_a_row_written_twice_are_repaired(tmp_path):
    p = tmp_path / "s.csv"
    _store_with_two_rows(p)
    with open(p, "a") as f:
        f.write("c,2.5\n")  # too few fields (a hand edit, or a torn line followed by more rows)
        f.write("a,0.75,true,again\n")  # the same key twice: the later row is the one kept
    s = CsvStore(p, COLS, key="k")
    s.close()
    assert set(s.rows) == {"a", "b"} and s.rows["a"]["x"] == 0.75
    assert any("2 fields, not 4" in t for t in s.repairs) and any("written twice" in t for t in s.repairs)
    assert len(p.read_text().splitlines()) == 3  # header + one row a key


def test_a_short_write_is_an_error_and_the_torn_row_is_repaired_on_reopening(tmp_path, monkeypatch):
    """A full disk writes part of a row: append raises (the row is not in the store) and
    the next open drops what reached the file."""
    import quadbug_mj.campaigns.store as store

    p = tmp_path / "s.csv"
    _store_with_two_rows(p)
    s = CsvStore(p, COLS, key="k")
    real_write = os.write
    monkeypatch.setattr(store.os, "write", lambda fd, data: real_write(fd, data[: len(data) // 2]))
    with pytest.raises(OSError, match="could not be written whole"):
        s.append({"k": "c", "x": 2.5, "reachable": True, "message": "a row cut in half by a full disk"})
    monkeypatch.setattr(store.os, "write", real_write)
    s.close()
    again = CsvStore(p, COLS, key="k")
    again.close()
    assert set(again.rows) == {"a", "b"} and again.repairs


def test_a_long_message_is_cut_to_the_bound_and_says_how_much_was_cut(tmp_path):
    """The documented bound, 500 characters (docs/campaigns.md): 500 kept whole, 501 cut."""
    assert MAX_TEXT_CHARS == 500
    p = tmp_path / "s.csv"
    text = "word " * 3000  # 15 000 characters, as an exception's repr of a big array can be
    exact, over = "x" * 500, "y" * 501
    with CsvStore(p, COLS, key="k") as s:
        s.append({"k": "a", "x": 0.5, "reachable": True, "message": text})
        s.append({"k": "b", "x": 0.5, "reachable": True, "message": exact})
        s.append({"k": "c", "x": 0.5, "reachable": True, "message": over})
    rows = {r["k"]: r["message"] for r in read_rows(p)}
    one_line = " ".join(text.split())  # 14 999 characters
    assert rows["a"] == f"{one_line[:500]} [... {len(one_line) - 500} more characters]"
    assert rows["b"] == exact and rows["c"] == "y" * 500 + " [... 1 more characters]"
    assert len(p.read_text().splitlines()) == 4  # still one line a row


def test_an_empty_file_is_a_new_store_not_another_campaigns(tmp_path):
    """A runs.csv of 0 bytes (a machine that stopped right after creating it) is taken
    as new: its header is written and rows follow it."""
    from quadbug_mj.campaigns.store import check_runs_file

    p = tmp_path / "s.csv"
    p.write_bytes(b"")
    check_runs_file(p, COLS)  # no error: nothing in it belongs to another campaign
    with CsvStore(p, COLS, key="k") as s:
        assert s.repairs == []
        s.append({"k": "a", "x": 0.5, "reachable": True, "message": "m"})
    assert p.read_text().splitlines() == ["k,x,reachable,message", "a,0.5,true,m"]
    one = tmp_path / "one.csv"
    one.write_bytes(b"x")  # one byte is already something: another file's, kept and refused
    with pytest.raises(ValueError, match="another campaign"):
        CsvStore(one, COLS, key="k")
    assert one.read_bytes() == b"x"


def test_runs_parquet_reads_back_as_the_csv_rows_typed(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    cols = run_columns(["sensor_range_m", "follow"])
    rows = []
    for i in range(5):
        r = {c: None for c in cols}
        r.update(run_id=f"id{i}", map="m", family="boxes", planner="bug2", seed=i, sensor_range_m=0.25 + i,
                 follow=["left", "right"][i % 2], outcome="reached", reachable=i != 3, marginal=False,
                 contacts=i, path_length_m=1.0 + i / 3, message=f"m{i}", map_file="f.xml")
        rows.append(r)
    rows[2]["path_length_m"] = None
    p = tmp_path / "runs.csv"
    with CsvStore(p, cols, key="run_id") as s:
        s.extend(rows)
    csv_rows = read_rows(p)
    table = pq.read_table(write_parquet(csv_rows, cols, tmp_path / "runs.parquet"))
    assert table.column_names == list(cols)
    assert str(table.schema.field("seed").type) == "int64" and str(table.schema.field("reachable").type) == "bool"
    assert str(table.schema.field("sensor_range_m").type) == "double"
    assert str(table.schema.field("follow").type) == "string"
    assert table.to_pylist() == csv_rows  # every cell, None for an empty one


# -- the grid: repeats said, counts bounded ------------------------------------------------
def test_one_map_named_three_ways_and_a_repeated_seed_fly_once_and_are_said(tiny_map):
    rel = os.path.relpath(tiny_map)
    c = campaign_from_options(maps=[str(tiny_map), rel, str(tiny_map)], planners=["bug2", "bug2"],
                              seeds="0,0,3")
    assert len(c.maps) == 1 and c.seeds == (0, 3) and c.planners == ("bug2",) and c.size == 2
    text = " | ".join(c.notes)
    assert "one map 3 times" in text and rel in text and "seed more than once (0)" in text
    assert "planner more than once" in text
    assert campaign_from_options(maps=[str(tiny_map)], planners=["bug2"], seeds="0-2").notes == ()
    two = campaign_from_options(maps=[str(tiny_map), rel], planners=["bug2"], seeds="0")
    assert len(two.maps) == 1 and two.notes == (f"--maps names one map 2 times ({tiny_map}, {rel}): flown once",)


def test_a_run_id_is_the_one_earlier_folders_hold():
    """Resume matches rows by run_id: a folder written by an earlier version resumes only
    if the id of a flight never changes. Pinned: the first 16 hex digits of the SHA-1 of
    'map|planner|seed|option=value...', as the folders written since campaigns began."""
    from quadbug_mj.campaigns.grid import FlightSpec

    spec = FlightSpec(map_label="tiny", family="file", map_file="x", seed=7, planner="bug2",
                      params=(("sensor_range_m", 0.3),))
    assert spec.run_id == "db9c363f1a3fad82"


def test_a_seed_range_beyond_the_bound_is_a_count_problem_said_before_it_is_expanded():
    with pytest.raises(ValueError, match=f"more than {MAX_SEEDS} seeds.*split them"):
        parse_seeds("0-99999999999")  # expanded first, a list of 1e11 ints would exhaust the memory
    assert len(parse_seeds(f"0-{MAX_SEEDS - 1}")) == MAX_SEEDS  # the bound itself is allowed
    assert len(parse_seeds(f"50000-{50000 + MAX_SEEDS - 1}")) == MAX_SEEDS  # counted b - a + 1, not from 0
    with pytest.raises(ValueError, match="more than"):
        parse_seeds(f"0-9,50000-{50000 + MAX_SEEDS - 10}")  # 10 + 99 991: the pieces add up


def test_a_campaign_of_more_flights_than_the_bound_is_refused_naming_its_factors(tiny_map):
    seeds = tuple(range(MAX_SEEDS))
    ranges = tuple(0.2 + 0.01 * i for i in range(MAX_FLIGHTS // (2 * MAX_SEEDS) + 1))
    with pytest.raises(ValueError, match=rf"{2 * MAX_SEEDS * len(ranges)} flights \(1 map entries x "
                                         rf"{MAX_SEEDS} seeds x 2 planners x {len(ranges)} conditions\)"):
        CampaignSpec(maps=(MapSource(str(tiny_map)),), planners=("bug2", "online-bug2"), seeds=seeds,
                     axes=(("sensor_range_m", ranges),))


def test_a_scheduler_file_that_does_not_exist_is_refused_at_once(tmp_path):
    pytest.importorskip("distributed")
    t = time.perf_counter()
    with pytest.raises(ValueError, match="no such scheduler file"):
        DaskCluster(str(tmp_path / "nowhere.json")).open()
    # Dask's own wait for the file has no end: any finite bound tells the refusal from it
    # (60 s: far above a refusal's milliseconds on a loaded machine)
    assert time.perf_counter() - t < 60.0


# -- the folder's lock -------------------------------------------------------------------
def _quadbug(*argv, **kw):
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.Popen([sys.executable, "-m", "quadbug_mj", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **kw)


def test_a_sweep_or_a_flight_into_a_folder_a_campaign_holds_is_refused_with_its_pid(tiny_map, tmp_path):
    out = tmp_path / "held"
    with campaign_folder(out):
        with campaign_folder(out):  # re-entrant in one process: run_campaign inside a command's hold
            pass
        for argv in (["sweep", "--maps", str(tiny_map), "--out", str(out), "-q"],
                     ["fly", str(tiny_map), "--no-video", "--out", str(out)]):
            p = _quadbug(*argv)
            _, err = p.communicate(timeout=120)
            assert p.returncode == 2, err
            assert f"in use by another quadbug run (pid {os.getpid()})" in err
        assert not (out / "runs.csv").exists() and not (out / "result.json").exists()
    assert not (out / ".quadbug.lock").exists()  # released: the next run may use it


@pytest.mark.long
def test_two_sweeps_started_together_fly_everything_once(tiny_map, tmp_path):
    out = tmp_path / "race"
    argv = ["sweep", "--maps", str(tiny_map), "--planners", "bug2", "online-bug2", "--workers", "1",
            "--out", str(out), "-q"]
    first = _quadbug(*argv)
    deadline = time.monotonic() + 60
    while not (out / ".quadbug.lock").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    second = _quadbug(*argv)
    _, err2 = second.communicate(timeout=120)
    out1, err1 = first.communicate(timeout=300)
    assert first.returncode == 0, err1
    assert second.returncode == 2 and f"(pid {first.pid})" in err2
    rows = read_rows(out / "runs.csv")
    assert len(rows) == 2 and len({r["run_id"] for r in rows}) == 2
    for r in rows:
        _check_row(r)


# -- reports -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def two_folders(tiny_map, tmp_path_factory):
    """One campaign split over two folders by sensor range (three flights in all)."""
    root = tmp_path_factory.mktemp("split")
    for name, ranges in (("a", ["0.3", "0.4"]), ("b", ["0.35"])):
        assert cli.main(["sweep", "--maps", str(tiny_map), "--planners", "bug2", "--sensor-range", *ranges,
                         "--workers", "2", "--out", str(root / name), "--quiet"]) == 0
    return root


def test_report_redraws_summary_md_byte_for_byte_from_runs_csv(two_folders, tmp_path, capsys):
    import shutil

    d = tmp_path / "a"
    shutil.copytree(two_folders / "a", d)
    before = (d / "summary.md").read_bytes()
    for name in ("summary.md", "success_vs_sensor_range_m.png", "runs.parquet", REPORT_STAMP):
        (d / name).unlink(missing_ok=True)
    runs = (d / "runs.csv").stat().st_mtime_ns
    assert cli.main(["report", str(d)]) == 0
    assert (d / "summary.md").read_bytes() == before
    assert (d / "success_vs_sensor_range_m.png").stat().st_size > 0
    out = capsys.readouterr().out
    assert "wrote" in out and "runs.csv" not in out  # the folder's own rows are not written again
    assert (d / "runs.csv").stat().st_mtime_ns == runs
    with campaign_folder(d):  # a campaign running there (this process): a report is refused
        p = _quadbug("report", str(d))
        _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and f"in use by another quadbug run (pid {os.getpid()})" in err


def test_report_merges_folders_into_one_campaign(two_folders, tmp_path, capsys):
    from quadbug_mj.campaigns import write_summary

    out = tmp_path / "merged"
    assert cli.main(["report", str(two_folders / "a"), str(two_folders / "b"), "--out", str(out)]) == 0
    rows = read_rows(out / "runs.csv")
    assert {r["sensor_range_m"] for r in rows} == {0.3, 0.35, 0.4} and len(rows) == 3
    for r in rows:
        _check_row(r)
    oracle = write_summary(read_rows(two_folders / "a" / "runs.csv") + read_rows(two_folders / "b" / "runs.csv"),
                           ["sensor_range_m"], tmp_path / "oracle.md")  # the two folders' rows together
    assert (out / "summary.md").read_bytes() == oracle.read_bytes()
    assert "already in an earlier folder" not in capsys.readouterr().err  # no flight in both
    # the same folder twice: its flights kept once, said
    assert cli.main(["report", str(two_folders / "a"), str(two_folders / "a"), "--out", str(tmp_path / "m2")]) == 0
    assert "already in an earlier folder" in capsys.readouterr().err
    assert len(read_rows(tmp_path / "m2" / "runs.csv")) == 2


def test_report_refuses_what_is_not_one_campaign(two_folders, tiny_map, tmp_path, capsys):
    other = tmp_path / "other"  # sweeps no option: other columns
    assert cli.main(["sweep", "--maps", str(tiny_map), "--planners", "bug2", "--workers", "1",
                     "--out", str(other), "--quiet"]) == 0
    capsys.readouterr()
    cases = [(["report", str(two_folders / "a"), str(other), "--out", str(tmp_path / "x")], "not one campaign"),
             (["report", str(tmp_path / "empty")], "no runs.csv"),
             (["report", str(two_folders / "a"), str(two_folders / "b")], "--out"),
             (["report", str(two_folders / "a"), "--out", str(other)], "another campaign")]
    (tmp_path / "empty").mkdir()
    for argv, fragment in cases:
        assert cli.main(argv) == cli.EXIT_USAGE, argv
        assert fragment in capsys.readouterr().err, argv
    assert not (tmp_path / "x").exists()
    with pytest.raises(ValueError, match="not one campaign"):
        merge_runs([two_folders / "a", other])


def test_a_resume_that_flies_nothing_draws_nothing_again_until_the_rows_change(two_folders, tiny_map, tmp_path,
                                                                              capsys):
    import shutil

    d = tmp_path / "a"
    shutil.copytree(two_folders / "a", d)
    argv = ["sweep", "--maps", str(tiny_map), "--planners", "bug2", "--sensor-range", "0.3", "0.4",
            "--workers", "1", "--out", str(d), "--quiet"]
    png = d / "success_vs_sensor_range_m.png"
    stamp = png.stat().st_mtime_ns
    capsys.readouterr()
    assert cli.main(argv) == 0
    assert "already drawn from these rows" in capsys.readouterr().out and png.stat().st_mtime_ns == stamp
    # a row torn off the end of each file: repaired, said, flown again, drawn again
    for name in ("runs.csv", "maps.csv"):
        (d / name).write_bytes((d / name).read_bytes()[:-1])
    p = d / "runs.csv"
    assert cli.main(argv) == 0
    out, err = capsys.readouterr()
    assert "runs.csv: its last row was cut short" in err and "maps.csv: its last row was cut short" in err
    assert "1 flown now" in out and "summary.md" in out
    assert png.stat().st_mtime_ns > stamp
    assert len(read_rows(p)) == 2


def test_a_sweep_where_every_flight_fails_exits_0_with_its_plots(tiny_map, tmp_path):
    """0 of 2 reached (a time limit no flight can meet: every one a timeout): the Wilson
    interval's lower end is a hair above 0 in floating point; the plots are drawn."""
    out = tmp_path / "fail"
    assert cli.main(["sweep", "--maps", str(tiny_map), "--planners", "bug2", "online-bug2", "--seconds", "0.5",
                     "--workers", "2", "--out", str(out), "--quiet"]) == 0
    rows = read_rows(out / "runs.csv")
    assert [r["outcome"] for r in rows] == ["timeout", "timeout"]
    assert (out / "success_vs_family.png").stat().st_size > 0 and (out / "path_ratio_vs_family.png").is_file()
    assert "| 0.000 |" in (out / "summary.md").read_text()


@pytest.mark.skipif(sys.platform != "linux", reason="workers are forked on Linux only")
def test_workers_are_forked_from_the_campaigns_process_on_linux(tiny_map, tmp_path, monkeypatch):
    """A forked worker starts with this process's state (its imports, the kernels it has
    loaded: no second import); a spawned one would start from a fresh interpreter."""
    import campaign_hooks as hooks

    monkeypatch.setattr(hooks, "PARENT_STATE", "this test's process")
    c = campaign_from_options(maps=[str(tiny_map)], planners=["bug2", "online-bug2"], seeds="0-1")
    res = run_campaign(c, tmp_path / "f", executor=LocalPool(2), flight_fn=hooks.report_state)
    messages = [r["message"] for r in res.rows]
    assert len(messages) == 4 and all(m.startswith("this test's process pid ") for m in messages)
    assert str(os.getpid()) not in {m.rsplit(" ", 1)[1] for m in messages}  # flown in other processes


def test_a_report_without_its_parquet_is_drawn_again(two_folders, tiny_map, tmp_path, capsys):
    """With pyarrow installed, a folder whose runs.parquet went missing is not up to date."""
    pytest.importorskip("pyarrow")
    import shutil

    d = tmp_path / "a"
    shutil.copytree(two_folders / "a", d)
    (d / "runs.parquet").unlink()
    argv = ["sweep", "--maps", str(tiny_map), "--planners", "bug2", "--sensor-range", "0.3", "0.4",
            "--workers", "1", "--out", str(d), "--quiet"]
    capsys.readouterr()
    assert cli.main(argv) == 0
    assert "runs.parquet" in capsys.readouterr().out and (d / "runs.parquet").is_file()


def test_the_path_ratio_figures_skip_a_reached_flight_without_a_shortest_path():
    """A reached flight on a map whose shortest path is unknown has no ratio: the median
    and p90 are of the others (1.2 and 1.6: median 1.4, p90 1.2 + 0.9 x 0.4 = 1.56)."""
    from quadbug_mj.campaigns import group_stats

    rows = [{"outcome": "reached", "reachable": True, "marginal": False, "path_ratio": x, "contacts": 0}
            for x in (1.2, 1.6, None)]
    st = group_stats(rows)
    assert st["reached"] == 3 and st["path_ratio_median"] == pytest.approx(1.4)
    assert st["path_ratio_p90"] == pytest.approx(1.56)


def test_the_progress_bar_says_what_was_resumed_and_counts_errors(capsys):
    """The bar (drawn on a terminal; forced on here): a resume's count once, none for a
    fresh sweep; its postfix counts reached and error rows."""
    from quadbug_mj.cli.sweep import _SweepBar

    bar = _SweepBar(True)
    bar.start(3, 2)
    bar({"outcome": "error"})
    bar({"outcome": "reached"})
    bar.close()
    out, err = capsys.readouterr()
    assert "resuming: 2 flights already in runs.csv" in out  # tqdm.write: above the bar, on stdout
    assert "errors=1" in err and "reached=50%" in err and bar.done == 2
    fresh = _SweepBar(True)
    fresh.start(1, 0)
    fresh({"outcome": "reached"})
    fresh.close()
    out, err = capsys.readouterr()
    assert "resuming" not in out + err and "errors=0" in err and "1/1" in err


def test_the_success_plot_draws_the_wilson_interval_scipy_computes():
    """The error bars of success_vs_<X>.png are the Wilson 95 % interval, held against
    scipy's own (binomtest(...).proportion_ci(method='wilson')): 3 of 4 and 1 of 5 at two
    speeds; the axes say what they show, from 0 to 1 with a 0.02 margin."""
    from scipy.stats import binomtest

    from quadbug_mj.campaigns.summary import plot_figure

    rows = []
    for speed, k, n in ((0.5, 3, 4), (1.5, 1, 5)):
        for i in range(n):
            rows.append({"run_id": f"{speed}-{i}", "map": f"m{i}", "family": "boxes", "planner": "bug2",
                         "speed_mps": speed, "outcome": "reached" if i < k else "timeout", "reachable": True,
                         "marginal": False, "path_ratio": 1.3 if i < k else None, "contacts": 0})
    fig = plot_figure(rows, "speed_mps", "success")
    ax = fig.axes[0]
    assert ax.get_ylabel() == "success rate (reachable maps)" and ax.get_xlabel() == "speed_mps"
    assert ax.get_ylim() == pytest.approx((-0.02, 1.02))
    bars = [c for c in ax.collections if c.get_segments()][0].get_segments()  # one vertical segment a point
    for (speed, k, n), seg in zip(((0.5, 3, 4), (1.5, 1, 5)), bars):
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        (x0, y0), (x1, y1) = seg
        assert x0 == x1 == speed
        assert (min(y0, y1), max(y0, y1)) == pytest.approx((ci.low, ci.high), abs=1e-12)
    ratio = plot_figure(rows, "speed_mps", "path_ratio").axes[0]
    assert ratio.get_ylabel() == "path / shortest path"
    import matplotlib.pyplot as plt
    plt.close("all")


@pytest.mark.parametrize("axis, values", [("world", ("degraded", "breezy", "calm")),
                                          ("turbulence", ("light", "none"))])
def test_a_named_axis_is_plotted_at_its_names(tmp_path, axis, values):
    """A swept axis of names (worlds, turbulence levels) is drawn at 0, 1, 2 under its
    sorted names, each point its own rows' success (2 of 2, 1 of 2, 0 of 2 here), and
    written to disk (it used to stop the report: names are no numbers)."""
    from quadbug_mj.campaigns import write_plots
    from quadbug_mj.campaigns.summary import plot_figure

    rows = []
    for j, v in enumerate(values):
        for i in range(2):
            rows.append({"run_id": f"{v}-{i}", "map": f"m{i}", "family": "boxes", "planner": "bug2", axis: v,
                         "outcome": "reached" if i < len(values) - 1 - j else "timeout", "reachable": True,
                         "marginal": False, "path_ratio": 1.2, "contacts": 0})
    ax = plot_figure(rows, axis, "success").axes[0]
    names = sorted(values)
    assert [t.get_text() for t in ax.get_xticklabels()] == names
    line = ax.lines[0]
    want = {v: (len(values) - 1 - j) / 2 for j, v in enumerate(values)}
    assert list(line.get_xdata()) == list(range(len(names)))
    assert list(line.get_ydata()) == [want[v] for v in names]
    written = write_plots(rows, [axis], tmp_path)
    assert {p.name for p in written} >= {f"success_vs_{axis}.png", f"path_ratio_vs_{axis}.png"}
    assert all(p.stat().st_size > 0 for p in written)
    import matplotlib.pyplot as plt
    plt.close("all")


def test_a_report_drawn_without_pyarrow_is_not_current_once_pyarrow_is_there(two_folders, tmp_path, monkeypatch):
    import shutil

    import quadbug_mj.campaigns.store as store
    from quadbug_mj.campaigns.summary import report_is_current, write_report

    d = tmp_path / "a"
    shutil.copytree(two_folders / "a", d)
    (d / "runs.parquet").unlink()
    cols, rows = store.read_runs(d)
    monkeypatch.setattr(store, "write_parquet", lambda *a, **k: None)  # as on a machine without pyarrow
    written = write_report(rows, cols, d)
    assert "runs.parquet" not in written
    assert report_is_current(rows, d, parquet=False)
    assert not report_is_current(rows, d, parquet=True)  # pyarrow installed since: runs.parquet is due
    assert not report_is_current(rows[:-1], d, parquet=False)  # other rows: drawn again


def test_the_plots_are_600_by_400_pixels(tmp_path):
    """6 x 4 inches at 100 dpi, read back from the PNG."""
    import matplotlib.image

    from quadbug_mj.campaigns import write_plots

    rows = [{"run_id": f"r{i}", "map": f"m{i}", "family": "boxes", "planner": "bug2", "outcome": "reached",
             "reachable": True, "marginal": False, "path_ratio": 1.1 + i / 10, "contacts": 0} for i in range(3)]
    for p in write_plots(rows, [], tmp_path):
        assert matplotlib.image.imread(p).shape[:2] == (400, 600), p.name


def test_a_flight_on_a_map_that_was_not_made_is_an_error_row_that_took_no_time():
    from quadbug_mj.campaigns import fly_flight
    from quadbug_mj.campaigns.grid import FlightSpec

    spec = FlightSpec(map_label="m", family="boxes", map_file="nowhere.xml", seed=3, planner="bug2",
                      map_error="ValueError: no room for a start")
    row = fly_flight(spec)
    assert row["outcome"] == "error" and row["wall_time_s"] == 0.0
    assert row["message"] == "map not made: ValueError: no room for a start"
    assert set(run_columns(())) <= set(row)  # every column of runs.csv, as a flown row has


# -- what a resume makes again (an executor that runs each job here, in order) -------------
class InProcess:
    """Runs every job in this process, in order, recording the map jobs and the
    flights it was given; ``lose`` names jobs it reports lost once (a worker that
    died making that map)."""

    def __init__(self, lose=()):
        self.maps: list[str] = []
        self.flights: list[str] = []
        self.lose = set(lose)

    def describe(self) -> str:
        return "this process"

    def close(self) -> None:
        pass

    def run(self, fn, jobs, on_result, on_lost, work_dir):
        from quadbug_mj.campaigns.execute import MapJob

        for j in jobs:
            (self.maps if isinstance(j, MapJob) else self.flights).append(j.job_id)
            if j.job_id in self.lose:
                self.lose.discard(j.job_id)
                on_lost(j, "the worker making it died (a test)")
                continue
            on_result(j, fn(j))


def _read_the_map(spec):
    """No flight: a 'reached' row if the flight's map file is there to read (an
    error row, through the campaign's own catch, if it is not)."""
    from quadbug_mj.campaigns.execute import error_row

    if spec.map_error:
        return error_row(spec, f"map not made: {spec.map_error}")
    return error_row(spec, "") | {"outcome": "reached", "message": f"{len(Path(spec.map_file).read_bytes())} B"}


def _stop(todo, done):
    raise KeyboardInterrupt  # after the map phase, before any flight


def test_a_resume_remakes_exactly_the_maps_that_failed_or_whose_file_is_gone(tmp_path):
    """Run 1 makes 4 generated maps (one lost: an error row in maps.csv, no file) and a
    map file edited to put its start inside its post (an error row, the file there), and stops
    before flying. Then a generated map's file is deleted and the map file mended. The
    resume makes those three again (the deleted one byte for byte: generation is
    seeded), not the two that stand, and flies all 6 flights on maps that are there:
    no error row."""
    fixme = tmp_path / "fixme.xml"
    fixme.write_text(TINY)
    c = campaign_from_options(maps=["gen:boxes", "gen:forest", str(fixme)], planners=["bug2"], seeds="3,8")
    fixme.write_text(TINY.replace('data="1 1 5"', 'data="2.75 1.1 5"'))  # edited since: the start in the post
    out = tmp_path / "c"
    first = InProcess(lose={"forest-0008"})
    with pytest.raises(KeyboardInterrupt):
        run_campaign(c, out, executor=first, flight_fn=_read_the_map, on_start=_stop)
    assert sorted(first.maps) == ["boxes-0003", "boxes-0008", "fixme", "forest-0003", "forest-0008"]
    assert not first.flights
    rows = {r["map"]: r for r in read_rows(out / "maps.csv")}
    assert "inside obstacle" in rows["fixme"]["error"] and rows["forest-0008"]["error"]
    maps_dir = out / "maps"
    made = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in maps_dir.glob("*.xml")}
    assert sorted(made) == ["boxes-0003.xml", "boxes-0008.xml", "forest-0003.xml"]  # the lost one never written
    (maps_dir / "boxes-0008.xml").unlink()
    fixme.write_text(TINY)

    again, notices = InProcess(), []
    res = run_campaign(c, out, executor=again, flight_fn=_read_the_map, on_notice=notices.append)
    assert sorted(again.maps) == ["boxes-0008", "fixme", "forest-0008"] and notices == []
    assert (maps_dir / "boxes-0008.xml").read_bytes() == made["boxes-0008.xml"][0]
    for name in ("boxes-0003.xml", "forest-0003.xml"):  # left as they were, not written again
        assert (maps_dir / name).stat().st_mtime_ns == made[name][1]
    assert res.flown_now == 6 and res.errors == 0 and len(again.flights) == 6
    assert {r["outcome"] for r in res.rows} == {"reached"}
    last = {r["map"]: r for r in read_rows(out / "maps.csv")}  # a map made again: its new row stands
    assert last["forest-0008"]["error"] == "" and last["fixme"]["error"] == ""
    assert last["fixme"]["reachable"] is True

    # a third run: everything made and flown, nothing made or flown again
    third, notices = InProcess(), []
    res = run_campaign(c, out, executor=third, flight_fn=_read_the_map, on_notice=notices.append)
    assert third.maps == [] and third.flights == [] and res.resumed == 6 and res.flown_now == 0
    # the three maps made again replaced their rows: one row a map, nothing to repair
    assert notices == [] and len((out / "maps.csv").read_text().splitlines()) == 1 + 5


def test_a_job_with_a_dot_in_its_id_that_kills_its_worker_is_named_and_lost_after_two_deaths(tmp_path):
    """LocalPool.run on its own: the job "paper.v2" (a map label from paper.v2.xml)
    kills its worker every time (up to 4, so that a pool that failed to name it would
    still end): it is named from its marker, reported lost after MAX_WORKER_LOSSES = 2
    deaths, and the other jobs' results arrive."""
    import functools

    import campaign_hooks as hooks
    from quadbug_mj.campaigns.execute import MAX_WORKER_LOSSES

    jobs = [hooks.Job("a"), hooks.Job("paper.v2"), hooks.Job("b")]
    fn = functools.partial(hooks.die_counted_upto, marker_dir=str(tmp_path), dying="paper.v2", upto=4)
    results, lost = {}, {}
    pool = LocalPool(2)
    try:
        pool.run(fn, jobs, lambda j, r: results.__setitem__(j.job_id, r),
                 lambda j, m: lost.__setitem__(j.job_id, m), tmp_path / "work")
    finally:
        pool.close()
    assert results == {"a": "a", "b": "b"}
    assert list(lost) == ["paper.v2"] and f"died {MAX_WORKER_LOSSES} times" in lost["paper.v2"]
    assert (tmp_path / "deaths").read_text().count("died") == MAX_WORKER_LOSSES == 2
    assert not (tmp_path / "work" / ".inflight").exists()  # its markers gone once every job ended


def test_ctrl_c_in_a_local_campaign_does_not_wait_for_the_flights_still_flying(tiny_map, tmp_path):
    """Two workers: one flight returns at once, the other is held for up to a minute.
    The interrupt raised on the first row ends run_campaign at once (the pool is let go
    without waiting; its held worker is released after the check)."""
    import functools

    import campaign_hooks as hooks

    c = campaign_from_options(maps=[str(tiny_map)], planners=["bug2"], seeds="0",
                              axes={"sensor_range_m": [0.3, 0.4]})
    release = tmp_path / "release"
    fn = functools.partial(hooks.hold_until, release=str(release), sensor_range_m=0.4)

    def interrupt(row):
        raise KeyboardInterrupt

    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_campaign(c, tmp_path / "out", executor=LocalPool(2), flight_fn=fn, progress=interrupt)
        # far under the minute the held flight would keep a waiting pool (a loaded machine: seconds)
        assert time.monotonic() - t0 < 20
    finally:
        release.write_text("go")
    assert len(read_rows(tmp_path / "out" / "runs.csv")) == 1  # the finished row kept


def test_a_task_dask_cannot_finish_is_reported_lost_and_the_others_arrive(tmp_path):
    distributed = pytest.importorskip("distributed", reason="the 'cluster' extra (dask[distributed])")
    import functools

    import campaign_hooks as hooks

    jobs = [hooks.Job("a"), hooks.Job("bad"), hooks.Job("b")]
    results, lost = {}, {}
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        DaskCluster(client=client).run(functools.partial(hooks.raise_for, failing="bad"), jobs,
                                       lambda j, r: results.__setitem__(j.job_id, r),
                                       lambda j, m: lost.__setitem__(j.job_id, m), tmp_path)
    assert results == {"a": "a", "b": "b"}
    assert lost == {"bad": "Dask could not finish this flight: RuntimeError: injected failure in bad"}


def test_a_flight_that_raises_is_an_error_row_timed_by_the_wall_clock(tmp_path):
    """A map file that is not there (no map error recorded: it vanished after the map
    phase): fly_flight's own catch makes the error row, and its wall time is the call's
    (between 0 and the time the test measured around it)."""
    from quadbug_mj.campaigns import fly_flight
    from quadbug_mj.campaigns.grid import FlightSpec

    spec = FlightSpec(map_label="m", family="file", map_file=str(tmp_path / "gone.xml"), seed=0, planner="bug2")
    t0 = time.perf_counter()
    row = fly_flight(spec)
    elapsed = time.perf_counter() - t0
    assert row["outcome"] == "error" and "gone.xml" in row["message"]
    assert 0.0 <= row["wall_time_s"] <= elapsed


def test_a_local_pool_describes_its_size_in_words():
    assert LocalPool(1).describe() == "a local pool of 1 process"
    assert LocalPool(3).describe() == "a local pool of 3 processes"


def test_a_dask_scheduler_is_reached_by_address_and_by_scheduler_file(tmp_path):
    """tcp://HOST:PORT and a scheduler file (.json, the address inside) both connect;
    close() closes a client it opened itself, not one it was given."""
    distributed = pytest.importorskip("distributed", reason="the 'cluster' extra (dask[distributed])")
    import json

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        sched = tmp_path / "scheduler.json"
        sched.write_text(json.dumps({"address": cluster.scheduler_address}))
        for where in (str(sched), cluster.scheduler_address):  # the file first: a mix-up fails at once
            dc = DaskCluster(where).open()
            assert dc._client.scheduler.address == cluster.scheduler_address
            assert dc.describe() == f"the Dask scheduler at {where}"
            dc.close()
            assert dc._client is None  # opened here: closed here
        with distributed.Client(cluster) as client:
            dc = DaskCluster(client=client)
            dc.close()
            assert client.status == "running"  # given: left open for its owner


def test_a_job_that_raises_in_a_local_pool_is_reported_lost_with_its_exception(tmp_path):
    """A job function that raises (or a result that cannot travel back): that job is
    reported lost with the exception's type and text; the others' results arrive."""
    import functools

    import campaign_hooks as hooks

    results, lost = {}, {}
    pool = LocalPool(2)
    try:
        pool.run(functools.partial(hooks.raise_for, failing="bad"),
                 [hooks.Job("a"), hooks.Job("bad"), hooks.Job("b")],
                 lambda j, r: results.__setitem__(j.job_id, r), lambda j, m: lost.__setitem__(j.job_id, m),
                 tmp_path / "work")
    finally:
        pool.close()
    assert results == {"a": "a", "b": "b"}
    assert lost == {"bad": "RuntimeError: injected failure in bad"}


def test_a_local_pool_of_two_flies_its_jobs_on_two_worker_processes(tmp_path):
    """Six jobs, no worker lost: they share the pool's two processes (at most two pids),
    not a fresh process each (as jobs under suspicion would get)."""
    import campaign_hooks as hooks

    pids = {}
    pool = LocalPool(2)
    try:
        pool.run(hooks.pid_of_worker, [hooks.Job(f"j{i}") for i in range(6)],
                 lambda j, r: pids.__setitem__(j.job_id, r), lambda j, m: None, tmp_path / "work")
    finally:
        pool.close()
    assert len(pids) == 6 and 1 <= len(set(pids.values())) <= 2


def test_a_local_pool_interrupted_once_runs_the_next_jobs(tmp_path):
    """An interrupt lets the pool go; the same LocalPool then starts a fresh one for
    the next run() (the map phase and the flights share it), not the one shut down."""
    import campaign_hooks as hooks

    def interrupt(job, result):
        raise KeyboardInterrupt

    pool = LocalPool(1)
    try:
        with pytest.raises(KeyboardInterrupt):
            pool.run(functools.partial(hooks.raise_for, failing="none"), [hooks.Job("a")], interrupt, lambda j, m: None, tmp_path / "w1")
        got = {}
        pool.run(functools.partial(hooks.raise_for, failing="none"), [hooks.Job("b"), hooks.Job("c")],
                 lambda j, r: got.__setitem__(j.job_id, r), lambda j, m: None, tmp_path / "w2")
    finally:
        pool.close()
    assert got == {"b": "b", "c": "c"}


def test_a_campaign_folder_is_made_with_its_missing_parents(tmp_path):
    with campaign_folder(tmp_path / "runs" / "2026" / "calm") as out:
        assert out.is_dir()
    assert (tmp_path / "runs" / "2026" / "calm").is_dir()
