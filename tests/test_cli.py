"""The ``quadbug`` command: exit statuses, outputs, refusals before flying.

Flights here are short (a 2 m hop on paper-2 that reaches its goal in about 4.5 s
of simulated time, or 3-s flights that time out); whole scenarios are marked long.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadbug_mj.outputs.gl_backend import configure_gl_backend

configure_gl_backend()

from quadbug_mj import cli

from quadbug_mj.cli import paper
from quadbug_mj.outputs import tables  # noqa: E402
from quadbug_mj.outputs.files import load_result  # noqa: E402
from quadbug_mj.outputs.plots import FIGURE_SIZE_PX  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
HOP = ["fly", "paper-2", "--goal", "3", "1", "5", "-q"]  # free line (1,1) -> (3,1): reaches

REQUIRED_KEYS = {"outcome", "planner", "map", "start", "goal", "sensor_range_m", "final_position",
                 "final_error_m", "path_length_m", "sim_time_s", "wall_time_s", "realtime_factor",
                 "contacts", "min_clearance_m", "max_tilt_deg", "max_tracking_error_m",
                 "controller_ms", "events", "mujoco_version"}


@pytest.fixture(scope="module")
def hop(tmp_path_factory):
    """``quadbug fly`` with video: (exit status, output folder, --json path, stdout)."""
    root = tmp_path_factory.mktemp("hop")
    out, js = root / "out", root / "copy" / "r.json"
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = cli.main(HOP + ["--out", str(out), "--json", str(js)])
    return code, out, js, buf.getvalue()


def test_fly_reaches_and_writes_every_output(hop):
    code, out, js, stdout = hop
    assert code == cli.EXIT_REACHED, stdout
    assert sorted(p.name for p in out.iterdir()) == ["angles.png", "path.png", "result.json",
                                                    "series.npz", "video.mp4", "xyz.png"]
    assert "reached" in stdout and str(out) in stdout
    from PIL import Image
    for name in ("path.png", "xyz.png", "angles.png"):
        with Image.open(out / name) as im:
            assert im.format == "PNG" and im.size == FIGURE_SIZE_PX


def test_fly_result_json(hop):
    code, out, js, _ = hop
    d = json.loads((out / "result.json").read_text())
    copy = json.loads(js.read_text())  # --json: the same document, naming the folder's series by path
    assert copy.pop("series") == dict(d["series"], file=os.path.abspath(out / "series.npz"))
    assert copy == {k: v for k, v in d.items() if k != "series"}
    assert load_result(js)["series_file"]["path"] == os.path.abspath(out / "series.npz")
    assert REQUIRED_KEYS <= set(d)
    assert set(d["controller_ms"]) >= {"median", "p99"}
    assert d["outcome"] == "reached" and d["map"] == "paper-2" and d["planner"] == "bug2"
    assert d["goal"] == [3.0, 1.0, 5.0] and d["start"] == [1.0, 1.0, 5.0]
    assert d["outputs"]["complete"] is True and d["output_errors"] == []
    # the summary figures follow from the series written with it
    d = load_result(out)
    state = d["series"]["state"]
    pos = state[:, [8, 10, 6]]
    final = np.asarray(d["final_position"])
    assert d["final_error_m"] == pytest.approx(np.linalg.norm(final - d["goal"]), abs=1e-12)
    length = np.linalg.norm(np.diff(np.vstack([pos, final]), axis=0), axis=1).sum()
    assert d["path_length_m"] == pytest.approx(length, rel=1e-12)
    assert d["sim_time_s"] == pytest.approx(len(d["series"]["time_s"]) * 0.02)
    assert d["final_error_m"] <= 0.02  # Arrival's radius
    assert d["video"]["frames"] == int(d["sim_time_s"] * 30 + 1e-9)


def test_fly_video_reads_back(hop):
    from quadbug_mj.outputs.render import read_video_info
    code, out, _, _ = hop
    d = json.loads((out / "result.json").read_text())
    info = read_video_info(out / "video.mp4")
    assert info == {"frames": d["video"]["frames"], "size": (640, 480), "fps": 30.0}


def test_fly_timeout_exits_1_and_says_so(tmp_path, capsys):
    code = cli.main(["fly", "paper-2", "--seconds", "3", "--no-video", "-q", "--out", str(tmp_path / "o")])
    assert code == cli.EXIT_NOT_REACHED
    d = json.loads((tmp_path / "o" / "result.json").read_text())
    assert d["outcome"] == "timeout" and d["video"] is None
    assert not (tmp_path / "o" / "video.mp4").exists()
    assert "timeout" in capsys.readouterr().out


@pytest.mark.parametrize("args, fragment", [
    (["fly", "no-such-map"], "no such file and not a built-in map"),
    (["fly", "paper-2", "--goal", "20", "20", "5"], "outside"),
    (["fly", "paper-2", "--goal", "3.25", "3.1", "5"], "inside obstacle"),
    (["fly", "paper-2", "--sensor-range", "-0.4"], "sensor_range_m (--sensor-range) must be a positive number"),
    (["fly", "paper-2", "--speed", "0"], "speed_mps (--speed) must be a positive number"),
    (["fly", "paper-2", "--planner", "bug3"], "planner 'bug3' is not one of"),
    (["fly", "paper-2", "--start", "1", "1"], "expected 3 arguments"),
    (["fly", "paper-2", "--seconds", "abc"], "invalid float value"),
    (["fly", "paper-2", "--video-size", "640x481"], "both numbers even"),
    (["fly", "paper-2", "--fps", "0"], "fps must be in"),
    (["fly"], "required: MAP"),
    ([], "required"),
])
def test_bad_arguments_exit_2_with_one_line_and_write_nothing(args, fragment, tmp_path, capsys):
    out = tmp_path / "out"
    js = tmp_path / "j" / "r.json"
    extra = ["--out", str(out), "--json", str(js)] if args[:1] == ["fly"] and len(args) > 1 else []
    code = cli.main(args + extra)
    err = capsys.readouterr()
    assert code == cli.EXIT_USAGE
    assert fragment in err.err
    assert len(err.err.strip().splitlines()) == 1, err.err
    assert err.out == ""
    assert not out.exists() and not js.parent.exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_map_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><geom type='box' size='1 1'/></worldbody>")
    code = cli.main(["fly", str(bad), "--no-video", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE and len(err.strip().splitlines()) == 1 and str(bad) in err
    assert not (tmp_path / "o").exists()


def _no_flying(monkeypatch):
    from quadbug_mj.mission import assembly as mission

    def refuse(self, progress=None):
        raise AssertionError("flew before checking the output folder")

    monkeypatch.setattr(mission.Mission, "fly", refuse)


def test_output_folder_under_a_file_is_refused_before_flying(tmp_path, capsys, monkeypatch):
    _no_flying(monkeypatch)
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a folder")
    target = blocker / "out"
    code = cli.main(["fly", "paper-2", "--no-video", "--out", str(target)])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE
    assert f"output folder {target} is not writable" in err and len(err.strip().splitlines()) == 1
    assert blocker.read_text() == "not a folder"
    # --json under a file, too
    code = cli.main(["fly", "paper-2", "--no-video", "--out", str(tmp_path / "o"),
                     "--json", str(blocker / "r.json")])
    assert code == cli.EXIT_USAGE and "not writable" in capsys.readouterr().err


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc")
def test_read_only_output_folder_is_refused_before_flying(tmp_path, capsys, monkeypatch):
    """A folder nobody can create, root included (CI runs as root, and root writes
    into chmod-read-only folders): under /proc."""
    _no_flying(monkeypatch)
    target = "/proc/self/quadbug-out"
    code = cli.main(["fly", "paper-2", "--no-video", "--out", target])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USAGE and "not writable" in err and len(err.strip().splitlines()) == 1


def test_encoder_failure_is_reported_incomplete(tmp_path, monkeypatch, capsys):
    import mediapy

    def broken(self, image):
        raise RuntimeError("Error writing: simulated encoder failure")

    monkeypatch.setattr(mediapy.VideoWriter, "add_image", broken)
    out = tmp_path / "o"
    code = cli.main(["fly", "paper-2", "--seconds", "1", "-q", "--out", str(out)])
    assert code == cli.EXIT_INCOMPLETE
    assert "INCOMPLETE" in capsys.readouterr().out
    d = json.loads((out / "result.json").read_text())
    assert d["outputs"]["complete"] is False
    assert any("simulated encoder failure" in e for e in d["output_errors"])
    assert not (out / "video.mp4").exists() and not list(out.glob(".*partial*"))


def test_list(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    for name, start, goal in (("paper-1", "(1, 1, 5)", "(2, 9, 5)"), ("paper-2", "(1, 1, 5)", "(9, 9, 5)"),
                              ("paper-3", "(1.5, 7.5, 5)", "(9, 2, 5)")):
        line = next(ln for ln in out.splitlines() if ln.startswith(name))
        assert start in line and goal in line and "0.4" in line


def test_help_exits_0(capsys):
    assert cli.main(["--help"]) == 0
    assert "quadbug fly" in capsys.readouterr().out
    assert cli.main(["fly", "--help"]) == 0
    text = capsys.readouterr().out
    for opt in ("--planner", "--start", "--goal", "--sensor-range", "--speed", "--follow", "--out",
                "--no-video", "--json", "--seconds"):
        assert opt in text


def _subprocess_env(**extra):
    env = dict(os.environ, **extra)
    env.pop("DISPLAY", None)
    env.pop("PYOPENGL_PLATFORM", None)  # set to egl in this process by mujoco.egl
    return env


def test_python_dash_m_and_missing_gl(tmp_path):
    """``python -m quadbug_mj`` runs; with an OpenGL backend that cannot load, a
    video flight is refused (exit 2, the install hint, nothing written) and a
    --no-video flight still works."""
    import ctypes.util
    if ctypes.util.find_library("OSMesa") is not None:
        pytest.skip("OSMesa is installed here: not a missing backend")
    env = _subprocess_env(MUJOCO_GL="osmesa")
    out = tmp_path / "o"
    p = subprocess.run([sys.executable, "-m", "quadbug_mj", "fly", "paper-2", "--seconds", "1", "--out",
                        str(out)], env=env, cwd=REPO, capture_output=True, text=True, timeout=180)
    assert p.returncode == cli.EXIT_USAGE, p.stdout + p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    for fragment in ("MUJOCO_GL=osmesa", "libegl1", "libosmesa6", "--no-video"):
        assert fragment in p.stderr
    assert not out.exists()
    p = subprocess.run([sys.executable, "-m", "quadbug_mj", "fly", "paper-2", "--seconds", "1", "--no-video",
                        "--out", str(out)], env=env, cwd=REPO, capture_output=True, text=True, timeout=180)
    assert p.returncode == cli.EXIT_NOT_REACHED, p.stdout + p.stderr  # timeout after 1 s
    assert (out / "result.json").is_file() and not (out / "video.mp4").exists()


@pytest.mark.long
def test_paper_no_video_tables_agree_with_result_files(tmp_path, capsys):
    code = cli.main(["paper", "--no-video", "-q", "--out", str(tmp_path)])
    stdout = capsys.readouterr().out
    assert code == cli.EXIT_REACHED, stdout
    results = {}
    for m in paper.PAPER_MAPS:
        assert (tmp_path / f"{m}-comparison.png").is_file()
        for planner in paper.PAPER_PLANNERS:
            d = json.loads((tmp_path / f"{m}-{planner}" / "result.json").read_text())
            assert d["outcome"] == "reached"
            results[(m, planner)] = d
    for name in ("table2.md", "table2.csv", "table3.md", "table3.csv"):
        assert (tmp_path / name).is_file()
    t2 = list(csv.DictReader((tmp_path / "table2.csv").open()))
    assert len(t2) == 9
    for row in t2:
        i = "xyz".index(row["axis"])
        assert float(row["final_bug2_m"]) == results[(row["map"], "bug2")]["final_position"][i]
        assert float(row["final_online_bug2_m"]) == results[(row["map"], "online-bug2")]["final_position"][i]
        assert float(row["desired_m"]) == results[(row["map"], "bug2")]["goal"][i]
    t3 = list(csv.DictReader((tmp_path / "table3.csv").open()))
    assert len(t3) == 6
    for row in t3:
        d = results[(row["map"], row["planner"])]
        assert float(row["final_error_m"]) == d["final_error_m"]
        assert float(row["path_length_m"]) == d["path_length_m"]
        assert float(row["flight_time_s"]) == d["sim_time_s"]
        assert float(row["paper_error_m"]) == tables.PAPER_RESULTS[row["map"]]["error_m"][row["planner"]]
