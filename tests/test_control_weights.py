"""The PFC law with non-unit, unequal weights, checked against an independent solve.

Unit weights hide a missing factor: eq. 26 as printed, dU = (Phi'Phi + R)^-1 Phi'Q e,
gives the same answer as the true minimiser (Phi'Q Phi + R)^-1 Phi'Q e when Q = I.
Here Q differs per output and R per input, the horizons are not the defaults, and
the kernel's whole move vector dU is compared with the minimiser of eq. 25 found
by a route that shares nothing with the kernel: the least-squares problem
min || [Q^1/2 Phi; R^1/2] dU - [Q^1/2 e; 0] || solved by numpy's lstsq (SVD),
with Phi built column by column from scipy's expm of the augmented model.

What is independent of the kernel: the Jacobians come from finite differences
of eq. 7 (``model.f``), the discretisation from scipy's expm, the prediction from
explicit powers of the augmented matrix (eq. 18-20), the solve from an SVD.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from quadbug_mj.control.pfc import OUTPUTS, PfcSettings, PredictiveFunctionalController
from quadbug_mj.sim.dynamics import DX, DY, DZ, PHI, PSI, THETA, X, Y, Z, QuadrotorModel
from quadbug_mj.sim.vehicle import VehicleParams

# Central differences of eq. 7 with step 1e-6: truncation ~h^2 f''' ~ 1e-12 and
# round-off ~eps |f| / h ~ 1e-9 on entries of order 1-10. Propagated through the
# prediction (||Phi|| ~ 1) and the solve (condition of the weighted problem ~1e3),
# the moves agree to ~1e-6 relative; 1e-5 N absolute on the first move leaves a
# factor 10. A dropped Q (eq. 26 as printed) changes the moves by 1e-2 and more.
FD_STEP = 1e-6
MOVE_ATOL = 1e-5
MOVE_RTOL = 1e-5


@pytest.fixture(scope="module")
def model():
    return QuadrotorModel(VehicleParams.from_xml())


def fd_jacobians(model, x, u):
    """A = df/dx, B = df/du of eq. 7 by central differences (no analytic formula)."""
    a = np.column_stack([(model.f(x + FD_STEP * e, u) - model.f(x - FD_STEP * e, u)) / (2 * FD_STEP)
                         for e in np.eye(12)])
    b = np.column_stack([(model.f(x, u + FD_STEP * e) - model.f(x, u - FD_STEP * e)) / (2 * FD_STEP)
                         for e in np.eye(4)])
    return a, b


def output_layout(settings):
    outs = list(OUTPUTS)
    w = list(settings.output_weights)
    if settings.tilt_weight > 0:
        outs += [PHI, THETA]
        w += [settings.tilt_weight] * 2
    if settings.velocity_weight > 0:
        outs += [DX, DY, DZ]
        w += [settings.velocity_weight] * 3
    return outs, np.array(w)


def shaped_rows(settings, x, planned):
    """The rows every output tracks (module docstring of quadbug_mj.control.pfc):
    the PFC reference trajectory r_i = c_i - alpha^i (c_0 - y), c_0 = 2 c_1 - c_2,
    zero tilt, and the velocity of r by backward differences from the measured
    position."""
    p = settings.prediction_horizon
    tau = settings.reference_time_constant_s
    alpha = 0.0 if tau == 0 else math.exp(-settings.sample_time_s / tau)
    c0 = 2 * planned[0] - planned[1]
    shaped = planned - alpha ** np.arange(1, p + 1)[:, None] * (c0 - x[[X, Y, Z, PSI]])
    cols = [shaped]
    if settings.tilt_weight > 0:
        cols.append(np.zeros((p, 2)))
    if settings.velocity_weight > 0:
        cols.append(np.diff(np.vstack([x[[X, Y, Z]], shaped[:, :3]]), axis=0) / settings.sample_time_s)
    return np.column_stack(cols)


def independent_moves(model, settings, x, x_prev, u_prev, planned):
    """The minimiser of eq. 25 over all m moves, by least squares."""
    p, m = settings.prediction_horizon, settings.control_horizon
    outs, w = output_layout(settings)
    no = len(outs)
    a, b = fd_jacobians(model, x, u_prev)
    block = np.zeros((16, 16))
    block[:12, :12], block[:12, 12:] = a, b
    e = scipy.linalg.expm(block * settings.sample_time_s)
    ad, bd = e[:12, :12], e[:12, 12:]
    c = np.zeros((no, 12))
    c[np.arange(no), outs] = 1.0
    aa = np.block([[ad, np.zeros((12, no))], [c @ ad, np.eye(no)]])       # eq. 18
    ba = np.vstack([bd, c @ bd])
    ca = np.hstack([np.zeros((no, 12)), np.eye(no)])                      # eq. 19
    xa = np.concatenate([x - x_prev, x[outs]])
    free = np.vstack([ca @ np.linalg.matrix_power(aa, i) @ xa for i in range(1, p + 1)])
    phi = np.zeros((p * no, m * 4))
    for i in range(p):
        for j in range(min(i + 1, m)):
            phi[i * no:(i + 1) * no, j * 4:(j + 1) * 4] = ca @ np.linalg.matrix_power(aa, i - j) @ ba
    err = shaped_rows(settings, x, planned).reshape(-1) - free.reshape(-1)
    sq = np.sqrt(np.tile(w, p))
    sr = np.sqrt(np.tile(settings.input_weights, m))
    lhs = np.vstack([sq[:, None] * phi, np.diag(sr)])
    rhs = np.concatenate([sq * err, np.zeros(m * 4)])
    du, *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
    predicted = (free.reshape(-1) + phi @ du).reshape(p, no)[:, :4]
    return du, predicted, (phi, err, np.tile(w, p), np.tile(settings.input_weights, m))


def cost(du, phi, err, q, r):
    """Eq. 25: (Rs - Y)' Q (Rs - Y) + dU' R dU with Y = F x + Phi dU."""
    res = err - phi @ du
    return float(res @ (q * res) + du @ (r * du))


def operating_point(model, seed):
    """A state away from hover (tilted, turning, moving) and a previous state."""
    rng = np.random.default_rng(seed)
    x = np.zeros(12)
    x[[X, Y, Z]] = rng.uniform(-1, 1, 3) + [0, 0, 5]
    x[[PHI, THETA, PSI]] = rng.uniform(-0.15, 0.15, 3)
    x[[1, 3, 5]] = rng.uniform(-0.3, 0.3, 3)              # Euler rates
    x[[DX, DY, DZ]] = rng.uniform(-0.5, 0.5, 3)
    x_prev = x - rng.normal(0, 0.004, 12)
    u_prev = model.hover_input + rng.uniform(-0.2, 0.2, 4) * [1, 0.2, 0.2, 0.01]
    heading = rng.uniform(-1, 1, 3)
    steps = np.arange(1, 41)[:, None]
    planned_all = np.column_stack([x[[X, Y, Z]] + 0.012 * steps * heading, np.full(40, 0.1)])
    return x, x_prev, u_prev, planned_all


# Non-unit and unequal everywhere: per-output Q, tilt and velocity weights that
# differ from them, per-input R, and horizons that are not the paper's.
CASES = [
    ("unequal Q and R, p20 m10", dict(output_weights=(3.0, 0.5, 2.0, 0.7), tilt_weight=0.4,
                                     velocity_weight=1.7, input_weights=(0.6, 2.5, 0.3, 4.0))),
    ("large Q spread, p15 m4", dict(prediction_horizon=15, control_horizon=4,
                                   output_weights=(8.0, 0.2, 5.0, 0.05), tilt_weight=2.5,
                                   velocity_weight=0.3, input_weights=(0.2, 0.9, 1.6, 0.05),
                                   reference_time_constant_s=0.35)),
    ("positions only, p12 m12", dict(prediction_horizon=12, control_horizon=12,
                                    output_weights=(2.0, 4.0, 0.5, 1.5), tilt_weight=0.0,
                                    velocity_weight=0.0, input_weights=(0.05, 0.02, 0.03, 0.5),
                                    reference_time_constant_s=0.0)),
    ("tilt, no velocity, p18 m1", dict(prediction_horizon=18, control_horizon=1,
                                      output_weights=(0.6, 1.9, 3.3, 0.8), tilt_weight=0.7,
                                      velocity_weight=0.0, input_weights=(0.4, 1.1, 0.7, 2.0))),
    ("velocity, no tilt, p25 m7", dict(prediction_horizon=25, control_horizon=7,
                                      output_weights=(1.4, 0.3, 2.2, 0.9), tilt_weight=0.0,
                                      velocity_weight=0.8, input_weights=(1.3, 0.4, 0.8, 0.2),
                                      reference_time_constant_s=1.1)),
]


@pytest.mark.parametrize("seed", [11, 12])
@pytest.mark.parametrize("kwargs", [c[1] for c in CASES], ids=[c[0] for c in CASES])
def test_all_moves_equal_the_least_squares_minimiser(model, kwargs, seed):
    settings = PfcSettings(**kwargs)
    p, m = settings.prediction_horizon, settings.control_horizon
    x, x_prev, u_prev, planned_all = operating_point(model, seed)
    planned = planned_all[:p]
    ctl = PredictiveFunctionalController(model, settings)
    ctl.reset(x_prev, u_prev)
    step = ctl.step(x, planned, want_prediction=True)
    moves = ctl._du.copy()                 # every move the kernel solved for, (m * 4,)
    du, predicted, (phi, err, q, r) = independent_moves(model, settings, x, x_prev, u_prev, planned)
    scale = np.abs(du).max()
    assert scale > 1e-3                    # the case moves something
    np.testing.assert_allclose(moves, du, rtol=MOVE_RTOL, atol=MOVE_ATOL * scale)
    # the applied input is the first move (when inside the rotors' range)
    if not step.saturated:
        np.testing.assert_allclose(step.inputs, u_prev + du[:4], rtol=1e-9, atol=MOVE_ATOL * scale)
    # the prediction overlays are F x + Phi dU for the optimal moves (metres; the
    # same 1e-5 relative agreement carried through Phi of norm ~1)
    np.testing.assert_allclose(step.predicted_outputs, predicted, atol=1e-5)
    # the kernel's moves minimise eq. 25: the cost of the eq.-26-as-printed answer is higher
    j_kernel = cost(moves, phi, err, q, r)
    assert j_kernel == pytest.approx(cost(du, phi, err, q, r), rel=1e-8, abs=1e-12)
    printed = np.linalg.solve(phi.T @ phi + np.diag(r), phi.T @ (q * err))
    assert cost(printed, phi, err, q, r) > j_kernel * (1 + 1e-4)


def test_dropping_q_from_the_hessian_would_change_the_moves(model):
    """The case above tells the right Hessian from the printed one: the two
    minimisers differ far beyond the tolerance (so the test can fail)."""
    settings = PfcSettings(**CASES[0][1])
    x, x_prev, u_prev, planned_all = operating_point(model, 11)
    du, _, (phi, err, q, r) = independent_moves(model, settings, x, x_prev, u_prev, planned_all[:20])
    printed = np.linalg.solve(phi.T @ phi + np.diag(r), phi.T @ (q * err))
    assert np.abs(printed - du).max() > 100 * MOVE_ATOL * np.abs(du).max()


@pytest.mark.parametrize("scale_q, scale_r", [(7.0, 7.0), (0.25, 0.25)])
def test_scaling_q_and_r_together_leaves_the_moves_unchanged(model, scale_q, scale_r):
    """J -> s J has the same minimiser: a law that scales Q and R differently
    (a weight applied twice, or to one side only) fails this."""
    base = CASES[1][1]
    x, x_prev, u_prev, planned_all = operating_point(model, 12)
    scaled = dict(base, output_weights=tuple(scale_q * w for w in base["output_weights"]),
                  tilt_weight=scale_q * base["tilt_weight"], velocity_weight=scale_q * base["velocity_weight"],
                  input_weights=tuple(scale_r * w for w in base["input_weights"]))
    moves = []
    for kw in (base, scaled):
        ctl = PredictiveFunctionalController(model, PfcSettings(**kw))
        ctl.reset(x_prev, u_prev)
        ctl.step(x, planned_all[:15])
        moves.append(ctl._du.copy())
    # same arithmetic, scaled: round-off of a 16 x 16 Cholesky solve
    np.testing.assert_allclose(moves[1], moves[0], rtol=1e-9, atol=1e-12)


def test_heavier_input_weight_moves_that_input_less(model):
    """R per input: raising the weight of U2 alone, both laws agree, and the
    moves of U2 shrink: for the minimiser of f(v) + lambda ||v_k||^2, ||v_k|| is
    non-increasing in lambda (compare the optimality of the two minimisers)."""
    x, x_prev, u_prev, planned_all = operating_point(model, 12)
    light = dict(CASES[0][1])
    heavy = dict(light, input_weights=(0.6, 250.0, 0.3, 4.0))
    first = []
    for kw in (light, heavy):
        settings = PfcSettings(**kw)
        ctl = PredictiveFunctionalController(model, settings)
        ctl.reset(x_prev, u_prev)
        ctl.step(x, planned_all[:20])
        du, *_ = independent_moves(model, settings, x, x_prev, u_prev, planned_all[:20])
        np.testing.assert_allclose(ctl._du, du, rtol=MOVE_RTOL, atol=MOVE_ATOL * np.abs(du).max())
        first.append(ctl._du[1::4].copy())
    assert np.linalg.norm(first[1]) < 0.9 * np.linalg.norm(first[0])


def test_first_step_after_reset_takes_no_state_increment(model):
    """reset() without a state: dx(k) = 0, i.e. x_prev = x (module docstring)."""
    settings = PfcSettings(**CASES[0][1])
    x, _, u_prev, planned_all = operating_point(model, 11)
    ctl = PredictiveFunctionalController(model, settings)
    ctl.reset(None, u_prev)
    ctl.step(x, planned_all[:20])
    du, *_ = independent_moves(model, settings, x, x, u_prev, planned_all[:20])
    np.testing.assert_allclose(ctl._du, du, rtol=MOVE_RTOL, atol=MOVE_ATOL * np.abs(du).max())


def test_second_step_uses_the_first_steps_state_and_input(model):
    """After a step, x(k-1) and u(k-1) are that step's state and applied input."""
    settings = PfcSettings(**CASES[1][1])
    x, x_prev, u_prev, planned_all = operating_point(model, 12)
    ctl = PredictiveFunctionalController(model, settings)
    ctl.reset(x_prev, u_prev)
    first = ctl.step(x, planned_all[:15])
    x2 = x + np.random.default_rng(4).normal(0, 0.003, 12)
    ctl.step(x2, planned_all[1:16])
    du, *_ = independent_moves(model, settings, x2, x, first.inputs, planned_all[1:16])
    np.testing.assert_allclose(ctl._du, du, rtol=MOVE_RTOL, atol=MOVE_ATOL * np.abs(du).max())

