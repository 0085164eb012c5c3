"""Output folders a user can trust: checked paths, one run at a time, no leftovers.

The command line writes a flight's files into one folder (``--out``) and
optionally a copy of ``result.json`` elsewhere (``--json``). This module holds
the rules for those paths, applied before anything is flown:

* an output file that exists must be a regular file, not a symbolic link, FIFO,
  device or folder: such a path is refused (writing would replace the link with a
  plain file, block on a FIFO, or, as root, replace a device node). Links are
  refused rather than written through, so a run never writes outside the paths
  it names;
* a folder is locked for the run (``fcntl.flock`` on ``<folder>/.quadbug.lock``,
  released when the run ends, also when the process dies): a second run into a
  folder in use is refused, naming the other run's process id;
* files of the project's own names that an earlier run left there and this run
  did not write again (e.g. ``video.mp4`` beside a ``--no-video`` result) are
  removed at the end, and the run says so; any other file is kept and reported;
* an interrupted run (Ctrl-C) removes the temporaries (``.*.partial*``) and the
  files it had written itself, so the folder holds no half-run.

It also holds the result files' format. ``result.json`` is the summary (small,
whatever the flight's length); every per-period series is in ``series.npz``
beside it (:func:`write_series`; numpy's NPZ, deflated, float64 kept exact), and
``result.json`` names it::

    "series": {"file": "series.npz", "format": "npz", "rows": n,
               "keys": ["series/time_s", ..., "planner_series/scan_m", ...],
               "shapes": {"series/state": [n, 12], ...}, "sha256": "<of the file>"}

A key is ``group/name``: the group ``series`` holds :meth:`FlightResult.series_arrays
<quadbug_mj.mission.flight.FlightResult.series_arrays>` (``time_s``, ``state``, ``reference``,
``inputs``, ``thrusts_n``, ``controller_time_s``, ``saturated``); the others are the
result's ``*_series`` extras (a mission's ``planner_series``: ``scan_m``, ``mode``,
``m_line``; a disturbed world's ``disturbance_series``: ``wind_mps``, ``estimate``,
``covariance_pv`` (n, 6, 6), with the error-state filter ``attitude_sigma_rad`` and
``nis``, -1 in a period without a fix), each with one row per control period (``rows``). A relative
``file`` is beside the JSON; an absolute one (the ``--json`` copy) is where the run
wrote it. :func:`load_result` reads both files back into the dictionary that
``FlightResult.to_dict(series=True)`` gives, with numpy arrays for the series, and
refuses a missing, damaged or mismatched (SHA-256) series file.

Units: none. Frame: none.
"""

from __future__ import annotations

import dataclasses
import errno
import fcntl
import hashlib
import json
import os
import stat
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["LOCK_NAME", "OUTPUT_NAMES", "SERIES_NAME", "SERIES_FORMAT", "OutputPathError", "ResultFileError",
           "check_output_file", "OutputFolder", "summary_dict", "series_arrays", "write_series",
           "load_result", "flight_result"]

LOCK_NAME = ".quadbug.lock"
#: The series file beside result.json (module doc).
SERIES_NAME = "series.npz"
SERIES_FORMAT = "npz"
SERIES_COMPRESS_LEVEL = 1  # zlib's; see write_series
#: The files a flight writes into its folder (cli.fly_to_folder, plots.FIGURE_NAMES).
OUTPUT_NAMES = ("video.mp4", "path.png", "xyz.png", "angles.png", SERIES_NAME, "result.json")
#: The group of the flight's own records in series.npz (FlightResult.series_arrays).
_FLIGHT_GROUP = "series"


class OutputPathError(ValueError):
    """An output path that cannot be used; the message names the option and the fix."""


class ResultFileError(ValueError):
    """A result.json or its series.npz that cannot be read back; the message names the
    file and the fix."""


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISDIR, "a folder"), (stat.S_ISLNK, "a symbolic link")):
        if test(mode):
            return name
    return "not a regular file"


def check_output_file(path: Path, option: str) -> None:
    """OutputPathError unless ``path`` is absent or a regular file (not a link)."""
    try:
        st = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):  # absent (its folder is checked when made)
        return
    except OSError as exc:
        raise OutputPathError(f"{option} {path}: cannot be checked ({exc.strerror}); "
                              f"choose another path with {option}") from exc
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISREG(st.st_mode):
        raise OutputPathError(
            f"{option} {path} is {_kind(st.st_mode)}; quadbug writes only regular files and does not "
            f"follow links: remove it or choose another path with {option}")


class OutputFolder:
    """A locked output folder for one run (module doc).

    Use: ``folder = OutputFolder(path, option="--out"); folder.lock()``; after the
    run ``folder.finish(written_names)``, or ``folder.abandon()`` when interrupted.
    """

    def __init__(self, path: Path, option: str = "--out") -> None:
        self.path = Path(path)
        self.option = option
        self._fd: int | None = None
        self._t0_ns = 0

    def check_files(self, names: Iterable[str] = OUTPUT_NAMES) -> None:
        """Refuse an output name in the folder that is not a regular file."""
        for name in names:
            check_output_file(self.path / name, f"{self.option} (its {name})")

    def lock(self) -> None:
        """Take the folder's lock; OutputPathError naming the other run if it is in use."""
        lock_path = self.path / LOCK_NAME
        check_output_file(lock_path, f"{self.option} (its {LOCK_NAME})")
        for _ in range(3):  # the file may be unlinked by a finishing run between open and lock
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                other = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise OutputPathError(
                        f"{self.option} {self.path} is in use by another quadbug run (pid {other}); "
                        f"wait for it to finish or choose another folder with {self.option}") from None
                raise
            try:
                same = os.fstat(fd).st_ino == os.stat(lock_path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, str(os.getpid()).encode(), 0)
                self._fd = fd
                # the run's start on the filesystem's own clock (the lock's mtime, just
                # written): a file's mtime comes from that coarse clock, which can lag
                # time.time_ns() by a tick, so an output written right after the lock
                # could otherwise look older than the run (abandon)
                self._t0_ns = os.fstat(fd).st_mtime_ns
                return
            os.close(fd)
        raise OutputPathError(f"{self.option} {self.path}: could not take its lock; try again")

    def release(self) -> None:
        """Unlock without tidying the folder."""
        self._unlock()

    def _unlock(self) -> None:
        if self._fd is None:
            return
        try:
            os.unlink(self.path / LOCK_NAME)  # while holding it: the next run makes a new one
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def finish(self, written: Iterable[str]) -> tuple[list[str], list[str]]:
        """Remove the project's files that this run did not write again; unlock.

        Returns:
            (removed names, other names kept in the folder).
        """
        written = set(written)
        removed = []
        for name in OUTPUT_NAMES:
            p = self.path / name
            if name not in written and os.path.lexists(p):
                try:
                    p.unlink()
                    removed.append(name)
                except OSError:
                    pass
        kept = sorted(p.name for p in self.path.iterdir()
                      if p.name not in OUTPUT_NAMES and p.name != LOCK_NAME)
        self._unlock()
        return removed, kept

    def abandon(self) -> list[str]:
        """After an interrupt: remove temporaries and what this run wrote; unlock."""
        removed = []
        for p in list(self.path.iterdir()) if self.path.is_dir() else []:
            ours = p.name in OUTPUT_NAMES and p.is_file() and p.stat().st_mtime_ns >= self._t0_ns
            if ours or (p.name.startswith(".") and ".partial" in p.name):
                try:
                    p.unlink()
                    removed.append(p.name)
                except OSError:
                    pass
        self._unlock()
        return removed


# -- result files: result.json + series.npz (module doc) -------------------------------
def _is_series_group(key: str, value: Any) -> bool:
    return key.endswith("_series") and isinstance(value, dict)


def summary_dict(result) -> dict[str, Any]:
    """``result.to_dict(series=False)`` without the per-period ``*_series`` extras
    (they go to series.npz), with the sample time and the final 12-state (what
    :func:`flight_result` needs besides the series): JSON types, as small for an hour
    as for a minute."""
    extra = {k: v for k, v in result.extra.items() if not _is_series_group(k, v)}
    d = dataclasses.replace(result, extra=extra).to_dict(series=False)
    d["sample_time_s"] = result.sample_time_s
    d["final_state"] = result.final_state.tolist()
    return d


#: Keys of a read-back result that are FlightResult fields or derived figures, not extras.
_NOT_EXTRA = frozenset({"outcome", "message", "final_position", "sim_time_s", "wall_time_s", "realtime_factor",
                        "max_tracking_error_m", "max_tilt_deg", "saturation_count", "controller_ms",
                        "path_length_m", "contacts", "min_clearance_m", "sample_time_s", "final_state",
                        _FLIGHT_GROUP, "series_file"})


def flight_result(d: dict[str, Any]):
    """The :class:`~quadbug_mj.mission.flight.FlightResult` of a result read back with
    :func:`load_result` (so the figures of :mod:`quadbug_mj.outputs.plots` can be drawn from
    the files); everything that is not a summary figure or a flight series goes to
    ``extra``, as a mission put it there. No predictions (they are not written)."""
    from quadbug_mj.mission.flight import FlightResult, Outcome

    missing = [k for k in ("outcome", "sample_time_s", "final_state", "series_file") if k not in d]
    if missing:
        raise ResultFileError(f"a result without {missing} cannot be rebuilt into a FlightResult; give "
                              "load_result(folder) of a folder this version of 'quadbug fly' wrote")
    s = d[_FLIGHT_GROUP]
    extra = {k: v for k, v in d.items() if k not in _NOT_EXTRA}
    for key, value in extra.items():  # strings as the mission keeps them: a list (the planner's modes)
        if _is_series_group(key, value):
            extra[key] = {k: v.tolist() if v.dtype.kind == "U" else v for k, v in value.items()}
    return FlightResult(
        outcome=Outcome(d["outcome"]), message=d.get("message", ""), sample_time_s=float(d["sample_time_s"]),
        times_s=s["time_s"], states=s["state"], references=s["reference"], inputs=s["inputs"],
        thrusts_n=s["thrusts_n"], controller_time_s=s["controller_time_s"], saturated=s["saturated"],
        predictions=None, final_state=np.asarray(d["final_state"], float), wall_time_s=float(d["wall_time_s"]),
        contacts=int(d["contacts"]), min_clearance_m=d.get("min_clearance_m"), extra=extra)


def _as_array(key: str, value: Any) -> np.ndarray:
    if isinstance(value, (list, tuple)) and (not value or isinstance(value[0], str)):
        a = np.array(value, dtype=str)  # e.g. the planner's modes; '<U1' when empty
    else:
        a = np.asarray(value)
    if a.dtype == object or a.ndim == 0:
        raise ValueError(f"series {key!r} is not an array of numbers or strings "
                         f"(dtype {a.dtype}, shape {a.shape}); NPZ stores such arrays only")
    return a


def series_arrays(result) -> dict[str, np.ndarray]:
    """Every per-period series of ``result`` under its series.npz key ``group/name``."""
    out = {f"{_FLIGHT_GROUP}/{k}": np.asarray(v) for k, v in result.series_arrays().items()}
    for group, series in result.extra.items():
        if _is_series_group(group, series):
            for name, value in series.items():
                out[f"{group}/{name}"] = _as_array(f"{group}/{name}", value)
    return out


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_series(path: Path, arrays: dict[str, np.ndarray], rows: int) -> dict[str, Any]:
    """Write ``arrays`` to the NPZ file ``path`` atomically (a ``.<name>.partial``
    temporary renamed over it: a reader sees the old file or the whole new one).

    Args:
        path: where (normally ``<folder>/series.npz``).
        arrays: key ``group/name`` -> array (:func:`series_arrays`).
        rows: the control periods of the flight (each group's first dimension).

    Returns:
        The descriptor for result.json's ``series`` (module doc); ``file`` is the
        name, beside the JSON.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial")
    try:
        # numpy's NPZ (a zip of .npy members, what np.savez_compressed writes), deflated at
        # level 1: about half the time of savez_compressed's level 6 for 2 % more bytes
        # (float64 series compress little at any level)
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED, compresslevel=SERIES_COMPRESS_LEVEL) as zf:
            for key, a in arrays.items():
                with zf.open(f"{key}.npy", "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, np.asanyarray(a), allow_pickle=False)
        digest = _sha256(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    return {"file": path.name, "format": SERIES_FORMAT, "rows": int(rows), "keys": list(arrays),
            "shapes": {k: list(a.shape) for k, a in arrays.items()}, "sha256": digest}


def _result_json_path(path: Path) -> Path:
    path = Path(path)
    return path / "result.json" if path.is_dir() else path


def load_result(path: str | Path, *, series: bool = True) -> dict[str, Any]:
    """A result read back: ``path`` is a ``quadbug fly`` output folder or a result JSON
    (the folder's or a ``--json`` copy).

    Returns:
        The JSON as a dictionary; with ``series``, its ``series`` and ``*_series``
        entries hold the arrays of series.npz (as ``FlightResult.to_dict(series=True)``
        lays them out, numpy arrays instead of lists) and ``series_file`` the
        descriptor with the resolved ``path``. A result.json of the all-JSON form
        (before series.npz) is read too, its lists turned into arrays.

    Raises:
        ResultFileError: result.json missing or not JSON; its series file missing,
            not a regular file, damaged or another run's (SHA-256), or holding other
            keys or shapes than result.json says. The message names the file and the fix.
    """
    jpath = _result_json_path(path)
    try:
        d = json.loads(jpath.read_text())
    except FileNotFoundError:
        raise ResultFileError(f"{jpath}: no such result file; give a folder that 'quadbug fly --out' wrote "
                              "or its result.json") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultFileError(f"{jpath} cannot be read as JSON ({exc}); fly again to rewrite it") from exc
    if not isinstance(d, dict) or "series" not in d:
        raise ResultFileError(f"{jpath} is not a quadbug result (no 'series' entry); give the result.json "
                              "that 'quadbug fly' wrote")
    if not series:
        return d
    desc = d["series"]
    if desc is None:
        raise ResultFileError(f"{jpath} has no time series: its run could not write {SERIES_NAME} "
                              f"(output_errors: {d.get('output_errors')}); fly again")
    if not isinstance(desc, dict):
        raise ResultFileError(f"{jpath}: 'series' is {type(desc).__name__}, not a series descriptor; "
                              "fly again to rewrite it")
    if "file" not in desc:  # the all-JSON form: lists in place
        for key, value in list(d.items()):
            if key == _FLIGHT_GROUP or _is_series_group(key, value):
                d[key] = {k: _as_array(f"{key}/{k}", v) for k, v in value.items()}
        return d
    arrays = _read_series(jpath, desc)
    groups: dict[str, dict[str, np.ndarray]] = {}
    for key in desc["keys"]:
        group, name = key.split("/", 1)
        groups.setdefault(group, {})[name] = arrays[key]
    d.update(groups)
    d.setdefault(_FLIGHT_GROUP, {})
    d["series_file"] = dict(desc, path=str(_series_path(jpath, desc)))
    return d


def _series_path(jpath: Path, desc: dict[str, Any]) -> Path:
    p = Path(desc["file"])
    return p if p.is_absolute() else jpath.parent / p


def _read_series(jpath: Path, desc: dict[str, Any]) -> dict[str, np.ndarray]:
    """The arrays of the series file ``desc`` names, checked against it."""
    if desc.get("format") != SERIES_FORMAT or not isinstance(desc.get("keys"), list):
        raise ResultFileError(f"{jpath}: series format {desc.get('format')!r} with keys "
                              f"{type(desc.get('keys')).__name__}; this version reads "
                              f"{SERIES_FORMAT!r} with a key list: fly again to rewrite it")
    spath = _series_path(jpath, desc)
    fix = (f"keep {spath.name} beside the result.json it was written with (or fly again)"
           if not Path(desc["file"]).is_absolute() else "fly again, or restore that folder")
    try:
        st = os.stat(spath)
    except FileNotFoundError:
        raise ResultFileError(f"{spath}: the series file {jpath.name} names is missing; {fix}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ResultFileError(f"{spath} is {_kind(st.st_mode)}, not the series file {jpath.name} names; {fix}")
    if _sha256(spath) != desc.get("sha256"):
        raise ResultFileError(f"{spath} does not belong to {jpath} (its SHA-256 differs: another run's "
                              f"series or a damaged file); {fix}")
    try:
        with np.load(spath, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise ResultFileError(f"{spath} cannot be read as NPZ ({exc}); {fix}") from exc
    want, have = list(desc["keys"]), sorted(arrays)
    if sorted(want) != have:
        raise ResultFileError(f"{spath} holds the series {have}, {jpath.name} names {sorted(want)}; {fix}")
    shapes = desc.get("shapes") or {}
    for k in want:
        if k in shapes and list(arrays[k].shape) != list(shapes[k]):
            raise ResultFileError(f"{spath}: series {k!r} has shape {list(arrays[k].shape)}, "
                                  f"{jpath.name} says {shapes[k]}; {fix}")
    return arrays
