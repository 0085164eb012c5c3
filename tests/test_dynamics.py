"""The analytic 12-state model (eq. 7) against MuJoCo, finite differences and
MuJoCo's own derivatives."""

import math

import mujoco
import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from quadbug_mj.sim.dynamics import (DPHI, DPSI, DTHETA, DX, DY, DZ, PHI, PSI, THETA, X, Y, Z,
                                 QuadrotorModel, discretize_zoh, euler_from_quat,
                                 mujoco_from_state, quat_from_euler, state_from_mujoco)
from quadbug_mj.sim.plant import Plant

RNG_SEEDS = range(20)


@pytest.fixture(scope="module")
def plant():
    return Plant.from_vehicle()


@pytest.fixture(scope="module")
def model(plant):
    return QuadrotorModel(plant.params)


def random_state(rng, angle=0.15, rate=0.5):
    x = np.zeros(12)
    x[[PHI, THETA, PSI]] = rng.uniform(-angle, angle, 3)
    x[PSI] = rng.uniform(-math.pi, math.pi)
    x[[DPHI, DTHETA, DPSI]] = rng.uniform(-rate, rate, 3)
    x[[X, Y, Z]] = rng.uniform(-5, 5, 3)
    x[[DX, DY, DZ]] = rng.uniform(-2, 2, 3)
    return x


def random_thrusts(rng, plant):
    return rng.uniform(0.5, 2.5, 4)  # within [0, T_max = 3.19 N]


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_state_conversion_round_trip_and_scipy(seed):
    rng = np.random.default_rng(seed)
    x = random_state(rng, angle=1.2, rate=3.0)
    qpos, qvel = mujoco_from_state(x)
    np.testing.assert_allclose(state_from_mujoco(qpos, qvel), x, atol=1e-12)
    # Z-Y-X Euler angles as scipy understands them (intrinsic 'ZYX' = R = Rz Ry Rx)
    r = Rotation.from_euler("ZYX", [x[PSI], x[THETA], x[PHI]])
    q_scipy_wxyz = np.roll(r.as_quat(), 1)
    assert min(np.abs(q_scipy_wxyz - qpos[3:]).max(), np.abs(q_scipy_wxyz + qpos[3:]).max()) < 1e-12
    np.testing.assert_allclose(euler_from_quat(quat_from_euler(*x[[PHI, THETA, PSI]])),
                               x[[PHI, THETA, PSI]], atol=1e-12)


def test_yaw_unwrapping_keeps_psi_continuous():
    qpos, qvel = mujoco_from_state(np.r_[0, 0, 0, 0, math.pi - 0.01, 0, 5, 0, 0, 0, 0, 0])
    x = state_from_mujoco(qpos, qvel, psi_prev=-math.pi + 0.02)
    assert x[PSI] == pytest.approx(-math.pi - 0.01, abs=1e-12)


def mujoco_accelerations(plant, x, thrusts):
    """(ddx, ddy, ddz) world and the Euler-angle accelerations from mj_forward."""
    plant.set_state(x, thrusts)
    plant.set_controls(thrusts)
    mujoco.mj_forward(plant.model, plant.data)
    qacc = plant.data.qacc[plant.qvel_adr:plant.qvel_adr + 6]
    # Euler-angle accelerations of the exact rigid body: eta_ddot = d/dt (W^-1 omega)
    phi, theta = x[PHI], x[THETA]
    qpos, qvel = mujoco_from_state(x)
    w = qvel[3:]

    def rates(phi, theta, w):
        sph, cph, tth, cth = math.sin(phi), math.cos(phi), math.tan(theta), math.cos(theta)
        winv = np.array([[1, sph * tth, cph * tth], [0, cph, -sph], [0, sph / cth, cph / cth]])
        return winv @ w

    h = 1e-7  # central difference in time of the exact kinematics, error O(h^2)
    eta_dot = x[[DPHI, DTHETA, DPSI]]
    eta_ddot = (rates(phi + h * eta_dot[0], theta + h * eta_dot[1], w + h * qacc[3:])
                - rates(phi - h * eta_dot[0], theta - h * eta_dot[1], w - h * qacc[3:])) / (2 * h)
    return qacc[:3], eta_ddot, qacc[3:]


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_analytic_accelerations_match_mujoco(plant, model, seed):
    rng = np.random.default_rng(seed)
    x = random_state(rng)
    thrusts = random_thrusts(rng, plant)
    f = model.f(x, model.inputs_from_thrusts(thrusts))
    lin, eta_ddot, omega_dot = mujoco_accelerations(plant, x, thrusts)
    # Translation: eq. 7-8 are exact for a thrust along body z (no drag in either model)
    np.testing.assert_allclose(f[[DX, DY, DZ]], lin, atol=1e-9)
    # Rotation: eq. 7 writes the Euler rates in place of the body rates. The exact
    # Euler accelerations differ by (W^-1 - I) omega_dot, of order |angle| |omega_dot|,
    # and by dW^-1/dt omega, of order |rate|^2; the tolerance is twice the sum.
    angle = abs(x[PHI]) + abs(x[THETA])
    rate = np.abs(x[[DPHI, DTHETA, DPSI]]).max()
    tol = 2.0 * (angle * np.abs(omega_dot).max() + rate ** 2) + 1e-9
    np.testing.assert_allclose(f[[DPHI, DTHETA, DPSI]], eta_ddot, atol=tol)


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_level_attitude_at_rest_matches_mujoco_exactly(plant, model, seed):
    # no model difference there: rates are body rates, no coupling terms
    rng = np.random.default_rng(seed)
    x = np.zeros(12)
    x[[X, Y, Z]] = rng.uniform(-5, 5, 3)
    thrusts = random_thrusts(rng, plant)
    f = model.f(x, model.inputs_from_thrusts(thrusts))
    lin, eta_ddot, _ = mujoco_accelerations(plant, x, thrusts)
    np.testing.assert_allclose(f[[DX, DY, DZ]], lin, atol=1e-9)
    np.testing.assert_allclose(f[[DPHI, DTHETA, DPSI]], eta_ddot, atol=1e-6)  # FD in time, h = 1e-7


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_jacobians_match_finite_differences(model, seed):
    rng = np.random.default_rng(seed)
    x = random_state(rng, angle=0.8, rate=2.0)
    u = model.inputs_from_thrusts(rng.uniform(0.3, 3.0, 4))
    a, b = model.jacobians(x, u)
    eps = 1e-6
    # central differences: truncation O(eps^2 |f'''|) ~ 1e-10, round-off ~ 1e-16 |f| / eps ~ 1e-9
    a_fd = np.column_stack([(model.f(x + eps * e, u) - model.f(x - eps * e, u)) / (2 * eps)
                            for e in np.eye(12)])
    b_fd = np.column_stack([(model.f(x, u + eps * e) - model.f(x, u - eps * e)) / (2 * eps)
                            for e in np.eye(4)])
    np.testing.assert_allclose(a, a_fd, atol=1e-7)
    np.testing.assert_allclose(b, b_fd, atol=1e-7)


@pytest.mark.parametrize("order", [6, 10])
def test_zero_order_hold_matches_expm(model, order):
    rng = np.random.default_rng(1)
    x = random_state(rng, angle=0.5, rate=2.0)
    a, b = model.jacobians(x, model.hover_input + [0.5, 0.1, -0.1, 0.01])
    ad, bd = discretize_zoh(a, b, 0.02, order=order)
    block = np.zeros((16, 16))
    block[:12, :12], block[:12, 12:] = a, b
    e = scipy.linalg.expm(block * 0.02)
    # Taylor remainder bound: ||AT||^(order+1) / (order+1)!, ||AT|| < 0.25 here
    tol = 0.25 ** (order + 1) / math.factorial(order + 1) * max(1.0, np.abs(b).max())
    np.testing.assert_allclose(ad, e[:12, :12], atol=tol)
    np.testing.assert_allclose(bd, e[:12, 12:], atol=tol * 0.02)


@pytest.mark.parametrize("timestep", [1e-3, 1e-4])
def test_linearisation_near_hover_matches_mujoco_transition_fd(timestep):
    plant = Plant.from_vehicle(timestep_s=0.005)
    m, d = plant.model, plant.data
    m.opt.timestep = timestep
    qm = QuadrotorModel(plant.params)
    x = np.zeros(12)
    x[Z] = 5.0
    hover = np.full(4, plant.params.hover_thrust_n)
    plant.set_state(x, hover)
    a_mj = np.zeros((12, 12))
    b_mj = np.zeros((12, 4))
    mujoco.mjd_transitionFD(m, d, 1e-7, True, a_mj, b_mj, None, None)
    # MuJoCo's tangent space of a free joint at level attitude: position, rotation
    # vector (body), linear velocity (world), angular velocity (body) = the paper's
    # (x, y, z, phi, theta, psi, dx, dy, dz, dphi, dtheta, dpsi) there.
    order = [X, Y, Z, PHI, THETA, PSI, DX, DY, DZ, DPHI, DTHETA, DPSI]
    perm = np.zeros((12, 12))
    perm[np.arange(12), order] = 1.0
    a_mj = perm.T @ a_mj @ perm
    b_mj = perm.T @ b_mj
    a, b = qm.jacobians(x, qm.hover_input)
    b_thrust = b @ qm.mixer  # MuJoCo's inputs are the thrusts: dU/dT = mixer
    ad, bd = discretize_zoh(a, b_thrust, timestep, order=10)
    # MuJoCo's semi-implicit Euler moves a position by dt^2 a per step where the exact
    # zero-order hold moves it by dt^2 a / 2: the two differ by dt^2/2 times the
    # largest acceleration gain (g for attitude -> velocity, l/Ixx for thrust ->
    # rate); the tolerance is twice that, plus MuJoCo's finite-difference noise.
    tol_a = timestep ** 2 * np.abs(a).max() + 1e-9
    tol_b = timestep ** 2 * np.abs(b_thrust).max() + 1e-9
    np.testing.assert_allclose(a_mj, ad, atol=tol_a)
    np.testing.assert_allclose(b_mj, bd, atol=tol_b)
    # and the difference is really that large: the test can tell Euler from ZOH
    assert np.abs(a_mj - ad).max() > 0.25 * tol_a


def test_gyroscopic_torque_sign_matches_the_plant(plant, model):
    # unbalanced rotor speeds (Omega_r != 0) while pitching: MuJoCo with the plant's
    # external torque and eq. 7 agree on the roll acceleration it causes
    x = np.zeros(12)
    x[Z] = 5
    x[DTHETA] = 2.0
    thrusts = np.array([2.5, 0.8, 2.5, 0.8])  # rotors 1, 3 fast: Omega_r < 0
    u = model.inputs_from_thrusts(thrusts)
    assert abs(model.omega_r(u)) > 100
    f = model.f(x, u)
    _, eta_ddot, _ = mujoco_accelerations(plant, x, thrusts)
    assert abs(f[DPHI]) > 0.5  # the term is not negligible here
    # exact match: at level attitude rates = body rates; the Euler coupling a1 dtheta dpsi = 0
    assert f[DPHI] == pytest.approx(eta_ddot[0], abs=1e-6)

