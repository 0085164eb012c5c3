"""Figures (valid PNGs of the documented size) and Tables 2-3 (against the paper's
own numbers and against the results they are built from)."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
from PIL import Image

from quadbug_mj.outputs import plots
from quadbug_mj.outputs import tables
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission


@pytest.fixture(scope="module")
def flights():
    """Both planners on paper-2 for 4 s (a hit each): enough to draw every figure."""
    out = []
    for planner in ("bug2", "online-bug2"):
        m = prepare_mission("paper-2", MissionSettings(planner=planner, max_time_s=4.0))
        out.append((m, m.fly()))
    return out


def _check_png(path):
    assert path.is_file()
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.size == plots.FIGURE_SIZE_PX  # (1200, 900)
        im.verify()
    import matplotlib.image
    arr = matplotlib.image.imread(path)
    assert arr.shape[:2] == (900, 1200)
    assert arr[..., :3].std() > 0.01  # something is drawn


def test_flight_figures_are_pngs_of_the_documented_size(flights, tmp_path):
    mission, result = flights[0]
    paths = plots.flight_figures(result, mission.map_spec, tmp_path)
    assert set(paths) == {"path", "xyz", "angles"}
    assert {p.name for p in paths.values()} == set(plots.FIGURE_NAMES.values())
    for p in paths.values():
        _check_png(p)


def test_comparison_figure(flights, tmp_path):
    p = plots.comparison_figure([r for _, r in flights], flights[0][0].map_spec, tmp_path / "c.png")
    _check_png(p)


def test_paper_tables_are_consistent_with_themselves():
    """Table 3 of the paper is the norm of Table 2's error with z desired = 5 (not
    the printed 9), except scenario 2 with Bug2 (documented in PAPER_NOTES)."""
    for m, p in tables.PAPER_RESULTS.items():
        for planner, final in p["final"].items():
            err = float(np.linalg.norm(np.subtract(final, p["desired"])))
            if (m, planner) == ("paper-2", "bug2"):
                assert abs(err - 0.0101) < 5e-5 and p["error_m"][planner] == 0.1073
                continue
            assert err == pytest.approx(p["error_m"][planner], abs=6e-5), (m, planner)
    assert tables.PAPER_RESULTS["paper-1"]["desired_printed"][2] == 9.0
    assert tables.PAPER_RESULTS["paper-3"]["desired_printed"][2] == 9.0
    assert any("z desired = 9" in n for n in tables.PAPER_NOTES)


def test_tables_follow_the_results(flights, tmp_path):
    dicts = [r.to_dict(series=False) for _, r in flights]
    paths = tables.write_tables(dicts, tmp_path)
    assert set(paths) == {"table2.md", "table2.csv", "table3.md", "table3.csv"}
    t2 = list(csv.DictReader(io.StringIO(paths["table2.csv"].read_text())))
    assert [r["axis"] for r in t2] == ["x", "y", "z"]
    by = {d["planner"]: d for d in dicts}
    for i, row in enumerate(t2):
        assert float(row["desired_m"]) == by["bug2"]["goal"][i]
        assert float(row["final_bug2_m"]) == by["bug2"]["final_position"][i]
        assert float(row["final_online_bug2_m"]) == by["online-bug2"]["final_position"][i]
        assert float(row["paper_final_bug2_m"]) == tables.PAPER_RESULTS["paper-2"]["final"]["bug2"][i]
    t3 = list(csv.DictReader(io.StringIO(paths["table3.csv"].read_text())))
    assert [r["planner"] for r in t3] == ["bug2", "online-bug2"]
    for row in t3:
        d = by[row["planner"]]
        assert row["outcome"] == d["outcome"] == "timeout"
        assert float(row["final_error_m"]) == d["final_error_m"]
        assert float(row["path_length_m"]) == d["path_length_m"]
        assert float(row["flight_time_s"]) == d["sim_time_s"]
        assert float(row["peak_tilt_deg"]) == d["max_tilt_deg"]
        assert int(row["contacts"]) == d["contacts"]
        assert float(row["controller_median_ms"]) == d["controller_ms"]["median"]
        assert float(row["paper_error_m"]) == tables.PAPER_RESULTS["paper-2"]["error_m"][row["planner"]]
    md = paths["table3.md"].read_text()
    assert md.count("\n| Second | paper-2 |") == 2 and "0.1073" in md
    assert "z desired = 9" in paths["table2.md"].read_text()


def test_markdown_table_shape():
    md = tables.markdown_table([{"a": 1, "b": 0.5}, {"a": 2}], ("a", "b"))
    lines = md.strip().splitlines()
    assert lines[0] == "| a | b |" and lines[2] == "| 1 | 0.5000 |" and lines[3] == "| 2 |  |"


# -- the tables from hand-made result dictionaries (no flight) ------------------------
def _result(m, planner, *, goal=(9.0, 9.0, 5.0), final=(8.5, 8.25, 5.125), **kw):
    d = {"map": m, "planner": planner, "goal": list(goal), "final_position": list(final),
         "outcome": "reached", "final_error_m": 0.123456, "path_length_m": 14.56789,
         "sim_time_s": 31.46, "max_tilt_deg": 12.349, "contacts": 0,
         "controller_ms": {"median": 0.12345, "p99": 1.5}}
    d.update(kw)
    return d


def test_the_papers_desired_positions_are_the_maps_goals():
    """A second source for Table 2's desired column: each paper map's own goal (its
    MJCF), and the printed column differs from it only in the z of scenarios 1 and 3."""
    from quadbug_mj.maps.loading import load_map

    for m, p in tables.PAPER_RESULTS.items():
        assert tuple(load_map(m).goal_xyz) == p["desired"], m
        assert p["desired_printed"][:2] == p["desired"][:2]
    assert tables.PAPER_RESULTS["paper-2"]["desired_printed"] == tables.PAPER_RESULTS["paper-2"]["desired"]


def test_table_rows_order_the_paper_maps_first_then_the_others_and_the_planners():
    """Maps: the paper's (in order) before any other (sorted); planners: Bug2,
    online-Bug2, then any plug-in (sorted). A map flown by one planner leaves the
    other's final empty in Table 2; a map of ours has no paper values."""
    results = [_result("zeta", "bug2"), _result("alpha", "online-bug2", goal=(1.0, 2.0, 3.0)),
               _result("paper-3", "wall-follow"), _result("paper-3", "online-bug2"),
               _result("paper-3", "bug2"), _result("paper-1", "bug2"), _result("paper-3", "a-plugin")]
    t3 = tables.table3_rows(results)
    assert [(r["map"], r["planner"]) for r in t3] == [
        ("paper-1", "bug2"), ("paper-3", "bug2"), ("paper-3", "online-bug2"), ("paper-3", "a-plugin"),
        ("paper-3", "wall-follow"), ("alpha", "online-bug2"), ("zeta", "bug2")]
    assert [r["scenario"] for r in t3][:2] == ["First", "Third"] and t3[-1]["scenario"] == ""
    assert t3[1]["paper_error_m"] == 0.1212 and t3[2]["paper_error_m"] == 0.0599
    assert t3[3]["paper_error_m"] is None and t3[-1]["paper_error_m"] is None
    r = t3[0]
    assert (r["final_error_m"], r["path_length_m"], r["flight_time_s"], r["peak_tilt_deg"], r["contacts"],
            r["controller_median_ms"], r["controller_p99_ms"]) == (0.123456, 14.56789, 31.46, 12.349, 0,
                                                                   0.12345, 1.5)
    t2 = tables.table2_rows(results)
    assert [(r["map"], r["axis"]) for r in t2] == [(m, a) for m in ("paper-1", "paper-3", "alpha", "zeta")
                                                   for a in "xyz"]
    alpha = [r for r in t2 if r["map"] == "alpha"]
    assert [r["desired_m"] for r in alpha] == [1.0, 2.0, 3.0]
    assert [r["final_online_bug2_m"] for r in alpha] == [8.5, 8.25, 5.125]
    assert all(r["final_bug2_m"] is None and r["paper_final_bug2_m"] is None
               and r["paper_desired_printed_m"] is None for r in alpha)
    p1 = [r for r in t2 if r["map"] == "paper-1"]
    assert [r["paper_desired_printed_m"] for r in p1] == [2.0, 9.0, 9.0]
    assert [r["paper_final_online_bug2_m"] for r in p1] == [1.9802, 8.8824, 4.9992]
    assert all(r["final_online_bug2_m"] is None for r in p1)  # flown by Bug2 only


def test_table3_markdown_rounds_each_column_as_documented(tmp_path):
    """Path length and flight time to 2 decimals, tilt to 1, controller times to 3,
    the errors to 4; a count as a whole number, a missing value empty, an infinite
    one as 'inf'; the CSV keeps every digit (repr)."""
    r = _result("paper-2", "bug2", final_error_m=math.inf, contacts=3, controller_ms=None)
    paths = tables.write_tables([r], tmp_path)
    row = next(line for line in paths["table3.md"].read_text().splitlines() if line.startswith("| Second"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == ["Second", "paper-2", "bug2", "reached", "inf", "0.1073", "14.57", "31.46", "12.3", "3",
                     "", ""]
    csv_row = list(csv.DictReader(io.StringIO(paths["table3.csv"].read_text())))[0]
    assert csv_row["path_length_m"] == "14.56789" and csv_row["peak_tilt_deg"] == "12.349"
    assert csv_row["final_error_m"] == "inf" and csv_row["controller_median_ms"] == ""
    r2 = _result("paper-2", "bug2")
    row = next(line for line in tables.markdown_table(
        tables.table3_rows([r2]), tables.TABLE3_COLUMNS,
        column_digits=tables._TABLE3_DIGITS).splitlines() if line.startswith("| Second"))
    assert "| 0.1235 |" in row and "| 0.123 | 1.500 |" in row
    assert tables._fmt(True) == "True" and tables._fmt(7) == "7" and tables._fmt("x") == "x"
