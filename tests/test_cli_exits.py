"""Every command's unhappy paths and their exit statuses (quadbug_mj/cli/).

``quadbug paper`` with one failed flight among six, with one refused before
flying, with an incomplete output; ``quadbug fly`` ending in each outcome, a
real unreachable goal, an unwritable result, a --json that is a folder, no
OpenGL; ``quadbug list`` with an unusable map; interrupts and broken pipes.

To stay fast the paper's six flights are short hops (``cli_args.mission_from_args``
wrapped to give each map a goal 0.4 m from its start, reached in 2.7 s of
simulated time) and their figures empty files (drawing them is tested in
test_render.py and test_cli.py); the whole scenarios are flown by the long
tests of tests/test_cli.py. Exit statuses are the module doc's: 0 reached, 1 not
reached, 2 refused, 3 incomplete, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadbug_mj.outputs.gl_backend import configure_gl_backend

configure_gl_backend()

from quadbug_mj import cli

from quadbug_mj.cli import args as cli_args, common, listing, paper, to_folder
from quadbug_mj.maps import loading as maps
from quadbug_mj.mission import assembly as mission
from quadbug_mj.outputs import plots  # noqa: E402
from quadbug_mj.errors import MapError, RenderError  # noqa: E402
from quadbug_mj.mission.flight import Outcome  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
# a goal 0.4 m from each paper map's start, free of obstacles (reached in 2.74 s)
HOPS = {"paper-1": [1.4, 1.0, 5.0], "paper-2": [1.4, 1.0, 5.0], "paper-3": [1.5, 7.1, 5.0]}
SIX = [(m, p) for m in paper.PAPER_MAPS for p in paper.PAPER_PLANNERS]


def short_paper(monkeypatch, *, fail=(), refuse=(), seconds=None):
    """Make ``quadbug paper`` fly hops; the flights in ``fail`` get 1 s (a
    timeout), those in ``refuse`` a goal too low (refused)."""
    real = cli_args.mission_from_args

    def hop(ns: argparse.Namespace, *, record_prediction: bool):
        ns.goal = list(HOPS[ns.map])
        if seconds is not None:
            ns.max_time_s = seconds
        if (ns.map, ns.planner) in fail:
            ns.max_time_s = 1.0
        if (ns.map, ns.planner) in refuse:
            ns.goal = HOPS[ns.map][:2] + [0.1]  # below the lowest altitude
        return real(ns, record_prediction=record_prediction)

    monkeypatch.setattr(cli_args, "mission_from_args", hop)


def outcomes(root: Path) -> dict:
    return {(m, p): json.loads((root / f"{m}-{p}" / "result.json").read_text())["outcome"] for m, p in SIX}


def _quick_figures(monkeypatch, broken=None):
    """Figures as empty files (their drawing is tested in test_render.py); the
    flight of ``broken`` (a folder name) fails to draw them."""
    def figures(result, map_spec, out_dir):
        if broken is not None and Path(out_dir).name == broken:
            raise RuntimeError("simulated figure failure")
        p = Path(out_dir) / "path.png"
        p.write_bytes(b"")
        return {"path": p}

    monkeypatch.setattr(plots, "flight_figures", figures)


def test_paper_all_six_reached_exits_0(tmp_path, monkeypatch, capsys):
    short_paper(monkeypatch)
    _quick_figures(monkeypatch)
    code = cli.main(["paper", "--no-video", "-q", "--jobs", "1", "--out", str(tmp_path)])  # 1: the monkeypatches reach the flights
    out = capsys.readouterr().out
    assert code == cli.EXIT_REACHED, out
    assert "paper: 6 of 6 flights reached" in out
    assert set(outcomes(tmp_path).values()) == {"reached"}
    for name in ("table2.csv", "table3.csv", "table2.md", "table3.md") + tuple(
            f"{m}-comparison.png" for m in paper.PAPER_MAPS):
        assert (tmp_path / name).is_file(), name


@pytest.mark.parametrize("failed", [("paper-1", "bug2"), ("paper-3", "online-bug2")])
def test_paper_one_failed_flight_among_six_exits_1(tmp_path, monkeypatch, capsys, failed):
    """The first or the last flight times out, the other five reach: exit 1,
    and everything is still written (the failed flight's outcome in its file)."""
    short_paper(monkeypatch, fail=[failed])
    _quick_figures(monkeypatch)
    code = cli.main(["paper", "--no-video", "-q", "--jobs", "1", "--out", str(tmp_path)])  # 1: the monkeypatches reach the flights
    out = capsys.readouterr().out
    assert code == cli.EXIT_NOT_REACHED, out
    assert "paper: 5 of 6 flights reached" in out
    got = outcomes(tmp_path)
    assert got.pop(failed) == "timeout" and set(got.values()) == {"reached"}
    assert (tmp_path / "table3.csv").is_file() and (tmp_path / f"{failed[0]}-comparison.png").is_file()


def test_paper_refused_flight_exits_2_before_flying_anything(tmp_path, monkeypatch, capsys):
    """The last of six is refused (its goal is 0.1 m above the ground): nothing is
    flown and nothing written, one line on stderr naming the problem."""
    short_paper(monkeypatch, refuse=[("paper-3", "online-bug2")])

    def no_flying(self, progress=None):
        raise AssertionError("flew before all six were validated")

    monkeypatch.setattr(mission.Mission, "fly", no_flying)
    out = tmp_path / "paper"
    code = cli.main(["paper", "--no-video", "-q", "--jobs", "1", "--out", str(out)])  # 1: the monkeypatches reach the flights
    err = capsys.readouterr()
    assert code == cli.EXIT_USAGE
    assert err.err.startswith("quadbug paper: error:") and "below 0.5 m" in err.err
    assert len(err.err.strip().splitlines()) == 1 and err.out == ""
    assert not out.exists()


@pytest.mark.parametrize("what", ["comparison", "tables", "one flight's figures"])
def test_paper_incomplete_output_exits_3(tmp_path, monkeypatch, capsys, what):
    """Every flight times out (0.2 s) and one output fails: incomplete (3)
    wins over not reached (1), and the summary says what is missing."""
    short_paper(monkeypatch, seconds=0.2)
    _quick_figures(monkeypatch, broken="paper-2-online-bug2" if what == "one flight's figures" else None)
    if what == "comparison":
        real = plots.comparison_figure

        def comparison(results, map_spec, path):
            if Path(path).name == "paper-2-comparison.png":
                raise RuntimeError("simulated comparison failure")
            return real(results, map_spec, path)
        monkeypatch.setattr(plots, "comparison_figure", comparison)
    elif what == "tables":
        from quadbug_mj.outputs import tables

        def no_tables(results, out_dir):
            raise OSError("No space left on device")
        monkeypatch.setattr(tables, "write_tables", no_tables)
    code = cli.main(["paper", "--no-video", "-q", "--jobs", "1", "--out", str(tmp_path)])  # 1: the monkeypatches reach the flights
    out = capsys.readouterr().out
    assert code == cli.EXIT_INCOMPLETE, out
    assert "paper: 0 of 6 flights reached" in out
    assert "INCOMPLETE" in out
    if what == "comparison":
        assert "paper-2-comparison.png: simulated comparison failure" in out
        assert (tmp_path / "paper-1-comparison.png").is_file()
    elif what == "tables":
        assert "tables: No space left on device" in out
    else:
        d = json.loads((tmp_path / "paper-2-online-bug2" / "result.json").read_text())
        assert d["outputs"]["complete"] is False and "figures: simulated figure failure" in d["output_errors"]


def test_paper_without_opengl_exits_2_and_writes_nothing(tmp_path, monkeypatch, capsys):
    short_paper(monkeypatch)

    def no_gl():
        raise RenderError("MuJoCo could not create an OpenGL context; pass --no-video")

    monkeypatch.setattr(to_folder, "check_rendering", no_gl)
    code = cli.main(["paper", "-q", "--out", str(tmp_path / "p")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE and "OpenGL" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p").exists()


# ----------------------------------------------------------------- fly
@pytest.mark.parametrize("outcome", list(Outcome))
def test_fly_exit_status_of_every_outcome(tmp_path, monkeypatch, capsys, outcome):
    """0 only for reached; every other outcome 1, with result.json saying which
    and the summary printing the flight's message."""
    real = mission.Mission.fly

    def fly(self, progress=None):
        r = real(self, progress=progress)
        r.outcome, r.message = outcome, f"planted {outcome.value}"
        return r

    monkeypatch.setattr(mission.Mission, "fly", fly)
    _quick_figures(monkeypatch)
    out = tmp_path / "o"
    code = cli.main(["fly", "paper-2", "--seconds", "0.2", "--no-video", "-q", "--out", str(out)])
    stdout = capsys.readouterr().out
    assert code == (cli.EXIT_REACHED if outcome is Outcome.REACHED else cli.EXIT_NOT_REACHED)
    d = json.loads((out / "result.json").read_text())
    assert d["outcome"] == outcome.value and d["outputs"]["complete"] is True
    assert (f"planted {outcome.value}" in stdout) == (outcome is not Outcome.REACHED)


def test_fly_to_an_enclosed_goal_exits_1_unreachable(tmp_path, capsys):
    """A real unhappy flight: the goal inside a closed wall."""
    from test_mission import ring, write_map
    path = write_map(tmp_path / "enclosed.xml", ring(4.0, 2.0, 1.5, 0.2), (1, 2, 5), (4, 2, 5))
    out = tmp_path / "o"
    code = cli.main(["fly", str(path), "--no-video", "-q", "--out", str(out)])
    stdout = capsys.readouterr().out
    assert code == cli.EXIT_NOT_REACHED, stdout
    d = json.loads((out / "result.json").read_text())
    assert d["outcome"] == "unreachable" and [e["kind"] for e in d["events"]] == ["hit", "unreachable"]
    assert "unreachable" in stdout and "returned to its hit point" in stdout


def test_fly_result_that_cannot_be_written_exits_3(tmp_path, monkeypatch, capsys):
    def refuse(path, text):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(to_folder, "atomic_write_text", refuse)
    _quick_figures(monkeypatch)
    code = cli.main(["fly", "paper-2", "--seconds", "0.2", "--no-video", "-q", "--out", str(tmp_path / "o")])
    out = capsys.readouterr().out
    assert code == cli.EXIT_INCOMPLETE
    assert "INCOMPLETE: result.json: [Errno 28] No space left on device" in out
    assert not (tmp_path / "o" / "result.json").exists()
    assert not (tmp_path / "o" / "series.npz").exists()  # no series without the summary that names it


def test_fly_figures_that_fail_exit_3_but_keep_the_flight(tmp_path, monkeypatch, capsys):
    _quick_figures(monkeypatch, broken="o")
    code = cli.main(["fly", "paper-2", "--seconds", "0.2", "--no-video", "-q", "--out", str(tmp_path / "o")])
    assert code == cli.EXIT_INCOMPLETE
    d = json.loads((tmp_path / "o" / "result.json").read_text())
    assert d["output_errors"] == ["figures: simulated figure failure"] and d["outcome"] == "timeout"
    assert "INCOMPLETE: figures: simulated figure failure" in capsys.readouterr().out


def test_fly_json_that_is_a_folder_exits_2_before_flying(tmp_path, monkeypatch, capsys):
    def no_flying(self, progress=None):
        raise AssertionError("flew before checking --json")

    monkeypatch.setattr(mission.Mission, "fly", no_flying)
    (tmp_path / "j").mkdir()
    code = cli.main(["fly", "paper-2", "--no-video", "-q", "--out", str(tmp_path / "o"),
                     "--json", str(tmp_path / "j")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE and "is a folder; give a file name" in err
    assert len(err.strip().splitlines()) == 1


def test_fly_without_opengl_exits_2_before_writing(tmp_path, monkeypatch, capsys):
    def no_gl():
        raise RenderError("MuJoCo could not create an OpenGL context; pass --no-video")

    monkeypatch.setattr(to_folder, "check_rendering", no_gl)
    code = cli.main(["fly", "paper-2", "-q", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE and err.startswith("quadbug fly: error:") and "OpenGL" in err
    assert not (tmp_path / "o").exists()


def test_fly_without_opengl_needs_none_for_no_video(tmp_path, monkeypatch, capsys):
    def no_gl():
        raise AssertionError("checked OpenGL for a --no-video flight")

    monkeypatch.setattr(to_folder, "check_rendering", no_gl)
    _quick_figures(monkeypatch)
    code = cli.main(["fly", "paper-2", "--seconds", "0.2", "--no-video", "-q", "--out", str(tmp_path / "o")])
    assert code == cli.EXIT_NOT_REACHED


# ----------------------------------------------------------------- list, main
def test_list_with_an_unusable_map_exits_1_and_lists_the_others(monkeypatch, capsys):
    real = maps.load_map

    def load(name, **kw):
        if name == "paper-3":
            raise MapError("models/maps/paper-3.xml: does not parse (line 4); fix the file")
        return real(name, **kw)

    monkeypatch.setattr(maps, "load_map", load)
    assert cli.main(["list"]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert any(ln.startswith("paper-3") and "unusable: models/maps/paper-3.xml: does not parse" in ln
               for ln in lines)
    assert any(ln.startswith("paper-2") and "(9, 9, 5)" in ln for ln in lines)


def test_interrupt_exits_130(monkeypatch, capsys):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(listing, "run", interrupted)
    assert cli.main(["list"]) == 130
    assert capsys.readouterr().err.strip().startswith("quadbug list: interrupted")


def test_version_exits_0(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("quadbug_mj ")


def test_unknown_command_exits_2(capsys):
    assert cli.main(["hover"]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "invalid choice: 'hover'" in err and "see 'quadbug --help'" in err


def test_a_broken_pipe_ends_quietly_with_1():
    """'quadbug list | head': the reader went away. Exit 1, no traceback."""
    code = ("import sys; from quadbug_mj import cli; from quadbug_mj.cli import listing\n"
            "def broken(args): raise BrokenPipeError\n"
            "listing.run = broken\n"
            "sys.exit(cli.main(['list']))\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert p.returncode == 1 and p.stderr == "", p.stderr


# ------------------------------------------------------ the small helpers
@pytest.mark.parametrize("text, size", [("640x480", (640, 480)), ("32X32", (32, 32)), ("1280x720", (1280, 720))])
def test_video_size_accepted(text, size):
    assert cli_args.video_size(text) == size


@pytest.mark.parametrize("text, fragment", [("30x32", "both numbers even and >= 32"),
                                            ("32x30", "both numbers even and >= 32"),
                                            ("641x480", "both numbers even"), ("640x481", "both numbers even"),
                                            ("640", "expected WIDTHxHEIGHT"), ("axb", "expected WIDTHxHEIGHT")])
def test_video_size_refused(text, fragment):
    with pytest.raises(argparse.ArgumentTypeError, match=fragment):
        cli_args.video_size(text)


def test_json_safe_turns_non_finite_numbers_into_null():
    v = {"a": float("nan"), "b": [1.5, float("inf"), (float("-inf"), 2)], "c": {"d": 3.0, "e": "x"}}
    assert common.json_safe(v) == {"a": None, "b": [1.5, None, [None, 2]], "c": {"d": 3.0, "e": "x"}}
    json.dumps(common.json_safe(v), allow_nan=False)


def test_unwritable_folder_removes_the_folders_it_created(tmp_path, monkeypatch):
    """mkdir works but no file can be created in the folder (a full disk): the
    three folders the attempt made are removed again, the parent stays."""
    import tempfile

    def full(**kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(tempfile, "mkstemp", full)
    target = tmp_path / "a" / "b" / "c"
    with pytest.raises(cli.UsageError, match=r"output folder .*c is not writable \(No space left on device\); "
                                             "choose another with --out"):
        common.ensure_writable_dir(target)
    assert tmp_path.is_dir() and list(tmp_path.iterdir()) == []
    (tmp_path / "keep").mkdir()
    with pytest.raises(cli.UsageError):
        common.ensure_writable_dir(tmp_path / "keep" / "new")
    assert (tmp_path / "keep").is_dir() and list((tmp_path / "keep").iterdir()) == []


def test_writable_folder_is_created_and_left_empty(tmp_path):
    target = tmp_path / "x" / "y"
    common.ensure_writable_dir(target)
    assert target.is_dir() and list(target.iterdir()) == []


def test_progress_bars_only_on_a_terminal_and_not_when_quiet(monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert common.show_progress(argparse.Namespace(quiet=False)) is True
    assert common.show_progress(argparse.Namespace(quiet=True)) is False
    assert common.show_progress(argparse.Namespace()) is True  # 'paper' and 'fly' have -q; others not
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    assert common.show_progress(argparse.Namespace(quiet=False)) is False


def test_summary_lines():
    d = {"map": "paper-2", "planner": "online-bug2", "outcome": "timeout", "sim_time_s": 3.0,
         "wall_time_s": 0.5, "realtime_factor": 6.0, "final_position": [1.0, 2.0, 5.0],
         "final_error_m": 0.25, "path_length_m": 4.5, "max_tilt_deg": 12.34, "contacts": 0,
         "controller_ms": {"median": 0.1234}, "message": "not settled at the goal after 3.0 s",
         "video": {"frames": 90, "width": 640, "height": 480, "fps": 30.0, "wall_s": 4.0,
                   "frames_per_second_total": 22.5},
         "outputs": {"files": {"path": "path.png", "json": "result.json"}},
         "output_errors": ["video: encoder failed"]}
    lines = to_folder.format_summary(d, Path("out")).splitlines()
    assert lines == [
        "paper-2 / online-bug2: timeout after 3.00 s simulated (0.50 s wall, 6x real time)",
        "  final position (1.000, 2.000, 5.000) m, error 0.2500 m; path 4.50 m; peak tilt 12.3 deg; "
        "contacts 0; controller 0.123 ms median",
        "  video: 90 frames 640x480 at 30 fps, 4.0 s to render and encode (22 frames/s)",
        "  wrote out/: path.png, result.json",
        "  INCOMPLETE: video: encoder failed",
        "  not settled at the goal after 3.0 s",
    ]
    d.update(outcome="reached", video=None, output_errors=[])
    lines = to_folder.format_summary(d, Path("out")).splitlines()
    assert len(lines) == 3 and lines[-1] == "  wrote out/: path.png, result.json"


def test_version_without_package_metadata(monkeypatch):
    import importlib.metadata

    from quadbug_mj import __version__

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    assert common.package_version() == __version__


def test_fly_writes_to_renders_by_default(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _quick_figures(monkeypatch)
    code = cli.main(["fly", "paper-2", "--planner", "online-bug2", "--seconds", "0.2", "--no-video", "-q"])
    assert code == cli.EXIT_NOT_REACHED
    d = json.loads((tmp_path / "renders" / "paper-2-online-bug2" / "result.json").read_text())
    assert d["outputs"]["folder"] == str(Path("renders") / "paper-2-online-bug2")
    assert d["quadbug_version"] == common.package_version()
    assert d["realtime_factor_with_outputs"] == pytest.approx(d["sim_time_s"] / d["wall_time_with_outputs_s"])
    assert not list((tmp_path / "renders" / "paper-2-online-bug2").glob(".*partial"))
    assert f"wrote {Path('renders') / 'paper-2-online-bug2'}" in capsys.readouterr().out


def test_paper_interrupted_mid_flight_removes_only_that_runs_partial_outputs(tmp_path, monkeypatch, capsys):
    """Ctrl-C during the second of six flights (after it wrote a result.json):
    exit 130; the first flight's finished files stay, the interrupted one's
    partial file goes, and no folder keeps its lock (another run can take them
    all at once)."""
    from quadbug_mj.outputs.files import LOCK_NAME, OutputFolder

    short_paper(monkeypatch)
    _quick_figures(monkeypatch)
    real = to_folder.fly_to_folder
    calls = []

    def fly(mission, out_dir, **kw):
        calls.append(Path(out_dir).name)
        if len(calls) == 2:
            (Path(out_dir) / "result.json").write_text("{}")  # a partial output of this run
            raise KeyboardInterrupt
        return real(mission, out_dir, **kw)

    monkeypatch.setattr(to_folder, "fly_to_folder", fly)
    t0 = time.perf_counter()
    code = cli.main(["paper", "--no-video", "-q", "--jobs", "1", "--out", str(tmp_path)])  # 1: the monkeypatches reach the flights
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert code == 130 and "interrupted" in err
    first, second = (tmp_path / name for name in calls)
    d = json.loads((first / "result.json").read_text())
    assert d["outcome"] == "reached"
    assert 0.0 < d["wall_time_with_outputs_s"] <= elapsed  # its share of the run's wall time
    assert not (second / "result.json").exists()
    folders = [tmp_path] + [tmp_path / f"{m}-{p}" for m, p in SIX]
    assert not [f for f in folders if (f / LOCK_NAME).exists()]
    for f in folders:
        OutputFolder(f).lock()  # free: the interrupted run released every lock


@pytest.mark.parametrize("others", [3, 8, 11])
def test_kept_files_are_listed_eight_at_most_with_a_count_of_the_rest(tmp_path, capsys, others):
    """A folder holding files that are not the project's: they are kept and
    named, the first 8 in sorted order and "(+N more)" for the rest."""
    from quadbug_mj.outputs.files import OutputFolder

    names = [f"note{k:02d}.txt" for k in range(others)]
    for n in names:
        (tmp_path / n).write_text("mine")
    folder = OutputFolder(tmp_path)
    folder.lock()
    common.report_folder(folder, [])
    out = capsys.readouterr().out.strip()
    assert out.startswith(f"kept other files in {tmp_path}")
    listed = out.split(": ", 1)[1]
    if others > 8:
        assert listed.endswith(f" (+{others - 8} more)")
        listed = listed.removesuffix(f" (+{others - 8} more)")
    assert listed.split(", ") == sorted(names)[:8]  # the folder's names, sorted
    assert all((tmp_path / n).read_text() == "mine" for n in names)


@pytest.mark.parametrize("name", ["table2.md", "table2.csv", "table3.md", "table3.csv", "paper-3-comparison.png"])
def test_paper_refuses_a_folder_where_a_summary_file_goes_before_flying(tmp_path, monkeypatch, capsys, name):
    """Each of the root's own outputs (the two tables in two formats, the
    comparison figures) is checked before the first flight: a folder in its
    place is refused (2) naming it, nothing flown, no lock left behind."""
    from quadbug_mj.outputs.files import LOCK_NAME

    short_paper(monkeypatch)

    def no_flying(self, progress=None):
        raise AssertionError("flew with an unwritable summary file")

    monkeypatch.setattr(mission.Mission, "fly", no_flying)
    (tmp_path / name).mkdir()
    code = cli.main(["paper", "--no-video", "-q", "--jobs", "1", "--out", str(tmp_path)])  # 1: the monkeypatches reach the flights
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE, err
    assert f"--out (its {name}) {tmp_path / name} is a folder" in err
    assert not (tmp_path / LOCK_NAME).exists()
    assert not any((tmp_path / f"{m}-{p}").exists() for m, p in SIX)


def test_a_video_beyond_the_framebuffer_is_refused_with_the_largest_size_that_fits(tmp_path, monkeypatch, capsys):
    """A renderer of 300 px a side (stubbed: the real limit is the GPU's): the
    two views side by side may be at most 600 x 300 px; 800 x 240 (400 px a
    view) is refused (2) saying so, before any folder is made."""
    monkeypatch.setattr(to_folder, "check_rendering", lambda: None)
    monkeypatch.setattr(cli_args, "max_framebuffer_px", lambda: 300)
    code = cli.main(["fly", "paper-1", "--video-size", "800x240", "-q", "--out", str(tmp_path / "f")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE
    assert "each view is 400x240 px" in err and "choose at most 600x300" in err
    assert not (tmp_path / "f").exists()


def test_a_folder_whose_lock_cannot_be_taken_is_refused_and_left_as_found(tmp_path, monkeypatch, capsys):
    """The lock file cannot be created (an OSError, e.g. a full disk): refused
    (2) naming the problem, and the folders the attempt created are gone."""
    from quadbug_mj.outputs.files import OutputFolder

    def full(self):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(OutputFolder, "lock", full)
    out = tmp_path / "a" / "b"
    code = cli.main(["fly", "paper-1", "--no-video", "-q", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE and "No space left on device" in err
    assert not (tmp_path / "a").exists()


def test_an_earlier_runs_file_not_written_again_is_removed_and_named(tmp_path, capsys):
    """An earlier run's figure that this run did not write (its name is one of
    the project's outputs) is removed and named; a written one stays."""
    from quadbug_mj.outputs.files import OutputFolder

    for n in ("angles.png", "result.json"):
        (tmp_path / n).write_text("old")
    folder = OutputFolder(tmp_path)
    folder.lock()
    common.report_folder(folder, ["result.json"])
    out = capsys.readouterr().out.strip()
    assert out == f"removed from {tmp_path}{common.os.sep} (an earlier run's, not written by this one): angles.png"
    assert not (tmp_path / "angles.png").exists() and (tmp_path / "result.json").exists()


def test_list_needs_no_opengl_even_when_mujoco_gl_names_a_missing_backend():
    """Listing renders nothing, so the CLI disables MuJoCo's OpenGL for it: a
    MUJOCO_GL that MuJoCo cannot load (its import raises on an unknown value)
    does not stop 'quadbug list'. 'fly' with a video keeps the user's choice and
    is refused with the GL hint (exit 2)."""
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["MUJOCO_GL"] = "nosuchgl"
    run = subprocess.run([sys.executable, "-m", "quadbug_mj", "list"], env=env, cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "paper-2" in run.stdout
    run = subprocess.run([sys.executable, "-m", "quadbug_mj", "fly", "paper-2", "--out", "/nonexistent-dir/x"],
                         env=env, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert "MUJOCO_GL=nosuchgl" in run.stderr and "--no-video" in run.stderr


def test_main_runs_off_the_main_thread_and_restores_the_sigint_handler(monkeypatch, capsys):
    """Python lets only the main thread install signal handlers: main() called
    from another thread (a notebook's or a GUI's worker) runs without one; on the
    main thread it installs its flag for the run and puts the previous handler back."""
    import signal
    import threading

    before = signal.getsignal(signal.SIGINT)
    codes = []
    worker = threading.Thread(target=lambda: codes.append(cli.main(["list"])))
    worker.start()
    worker.join(60)
    assert codes == [0]
    seen = []
    real = listing.run

    def spy(args):
        seen.append(signal.getsignal(signal.SIGINT))
        return real(args)

    monkeypatch.setattr(listing, "run", spy)  # build_parser, called by main, picks it up
    assert cli.main(["list"]) == 0
    assert len(seen) == 1 and isinstance(seen[0], common.SigintFlag)
    assert signal.getsignal(signal.SIGINT) is before
    capsys.readouterr()


def test_the_flight_bar_shows_the_label_and_clears_its_line_when_done(capsys):
    """On a terminal a flight shows 'fly <label>' over the simulated seconds and
    leaves no bar behind when it ends (the summary follows on a clean line)."""
    bar = to_folder.FlightBar("paper-2-bug2", 3.0, True)
    bar(1.0)
    bar(2.0)
    bar.close()
    err = capsys.readouterr().err
    assert "fly paper-2-bug2" in err   # (tqdm throttles redraws: the counts shown vary)
    assert not err.endswith("\n") and err.split("\r")[-2].strip() == "" and err.endswith("\r")
    to_folder.FlightBar("hidden", 3.0, False).close()
    assert capsys.readouterr().err == ""


def test_paper_workers_render_without_progress_bars():
    from quadbug_mj.outputs.render import VideoSettings
    vs = VideoSettings(width=320, height=240, progress=True)
    quiet = paper._without_progress(vs)
    assert quiet.progress is False and (quiet.width, quiet.height) == (320, 240)
    assert vs.progress is True and paper._without_progress(None) is None


def test_fly_to_folder_labels_its_bar_with_the_map_and_planner_unless_told(tmp_path, monkeypatch):
    labels = []

    class Recorder:
        def __init__(self, label, max_time_s, enabled):
            labels.append((label, enabled))

        def __call__(self, sim_time_s):
            pass

        def close(self):
            pass

    monkeypatch.setattr(to_folder, "FlightBar", Recorder)
    for label, name in ((None, "a"), ("hop", "b")):
        m = mission.prepare_mission("paper-2", mission.MissionSettings(planner="online-bug2",
                                                                      goal_xyz=tuple(HOPS["paper-2"])))
        (tmp_path / name).mkdir()
        code, _, _ = to_folder.fly_to_folder(m, tmp_path / name, video=False, label=label)
        assert code == cli.EXIT_REACHED
    assert labels == [("paper-2-online-bug2", False), ("hop", False)]


def test_interrupted_reads_the_innermost_main_s_flag(monkeypatch):
    """main() pushes its SIGINT flag on a stack (a main() run from within another,
    e.g. by a script, has its own): 'interrupted' is the innermost run's."""
    outer, inner = common.SigintFlag(), common.SigintFlag()
    monkeypatch.setattr(common, "SIGINT_FLAGS", [outer, inner])
    outer.seen = True
    assert common.interrupted() is False
    inner.seen = True
    assert common.interrupted() is True
    monkeypatch.setattr(common, "SIGINT_FLAGS", [])
    assert common.interrupted() is False
