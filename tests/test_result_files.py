"""Results that scale (issue 13): the series in series.npz beside a small result.json,
read back exactly; bad series files refused by name; records that grow with the
time flown, not the time limit.

Independent references: the arrays of the in-memory FlightResult and its all-JSON
form (``to_dict(series=True)``, Python's float repr, exact); a flight with the records
reserved whole up front (the former layout); tracemalloc's count of what numpy
allocates (numpy reports its buffers to it, touched or not).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from quadbug_mj.outputs.gl_backend import configure_gl_backend

configure_gl_backend()

from quadbug_mj import cli

from quadbug_mj.cli import to_folder
from quadbug_mj import disturbances
from quadbug_mj.mission import flight
from quadbug_mj.outputs import plots
from quadbug_mj.mission import references  # noqa: E402
from quadbug_mj.mission import reference as mission_reference  # noqa: E402
from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController  # noqa: E402
from quadbug_mj.disturbances import DisturbanceSettings, PositionFixSettings, WindSettings  # noqa: E402
from quadbug_mj.sim.dynamics import QuadrotorModel  # noqa: E402
from quadbug_mj.mission.flight import FlightSettings, Outcome, fly  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission  # noqa: E402
from quadbug_mj.outputs.files import (OUTPUT_NAMES, SERIES_NAME, ResultFileError, load_result,  # noqa: E402
                                series_arrays, summary_dict, write_series)
from quadbug_mj.sim.plant import Plant  # noqa: E402

HOP = dict(goal_xyz=(3.0, 1.0, 5.0))  # paper-2's start (1, 1, 5), a 2 m hop: reached in ~4 s
# wind (a disturbance series) and a position fix flown on the Kalman estimate (estimate, covariance)
WORLD = DisturbanceSettings(seed=5, wind=WindSettings(speed_mps=2.5, from_deg=30.0, turbulence="light"),
                            position_fix=PositionFixSettings(noise_m=0.02))


def _no_figures(monkeypatch):
    """Figures as empty files (drawn and checked in test_outputs.py)."""
    def figures(result, map_spec, out_dir):
        p = Path(out_dir) / "path.png"
        p.write_bytes(b"")
        return {"path": p}
    monkeypatch.setattr(plots, "flight_figures", figures)


def _fly_to(out: Path, **settings):
    out.mkdir(parents=True, exist_ok=True)
    mission = prepare_mission("paper-2", MissionSettings(**settings))
    return to_folder.fly_to_folder(mission, out, video=False)


@pytest.fixture(scope="module")
def disturbed(tmp_path_factory):
    """One disturbed hop written by ``fly_to_folder``: (folder, FlightResult, dict returned)."""
    out = tmp_path_factory.mktemp("disturbed") / "o"
    mp = pytest.MonkeyPatch()
    _no_figures(mp)
    try:
        code, result, d = _fly_to(out, disturbances=WORLD, **HOP)
    finally:
        mp.undo()
    assert code == cli.EXIT_REACHED and result.outcome is Outcome.REACHED
    return out, result, d


# -- the files ---------------------------------------------------------------------------
def test_series_npz_reads_back_bit_for_bit(disturbed):
    out, result, d = disturbed
    back = load_result(out)
    n = len(result.times_s)
    assert n > 100 and back["series_file"]["rows"] == n
    mine = {"series": result.series_arrays(), **{g: result.extra[g] for g in ("planner_series",
                                                                             "disturbance_series")}}
    assert set(mine["disturbance_series"]) == {"wind_mps", "estimate", "covariance_pv", "attitude_sigma_rad",
                                               "nis"}
    assert set(back["series_file"]["keys"]) == {f"{g}/{k}" for g, s in mine.items() for k in s}
    for group, series in mine.items():
        for key, value in series.items():
            got = back[group][key]
            want = np.asarray(value)
            assert got.shape == want.shape and len(got) == n, (group, key)
            if want.dtype.kind == "U":  # the planner's modes
                assert got.tolist() == list(value)
            else:
                assert got.dtype == want.dtype and np.array_equal(got, want), (group, key)
    # the same numbers as the all-JSON form (Python's float repr round-trips exactly)
    old = json.loads(json.dumps(result.to_dict(series=True)))
    for group in mine:
        for key, lists in old[group].items():
            got = back[group][key]
            assert np.array_equal(got, np.asarray(lists, dtype=got.dtype)), (group, key)
    # the summary is the JSON written, unchanged by the read
    summary = json.loads((out / "result.json").read_text())
    assert set(back) == set(summary) | {"planner_series", "disturbance_series", "series_file"}
    for k, v in summary.items():
        if k != "series":
            assert back[k] == v, k


def test_figures_drawn_from_the_files_equal_those_of_the_flight(disturbed, tmp_path):
    """plots.flight_figures of the FlightResult rebuilt from result.json + series.npz:
    the same pixels as from the flight in memory, and the same summary figures."""
    import matplotlib.image

    from quadbug_mj.maps.loading import load_map
    from quadbug_mj.outputs.files import flight_result

    out, result, _ = disturbed
    back = load_result(out)
    rebuilt = flight_result(back)
    assert rebuilt.summary() == {k: back[k] for k in result.summary()}
    assert rebuilt.summary() | {"wall_time_s": 0} == result.summary() | {"wall_time_s": 0}
    assert rebuilt.extra["planner_series"]["mode"] == result.extra["planner_series"]["mode"]
    spec = load_map("paper-2")
    (tmp_path / "memory").mkdir()
    (tmp_path / "files").mkdir()
    a = plots.flight_figures(result, spec, tmp_path / "memory")
    b = plots.flight_figures(rebuilt, spec, tmp_path / "files")
    assert set(a) == set(b) == {"path", "xyz", "angles"}
    for key in a:
        pa, pb = matplotlib.image.imread(a[key]), matplotlib.image.imread(b[key])
        assert pa.shape == pb.shape and np.array_equal(pa, pb), key


def test_a_result_without_its_series_cannot_be_rebuilt(disturbed):
    from quadbug_mj.outputs.files import flight_result
    with pytest.raises(ResultFileError, match=r"without \['series_file'\] cannot be rebuilt"):
        flight_result(load_result(disturbed[0], series=False))


def _lists_longer_than(v, n: int) -> list:
    if isinstance(v, dict):
        return [x for y in v.values() for x in _lists_longer_than(y, n)]
    if isinstance(v, list):
        return ([len(v)] if len(v) > n else []) + [x for y in v for x in _lists_longer_than(y, n)]
    return []


def test_result_json_stays_small_as_the_flight_grows(tmp_path, monkeypatch):
    """Flights of 50 and 250 periods: result.json holds no list of a row a period
    (the longest is series.keys, one a series) and its size barely changes (numbers'
    digits, not rows), while series.npz grows with the rows."""
    _no_figures(monkeypatch)
    sizes = {}
    for seconds in (1.0, 5.0):
        out = tmp_path / f"s{seconds:g}"
        _, result, _ = _fly_to(out, disturbances=WORLD, max_time_s=seconds)
        d = json.loads((out / "result.json").read_text())
        n = len(result.times_s)
        assert n == round(seconds / 0.02) and d["series"]["rows"] == n
        assert _lists_longer_than(d, len(d["series"]["keys"])) == []
        assert not {"planner_series", "disturbance_series"} & set(d)
        sizes[seconds] = ((out / "result.json").stat().st_size, (out / SERIES_NAME).stat().st_size)
    (j1, s1), (j5, s5) = sizes[1.0], sizes[5.0]
    # a few numbers' digits and perhaps a planner event (~150 B): 5x the rows, not 5x the bytes
    assert abs(j5 - j1) < 1000
    assert s5 > 3 * s1


def test_json_copy_names_the_folders_series(disturbed, tmp_path, monkeypatch):
    _no_figures(monkeypatch)
    out, js = tmp_path / "o", tmp_path / "elsewhere" / "copy.json"
    code = cli.main(["fly", "paper-2", "--goal", "3", "1", "5", "--no-video", "-q", "--out", str(out),
                     "--json", str(js)])
    assert code == cli.EXIT_REACHED
    copy = json.loads(js.read_text())
    assert copy["series"]["file"] == os.path.abspath(out / SERIES_NAME)
    assert not (js.parent / SERIES_NAME).exists()  # no second copy of the series
    a, b = load_result(out), load_result(js)
    assert all(np.array_equal(a["series"][k], b["series"][k]) for k in a["series"])


def test_all_json_results_still_read(tmp_path):
    """A result.json of the old form (series as lists) reads back with arrays; an empty
    flight (0 periods) round-trips through series.npz too."""
    plant = Plant.from_vehicle()
    ctl = PredictiveFunctionalController(QuadrotorModel(plant.params), PfcSettings())
    r = fly(plant, ctl, references.hold((0.0, 0.0, 5.0)), FlightSettings(max_time_s=0.3))
    (tmp_path / "old.json").write_text(json.dumps(r.to_dict(series=True)))
    old = load_result(tmp_path / "old.json")
    for k, v in r.series_arrays().items():
        assert old["series"][k].dtype == v.dtype and np.array_equal(old["series"][k], v)
    empty = {"series/time_s": np.zeros(0), "planner_series/mode": np.array([], dtype=str),
             "series/state": np.zeros((0, 12))}
    desc = write_series(tmp_path / SERIES_NAME, empty, 0)
    (tmp_path / "result.json").write_text(json.dumps({"series": desc}))
    back = load_result(tmp_path)
    assert back["series"]["state"].shape == (0, 12) and back["planner_series"]["mode"].dtype.kind == "U"


# -- refusals ------------------------------------------------------------------------------
def _copy(disturbed, tmp_path) -> Path:
    out = tmp_path / "o"
    shutil.copytree(disturbed[0], out)
    return out


def _edit_json(out, **changes):
    d = json.loads((out / "result.json").read_text())
    d["series"] = None if changes.get("series", 1) is None else dict(d["series"], **changes)
    (out / "result.json").write_text(json.dumps(d))


def _npz_without(out, key):
    p = out / SERIES_NAME
    with np.load(p) as z:
        kept = {k: z[k] for k in z.files if k != key}
    d = json.loads((out / "result.json").read_text())
    d["series"] = write_series(p, kept, d["series"]["rows"]) | {"keys": d["series"]["keys"]}
    (out / "result.json").write_text(json.dumps(d))


def _rehash(out):
    from quadbug_mj.outputs.files import _sha256
    _edit_json(out, sha256=_sha256(out / SERIES_NAME))


def _another_runs(out, tmp_path):  # a valid NPZ, of another (10-period) flight
    arrays = {k: v[:10] for k, v in load_result(out)["series"].items()}
    write_series(out / SERIES_NAME, {f"series/{k}": v for k, v in arrays.items()}, 10)


# (id, damage(folder, tmp), message fragment with {npz} for the series file's path)
BAD = [
    ("missing", lambda o, t: (o / SERIES_NAME).unlink(),
     "{npz}: the series file result.json names is missing; keep series.npz beside the result.json"),
    ("truncated", lambda o, t: (o / SERIES_NAME).write_bytes((o / SERIES_NAME).read_bytes()[:1000]),
     "{npz} does not belong to"),
    ("another-runs", _another_runs, "{npz} does not belong to"),
    ("a-folder", lambda o, t: ((o / SERIES_NAME).unlink(), (o / SERIES_NAME).mkdir()),
     "{npz} is a folder, not the series file result.json names"),
    ("not-npz-but-hash-agrees", lambda o, t: ((o / SERIES_NAME).write_bytes(b"PK not a zip"), _rehash(o)),
     "{npz} cannot be read as NPZ"),
    ("a-key-missing", lambda o, t: _npz_without(o, "series/state"),
     "{npz} holds the series"),
    ("shape-disagrees", lambda o, t: _edit_json(o, shapes={"series/state": [3, 12]}),
     "{npz}: series 'series/state' has shape"),
    ("no-series-written", lambda o, t: _edit_json(o, series=None), "has no time series: its run could not write"),
    ("result-json-missing", lambda o, t: (o / "result.json").unlink(), "no such result file"),
    ("result-json-garbage", lambda o, t: (o / "result.json").write_text("{not json"), "cannot be read as JSON"),
    ("unknown-format", lambda o, t: _edit_json(o, format="parquet"), "series format 'parquet'"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_series_files_are_refused_by_name(case, disturbed, tmp_path):
    _, damage, fragment = case
    out = _copy(disturbed, tmp_path)
    damage(out, tmp_path)
    with pytest.raises(ResultFileError) as exc:
        load_result(out)
    assert fragment.format(npz=out / SERIES_NAME) in str(exc.value)
    if case[0] not in ("result-json-missing", "result-json-garbage"):  # the summary alone still reads
        assert load_result(out, series=False)["outcome"] == "reached"


def test_a_moved_folder_breaks_the_copy_with_a_clear_message(tmp_path, monkeypatch):
    _no_figures(monkeypatch)
    out, js = tmp_path / "o", tmp_path / "copy.json"
    assert cli.main(["fly", "paper-2", "--seconds", "0.4", "--no-video", "-q", "--out", str(out),
                     "--json", str(js)]) == cli.EXIT_NOT_REACHED
    out.rename(tmp_path / "moved")
    with pytest.raises(ResultFileError, match="the series file copy.json names is missing; fly again, or "
                                              "restore that folder"):
        load_result(js)
    assert load_result(tmp_path / "moved")["series_file"]["rows"] == 20  # the folder itself still reads


# -- the output guards -----------------------------------------------------------------------
def test_series_that_cannot_be_written_leaves_no_stale_series(tmp_path, monkeypatch, capsys):
    """An earlier run's pair in --out; this run's series.npz fails (disk full): exit 3,
    result.json says so (series null), the earlier series.npz is removed (it is not
    this result's), no temporary is left, and the reader refuses with the reason."""
    _no_figures(monkeypatch)
    out = tmp_path / "o"
    assert cli.main(["fly", "paper-2", "--seconds", "0.2", "--no-video", "-q", "--out", str(out)]) == 1
    old_sha = json.loads((out / "result.json").read_text())["series"]["sha256"]

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np.lib.format, "write_array", full)
    capsys.readouterr()
    code = cli.main(["fly", "paper-2", "--seconds", "0.4", "--no-video", "-q", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == cli.EXIT_INCOMPLETE
    assert "INCOMPLETE: series.npz: [Errno 28] No space left on device" in text
    assert "(an earlier run's, not written by this one): series.npz" in " ".join(text.split())
    assert sorted(p.name for p in out.iterdir()) == ["path.png", "result.json"]
    d = json.loads((out / "result.json").read_text())
    assert d["series"] is None and d["outputs"]["complete"] is False and d["sim_time_s"] == pytest.approx(0.4)
    assert old_sha  # (the earlier run had one)
    with pytest.raises(ResultFileError, match=r"has no time series: its run could not write series.npz "
                                              r"\(output_errors: \['series.npz: \[Errno 28\]"):
        load_result(out)


def test_interrupt_after_the_series_removes_it(tmp_path, monkeypatch, capsys):
    """Ctrl-C while result.json is written: the series.npz this run had written goes too."""
    _no_figures(monkeypatch)

    def interrupted(path, text):
        assert (path.parent / SERIES_NAME).is_file()  # written first
        raise KeyboardInterrupt

    monkeypatch.setattr(to_folder, "atomic_write_text", interrupted)
    out = tmp_path / "o"
    assert cli.main(["fly", "paper-2", "--seconds", "0.2", "--no-video", "-q", "--out", str(out)]) == 130
    assert not out.exists() or list(out.iterdir()) == []


def test_series_npz_is_an_output_name():
    assert SERIES_NAME in OUTPUT_NAMES and SERIES_NAME == "series.npz"


def test_series_write_is_atomic(tmp_path, monkeypatch):
    """A failure half-way through leaves the previous file intact and no temporary."""
    p = tmp_path / SERIES_NAME
    desc = write_series(p, {"series/time_s": np.arange(5.0)}, 5)
    before = p.read_bytes()
    calls, real = [], np.lib.format.write_array

    def fail_second(fh, a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(errno.EIO, "I/O error")
        real(fh, a, **k)

    monkeypatch.setattr(np.lib.format, "write_array", fail_second)
    with pytest.raises(OSError, match="I/O error"):
        write_series(p, {"series/time_s": np.arange(7.0), "series/state": np.zeros((7, 12))}, 7)
    assert p.read_bytes() == before and sorted(x.name for x in tmp_path.iterdir()) == [SERIES_NAME]
    (tmp_path / "result.json").write_text(json.dumps({"series": desc}))
    assert np.array_equal(load_result(tmp_path)["series"]["time_s"], np.arange(5.0))


def test_object_series_are_refused_when_written():
    r = flight.FlightResult(outcome=Outcome.TIMEOUT, message="", sample_time_s=0.02, times_s=np.zeros(2),
                            states=np.zeros((2, 12)), references=np.zeros((2, 4)), inputs=np.zeros((2, 4)),
                            thrusts_n=np.zeros((2, 4)), controller_time_s=np.zeros(2),
                            saturated=np.zeros(2, bool), predictions=None, final_state=np.zeros(12),
                            wall_time_s=0.0, contacts=0, min_clearance_m=None,
                            extra={"odd_series": {"things": [{"a": 1}, {"b": 2}]}, "n": 3})
    with pytest.raises(ValueError, match="series 'odd_series/things' is not an array of numbers or strings"):
        series_arrays(r)
    assert summary_dict(r)["n"] == 3 and "odd_series" not in summary_dict(r)


# -- records that grow ---------------------------------------------------------------------------
def _line_flight(**settings):
    plant = Plant.from_vehicle()
    ctl = PredictiveFunctionalController(QuadrotorModel(plant.params), PfcSettings())
    return fly(plant, ctl, references.line((0.0, 0.0, 5.0), (1.0, 1.0, 0.0), 1.0), FlightSettings(**settings))


def test_chunked_records_equal_records_reserved_up_front(monkeypatch):
    """75 periods with 7-row first chunks (grown 7 -> 14 -> 28 -> 56 -> 75) against the
    former layout (every row of the limit reserved first): the same arrays, bit for bit
    (the wall-clock controller times excepted), predictions included."""
    grown = []
    real = flight._grown

    def counting(records, rows):
        grown.append(rows)
        return real(records, rows)

    monkeypatch.setattr(flight, "_grown", counting)
    monkeypatch.setattr(flight, "RECORD_CHUNK_ROWS", 10 ** 9)
    whole = _line_flight(max_time_s=1.5, record_prediction=True)
    assert grown == []
    monkeypatch.setattr(flight, "RECORD_CHUNK_ROWS", 7)
    chunked = _line_flight(max_time_s=1.5, record_prediction=True)
    assert grown == [14, 28, 56, 75]
    assert len(chunked.times_s) == 75
    for name in ("times_s", "states", "references", "inputs", "thrusts_n", "saturated", "predictions",
                 "final_state"):
        a, b = getattr(whole, name), getattr(chunked, name)
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), name
    assert chunked.controller_time_s.shape == (75,) and (chunked.controller_time_s > 0).all()
    assert whole.summary() | {"wall_time_s": 0, "realtime_factor": 0, "controller_ms": 0} == \
        chunked.summary() | {"wall_time_s": 0, "realtime_factor": 0, "controller_ms": 0}


def test_disturbance_records_grow_and_equal_reserved_ones(monkeypatch):
    """The wind, estimate and covariance records with 16-row first chunks against
    records of the whole limit: the same series, bit for bit."""
    monkeypatch.setattr(disturbances, "RECORD_CHUNK_ROWS", 10 ** 9)
    whole = prepare_mission("paper-2", MissionSettings(max_time_s=2.0, disturbances=WORLD))
    a = whole.fly()
    monkeypatch.setattr(disturbances, "RECORD_CHUNK_ROWS", 16)
    chunked = prepare_mission("paper-2", MissionSettings(max_time_s=2.0, disturbances=WORLD))
    assert len(chunked.disturbed.wind_mps) == 16 and len(chunked.disturbed.estimates) == 16
    assert len(whole.disturbed.estimates) == 102  # max_steps: the limit's periods + 2
    b = chunked.fly()
    # 16 -> 32 -> 64 -> 102 (capped at max_steps)
    assert len(chunked.disturbed.estimates) == len(chunked.disturbed.wind_mps) == 102
    assert len(b.times_s) == 100
    for key in ("wind_mps", "estimate", "covariance_pv", "attitude_sigma_rad", "nis"):
        x, y = a.extra["disturbance_series"][key], b.extra["disturbance_series"][key]
        assert x.shape[0] == 100 and np.array_equal(x, y), key
    assert np.array_equal(a.states, b.states)


def test_planner_records_grow_and_equal_reserved_ones(monkeypatch):
    """The scans, modes and m-lines with 16-row first chunks against 4096-row ones (the
    whole of a 2 s flight): the same records, bit for bit."""
    def planner_series(rows):
        monkeypatch.setattr(mission_reference, "PLANNER_RECORD_ROWS", rows)
        r = prepare_mission("paper-2", MissionSettings(max_time_s=2.0)).fly()
        return r, r.extra["planner_series"]

    a, whole = planner_series(4096)
    b, chunked = planner_series(16)
    assert len(a.times_s) == len(b.times_s) == 100
    assert whole["mode"] == chunked["mode"] and len(whole["mode"]) == 100
    for key in ("scan_m", "m_line"):
        assert whole[key].shape[0] == 100 and np.array_equal(whole[key], chunked[key]), key
    assert (whole["scan_m"] != -1).any()  # something was seen: rows that matter
    assert np.array_equal(a.states, b.states)


def _traced_peak_of_hop(max_time_s: float):
    tracemalloc.start()
    try:
        m = prepare_mission("paper-2", MissionSettings(max_time_s=max_time_s, disturbances=WORLD,
                                                       record_prediction=True, **HOP))
        r = m.fly()
        return r, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_24_hour_limit_reserves_nothing_up_front():
    """A 4 s hop, disturbed and with predictions recorded, under a 20 s and under the
    24 h limit: numpy allocates about as much for both (tracemalloc's peaks), where
    records of the whole limit were 4.3 million rows (0.9 GB of flight records, 3.7 GB
    with predictions, 0.7 GB of estimates; virtual memory, which a system without
    overcommit refuses)."""
    _traced_peak_of_hop(20.0)  # loads what a first flight loads (kernels, caches)
    short, short_peak = _traced_peak_of_hop(20.0)
    long, long_peak = _traced_peak_of_hop(flight.MAX_FLIGHT_TIME_S)
    assert short.outcome is long.outcome is Outcome.REACHED
    assert np.array_equal(short.states, long.states)
    # the first chunks: 3000 rather than 1000 flight rows (209 B + 640 B of prediction) and
    # disturbance rows (168 B), 4096 rather than 1002 scan rows (288 B): 2.9 MB more
    assert long_peak - short_peak < 8e6, (short_peak, long_peak)
