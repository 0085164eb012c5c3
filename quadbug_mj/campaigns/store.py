"""A campaign's folder: runs.csv (one row per flight), maps.csv (one row per map)
and maps/ (every generated map), written so that the campaign can resume.

Rows are appended and flushed as flights finish, so an interrupted campaign
keeps every finished row. Reading back drops a torn last line (a process killed
while writing) and rewrites the file without it; a folder whose runs.csv has
other columns (another campaign's) is refused.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Any, Iterable, Sequence

__all__ = ["RUN_COLUMNS_HEAD", "RUN_COLUMNS_TAIL", "MAP_COLUMNS", "run_columns", "CsvStore", "check_runs_file", "read_rows",
           "parse_value"]

RUN_COLUMNS_HEAD = ("run_id", "map", "family", "planner", "seed")
RUN_COLUMNS_TAIL = ("outcome", "reachable", "marginal", "shortest_path_m", "path_length_m", "path_ratio",
                    "final_error_m", "contacts", "min_clearance_m", "max_tilt_deg", "arrival_radius_m",
                    "goal_first_entered_s", "hold_error_max_m", "hold_mean_speed_mps", "sim_time_s",
                    "wall_time_s", "map_file", "message")
MAP_COLUMNS = ("map", "family", "seed", "map_file", "reachable", "marginal", "shortest_path_m", "straight_m",
               "error")
_INTS = {"seed", "contacts"}
_TEXT = {"run_id", "map", "family", "planner", "outcome", "map_file", "message", "error", "follow"}


def run_columns(axis_names: Sequence[str]) -> tuple[str, ...]:
    """runs.csv's columns for a campaign sweeping ``axis_names``."""
    return RUN_COLUMNS_HEAD + tuple(axis_names) + RUN_COLUMNS_TAIL


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)  # repr: round-trips exactly; inf as 'inf'
    return " ".join(str(v).split())  # one line


def parse_value(column: str, text: str) -> Any:
    """A runs.csv / maps.csv cell back to Python: '' -> None, true/false -> bool,
    numbers -> int or float (inf allowed), text columns as they are."""
    if column in _TEXT:
        return text
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text) if column in _INTS else float(text)
    except ValueError:  # a text column this module does not know (a future axis)
        return text


def read_rows(path: Path, columns: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Complete rows of a CSV written by :class:`CsvStore`, parsed (:func:`parse_value`)."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        cols = reader.fieldnames or []
        out = []
        for r in reader:
            if None in r or any(r.get(c) is None for c in cols):
                continue  # a torn line
            out.append({c: parse_value(c, r[c]) for c in cols})
    return out


def check_runs_file(path: Path, columns: Sequence[str]) -> None:
    """ValueError if ``path`` exists with a header other than ``columns``."""
    path = Path(path)
    if path.exists() and path.stat().st_size > 0:
        with open(path, newline="") as f:
            header = next(csv.reader(f), [])
        if tuple(header) != tuple(columns):
            raise ValueError(f"{path} was written by another campaign (columns {header}, this one "
                             f"needs {list(columns)}); give another --out folder or delete it")


class CsvStore:
    """Append-only CSV with a fixed header, resumable.

    Args:
        path: the file; created with its header if missing.
        columns: the header. An existing file must have exactly these columns.
        key: the column that identifies a row (resume matches on it).

    Raises:
        ValueError: an existing file with other columns (names both, and the fix).
    """

    def __init__(self, path: Path, columns: Sequence[str], key: str) -> None:
        self.path, self.columns, self.key = Path(path), tuple(columns), key
        self.rows: dict[str, dict[str, Any]] = {}
        if self.path.exists() and self.path.stat().st_size > 0:
            check_runs_file(self.path, self.columns)
            with open(self.path, newline="") as f:
                n_lines = sum(1 for _ in csv.reader(f)) - 1
            for r in read_rows(self.path):
                self.rows[str(r[key])] = r
            if len(self.rows) != n_lines:  # torn or duplicate lines: rewrite the good ones
                self._rewrite()
        else:
            self._rewrite()
        self._f = open(self.path, "a", newline="")
        self._w = csv.writer(self._f)

    def _rewrite(self) -> None:
        tmp = self.path.with_name(f".{self.path.name}.partial")
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.columns)
            for r in self.rows.values():
                w.writerow([_fmt(r.get(c)) for c in self.columns])
        os.replace(tmp, self.path)

    def __contains__(self, key: str) -> bool:
        return key in self.rows

    def append(self, row: dict[str, Any]) -> None:
        """Write one row and flush it (the row is on disk when this returns)."""
        missing = [c for c in self.columns if c not in row]
        if missing:
            raise ValueError(f"row for {self.path.name} lacks {missing}")
        self._w.writerow([_fmt(row[c]) for c in self.columns])
        self._f.flush()
        self.rows[str(row[self.key])] = {c: parse_value(c, _fmt(row[c])) for c in self.columns}

    def extend(self, rows: Iterable[dict[str, Any]]) -> None:
        for r in rows:
            self.append(r)

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
