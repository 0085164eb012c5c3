"""Figures (valid PNGs of the documented size) and Tables 2-3 (against the paper's
own numbers and against the results they are built from)."""

from __future__ import annotations

import csv
import io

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
