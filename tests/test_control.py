"""The PFC law (eq. 14-26) against a literal construction, its settings, the
stable band of weights, saturation."""

import math

import numpy as np
import pytest
import scipy.linalg

from quadbug_mj.control.pfc import OUTPUTS, PfcSettings, PredictiveFunctionalController
from quadbug_mj.sim.dynamics import DX, DY, DZ, PHI, PSI, THETA, X, Y, Z, QuadrotorModel
from quadbug_mj.sim.vehicle import VehicleParams


@pytest.fixture(scope="module")
def model():
    return QuadrotorModel(VehicleParams.from_xml())


def literal_delta_u_solution(model, settings, x, x_prev, u_prev, rows):
    """Eq. 18-20 and 26 written out with explicit matrices: the augmented model
    [dx; y], F = [C A^i], Phi = [C A^(i-j) B], dU = (Phi'Q Phi + R)^-1 Phi' Q (Rs - F x)."""
    p, m = settings.prediction_horizon, settings.control_horizon
    a, b = model.jacobians(x, u_prev)
    block = np.zeros((16, 16))
    block[:12, :12], block[:12, 12:] = a, b
    e = scipy.linalg.expm(block * settings.sample_time_s)
    ad, bd = e[:12, :12], e[:12, 12:]
    outs = list(OUTPUTS) + [PHI, THETA] + [DX, DY, DZ]
    no = len(outs)
    c = np.zeros((no, 12))
    c[np.arange(no), outs] = 1.0
    aa = np.block([[ad, np.zeros((12, no))], [c @ ad, np.eye(no)]])       # eq. 18
    ba = np.vstack([bd, c @ bd])
    ca = np.hstack([np.zeros((no, 12)), np.eye(no)])                      # eq. 19
    f = np.vstack([ca @ np.linalg.matrix_power(aa, i) for i in range(1, p + 1)])
    phi = np.zeros((p * no, m * 4))
    for i in range(p):
        for j in range(min(i + 1, m)):
            phi[i * no:(i + 1) * no, j * 4:(j + 1) * 4] = ca @ np.linalg.matrix_power(aa, i - j) @ ba
    xa = np.concatenate([x - x_prev, x[outs]])
    q = np.diag(np.tile(list(settings.output_weights) + [settings.tilt_weight] * 2
                        + [settings.velocity_weight] * 3, p))
    r = np.diag(np.tile(settings.input_weights, m))
    du = np.linalg.solve(phi.T @ q @ phi + r, phi.T @ q @ (rows.reshape(-1) - f @ xa))
    predicted = (f @ xa + phi @ du).reshape(p, no)[:, :4]
    return du, predicted


def test_kernel_equals_the_literal_construction(model):
    # no reference trajectory, so the output references are the rows given; unequal,
    # non-unit weights (Q = I would hide a Hessian built without Q)
    settings = PfcSettings(reference_time_constant_s=0.0, output_weights=(3.0, 0.5, 7.0, 0.2),
                           input_weights=(0.02, 3.0, 0.7, 11.0), tilt_weight=0.4, velocity_weight=2.5)
    ctl = PredictiveFunctionalController(model, settings)
    rng = np.random.default_rng(3)
    x_prev = np.zeros(12)
    x_prev[Z] = 5
    x = x_prev + rng.normal(0, 0.005, 12)
    u_prev = model.hover_input + [0.3, 0.05, -0.05, 0.002]
    ref4 = np.column_stack([0.01 * np.arange(1, 21), np.zeros(20), np.full(20, 5.02), np.zeros(20)])
    vel = np.diff(np.vstack([x[[X, Y, Z]], ref4[:, :3]]), axis=0) / 0.02
    rows = np.column_stack([ref4, np.zeros((20, 2)), vel])
    ctl.reset(x_prev, u_prev)
    step = ctl.step(x, ref4, want_prediction=True)
    du, _ = literal_delta_u_solution(model, settings, x, x_prev, u_prev, rows)
    u_expected = u_prev + du[:4]
    assert not step.saturated
    # expm vs the 6th-order Taylor ZOH (3e-9 relative) and conditioning of a 40x40 solve
    np.testing.assert_allclose(step.inputs, u_expected, rtol=1e-6, atol=1e-8)


def test_reference_trajectory_and_prediction_equal_the_literal_construction(model):
    """With the default PFC reference trajectory (tau = 0.6 s): the rows the kernel
    tracks are r_i = c_i - alpha^i (c_0 - y) with c_0 = 2 c_1 - c_2 and
    alpha = exp(-Ts / tau) (Richalet), velocities by backward differences of r
    from the measured position; and the predicted outputs are F x + Phi dU."""
    settings = PfcSettings()
    ctl = PredictiveFunctionalController(model, settings)
    rng = np.random.default_rng(5)
    x_prev = np.zeros(12)
    x_prev[Z] = 5
    x = x_prev + rng.normal(0, 0.005, 12)
    u_prev = model.hover_input + [0.1, 0.02, -0.02, 0.001]
    c = np.column_stack([0.3 + 0.01 * np.arange(1, 21), np.full(20, -0.2), np.full(20, 5.1), np.zeros(20)])
    alpha = math.exp(-settings.sample_time_s / settings.reference_time_constant_s)
    c0 = 2 * c[0] - c[1]
    shaped = c - alpha ** np.arange(1, 21)[:, None] * (c0 - x[[X, Y, Z, PSI]])
    vel = np.diff(np.vstack([x[[X, Y, Z]], shaped[:, :3]]), axis=0) / settings.sample_time_s
    rows = np.column_stack([shaped, np.zeros((20, 2)), vel])
    ctl.reset(x_prev, u_prev)
    step = ctl.step(x, c, want_prediction=True)
    du, predicted = literal_delta_u_solution(model, settings, x, x_prev, u_prev, rows)
    assert not step.saturated
    # expm vs the 6th-order Taylor ZOH (3e-9 relative), conditioning of the 40x40 solve
    np.testing.assert_allclose(step.inputs, u_prev + du[:4], rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(step.predicted_outputs, predicted, atol=1e-7)


SETTINGS_REFUSED = [
    (dict(control_horizon=21), "cannot exceed prediction_horizon"),
    (dict(prediction_horizon=0), "positive integers"),
    (dict(control_horizon=0), "positive integers"),
    (dict(prediction_horizon=20.0), "positive integers"),
    (dict(sample_time_s=0.0), "sample_time_s must be > 0"),
    (dict(sample_time_s=math.nan), "sample_time_s must be > 0"),
    (dict(input_weights=(1, 1, 1, 0)), "input_weights must be > 0"),
    (dict(output_weights=(1, 1, math.inf, 1)), "output_weights must be 4 finite"),
    (dict(output_weights=(1, 1, 1)), "output_weights must be 4 finite"),
    (dict(tilt_weight=-1.0), "tilt_weight must be finite and >= 0"),
    (dict(reference_time_constant_s=math.nan), "reference_time_constant_s"),
]


@pytest.mark.parametrize("kwargs, fragment", SETTINGS_REFUSED)
def test_bad_settings_are_refused(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        PfcSettings(**kwargs)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_reference_is_refused(model, bad):
    ctl = PredictiveFunctionalController(model)
    x = np.zeros(12)
    x[Z] = 5
    ref = np.tile([0.0, 0.0, 5.0, 0.0], (20, 1))
    ref[7, 1] = bad
    with pytest.raises(ValueError, match="NaN or infinite"):
        ctl.step(x, ref)


def test_wrong_reference_shape_is_refused(model):
    ctl = PredictiveFunctionalController(model)
    with pytest.raises(ValueError, match=r"shape \(20, 4\)"):
        ctl.step(np.zeros(12), np.zeros((10, 4)))


def closed_loop_spectral_radius(model, settings):
    """Largest |eigenvalue| of the linearised closed loop at hover.

    Probe the controller's first move dU = Kx x(k) + Kp x(k-1) (deviations from
    hover; the law is linear once linearised) column by column, then close the
    loop on the exact ZOH model: z = [x(k); x(k-1); u(k-1)] (28 states)."""
    ctl = PredictiveFunctionalController(model, settings)
    x0 = np.zeros(12)
    x0[Z] = 5.0
    ref = np.tile([0.0, 0.0, 5.0, 0.0], (20, 1))
    h = 1e-6

    def move(x, x_prev):
        ctl.reset(x_prev, model.hover_input)
        return ctl.step(x, ref).inputs - model.hover_input

    kx = np.column_stack([move(x0 + h * e, x0) for e in np.eye(12)]) / h
    kp = np.column_stack([move(x0, x0 + h * e) for e in np.eye(12)]) / h
    a, b = model.jacobians(x0, model.hover_input)
    block = np.zeros((16, 16))
    block[:12, :12], block[:12, 12:] = a, b
    e = scipy.linalg.expm(block * settings.sample_time_s)
    ad, bd = e[:12, :12], e[:12, 12:]
    big = np.block([
        [ad + bd @ kx, bd @ kp, bd],
        [np.eye(12), np.zeros((12, 12)), np.zeros((12, 4))],
        [kx, kp, np.eye(4)],
    ])
    return max(abs(np.linalg.eigvals(big)))


@pytest.mark.parametrize("r_weight", [0.1, 0.3, 1.0, 3.0, 10.0])
def test_linear_closed_loop_is_stable_across_the_band(model, r_weight):
    settings = PfcSettings(input_weights=(r_weight, r_weight, r_weight, 1.0))
    # strictly inside the unit circle (1e-6 above round-off of the probe)
    assert closed_loop_spectral_radius(model, settings) < 1.0 - 1e-6


def test_spectral_radius_detects_the_unstable_plain_design(model):
    # the paper's outputs alone with a large input weight: unstable (field notes)
    settings = PfcSettings(tilt_weight=0.0, velocity_weight=0.0, reference_time_constant_s=0.0,
                           input_weights=(0.1, 0.1, 0.1, 0.1))
    assert closed_loop_spectral_radius(model, settings) > 1.0


def step_response(model, settings, axis, seconds=6.0):
    from quadbug_mj.mission import references
    from quadbug_mj.mission.flight import FlightSettings, fly
    from quadbug_mj.sim.plant import Plant
    plant = Plant.from_vehicle()
    offset = np.zeros(3)
    offset[axis] = 1.0
    r = fly(plant, PredictiveFunctionalController(model, settings),
            references.step([0, 0, 5], offset, 0.0), FlightSettings(max_time_s=seconds))
    return r


@pytest.mark.parametrize("r_weight", [0.3, 1.0, 3.0])
def test_claimed_band_of_input_weights_is_stable(model, r_weight):
    """The band PfcSettings claims (0.3 to 3 on U1..U3 with the default output
    weights): a 1 m step in x settles on the MuJoCo plant with bounded tilt."""
    settings = PfcSettings(input_weights=(r_weight, r_weight, r_weight, 1.0))
    r = step_response(model, settings, 0)
    assert r.outcome.value == "completed"
    final = r.final_position
    assert abs(final[0] - 1.0) < 0.01 and abs(final[1]) < 0.01 and abs(final[2] - 5.0) < 0.01
    assert r.max_tilt_deg < 30.0


def test_plain_position_outputs_diverge_on_a_1m_step(model):
    """Why the extra outputs exist: with (x, y, z, psi) alone (the paper's outputs)
    and the same horizon, a 1 m step is not flown (field notes, module docstring)."""
    settings = PfcSettings(tilt_weight=0.0, velocity_weight=0.0, reference_time_constant_s=0.0,
                           input_weights=(1e-3, 1e-3, 1e-3, 1.0))
    r = step_response(model, settings, 0, seconds=4.0)
    bad = r.outcome.value == "diverged" or r.max_tilt_deg > 60 or abs(r.final_position[0] - 1) > 0.1
    assert bad


def test_saturation_keeps_collective_and_attitude_before_yaw(model):
    ctl = PredictiveFunctionalController(model)
    tmax = model.params.thrust_max_n
    u = np.array([model.hover_input[0], 0.3, 0.0, 0.2])  # a yaw torque far beyond the rotors
    sat = ctl._saturate(u)
    thrusts = model.mixer_inv @ sat
    assert np.all(thrusts >= -1e-12) and np.all(thrusts <= tmax + 1e-12)
    assert sat[0] == pytest.approx(u[0]) and sat[1] == pytest.approx(0.3)
    assert 0 < sat[3] < u[3]
    # and a too-large collective is capped at what four rotors give
    sat = ctl._saturate(np.array([100.0, 0.0, 0.0, 0.0]))
    assert sat[0] == pytest.approx(4 * tmax)
