"""The compiled vehicle model against Table 1 of the paper."""

import math

import mujoco
import numpy as np
import pytest

from quadbug_mj.sim.vehicle import IR_NAMES, ROTOR_NAMES, VEHICLE_XML, VehicleParams

# Table 1 of the paper (ref. [20]); the thrust limit is our choice, m g / 2.
TABLE_1 = dict(mass_kg=0.650, inertia_kgm2=(7.5e-3, 7.5e-3, 1.3e-2), kf_ns2=3.13e-5,
               drag_nms2=7.5e-7, propeller_radius_m=0.15, rotor_inertia_kgm2=6e-5,
               arm_length_m=0.23)


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(VEHICLE_XML))


def test_parameters_equal_table_1(model):
    p = VehicleParams.from_model(model)
    for name, value in TABLE_1.items():
        # exact decimal values are written in the XML; float parsing is exact to 1 ulp
        np.testing.assert_allclose(getattr(p, name), value, rtol=1e-12, err_msg=name)


def test_hover_thrust_is_mg_over_4_and_keyframe_hovers(model):
    p = VehicleParams.from_model(model)
    assert p.hover_thrust_n == pytest.approx(0.65 * 9.81 / 4, rel=1e-12)
    np.testing.assert_allclose(model.key_ctrl[0], p.hover_thrust_n, rtol=1e-12)
    # the keyframe is an equilibrium: zero acceleration (to MuJoCo's round-off)
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, 0)
    mujoco.mj_forward(model, d)
    np.testing.assert_allclose(d.qacc, 0.0, atol=1e-12)


def test_thrust_limit_is_thrust_to_weight_2(model):
    p = VehicleParams.from_model(model)
    assert 4 * p.thrust_max_n / (p.mass_kg * p.gravity_mps2) == pytest.approx(2.0, rel=1e-6)
    np.testing.assert_allclose(model.actuator_ctrlrange[:, 0], 0.0)


def test_yaw_gear_is_d_over_kf_with_alternating_signs(model):
    p = VehicleParams.from_model(model)
    # the XML writes d/kf to 14 significant digits
    np.testing.assert_allclose(np.abs(p.yaw_gear_m), 7.5e-7 / 3.13e-5, rtol=1e-13)
    assert np.sign(p.yaw_gear_m).tolist() == [1, -1, 1, -1]
    np.testing.assert_allclose(model.actuator_gear[:, :3], [[0, 0, 1]] * 4)


def test_rotor_sites_are_the_plus_configuration_of_eq_2_and_3(model):
    pos = np.array([model.site(n).pos for n in ROTOR_NAMES])
    l = 0.23
    np.testing.assert_allclose(pos[:, :2], [[-l, 0], [0, -l], [l, 0], [0, l]], atol=1e-12)
    # the torques MuJoCo applies: roll = l (T4 - T2), pitch = l (T1 - T3)
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, 0)
    for thrusts, axis in (([1.5, 1.5, 1.5, 1.7], 3), ([1.7, 1.5, 1.5, 1.5], 4)):
        d.ctrl[:] = thrusts
        mujoco.mj_forward(model, d)
        # qacc of the body rates = l * 0.2 N (or 0.2 N at rotor 1) / I; rotor 2 or 3 is 0.2 lower
        expected = 0.23 * 0.2 / 7.5e-3
        assert d.qacc[axis] == pytest.approx(expected, rel=1e-9)


def test_collision_geometry_covers_arms_and_rotor_discs(model):
    body = model.body("quadrotor").id
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g]]
    discs = [g for g in geoms if model.geom(g).name.endswith("_disc")]
    assert len(discs) == 4
    for g, site in zip(discs, ROTOR_NAMES):
        assert model.geom_size[g][0] == pytest.approx(0.15)  # propeller radius, Table 1
        np.testing.assert_allclose(model.geom_pos[g], model.site(site).pos)
    arms = [g for g in geoms if model.geom(g).name.startswith("arm")]
    assert len(arms) == 2
    # every collision geom lies within the 0.38 m circle the sensors sit on
    for g in geoms:
        reach = np.hypot(*model.geom_pos[g][:2]) + model.geom_rbound[g]
        assert reach <= 0.38 + 0.05  # rbound bounds a cylinder's corner: 0.15 disc + its thickness


def test_ir_sensors_ring(model):
    # the 32 axis rays come first; the cones' other rays follow (tests/test_sensing_cones.py);
    # the IMU block (issue 9) after them
    ring_numeric = int(model.numeric_data[model.numeric_adr[model.numeric("ir_sensor_count").id]])
    rays = int(model.numeric_data[model.numeric_adr[model.numeric("ir_rays_per_cone").id]])
    assert ring_numeric == len(IR_NAMES) == 32
    rangefinders = [i for i in range(model.nsensor) if model.sensor_type[i] == mujoco.mjtSensor.mjSENS_RANGEFINDER]
    assert rangefinders == list(range(32 * rays))
    assert [model.sensor(i).name for i in range(32)] == list(IR_NAMES)
    assert [model.sensor(i).name for i in range(32 * rays, model.nsensor)] == ["imu_accel", "imu_gyro"]
    for i, name in enumerate(IR_NAMES):
        s = model.site(name)
        assert np.hypot(*s.pos[:2]) == pytest.approx(0.38, abs=1e-6)
        # the site's z axis (rangefinder direction) is horizontal and points outwards
        xmat = np.zeros(9)
        mujoco.mju_quat2Mat(xmat, s.quat)
        zaxis = xmat.reshape(3, 3)[:, 2]
        angle = 2 * math.pi * i / 32
        np.testing.assert_allclose(zaxis, [math.cos(angle), math.sin(angle), 0.0], atol=1e-8)
        assert model.sensor_type[i] == mujoco.mjtSensor.mjSENS_RANGEFINDER
