"""The analytic model's constants, mixer and edges against the paper's printed
numbers (Table 1, eq. 1-5, eq. 9) and against cases with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from quadbug_mj.sim.dynamics import (DPHI, DTHETA, PHI, PSI, THETA, Z, QuadrotorModel, discretize_zoh,
                                 euler_from_quat, state_from_mujoco)
from quadbug_mj.sim.vehicle import VehicleParams


@pytest.fixture(scope="module")
def model():
    return QuadrotorModel(VehicleParams.from_xml())


def test_eq9_constants_from_table1(model):
    ixx, iyy, izz, jr, arm = 7.5e-3, 7.5e-3, 1.3e-2, 6e-5, 0.23     # Table 1
    # Table 1's numbers to the digits printed
    assert model.params.inertia_kgm2 == pytest.approx((ixx, iyy, izz), rel=1e-9)
    assert model.a1 == pytest.approx((iyy - izz) / ixx, rel=1e-9)
    assert model.a2 == pytest.approx(jr / ixx, rel=1e-9)
    assert model.a3 == pytest.approx((izz - ixx) / iyy, rel=1e-9)
    assert model.a4 == pytest.approx(jr / iyy, rel=1e-9)
    assert model.a5 == pytest.approx((ixx - iyy) / izz, abs=1e-12)
    assert model.b1 == pytest.approx(arm / ixx, rel=1e-9)
    assert model.b2 == pytest.approx(arm / iyy, rel=1e-9)
    assert model.b3 == pytest.approx(1 / izz, rel=1e-9)
    assert model.mass == pytest.approx(0.65) and model.g == pytest.approx(9.81)
    np.testing.assert_allclose(model.hover_input, [0.65 * 9.81, 0, 0, 0], rtol=1e-12)


def test_mixer_is_eq_1_to_4(model):
    """U1 = sum T, U2 = T4 - T2, U3 = T1 - T3, U4 = (d/kf)(T1 - T2 + T3 - T4)."""
    t = np.array([1.1, 0.7, 1.9, 1.3])
    d_over_kf = 7.5e-7 / 3.13e-5                                     # Table 1
    expected = [t.sum(), t[3] - t[1], t[0] - t[2], d_over_kf * (t[0] - t[1] + t[2] - t[3])]
    np.testing.assert_allclose(model.inputs_from_thrusts(t), expected, rtol=1e-9)
    np.testing.assert_allclose(model.thrusts_from_inputs(model.inputs_from_thrusts(t)), t, rtol=1e-12)


def test_omega_r_is_eq5_and_treats_negative_thrust_as_stopped(model):
    kf = 3.13e-5
    t = np.array([1.6, 0.9, 2.2, 0.4])
    w = np.sqrt(t / kf)
    u = model.inputs_from_thrusts(t)
    assert model.omega_r(u) == pytest.approx(-w[0] + w[1] - w[2] + w[3], rel=1e-9)
    t_neg = np.array([1.6, -0.3, 2.2, 0.4])
    w = np.sqrt(np.maximum(t_neg, 0) / kf)
    assert model.omega_r(model.inputs_from_thrusts(t_neg)) == pytest.approx(-w[0] - w[2] + w[3], rel=1e-9)


@pytest.mark.parametrize("order, bad", [(1, True), (0, True), (6.0, True), (2, False), (3, False)])
def test_zoh_order_validation(model, order, bad):
    x = np.zeros(12)
    x[Z] = 5.0
    x[[PHI, THETA]] = (0.2, -0.1)
    a, b = model.jacobians(x, model.hover_input)
    if bad:
        with pytest.raises(ValueError, match="order must be an integer >= 2"):
            discretize_zoh(a, b, 0.02, order=order)
        return
    ad, bd = discretize_zoh(a, b, 0.02, order=order)
    block = np.zeros((16, 16))
    block[:12, :12], block[:12, 12:] = a, b
    e = scipy.linalg.expm(block * 0.02)
    # Taylor remainder ||AT||^(order+1) / (order+1)! with ||AT|| < 0.25, times ||B|| for Bd
    tol = 0.25 ** (order + 1) / math.factorial(order + 1)
    np.testing.assert_allclose(ad, e[:12, :12], atol=tol)
    np.testing.assert_allclose(bd, e[:12, 12:], atol=tol * 0.02 * np.abs(b).max())
    # and the order matters: order 2 is measurably worse than order 10
    ad10, _ = discretize_zoh(a, b, 0.02, order=10)
    if order == 2:
        assert np.abs(ad - e[:12, :12]).max() > 100 * np.abs(ad10 - e[:12, :12]).max()


def test_pitch_at_the_pole_of_a_slightly_long_quaternion():
    """|2 (w y - z x)| can exceed 1 by round-off at theta = +-90 deg: clamped, not NaN."""
    q = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]) * (1 + 1e-9)
    phi, theta, psi = euler_from_quat(q)
    assert theta == pytest.approx(math.pi / 2, abs=1e-4)
    x = state_from_mujoco(np.r_[0.0, 0.0, 5.0, q], np.zeros(6))
    assert x[THETA] == pytest.approx(math.pi / 2, abs=1e-4)
    q = -q
    q[0] = -q[0]                                  # (w, -x, -y, -z): theta -> -90 deg
    assert euler_from_quat(q)[1] == pytest.approx(-math.pi / 2, abs=1e-4)
    x = state_from_mujoco(np.r_[0.0, 0.0, 5.0, q], np.zeros(6))
    assert x[THETA] == pytest.approx(-math.pi / 2, abs=1e-4)


def test_body_rates_to_euler_rates_at_a_tilt():
    """dphi = p + (sin phi q + cos phi r) tan theta, dtheta = cos phi q - sin phi r,
    dpsi = (sin phi q + cos phi r) / cos theta (Z-Y-X kinematics), on a case
    worked by hand: phi = 30 deg, theta = 45 deg, (p, q, r) = (0.1, 0.2, 0.3)."""
    from quadbug_mj.sim.dynamics import quat_from_euler
    phi, theta = math.radians(30), math.radians(45)
    q = quat_from_euler(phi, theta, 0.4)
    x = state_from_mujoco(np.r_[1.0, 2.0, 3.0, q], np.array([0.5, 0.6, 0.7, 0.1, 0.2, 0.3]))
    s, c = 0.5, math.sqrt(3) / 2
    assert x[DPHI] == pytest.approx(0.1 + (s * 0.2 + c * 0.3) * 1.0, rel=1e-12)
    assert x[DTHETA] == pytest.approx(c * 0.2 - s * 0.3, rel=1e-12)
    assert x[5] == pytest.approx((s * 0.2 + c * 0.3) * math.sqrt(2), rel=1e-12)
    assert x[PSI] == pytest.approx(0.4, rel=1e-12)
    np.testing.assert_array_equal(x[[8, 10, 6]], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(x[[9, 11, 7]], [0.5, 0.6, 0.7])


@pytest.mark.parametrize("turns", [-3, -2, -1, 0, 1, 2, 3])
def test_yaw_unwrapping_across_several_turns(turns):
    """psi_prev = psi_true + 2 pi k (a vehicle that has turned k times) gives back
    psi_true + 2 pi k: the branch nearest psi_prev, for any k, not only +-1."""
    from quadbug_mj.sim.dynamics import mujoco_from_state
    for psi_true, drift in [(0.3, 0.05), (-2.9, -0.1), (3.1, 0.2)]:
        x = np.zeros(12)
        x[PSI] = psi_true
        qpos, qvel = mujoco_from_state(x)
        prev = psi_true + 2 * math.pi * turns + drift      # within half a turn
        got = state_from_mujoco(qpos, qvel, psi_prev=prev)[PSI]
        assert got == pytest.approx(psi_true + 2 * math.pi * turns, abs=1e-9)


def test_eq9_constants_of_an_asymmetric_vehicle():
    """Ixx != Iyy (Table 1 has them equal, which hides a5 = (Ixx - Iyy) / Izz
    and any mix-up of Ixx and Iyy): every constant of eq. 9 by its formula."""
    import dataclasses
    ixx, iyy, izz = 6.0e-3, 9.5e-3, 1.4e-2
    params = dataclasses.replace(VehicleParams.from_xml(), inertia_kgm2=(ixx, iyy, izz))
    m = QuadrotorModel(params)
    jr, arm = params.rotor_inertia_kgm2, params.arm_length_m
    expected = dict(a1=(iyy - izz) / ixx, a2=jr / ixx, a3=(izz - ixx) / iyy, a4=jr / iyy,
                    a5=(ixx - iyy) / izz, b1=arm / ixx, b2=arm / iyy, b3=1 / izz)
    for name, value in expected.items():
        assert getattr(m, name) == pytest.approx(value, rel=1e-12), name
