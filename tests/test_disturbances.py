"""The disturbance models one by one (issue 9): MuJoCo's drag against its formula,
Dryden turbulence against its variances and spectra, gusts, infrared faults, the
position fix, motor lag and rotor faults, the Kalman filter's delayed fixes, and
the table of refused settings."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch
from scipy.spatial.transform import Rotation

from quadbug_mj.disturbances import (DisturbanceSettings, Gust, ImuSettings, InfraredFaults,
                                     PositionFixSettings, RotorFault, VehicleFaults, WindSettings,
                                     load_disturbances)
from quadbug_mj.disturbances.sensors import InfraredFaultModel, PositionFix
from quadbug_mj.disturbances.vehicle import RotorActuation, check_hover_authority
from quadbug_mj.disturbances.wind import (FOOT_M, KNOT_MPS, DrydenTurbulence, WindField, dryden_parameters,
                                          dryden_psd, gust_speed, inertia_box_drag, wind_vector)
from quadbug_mj.sim.dynamics import quat_from_euler
from quadbug_mj.estimation import EstimatorSettings, InertialKalmanFilter
from quadbug_mj.sim.vehicle import VEHICLE_XML, VehicleParams

SCENARIO_TOML = VEHICLE_XML.parent.parent / "scenarios" / "disturbances.toml"


# -- drag ---------------------------------------------------------------------------
@pytest.mark.parametrize("wind, velocity, euler", [
    ((4.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    ((0.0, -3.0, 1.0), (1.0, 0.5, 0.0), (0.2, -0.1, 0.7)),
    ((2.5, 1.5, 0.0), (-0.7, 0.0, 0.3), (-0.3, 0.25, -1.2)),
])
def test_mujoco_drag_matches_the_inertia_box_formula(wind, velocity, euler):
    """qfrc_fluid of the free joint (world force) against 2 rho r_j r_k |v_i| v_i +
    6 pi mu r_eq v_i in the body frame, at a known air velocity relative to a tilted,
    moving body. Both evaluate the same expression: agreement to 1e-9 N."""
    model = mujoco.MjModel.from_xml_path(str(VEHICLE_XML))
    rho, mu = 1.1, 2.0e-5  # not the defaults: a missing factor shows
    model.opt.density, model.opt.viscosity = rho, mu
    model.opt.wind[:] = wind
    data = mujoco.MjData(model)
    data.qpos[:3] = (0, 0, 5)
    data.qpos[3:7] = quat_from_euler(*euler)
    data.qvel[:3] = velocity
    mujoco.mj_forward(model, data)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "quadrotor")
    rot = data.xmat[body].reshape(3, 3)
    rel_body = rot.T @ (np.asarray(wind) - np.asarray(velocity))
    expected = rot @ inertia_box_drag(rel_body, model.body_mass[body], model.body_inertia[body], rho, mu)
    np.testing.assert_allclose(data.qfrc_fluid[:3], expected, atol=1e-9)
    assert np.linalg.norm(expected) > 0.05  # a real force, not two zeros


def test_drag_at_4mps_is_the_field_notes_figure():
    """0.45 N at 4 m/s on the level vehicle (field notes, measured with rho 1.2 and
    mu 1.8e-5), from the formula: 2 rho r_y r_z v^2 with the box of Table 1."""
    p = VehicleParams.from_xml()
    f = inertia_box_drag([4.0, 0, 0], p.mass_kg, p.inertia_kgm2, 1.2, 1.8e-5)
    assert f[0] == pytest.approx(0.452, abs=0.001)
    assert f[1] == f[2] == 0.0


# -- wind directions and gusts -----------------------------------------------------
def test_wind_direction_is_where_it_blows_from():
    np.testing.assert_allclose(wind_vector(4.0, 270.0), [4.0, 0, 0], atol=1e-12)   # westerly -> +x
    np.testing.assert_allclose(wind_vector(2.0, 0.0), [0, -2.0, 0], atol=1e-12)    # northerly -> -y
    np.testing.assert_allclose(wind_vector(3.0, 135.0), [-3 / math.sqrt(2), 3 / math.sqrt(2), 0], atol=1e-12)


def test_one_minus_cosine_gust_shape_and_field():
    g = Gust(start_s=2.0, duration_s=4.0, speed_mps=3.0, from_deg=180.0)  # from the south: +y
    assert gust_speed(g, 1.99) == 0.0 and gust_speed(g, 6.01) == 0.0
    assert gust_speed(g, 4.0) == pytest.approx(3.0)            # the peak at mid-gust
    assert gust_speed(g, 3.0) == pytest.approx(1.5)            # (1 - cos(pi/2)) / 2
    field = WindField(WindSettings(speed_mps=1.0, from_deg=270.0, gusts=(g,)), altitude_m=5.0,
                      step_s=0.5, rng=np.random.default_rng(0))
    v = np.array([field.velocity(0.5 * i) for i in range(16)])
    np.testing.assert_allclose(v[:, 0], 1.0)                    # the mean wind, along +x
    np.testing.assert_allclose(v[8, 1], 3.0, atol=1e-12)        # t = 4 s: the gust's peak, along +y
    np.testing.assert_allclose(v[6, 1], 1.5, atol=1e-12)        # t = 3 s


# -- Dryden -------------------------------------------------------------------------
def test_dryden_parameters_are_mil_hdbk_1797_low_altitude():
    """At h = 100 ft, moderate (W20 30 kn): sigma_w = 3 kn, sigma_u = sigma_w /
    (0.177 + 0.0823)^0.4, L_u = 100 / (0.2593)^1.2 ft, L_w = 100 ft (hand-computed)."""
    d = dryden_parameters("moderate", 100 * FOOT_M)
    assert d["sigma_w_mps"] == pytest.approx(3.0 * KNOT_MPS)
    assert d["sigma_u_mps"] == pytest.approx(3.0 * KNOT_MPS / 0.2593 ** 0.4, rel=1e-9)
    assert d["L_u_m"] == pytest.approx(100 / 0.2593 ** 1.2 * FOOT_M, rel=1e-9)
    assert d["L_w_m"] == pytest.approx(100 * FOOT_M)
    light, severe = dryden_parameters("light", 5.0), dryden_parameters("severe", 5.0)
    assert severe["sigma_u_mps"] == pytest.approx(3 * light["sigma_u_mps"])   # 45 kn / 15 kn
    assert light["sigma_u_mps"] == pytest.approx(1.5, abs=0.01)                # field notes: ~1.5 m/s
    assert dryden_parameters("none", 5.0)["sigma_u_mps"] == 0.0


@pytest.mark.parametrize("longitudinal", [True, False])
def test_dryden_psd_integrates_to_the_variance(longitudinal):
    val, _ = quad(lambda w: dryden_psd(w, 1.3, 20.0, 6.0, longitudinal), 0, np.inf, limit=400)
    assert val == pytest.approx(1.3 ** 2, rel=1e-6)


def _integral_rho_squared(sigma, length, v, longitudinal):
    """int R(t)^2 dt / sigma^4 = pi int Phi^2 dw / sigma^4 (Parseval, one-sided Phi)."""
    val, _ = quad(lambda w: dryden_psd(w, sigma, length, v, longitudinal) ** 2, 0, np.inf, limit=400)
    return math.pi * val / sigma ** 4


def test_dryden_variances_and_spectra_match_the_model():
    """A 20 000 s run (10^6 steps of 20 ms) at V = 20 m/s, h = 5 m, moderate.

    Variances: the sample variance of a stationary Gaussian process over T has a
    standard deviation sigma^2 sqrt(2 int rho^2 dt / T); asserted within 5 of those.
    Spectra: Welch (Hann, 2^13-sample segments, 50 % overlap) averaged over bands of
    20 bins, whose relative standard deviation is at most 1 / sqrt(20 K / 2) with K
    segments (overlap counted as half); asserted within 5 of those, from 0.02 to 2 Hz
    (aliasing of the 25 Hz Nyquist band adds < 0.5 % there).
    """
    dt, n, v = 0.02, 1_000_000, 20.0
    d = dryden_parameters("moderate", 5.0)
    sig = (d["sigma_u_mps"], d["sigma_v_mps"], d["sigma_w_mps"])
    lens = (d["L_u_m"], d["L_v_m"], d["L_w_m"])
    turb = DrydenTurbulence(sig, lens, v, dt, np.random.default_rng(11))
    x = turb.sample(n)
    t_total = n * dt
    for i, longitudinal in enumerate((True, False, False)):
        tol = sig[i] ** 2 * math.sqrt(2 * _integral_rho_squared(sig[i], lens[i], v, longitudinal) / t_total)
        assert abs(x[:, i].var() - sig[i] ** 2) < 5 * tol, (i, x[:, i].var(), sig[i] ** 2, tol)
        nper = 2 ** 13
        f, pxx = welch(x[:, i], fs=1 / dt, nperseg=nper)
        k_seg = 2 * n // nper - 1
        band_rel = 1.0 / math.sqrt(20 * k_seg / 2)
        model = 2 * math.pi * dryden_psd(2 * math.pi * f, sig[i], lens[i], v, longitudinal)  # per Hz
        sel = np.nonzero((f >= 0.02) & (f <= 2.0))[0]
        for start in range(sel[0], sel[-1] - 19, 20):
            b = slice(start, start + 20)
            ratio = pxx[b].mean() / model[b].mean()
            assert abs(ratio - 1.0) < 5 * band_rel, (i, f[start], ratio, band_rel)


def test_dryden_blocks_continue_the_same_process():
    """Two blocks of 500 steps are the same numbers as one of 1000 (the state carries
    over), and the first step follows the exact recursion from the start state."""
    args = ((1.0, 0.8, 0.5), (30.0, 30.0, 5.0), 6.0, 0.02)
    a = DrydenTurbulence(*args, np.random.default_rng(4))
    b = DrydenTurbulence(*args, np.random.default_rng(4))
    u0 = a.current()[0]
    one = a.sample(1000)
    two = np.vstack([b.sample(500), b.sample(500)])
    np.testing.assert_array_equal(one, two)
    # u: an Ornstein-Uhlenbeck step, u1 = e^{-h V / L} u0 + sigma sqrt(1 - e^{-2 h V / L}) n
    rng = np.random.default_rng(4)
    rng.standard_normal(5)  # the start state's draws
    n0 = rng.standard_normal((1, 5))[0, 0]
    a_u = math.exp(-0.02 * 6.0 / 30.0)
    assert one[0, 0] == pytest.approx(a_u * u0 + 1.0 * math.sqrt(1 - a_u ** 2) * n0, rel=1e-12)


def test_dryden_lateral_and_vertical_filters_take_their_own_noise():
    """Each step's five normals: n0 drives u, (n1, n2) the lateral filter, (n3, n4)
    the vertical one: v1 = C_v (A_v x_v + L_v n[1:3]), likewise w (the filter
    matrices are pinned by the spectra above; here, which noise drives which).
    A channel mixed up makes u and v share noise, which the variances and spectra
    cannot see."""
    args = ((1.0, 0.8, 0.5), (30.0, 12.0, 5.0), 6.0, 0.02)
    turb = DrydenTurbulence(*args, np.random.default_rng(9))
    xv, xw = turb._xv.copy(), turb._xw.copy()
    first = turb.sample(1)[0]
    rng = np.random.default_rng(9)
    rng.standard_normal(5)  # the start state's draws
    n = rng.standard_normal((1, 5))[0]
    for got, (ad, lq, c), x, noise in ((first[1], turb._v, xv, n[1:3]), (first[2], turb._w, xw, n[3:5])):
        assert got == pytest.approx(c @ (ad @ x + lq @ noise), rel=1e-12)


def test_wind_field_turbulence_is_along_and_across_the_mean_wind():
    """The field's wind: the mean, plus Dryden's u along where the mean wind blows,
    v across it (z x along), w vertical; the same draws as a Dryden process of the
    field's sigmas, scales and airspeed seeded alike (exact to round-off)."""
    settings = WindSettings(speed_mps=3.0, from_deg=30.0, turbulence="light")
    field = WindField(settings, altitude_m=5.0, step_s=0.02, rng=np.random.default_rng(8))
    d = field.dryden
    ref = DrydenTurbulence((d["sigma_u_mps"], d["sigma_v_mps"], d["sigma_w_mps"]),
                           (d["L_u_m"], d["L_v_m"], d["L_w_m"]), field.airspeed_mps, 0.02,
                           np.random.default_rng(8)).sample(1200)
    along = wind_vector(1.0, 30.0)
    across = np.array([-along[1], along[0], 0.0])
    expected = wind_vector(3.0, 30.0) + ref[:, :1] * along + ref[:, 1:2] * across + ref[:, 2:3] * [0, 0, 1.0]
    got = np.array([field.velocity(0.02 * i) for i in range(1200)])   # across a 1000-step block
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


# -- infrared faults ----------------------------------------------------------------
def test_infrared_noise_grows_with_range_and_dropouts_read_nothing():
    """sigma = 0.02 + 0.1 d at d = 0.3 is 0.05 m; 20 000 periods x 32 sensors: the
    sample std is within 2 % (its relative std is 1/sqrt(2 N) = 0.1 %); the lost
    fraction within 5 binomial standard deviations of P = 0.07."""
    s = InfraredFaults(noise_m=0.02, noise_per_m=0.1, dropout=0.07)
    model = InfraredFaultModel(s, 32, np.random.default_rng(2))
    exact = np.full(32, 0.3)
    out = np.array([model.apply(0.02 * k, exact, 10.0) for k in range(20000)])
    lost = ~np.isfinite(out)
    p_hat = lost.mean()
    assert abs(p_hat - 0.07) < 5 * math.sqrt(0.07 * 0.93 / lost.size)
    assert out[~lost].std() == pytest.approx(0.05, rel=0.02)
    assert out[~lost].mean() == pytest.approx(0.3, abs=5 * 0.05 / math.sqrt((~lost).sum()))
    # nothing in range stays nothing; a reading pushed past the range reads nothing
    far = InfraredFaultModel(InfraredFaults(noise_m=0.05), 32, np.random.default_rng(3))
    r = np.array([far.apply(0.0, np.r_[np.full(16, np.inf), np.full(16, 0.39)], 0.4) for _ in range(200)])
    assert np.isinf(r[:, :16]).all()
    assert (np.isinf(r[:, 16:]) | (r[:, 16:] < 0.4)).all() and np.isinf(r[:, 16:]).any()


def test_infrared_min_range_and_stuck_sensor():
    model = InfraredFaultModel(InfraredFaults(min_range_m=0.1, stuck=((3, 1.0),)), 32,
                               np.random.default_rng(0))
    d = np.full(32, np.inf)
    d[0], d[1], d[3] = 0.05, 0.15, 0.2
    out = model.apply(0.0, d, 0.4)
    assert np.isinf(out[0]) and out[1] == 0.15 and out[3] == 0.2   # nearer than 0.1 m: lost
    d2 = d.copy()
    d2[3] = 0.35
    assert model.apply(0.5, d2, 0.4)[3] == 0.35                   # not stuck yet
    d3 = d.copy()
    d3[3] = np.inf
    assert model.apply(1.0, d3, 0.4)[3] == 0.35                   # stuck: its last reading
    assert model.apply(5.0, d, 0.4)[3] == 0.35
    with pytest.raises(ValueError, match="does not exist"):
        InfraredFaultModel(InfraredFaults(stuck=((31, 0.0),)), 16, np.random.default_rng(0))


def test_a_stuck_sensor_index_just_past_the_ring_is_refused_the_last_one_kept():
    """Sensors are 0..n-1: on a 16-sensor ring, sensor 16 is refused by name and
    range; sensor 15 sticks (its reading of 0.25 m held when the exact one is gone)."""
    with pytest.raises(ValueError, match=r"infrared.stuck sensor 16 does not exist: the ring has "
                                         r"16 sensors \(0-15\)"):
        InfraredFaultModel(InfraredFaults(stuck=((16, 0.5),)), 16, np.random.default_rng(0))
    model = InfraredFaultModel(InfraredFaults(stuck=((15, 0.5),)), 16, np.random.default_rng(0))
    d = np.full(16, 0.25)
    assert model.apply(0.0, d, 0.4)[15] == 0.25
    assert model.apply(0.5, np.full(16, np.inf), 0.4)[15] == 0.25


def test_a_noisy_reading_is_the_draws_rebuilt_and_never_below_zero():
    """One period rebuilt from the generator's own stream (500 periods of 16 normals,
    then 500 of 16 uniforms): the reading max(d + (noise_m + noise_per_m d) n, 0), or
    nothing in range at or past the range; a 1 cm reading under 0.3 m of noise goes
    below zero for about half the draws, which read 0 (exact: the same expression)."""
    s = InfraredFaults(noise_m=0.3, noise_per_m=0.5)
    model = InfraredFaultModel(s, 16, np.random.default_rng(11))
    rng = np.random.default_rng(11)
    normals, _ = rng.standard_normal((500, 16)), rng.random((500, 16))
    exact = np.r_[np.full(8, 0.01), np.full(8, 1.2)]
    for k in range(3):
        expected = np.maximum(exact + (0.3 + 0.5 * exact) * normals[k], 0.0)
        expected[expected >= 2.0] = np.inf
        got = model.apply(0.02 * k, exact, 2.0)
        np.testing.assert_array_equal(got, expected)
        assert (got[:8] == 0.0).any()


class _ConstantDraws:
    """A stand-in generator drawing one value for every normal and one for every uniform."""

    def __init__(self, normal: float, uniform: float) -> None:
        self.normal, self.uniform = normal, uniform

    def standard_normal(self, shape):
        return np.full(shape, self.normal)

    def random(self, shape):
        return np.full(shape, self.uniform)


def test_a_dropout_loses_a_reading_only_when_its_uniform_is_below_it():
    """Lost with probability ``dropout``: the uniform draw (numpy's random(), on [0, 1))
    below it. So a dropout of 0 never loses a reading, not even at a draw of exactly 0,
    and a uniform exactly at the dropout keeps it; one just below is lost."""
    d = np.full(4, 0.2)
    assert (InfraredFaultModel(InfraredFaults(), 4, _ConstantDraws(0.0, 0.0)).apply(0.0, d, 0.4) == 0.2).all()
    keep = InfraredFaultModel(InfraredFaults(dropout=0.25), 4, _ConstantDraws(0.0, 0.25))
    assert (keep.apply(0.0, d, 0.4) == 0.2).all()
    lose = InfraredFaultModel(InfraredFaults(dropout=0.25), 4, _ConstantDraws(0.0, np.nextafter(0.25, 0.0)))
    assert np.isinf(lose.apply(0.0, d, 0.4)).all()


# -- position fix -------------------------------------------------------------------
def test_position_fix_rate_latency_noise_and_bias_walk():
    ts = 0.02
    fix = PositionFix(PositionFixSettings(noise_m=0.0, rate_hz=10.0, latency_s=0.1), ts,
                      np.random.default_rng(1))
    truth = lambda k: np.array([0.1 * k, -0.2 * k, 5.0])  # noqa: E731
    got = {}
    for k in range(40):
        f = fix.measure(k, truth(k))
        if f is not None:
            got[k] = f
    assert sorted(got) == [5, 10, 15, 20, 25, 30, 35]              # 10 Hz, from period 5 (latency)
    for k, (measured, z) in got.items():
        assert measured == k - 5
        np.testing.assert_allclose(z, truth(k - 5), atol=1e-12)    # exact fix of 5 periods ago
    # white noise and the bias walk: increments of (fix - truth) without white noise
    walk = PositionFix(PositionFixSettings(bias_walk_mps05=0.03), ts, np.random.default_rng(2))
    e = np.array([walk.measure(k, np.zeros(3))[1] for k in range(20000)])
    inc = np.diff(e, axis=0)
    # sigma of an increment 0.03 sqrt(0.02); sample std of 60 000 normals: rel. std 0.3 %
    assert inc.std() == pytest.approx(0.03 * math.sqrt(ts), rel=0.02)
    white = PositionFix(PositionFixSettings(noise_m=0.02), ts, np.random.default_rng(3))
    w = np.array([white.measure(k, np.ones(3))[1] for k in range(20000)]) - 1.0
    assert w.std() == pytest.approx(0.02, rel=0.02)
    assert abs(np.corrcoef(w[1:, 0], w[:-1, 0])[0, 1]) < 5 / math.sqrt(20000)  # white


def test_a_fix_faster_than_the_control_period_arrives_once_a_period():
    """At most one fix a control period: a 50 Hz fix on a 20 Hz controller (Ts = 0.05 s:
    0.4 periods between fixes, rounded to 0) arrives every period, each period's own
    truth (no noise, no walk: exact), at 20 Hz; at Ts = 0.03 s (0.67 periods, rounded
    to 1) likewise, at 33.3 Hz."""
    for ts in (0.05, 0.03):
        fix = PositionFix(PositionFixSettings(noise_m=0.0, rate_hz=50.0), ts, np.random.default_rng(4))
        assert fix.effective_rate_hz == pytest.approx(1.0 / ts, rel=1e-12)  # one division's round-off
        for k in range(6):
            truth = np.array([0.3 * k, 1.0, 5.0 - 0.1 * k])
            j, z = fix.measure(k, truth)
            assert j == k and z == truth.tolist()


# -- vehicle ------------------------------------------------------------------------
def test_motor_lag_follows_the_first_order_response():
    """Thrust after a step command from hover against c + (T0 - c) e^{-t / tau}, and the
    thrust delivered over each step against the mean of that curve (numerical
    quadrature, 1e-9)."""
    tau, h, t0, c = 0.04, 0.005, 1.6, 2.4
    act = RotorActuation(VehicleFaults(motor_time_constant_s=tau), h, t0)
    curve = lambda t: c + (t0 - c) * math.exp(-t / tau)  # noqa: E731
    for k in range(30):
        out = act.step(np.full(4, c), k * h)
        mean, _ = quad(curve, k * h, (k + 1) * h)
        assert out[0] == pytest.approx(mean / h, abs=1e-9)
        assert act.thrust_n[0] == pytest.approx(curve((k + 1) * h), abs=1e-12)


def test_rotor_fault_from_its_time_on():
    act = RotorActuation(VehicleFaults(rotor_faults=(RotorFault(3, 0.7, 1.0),)), 0.005, 1.6)
    cmd = np.array([1.0, 2.0, 3.0, 2.5])
    np.testing.assert_allclose(act.step(cmd, 0.995), cmd)
    np.testing.assert_allclose(act.step(cmd, 1.0), [1.0, 2.0, 2.1, 2.5])


def test_hover_authority():
    """Holding yaw, a rotor limited to f T_max limits all four: hover needs f >= m g /
    (4 T_max) = 0.5 for thrust-to-weight 2; a heavier plant needs more."""
    p = VehicleParams.from_xml()
    need = p.mass_kg * p.gravity_mps2 / (4 * p.thrust_max_n)
    assert need == pytest.approx(0.5, abs=1e-6)
    check_hover_authority(VehicleFaults(rotor_faults=(RotorFault(1, 0.51),)), p)
    with pytest.raises(ValueError, match="too little to hover"):
        check_hover_authority(VehicleFaults(rotor_faults=(RotorFault(2, 0.49),)), p)
    with pytest.raises(ValueError, match="too little to hover"):
        check_hover_authority(VehicleFaults(rotor_faults=(RotorFault(2, 0.55),), mass_error=0.2), p)


# -- the Kalman filter ---------------------------------------------------------------
def test_a_delayed_fix_gives_the_estimate_of_the_fix_on_time():
    """A linear filter fed the fix of period j at period j + D equals, at period k, the
    filter fed the same fixes on time up to k - D (the later ones not yet arrived)."""
    ts, delay = 0.02, 4
    rng = np.random.default_rng(5)
    acc = rng.normal(0, 0.5, (60, 3)) + [0, 0, 9.81]
    gyro = np.zeros(3)
    fixes = rng.normal(0, 0.02, (60, 3))

    def make(max_delay=delay + 2):
        f = InertialKalmanFilter(EstimatorSettings(sample_time_s=ts, accel_sigma_mps2=0.3, fix_sigma_m=0.02,
                                                   max_delay_steps=max_delay))
        f.start([0, 0, 5], [0, 0, 0], [1, 0, 0, 0], gyro)
        return f

    late, k_end = make(), 40
    for k in range(1, k_end + 1):
        j = k - delay
        late.step(acc[k], gyro, (j, fixes[j]) if j >= 1 else None)
    on_time = make()
    for k in range(1, k_end + 1):
        on_time.step(acc[k], gyro, (k, fixes[k]) if k <= k_end - delay else None)
    np.testing.assert_allclose(late.position, on_time.position, atol=1e-12)
    np.testing.assert_allclose(late.velocity, on_time.velocity, atol=1e-12)
    np.testing.assert_allclose(late.P, on_time.P, atol=1e-15)
    np.testing.assert_allclose(late.P_vertical, on_time.P_vertical, atol=1e-15)
    # the filter that keeps no history (fixes on time) is the same filter
    direct = make(0)
    for k in range(1, k_end + 1):
        direct.step(acc[k], gyro, (k, fixes[k]) if k <= k_end - delay else None)
    np.testing.assert_allclose(direct.position, on_time.position, atol=1e-12)
    np.testing.assert_allclose(direct.P, on_time.P, atol=1e-15)
    with pytest.raises(ValueError, match="arrived at period"):
        direct.step(acc[0], gyro, (3, fixes[3]))


def test_filter_at_rest_converges_to_the_steady_state_riccati_solution():
    """With a fix every period the covariance of (p, v, b) converges to the discrete
    algebraic Riccati equation's solution (scipy), an independent computation."""
    from scipy.linalg import solve_discrete_are

    ts, sa, sp, sb = 0.02, 0.2, 0.03, 0.004
    f = InertialKalmanFilter(EstimatorSettings(sample_time_s=ts, accel_sigma_mps2=sa, fix_sigma_m=sp,
                                               bias_sigma_mps2=sb, vertical_bias_sigma_mps2=sb / 4))
    f.start([0, 0, 0], [0, 0, 0], [1, 0, 0, 0], np.zeros(3))
    for k in range(1, 6000):
        f.step([0, 0, 9.81], np.zeros(3), (k, np.zeros(3)))
    a = np.array([[1, ts, -ts * ts / 2], [0, 1, -ts], [0, 0, 1]])
    g = np.array([[ts * ts / 2], [ts], [0.0]])
    q = sa ** 2 * g @ g.T + np.diag([0, 0, sb ** 2])
    h = np.array([[1.0, 0.0, 0.0]])
    prior = solve_discrete_are(a.T, h.T, q, np.array([[sp ** 2]]))
    post = prior - prior @ h.T @ np.linalg.inv(h @ prior @ h.T + sp ** 2) @ h @ prior
    np.testing.assert_allclose(f.P, post, rtol=1e-6, atol=1e-15)
    q[2, 2] = (sb / 4) ** 2
    prior = solve_discrete_are(a.T, h.T, q, np.array([[sp ** 2]]))
    post = prior - prior @ h.T @ np.linalg.inv(h @ prior @ h.T + sp ** 2) @ h @ prior
    np.testing.assert_allclose(f.P_vertical, post, rtol=1e-6, atol=1e-15)


def test_filter_learns_a_constant_acceleration_bias():
    """An accelerometer reading 0.03 m/s^2 too much on x (a 0.18 deg tilt error) at
    rest: the bias state takes it up and the position stays at the fixes."""
    f = InertialKalmanFilter(EstimatorSettings(sample_time_s=0.02, accel_sigma_mps2=0.07, fix_sigma_m=0.02))
    f.start([1, 2, 5], [0, 0, 0], [1, 0, 0, 0], np.zeros(3))
    for k in range(1, 3000):
        f.step([0.03, 0, 9.81], np.zeros(3), (k, np.array([1.0, 2.0, 5.0])))
    assert f.accel_bias[0] == pytest.approx(0.03, abs=1e-4)
    np.testing.assert_allclose(f.position, [1, 2, 5], atol=1e-4)


def test_gyro_integration_turns_the_attitude():
    """A constant body rate about z for 1 s turns the yaw by the rate (exact for a
    constant rate), and the accelerometer is rotated with it."""
    f = InertialKalmanFilter(EstimatorSettings(sample_time_s=0.02, accel_sigma_mps2=0.1, fix_sigma_m=0.02))
    w = np.array([0.0, 0.0, 0.5])
    f.start([0, 0, 5], [0, 0, 0], [1, 0, 0, 0], w)
    for _ in range(50):
        f.step([1.0, 0.0, 9.81], w, None)
    x = f.state()
    assert x[4] == pytest.approx(0.5, abs=1e-12)
    # the forward specific force 1 m/s^2 turned with the body: v = int (cos 0.5t, sin 0.5t)
    assert f.velocity[1] > 0.1 and f.velocity[0] < 1.0


#: the filter's two paths: fixes on time only (one compiled call a period) and a kept
#: history for late fixes (Python, replayed); (max_delay_steps, delay of the fixes)
FILTER_PATHS = [pytest.param(0, 0, id="compiled-on-time"), pytest.param(4, 0, id="python-on-time"),
                pytest.param(5, 3, id="python-late-replayed")]


@pytest.mark.parametrize("max_delay, delay", FILTER_PATHS)
def test_filter_equals_a_nine_state_kalman_filter_written_out_with_matrices(max_delay, delay):
    """The filter against the textbook Kalman filter of the nine states (p, v, b) with
    3 x 3 blocks, F = [[I, Ts I, -Ts^2/2 I], [0, I, -Ts I], [0, 0, I]], its Q from
    G diag(sigma_a^2) G' and the bias walks, H = [I 0 0]: an independent computation
    (numpy matrices, all axes at once, no per-axis groups). Every sigma and Ts unequal
    and not 1; an attitude at identity and no rotation, so a = f - g. Fixes on some
    periods only, on time or D periods late (replayed over the stored inputs: the
    result equals the matrix filter fed those fixes on time)."""
    ts, sa, sz, sp, sb, sbz = 0.025, 0.15, 0.06, 0.04, 0.003, 0.001
    sp0, sv0, sb0, grav = 0.05, 0.08, 0.3, 9.80665
    f = InertialKalmanFilter(EstimatorSettings(
        sample_time_s=ts, accel_sigma_mps2=sa, vertical_accel_sigma_mps2=sz, fix_sigma_m=sp,
        initial_position_sigma_m=sp0, initial_velocity_sigma_mps=sv0, bias_sigma_mps2=sb,
        vertical_bias_sigma_mps2=sbz, initial_bias_sigma_mps2=sb0, gravity_mps2=grav,
        max_delay_steps=max_delay))
    p0, v0 = np.array([1.2, -0.7, 3.1]), np.array([0.3, -0.2, 0.1])
    f.start(p0, v0, [1, 0, 0, 0], np.zeros(3))
    rng = np.random.default_rng(17)
    n = 30
    accel = rng.normal(0, 0.6, (n + 1, 3)) + [0.05, -0.04, grav + 0.02]
    fixes = p0 + rng.normal(0, 0.3, (n + 1, 3))
    measured = [k for k in range(1, n + 1) if k % 3 != 1]      # periods whose fix exists
    for k in range(1, n + 1):
        j = k - delay
        f.step(accel[k], np.zeros(3), (j, fixes[j]) if j in measured else None)

    eye, zero = np.eye(3), np.zeros((3, 3))
    h = ts * ts / 2
    big_f = np.block([[eye, ts * eye, -h * eye], [zero, eye, -ts * eye], [zero, zero, eye]])
    big_g = np.vstack([h * eye, ts * eye, zero])
    big_q = big_g @ np.diag([sa, sa, sz]) ** 2 @ big_g.T + np.diag([0] * 6 + [sb, sb, sbz]) ** 2
    big_h = np.hstack([eye, zero, zero])
    x = np.concatenate([p0, v0, np.zeros(3)])
    p = np.diag([sp0] * 3 + [sv0] * 3 + [sb0] * 3) ** 2
    for k in range(1, n + 1):
        x = big_f @ x + big_g @ (accel[k] - [0, 0, grav])
        p = big_f @ p @ big_f.T + big_q
        if k in measured and k <= n - delay:                   # arrived by period n
            gain = p @ big_h.T @ np.linalg.inv(big_h @ p @ big_h.T + sp ** 2 * eye)
            x = x + gain @ (fixes[k] - big_h @ x)
            p = p - gain @ big_h @ p
    # rounding only: the same sums in another order (30 periods, values <= 10)
    np.testing.assert_allclose(f.position, x[:3], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(f.velocity, x[3:6], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(f.accel_bias, x[6:], rtol=1e-12, atol=1e-12)
    axis = [0, 3, 6]                                          # x's (p, v, b) in the nine
    np.testing.assert_allclose(f.P, p[np.ix_(axis, axis)], rtol=1e-9, atol=1e-16)
    np.testing.assert_allclose(f.P_vertical, p[np.ix_([2, 5, 8], [2, 5, 8])], rtol=1e-9, atol=1e-16)
    np.testing.assert_allclose(f.covariance(), p[:6, :6], rtol=1e-9, atol=1e-16)


@pytest.mark.parametrize("max_delay, delay", FILTER_PATHS[:2])
def test_gyro_integration_follows_a_ramping_rate_about_a_tilted_axis(max_delay, delay):
    """A body rate about one fixed axis n (all three components unequal) growing
    linearly, w(t) = n (r0 + r1 t), from a tilted start: the attitude after 1 s is
    q0 (x) exp(n theta / 2) with theta = r0 T + r1 T^2 / 2 (scipy's rotations; the
    trapezoid of the rates read at t_k and t_{k+1} is exact for a rate linear in time
    about a fixed axis), on the compiled and the Python path; the specific force, held
    in the body, is turned with it: v and p follow the sums of R(q_{k+1}) f - g."""
    ts, r0, r1, n_steps = 0.025, 0.4, 1.3, 40
    axis = np.array([0.48, -0.6, 0.64])                      # a unit vector
    start = Rotation.from_euler("xyz", [0.3, -0.2, 0.7])
    f = InertialKalmanFilter(EstimatorSettings(sample_time_s=ts, accel_sigma_mps2=0.1, fix_sigma_m=0.02,
                                               max_delay_steps=max_delay))
    qx, qy, qz, qw = start.as_quat()
    p0, v0 = np.array([0.5, 1.5, 4.0]), np.array([0.2, -0.1, 0.05])
    f.start(p0, v0, [qw, qx, qy, qz], axis * r0)
    force = np.array([0.7, -0.4, 9.5])
    p, v = p0.copy(), v0.copy()
    for k in range(1, n_steps + 1):
        f.step(force, axis * (r0 + r1 * k * ts), None)
        t = k * ts
        a = (start * Rotation.from_rotvec(axis * (r0 * t + r1 * t * t / 2))).apply(force) - [0, 0, 9.81]
        p, v = p + ts * v + ts * ts / 2 * a, v + ts * a
    t_end = n_steps * ts
    want = (start * Rotation.from_rotvec(axis * (r0 * t_end + r1 * t_end ** 2 / 2))).as_quat()
    got = f.attitude_wxyz
    # rounding only (40 products of unit quaternions); q and -q are one attitude
    np.testing.assert_allclose(np.roll(got, -1) * np.sign(got[0] * want[3]), want, atol=1e-12)
    np.testing.assert_allclose(f.velocity, v, atol=1e-11)
    np.testing.assert_allclose(f.position, p, atol=1e-11)


# -- settings ---------------------------------------------------------------------
BAD = [
    (lambda: InfraredFaults(noise_m=-0.01), "infrared.noise_m"),
    (lambda: PositionFixSettings(noise_m=-1.0), "position_fix.noise_m"),
    (lambda: ImuSettings(accel_noise_mps2=-0.1), "imu.accel_noise_mps2"),
    (lambda: InfraredFaults(dropout=1.2), "probability lies in \\[0, 1\\]"),
    (lambda: InfraredFaults(dropout=-0.1), "probability"),
    (lambda: WindSettings(turbulence="gale"), "unknown: choose one of none, light, moderate, severe"),
    (lambda: RotorFault(0, 0.7, 1.0), "the rotors are 1-4"),
    (lambda: RotorFault(5, 0.7, 1.0), "the rotors are 1-4"),
    (lambda: RotorFault(1, 1.5, 1.0), "fraction"),
    (lambda: WindSettings(speed_mps=float("nan")), "finite"),
    (lambda: WindSettings(speed_mps=-1.0), "wind.speed_mps"),
    (lambda: PositionFixSettings(rate_hz=100.0), "50 Hz"),
    (lambda: DisturbanceSettings(seed=-3), "seed"),
    (lambda: DisturbanceSettings(state="oracle"), "state"),
    (lambda: VehicleFaults(rotor_faults=(RotorFault(1, 0.7), RotorFault(1, 0.8))), "twice"),
    (lambda: Gust(start_s=1.0, duration_s=0.0, speed_mps=2.0), "duration_s"),
]


@pytest.mark.parametrize("make, message", BAD)
def test_bad_settings_are_refused_with_their_name(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_defaults_are_the_calm_world():
    s = DisturbanceSettings()
    assert s.calm and not s.estimated
    assert not DisturbanceSettings(wind=WindSettings(speed_mps=1.0)).calm
    assert DisturbanceSettings(position_fix=PositionFixSettings(noise_m=0.02)).estimated
    assert not DisturbanceSettings(position_fix=PositionFixSettings(noise_m=0.02), state="truth").estimated
    assert DisturbanceSettings(state="estimate").estimated


def test_the_shipped_toml_example_loads(tmp_path):
    s = load_disturbances(SCENARIO_TOML)
    assert s.seed == 1 and s.wind.speed_mps == 4.0 and s.wind.turbulence == "light"
    assert s.infrared.noise_m == 0.01 and s.infrared.dropout == 0.02
    assert s.position_fix.noise_m == 0.02 and s.estimated
    assert s.wind.gusts == (Gust(start_s=6.0, duration_s=2.0, speed_mps=2.0),)
    bad = tmp_path / "bad.toml"
    bad.write_text("[wind]\nspeed = 4\n")
    with pytest.raises(ValueError, match=r"bad\.toml: unknown key\(s\) speed in \[wind\]"):
        load_disturbances(bad)
    bad.write_text("[infrared]\ndropout = 2\n")
    with pytest.raises(ValueError, match=r"bad\.toml: infrared\.dropout"):
        load_disturbances(bad)
    bad.write_text("[wind\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_disturbances(bad)
    with pytest.raises(ValueError, match="cannot be read"):
        load_disturbances(tmp_path / "missing.toml")
    bad.write_text("[[vehicle.rotor_faults]]\nrotor = 7\nfraction = 0.7\n")
    with pytest.raises(ValueError, match="the rotors are 1-4"):
        load_disturbances(bad)
