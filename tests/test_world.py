"""World building, the rangefinder ring and the contact probe, against analytic answers.

Tiny inline maps put one wall at a known distance from the vehicle. The vehicle
(models/quadrotor.xml) has its infrared ring at radius 0.38 m and its rotor discs
reach 0.23 + 0.15 = 0.38 m along x and y.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quadbug_mj.errors import MapError
from quadbug_mj.maps.loading import builtin_maps, load_map
from quadbug_mj.sim.sensing import hit_points_world, read_scan
from quadbug_mj.sim.world import IR_NAMES, VEHICLE_PREFIX, World, build_world

RING_RADIUS_M = 0.38
# Ray-box intersection is closed-form in double precision; 1e-6 m leaves room for the
# site positions (given to 1e-6 m in quadrotor.xml) and nothing else.
RAY_TOL_M = 1e-6


def wall_map(tmp_path: Path, face_x_m: float, name: str = "wall.xml") -> Path:
    """A box wall whose -x face is at x = face_x_m, 4 m wide, 10 m tall."""
    path = tmp_path / name
    path.write_text(f"""<mujoco>
      <worldbody>
        <geom name="ground" type="plane" size="10 10 0.1"/>
        <geom name="wall" type="box" pos="{face_x_m + 0.5} 0 5" size="0.5 2 5"/>
      </worldbody>
    </mujoco>""")
    return path


def world_at(tmp_path: Path, face_x_m: float, **kw) -> World:
    return build_world(load_map(wall_map(tmp_path, face_x_m)), start_xyz=(0, 0, 5),
                       sensor_range_m=0.4, **kw)


@pytest.mark.parametrize("name", sorted(builtin_maps()))
def test_every_map_hovers_one_second_without_warnings(name):
    world = build_world(name)
    m, d = world.model, world.data
    start = np.array(world.map_spec.start_xyz)
    steps = round(1.0 / m.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(m, d)
        assert not world.touching()
    assert world.warnings() == {}
    assert int(d.warning.number.sum()) == 0
    # ctrl = m g / 4 balances gravity exactly: the vehicle stays put
    # (1e-9 m: double-precision integration of a zero net force over 500 steps)
    assert np.allclose(world.qpos[:3], start, atol=1e-9)
    assert d.time == pytest.approx(1.0)


def test_composed_model_settings():
    world = build_world("paper-2", sensor_range_m=0.3, physics_timestep_s=0.001,
                        clearance_probe_m=0.4)
    m = world.model
    assert m.opt.timestep == 0.001 and world.substeps == 20
    assert tuple(m.opt.gravity) == (0.0, 0.0, -9.81)
    assert np.all(m.sensor_cutoff[world.rangefinder_ids] == 0.3)
    assert [m.sensor(int(i)).name for i in world.rangefinder_ids] == [VEHICLE_PREFIX + n for n in IR_NAMES]
    assert [m.actuator(int(i)).name for i in world.actuator_ids] == [
        VEHICLE_PREFIX + f"thrust{k}" for k in range(1, 5)]
    vg = sorted(world.vehicle_geom_ids)
    # MuJoCo 4 semantics: margin 0 (force on touch only), gap = probe (detection)
    assert np.all(m.geom_margin[vg] == 0.0) and np.all(m.geom_gap[vg] == 0.4)
    assert all(m.geom_bodyid[g] == world.vehicle_body_id for g in vg)
    obstacle_names = {m.geom(g).name for g in world.obstacle_geom_ids}
    assert obstacle_names == set(world.map_spec.obstacle_names)
    assert {m.geom(g).name for g in world.ground_geom_ids} == {"ground"}
    assert world.hover_thrust_n == pytest.approx(0.65 * 9.81 / 4, rel=1e-12)  # Table 1 mass
    key = m.key("hover")
    assert np.allclose(key.qpos[:3], world.map_spec.start_xyz)
    assert np.allclose(key.ctrl, world.hover_thrust_n)


def test_reset_to_hover_at_a_new_start():
    world = build_world("paper-2")
    world.data.qvel[:] = 1.0
    world.reset((2, 8, 5))
    assert np.array_equal(world.qpos, [2, 8, 5, 1, 0, 0, 0])
    assert np.all(world.qvel == 0)
    assert np.all(world.data.ctrl[world.actuator_ids] == world.hover_thrust_n)
    assert np.allclose(world.data.xpos[world.vehicle_body_id], (2, 8, 5))


def test_rangefinder_reads_a_wall_at_a_known_distance(tmp_path):
    face = RING_RADIUS_M + 0.25
    world = world_at(tmp_path, face)
    scan = read_scan(world)
    assert scan.range_m == 0.4 and scan.distances_m.shape == (32,)
    # ir00 looks along +x from x = 0.38: the wall is 0.25 m away
    assert scan.distances_m[0] == pytest.approx(0.25, abs=RAY_TOL_M)
    # beam i (angle a = i 11.25 deg) meets the wall x = face at (face - R cos a) / cos a:
    # within the 0.4 m range for |a| <= 33.75 deg (ir29..ir03), beyond it from 45 deg on
    n = len(scan.distances_m)
    angles = 2 * math.pi * np.arange(n) / n
    with np.errstate(divide="ignore"):
        expect = (face - RING_RADIUS_M * np.cos(angles)) / np.cos(angles)
    in_range = (np.cos(angles) > 0) & (expect < 0.4)
    np.testing.assert_allclose(scan.distances_m[in_range], expect[in_range], atol=RAY_TOL_M)
    assert np.all(np.isinf(scan.distances_m[~in_range]))
    assert in_range.sum() == 7
    # ir04 (45 deg) would meet it at 0.51 m > range: MuJoCo reads the cutoff -> inf;
    # ir16 looks away into nothing: MuJoCo reads -cutoff -> inf
    raw = world.data.sensordata[world.rangefinder_adr]
    assert raw[4] == pytest.approx(0.4) and raw[16] == pytest.approx(-0.4)
    assert scan.hit.sum() == 7
    # beams: origins on the ring, unit directions pointing outwards
    assert np.allclose(np.hypot(*scan.origins_xy.T), RING_RADIUS_M, atol=RAY_TOL_M)
    assert np.allclose(np.hypot(*scan.directions_xy.T), 1.0, atol=1e-12)
    assert np.allclose(scan.directions_xy, scan.origins_xy / RING_RADIUS_M, atol=RAY_TOL_M)


def test_hit_points_lie_on_the_wall(tmp_path):
    face = 0.6
    world = world_at(tmp_path, face)
    pts = hit_points_world(world)
    assert pts.shape == (7, 3)  # beams within 33.75 deg of +x reach the wall within 0.4 m
    assert np.allclose(pts[:, 0], face, atol=RAY_TOL_M)
    assert np.allclose(pts[:, 2], 5.0, atol=RAY_TOL_M)
    assert np.allclose(read_scan(world).points_xy, pts[:, :2], atol=1e-12)


def test_tilted_vehicle_projects_hits_onto_the_wall(tmp_path):
    """Pitched by 10 deg the beams slant: the planar distance is shortened so the
    planar hit point is still on the (vertical) wall face."""
    face = 0.6
    world = world_at(tmp_path, face)
    half = math.radians(10) / 2
    world.qpos[3:7] = (math.cos(half), 0.0, math.sin(half), 0.0)
    mujoco.mj_forward(world.model, world.data)
    scan = read_scan(world)
    assert scan.hit[0]
    assert np.allclose(scan.points_xy[:, 0], face, atol=RAY_TOL_M)
    assert np.allclose(scan.points_xy, hit_points_world(world)[:, :2], atol=1e-12)
    assert np.allclose(np.hypot(*scan.directions_xy.T), 1.0, atol=1e-12)


# MuJoCo's box-cylinder distance comes from its convex collider, which iterates to
# opt.ccd_tolerance = 1e-6 m; box-box is closed form.
CONTACT_TOL_M = 1e-5


def test_near_miss_is_reported_without_force(tmp_path):
    world = world_at(tmp_path, RING_RADIUS_M + 0.1)  # rotor3's disc rim 0.1 m from the wall
    touching, dist = world.contacts()
    assert touching is False
    assert dist == pytest.approx(0.1, abs=CONTACT_TOL_M)
    d = world.data
    con = d.contact
    assert d.ncon > 0
    assert np.all(con.exclude[:d.ncon] == 1)  # 1 = in the gap: not a constraint
    assert np.all(con.efc_address[:d.ncon] == -1)
    assert d.nefc == 0
    mujoco.mj_step(world.model, world.data)
    assert np.all(d.qfrc_constraint == 0)


def test_overlap_is_a_touch(tmp_path):
    world = world_at(tmp_path, 1.0)
    world.qpos[0] = 1.0 - RING_RADIUS_M + 0.05  # rotor3's disc 5 cm inside the wall
    mujoco.mj_forward(world.model, world.data)
    touching, dist = world.contacts()
    assert touching is True
    assert dist == pytest.approx(-0.05, abs=CONTACT_TOL_M)
    assert world.data.nefc > 0


def test_far_from_everything_there_are_no_contacts(tmp_path):
    world = world_at(tmp_path, 2.0)  # 1.62 m > the 0.5 m probe
    assert world.data.ncon == 0
    assert world.contacts() == (False, None)


def test_edit_spec_adds_obstacles(tmp_path):
    def add_post(spec: mujoco.MjSpec) -> None:
        spec.worldbody.add_geom(name="post", type=mujoco.mjtGeom.mjGEOM_BOX,
                                pos=[0, RING_RADIUS_M + 0.2 + 0.1, 5], size=[0.1, 0.1, 5])

    world = build_world(load_map(wall_map(tmp_path, 3.0)), start_xyz=(0, 0, 5),
                        sensor_range_m=0.4, edit_spec=add_post)
    post = world.model.geom("post").id
    assert post in world.obstacle_geom_ids
    assert read_scan(world).distances_m[8] == pytest.approx(0.2, abs=RAY_TOL_M)  # ir08 looks +y


BAD_BUILDS = [
    # (id, kwargs, exception, message fragment)
    ("timestep 0.003", dict(physics_timestep_s=0.003), ValueError, "does not divide"),
    ("timestep 0", dict(physics_timestep_s=0.0), ValueError, "positive"),
    ("start inside", dict(start_xyz=(3.25, 3.1, 5)), MapError, "inside obstacle 'rect_1'"),
    ("start too near", dict(start_xyz=(1.8, 3.1, 5)), MapError, "within the vehicle radius"),
    ("range 0", dict(sensor_range_m=0.0), ValueError, "sensor_range_m must be > 0"),
    ("probe 0", dict(clearance_probe_m=0.0), ValueError, "clearance_probe_m must be > 0"),
]


@pytest.mark.parametrize("kwargs, exc, fragment", [b[1:] for b in BAD_BUILDS], ids=[b[0] for b in BAD_BUILDS])
def test_bad_builds(kwargs, exc, fragment):
    with pytest.raises(exc) as info:
        build_world("paper-2", **kwargs)
    assert fragment in str(info.value)


def test_missing_start_is_asked_for_and_the_range_is_the_vehicles(tmp_path):
    spec = load_map(wall_map(tmp_path, 2.0))
    with pytest.raises(ValueError, match="start_xyz"):
        build_world(spec, sensor_range_m=0.4)
    # no sensor_range in the map: the vehicle model's ir_range (the paper's 0.4 m)
    world = build_world(spec, start_xyz=(0, 0, 5))
    assert world.sensor_range_m == 0.4
    assert np.all(world.model.sensor_cutoff[world.rangefinder_ids] == 0.4)
