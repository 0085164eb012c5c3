"""User obstacle meshes: placement, concave collision vs rays, footprints, cache, bad files.

The test obstacle is a U-shaped prism written with trimesh (as a user would):
outer x -3..3, y 0..5 m, courtyard x -1.2..1.2, y 1.2..5 m (open towards +y),
z 0..10 m, origin at the middle of the base's outer face on the ground.
Its convex hull is the 6 x 5 m block, so inside the courtyard a hull collides
while every ray reports free space.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quadbug_mj.cli.mesh_args import parse_mesh_args
import trimesh
from shapely.geometry import Polygon

from quadbug_mj.maps.meshes import decomposition as meshes_mod
from quadbug_mj.errors import MapError, MeshError
from quadbug_mj.mission.flight import Outcome
from quadbug_mj.maps.loading import load_map
from quadbug_mj.maps.meshes import (DecompositionSettings, MeshObstacle, cache_paths, decompose,
                               decomposition_fidelity, footprint, mesh_edit_spec,
                               prism_mesh, validate_mesh)
from quadbug_mj.mission.assembly import MissionSettings, fly_mission, prepare_mission
from quadbug_mj.sim.sensing import read_scan
from quadbug_mj.sim.world import build_world

U_OUTLINE = [(-3.0, 0.0), (3.0, 0.0), (3.0, 5.0), (1.2, 5.0), (1.2, 1.2),
             (-1.2, 1.2), (-1.2, 5.0), (-3.0, 5.0)]
U_AREA_M2 = 6.0 * 5.0 - 2.4 * 3.8
EXAMPLE = Path(__file__).resolve().parent.parent / "models" / "meshes" / "u_building.stl"
DEMO_MAP = Path(__file__).resolve().parent.parent / "models" / "maps" / "mesh-demo.xml"
# STL stores float32: a coordinate of up to 10 m is off by at most 2^-24 * 16 m ~ 1e-6 m,
# and MuJoCo keeps mesh vertices in float32 as well; 1e-5 m covers both with margin.
FLOAT32_TOL_M = 1e-5
# Ray vs plane in double precision from float32 wall coordinates that are exact to
# 5e-8 m (1.2 and 3.0 in float32): 1e-6 m as in tests/test_world.py.
RAY_TOL_M = 1e-6


def u_trimesh(scale: float = 1.0, width_m: float = 6.0) -> trimesh.Trimesh:
    outline = [(x * width_m / 6.0, y) for x, y in U_OUTLINE]
    v, f = prism_mesh(Polygon(outline), 0.0, 10.0)
    return trimesh.Trimesh(v * scale, f, process=False)


@pytest.fixture(scope="session")
def u_stl(tmp_path_factory) -> Path:
    """The U as binary STL in a session folder (decomposed once, then cached)."""
    path = tmp_path_factory.mktemp("u") / "u.stl"
    u_trimesh().export(path)  # trimesh writes binary STL
    return path


def ground_map(tmp_path: Path, start="0 -2 5", goal="0 8 5", rng="0.4", name="ground.xml") -> Path:
    path = tmp_path / name
    path.write_text(f"""<mujoco>
      <custom>
        <numeric name="start" data="{start}"/>
        <numeric name="goal" data="{goal}"/>
        <numeric name="sensor_range" data="{rng}"/>
      </custom>
      <worldbody><geom name="ground" type="plane" size="20 20 0.1"/></worldbody>
    </mujoco>""")
    return path


def ray_to_polygon(origin, direction, outline) -> float:
    """Distance along a level ray to the nearest edge of a closed polygon (vertical walls)."""
    best = math.inf
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    pts = np.asarray(outline, float)
    for a, b in zip(pts, np.roll(pts, -1, axis=0)):
        e = b - a
        den = d[0] * -e[1] - d[1] * -e[0]
        if abs(den) < 1e-15:
            continue
        rhs = a - o
        t = (rhs[0] * -e[1] - rhs[1] * -e[0]) / den
        s = (d[0] * rhs[1] - d[1] * rhs[0]) / den
        if t > 0 and 0 <= s <= 1:
            best = min(best, t)
    return best


# ----------------------------------------------------------------------------- placement

def test_mesh_lands_where_the_obstacle_says_despite_recentring(u_stl, tmp_path):
    ob = MeshObstacle(u_stl, pos_xyz=(2.0, -1.0, 0.5), scale=0.5, yaw_deg=30.0)
    spec = mujoco.MjSpec.from_file(str(ground_map(tmp_path)))
    mesh_edit_spec([ob])(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "mesh0")
    k = int(model.geom_dataid[g])
    adr, n = model.mesh_vertadr[k], model.mesh_vertnum[k]
    # MuJoCo re-centred the vertices (mesh_pos != 0) and moved the geom to compensate
    assert np.linalg.norm(model.mesh_pos[k]) > 0.1
    world = data.geom_xpos[g] + model.mesh_vert[adr:adr + n] @ data.geom_xmat[g].reshape(3, 3).T
    want = ob.transform(np.asarray(u_trimesh().vertices))
    assert len(world) == len(want)
    d = np.linalg.norm(world[:, None, :] - want[None, :, :], axis=-1)
    assert d.min(axis=1).max() < FLOAT32_TOL_M and d.min(axis=0).max() < FLOAT32_TOL_M


def test_concave_mesh_gets_invisible_collision_parts_and_a_ray_only_original(u_stl, tmp_path):
    spec = mujoco.MjSpec.from_file(str(ground_map(tmp_path)))
    mesh_edit_spec([MeshObstacle(u_stl)])(spec)
    model = spec.compile()
    g = model.geom("mesh0").id
    assert (model.geom_contype[g], model.geom_conaffinity[g]) == (0, 0)
    assert model.geom_rgba[g, 3] == 1.0
    parts = [i for i in range(model.ngeom) if model.geom(i).name.startswith("mesh0__part")]
    assert len(parts) >= 3  # a U needs at least three convex pieces
    for i in parts:
        assert model.geom_rgba[i, 3] == 0.0 and model.geom_matid[i] == -1  # no material alpha
        assert (model.geom_contype[i], model.geom_conaffinity[i]) == (1, 1)


def test_convex_mesh_is_used_as_it_is(tmp_path, monkeypatch):
    box = tmp_path / "box.stl"
    trimesh.creation.box(extents=(1, 2, 3)).export(box)
    assert validate_mesh(box).convex
    monkeypatch.setattr(meshes_mod, "_run_coacd", lambda *a, **k: pytest.fail("decomposed a convex mesh"))
    spec = mujoco.MjSpec.from_file(str(ground_map(tmp_path)))
    mesh_edit_spec([MeshObstacle(box, pos_xyz=(5, 5, 0))])(spec)
    model = spec.compile()
    g = model.geom("mesh0").id
    assert (model.geom_contype[g], model.geom_conaffinity[g]) == (1, 1)
    assert not any(model.geom(i).name.startswith("mesh0__part") for i in range(model.ngeom))


# ----------------------------------------------------------------------------- rays vs contacts

def test_rays_hit_the_real_inner_faces_of_the_courtyard(u_stl, tmp_path):
    centre = (0.3, 2.6, 5.0)  # inside the courtyard, off-centre so the distances differ
    world = build_world(ground_map(tmp_path), start_xyz=centre, sensor_range_m=2.0,
                        edit_spec=mesh_edit_spec([MeshObstacle(u_stl)]))
    scan = read_scan(world)
    n_hits = 0
    for i in range(len(scan.distances_m)):
        want = ray_to_polygon(scan.origins_xy[i], scan.directions_xy[i], U_OUTLINE)
        if want < 2.0:
            n_hits += 1
            assert scan.distances_m[i] == pytest.approx(want, abs=RAY_TOL_M)
        else:  # out through the open side: nothing within range
            assert scan.distances_m[i] == math.inf
    assert n_hits >= 20  # most of the 32 beams end on the courtyard's three walls
    # the hits are on the original mesh, not on a collision part
    geomid = np.array([-1], np.int32)
    site = world.ir_site_ids[int(np.argmin(scan.distances_m))]  # the nearest hit
    pnt = world.data.site_xpos[site].copy()
    vec = world.data.site_xmat[site].reshape(3, 3)[:, 2].copy()
    mujoco.mj_ray(world.model, world.data, pnt, vec, None, 1, world.vehicle_body_id, geomid)
    assert world.model.geom(int(geomid[0])).name == "mesh0"


def test_inside_the_courtyard_no_false_contact_but_the_hull_would_touch(u_stl, tmp_path):
    centre = (0.0, 3.0, 5.0)  # 1.2 m from the inner walls: 0.82 m clear of the rotors
    world = build_world(ground_map(tmp_path), start_xyz=centre,
                        edit_spec=mesh_edit_spec([MeshObstacle(u_stl)]))
    touching, dmin = world.contacts()
    assert not touching
    assert dmin is None or dmin > 0.5 - 1e-9  # nothing within the 0.5 m probe... or beyond it

    def hull_only(spec):  # what plain MuJoCo does: the mesh collides with its hull
        spec.add_mesh(name="u", file=str(u_stl))
        spec.worldbody.add_geom(name="u", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="u")

    naive = build_world(ground_map(tmp_path, name="g2.xml"), start_xyz=centre, edit_spec=hull_only)
    assert naive.contacts()[0]


def test_touching_the_wall_is_a_contact(u_stl, tmp_path):
    # rotor tips reach 0.38 m: centred 0.3 m from the inner wall x = 1.2 they overlap it
    world = build_world(ground_map(tmp_path), start_xyz=(0.9, 3.0, 5.0),
                        edit_spec=mesh_edit_spec([MeshObstacle(u_stl)]))
    assert world.contacts()[0]


# ----------------------------------------------------------------------------- footprints, endpoints

def test_footprint_is_the_true_shape_not_the_hull(u_stl):
    ob = MeshObstacle(u_stl, pos_xyz=(5.0, 7.5, 0.0), yaw_deg=180.0)
    shape = footprint(ob)
    want = Polygon([(5.0 - x, 7.5 - y) for x, y in U_OUTLINE])
    # float32 vertices: boundary error <= FLOAT32_TOL_M, times the 36 m perimeter
    assert shape.symmetric_difference(want).area < FLOAT32_TOL_M * 36.0
    assert shape.area == pytest.approx(U_AREA_M2, abs=FLOAT32_TOL_M * 36.0)
    assert footprint(MeshObstacle(u_stl), altitude_band_m=(11.0, 12.0)).is_empty  # above the roof


def test_start_in_the_courtyard_is_allowed_and_in_a_wall_refused(u_stl, tmp_path):
    ob = MeshObstacle(u_stl)
    prepare_mission(ground_map(tmp_path), MissionSettings(start_xyz=(0.0, 3.0, 5.0)), meshes=[ob])
    with pytest.raises(MapError, match=r"start \(2, 3, 5\) is inside obstacle 'mesh0'"):
        prepare_mission(ground_map(tmp_path), MissionSettings(start_xyz=(2.0, 3.0, 5.0)), meshes=[ob])
    with pytest.raises(MapError, match="within the vehicle radius"):
        prepare_mission(ground_map(tmp_path), MissionSettings(goal_xyz=(0.0, 1.5, 5.0)), meshes=[ob])


def test_map_with_its_own_mesh_geom(tmp_path, u_stl):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "maps").mkdir()
    (tmp_path / "meshes" / "u.stl").write_bytes(u_stl.read_bytes())
    path = tmp_path / "maps" / "m.xml"
    path.write_text("""<mujoco>
      <compiler angle="degree" meshdir="../meshes"/>
      <default><geom material="brick"/></default>
      <custom><numeric name="start" data="0 3 5"/><numeric name="goal" data="0 8 5"/>
              <numeric name="sensor_range" data="0.4"/></custom>
      <asset><material name="brick" rgba="0.6 0.3 0.2 1"/><mesh name="u" file="u.stl"/></asset>
      <worldbody>
        <geom name="ground" type="plane" size="20 20 0.1"/>
        <frame pos="0 0 0"><geom name="building" type="mesh" mesh="u" euler="0 0 0"/></frame>
      </worldbody>
    </mujoco>""")
    spec = load_map(path)  # start in the courtyard: allowed by the true footprint
    assert spec.footprints[0].area == pytest.approx(U_AREA_M2, abs=FLOAT32_TOL_M * 36.0)
    world = build_world(spec)
    m = world.model
    g = m.geom("building").id
    assert (m.geom_contype[g], m.geom_conaffinity[g]) == (0, 0)
    parts = [i for i in range(m.ngeom) if m.geom(i).name.startswith("building__part")]
    assert parts and all(m.geom_rgba[i, 3] == 0 and m.geom_matid[i] == -1 for i in parts)
    assert not world.contacts()[0]  # in the courtyard, inside the hull


def test_map_mesh_escaping_the_map_folder_is_refused(tmp_path, u_stl):
    (tmp_path / "a" / "maps").mkdir(parents=True)
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "u.stl").write_bytes(u_stl.read_bytes())
    path = tmp_path / "a" / "maps" / "m.xml"
    path.write_text("""<mujoco><asset><mesh name="u" file="../../elsewhere/u.stl"/></asset>
      <worldbody><geom type="mesh" mesh="u"/></worldbody></mujoco>""")
    with pytest.raises(MeshError, match="leaves the map's folder"):
        load_map(path)


def test_map_mesh_in_ascii_stl_is_refused_with_the_fix(tmp_path):
    (tmp_path / "u.stl").write_text(trimesh.exchange.stl.export_stl_ascii(u_trimesh()))
    path = tmp_path / "m.xml"
    path.write_text("""<mujoco><asset><mesh name="u" file="u.stl"/></asset>
      <worldbody><geom type="mesh" mesh="u"/></worldbody></mujoco>""")
    with pytest.raises(MeshError, match=r"m\.xml.*ASCII STL.*trimesh\.load\(p\)\.export\(q\)"):
        load_map(path)


# ----------------------------------------------------------------------------- cache

def test_cache_second_run_does_not_decompose_and_a_changed_file_does(tmp_path, monkeypatch):
    calls = []
    real = meshes_mod._run_coacd
    monkeypatch.setattr(meshes_mod, "_run_coacd", lambda *a, **k: calls.append(1) or real(*a, **k))
    path = tmp_path / "u.stl"
    u_trimesh(width_m=5.0).export(path)
    first = decompose(path)
    assert len(calls) == 1 and cache_paths(path)[0].is_file()
    again = decompose(path)
    assert len(calls) == 1
    assert all(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) for a, b in zip(first, again))
    decompose(path, DecompositionSettings(threshold=0.1))  # other parameters: another key
    assert len(calls) == 2
    u_trimesh(width_m=5.5).export(path)  # same name, new bytes
    decompose(path)
    assert len(calls) == 3


def test_cache_falls_back_to_the_user_cache_dir(tmp_path, monkeypatch):
    mesh_dir = tmp_path / "readonly"
    mesh_dir.mkdir()
    path = mesh_dir / "u.stl"
    u_trimesh(width_m=5.0).export(path)  # same bytes as above: any cache is fine, force a miss
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    real_mkstemp = meshes_mod.tempfile.mkstemp

    def mkstemp(*a, dir=None, **k):  # the tests run as root: chmod would not stop writes
        if Path(dir).resolve().is_relative_to(mesh_dir.resolve()):
            raise PermissionError(13, "Permission denied", str(dir))
        return real_mkstemp(*a, dir=dir, **k)

    monkeypatch.setattr(meshes_mod.tempfile, "mkstemp", mkstemp)
    decompose(path, DecompositionSettings(seed=1))
    local, user = cache_paths(path, DecompositionSettings(seed=1))
    assert not local.exists() and user.is_file()
    assert user.is_relative_to(tmp_path / "xdg" / "quadbug_mj")


def test_example_decomposition_is_faithful():
    f = decomposition_fidelity(EXAMPLE, samples=4000)
    assert f["parts"] >= 3
    # a U of boxes can be cut exactly; CoACD's cuts land within a few mm (measured 3.9 mm)
    assert f["excess_m"] < 0.01 and f["deficit_m"] < 0.01
    # Monte Carlo with 4000 samples: standard error of the fraction <= 0.008
    assert f["iou"] > 0.97


# ----------------------------------------------------------------------------- flights

@pytest.mark.parametrize("planner", ["bug2", "online-bug2"])
def test_both_planners_fly_around_the_u_without_contact(planner, u_stl, tmp_path):
    # the straight line x = 0 from y = -2 runs into the base of the U from outside
    r = fly_mission(ground_map(tmp_path), MissionSettings(planner=planner), meshes=[MeshObstacle(u_stl)])
    assert r.outcome is Outcome.REACHED, r.message
    assert r.contacts == 0


@pytest.mark.parametrize("planner", ["bug2", "online-bug2"])
def test_both_planners_leave_the_courtyard_of_the_demo_map(planner):
    # mesh-demo.xml: the straight line runs into the courtyard, to its inner wall
    r = fly_mission(DEMO_MAP, MissionSettings(planner=planner))
    assert r.outcome is Outcome.REACHED, r.message
    assert r.contacts == 0
    hit = [e for e in r.extra["events"] if e["kind"] == "hit"][0]
    assert 2.5 < hit["position"][1] < 6.3  # the hit was inside the courtyard


def test_scaled_moved_rotated_mesh_from_the_command_line(tmp_path):
    mm = tmp_path / "u_mm.obj"
    u_trimesh(scale=1000.0).export(mm)  # the same U, in millimetres, as OBJ
    # turned 90 deg the U opens towards -x; moved to (6, 3): it covers x 1..6, y 0..6
    obs = parse_mesh_args(["--mesh", str(mm), "--mesh-scale", "0.001", "--mesh-pos", "6", "3", "0",
                           "--mesh-yaw", "90"])
    assert obs == (MeshObstacle(mm, pos_xyz=(6.0, 3.0, 0.0), scale=0.001, yaw_deg=90.0),)
    assert footprint(obs[0]).bounds == pytest.approx((1.0, 0.0, 6.0, 6.0), abs=FLOAT32_TOL_M)
    r = fly_mission(ground_map(tmp_path, start="-1 3 5", goal="8 3 5"),
                    MissionSettings(planner="online-bug2"), meshes=obs)
    assert r.outcome is Outcome.REACHED, r.message
    assert r.contacts == 0


# ----------------------------------------------------------------------------- bad inputs

def _write(tmp_path: Path, name: str, content) -> Path:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content)
    return p


def _stl_bytes(n_faces: int, body: bytes | None = None) -> bytes:
    return b"binary".ljust(80, b" ") + n_faces.to_bytes(4, "little") + (body if body is not None else b"\0" * 50 * n_faces)


BAD_MESHES = [
    # (name, content or None for missing, validate kwargs, message fragment)
    ("missing.stl", None, {}, "no such file"),
    ("u.ply", "ply\n", {}, "unknown mesh format '.ply'"),
    ("noext", "x", {}, "unknown mesh format '(no suffix)'"),
    ("ascii.stl", "solid x\nfacet normal 0 0 1\nendsolid x\n", {}, "ASCII STL"),
    ("empty.stl", _stl_bytes(0), {}, "has no faces"),
    ("short.stl", b"abc", {}, "shorter than its 84-byte header"),
    ("truncated.stl", _stl_bytes(10, b"\0" * 70), {}, "broken binary STL"),
    ("flat.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n", {}, "degenerate"),
    ("line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", {}, "degenerate"),
    ("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n", {}, "non-finite"),
    ("pentagon.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4 5\n", {},
     "triangles and quads only"),
    ("badindex.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", {}, "face indices outside"),
    ("oneover.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", {}, "face indices outside its 3 vertices"),
    ("garbage.obj", "v 0 zero 0\n", {}, "is not valid OBJ"),
    ("huge.stl", "MM", {}, "millimetres? pass --mesh-scale 0.001"),
    ("tiny.stl", "TINY", {}, "less than 0.01 m"),
    ("u.stl", "U", {"scale": 0.0}, "not a positive number"),
    ("many.stl", _stl_bytes(200_001), {}, "more than 200000"),
    ("bad.msh", b"\x01\0\0\0" * 4, {}, "not a MuJoCo legacy binary MSH"),
]


@pytest.mark.parametrize("name, content, kwargs, fragment", BAD_MESHES, ids=[b[0] for b in BAD_MESHES])
def test_bad_mesh_is_refused_with_the_fix(tmp_path, name, content, kwargs, fragment):
    if content == "MM":
        u_trimesh(scale=1000.0).export(tmp_path / name)
    elif content == "TINY":
        u_trimesh(scale=0.001).export(tmp_path / name)
    elif content == "U":
        u_trimesh().export(tmp_path / name)
    elif content is not None:
        _write(tmp_path, name, content)
    with pytest.raises(MeshError, match=r"mesh .*" + name) as e:
        validate_mesh(tmp_path / name, **kwargs)
    assert fragment in str(e.value)
    assert ";" in str(e.value)  # "what is wrong; what to do"


def test_directory_and_escaping_paths_are_refused(tmp_path, u_stl):
    with pytest.raises(MeshError, match="is not a file"):
        validate_mesh(tmp_path)
    (tmp_path / "map").mkdir()
    with pytest.raises(MeshError, match="leaves the map's folder"):
        validate_mesh(Path("..") / u_stl.parent.name / u_stl.name, base_dir=tmp_path / "map")
    assert validate_mesh(u_stl, base_dir=None).n_faces == 28  # command-line meshes: any path


BAD_ARGS = [
    # (constructor call, exception, fragment)
    (lambda p: MeshObstacle(p, scale=0.0), ValueError, "scale must be > 0"),
    (lambda p: MeshObstacle(p, scale=float("nan")), ValueError, "scale must be a finite number"),
    (lambda p: MeshObstacle(p, pos_xyz=(1, 2)), ValueError, "three finite numbers"),
    (lambda p: MeshObstacle(p, pos_xyz=(1, 2, math.inf)), ValueError, "finite"),
    (lambda p: MeshObstacle(p, yaw_deg="90"), ValueError, "yaw_deg must be a finite number"),
    (lambda p: MeshObstacle(""), ValueError, "must be a mesh file path"),
    (lambda p: DecompositionSettings(threshold=0.0), ValueError, "threshold must be in 0.01..1"),
    (lambda p: DecompositionSettings(convex_tolerance=1.0), ValueError, "convex_tolerance"),
    (lambda p: prepare_mission("paper-2", meshes=[MeshObstacle(p.parent / "nope.stl")]), MeshError,
     "no such file"),
]


@pytest.mark.parametrize("call, exc, fragment", BAD_ARGS)
def test_bad_arguments_are_refused(u_stl, call, exc, fragment):
    with pytest.raises(exc, match=fragment):
        call(u_stl)


BAD_CLI = [
    (["--mesh-pos", "1", "2", "3"], "must follow a --mesh FILE"),
    (["--mesh", "u.stl", "--mesh-scale", "2", "--mesh-scale", "3"], "given twice"),
    (["--mesh", "u.stl", "--mesh-pos", "1", "2"], "expected 3 arguments"),
    (["--mesh", "u.stl", "--mesh-yaw", "north"], "invalid float value"),
]


@pytest.mark.parametrize("argv, fragment", BAD_CLI)
def test_bad_command_lines_exit_2_with_a_message(argv, fragment, capsys):
    with pytest.raises(SystemExit) as e:
        parse_mesh_args(argv)
    assert e.value.code == 2
    assert fragment in capsys.readouterr().err


def test_command_line_options_apply_to_the_preceding_mesh():
    obs = parse_mesh_args(["--mesh", "a.stl", "--mesh-yaw", "45", "--mesh", "b.obj",
                           "--mesh-pos", "1", "2", "3", "--mesh-scale", "0.01"])
    assert obs == (MeshObstacle("a.stl", yaw_deg=45.0),
                   MeshObstacle("b.obj", pos_xyz=(1.0, 2.0, 3.0), scale=0.01))


# ----------------------------------------------------------------------------- the quadbug command

def _cli():
    cli = pytest.importorskip("quadbug_mj.cli")
    fly = next(a for a in cli.build_parser()._subparsers._group_actions[0].choices.values()
               if a.prog.endswith("fly"))
    if "--mesh" not in fly._option_string_actions:
        pytest.skip("quadbug fly has no --mesh option yet")
    return cli


def test_quadbug_fly_with_a_transformed_mesh(tmp_path, capsys):
    cli = _cli()
    out = tmp_path / "out"
    code = cli.main(["fly", str(ground_map(tmp_path, start="-1 3 5", goal="8 3 5")),
                     "--planner", "bug2", "--mesh", str(EXAMPLE), "--mesh-pos", "6", "3", "0",
                     "--mesh-yaw", "90", "--no-video", "--out", str(out), "-q"])
    assert code == cli.EXIT_REACHED, capsys.readouterr().err
    assert "contacts 0" in capsys.readouterr().out
    assert (out / "result.json").is_file()


@pytest.mark.parametrize("extra, fragment", [
    (["--mesh-pos", "1", "2", "3"], "must follow a --mesh FILE"),
    (["--mesh", "nope.stl"], "no such file"),
    (["--mesh", str(EXAMPLE), "--mesh-scale", "1000"], "units are probably not metres"),
    (["--mesh", str(EXAMPLE), "--mesh-pos", "0", "-1", "0"], "inside obstacle 'mesh0'"),
])
def test_quadbug_fly_refuses_bad_meshes_with_exit_2(tmp_path, capsys, extra, fragment):
    cli = _cli()
    out = tmp_path / "out"
    code = cli.main(["fly", str(ground_map(tmp_path, start="0 0 5", goal="0 8 5")), "--no-video",
                     "--out", str(out), "-q", *extra])
    assert code == cli.EXIT_USAGE
    assert fragment in capsys.readouterr().err
    assert not out.exists()  # nothing written


# -- a right tetrahedron, hand-worked: area 3 x 1/2 + sqrt(3)/2, volume 1/6 (scale 2: x4, x8) --
TET_V = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], float)
TET_F = np.array([(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)])  # outward normals


def _tet_msh() -> bytes:
    """MuJoCo's legacy binary MSH (mujoco/msh2obj.py's layout): counts nv nn nt nf, then
    float32 vertices and int32 faces (no normals, no texture coordinates)."""
    return (np.array([4, 0, 0, 4], "<i4").tobytes() + TET_V.astype("<f4").tobytes()
            + TET_F.astype("<i4").tobytes())


def _tet_obj() -> str:
    return "".join(f"v {x:g} {y:g} {z:g}\n" for x, y, z in TET_V) + "".join(
        f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in TET_F)


@pytest.mark.parametrize("name", ["tet.msh", "tet.obj", "tet.stl"])
def test_a_tetrahedron_in_each_format_reads_as_the_hand_worked_solid(tmp_path, name):
    """Read at scale 2: 4 vertices, 4 faces, extents 2 m, area 4 (3/2 + sqrt(3)/2),
    volume and hull volume 8/6, watertight and convex (1e-9: float32 of small integers
    is exact; the rest is double arithmetic)."""
    from quadbug_mj.maps.meshes.validation import write_binary_stl

    p = tmp_path / name
    if name.endswith(".msh"):
        p.write_bytes(_tet_msh())
    elif name.endswith(".obj"):
        p.write_text(_tet_obj())
    else:
        write_binary_stl(p, TET_V, TET_F)
    info = validate_mesh(p, scale=2.0)
    assert (info.n_vertices, info.n_faces) == (4, 4)
    assert info.extent_m == (2.0, 2.0, 2.0)
    assert info.area_m2 == pytest.approx(4 * (1.5 + math.sqrt(3) / 2), abs=1e-9)
    assert info.volume_m3 == pytest.approx(8 / 6, abs=1e-9) and info.hull_volume_m3 == pytest.approx(8 / 6, abs=1e-9)
    assert info.watertight and info.convex


@pytest.mark.parametrize("outline", [[(0, 0), (3, 0), (3, 2), (0, 2)], [(0, 0), (0, 2), (3, 2), (3, 0)]],
                         ids=["counter-clockwise", "clockwise"])
def test_a_prism_faces_outward_whichever_way_its_outline_runs(outline):
    """trimesh's signed volume (a second code path): +3 x 2 x 1.5 = +9 m^3 for either
    winding of the outline, so every face points out; closed (winding consistent)."""
    v, f = prism_mesh(Polygon(outline), 0.0, 1.5)
    m = trimesh.Trimesh(v, f, process=False)
    assert m.is_winding_consistent and m.is_watertight
    assert m.volume == pytest.approx(9.0, abs=1e-12)


def test_a_binary_stl_whose_header_starts_with_solid_is_read_as_binary(tmp_path):
    """Some exporters write "solid" into a binary STL's 80-byte header: its size
    (84 + 50 x faces) says binary, so it is read, not refused as ASCII."""
    from quadbug_mj.maps.meshes.validation import _binary_stl

    p = tmp_path / "solid_header.stl"
    data = _binary_stl(TET_V, TET_F)
    p.write_bytes(b"solid exported by a CAD tool".ljust(80, b" ") + data[80:])
    info = validate_mesh(p)
    assert (info.n_faces, info.watertight) == (4, True)


def test_an_obj_of_quads_is_split_into_triangles(tmp_path):
    """A unit cube of 6 quads: 12 triangles, closed, volume 1 (each quad a, b, c, d
    becomes a b c and a c d)."""
    from quadbug_mj.maps.meshes.validation import read_mesh

    v = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    f = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
    p = tmp_path / "cube.obj"
    p.write_text(v + f)
    verts, faces = read_mesh(p)
    info = validate_mesh(p)
    assert faces.shape == (12, 3) and faces[:2].tolist() == [[0, 3, 2], [0, 2, 1]]
    assert info.watertight and info.volume_m3 == pytest.approx(1.0, abs=1e-12) and info.convex


def test_an_msh_with_normals_and_texture_coordinates_is_read(tmp_path):
    """The MSH layout's normals (3 floats each) and texture coordinates (2 each) sit
    between the vertices and the faces: a tetrahedron with 4 of each reads as without."""
    normals = np.ones((4, 3), "<f4")
    tex = np.zeros((4, 2), "<f4")
    data = (np.array([4, 4, 4, 4], "<i4").tobytes() + TET_V.astype("<f4").tobytes() + normals.tobytes()
            + tex.tobytes() + TET_F.astype("<i4").tobytes())
    p = tmp_path / "tet_nt.msh"
    p.write_bytes(data)
    info = validate_mesh(p)
    assert (info.n_vertices, info.n_faces) == (4, 4) and info.volume_m3 == pytest.approx(1 / 6, abs=1e-9)


@pytest.mark.parametrize("scale, ok", [(500.0, True), (500.5, False), (0.01, True), (0.0099, False)])
def test_the_extent_limits_are_inclusive(tmp_path, scale, ok):
    """The tetrahedron is 1 m across: at scale 500 exactly MAX_EXTENT_M (500 m) and at
    0.01 exactly MIN_EXTENT_M (1 cm) it is taken; just beyond either, refused."""
    p = tmp_path / "tet.obj"
    p.write_text(_tet_obj())
    if ok:
        assert max(validate_mesh(p, scale=scale).extent_m) == pytest.approx(scale, rel=1e-12)
    else:
        with pytest.raises(MeshError, match="units are probably not metres"):
            validate_mesh(p, scale=scale)
