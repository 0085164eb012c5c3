"""The paper's Tables 2 and 3 from our flights, beside the paper's own numbers.

* Table 2: desired and final position per axis, per scenario and planner.
* Table 3: the final error norm ||final - goal||, extended with path length,
  flight (simulated) time, peak tilt, contacts and the controller's time per step
  (median and 99th percentile, ms).

Both as Markdown (``table2.md``, ``table3.md``) and CSV (``table2.csv``,
``table3.csv``), built from result dictionaries: ``FlightResult.to_dict()`` or the
``result.json`` files that ``quadbug fly`` writes (so tables can be rebuilt
from the files). The paper's values are in :data:`PAPER_RESULTS`; see
:data:`PAPER_NOTES` for what is odd in them.

Units: metres, seconds, degrees, milliseconds.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["PAPER_RESULTS", "PAPER_NOTES", "SCENARIO_NAMES", "PLANNER_ORDER", "table2_rows",
           "table3_rows", "TABLE2_COLUMNS", "TABLE3_COLUMNS", "markdown_table", "csv_table",
           "write_tables"]

PLANNER_ORDER = ("bug2", "online-bug2")
SCENARIO_NAMES = {"paper-1": "First", "paper-2": "Second", "paper-3": "Third"}

#: The paper's Tables 2 and 3 as printed (section 4). ``desired_printed`` is
#: Table 2's "desired position" column; ``desired`` is the scenario of section 3.
PAPER_RESULTS: dict[str, dict[str, Any]] = {
    "paper-1": {
        "desired": (2.0, 9.0, 5.0), "desired_printed": (2.0, 9.0, 9.0),
        "final": {"bug2": (1.9701, 8.8830, 4.9988), "online-bug2": (1.9802, 8.8824, 4.9992)},
        "error_m": {"bug2": 0.1208, "online-bug2": 0.1193},
    },
    "paper-2": {
        "desired": (9.0, 9.0, 5.0), "desired_printed": (9.0, 9.0, 5.0),
        "final": {"bug2": (8.9929, 8.9929, 5.0012), "online-bug2": (8.9945, 8.9936, 4.9985)},
        "error_m": {"bug2": 0.1073, "online-bug2": 0.0086},
    },
    "paper-3": {
        "desired": (9.0, 2.0, 5.0), "desired_printed": (9.0, 2.0, 9.0),
        "final": {"bug2": (8.9686, 2.1170, 5.0043), "online-bug2": (8.9858, 2.0582, 5.0021)},
        "error_m": {"bug2": 0.1212, "online-bug2": 0.0599},
    },
}

PAPER_NOTES = (
    "The paper's Table 2 prints z desired = 9 for scenarios 1 and 3, where its text "
    "(section 3) flies at z = 5 and every final z is about 5.00; the errors of its "
    "Table 3 follow from z = 5, so 5 is used here (the printed value is in the "
    "'paper desired (printed)' column).",
    "The paper's Table 3 gives 0.1073 m for scenario 2 with Bug2, while its Table 2 "
    "position (8.9929, 8.9929, 5.0012) is 0.0101 m from the goal (9, 9, 5).",
    "The paper reports only positions and errors; path length, flight time, tilt, "
    "contacts and controller time are ours.",
)

TABLE2_COLUMNS = ("scenario", "map", "axis", "desired_m", "paper_desired_printed_m",
                  "final_bug2_m", "paper_final_bug2_m",
                  "final_online_bug2_m", "paper_final_online_bug2_m")
_TABLE2_HEADERS = ("scenario", "map", "axis", "desired (m)", "paper desired (printed)",
                   "final, Bug2 (m)", "paper, Bug2", "final, online-Bug2 (m)", "paper, online-Bug2")

TABLE3_COLUMNS = ("scenario", "map", "planner", "outcome", "final_error_m", "paper_error_m",
                  "path_length_m", "flight_time_s", "peak_tilt_deg", "contacts",
                  "controller_median_ms", "controller_p99_ms")
_TABLE3_HEADERS = ("scenario", "map", "planner", "outcome", "final error (m)", "paper error (m)",
                   "path length (m)", "flight time (s)", "peak tilt (deg)", "contacts",
                   "controller median (ms)", "controller p99 (ms)")


_TABLE3_DIGITS = {"path_length_m": 2, "flight_time_s": 2, "peak_tilt_deg": 1,
                  "controller_median_ms": 3, "controller_p99_ms": 3}


def _index(results: Iterable[Mapping[str, Any]]) -> dict[tuple[str, str], Mapping[str, Any]]:
    out = {}
    for r in results:
        out[(str(r["map"]), str(r["planner"]))] = r
    return out


def _maps(idx) -> list[str]:
    maps = sorted({m for m, _ in idx}, key=lambda m: (m not in PAPER_RESULTS, m))
    return maps


def table2_rows(results: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per map and axis (x, y, z): desired, ours and the paper's final."""
    idx = _index(results)
    rows = []
    for m in _maps(idx):
        paper = PAPER_RESULTS.get(m)
        any_r = next(r for (mm, _), r in idx.items() if mm == m)
        goal = any_r.get("goal")
        for i, axis in enumerate("xyz"):
            row: dict[str, Any] = {"scenario": SCENARIO_NAMES.get(m, ""), "map": m, "axis": axis,
                                   "desired_m": None if goal is None else float(goal[i]),
                                   "paper_desired_printed_m": paper["desired_printed"][i] if paper else None}
            for planner, key in (("bug2", "bug2"), ("online-bug2", "online_bug2")):
                r = idx.get((m, planner))
                row[f"final_{key}_m"] = None if r is None else float(r["final_position"][i])
                row[f"paper_final_{key}_m"] = paper["final"][planner][i] if paper else None
            rows.append(row)
    return rows


def table3_rows(results: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per map and planner: error and the extended figures."""
    idx = _index(results)
    rows = []
    for m in _maps(idx):
        paper = PAPER_RESULTS.get(m)
        planners = [p for p in PLANNER_ORDER if (m, p) in idx] + sorted(
            p for (mm, p) in idx if mm == m and p not in PLANNER_ORDER)
        for planner in planners:
            r = idx[(m, planner)]
            ctrl = r.get("controller_ms") or {}
            rows.append({
                "scenario": SCENARIO_NAMES.get(m, ""), "map": m, "planner": planner,
                "outcome": r.get("outcome"),
                "final_error_m": r.get("final_error_m"),
                "paper_error_m": paper["error_m"].get(planner) if paper else None,
                "path_length_m": r.get("path_length_m"),
                "flight_time_s": r.get("sim_time_s"),
                "peak_tilt_deg": r.get("max_tilt_deg"),
                "contacts": r.get("contacts"),
                "controller_median_ms": ctrl.get("median"),
                "controller_p99_ms": ctrl.get("p99"),
            })
    return rows


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.{digits}f}"
    return str(v)


def markdown_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str],
                   headers: Sequence[str] | None = None, *, digits: int = 4,
                   column_digits: Mapping[str, int] | None = None) -> str:
    """A GitHub Markdown table of ``rows`` (missing values empty); floats with
    ``digits`` decimals, or ``column_digits[column]``."""
    headers = list(headers or columns)
    cd = column_digits or {}
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join(" --- " for _ in headers) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c), cd.get(c, digits)) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def csv_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> str:
    """CSV with a header row; numbers at full precision (``repr``), missing empty."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float) else r[c])
                    for c in columns])
    return buf.getvalue()


def write_tables(results: Iterable[Mapping[str, Any]], out_dir: str | Path) -> dict[str, Path]:
    """Write table2.md/csv and table3.md/csv into ``out_dir``; returns the paths."""
    results = list(results)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t2, t3 = table2_rows(results), table3_rows(results)
    notes = "\n".join(f"- {n}" for n in PAPER_NOTES)
    md2 = ("# Table 2: desired and final position per axis\n\n"
           "Ours (MuJoCo) beside the paper's Table 2. Final position: where the vehicle "
           "settled at the goal (or where the flight ended; see Table 3's outcome).\n\n"
           + markdown_table(t2, TABLE2_COLUMNS, _TABLE2_HEADERS) + "\nNotes:\n\n" + notes + "\n")
    md3 = ("# Table 3: final position error, extended\n\n"
           "final error = ||final position - goal||; the paper's Table 3 beside it. "
           "Flight time is simulated time; peak tilt is the angle of the thrust axis from "
           "the vertical; controller time is the wall time of one PFC step.\n\n"
           + markdown_table(t3, TABLE3_COLUMNS, _TABLE3_HEADERS, column_digits=_TABLE3_DIGITS)
           + "\nNotes:\n\n" + notes + "\n")
    paths = {"table2.md": out / "table2.md", "table2.csv": out / "table2.csv",
             "table3.md": out / "table3.md", "table3.csv": out / "table3.csv"}
    paths["table2.md"].write_text(md2)
    paths["table2.csv"].write_text(csv_table(t2, TABLE2_COLUMNS))
    paths["table3.md"].write_text(md3)
    paths["table3.csv"].write_text(csv_table(t3, TABLE3_COLUMNS))
    return paths
