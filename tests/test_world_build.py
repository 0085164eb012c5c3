"""What build_world overrides in a map, its hover keyframe, its id tables, and the
inputs it refuses; read back from the compiled model and checked against what
the world module's docstring promises.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quadbug_mj.maps.loading import load_map
from quadbug_mj.sim.world import World, _as_slice, build_world

# the map's own options conflict with the vehicle file's on attach (MuJoCo warns,
# keeps the map's); build_world then overrides them, which is what is tested
pytestmark = pytest.mark.filterwarnings("ignore:Attach conflict:UserWarning")


def windy_map(tmp_path: Path) -> Path:
    """A map that sets air, gravity and a timestep of its own: all overridden."""
    path = tmp_path / "windy.xml"
    path.write_text("""<mujoco>
      <option timestep="0.01" gravity="0 0 -5" density="1.2" viscosity="1.8e-5" wind="3 0 0"/>
      <worldbody>
        <geom name="ground" type="plane" size="10 10 0.1"/>
        <geom name="post" type="box" pos="3 0 5" size="0.2 0.2 5"/>
      </worldbody>
    </mujoco>""")
    return path


def test_air_and_gravity_of_the_map_are_overridden(tmp_path):
    world = build_world(load_map(windy_map(tmp_path)), start_xyz=(0, 0, 5), sensor_range_m=0.4,
                        physics_timestep_s=0.004)
    opt = world.model.opt
    assert opt.density == 0.0 and opt.viscosity == 0.0        # the paper's model has no drag
    assert tuple(opt.gravity) == (0.0, 0.0, -9.81)
    assert opt.timestep == 0.004 and world.substeps == 5
    # so the vehicle at hover thrust stays put in the map's wind: no fluid force
    for _ in range(250):
        mujoco.mj_step(world.model, world.data)
    assert np.all(world.data.qfrc_fluid == 0.0)
    # 1e-9 m: double-precision integration of a zero net force over 250 steps
    np.testing.assert_allclose(world.qpos, [0, 0, 5, 1, 0, 0, 0], atol=1e-9)


def test_hover_keyframe_is_level_at_the_start(tmp_path):
    world = build_world(load_map(windy_map(tmp_path)), start_xyz=(1.5, -0.5, 4.0), sensor_range_m=0.4)
    m = world.model
    key = m.key("hover")
    np.testing.assert_array_equal(key.qpos[world.qpos_adr:world.qpos_adr + 7], [1.5, -0.5, 4.0, 1, 0, 0, 0])
    np.testing.assert_array_equal(key.ctrl[world.actuator_ids], np.full(4, world.hover_thrust_n))
    assert m.nkey == 1                                          # the vehicle's own key is dropped
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, key.id)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.xquat[world.vehicle_body_id], [1, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(d.xpos[world.vehicle_body_id], [1.5, -0.5, 4.0], atol=1e-12)


def test_reset_clears_warnings_and_refuses_a_bad_start(tmp_path):
    world = build_world(load_map(windy_map(tmp_path)), start_xyz=(0, 0, 5), sensor_range_m=0.4)
    world.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number = 2
    assert world.warnings() == {"mjWARN_BADQACC": 2}
    world.reset()
    assert world.warnings() == {}
    np.testing.assert_array_equal(world.qpos, [0, 0, 5, 1, 0, 0, 0])
    for bad in [(0, 0), (0, 0, math.nan), (0, 0, math.inf, 1)]:
        with pytest.raises(ValueError, match="start_xyz must be 3 finite numbers"):
            world.reset(bad)


def test_id_tables_match_mujocos_names(tmp_path):
    world = build_world(load_map(windy_map(tmp_path)), start_xyz=(0, 0, 5), sensor_range_m=0.4)
    m = world.model
    names = {g: m.geom(g).name for g in range(m.ngeom)}
    assert {names[g] for g in world.obstacle_geom_ids} == {"post"}
    assert {names[g] for g in world.ground_geom_ids} == {"ground"}
    assert world.vehicle_geom_ids == {g for g in range(m.ngeom) if m.geom_bodyid[g] == world.vehicle_body_id}
    assert all(names[g].startswith("vehicle/") for g in world.vehicle_geom_ids)
    # the rangefinder addresses read the same values as MuJoCo's by-name look-up
    mujoco.mj_forward(m, world.data)
    by_name = [world.data.sensor(m.sensor(int(i)).name).data[0] for i in world.rangefinder_ids]
    np.testing.assert_array_equal(world.data.sensordata[world.rangefinder_index], by_name)
    np.testing.assert_array_equal(world.data.site_xpos[world.ir_site_index],
                                  world.data.site_xpos[world.ir_site_ids])
    # qpos / qvel are views of the free joint's 7 / 6 numbers
    assert world.qpos.shape == (7,) and world.qvel.shape == (6,)
    world.qvel[:] = np.arange(1.0, 7.0)
    world.qpos[:3] = (0.5, 0.25, 4.0)
    np.testing.assert_array_equal(world.data.qvel[world.qvel_adr:world.qvel_adr + 6], np.arange(1.0, 7.0))
    np.testing.assert_array_equal(world.data.qpos[world.qpos_adr:world.qpos_adr + 3], (0.5, 0.25, 4.0))
    assert world.vehicle_name("ir00") == "vehicle/ir00"
    assert world.vehicle_prefix == "vehicle/"


def test_as_slice_only_for_consecutive_ids():
    assert _as_slice(np.array([3, 4, 5])) == slice(3, 6)
    assert _as_slice(np.array([7])) == slice(7, 8)
    ids = np.array([3, 5, 6])
    assert _as_slice(ids) is ids
    ids = np.array([4, 3])
    assert _as_slice(ids) is ids
    empty = np.array([], dtype=np.intp)
    assert _as_slice(empty) is empty


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(clearance_probe_m=-0.1), "clearance_probe_m must be > 0"),
    (dict(clearance_probe_m=math.nan), "clearance_probe_m must be > 0"),
    (dict(clearance_probe_m=math.inf), "clearance_probe_m must be > 0"),
    (dict(sensor_range_m=-0.4), "sensor_range_m must be > 0"),
    (dict(sensor_range_m=math.inf), "sensor_range_m must be > 0"),
    (dict(sensor_range_m=math.nan), "sensor_range_m must be > 0"),
])
def test_bad_probe_and_range_are_refused(tmp_path, kwargs, fragment):
    args = dict(start_xyz=(0, 0, 5), sensor_range_m=0.4)
    args.update(kwargs)
    with pytest.raises(ValueError, match=fragment):
        build_world(load_map(windy_map(tmp_path)), **args)


def test_a_model_without_the_vehicle_is_refused(tmp_path):
    path = windy_map(tmp_path)
    model = mujoco.MjModel.from_xml_path(str(path))
    with pytest.raises(ValueError, match="is quadrotor.xml the vehicle"):
        World(model, mujoco.MjData(model), load_map(path), sensor_range_m=0.4,
              control_period_s=0.02, start_xyz=(0, 0, 5), clearance_probe_m=0.25)


def test_geoms_after_the_vehicle_are_obstacles_too(tmp_path):
    """World takes any compiled model: a body added after the vehicle (higher
    geom ids than the vehicle's range) holds obstacles like any other."""
    from quadbug_mj.sim.vehicle import VEHICLE_BODY, VEHICLE_XML
    path = windy_map(tmp_path)
    spec = mujoco.MjSpec.from_file(str(path))
    vehicle = mujoco.MjSpec.from_file(str(VEHICLE_XML))
    for key in list(vehicle.keys):
        vehicle.delete(key)
    frame = spec.worldbody.add_frame(pos=[0, 0, 5])
    frame.attach_body(vehicle.body(VEHICLE_BODY), "vehicle/", "")
    late = spec.worldbody.add_body(name="late", pos=[-3, 0, 5])
    late.add_geom(name="late_post", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.2, 5])
    late.add_geom(name="late_post2", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, 1, 0], size=[0.2, 0.2, 5])
    model = spec.compile()
    world = World(model, mujoco.MjData(model), load_map(path), sensor_range_m=0.4,
                  control_period_s=0.02, start_xyz=(0, 0, 5), clearance_probe_m=0.25)
    late_id = model.geom("late_post").id
    assert late_id > max(world.vehicle_geom_ids)
    assert model.geom("late_post2").id == late_id + 1
    assert {model.geom(g).name for g in world.obstacle_geom_ids} == {"post", "late_post", "late_post2"}


@pytest.mark.parametrize("cones", [False, True])
def test_the_papers_ring_keeps_only_its_axis_sites_and_rangefinders(cones):
    """The cones' rays are sites and rangefinders named irNN_rK (models/quadrotor.xml,
    32 sensors x 8 extra rays); without the cones both go, so MuJoCo does not pose
    256 unused sites every physics step. The 32 axis rays stay either way."""
    world = build_world(load_map("paper-2"), sensor_cones=cones)
    m = world.model
    sites = [m.site(i).name.removeprefix(world.vehicle_prefix) for i in range(m.nsite)]
    finders = [m.sensor(i).name.removeprefix(world.vehicle_prefix) for i in range(m.nsensor)
               if m.sensor_type[i] == mujoco.mjtSensor.mjSENS_RANGEFINDER]
    ray = [n for n in sites if n.startswith("ir") and "_r" in n]
    assert sum(n.startswith("ir") and "_r" not in n for n in sites) == 32
    assert len(ray) == (32 * 8 if cones else 0)
    assert len(finders) == (32 * 9 if cones else 32)


def _vehicle_with_a_rangefinder(tmp_path: Path, line: str, name: str = "vehicle_extra.xml") -> Path:
    """The shipped vehicle with one more rangefinder ``line`` after ir00's."""
    from quadbug_mj.sim.vehicle import VEHICLE_XML
    xml = Path(VEHICLE_XML).read_text()
    ring00 = '<rangefinder name="ir00" site="ir00" cutoff="0.4"/>'
    assert ring00 in xml
    path = tmp_path / name
    path.write_text(xml.replace(ring00, ring00 + "\n    " + line))
    return path


def _vehicle_with_a_downward_rangefinder(tmp_path: Path) -> Path:
    """A rangefinder of the user's own ('down', cutoff 2 m), on a site of its own
    name: not a ring ray (not irNN or irNN_rK)."""
    path = _vehicle_with_a_rangefinder(tmp_path, '<rangefinder name="down" site="down" cutoff="2.0"/>')
    site00 = '<site name="ir00" pos="0.38 0 0" zaxis="1 0 0" class="ir"/>'
    xml = path.read_text()
    assert site00 in xml
    path.write_text(xml.replace(site00, site00 + '\n      <site name="down" pos="0 0 -0.03" zaxis="0 0 -1"/>'))
    return path


def test_a_ring_rangefinder_without_its_sites_is_refused(tmp_path):
    """A ring-named ray ('ir00_r9') mounted on another site has no site of its own
    name to take its direction from: refused, naming it and the sites it needs."""
    path = _vehicle_with_a_rangefinder(tmp_path, '<rangefinder name="ir00_r9" site="ir00" cutoff="0.4"/>')
    with pytest.raises(ValueError, match=r"ring rangefinder 'ir00_r9' needs the sites 'ir00_r9' and 'ir00'"):
        build_world("paper-2", vehicle_xml=path, sensor_cones=True)


def test_ring_cutoffs_end_on_the_range_circle_and_other_rangefinders_keep_theirs(tmp_path):
    """At a non-default range (0.3 m), every ray of the ring (axis and cone)
    ends on the circle of radius R + range about the body's centre: solved here
    from MuJoCo's compiled site poses, |p + t d| = R + range in the plane,
    t = -p.d + sqrt((p.d)^2 - |p|^2 + (R + range)^2), not through ir_ring's
    angle formula. A rangefinder that is no ring ray keeps the file's cutoff."""
    world = build_world("paper-2", vehicle_xml=_vehicle_with_a_downward_rangefinder(tmp_path),
                        sensor_range_m=0.3, sensor_cones=True)
    m, ring = world.model, world.ir_ring
    assert ring.has_cones
    outer = ring.ring_radius_m + 0.3
    ids = np.concatenate([ring.axis_sensor_ids, ring.cone_sensor_ids])
    assert len(ids) == 32 * 9
    for sid in ids:
        site = m.sensor_objid[sid]
        p = m.site_pos[site][:2]
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, m.site_quat[site])
        d = mat.reshape(3, 3)[:2, 2]
        d = d / np.linalg.norm(d)
        pd = p @ d
        t = -pd + math.sqrt(pd * pd - p @ p + outer * outer)
        # 1e-9 m: the vehicle file gives site positions and axes to 12 digits, so a
        # site lies off the exact ring direction by up to ~5e-10 m here
        assert m.sensor_cutoff[sid] == pytest.approx(t, abs=1e-9), m.sensor(sid).name
    down = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, world.vehicle_prefix + "down")
    assert down >= 0 and m.sensor_cutoff[down] == 2.0


def test_the_hover_key_holds_the_start_and_a_level_unit_quaternion():
    """The key the flights start from: the start position and the identity
    attitude (MuJoCo's compiler normalises the quaternion, so a scaled one would
    pass too; a wrong axis or position would not)."""
    world = build_world("paper-2", start_xyz=(1.25, 0.75, 4.5))
    key = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_KEY, "hover")
    qpos = world.model.key_qpos[key][world.qpos_adr:world.qpos_adr + 7]
    np.testing.assert_array_equal(qpos, [1.25, 0.75, 4.5, 1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("start", [(1.0, math.nan, 5.0), (1.0, 1.0, math.inf), (1.0, 1.0)])
def test_a_start_that_is_not_three_finite_numbers_is_refused(start):
    from quadbug_mj.errors import MapError
    with pytest.raises(MapError, match=r"start .* must be 3 finite numbers \(x, y, z\) \[m\]"):
        build_world("paper-2", start_xyz=start)
