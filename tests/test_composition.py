"""The composed world (MjSpec attach, quadbug_mj.sim.world) against an independent
composition of the same files with dm_control.mjcf."""

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from quadbug_mj.sim.ir_ring import ray_reach_m
from quadbug_mj.maps.loading import builtin_maps, load_map
from quadbug_mj.sim.vehicle import VEHICLE_XML
from quadbug_mj.sim.world import build_world


def dm_control_world(map_path, start, sensor_range_m):
    arena = mjcf.from_path(str(map_path))
    vehicle = mjcf.from_path(str(VEHICLE_XML))
    # dm_control attaches through a frame body: the free joint goes on the frame
    vehicle.find("joint", "root").remove()
    vehicle.compiler.angle = "degree"  # the vehicle uses no angles; maps say degree
    for key in vehicle.keyframe.all_children():
        key.remove()
    # every ray reaches the circle R + range (quadbug_mj.sim.ir_ring): the cone's
    # rays irNN_rK (K = 1..8) sit at linspace(-12, 12, 9) deg without the axis
    offsets = [d for d in np.linspace(-12.0, 12.0, 9) if abs(d) > 1e-9]
    for sensor in vehicle.sensor.all_children():
        k = int(sensor.name.split("_r")[1]) if "_r" in sensor.name else 0
        delta = 0.0 if k == 0 else np.radians(offsets[k - 1])
        sensor.cutoff = sensor_range_m if k == 0 else float(ray_reach_m(0.38, sensor_range_m, delta))
    frame = arena.attach(vehicle)
    frame.pos = start
    frame.add("freejoint")
    return mjcf.Physics.from_mjcf_model(arena)


NEAR_A_WALL = {"paper-1": (2.0, 2.4, 5.0), "paper-2": (3.0, 4.2, 5.0), "paper-3": (1.5, 8.3, 5.0)}


@pytest.mark.parametrize("name", ["paper-1", "paper-2", "paper-3"])
@pytest.mark.parametrize("where", ["start", "goal", "near a wall"])
def test_same_readings_and_dynamics_as_dm_control(name, where):
    spec = load_map(name)
    start = list({"start": spec.start_xyz, "goal": spec.goal_xyz, "near a wall": NEAR_A_WALL[name]}[where])
    ours = build_world(name, start_xyz=start, sensor_range_m=0.4, sensor_cones=True)
    physics = dm_control_world(builtin_maps()[name], start, 0.4)
    paper_ring = build_world(name, start_xyz=start, sensor_range_m=0.4)  # the axis rays only
    mujoco.mj_forward(ours.model, ours.data)
    physics.forward()
    # the rangefinders of dm_control's model (the vehicle also has an IMU block)
    rf = [i for i in range(physics.model.nsensor)
          if physics.model.sensor_type[i] == mujoco.mjtSensor.mjSENS_RANGEFINDER]
    theirs = physics.data.sensordata[physics.model.sensor_adr[rf]]
    if where == "near a wall":  # beams do hit there: the comparison is not of misses only
        assert np.any(np.abs(theirs) < 0.4)
    # the same rangefinder readings, to round-off: all 288 rays (axis rays first)
    rf_ours = [i for i in range(ours.model.nsensor)
               if ours.model.sensor_type[i] == mujoco.mjtSensor.mjSENS_RANGEFINDER]
    assert len(rf) == len(rf_ours) == 288
    np.testing.assert_allclose(ours.data.sensordata[ours.model.sensor_adr[rf_ours]], theirs, atol=1e-12)
    mujoco.mj_forward(paper_ring.model, paper_ring.data)
    np.testing.assert_allclose(paper_ring.data.sensordata[paper_ring.rangefinder_adr], theirs[:32], atol=1e-12)
    # the same vehicle mass, and the same accelerations under hover thrust
    assert ours.model.body_subtreemass[ours.vehicle_body_id] == pytest.approx(
        physics.model.body_subtreemass[-1], rel=1e-12)
    physics.data.ctrl[:] = ours.data.ctrl[ours.actuator_ids]
    physics.forward()
    np.testing.assert_allclose(ours.data.qacc[ours.qvel_adr:ours.qvel_adr + 6],
                               physics.data.qacc[-6:], atol=1e-10)
