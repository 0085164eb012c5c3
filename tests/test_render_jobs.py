"""Frames rendered by worker processes (quadbug_mj.outputs.render.parallel) and ``--jobs``.

Independent checks: the frames the parallel path hands to the encoder are
compared bit for bit with the serial renderer's own (frame() called in order
in this process, the path used since the first video); the paper's tables with
--jobs 2 are compared with --jobs 1, cell by cell, apart from the controller's
wall-clock timings; failures are provoked in real worker processes (a
framebuffer MuJoCo refuses, a worker killed) and the folder read back.
"""

from __future__ import annotations

import csv
import json
import os
import signal

import numpy as np
import pytest

from quadbug_mj.outputs.gl_backend import configure_gl_backend

configure_gl_backend()

from quadbug_mj import cli

from quadbug_mj.cli import args as cli_args, paper, to_folder
from quadbug_mj.outputs.render import encoding  # noqa: E402
from quadbug_mj.errors import RenderError  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission  # noqa: E402
from quadbug_mj.outputs.files import load_result  # noqa: E402
from quadbug_mj.outputs.render import FlightRenderer, VideoSettings, frame_indices, read_video_info  # noqa: E402
from quadbug_mj.outputs.render.parallel import (BLOCK_FRAMES, RenderPool, ReplayWorld, check_jobs,  # noqa: E402
                                    default_jobs, frame_owner, render_video_parallel)

SMALL = dict(width=160, height=120, progress=False)


@pytest.fixture(scope="module")
def flight():
    """paper-2, Bug2, 2.2 s, from 1 m north of rect_1 (10 m tall) flying north:
    the chase camera's view back is blocked at first, so its pose is steeper and
    closer, then eases back frame by frame (the smoothing a worker must replay);
    66 frames at 30 fps, 9 blocks of 8 dealt to the workers."""
    mission = prepare_mission("paper-2", MissionSettings(planner="bug2", max_time_s=2.2, record_prediction=True,
                                                         start_xyz=(3.25, 4.6, 5.0), goal_xyz=(3.25, 8.0, 5.0)))
    result = mission.fly()
    return mission, result


def _serial_frames(result, world, settings):
    idx = frame_indices(len(result.times_s), result.sample_time_s, settings.fps)
    with FlightRenderer(result, world, settings) as fr:
        return [fr.frame(int(k)).copy() for k in idx]


def _capture_encoder(monkeypatch):
    """Keep a copy of every frame the encoder is handed (and still encode)."""
    seen = []
    real = encoding.write_video

    def spy(frames, path, **kw):
        return real((seen.append(f.copy()) or f for f in frames), path, **kw)

    monkeypatch.setattr(encoding, "write_video", spy)  # parallel reads it from there
    return seen


@pytest.mark.parametrize("jobs", [2, 3])
def test_parallel_frames_equal_the_serial_frames_bit_for_bit(flight, tmp_path, monkeypatch, jobs):
    mission, result = flight
    vs = VideoSettings(**SMALL)
    serial = _serial_frames(result, mission.world, vs)
    assert len(serial) > 2 * BLOCK_FRAMES, "every worker gets frames"
    seen = _capture_encoder(monkeypatch)
    stats = render_video_parallel(result, mission.world, tmp_path / "v.mp4", vs, jobs)
    assert stats.jobs == jobs and len(stats.workers) == jobs
    assert sum(w["frames"] for w in stats.workers) == len(serial)
    assert len(seen) == len(serial)
    differing = [j for j, (a, b) in enumerate(zip(seen, serial)) if not np.array_equal(a, b)]
    assert differing == [], f"frames {differing[:10]} differ from the serial renderer's"
    # the chase camera moved between frames (so its smoothing was exercised), and the video is whole
    assert not np.array_equal(serial[0][:, :80], serial[-1][:, :80])
    assert read_video_info(tmp_path / "v.mp4") == {"frames": len(serial), "size": (160, 120), "fps": 30.0}


def test_chase_poses_are_the_ones_frame_chooses(flight):
    mission, result = flight
    vs = VideoSettings(**SMALL)
    idx = frame_indices(len(result.times_s), result.sample_time_s, vs.fps)
    with FlightRenderer(result, mission.world, vs) as fr:
        poses = fr.chase_poses(idx)
        chosen = []
        for k in idx:
            fr.frame(int(k))
            chosen.append((fr.chase.distance, fr.chase.elevation))
    assert np.array_equal(poses, np.array(chosen))
    assert poses[0, 1] < -30.0 and np.ptp(poses[:, 1]) > 10.0, "the pose should start steep and ease back"


def test_frames_are_dealt_in_blocks_round_robin():
    owners = [frame_owner(j, 3) for j in range(6 * BLOCK_FRAMES)]
    assert owners == [b % 3 for b in range(6) for _ in range(BLOCK_FRAMES)]


def test_replay_world_pickles_the_compiled_model_exactly(flight):
    import pickle
    mission, _ = flight
    rw = pickle.loads(pickle.dumps(ReplayWorld.from_world(mission.world)))
    m0, m1 = mission.world.model, rw.model
    for field in ("geom_size", "geom_pos", "geom_rgba", "mat_rgba", "tex_data", "site_pos", "body_mass"):
        assert np.array_equal(getattr(m0, field), getattr(m1, field)), field
    assert rw.ir_site_ids == tuple(int(i) for i in mission.world.ir_site_ids)


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2", True, None])
def test_check_jobs_refuses(bad):
    with pytest.raises(ValueError, match="jobs must be a whole number of processes >= 1"):
        check_jobs(bad)
    assert check_jobs(np.int64(2)) == 2 and default_jobs() >= 1


@pytest.mark.parametrize("command", ["fly", "paper"])
@pytest.mark.parametrize("value", ["0", "-2", "x", "1.5", ""])
def test_bad_jobs_exit_2_with_a_message_and_nothing_written(tmp_path, capsys, command, value):
    out = tmp_path / "o"
    args = [command] + (["paper-2"] if command == "fly" else []) + ["--jobs", value, "--out", str(out)]
    assert cli.main(args) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "--jobs" in err and "whole number of processes >= 1" in err and repr(value) in err, err
    assert not out.exists()


def test_an_error_in_a_worker_is_a_render_error_naming_it_and_leaves_no_video(flight, tmp_path, monkeypatch):
    """The worker gets a ReplayWorld whose vehicle joint address is off the model
    (the parent renders with the real world): its renderer fails there, in the
    worker process, and the parent reports it."""
    from quadbug_mj.outputs.render import parallel as render_jobs
    mission, result = flight
    real = ReplayWorld.from_world

    def broken(world):
        rw = real(world)
        return ReplayWorld(**{**rw.__dict__, "qpos_adr": 10 ** 6})

    monkeypatch.setattr(render_jobs.ReplayWorld, "from_world", staticmethod(broken))
    with pytest.raises(RenderError, match=r"render worker 1 of 2 failed: \w+Error"):
        render_video_parallel(result, mission.world, tmp_path / "v.mp4", VideoSettings(**SMALL), 2)
    assert list(tmp_path.iterdir()) == []


def test_a_killed_worker_is_a_render_error_and_leaves_no_video(flight, tmp_path):
    mission, result = flight
    pool = RenderPool(2)
    victim = pool._workers.procs[1]
    os.kill(victim.pid, signal.SIGKILL)
    victim.join(timeout=30)
    with pytest.raises(RenderError, match=r"render worker 1 of 2 stopped \(exit code -9\)"):
        pool.render(result, mission.world, tmp_path / "v.mp4", VideoSettings(**SMALL))
    assert list(tmp_path.iterdir()) == []
    assert not any(p.is_alive() for p in pool._workers.procs if p is not None)


def test_fly_to_folder_with_a_failing_renderer_exits_3_with_the_figures_and_no_video(tmp_path):
    """A frame beyond Mesa's 16384 px framebuffer: MuJoCo refuses it (the command
    line checks this before flying; the API does not)."""
    mission = prepare_mission("paper-2", MissionSettings(planner="bug2", max_time_s=0.5, record_prediction=True))
    bad = VideoSettings(width=2 * 40000, height=64, progress=False)
    code, result, d = to_folder.fly_to_folder(mission, tmp_path, video=True, video_settings=bad, jobs=2)
    assert code == cli.EXIT_INCOMPLETE
    assert d["outputs"]["complete"] is False
    assert any(e.startswith("video: MuJoCo cannot render") and "framebuffer" in e
               for e in d["output_errors"]), d["output_errors"]
    assert "video" not in d["outputs"]["files"] and not (tmp_path / "video.mp4").exists()
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["angles.png", "path.png", "result.json", "series.npz", "xyz.png"], names  # the figure process drew them
    for n in ("angles.png", "path.png", "xyz.png"):
        assert (tmp_path / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fly_with_jobs_2_writes_every_output(tmp_path, capsys):
    out = tmp_path / "o"
    code = cli.main(["fly", "paper-2", "--goal", "2", "1", "5", "-q", "--jobs", "2", "--video-size", "160x120",
                     "--out", str(out)])
    stdout = capsys.readouterr().out
    assert code == cli.EXIT_REACHED, stdout
    d = json.loads((out / "result.json").read_text())
    assert d["outputs"]["complete"] and d["video"]["jobs"] == 2
    assert list(d["outputs"]["files"]) == ["path", "xyz", "angles", "video", "series"]  # as in-process (json: after)
    info = read_video_info(out / "video.mp4")
    assert info["frames"] == d["video"]["frames"] and abs(info["frames"] - 30.0 * d["sim_time_s"]) <= 1
    assert sorted(p.name for p in out.iterdir()) == ["angles.png", "path.png", "result.json", "series.npz",
                                                     "video.mp4", "xyz.png"]


# a goal 0.4 m from each paper map's start, free of obstacles (as tests/test_cli_exits.py)
HOPS = {"paper-1": [1.4, 1.0, 5.0], "paper-2": [1.4, 1.0, 5.0], "paper-3": [1.5, 7.1, 5.0]}
WALL_CLOCK_COLUMNS = {"controller_median_ms", "controller_p99_ms"}


def _hops(monkeypatch):
    """The paper's six flights as hops. The options are edited in the Namespace
    that ``quadbug paper`` also hands to its worker processes, so they fly the same."""
    real = cli_args.mission_from_args

    def hop(ns, *, record_prediction):
        ns.goal = list(HOPS[ns.map])
        return real(ns, record_prediction=record_prediction)

    monkeypatch.setattr(cli_args, "mission_from_args", hop)


def _strip_wall_clock(d):
    """The result without what the wall clock decides (times, the folder's name)."""
    if isinstance(d, dict):
        return {k: _strip_wall_clock(v) for k, v in d.items()
                if not any(w in k for w in ("wall", "realtime", "controller_ms", "controller_time", "figures_s", "folder"))}
    if isinstance(d, list):
        return [_strip_wall_clock(v) for v in d]
    return d


def test_paper_with_jobs_2_writes_the_tables_and_results_of_jobs_1(tmp_path, monkeypatch, capsys):
    _hops(monkeypatch)
    outs = {}
    for jobs in ("1", "2"):
        out = tmp_path / f"j{jobs}"
        code = cli.main(["paper", "--no-video", "-q", "--jobs", jobs, "--out", str(out)])
        stdout = capsys.readouterr().out
        assert code == cli.EXIT_REACHED, stdout
        assert "paper: 6 of 6 flights reached" in stdout
        # summaries in the paper's order either way
        order = [line.split(":")[0] for line in stdout.splitlines() if " / " in line and "reached after" in line]
        assert order == [f"{m} / {p}" for m in paper.PAPER_MAPS for p in paper.PAPER_PLANNERS]
        outs[jobs] = out
    a, b = outs["1"], outs["2"]
    assert (a / "table2.csv").read_text() == (b / "table2.csv").read_text()
    t3a = list(csv.DictReader((a / "table3.csv").open()))
    t3b = list(csv.DictReader((b / "table3.csv").open()))
    assert len(t3a) == len(t3b) == 6
    for ra, rb in zip(t3a, t3b):
        assert {k: v for k, v in ra.items() if k not in WALL_CLOCK_COLUMNS} == \
               {k: v for k, v in rb.items() if k not in WALL_CLOCK_COLUMNS}
    for m in paper.PAPER_MAPS:
        for p in paper.PAPER_PLANNERS:
            # series.npz's checksum differs (controller_time_s is wall clock): the JSON is
            # compared without it, and every array read back but that one exactly
            da = json.loads((a / f"{m}-{p}" / "result.json").read_text())
            db = json.loads((b / f"{m}-{p}" / "result.json").read_text())
            for d in (da, db):
                d["series"].pop("sha256")
            assert _strip_wall_clock(da) == _strip_wall_clock(db), f"{m}-{p}"
            la, lb = load_result(a / f"{m}-{p}"), load_result(b / f"{m}-{p}")
            for key in [k for k in la if k == "series" or k.endswith("_series")]:
                for name, arr in la[key].items():
                    if name != "controller_time_s":
                        assert np.array_equal(arr, lb[key][name]), f"{m}-{p} {key}/{name}"
            assert sorted(x.name for x in (a / f"{m}-{p}").iterdir()) == \
                   sorted(x.name for x in (b / f"{m}-{p}").iterdir())
        assert (b / f"{m}-comparison.png").is_file()


def test_a_figure_process_failure_is_reported_not_lost(flight, tmp_path):
    """No map to draw on (None): plots fails in the figure process; the parent
    gets the error text (fly_to_folder records it as 'figures: ...')."""
    from quadbug_mj.outputs.render.parallel import FigureJob
    _, result = flight
    job = FigureJob()
    job.draw(result, None, tmp_path)
    with pytest.raises(RuntimeError, match="AttributeError"):
        job.result()
    assert not job._proc.is_alive()
