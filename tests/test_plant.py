"""The plant's own arithmetic: the rotors' gyroscopic torque it applies, the
substep count, what it refuses, and set_state, against independent answers
(scipy's rotations, eq. 5, MuJoCo's own kinematics).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadbug_mj.sim.dynamics import DPHI, DPSI, DTHETA, PHI, PSI, THETA, X, Y, Z, QuadrotorModel
from quadbug_mj.sim.plant import Plant, substeps_per_period


@pytest.fixture()
def plant():
    return Plant.from_vehicle()


def gyro_torque_world(params, qpos, qvel, thrusts):
    """Jr Omega_r (-q, p, 0) in the body frame (eq. 7's gyroscopic term),
    Omega_r = sum_i s_i sqrt(T_i / kf) (eq. 5) with s_i = -sign(yaw gear),
    rotated to the world frame by the body quaternion (scipy, x y z w order)."""
    spin = -np.sign(np.asarray(params.yaw_gear_m))
    omega_r = float(spin @ np.sqrt(np.maximum(thrusts, 0.0) / params.kf_ns2))
    p, q, _ = qvel[3:6]
    tau_body = params.rotor_inertia_kgm2 * omega_r * np.array([-q, p, 0.0])
    w, x, y, z = qpos[3:7]
    return Rotation.from_quat([x, y, z, w]).apply(tau_body), omega_r


@pytest.mark.parametrize("seed", range(4))
def test_gyroscopic_torque_equals_the_formula(plant, seed):
    rng = np.random.default_rng(seed)
    x = np.zeros(12)
    x[Z] = 5.0
    x[[PHI, THETA, PSI]] = rng.uniform(-0.6, 0.6, 3)
    x[[DPHI, DTHETA, DPSI]] = rng.uniform(-3, 3, 3)
    plant.set_state(x)
    thrusts = rng.uniform(0.3, 3.0, 4)
    thrusts[rng.integers(4)] = -0.2      # a negative command counts as a stopped rotor
    plant.set_controls(thrusts)
    expected, omega_r = gyro_torque_world(plant.params, plant.qpos, plant.qvel, thrusts)
    assert abs(omega_r) > 10             # unbalanced rotors: the term is there
    applied = plant.data.xfrc_applied[plant.body_id]
    np.testing.assert_array_equal(applied[:3], 0.0)
    # the body rotation of mj_forward vs scipy's from the quaternion: round-off only
    np.testing.assert_allclose(applied[3:], expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(plant.data.ctrl[plant.actuator_ids], thrusts)


def test_balanced_rotors_apply_no_torque(plant):
    x = np.zeros(12)
    x[Z] = 5.0
    x[[DPHI, DTHETA]] = (1.0, -2.0)
    plant.set_state(x)
    plant.set_controls(np.full(4, 1.7))     # Omega_r = -W + W - W + W = 0
    np.testing.assert_allclose(plant.data.xfrc_applied[plant.body_id], 0.0, atol=1e-15)


def test_gyroscopic_torque_matches_eq7_on_the_flight(plant):
    """A period with unbalanced rotors while pitching: the roll acceleration
    MuJoCo integrates (with the plant's torque) is eq. 7's, to the first order
    in the period (Ts = 0.02 s, |ddphi| ~ 1: 2 % of the change)."""
    model = QuadrotorModel(plant.params)
    x = np.zeros(12)
    x[Z] = 5.0
    x[DTHETA] = 2.0
    plant.set_state(x)
    thrusts = np.array([2.5, 0.8, 2.5, 0.8])
    u = model.inputs_from_thrusts(thrusts)
    f = model.f(x, u)
    plant.step_period(thrusts)
    after = plant.state()
    ddphi = (after[DPHI] - x[DPHI]) / plant.control_period_s
    assert abs(f[DPHI]) > 0.5
    assert ddphi == pytest.approx(f[DPHI], rel=0.05)


def test_substeps_per_period_refuses_with_a_suggestion():
    with pytest.raises(ValueError, match=r"does not divide the control period 0.02 s .* use e.g. 0.00181818 s"):
        substeps_per_period(0.02, 0.0019)
    with pytest.raises(ValueError, match="positive number of seconds"):
        substeps_per_period(0.02, -0.001)
    with pytest.raises(ValueError, match="positive number of seconds"):
        substeps_per_period(0.02, math.inf)
    with pytest.raises(ValueError, match=r"does not divide .* use e.g. 0.02 s"):   # longer than the period
        substeps_per_period(0.02, 0.04)
    with pytest.raises(ValueError, match="does not divide"):   # ratio 2e-11, rounds to 0 steps
        substeps_per_period(0.02, 1e9)
    with pytest.raises(ValueError, match="does not divide"):   # a zero period: a refusal, not ZeroDivisionError
        substeps_per_period(0.0, 0.005)
    assert substeps_per_period(0.02, 0.02) == 1
    # within 1e-9 of a step of a whole number: accepted (round-off of 0.02 / 3)
    assert substeps_per_period(0.02, 0.02 / 3) == 3
    assert substeps_per_period(0.5, 0.02) == 25
    # the tolerance is relative to the number of steps: 1000 steps off by 1e-7
    # steps (1e-10 relative, the round-off of a computed timestep) are accepted,
    # 1e-5 steps (1e-8 relative) are not
    assert substeps_per_period(0.02, 0.02 / 1000 * (1 + 1e-10)) == 1000
    with pytest.raises(ValueError, match="does not divide"):
        substeps_per_period(0.02, 0.02 / 1000 * (1 + 1e-8))
    # and never tighter than 1e-9 of a step: one step off by 1.5e-9 is refused
    assert substeps_per_period(0.02, 0.02 / (1 + 0.5e-9)) == 1
    with pytest.raises(ValueError, match="does not divide"):
        substeps_per_period(0.02, 0.02 / (1 + 1.5e-9))


@pytest.mark.parametrize("joint", ['<joint name="root" type="hinge"/>', ""])
def test_a_model_without_the_free_joint_is_refused(joint):
    """The vehicle with its free joint replaced by a hinge, or removed."""
    from quadbug_mj.sim.vehicle import VEHICLE_XML
    text = VEHICLE_XML.read_text().replace('<freejoint name="root"/>', joint)
    spec = mujoco.MjSpec.from_string(text)
    for key in list(spec.keys):
        spec.delete(key)                  # its qpos has the free joint's 7 numbers
    model = spec.compile()
    with pytest.raises(ValueError, match="model has no free joint named 'root'"):
        Plant(model, mujoco.MjData(model))


def test_set_state_places_the_vehicle_and_hover_thrusts(plant):
    x = np.zeros(12)
    x[[X, Y, Z]] = (1.0, -2.0, 3.0)
    x[[PHI, THETA, PSI]] = (0.1, -0.2, 0.3)
    x[[DPHI, DTHETA, DPSI]] = (0.4, 0.5, -0.6)
    plant.set_state(x)
    np.testing.assert_allclose(plant.state(), x, atol=1e-12)   # the round trip of dynamics
    np.testing.assert_allclose(plant.data.xpos[plant.body_id], (1.0, -2.0, 3.0), atol=1e-12)
    hover = plant.params.mass_kg * plant.params.gravity_mps2 / 4
    np.testing.assert_allclose(plant.data.ctrl[plant.actuator_ids], hover, rtol=1e-12)
    plant.set_state(x, np.array([1.0, 2.0, 3.0, 4.0]))
    np.testing.assert_array_equal(plant.data.ctrl[plant.actuator_ids], [1.0, 2.0, 3.0, 4.0])


def test_from_vehicle_refuses_a_bad_timestep():
    with pytest.raises(ValueError, match="does not divide"):
        Plant.from_vehicle(timestep_s=0.003)


def test_step_period_advances_one_period_and_reads_sensors_at_its_end(plant):
    """Ts of simulated time in ``substeps`` steps; sensors disabled in all but
    the last step still hold the last step's values (a fresh mj_forward agrees)."""
    t0 = plant.data.time
    plant.step_period(np.full(4, plant.params.hover_thrust_n * 1.1))
    assert plant.data.time == pytest.approx(t0 + 0.02, abs=1e-12)
    assert plant.model.opt.disableflags == 0                 # the flags are restored
    before = plant.data.sensordata.copy()
    mujoco.mj_forward(plant.model, plant.data)
    np.testing.assert_allclose(plant.data.sensordata, before, atol=1e-12)
    assert plant.qvel[2] > 0                                  # 10 % over hover: climbing


def test_options_after_the_data_are_keyword_only(plant):
    """Plant(model, data, control_period_s=...): a positional period is refused
    (the house style: keyword-only options, so an argument cannot land in the
    wrong slot)."""
    with pytest.raises(TypeError):
        Plant(plant.model, plant.data, 0.02)
