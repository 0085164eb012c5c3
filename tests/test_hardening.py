"""Hardening (issue 12): odd but possible inputs, as a table, and what each leaves.

Each row of ``CASES`` is an input (command line, and the map or files it needs),
the exit status, a fragment of the message (stderr for refusals and notices,
stdout for summaries) and what is left in --out afterwards (nothing at all for a
refusal: the folder must not even exist). Refusals happen before any flight, so
those rows take well under a second; the flights that should fly are 2 m hops
(about 4 s of simulated time). Ctrl-C runs in a subprocess (SIGINT).

Tolerances: the headroom and clearance figures come from MuJoCo's distance
between a sphere and a box, exact for that pair (printed to 1 mm).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from quadbug_mj.outputs.gl_backend import configure_gl_backend

configure_gl_backend()

import mujoco  # noqa: E402

from quadbug_mj import cli  # noqa: E402
from quadbug_mj.errors import MapError  # noqa: E402
from quadbug_mj.mission.flight import MAX_FLIGHT_TIME_S  # noqa: E402
from quadbug_mj.maps.loading import load_map  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, fly_mission, prepare_mission  # noqa: E402
from quadbug_mj.outputs.files import LOCK_NAME, OutputFolder, load_result  # noqa: E402
from quadbug_mj.sim.world import build_world  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
FIGURES = {"path.png", "xyz.png", "angles.png", "series.npz", "result.json"}


def write_map(folder: Path, body: str = "", *, head: str = "", start=(1, 1, 5), goal=(3, 1, 5),
              name: str = "m.xml", extra_custom: str = "") -> Path:
    """A small map: ground, optional elements, a 2 m free hop along y = 1 by default."""
    custom = "".join(f'<numeric name="{k}" data="{" ".join(map(str, v))}"/>'
                     for k, v in (("start", start), ("goal", goal)) if v is not None)
    text = (f'<mujoco>{head}<custom>{custom}<numeric name="sensor_range" data="0.4"/>{extra_custom}'
            f'</custom><worldbody><geom name="ground" type="plane" size="20 20 0.1"/>{body}'
            "</worldbody></mujoco>")
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


ROOF = '<geom name="roof" type="box" pos="2 1 {z}" size="0.2 0.5 0.05"/>'  # over the middle of the hop
HILL = ('<asset><hfield name="hill" nrow="5" ncol="5" size="2 2 6 0.1" '
        'elevation="0 0 0 0 0  0 0 0 0 0  0 0 1 0 0  0 0 0 0 0  0 0 0 0 0"/></asset>')


def bridge(bottom_z: float) -> str:  # a slab over the start, 1 m thick
    return f'<geom name="bridge" type="box" pos="1 1 {bottom_z + 0.5}" size="0.8 0.8 0.5"/>'


def many_boxes(n_side: int) -> str:  # n_side^2 small boxes from y = 3 on: beside the route
    return "".join(f'<geom type="box" pos="{0.5 * i:.2f} {3 + 0.5 * j:.2f} 5" size="0.1 0.1 5"/>'
                   for i in range(n_side) for j in range(n_side))


# (id, map builder or None for paper-2, extra args, exit, fragment, stream, left in --out)
# "left": None = --out does not exist; a set = exactly these files (hidden files included).
CASES = [
    # 1. the physics is the project's
    ("contact-disabled-roof-over-route", lambda t: write_map(
        t, ROOF.format(z=5.07), head='<option><flag contact="disable"/></option>'), [],
     1, "disables contact", "err", FIGURES),
    ("gravity-disabled-is-flown-with-gravity", lambda t: write_map(
        t, head='<option gravity="0 0 0"><flag gravity="disable"/></option>'), [],
     0, "<option gravity=\"0 0 0\"> replaced", "err", FIGURES),
    ("tiny-memory-is-resized", lambda t: write_map(t, head='<size memory="1K"/>'), [],
     0, "<size memory=\"1024\"> replaced", "err", FIGURES),
    ("map-integrator-and-wind-replaced", lambda t: write_map(
        t, head='<option integrator="RK4" wind="5 0 0" density="1.2"/>'), [],
     0, "integrator=\"rk4\"> replaced", "err", FIGURES),
    ("reserved-key-hover", lambda t: write_map(t, head='<keyframe><key name="hover"/></keyframe>'), [],
     2, "key 'hover', reserved for the vehicle", "err", None),
    ("reserved-geom-vehicle-hub", lambda t: write_map(
        t, '<geom name="vehicle/hub" type="box" pos="5 5 5" size="0.1 0.1 0.1"/>'), [],
     2, "geom 'vehicle/hub', reserved for the vehicle", "err", None),
    # 2. endpoints in 3-D, at the altitude flown
    ("goal-inside-obstacle-at-flown-altitude", lambda t: write_map(
        t, '<geom name="high" type="box" pos="3 1 8.5" size="0.5 0.5 1.5"/>', start=(1, 1, 5),
        goal=(3, 1, 5)), ["--start", "1", "1", "8", "--goal", "3", "1", "8"],
     2, "goal (3, 1, 8) is inside obstacle 'high'", "err", None),
    ("start-under-bridge-low-headroom", lambda t: write_map(t, bridge(5.2)), [],
     2, "start (1, 1, 5) is under obstacle 'bridge' with 0.200 m of headroom", "err", None),
    ("start-under-bridge-flies", lambda t: write_map(t, bridge(5.45)), [],
     0, "reached", "out", FIGURES),
    ("start-inside-heightfield-hill", lambda t: write_map(
        t, '<geom name="hill" type="hfield" hfield="hill" pos="1 1 0"/>', head=HILL), [],
     2, "start (1, 1, 5) is inside obstacle 'hill'", "err", None),
    ("start-over-heightfield-hill-too-low", lambda t: write_map(
        t, '<geom name="hill" type="hfield" hfield="hill" pos="1 1 -1.2"/>', head=HILL), [],
     2, "is over obstacle 'hill' (a height field) with only 0.200 m", "err", None),
    ("start-over-a-raised-floor-plane", lambda t: write_map(
        t, '<geom name="deck" type="plane" pos="0 0 4.8" size="20 20 0.1"/>'), [],
     2, "is over obstacle 'deck', 0.200 m above it", "err", None),
    ("thousands-of-obstacles-beside-the-route", lambda t: write_map(t, many_boxes(45)), [],
     0, "reached", "out", FIGURES),
    # 3. limits, before flying, naming the option and the range
    ("speed-1000", None, ["--speed", "1000"], 2, "speed_mps (--speed) = 1000 m/s is outside the allowed 0.02..5",
     "err", None),
    ("speed-true-slow", None, ["--speed", "0.001"], 2, "outside the allowed 0.02..5 m/s", "err", None),
    ("slow-speed-flies", lambda t: write_map(t, goal=(1.6, 1, 5)), ["--speed", "0.1"],
     0, "reached", "out", FIGURES),
    # (2 m, refused while the ring was the follower's too, is a lookout ring now: the
    # limit is the planners' MAX_LOOKOUT_RANGE_M, 4 m; tests/test_lookout_ring.py flies 2 m)
    ("sensor-range-4.5", None, ["--sensor-range", "4.5"], 2,
     "sensor_range_m (--sensor-range) = 4.5 m is outside the allowed 0.05..4 m", "err", None),
    ("seconds-beyond-cap", None, ["--seconds", "1e6"], 2, "86400 s (24 h), got 1e+06 (option --seconds)",
     "err", None),
    ("straight-line-beyond-the-cap", lambda t: write_map(t, goal=(1801, 1, 5)), ["--speed", "0.02"],
     2, "the straight line alone takes 90000 s", "err", None),
    ("fps-1000", None, ["--fps", "1000", "--no-video"], 2, "--fps must be in (0, 240]", "err", None),
    ("video-size-beyond-framebuffer", None, ["--video-size", "100000x100000"], 2,
     "beyond this renderer's maximum framebuffer", "err", None),
]


def _run(args, capsys):
    code = cli.main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _left(out: Path):
    return None if not out.exists() else {p.name for p in out.iterdir()}


LONG = {"thousands-of-obstacles-beside-the-route"}  # 2025 geoms: ~10 s of figures and flight on a loaded machine


@pytest.mark.parametrize("case", [pytest.param(c, id=c[0], marks=[pytest.mark.long] if c[0] in LONG else [])
                                  for c in CASES])
def test_hardening_table(case, tmp_path, capsys):
    _, build, extra, want_code, fragment, stream, want_left = case
    source = "paper-2" if build is None else str(build(tmp_path / "map"))
    if build is None:
        extra = ["--goal", "3", "1", "5"] + extra  # a 2 m hop on paper-2 if it flew at all
    out = tmp_path / "out"
    video = [] if "--video-size" in extra else ["--no-video"]
    code, sout, serr = _run(["fly", source, "-q", "--out", str(out), *video, *extra], capsys)
    text = serr if stream == "err" else sout
    assert code == want_code, (sout, serr)
    assert fragment in " ".join(text.split()), (sout, serr)
    assert _left(out) == want_left
    if want_code == 2:  # a refusal is one line on stderr and nothing else
        assert len(serr.strip().splitlines()) == 1 and sout == ""
    if want_left is not None:  # every flight: invariants on the result read back
        d = load_result(out)  # the summary and its series.npz (checksum, keys, shapes)
        assert d["outputs"]["complete"] and d["output_errors"] == []
        assert len(d["series"]["time_s"]) == d["series_file"]["rows"] == round(d["sim_time_s"] / 0.02)
        assert d["mujoco_version"] == mujoco.__version__
        assert (d["outcome"] == "reached") == (code == 0)
        if d["outcome"] == "reached":
            assert d["contacts"] == 0 and d["final_error_m"] < 0.01  # arrival: within 1 cm


def test_contact_disabled_map_collides_under_a_low_roof(tmp_path, capsys):
    """The roof 1.5 cm below the top of the rotor discs (underside 5.02 m, discs to 5.035 m): with the
    map's contact flag honoured this flew "reached, contacts 0"; here contacts count."""
    path = write_map(tmp_path, ROOF.format(z=5.07), head='<option><flag contact="disable"/></option>')
    code, sout, serr = _run(["fly", str(path), "-q", "--no-video", "--out", str(tmp_path / "o")], capsys)
    d = json.loads((tmp_path / "o" / "result.json").read_text())
    assert code == 1 and d["outcome"] == "collision" and d["contacts"] >= 1
    assert any("disables contact" in n for n in d["physics_notices"])


def test_project_physics_in_the_compiled_world(tmp_path):
    """Every replaced option reads back as the project's value in the flight's model."""
    head = ('<size memory="2K"/><option timestep="0.01" gravity="0 0 -1" wind="3 0 0" density="1.2" viscosity="1e-3" '
            'integrator="implicitfast" cone="elliptic"><flag contact="disable" gravity="disable" '
            'sensor="disable" override="enable"/></option>')
    body = ('<geom name="deaf" type="box" pos="5 5 5" size="0.5 0.5 5" contype="2" conaffinity="2"/>'
            '<geom name="padded" type="box" pos="5 8 5" size="0.5 0.5 5" margin="0.3" gap="0.1"/>')
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no attach conflict between the map's options and the vehicle's
        world = build_world(write_map(tmp_path, body, head=head))
    opt = world.model.opt
    assert opt.disableflags == 0 and opt.enableflags == 0
    assert np.array_equal(opt.gravity, [0, 0, -9.81]) and np.array_equal(opt.wind, [0, 0, 0])
    assert opt.density == 0 and opt.viscosity == 0
    assert opt.integrator == mujoco.mjtIntegrator.mjINT_EULER and opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    deaf, padded = world.model.geom("deaf"), world.model.geom("padded")
    assert int(deaf.conaffinity[0]) & 1  # collides with the vehicle's contype 1 now
    assert padded.margin[0] == 0 and padded.gap[0] == 0
    text = " ".join(world.physics_notices)
    assert world.model.opt.timestep == 0.002  # build_world's default, not the map's 0.01
    for fragment in ("timestep=\"0.01\"", "memory", "gravity", "wind", "density", "viscosity", "integrator", "cone",
                     "contact", "sensor", "override", "'deaf'", "'padded'"):
        assert fragment in text, fragment
    data = world.data  # the map's 2 KB arena would not hold a step; the resized one does
    for _ in range(10):
        mujoco.mj_step(world.model, data)
    assert world.warnings() == {}
    # gravity acts: free fall from hover with the rotors off, 10 steps of 5 ms
    world.reset()
    data.ctrl[:] = 0.0
    z0 = world.qpos[2]
    for _ in range(10):
        mujoco.mj_step(world.model, data)
    dt = world.model.opt.timestep
    # semi-implicit Euler: v_k = -k g dt, z drops by g dt^2 (1 + ... + 10) = 55 g dt^2 (float64 round-off)
    assert z0 - world.qpos[2] == pytest.approx(55 * 9.81 * dt * dt, rel=1e-9)


def test_a_paper_map_has_no_notices():
    world = build_world("paper-2")
    assert world.physics_notices == ()


def test_heightfield_footprint_drawn_at_the_flight_band(tmp_path):
    """The hill: one raised sample (6 m at the centre of a 4 x 4 m field) meets the 5 m band;
    its footprint is the grid cell round that sample (1 m square, x 0.5..1.5)."""
    path = write_map(tmp_path, '<geom name="hill" type="hfield" hfield="hill" pos="1 1 0"/>', head=HILL,
                     start=(4, 4, 5), goal=(6, 4, 5))
    spec = load_map(path)
    polys = [p for n, p in zip(spec.obstacle_names, spec.footprints) if n == "hill"]
    assert len(polys) == 1
    assert polys[0].area == pytest.approx(1.0)
    assert polys[0].bounds == pytest.approx((0.5, 0.5, 1.5, 1.5))
    assert not [n for n in load_map(path, altitude_band_m=(6.5, 7.0)).obstacle_names if n == "hill"]


def test_under_over_beside_are_told_apart(tmp_path):
    """MuJoCo's sphere-box distance: a box under, over and beside the endpoint."""
    box = '<geom name="b" type="box" pos="5 5 5" size="1 1 1"/>'
    path = write_map(tmp_path, box, start=None, goal=None)
    for start, fragment in [((5, 5, 3.8), "under obstacle 'b' with 0.200 m of headroom"),
                            ((5, 5, 6.3), "over obstacle 'b', 0.300 m above it"),
                            ((6.25, 5, 5), "is 0.250 m from obstacle 'b'"),
                            ((5, 5, 5), "inside obstacle 'b'")]:
        with pytest.raises(MapError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
            load_map(path, start_xyz=start, goal_xyz=(1, 1, 5))
    load_map(path, start_xyz=(5, 5, 3.6), goal_xyz=(1, 1, 5))  # 0.4 m of headroom > 0.38: allowed
    load_map(path, start_xyz=(5, 5, 6.4), goal_xyz=(1, 1, 5))


def test_time_limit_of_a_big_map_at_a_slow_speed_fits_the_cap(tmp_path):
    """2025 boxes: four times the Bug2 bound at 0.02 m/s is ~2e6 s; the default is the cap."""
    m = prepare_mission(write_map(tmp_path, many_boxes(45)), MissionSettings(speed_mps=0.02))
    assert m.max_time_s == MAX_FLIGHT_TIME_S
    with pytest.raises(ValueError, match=r"max_time_s must lie between .* got 1e\+06 \(option --seconds\)"):
        MissionSettings(max_time_s=1e6)


# ----------------------------------------------------------------------------- outputs
def _json_symlink(t, out):
    (t / "target.json").write_text("keep")
    (t / "link.json").symlink_to(t / "target.json")
    return ["--json", str(t / "link.json")], lambda: (t / "link.json").is_symlink() and (
        t / "target.json").read_text() == "keep"


def _json_fifo(t, out):
    os.mkfifo(t / "fifo.json")
    return ["--json", str(t / "fifo.json")], lambda: (t / "fifo.json").is_fifo()


def _json_device(t, out):
    return ["--json", os.devnull], lambda: Path(os.devnull).is_char_device()


def _out_file_is_a_link(t, out):
    out.mkdir()
    (out / "result.json").symlink_to(t / "elsewhere.json")
    return [], lambda: (out / "result.json").is_symlink()


def _series_file_is_a_link(t, out):
    out.mkdir()
    (t / "elsewhere.npz").write_bytes(b"keep")
    (out / "series.npz").symlink_to(t / "elsewhere.npz")
    return [], lambda: (out / "series.npz").is_symlink() and (t / "elsewhere.npz").read_bytes() == b"keep"


def _series_file_is_a_fifo(t, out):
    out.mkdir()
    os.mkfifo(out / "series.npz")
    return [], lambda: (out / "series.npz").is_fifo()


def _old_series_removed(t, out):
    """An earlier run's series.npz (here not even an NPZ): replaced by this run's, which
    the table's read-back (load_result: checksum, keys, shapes) then accepts."""
    out.mkdir()
    (out / "series.npz").write_bytes(b"an earlier run's series")
    return [str(write_map(t / "map"))], lambda: (out / "series.npz").read_bytes() != b"an earlier run's series"


def _json_is_the_series_file(t, out):
    return ["--json", str(out / "series.npz")], lambda: True


def _json_under_a_file(t, out):
    (t / "afile").write_text("")
    return ["--json", str(t / "afile" / "r.json")], lambda: (t / "afile").read_text() == ""


def _old_video_and_notes(t, out):
    out.mkdir()
    (out / "video.mp4").write_bytes(b"an old video of another map")
    (out / "notes.txt").write_text("mine")
    return [str(write_map(t / "map"))], lambda: (out / "notes.txt").read_text() == "mine"


def _folder_in_use(t, out):
    out.mkdir()
    other = OutputFolder(out)
    other.lock()  # another run holds it (flock: a second open file description conflicts)

    def check():
        left = {p.name for p in out.iterdir()}
        other.release()
        return left == {LOCK_NAME} and list(out.iterdir()) == []  # released: the lock file goes too
    return [], check


def _paper_folder_is_a_file(t, out):
    out.mkdir()
    (out / "paper-3-online-bug2").write_text("a file where a folder must go")
    return [], lambda: True


# (id, setup(tmp, out) -> (extra args, check of what the setup made), command, exit, fragment, stream,
#  left in --out: None = absent, a set = exactly these names)
OUTPUT_CASES = [
    ("json-through-a-symlink", _json_symlink, "fly", 2, "link.json is a symbolic link; quadbug writes only "
     "regular files and does not follow links: remove it or choose another path with --json", "err", None),
    ("json-a-fifo", _json_fifo, "fly", 2, "fifo.json is a FIFO", "err", None),
    ("json-a-device", _json_device, "fly", 2, f"--json {os.devnull} is a character device", "err", None),
    ("out-holds-a-link-under-an-output-name", _out_file_is_a_link, "fly", 2,
     "--out (its result.json)", "err", {"result.json"}),
    ("out-holds-a-link-as-series-npz", _series_file_is_a_link, "fly", 2,
     "--out (its series.npz)", "err", {"series.npz"}),
    ("out-holds-a-fifo-as-series-npz", _series_file_is_a_fifo, "fly", 2,
     "series.npz is a FIFO", "err", {"series.npz"}),
    ("old-series-npz-replaced", _old_series_removed, "fly", 0, "reached", "out", FIGURES),
    ("json-is-the-folders-series-npz", _json_is_the_series_file, "fly", 2,
     "series.npz is series.npz in the output folder, which the run writes; choose another path with --json",
     "err", None),
    ("json-under-a-file-names-json", _json_under_a_file, "fly", 2,
     "is not writable (File exists); choose another with --json", "err", None),
    ("old-video-removed-other-files-kept", _old_video_and_notes, "fly", 0,
     "(an earlier run's, not written by this one): video.mp4", "out", FIGURES | {"notes.txt"}),
    ("second-run-into-a-folder-in-use", _folder_in_use, "fly", 2,
     f"is in use by another quadbug run (pid {os.getpid()})", "err", {LOCK_NAME}),
    ("paper-checks-every-folder-first", _paper_folder_is_a_file, "paper", 2,
     "paper-3-online-bug2 is not writable", "err", {"paper-3-online-bug2"}),
]


@pytest.mark.parametrize("case", OUTPUT_CASES, ids=[c[0] for c in OUTPUT_CASES])
def test_outputs_table(case, tmp_path, capsys):
    _, setup, command, want_code, fragment, stream, want_left = case
    out = tmp_path / "out"
    extra, intact = setup(tmp_path, out)
    if command == "fly":
        source = extra.pop(0) if extra and extra[0].endswith(".xml") else "paper-2"
        args = ["fly", source, "--no-video", "-q", "--out", str(out), *extra]
    else:
        args = ["paper", "--no-video", "-q", "--out", str(out)]
    code, sout, serr = _run(args, capsys)
    assert code == want_code, (sout, serr)
    assert fragment in " ".join((serr if stream == "err" else sout).split()), (sout, serr)
    assert _left(out) == want_left
    if want_code == 2:
        assert len(serr.strip().splitlines()) == 1 and sout == ""
        assert "--out" not in serr or "--json" not in serr  # one option is named: the one at fault
    assert intact()  # the link, FIFO, device, other run's lock, the user's own file: untouched


# ----------------------------------------------------------------------------- the Python API
def test_api_arguments_are_validated_with_the_command_lines_messages(tmp_path, capsys):
    with pytest.raises(TypeError, match="settings must be a MissionSettings, got None"):
        fly_mission("paper-2", None)
    with pytest.raises(TypeError, match="map_source must be"):
        prepare_mission(3)
    assert MissionSettings(speed_mps=np.float32(0.5)).speed_mps == 0.5
    assert type(MissionSettings(sensor_range_m=np.float64(0.3)).sensor_range_m) is float
    assert MissionSettings(start_xyz=np.array([1, 1, 5])).start_xyz == (1.0, 1.0, 5.0)
    for kwargs, fragment in [(dict(speed_mps=True), "speed_mps (--speed) must be a number, got True"),
                             (dict(max_time_s=np.bool_(True)), "max_time_s (--seconds) must be a number"),
                             (dict(start_xyz=(True, 1, 5)), "start_xyz (--start) must be three finite"),
                             (dict(speed_mps="1"), "speed_mps (--speed) must be a number, got '1'"),
                             (dict(record_prediction=1), "record_prediction must be True or False")]:
        with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
            MissionSettings(**kwargs)
    with pytest.raises(ValueError) as api:
        MissionSettings(speed_mps=1000)
    code, _, serr = _run(["fly", "paper-2", "--no-video", "--speed", "1000", "--out", str(tmp_path / "o")],
                         capsys)
    assert code == 2 and str(api.value) in serr  # the same message


def test_reserved_names_are_listed(tmp_path):
    path = write_map(tmp_path, '<frame name="vehicle_start"/>', head='<keyframe><key name="hover"/></keyframe>')
    with pytest.raises(MapError, match="frame 'vehicle_start', key 'hover', reserved for the vehicle"):
        load_map(path)


# ----------------------------------------------------------------------------- Ctrl-C
def _spawn(args, cwd):
    env = dict(os.environ, PYTHONPATH=str(REPO), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.Popen([sys.executable, "-m", "quadbug_mj", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # its own process group, as a shell job


@pytest.mark.long
@pytest.mark.parametrize("when", ["flight", "video"])
def test_ctrl_c_exits_130_and_leaves_no_partial_file(tmp_path, when):
    out = tmp_path / "out"
    args = ["fly", "paper-3", "-q", "--out", str(out), "--video-size", "320x240"]
    proc = _spawn(args, tmp_path)
    deadline = time.monotonic() + 120
    marker = out / LOCK_NAME if when == "flight" else out / "path.png"
    while not marker.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5 if when == "flight" else 1.0)  # into the flight (66 s simulated) / the video
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole group: quadbug and its ffmpeg
    sout, serr = proc.communicate(timeout=60)
    assert proc.returncode == 130, serr
    assert "interrupted" in serr and "encod" not in serr
    assert not out.exists() or list(out.iterdir()) == []


def test_the_composed_world_judges_geoms_the_map_file_does_not_have(tmp_path):
    """A box added by edit_spec at the goal: only the composed world knows it; the check
    runs on a copy, so the flight's model keeps its box-shaped hub."""
    def add_block(spec):
        spec.worldbody.add_geom(name="added", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[3, 1, 5.6],
                                size=[0.3, 0.3, 0.3])  # underside 5.3 m: 0.3 m over the goal
    with pytest.raises(MapError, match=r"goal \(3, 1, 5\) is under obstacle 'added' with 0.300 m of headroom"):
        prepare_mission(write_map(tmp_path), edit_spec=add_block)
    m = prepare_mission(write_map(tmp_path, name="ok.xml"))
    hub = m.world.model.geom(m.world.vehicle_name("hub"))
    assert hub.type[0] == mujoco.mjtGeom.mjGEOM_BOX and np.allclose(hub.size, [0.06, 0.06, 0.025])


def test_a_user_mesh_over_the_start_is_judged_in_3d(tmp_path):
    """A 2 x 2 x 1 m slab mesh (--mesh) over the start: 0.5 m of headroom flies, 0.2 m is
    refused as *under* it (not "inside", as its footprint over the band would say)."""
    import trimesh

    from quadbug_mj.maps.meshes import MeshObstacle
    stl = tmp_path / "slab.stl"
    trimesh.creation.box(extents=(2.0, 2.0, 1.0)).export(stl)  # centred on its origin
    path = write_map(tmp_path)
    prepare_mission(path, meshes=[MeshObstacle(stl, pos_xyz=(1, 1, 6.0))])  # underside 5.5 m
    with pytest.raises(MapError, match=r"start \(1, 1, 5\) is under obstacle 'mesh0' with 0.200 m of headroom"):
        prepare_mission(path, meshes=[MeshObstacle(stl, pos_xyz=(1, 1, 5.7))])
    with pytest.raises(MapError, match=r"start \(1, 1, 5\) is inside obstacle 'mesh0'"):
        prepare_mission(path, meshes=[MeshObstacle(stl, pos_xyz=(1, 1, 5.0))])


def test_planner_records_grow_instead_of_allocating_the_whole_time_limit():
    """A 24 h limit is 4.3 million periods: the scan record starts at 4096 rows and doubles."""
    from quadbug_mj.mission.reference import PlannerReference

    m = prepare_mission("paper-2", MissionSettings(goal_xyz=(3, 1, 5)))
    max_steps = int(MAX_FLIGHT_TIME_S / 0.02) + 2
    source = PlannerReference(m.world, m.planner, 5.0, max_steps)
    assert source.scan_m.shape[0] == 4096
    state = np.zeros(12)
    state[[8, 10]] = 1.0  # x, y at the start
    for k in range(5000):
        source.reference(0.02 * k, state)
    assert source.scan_m.shape[0] == 8192 and source.m_lines.shape[0] == 8192
    assert np.isfinite(source.m_lines[4999]).all() and np.all(source.m_lines[4999] == source.m_lines[0])
    # rows kept across the growth (the vehicle stands still: every scan alike); rows from
    # 5000 on are not written yet, and not filled either (never read: a result takes [:n])
    assert np.array_equal(source.scan_m[4095], source.scan_m[0])
    assert np.array_equal(source.scan_m[4999], source.scan_m[0])
    assert len(source.modes) == 5000


# --- check_clearance_3d on its own: a hand-built model, R chosen by the test ---

PROBE_MODEL = ('<mujoco>{head}<worldbody>{body}<body name="probe" mocap="true">'
               '<geom name="probe" type="sphere" size="0.05" contype="0" conaffinity="0"/></body>'
               '</worldbody></mujoco>')


def _clearance(body: str, xyz, radius_m: float, head: str = HILL):
    """check_clearance_3d over the geoms of ``body`` with a mocap probe; returns the
    model and the probe's id (for what the check leaves behind)."""
    from quadbug_mj.maps.clearance import check_clearance_3d

    model = mujoco.MjModel.from_xml_string(PROBE_MODEL.format(head=head, body=body))
    data = mujoco.MjData(model)
    probe = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "probe")

    def place(p):
        data.mocap_pos[0] = p
        mujoco.mj_kinematics(model, data)

    try:
        check_clearance_3d(model, data, probe, place, [g for g in range(model.ngeom) if g != probe],
                           [("start", xyz)], radius_m, "test.xml")
    finally:
        # the probe is given back as it came, refused or not (the doc's promise)
        assert model.geom_size[probe].tolist() == [0.05, 0.0, 0.0] and model.geom_rbound[probe] == 0.05
    return model


HILL_GEOM = '<geom name="hill" type="hfield" hfield="hill" pos="1 1 0"/>'


def test_a_start_beside_the_hills_peak_inside_the_hill_is_refused():
    """HILL's peak: 6 m at (1, 1), falling linearly to 0 at (2, 1) along the grid
    line y = 1 (a triangle edge: the surface there is exactly linear), so 4.5 m at
    x = 1.25. A start at z = 4.3 there is inside the hill (0.2 m under the surface),
    though 0.25 m from the peak's column and 1.7 m under its top."""
    with pytest.raises(MapError, match=r"start \(1.25, 1, 4.3\) is inside obstacle 'hill' \(a height field "
                                       r"whose surface there is at z = 4.500 m\)"):
        _clearance(HILL_GEOM, (1.25, 1, 4.3), 0.38)
    # the same point above a sunken hill (base 2 m down: surface 2.5 m) is clear by 1.8 m
    _clearance(HILL_GEOM.replace('pos="1 1 0"', 'pos="1 1 -2"'), (1.25, 1, 4.3), 0.38)
    # the hill moved to y = -8 (its base still at z = 0): the same start beside its peak, inside
    with pytest.raises(MapError, match=r"start \(1.25, -8, 4.3\) is inside obstacle 'hill' \(a height field "
                                       r"whose surface there is at z = 4.500 m\)"):
        _clearance(HILL_GEOM.replace('pos="1 1 0"', 'pos="1 -8 0"'), (1.25, -8, 4.3), 0.38)


def test_a_start_over_the_hills_flank_is_judged_by_the_highest_point_of_its_disc():
    """Start (1.5, 1, z): the surface under it is 3 m, but the ring of R = 0.38
    reaches x = 1.12 toward the peak (its 180-deg point, on the grid line y = 1):
    6 * (1 - 0.12) = 5.28 m, the highest sampled. z = 5.5 leaves 0.22 m < R: refused,
    with the height to climb to (5.28 + 0.38 = 5.66 m); z = 5.7 is clear."""
    with pytest.raises(MapError, match=r"start \(1.5, 1, 5.5\) is over obstacle 'hill' \(a height field\) "
                                       r"with only 0.220 m to its surface, within the vehicle radius 0.38 m; "
                                       r"raise the start to z >= 5.66 m"):
        _clearance(HILL_GEOM, (1.5, 1, 5.5), 0.38)
    _clearance(HILL_GEOM, (1.5, 1, 5.7), 0.38)
    # half the disc: R = 0.19 reaches x = 1.31 only (4.14 m): z = 4.5 is 0.36 m clear of it
    _clearance(HILL_GEOM, (1.5, 1, 4.5), 0.19)


def test_beside_a_box_the_distance_told_is_the_true_one_even_beyond_a_small_cap():
    """A big vehicle (R = 2 m) 1.5 m beside a box face: the message gives 1.500 m
    (MuJoCo's exact sphere-box distance, printed to 1 mm), and the probe comes back."""
    box = '<geom name="b" type="box" pos="5 5 5" size="1 1 1"/>'
    with pytest.raises(MapError, match=r"start \(7.5, 5, 5\) is 1.500 m from obstacle 'b', within the "
                                       r"vehicle radius 2.0 m"):
        _clearance(box, (7.5, 5, 5), 2.0)
    with pytest.raises(MapError, match=r"start \(5, 5, 5\) is inside obstacle 'b'"):
        _clearance(box, (5, 5, 5), 2.0)
    _clearance(box, (8.1, 5, 5), 2.0)  # 2.1 m from the face: clear


def test_exactly_the_vehicle_radius_over_a_height_field_is_clear():
    """The rule is "too near when the highest sampled surface is above z - R": a peak of
    4 m, R = 0.25 m and the start at (1.25, 1, 4.25), whose R ring's 180-deg point is the
    peak itself (1, 1) -- binary fractions all, so the surface read is 4.0 exactly and
    the clearance exactly R: clear. A hair lower is refused."""
    hill4 = HILL.replace('size="2 2 6 0.1"', 'size="2 2 4 0.1"')
    _clearance(HILL_GEOM, (1.25, 1, 4.25), 0.25, head=hill4)
    with pytest.raises(MapError, match=r"with only 0.250 m to its surface"):
        _clearance(HILL_GEOM, (1.25, 1, 4.2499), 0.25, head=hill4)


@pytest.mark.parametrize("radius_m, offset_m", [(0.38, 0.3), (2.0, 1.5)])
def test_a_start_off_a_box_corner_within_its_aabb_margin_but_clear_is_accepted(radius_m, offset_m):
    """Off the corner (6, 6) of the box 4..6 by (d, d) in x and y: within R of the box's
    bounding box in each axis (d < R), but sqrt(2) d > R from the corner: clear. Slightly
    nearer the corner (d = R / sqrt(2) - 1 mm) is refused, with the corner distance."""
    box = '<geom name="b" type="box" pos="5 5 5" size="1 1 1"/>'
    _clearance(box, (6 + offset_m, 6 + offset_m, 5), radius_m)
    d = radius_m / math.sqrt(2) - 0.001
    with pytest.raises(MapError, match=rf"is {math.sqrt(2) * d:.3f} m from obstacle 'b'"):
        _clearance(box, (6 + d, 6 + d, 5), radius_m)


def test_a_rotated_box_is_found_by_its_world_bounding_box():
    """A 2 x 0.2 m bar turned 90 deg about z (MJCF degrees) lies along y: a start 0.8 m from its centre
    along y (inside it) is refused; along x it is 0.8 - 0.1 = 0.7 m off, clear."""
    bar = '<geom name="bar" type="box" pos="5 5 5" size="1 0.1 1" euler="0 0 90"/>'
    with pytest.raises(MapError, match=r"start \(5, 5.8, 5\) is inside obstacle 'bar'"):
        _clearance(bar, (5, 5.8, 5), 0.38)
    _clearance(bar, (5.8, 5, 5), 0.38)


def _ramp(toward_deg: float) -> str:
    """A 4 x 4 m height field at the origin whose surface is the plane rising toward
    ``toward_deg``: 4 m at the centre, 8 / (4 (cos + sin)) = 1.464 m a metre uphill for
    60 deg (a plane sampled at the grid's vertices: each triangle is the plane itself).
    The MJCF's first elevation row is the field's +y edge."""
    c, s = math.cos(math.radians(toward_deg)), math.sin(math.radians(toward_deg))
    grid = np.linspace(-2.0, 2.0, 9)
    rows = [[(x * c + y * s + 2 * (c + s)) / (4 * (c + s)) for x in grid] for y in grid[::-1]]
    elevation = " ".join(f"{v:.12f}" for row in rows for v in row)
    return f'<asset><hfield name="ramp" nrow="9" ncol="9" size="2 2 8 0.1" elevation="{elevation}"/></asset>'


def test_a_slope_rising_toward_60_deg_is_read_at_its_rims_highest_point():
    """Over a plane rising toward 60 deg, the highest point of the disc of R = 1 m is on
    its rim at 60 deg: 4 + 1.464 = 5.464 m (the rings are sampled every 30 deg from +x,
    60 deg among them). A start at z = 6 has 0.536 m to it (printed to 1 mm; the field's
    float32 heights are good to 1e-6 m), and the height to climb to is 6.46 m; 6.47 is clear."""
    ramp = '<geom name="ramp" type="hfield" hfield="ramp" pos="0 0 0"/>'
    with pytest.raises(MapError, match=r"start \(0, 0, 6\) is over obstacle 'ramp' \(a height field\) "
                                       r"with only 0.536 m to its surface, within the vehicle radius 1.0 m; "
                                       r"raise the start to z >= 6.46 m"):
        _clearance(ramp, (0, 0, 6), 1.0, head=_ramp(60))
    _clearance(ramp, (0, 0, 6.47), 1.0, head=_ramp(60))


def test_a_start_exactly_on_a_height_fields_surface_is_over_it_not_inside():
    """The centre inside means strictly below the surface: a start exactly on the 4 m
    peak of the hill (binary fractions: the surface read is 4.0 exactly) is over it with
    0.000 m to spare, refused as such; 0.1 mm lower it is inside."""
    hill4 = HILL.replace('size="2 2 6 0.1"', 'size="2 2 4 0.1"')
    with pytest.raises(MapError, match=r"start \(1, 1, 4\) is over obstacle 'hill' \(a height field\) "
                                       r"with only 0.000 m to its surface"):
        _clearance(HILL_GEOM, (1, 1, 4.0), 0.25, head=hill4)
    with pytest.raises(MapError, match=r"start \(1, 1, 3.9999\) is inside obstacle 'hill' \(a height field "
                                       r"whose surface there is at z = 4.000 m\)"):
        _clearance(HILL_GEOM, (1, 1, 3.9999), 0.25, head=hill4)


def test_a_sphere_exactly_touching_a_box_is_clear():
    """Too near is a distance < 0: the sphere of R = 0.5 m around (6.5, 5, 5) touches the
    box's face x = 6 (MuJoCo's sphere-box distance, exactly 0 for these binary fractions)
    and is clear; 0.1 mm nearer it is refused, 0.500 m from the face (printed to 1 mm)."""
    box = '<geom name="b" type="box" pos="5 5 5" size="1 1 1"/>'
    _clearance(box, (6.5, 5, 5), 0.5)
    with pytest.raises(MapError, match=r"start \(6.4999, 5, 5\) is 0.500 m from obstacle 'b', within"):
        _clearance(box, (6.4999, 5, 5), 0.5)


@pytest.mark.parametrize("edge_z, sign, told", [(4.0, -1, "under obstacle 'b' with 0.354 m of headroom"),
                                                 (6.0, 1, "over obstacle 'b', 0.354 m above it")])
def test_exactly_45_deg_off_a_box_edge_is_beside_it(edge_z, sign, told):
    """The nearest point is an edge of the box 4..6 at x = 6: seen from (6.25, 5, edge
    +- 0.25) it is as far across as up or down (binary fractions: exactly 45 deg), which
    is beside, told by the distance 0.25 sqrt 2 = 0.354 m; 0.1 mm further below (or
    above) the edge it is under (or over)."""
    box = '<geom name="b" type="box" pos="5 5 5" size="1 1 1"/>'
    z = edge_z + sign * 0.25
    with pytest.raises(MapError, match=rf"start \(6.25, 5, {z:g}\) is 0.354 m from obstacle 'b', within"):
        _clearance(box, (6.25, 5, z), 0.5)
    z = edge_z + sign * 0.2501
    with pytest.raises(MapError, match=rf"start \(6.25, 5, {z:g}\) is {told}"):
        _clearance(box, (6.25, 5, z), 0.5)
