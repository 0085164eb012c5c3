"""The controller's edges: saturation against a brute-force search, the
horizons at their limits, a Hessian that is not positive definite, what a step
reports.

Saturation (``PredictiveFunctionalController._saturate``) keeps the collective
thrust, then the largest common fraction of roll/pitch, then of yaw that keeps
every rotor in [0, T_max]; here the fractions are found independently by
bisection on the constraint itself.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController, _largest_fraction
from quadbug_mj.sim.dynamics import PSI, X, Y, Z, QuadrotorModel
from quadbug_mj.sim.vehicle import VehicleParams

# bisection to 60 halvings of [0, 1]: 1e-18, far below the 1e-12 compared
BISECT_TOL = 1e-12


@pytest.fixture(scope="module")
def model():
    return QuadrotorModel(VehicleParams.from_xml())


def in_range(thrusts, tmax, tol=1e-12):
    return bool(np.all(thrusts >= -tol) and np.all(thrusts <= tmax + tol))


def largest_fraction_by_bisection(base, delta, upper):
    if in_range(base + delta, upper, 0.0):
        return 1.0
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if in_range(base + mid * delta, upper, 0.0):
            lo = mid
        else:
            hi = mid
    return lo


@pytest.mark.parametrize("seed", range(6))
def test_largest_fraction_equals_bisection(seed):
    rng = np.random.default_rng(seed)
    upper = 3.7
    for _ in range(50):
        base = rng.uniform(0.0, upper, 4)
        delta = rng.normal(0.0, 2.5, 4)
        s = _largest_fraction(base, delta, upper)
        assert 0.0 <= s <= 1.0
        assert s == pytest.approx(largest_fraction_by_bisection(base, delta, upper), abs=BISECT_TOL)
        assert in_range(base + s * delta, upper)


def test_largest_fraction_edges():
    # a delta that fits entirely: 1; one that leaves from the start: 0
    assert _largest_fraction(np.array([1.0, 1.0]), np.array([0.5, -0.5]), 2.0) == 1.0
    assert _largest_fraction(np.array([2.0, 1.0]), np.array([0.5, 0.0]), 2.0) == 0.0
    assert _largest_fraction(np.array([0.0, 1.0]), np.array([-0.5, 0.0]), 2.0) == 0.0
    # exactly reaching a bound is allowed (<= and >=)
    assert _largest_fraction(np.array([1.0, 1.0]), np.array([1.0, -1.0]), 2.0) == 1.0
    # the tighter of an upper and a lower bound wins: 0.25 (upper) vs 0.5 (lower)
    assert _largest_fraction(np.array([1.5, 1.0]), np.array([2.0, -2.0]), 2.0) == pytest.approx(0.25)
    assert _largest_fraction(np.array([1.0, 0.5]), np.array([2.0, -1.0]), 2.0) == pytest.approx(0.5)


@pytest.mark.parametrize("seed", range(4))
def test_saturation_keeps_priorities_against_brute_force(model, seed):
    """Collective first (clipped to [0, 4 T_max]), then the largest common
    fraction of (U2, U3), then of U4: each found by bisection."""
    ctl = PredictiveFunctionalController(model)
    minv, tmax = model.mixer_inv, model.params.thrust_max_n
    rng = np.random.default_rng(seed)
    for _ in range(40):
        u = np.array([rng.uniform(-2.0, 4.5 * tmax), rng.normal(0, 3.0), rng.normal(0, 3.0),
                      rng.normal(0, 0.3)])
        sat = ctl._saturate(u)
        u1 = min(max(u[0], 0.0), 4 * tmax)
        assert sat[0] == pytest.approx(u1, abs=1e-12)
        base = minv[:, 0] * u1
        s_att = largest_fraction_by_bisection(base, minv[:, 1:3] @ u[1:3], tmax)
        assert sat[1] == pytest.approx(s_att * u[1], abs=1e-9)
        assert sat[2] == pytest.approx(s_att * u[2], abs=1e-9)
        base = base + minv[:, 1:3] @ sat[1:3]
        s_yaw = largest_fraction_by_bisection(base, minv[:, 3] * u[3], tmax)
        assert sat[3] == pytest.approx(s_yaw * u[3], abs=1e-9)
        assert in_range(minv @ sat, tmax, 1e-9)


def hover_state():
    x = np.zeros(12)
    x[Z] = 5.0
    return x


def test_step_reports_saturation_and_clips_the_thrusts(model):
    """A 3 m step in z with light input weights asks for more than the rotors give:
    the step says so, the thrusts are those of the saturated inputs, in range."""
    ctl = PredictiveFunctionalController(model, PfcSettings(input_weights=(1e-3, 1e-3, 1e-3, 1e-3)))
    ref = np.tile([0.0, 0.0, 8.0, 0.0], (20, 1))
    step = ctl.step(hover_state(), ref)
    tmax = model.params.thrust_max_n
    assert step.saturated is True
    assert step.inputs[0] == pytest.approx(4 * tmax)
    np.testing.assert_allclose(step.thrusts_n, np.clip(model.mixer_inv @ step.inputs, 0, tmax), atol=1e-12)
    assert in_range(step.thrusts_n, tmax)
    assert step.predicted_outputs is None
    # and downwards: the collective cannot go below 0
    step = PredictiveFunctionalController(model, PfcSettings(input_weights=(1e-3, 1e-3, 1e-3, 1e-3))).step(
        hover_state(), np.tile([0.0, 0.0, 2.0, 0.0], (20, 1)))
    assert step.saturated is True and step.inputs[0] == 0.0
    np.testing.assert_array_equal(step.thrusts_n, np.zeros(4))


def test_unsaturated_step_applies_the_move_and_mixes_exactly(model):
    ctl = PredictiveFunctionalController(model)
    ref = np.tile([0.05, -0.03, 5.02, 0.01], (20, 1))
    step = ctl.step(hover_state(), ref)
    assert step.saturated is False
    np.testing.assert_allclose(step.inputs, model.hover_input + ctl._du[:4], rtol=0, atol=1e-15)
    np.testing.assert_allclose(step.thrusts_n, model.mixer_inv @ step.inputs, atol=1e-15)
    # the step is remembered: the next one is linearised at this input
    np.testing.assert_array_equal(ctl._u_prev, step.inputs)
    np.testing.assert_array_equal(ctl._x_prev, hover_state())


def test_thrusts_exactly_at_the_limits_are_not_saturated(model):
    """Hover at a collective that puts every rotor exactly at T_max (a reference
    the optimum does not move from): in range, so not reported saturated."""
    tmax = model.params.thrust_max_n
    ctl = PredictiveFunctionalController(model)
    u_top = np.array([4 * tmax, 0.0, 0.0, 0.0])
    sat = ctl._saturate(u_top)
    np.testing.assert_allclose(sat, u_top)
    np.testing.assert_allclose(model.mixer_inv @ sat, np.full(4, tmax), rtol=1e-12)


def test_a_hessian_that_is_not_positive_definite_is_an_error(model):
    """Settings refuse R <= 0; if the Hessian still fails Cholesky (here a
    negative R put in behind the settings' back), the step raises rather than
    apply NaN."""
    ctl = PredictiveFunctionalController(model)
    ctl._r = np.full(4, -1e6)
    with pytest.raises(FloatingPointError, match="not positive definite"):
        ctl.step(hover_state(), np.tile([0.0, 0.0, 5.0, 0.0], (20, 1)))


def test_shortest_horizon_is_accepted_and_solves(model):
    """p = m = 1: one predicted step, one move. With one planned row the PFC
    reference trajectory starts from c_0 = c_1 (no row c_2 to extrapolate from):
    r_1 = c_1 - alpha (c_1 - y). The move is the weighted least-squares answer
    of the one-step model G = C Bd (cost sum_o q_o (r_o - y_o - G_o du)^2 + r du^2)."""
    import math
    from scipy.linalg import expm
    tau = 0.3
    settings = PfcSettings(prediction_horizon=1, control_horizon=1, reference_time_constant_s=tau,
                           output_weights=(1.5, 1.0, 2.0, 0.5), input_weights=(0.7, 1.0, 1.0, 1.3))
    ctl = PredictiveFunctionalController(model, settings)
    x = hover_state()
    ref = np.array([[0.02, -0.01, 5.05, 0.01]])
    step = ctl.step(x, ref)
    alpha = math.exp(-0.02 / tau)
    y = x[[X, Y, Z, PSI]]
    r1 = ref[0] - alpha * (ref[0] - y)
    a, b = model.jacobians(x, model.hover_input)
    block = np.zeros((16, 16))
    block[:12, :12], block[:12, 12:] = a, b
    bd = expm(block * 0.02)[:12, 12:]
    g = bd[ctl.output_indices]
    err = np.concatenate([r1 - y, np.zeros(2), (r1[:3] - y[:3]) / 0.02])
    q = np.array([1.5, 1.0, 2.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0])
    du = np.linalg.solve(g.T @ (q[:, None] * g) + np.diag([0.7, 1.0, 1.0, 1.3]), g.T @ (q * err))
    # expm vs the order-6 Taylor series (3e-9 relative)
    np.testing.assert_allclose(step.inputs - model.hover_input, du, rtol=1e-6, atol=1e-9)
    assert du[0] > 1e-3             # up: the reference is 5 cm above


def test_reset_with_inputs_linearises_there(model):
    ctl = PredictiveFunctionalController(model)
    u = model.hover_input + [0.4, 0.0, 0.0, 0.0]
    ctl.reset(None, u)
    np.testing.assert_array_equal(ctl._u_prev, u)
    assert ctl._x_prev is None
    ctl.reset()
    np.testing.assert_array_equal(ctl._u_prev, model.hover_input)


@pytest.mark.parametrize("kwargs", [
    dict(prediction_horizon=1, control_horizon=1),
    dict(prediction_horizon=7, control_horizon=7),
    dict(output_weights=(0.0, 0.0, 0.0, 0.0)),
    dict(tilt_weight=0.0, velocity_weight=0.0, reference_time_constant_s=0.0),
    dict(input_weights=(1e-9, 1e-9, 1e-9, 1e-9)),
])
def test_settings_at_their_limits_are_accepted(kwargs):
    PfcSettings(**kwargs)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_state_is_refused(model, bad):
    ctl = PredictiveFunctionalController(model)
    x = hover_state()
    x[Y] = bad
    with pytest.raises(ValueError, match="state contains NaN or infinite"):
        ctl.step(x, np.tile([0.0, 0.0, 5.0, 0.0], (20, 1)))


def test_defaults_are_the_documented_ones():
    """The paper's Ts, p and m (section 3), the weights the README's control
    section states (Q = 1 on positions, yaw, roll, pitch and velocities; R = 1
    on U1..U4) and the 0.6 s reference time constant of the module docstring:
    a change of default must change the documentation too."""
    s = PfcSettings()
    assert (s.sample_time_s, s.prediction_horizon, s.control_horizon) == (0.02, 20, 10)
    assert s.output_weights == (1.0, 1.0, 1.0, 1.0)
    assert (s.tilt_weight, s.velocity_weight) == (1.0, 1.0)
    assert s.input_weights == (1.0, 1.0, 1.0, 1.0)
    assert s.reference_time_constant_s == 0.6


def test_step_options_are_keyword_only(model):
    ctl = PredictiveFunctionalController(model)
    with pytest.raises(TypeError):
        ctl.step(hover_state(), np.tile([0.0, 0.0, 5.0, 0.0], (20, 1)), True)


@pytest.mark.parametrize("tilt, vel, expected", [
    (1.0, 1.0, [X, Y, Z, PSI, 0, 2, 9, 11, 7]),      # + phi, theta, dx, dy, dz
    (0.5, 0.0, [X, Y, Z, PSI, 0, 2]),
    (0.0, 2.0, [X, Y, Z, PSI, 9, 11, 7]),
    (0.0, 0.0, [X, Y, Z, PSI]),
])
def test_a_zero_weight_drops_its_outputs(model, tilt, vel, expected):
    """PfcSettings: tilt_weight / velocity_weight 0 drops those outputs (the
    state indices of eq. 6: phi 0, theta 2, dz 7, dx 9, dy 11)."""
    ctl = PredictiveFunctionalController(model, PfcSettings(tilt_weight=tilt, velocity_weight=vel))
    assert ctl.output_indices.tolist() == expected


def test_settings_are_frozen_and_refuse_negative_input_weights():
    import dataclasses
    s = PfcSettings()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.tilt_weight = 2.0
    with pytest.raises(ValueError, match="input_weights must be"):
        PfcSettings(input_weights=(1.0, 1.0, 1.0, -0.5))


@pytest.mark.parametrize("dz", [-3.0, -1.0, -0.4, -0.25, -0.1, 0.1, 0.4, 1.0, 3.0])
def test_saturated_exactly_when_the_optimum_leaves_the_rotor_range(model, dz):
    """Steps in z of several sizes (light input weights): ``saturated`` is True
    exactly when the unconstrained optimum u(k-1) + dU_1 mixes to a rotor thrust
    outside [0, T_max], and the applied thrusts are always inside."""
    tmax = model.params.thrust_max_n
    ctl = PredictiveFunctionalController(model, PfcSettings(input_weights=(0.01, 0.01, 0.01, 0.01)))
    step = ctl.step(hover_state(), np.tile([0.0, 0.0, 5.0 + dz, 0.0], (20, 1)))
    raw = model.mixer_inv @ (model.hover_input + ctl._du[:4])
    assert step.saturated is bool(raw.min() < 0.0 or raw.max() > tmax)
    assert in_range(step.thrusts_n, tmax)
    if not step.saturated:
        np.testing.assert_allclose(step.thrusts_n, raw, atol=1e-12)


def test_a_slightly_negative_rotor_thrust_is_saturated(model):
    """The optimum of a small descent puts the rotors between -1 N and 0: that
    is out of range (thrust cannot pull) and is reported and clipped."""
    tmax = model.params.thrust_max_n
    for dz in np.linspace(-0.05, -1.0, 40):
        ctl = PredictiveFunctionalController(model, PfcSettings(input_weights=(0.01, 0.01, 0.01, 0.01)))
        step = ctl.step(hover_state(), np.tile([0.0, 0.0, 5.0 + dz, 0.0], (20, 1)))
        raw = model.mixer_inv @ (model.hover_input + ctl._du[:4])
        if -1.0 < raw.min() < 0.0:
            break
    else:
        pytest.fail("no descent put a rotor between -1 N and 0")
    assert step.saturated is True
    assert in_range(step.thrusts_n, tmax)


def test_predictions_are_fresh_arrays_and_absent_unless_asked(model):
    """A step's predicted outputs belong to that step: the next step does not
    overwrite them; without want_prediction there are none."""
    ctl = PredictiveFunctionalController(model)
    first = ctl.step(hover_state(), np.tile([0.3, 0.0, 5.0, 0.0], (20, 1)), want_prediction=True)
    kept = first.predicted_outputs.copy()
    second = ctl.step(hover_state(), np.tile([0.0, -0.4, 5.2, 0.0], (20, 1)), want_prediction=True)
    np.testing.assert_array_equal(first.predicted_outputs, kept)
    assert not np.array_equal(second.predicted_outputs, kept)
    assert ctl.step(hover_state(), np.tile([0.0, 0.0, 5.0, 0.0], (20, 1))).predicted_outputs is None


def test_saturated_thrusts_are_clipped_exactly_into_range(model, monkeypatch):
    """_saturate's inputs mix to thrusts in range only to round-off (about -4e-16 N
    below zero for some inputs, found here by a seeded search); the step reports
    the thrusts clipped exactly into [0, T_max], since the plant applies them as
    they are (a negative rotor thrust would pull)."""
    tmax = model.params.thrust_max_n
    ctl = PredictiveFunctionalController(model, PfcSettings(input_weights=(1e-3, 1e-3, 1e-3, 1e-3)))
    rng = np.random.default_rng(11)
    for _ in range(20000):
        raw = np.array([rng.uniform(0.0, 4.8 * tmax), *rng.normal(0.0, 1.0, 3)])
        sat = ctl._saturate(raw)
        if (model.mixer_inv @ sat).min() < 0.0:
            break
    else:
        pytest.fail("no saturated input mixed to a thrust below zero by round-off")
    assert (model.mixer_inv @ sat).min() > -1e-12  # round-off only: _saturate is in range otherwise
    monkeypatch.setattr(ctl, "_saturate", lambda u: sat.copy())
    step = ctl.step(hover_state(), np.tile([0.0, 0.0, 8.0, 0.0], (20, 1)))  # saturates (test above)
    assert step.saturated is True
    np.testing.assert_array_equal(step.inputs, sat)
    assert step.thrusts_n.min() == 0.0 and step.thrusts_n.max() <= tmax
    np.testing.assert_array_equal(step.thrusts_n, np.clip(model.mixer_inv @ sat, 0.0, tmax))
