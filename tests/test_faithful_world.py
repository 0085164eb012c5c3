"""A faithful real world: the measured drag, MIL-F-8785C turbulence coupled to the mean
wind, the error-state Kalman filter (attitude, gyro and accelerometer biases, the fix's
correlated error, late fixes replayed), sensor errors that drift, time-of-flight
rangers and the named worlds. Every check has an oracle of its own: the model's
formula written plainly, the literature's band, MIL-F-8785C's numbers by hand, finite
differences, the dense Kalman update, chi-square bounds, MuJoCo's own force balance."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from scipy.stats import chi2

from quadbug_mj.cli import main
from quadbug_mj.disturbances import (DisturbanceSettings, DisturbedWorld, ImuSettings, InfraredFaults,
                                     hover_error_sigma_m,
                                     PositionFixSettings, VehicleFaults, WindSettings, load_disturbances)
from quadbug_mj.disturbances.drag import DragCoefficients, drag_force_body
from quadbug_mj.disturbances.sensors import ImuNoise, InfraredFaultModel, PositionFix
from quadbug_mj.disturbances.settings import WORLDS, WORLDS_DIR, settings_from_options, world_file
from quadbug_mj.disturbances.wind import (FOOT_M, KNOT_MPS, WindField, dryden_parameters, mean_wind_at,
                                          w20_from_mean_wind)
from quadbug_mj.estimation import ErrorStateKalmanFilter, EskfSettings
from quadbug_mj.estimation import eskf as eskf_module
from quadbug_mj.mission.assembly import MissionSettings, arrival_for, fly_mission, prepare_mission
from quadbug_mj.mission.flight import Outcome
from quadbug_mj.outputs.files import load_result
from quadbug_mj.sim.dynamics import DX, DY, DZ, PHI, THETA, X, Y, Z, quat_from_euler
from test_disturbed_flights import _empty_world  # the empty map of the disturbed flights' tests

TS = 0.02
PV = [X, Y, Z, DX, DY, DZ]


# -- drag ---------------------------------------------------------------------------------
@pytest.mark.parametrize("wind, velocity, euler, thrusts", [
    ((4.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.59, 1.59, 1.59, 1.59)),
    ((0.0, -3.0, 1.0), (1.0, 0.5, 0.0), (0.2, -0.1, 0.7), (1.2, 2.0, 1.7, 0.9)),
    ((2.5, 1.5, 0.0), (-0.7, 0.0, 0.3), (-0.3, 0.25, -1.2), (2.6, 0.4, 1.1, 1.8)),
])
def test_drag_kernel_applies_the_models_formula_and_mujoco_feels_it(tmp_path, wind, velocity, euler, thrusts):
    """The force the plant's hook writes (world frame, xfrc_applied) against
    drag_force_body, the formula written plainly, at a tilted, moving body in a wind with
    unequal thrusts and a non-default air density (a missing density factor shows);
    then MuJoCo's own accelerometer after mj_forward against (thrust + drag) / m in
    the body frame: the force reaches the rigid body. Tolerances: round-off (1e-12 N),
    MuJoCo's float64 pipeline (1e-9 m/s^2)."""
    world, plant = _empty_world(tmp_path)
    s = DisturbanceSettings(wind=WindSettings(drag=True, air_density_kgpm3=1.1))  # drag in still air
    dw = DisturbedWorld(s, world, plant, altitude_m=5.0, max_steps=10)
    d, m = world.data, world.model
    d.qpos[plant.qpos_adr:plant.qpos_adr + 3] = (5, 5, 5)
    d.qpos[plant.qpos_adr + 3:plant.qpos_adr + 7] = quat_from_euler(*euler)
    d.qvel[plant.qvel_adr:plant.qvel_adr + 3] = velocity
    mujoco.mj_forward(m, d)
    plant.set_controls(np.array(thrusts))
    assert dw.wind is None  # no field: the wind is the one given here
    m.opt.wind[:] = wind
    dw.before_period(m, 0.0)
    rot = d.xmat[plant.body_id].reshape(3, 3)
    c = DragCoefficients.from_model(m, world.vehicle_prefix)
    want = rot @ drag_force_body(c, rot.T @ (np.asarray(velocity) - wind), thrusts, 1.1)
    np.testing.assert_allclose(d.xfrc_applied[plant.body_id, :3], want, atol=1e-12)
    assert np.linalg.norm(want) > 0.3  # a real force
    mujoco.mj_forward(m, d)
    adr = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, world.vehicle_prefix + "imu_accel")]
    accel = d.sensordata[adr:adr + 3]
    specific = (np.array([0, 0, sum(thrusts)]) + rot.T @ want) / m.body_mass[plant.body_id]
    np.testing.assert_allclose(accel, specific, atol=1e-9)


@pytest.mark.parametrize("speed, lo, hi", [(1.0, 0.3, 0.52), (4.0, 1.2, 2.0), (7.0, 2.1, 4.5)])
@pytest.mark.parametrize("heading_deg", [0.0, 45.0])
def test_drag_lies_in_the_measured_band(speed, lo, hi, heading_deg):
    """The level vehicle at hover thrust moving through still air, along an arm and along
    a diagonal (the rotor drag is isotropic in the rotor plane, the body's x and y
    coefficients equal): the literature's band of the issue, linear rotor drag of
    0.3-0.5 N s/m plus a quadratic body drag of at most 0.02 kg/m (Faessler et al. 2018;
    Kai et al. 2017; RotorPy): 1.2-2.0 N at 4 m/s."""
    from quadbug_mj.sim.vehicle import VEHICLE_XML, VehicleParams
    model = mujoco.MjModel.from_xml_path(str(VEHICLE_XML))
    c = DragCoefficients.from_model(model)
    hover = VehicleParams.from_model(model).hover_thrust_n
    a = math.radians(heading_deg)
    f = drag_force_body(c, [speed * math.cos(a), speed * math.sin(a), 0.0], [hover] * 4)
    assert lo <= np.linalg.norm(f) <= hi
    assert c.rotor_drag_nspm([hover] * 4) == pytest.approx(0.397, abs=0.002)   # the model's 0.40 N s/m
    with pytest.raises(dataclasses.FrozenInstanceError):  # read once from the model, then fixed
        c.rotor_drag = 0.0
    np.testing.assert_allclose(f / np.linalg.norm(f), [-math.cos(a), -math.sin(a), 0.0], atol=1e-12)


@pytest.mark.parametrize("mass_error, inertia_error", [(0.2, 0.0), (0.5, 0.0), (0.0, 0.2), (-0.3, 0.4)])
def test_model_errors_leave_the_measured_drag_and_change_the_inertia_box(tmp_path, mass_error, inertia_error):
    """The same moving vehicle with and without a mass or inertia error: the measured
    drag is the same to round-off; MuJoCo's inertia box (rebuilt from mass and inertia)
    is not (the contrast the measured model was made for: +20 % mass, -17 % drag)."""
    def forces(drag_model, faults):
        world, plant = _empty_world(tmp_path / f"{drag_model}{faults.mass_error}{faults.inertia_error}")
        s = DisturbanceSettings(wind=WindSettings(speed_mps=4.0, drag_model=drag_model), vehicle=faults)
        dw = DisturbedWorld(s, world, plant, altitude_m=5.0, max_steps=10)
        d, m = world.data, world.model
        d.qvel[plant.qvel_adr:plant.qvel_adr + 3] = (0.5, -1.0, 0.2)
        mujoco.mj_forward(m, d)
        plant.set_controls(np.full(4, plant.params.hover_thrust_n))
        dw.before_period(m, 0.0)
        mujoco.mj_forward(m, d)
        body = plant.body_id
        if drag_model == "inertia_box":
            return d.qfrc_fluid[plant.qvel_adr:plant.qvel_adr + 3].copy()
        return d.xfrc_applied[body, :3].copy()

    nominal, faulty = VehicleFaults(), VehicleFaults(mass_error=mass_error, inertia_error=inertia_error)
    np.testing.assert_allclose(forces("measured", faulty), forces("measured", nominal), atol=1e-12)
    box0, box1 = forces("inertia_box", nominal), forces("inertia_box", faulty)
    assert abs(np.linalg.norm(box1) / np.linalg.norm(box0) - 1.0) > 0.05


def test_a_vehicle_model_without_drag_coefficients_is_refused_by_name():
    model = mujoco.MjModel.from_xml_string('<mujoco><custom><numeric name="kf" data="3e-5"/>'
                                          '<numeric name="rotor_drag" data="1e-4"/></custom></mujoco>')
    with pytest.raises(ValueError, match="body_drag.*inertia_box"):
        DragCoefficients.from_model(model)
    bad = mujoco.MjModel.from_xml_string('<mujoco><custom><numeric name="kf" data="3e-5"/>'
                                        '<numeric name="rotor_drag" data="1e-4"/>'
                                        '<numeric name="body_drag" data="0.01 -0.01 0.02"/></custom></mujoco>')
    with pytest.raises(ValueError, match="body_drag.*3 finite number"):
        DragCoefficients.from_model(bad)


# -- turbulence ------------------------------------------------------------------------------
@pytest.mark.parametrize("altitude_m", [5.0, 30.0])
@pytest.mark.parametrize("mean_mps", [3.0, 8.0])
def test_turbulence_intensity_follows_the_mean_wind_per_mil_f_8785c(altitude_m, mean_mps):
    """turbulence = "mean_wind": W20 from the log profile W(h) = W20 ln(h/z0)/ln(20 ft/z0),
    z0 = 0.15 ft, then sigma_w = 0.1 W20 and sigma_u = sigma_w / (0.177 + 0.000823 h)^0.4
    (h in ft), computed here by hand; and the sampled field's along-wind standard
    deviation against sigma_u. Sampling error: the u component is an Ornstein-Uhlenbeck
    process of time constant L_u / V; over T = 3000 L_u / V the variance's relative
    standard error is sqrt(2 tau / T) = 2.6 %, so the standard deviation's 1.3 %: 5 %
    is four of them."""
    z0 = 0.15 * FOOT_M
    w20 = mean_mps * math.log(20 * FOOT_M / z0) / math.log(altitude_m / z0)
    h_ft = altitude_m / FOOT_M
    sigma_w = 0.1 * w20
    sigma_u = sigma_w / (0.177 + 0.000823 * h_ft) ** 0.4
    assert w20_from_mean_wind(mean_mps, altitude_m, z0) == pytest.approx(w20, rel=1e-12)
    assert mean_wind_at(w20, altitude_m, z0) == pytest.approx(mean_mps, rel=1e-12)
    s = WindSettings(speed_mps=mean_mps, from_deg=270.0, turbulence="mean_wind", altitude_m=altitude_m)
    field = WindField(s, altitude_m=altitude_m, step_s=0.1, rng=np.random.default_rng(11))
    d = field.effective()
    assert d["w20_mps"] == pytest.approx(w20, rel=1e-12)
    assert d["sigma_w_mps"] == pytest.approx(sigma_w, rel=1e-12)
    assert d["sigma_u_mps"] == pytest.approx(sigma_u, rel=1e-12)
    tau = d["L_u_m"] / field.airspeed_mps
    n = int(3000 * tau / 0.1)
    u = np.array([field.velocity(0.1 * k)[0] for k in range(n)]) - mean_mps   # from 270: along +x
    assert np.std(u) == pytest.approx(sigma_u, rel=0.05)


def test_issue_figure_4mps_at_5m_and_the_standards_named_levels():
    """4 m/s at 5 m: W20 4.17 m/s (8.1 kt), sigma_u 0.81 m/s where "light" (W20 15 kt,
    the standard's meaning, kept) gives 1.50 m/s; an explicit W20 gives the same as
    the level it equals."""
    s = WindField(WindSettings(speed_mps=4.0, turbulence="mean_wind"), altitude_m=5.0, step_s=TS,
                  rng=np.random.default_rng(0)).effective()
    assert s["w20_mps"] / KNOT_MPS == pytest.approx(8.1, abs=0.05)
    assert s["sigma_u_mps"] == pytest.approx(0.81, abs=0.01)
    assert dryden_parameters("light", 5.0)["sigma_u_mps"] == pytest.approx(1.50, abs=0.01)
    explicit = WindField(WindSettings(speed_mps=4.0, w20_mps=30 * KNOT_MPS), altitude_m=5.0, step_s=TS,
                         rng=np.random.default_rng(0)).effective()
    assert explicit["sigma_u_mps"] == pytest.approx(dryden_parameters("moderate", 5.0)["sigma_u_mps"], rel=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    (dict(w20_mps=5.0, turbulence="light"), "both set the intensity"),
    (dict(w20_mps=-1.0), "w20_mps = -1 must be >= 0"),
    (dict(roughness_m=0.0), "roughness_m = 0 must be > 0"),
    (dict(drag_model="box"), "drag_model 'box' is unknown"),
    (dict(turbulence="gentle"), "turbulence 'gentle' is unknown"),
])
def test_bad_wind_settings_are_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        WindSettings(**kwargs)


def test_a_mean_wind_below_the_roughness_is_refused():
    with pytest.raises(ValueError, match="not above the surface roughness"):
        WindField(WindSettings(speed_mps=2.0, turbulence="mean_wind", roughness_m=1.0), altitude_m=0.8,
                  step_s=TS, rng=np.random.default_rng(0))


# -- sensor errors that drift ------------------------------------------------------------------
def test_gauss_markov_fix_error_has_its_variance_and_correlation_time():
    """The fix error of a hovering (still) truth, 20 000 periods: its standard deviation
    and its autocorrelation at lag tau against sigma and exp(-1) (a Gauss-Markov
    process; over T = 400 tau the variance's relative standard error is sqrt(2 tau / T)
    = 7 % on one axis, pooled over three 4 %: 10 % on the sigma, 0.08 on the
    correlation)."""
    tau, sigma = 0.2, 0.02
    fix = PositionFix(PositionFixSettings(markov_sigma_m=sigma, markov_time_s=tau), TS,
                      np.random.default_rng(1), np.random.default_rng(2))
    truth = np.array([1.0, 2.0, 3.0])
    e = np.array([fix.measure(k, truth)[1] for k in range(4000 * 5)]) - truth
    assert np.std(e) == pytest.approx(sigma, rel=0.10)
    lag = int(round(tau / TS))
    rho = np.mean([np.corrcoef(e[:-lag, i], e[lag:, i])[0, 1] for i in range(3)])
    assert rho == pytest.approx(math.exp(-1.0), abs=0.08)
    with pytest.raises(ValueError, match="markov_rng"):
        PositionFix(PositionFixSettings(markov_sigma_m=0.01), TS, np.random.default_rng(1))


def test_late_slow_fixes_carry_the_gauss_markov_error_of_their_own_period():
    """A 10 Hz fix 0.1 s late: each fix arrives 5 periods after the period it measures,
    every 5 periods, and is the truth then plus that period's correlated error (the
    same draws as an on-time fix's, shifted)."""
    settings = dict(markov_sigma_m=0.03, markov_time_s=2.0)
    late = PositionFix(PositionFixSettings(rate_hz=10.0, latency_s=0.1, **settings), TS,
                       np.random.default_rng(5), np.random.default_rng(6))
    now = PositionFix(PositionFixSettings(**settings), TS, np.random.default_rng(5), np.random.default_rng(6))
    truths = [np.array([0.1 * k, -0.05 * k, 5.0]) for k in range(40)]
    on_time = [now.measure(k, t) for k, t in enumerate(truths)]
    got = [(k, late.measure(k, t)) for k, t in enumerate(truths)]
    arrived = [(k, f) for k, f in got if f is not None]
    assert [k for k, _ in arrived] == list(range(5, 40, 5))
    for k, (j, z) in arrived:
        assert j == k - 5 and j % 5 == 0
        np.testing.assert_allclose(z, on_time[j][1], atol=1e-15)


def test_imu_turn_on_bias_and_walk_have_their_sigmas():
    """2000 flights' turn-on biases (per axis N(0, sigma^2)): their standard deviation
    within 6 % (the standard error over 6000 draws is 0.9 %); a walk's variance after
    n periods is walk^2 n Ts (2000 flights, 4.5 % standard error on the variance: 15 %)."""
    s = ImuSettings(accel_bias_mps2=0.05, gyro_bias_radps=0.0035, gyro_bias_walk=0.001)
    zero_a, zero_g = np.zeros(3), np.zeros(3)
    starts, ends = [], []
    for seed in range(2000):
        imu = ImuNoise(s, np.random.default_rng(seed), TS, np.random.default_rng(10_000 + seed))
        starts.append(imu.accel_bias + imu.gyro_bias)
        g0 = np.array(imu.gyro_bias)
        for _ in range(100):
            _, g = imu.apply(zero_a, zero_g)
        ends.append(np.array(g) - g0)
    starts = np.array(starts)
    assert np.std(starts[:, :3]) == pytest.approx(0.05, rel=0.06)
    assert np.std(starts[:, 3:]) == pytest.approx(0.0035, rel=0.06)
    assert np.var(np.array(ends)) == pytest.approx(0.001 ** 2 * 100 * TS, rel=0.15)
    assert ImuSettings(gyro_bias_radps=1e-3).biased and not ImuSettings(gyro_bias_radps=1e-3).exact
    with pytest.raises(ValueError, match="bias_rng"):
        ImuNoise(s, np.random.default_rng(0), TS)


def test_an_unbiased_imu_reads_as_before_biases_were_modelled():
    """White noise only: the readings are MuJoCo's plus the noise, bit for bit, whatever
    the bias generator would have drawn (a seed's noisy flights keep their draws): each
    period its own row of 6 normals (accelerometer x, y, z, gyro x, y, z) of the stream."""
    s = ImuSettings(accel_noise_mps2=0.05, gyro_noise_radps=0.002)
    a = ImuNoise(s, np.random.default_rng(3), TS, np.random.default_rng(4))
    rows = np.random.default_rng(3).standard_normal((500, 6))
    for n in rows[:4]:
        acc, gyr = a.apply(np.array([0.1, 0.2, 9.8]), np.array([0.01, -0.02, 0.03]))
        np.testing.assert_array_equal(acc, [0.1 + 0.05 * n[0], 0.2 + 0.05 * n[1], 9.8 + 0.05 * n[2]])
        np.testing.assert_array_equal(gyr, [0.01 + 0.002 * n[3], -0.02 + 0.002 * n[4], 0.03 + 0.002 * n[5]])


def test_a_fix_is_the_truth_plus_its_walking_bias_plus_its_noise_from_the_draws():
    """The fix of each period rebuilt from the generator's own stream (500 periods of 6
    normals: noise x, y, z, then the walk's x, y, z): truth + bias + sigma n, the bias
    the running sum of walk sqrt(Ts) n, on each axis (non-default sigma and walk)."""
    sigma, walk = 0.03, 0.2
    fix = PositionFix(PositionFixSettings(noise_m=sigma, bias_walk_mps05=walk), TS, np.random.default_rng(9))
    draws = np.random.default_rng(9).standard_normal((500, 6))
    truth = np.array([1.0, -2.0, 5.0])
    bias = np.zeros(3)
    for k in range(30):
        bias += walk * math.sqrt(TS) * draws[k, 3:]
        j, z = fix.measure(k, truth)
        assert j == k
        np.testing.assert_allclose(z, truth + bias + sigma * draws[k, :3], atol=1e-12)


def test_the_gauss_markov_error_and_the_imu_biases_rebuilt_from_their_draws():
    """The fix's Gauss-Markov error from its generator's stream (3 normals for the
    stationary start, then 3 a period: e' = phi e + sigma sqrt(1 - phi^2) n), and the
    IMU's turn-on biases from theirs (6 normals: accelerometer x, y, z, gyro x, y, z,
    times the sigmas), each axis its own draw."""
    sigma, tau = 0.02, 0.5
    fix = PositionFix(PositionFixSettings(markov_sigma_m=sigma, markov_time_s=tau), TS,
                      np.random.default_rng(1), np.random.default_rng(7))
    rng = np.random.default_rng(7)
    e = sigma * rng.standard_normal(3)
    steps = rng.standard_normal((500, 3))
    phi = math.exp(-TS / tau)
    truth = np.array([2.0, 3.0, 5.0])
    for k in range(20):
        e = phi * e + sigma * math.sqrt(1 - phi * phi) * steps[k]
        np.testing.assert_allclose(fix.measure(k, truth)[1], truth + e, atol=1e-15)
    imu = ImuNoise(ImuSettings(accel_bias_mps2=0.05, gyro_bias_radps=0.003), np.random.default_rng(1), TS,
                   np.random.default_rng(8))
    n = np.random.default_rng(8).standard_normal(6)
    acc, gyr = imu.apply(np.array([0.1, -0.2, 9.8]), np.array([0.01, 0.02, -0.03]))
    np.testing.assert_allclose(acc, np.array([0.1, -0.2, 9.8]) + 0.05 * n[:3], atol=1e-15)
    np.testing.assert_allclose(gyr, np.array([0.01, 0.02, -0.03]) + 0.003 * n[3:], atol=1e-15)
    # and their walks: after the 6 turn-on normals, 6 a period (accelerometer x, y, z, gyro x, y, z)
    walking = ImuNoise(ImuSettings(accel_bias_mps2=0.05, accel_bias_walk=0.01, gyro_bias_walk=0.002),
                       np.random.default_rng(1), TS, np.random.default_rng(8))
    ba, bg = 0.05 * n[:3], 0.0 * n[3:]
    walks = np.random.default_rng(8)
    walks.standard_normal(6)
    w = walks.standard_normal((500, 6))
    for k in range(5):
        ba, bg = ba + 0.01 * math.sqrt(TS) * w[k, :3], bg + 0.002 * math.sqrt(TS) * w[k, 3:]
        acc, gyr = walking.apply(np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(acc, ba, atol=1e-15)
        np.testing.assert_allclose(gyr, bg, atol=1e-15)


def test_stuck_sensors_given_as_lists_are_kept_as_pairs():
    """[[sensor, time]] as a TOML file or a caller gives them: stored as (sensor, time)
    pairs; a triple is refused by name."""
    assert InfraredFaults(stuck=[[5, 10.0], (2, 1.5)]).stuck == ((5, 10.0), (2, 1.5))
    with pytest.raises(ValueError, match=r"infrared.stuck entry \[5, 10.0, 1\]"):
        InfraredFaults(stuck=[[5, 10.0, 1]])


def test_a_late_fix_arrives_only_once_its_period_was_measured():
    """A 50 Hz fix 0.1 s (5 periods) late: nothing arrives in periods 0-4 (no period before
    the flight is measured), the first fix in period 5 measures period 0, then one a
    period; a noisy reading pushed to the ring's range or beyond reads nothing in range."""
    fix = PositionFix(PositionFixSettings(latency_s=0.1), TS, np.random.default_rng(2))
    got = [fix.measure(k, np.array([0.1 * k, 0.0, 5.0])) for k in range(9)]
    assert got[:5] == [None] * 5
    assert [g[0] for g in got[5:]] == [0, 1, 2, 3]
    np.testing.assert_allclose(got[5][1], [0.0, 0.0, 5.0], atol=1e-15)
    ring = InfraredFaultModel(InfraredFaults(dropout=1e-12), 2, np.random.default_rng(0))
    out = ring.apply(0.0, np.array([0.4, 0.3999]), 0.4)
    assert out[0] == np.inf and out[1] == 0.3999


@pytest.mark.parametrize("near", ["lost", "minimum"])
def test_a_reading_at_exactly_the_minimum_range_is_kept(near):
    """The minimum range is the nearest reading a ranger gives: a reading of exactly
    min_range_m is that reading, lost or clamped only below it."""
    model = InfraredFaultModel(InfraredFaults(min_range_m=0.04, near_reading=near), 2, np.random.default_rng(0))
    out = model.apply(0.0, np.array([0.04, 0.0399]), 0.4)
    assert out[0] == 0.04
    assert out[1] == (np.inf if near == "lost" else 0.04)


@pytest.mark.parametrize("near, expected", [("lost", np.inf), ("minimum", 0.04)])
def test_a_ranger_nearer_than_its_minimum_is_lost_or_reads_the_minimum(near, expected):
    """Infrared triangulation folds back below its minimum (lost); a time-of-flight ranger
    reads its minimum (VL53L1X). Its noise does not grow with distance (noise_per_m 0):
    the spread at 0.05 m and 0.35 m is the same within sampling error."""
    model = InfraredFaultModel(InfraredFaults(min_range_m=0.04, near_reading=near), 3,
                               np.random.default_rng(0))
    out = model.apply(0.0, np.array([0.02, 0.2, np.inf]), 0.4)
    assert out[0] == expected and out[1] == 0.2 and out[2] == np.inf
    tof = InfraredFaultModel(InfraredFaults(noise_m=0.01, min_range_m=0.04, near_reading="minimum"), 2,
                             np.random.default_rng(1))
    reads = np.array([tof.apply(0.0, np.array([0.05, 0.35]), 0.4) for _ in range(4000)])
    near_sd, far_sd = reads[:, 0].std(), reads[:, 1].std()
    assert near_sd == pytest.approx(0.01, rel=0.08) and far_sd == pytest.approx(0.01, rel=0.08)
    with pytest.raises(ValueError, match="near_reading 'fold' is unknown"):
        InfraredFaults(near_reading="fold")


# -- the error-state filter ---------------------------------------------------------------------
def _inject(x, e):
    y = x.copy()
    y[0:6] += e[0:6]
    y[6:10] = _qmul(x[6:10], _qexp(e[6:9]))
    y[10:19] += e[9:18]
    return y


def _qexp(v):
    n = np.linalg.norm(v)
    if n < 1e-15:
        return np.array([1.0, *(0.5 * np.asarray(v))])
    return np.array([math.cos(n / 2), *(math.sin(n / 2) / n * np.asarray(v))])


def _qmul(a, b):
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def _difference(x1, x0):
    """The error e with x1 = inject(x0, e) (the quaternion's part by its log)."""
    e = np.zeros(18)
    e[0:6] = x1[0:6] - x0[0:6]
    conj = x0[6:10] * [1, -1, -1, -1]
    dq = _qmul(conj, x1[6:10])
    vel = np.zeros(3)
    mujoco.mju_quat2Vel(vel, dq, 1.0)
    e[6:9] = vel
    e[9:18] = x1[10:19] - x0[10:19]
    return e


def _predict_copy(x, p, u, phi=0.98):
    x, p = x.copy(), p.copy()
    scratch = (np.zeros((18, 18)), np.zeros((18, 18)), np.zeros((3, 3)), np.zeros((3, 3)))
    noise = np.zeros(5)
    eskf_module._predict(x, p, u, TS, 9.81, noise, phi, *scratch)
    return x, p, scratch[0]


def _nominal():
    x = np.zeros(19)
    x[0:3] = (1.0, -2.0, 5.0)
    x[3:6] = (0.8, -0.4, 0.1)
    x[6:10] = quat_from_euler(0.3, -0.2, 0.9)
    x[10:13] = (0.01, -0.02, 0.015)
    x[13:16] = (0.05, -0.03, 0.02)
    x[16:19] = (0.01, 0.02, -0.01)
    u = np.r_[(1.5, -0.8, 10.5), (0.9, -1.4, 2.1), (1.1, -1.2, 1.9)]
    return x, u


def test_eskf_transition_is_the_jacobian_of_its_propagation():
    """F (the kernel's scratch after a prediction) against central finite differences of
    the nominal propagation with injected errors, at a tilted, turning (2.4 rad/s),
    accelerating state with biases and a fix error. A step of 1e-6 leaves a truncation
    error of order 1e-12 and round-off of 1e-16 / 1e-6 = 1e-10: agreement to 1e-8."""
    x, u = _nominal()
    p = np.eye(18)
    x0, _, f = _predict_copy(x, p, u)
    fd = np.zeros((18, 18))
    eps = 1e-6
    for j in range(18):
        e = np.zeros(18)
        e[j] = eps
        xp, _, _ = _predict_copy(_inject(x, e), p, u)
        xm, _, _ = _predict_copy(_inject(x, -e), p, u)
        fd[:, j] = (_difference(xp, x0) - _difference(xm, x0)) / (2 * eps)
    np.testing.assert_allclose(f, fd, atol=1e-8)
    assert abs(f[3, 6:9]).max() > 0.05 and abs(f[3, 9:12]).max() > 1e-4  # tilt and gyro-bias couplings


def test_eskf_covariance_prediction_is_f_p_f_plus_q():
    """P' = F P F' + Q with Q of the module doc, the dense product here."""
    x, u = _nominal()
    rng = np.random.default_rng(3)
    a = rng.standard_normal((18, 18)) * 0.01
    p = a @ a.T + 1e-4 * np.eye(18)
    noise = np.array([0.04 ** 2, 0.002 ** 2, 1e-5 ** 2, 1e-4 ** 2, 3e-6])
    x1, p1 = x.copy(), p.copy()
    scratch = (np.zeros((18, 18)), np.zeros((18, 18)), np.zeros((3, 3)), np.zeros((3, 3)))
    eskf_module._predict(x1, p1, u, TS, 9.81, noise, 0.97, *scratch)
    f = scratch[0]
    h = 0.5 * TS * TS
    q = np.zeros((18, 18))
    for i in range(3):
        q[i, i], q[i, 3 + i], q[3 + i, i], q[3 + i, 3 + i] = (noise[0] * h * h, noise[0] * h * TS,
                                                              noise[0] * h * TS, noise[0] * TS * TS)
        q[6 + i, 6 + i] = noise[1] * TS * TS
        q[9 + i, 9 + i] = noise[2] * TS
        q[12 + i, 12 + i] = noise[3] * TS
        q[15 + i, 15 + i] = noise[4]
    np.testing.assert_allclose(p1, f @ p @ f.T + q, atol=1e-15)


def test_eskf_update_is_the_dense_kalman_update_then_the_reset():
    """A fix through the kernel against K = P H' (H P H' + R)^-1, P = (I - K H) P, the
    correction injected and P reset by G = blockdiag(I, I, I - [dtheta/2]x, I, I, I)
    (Sola 2017, eq. 287), all dense here; and the NIS nu' S^-1 nu."""
    x, _ = _nominal()
    rng = np.random.default_rng(8)
    a = rng.standard_normal((18, 18)) * 0.02
    p = a @ a.T + 1e-4 * np.eye(18)
    z = x[0:3] + x[16:19] + np.array([0.03, -0.02, 0.01])
    r = 0.01 ** 2
    hm = np.zeros((3, 18))
    hm[:, 0:3] = np.eye(3)
    hm[:, 15:18] = np.eye(3)
    s = hm @ p @ hm.T + r * np.eye(3)
    k = p @ hm.T @ np.linalg.inv(s)
    nu = z - x[0:3] - x[16:19]
    dx = k @ nu
    p_post = (np.eye(18) - k @ hm) @ p
    g = np.eye(18)
    t = 0.5 * dx[6:9]
    g[6:9, 6:9] = np.eye(3) - np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    want_p = g @ p_post @ g.T
    x1, p1 = x.copy(), p.copy()
    nis = eskf_module._update(x1, p1, z, r, np.zeros((18, 3)), np.zeros((18, 3)), np.zeros((18, 18)))
    assert nis == pytest.approx(nu @ np.linalg.solve(s, nu), rel=1e-10)
    np.testing.assert_allclose(p1, want_p, atol=1e-14)
    np.testing.assert_allclose(_difference(x1, x), dx, atol=1e-12)


def _imu_stream(n, seed=0):
    rng = np.random.default_rng(seed)
    acc = np.array([0.0, 0.0, 9.81]) + 0.2 * rng.standard_normal((n, 3))
    gyr = 0.05 * rng.standard_normal((n, 3))
    return acc, gyr


def test_a_late_fix_is_replayed_as_the_fix_on_time_would_have_been():
    """Filter A gets each 5 Hz fix in its own period, filter B the same fixes 7 periods
    late (it replays them over its stored IMU inputs): when B's fix arrives, B's estimate
    and covariance are A's (the same arithmetic, redone: to 1e-12)."""
    delay = 7
    base = dict(sample_time_s=TS, accel_sigma_mps2=0.05, gyro_sigma_radps=0.002, fix_sigma_m=0.02,
                fix_markov_sigma_m=0.01, fix_markov_time_s=3.0)
    a = ErrorStateKalmanFilter(EskfSettings(**base))
    b = ErrorStateKalmanFilter(EskfSettings(**base, max_delay_steps=delay))
    for f in (a, b):
        f.start([0, 0, 5], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0])
    acc, gyr = _imu_stream(120)
    fixes = {k: np.array([0.001 * k, -0.002 * k, 5.0 + 0.01 * math.sin(k)]) for k in range(10, 120, 10)}
    a_states = {}
    for k in range(1, 120):
        a.step_state(acc[k], gyr[k], (k, fixes[k]) if k in fixes else None)
        a_states[k] = (a.state(), a.P)
        j = k - delay
        b.step_state(acc[k], gyr[k], (j, fixes[j]) if j in fixes else None)
        if j in fixes:
            np.testing.assert_allclose(b.state(), a_states[k][0], atol=1e-12)
            np.testing.assert_allclose(b.P, a_states[k][1], atol=1e-12)
    with pytest.raises(ValueError, match="up to 7 periods old"):
        b.step_state(acc[0], gyr[0], (b.k - delay - 1, fixes[10]))
    with pytest.raises(ValueError, match="arrived at period"):
        b.step_state(acc[0], gyr[0], (b.k + 2, fixes[10]))


def test_eskf_settings_are_validated():
    base = dict(sample_time_s=TS, accel_sigma_mps2=0.05, gyro_sigma_radps=0.002, fix_sigma_m=0.02)
    for key, value, message in (("accel_sigma_mps2", 0.0, "accel_sigma_mps2 must be a number > 0"),
                                ("fix_markov_sigma_m", -0.1, "fix_markov_sigma_m must be a number >= 0"),
                                ("max_delay_steps", 1.5, "max_delay_steps must be a whole number"),
                                ("gyro_bias_walk", math.nan, "gyro_bias_walk must be a number > 0")):
        with pytest.raises(ValueError, match=message):
            EskfSettings(**{**base, key: value})


def _fix_imu():
    return PositionFixSettings(noise_m=0.02), ImuSettings(accel_noise_mps2=0.05, gyro_noise_radps=0.002)


CONDITIONS = {
    "calm": {},
    "4 m/s light turbulence": dict(wind=WindSettings(speed_mps=4.0, from_deg=250.0, turbulence="light")),
    "5 Hz fix 0.1 s late": dict(position_fix=PositionFixSettings(noise_m=0.02, rate_hz=5.0, latency_s=0.1)),
    "Gauss-Markov fix error": dict(position_fix=PositionFixSettings(noise_m=0.005, markov_sigma_m=0.02,
                                                                    markov_time_s=1.0)),
    "0.2 deg/s gyro bias": dict(imu=ImuSettings(accel_noise_mps2=0.05, gyro_noise_radps=0.002,
                                                gyro_bias_radps=math.radians(0.2))),
}


@pytest.mark.parametrize("condition", list(CONDITIONS))
def test_eskf_nees_and_nis_inside_their_chi_square_bounds(condition):
    """12 seeded 20 s flights of paper-2 per condition, on the error-state estimate. NEES of
    (position, velocity) and NIS of the fix (Bar-Shalom, Li and Kirubarajan 2001, 5.4)
    every 2 s (100 periods: the estimate's error decorrelates within about a second, so
    the samples are taken as independent): the mean of N samples of a chi-square(d)
    lies in [chi2(0.025, d N), chi2(0.975, d N)] / N, the two-sided 95 % bounds. The
    seeds are not the ones the filter's floor was set on (301-336, 401-436, 501-536)."""
    fix, imu = _fix_imu()
    nees, nis = [], []
    for seed in range(1, 13):
        kw = {"position_fix": fix, "imu": imu, **CONDITIONS[condition]}
        r = fly_mission("paper-2", MissionSettings(max_time_s=20.0, disturbances=DisturbanceSettings(seed=seed, **kw)))
        assert r.extra["state_source"] == "estimate" and r.contacts == 0
        s = r.extra["disturbance_series"]
        est, cov, ni = s["estimate"], s["covariance_pv"], s["nis"]
        for k in range(100, len(r.times_s), 100):
            v = est[k, PV] - r.states[k, PV]
            nees.append(v @ np.linalg.solve(cov[k], v))
        fixes = np.flatnonzero(ni >= 0)
        every = max(1, 100 // int(np.median(np.diff(fixes))))
        nis.extend(ni[fixes[every::every]])
    n, m = len(nees), len(nis)
    lo, hi = chi2.ppf([0.025, 0.975], 6 * n) / n
    lo2, hi2 = chi2.ppf([0.025, 0.975], 3 * m) / m
    assert n > 90 and m > 90
    assert lo < np.mean(nees) < hi, (np.mean(nees), lo, hi)
    assert lo2 < np.mean(nis) < hi2, (np.mean(nis), lo2, hi2)


def test_a_biased_gyro_keeps_the_attitude_and_its_bias_is_learnt():
    """paper-2 for 40 s with a 0.5 deg/s gyro bias on each axis (a seeded turn-on draw
    scaled to that size): the error-state filter's roll and pitch stay within 1 deg of
    the truth all flight and its x, y bias estimates end within 0.05 deg/s of the true
    bias; the earlier position filter (integrating the gyro) lets roll and pitch drift
    at the bias's rate, past 5 deg (the contrast: a filter without the bias fails
    this test)."""
    def flight(estimator):
        s = DisturbanceSettings(seed=3, estimator=estimator, position_fix=PositionFixSettings(noise_m=0.02),
                                imu=ImuSettings(gyro_bias_radps=math.radians(0.5)))
        mission = prepare_mission("paper-2", MissionSettings(max_time_s=40.0, disturbances=s))
        imu = mission.disturbed.imu_noise
        imu.gyro_bias[:] = [math.copysign(math.radians(0.5), b) for b in imu.gyro_bias]
        r = mission.fly()
        est = r.extra["disturbance_series"]["estimate"]
        err = np.degrees(np.abs(est[:, [PHI, THETA]] - r.states[:, [PHI, THETA]]))
        return r, err, mission, imu

    r, err, mission, imu = flight("eskf")
    assert r.contacts == 0 and err.max() < 1.0
    learnt = mission.disturbed.filter.gyro_bias
    np.testing.assert_allclose(np.degrees(learnt[:2]), np.degrees(imu.gyro_bias[:2]), atol=0.05)
    _, old, _, _ = flight("position")
    assert old.max() > 5.0


@pytest.mark.long
@pytest.mark.parametrize("planner", ["bug2", "online-bug2"])
@pytest.mark.parametrize("map_name", ["paper-1", "paper-2", "paper-3"])
def test_paper_flights_reach_with_biased_imu_and_correlated_fix(map_name, planner):
    """The paper's six flights with a 0.2 deg/s gyro bias, a 0.05 m/s^2 accelerometer bias
    (turn-on sigmas, drawn per axis) and a Gauss-Markov fix error of 2 cm / 1 s, on
    the error-state estimate: reached with no contact and a true final error <= 0.05 m
    (measured 0.017-0.041 m over seeds 1-4; the radius the arrival derives is 0.05 m)."""
    s = DisturbanceSettings(seed=2, position_fix=PositionFixSettings(markov_sigma_m=0.02, markov_time_s=1.0),
                            imu=ImuSettings(gyro_bias_radps=math.radians(0.2), accel_bias_mps2=0.05))
    r = fly_mission(map_name, MissionSettings(planner=planner, disturbances=s))
    assert r.outcome.value == "reached", r.message
    assert r.contacts == 0 and r.extra["final_error_m"] <= 0.05
    assert np.isfinite(r.states).all()


def test_the_arrival_derives_its_band_from_the_fix_errors():
    """1 cm plus two sigmas of the fix's white and Gauss-Markov errors (in quadrature);
    the speed 1 cm/s plus two sigmas of the Gauss-Markov error's mean rate over the
    1 s hold, sigma sqrt(2 (1 - exp(-T / tau))) / T (by hand: 2 cm, 1 s: 0.04496), and
    on the estimate two of sqrt(2) sigma_e / T for the white noise the filter leaves
    (sigma_e held against a Monte Carlo of the filter below)."""
    s = DisturbanceSettings(position_fix=PositionFixSettings(noise_m=0.015, markov_sigma_m=0.02))
    a = arrival_for((0, 0, 5), s, estimated=True)
    assert a.radius_m == pytest.approx(0.01 + 2 * 0.025)
    assert a.speed_mps == pytest.approx(0.01 + 2 * 0.02 * math.sqrt(2 * (1 - math.exp(-1.0)))
                                        + 2 * math.sqrt(2) * hover_error_sigma_m(s, 0.02, 9.81))
    assert arrival_for((0, 0, 5), s, estimated=False).speed_mps == pytest.approx(
        0.01 + 2 * 0.02 * math.sqrt(2 * (1 - math.exp(-1.0))))
    white_fix = DisturbanceSettings(position_fix=PositionFixSettings(noise_m=0.015))
    white = arrival_for((0, 0, 5), white_fix, True)
    assert white.radius_m == pytest.approx(0.04)
    # flown on the estimate: two of sqrt(2) sigma_e / T for the filtered white noise (and its
    # own sample time: 0.05 s fixes at 20 Hz leave a larger sigma_e than 0.02 s at 50 Hz)
    assert white.speed_mps == pytest.approx(0.01 + 2 * math.sqrt(2) * hover_error_sigma_m(white_fix, 0.02, 9.81))
    assert arrival_for((0, 0, 5), white_fix, False).speed_mps == 0.01  # the exact state: no filter error
    slow = arrival_for((0, 0, 5), white_fix, True, sample_time_s=0.05)
    assert slow.speed_mps == pytest.approx(0.01 + 2 * math.sqrt(2) * hover_error_sigma_m(white_fix, 0.05, 9.81))
    assert slow.speed_mps > white.speed_mps
    # turbulence: + 0.08 s sigma_u on the radius, and that over the hold on the speed
    from quadbug_mj.mission.assembly import TURBULENCE_HOLD_ALLOWANCE_S
    windy = DisturbanceSettings(wind=WindSettings(speed_mps=4.0, turbulence="mean_wind"))
    sigma_u = dryden_parameters(w20_from_mean_wind(4.0, 5.0, 0.15 * FOOT_M), 5.0)["sigma_u_mps"]
    a = arrival_for((0, 0, 5), windy, estimated=False)
    assert a.radius_m == pytest.approx(0.01 + TURBULENCE_HOLD_ALLOWANCE_S * sigma_u, rel=1e-12)
    assert a.speed_mps == pytest.approx(0.01 + TURBULENCE_HOLD_ALLOWANCE_S * sigma_u, rel=1e-12)
    assert sigma_u == pytest.approx(0.81, abs=0.01)
    calm_air = arrival_for((0, 0, 5), DisturbanceSettings(wind=WindSettings(speed_mps=4.0)), False)
    assert calm_air.radius_m == 0.01  # a steady wind pushes no hold


@pytest.mark.parametrize("wind_mps, controller", [(3.0, "constrained"), (6.0, "pfc")])
def test_the_turbulence_allowance_covers_a_hovers_push(tmp_path, wind_mps, controller):
    """A 50 s hover (after 20 s to settle) in MIL-F-8785C turbulence from the mean wind,
    on the exact state: the largest error of 1 s windows stays within the allowance
    the arrival adds (TURBULENCE_HOLD_ALLOWANCE_S sigma_u) in at least 95 % of the
    windows (the constant's own definition), and the allowance is not slack: the
    median window's error is above a third of it. 6 m/s with the paper's PFC: the
    constrained controller's 30 deg tilt limit does not hold that wind (the drag and
    two sigmas of turbulence need 33 deg; it is blown downwind)."""
    from quadbug_mj.mission.assembly import TURBULENCE_HOLD_ALLOWANCE_S
    p = tmp_path / "open.xml"
    p.write_text('<mujoco><custom><numeric name="start" data="1 1 5"/><numeric name="goal" data="3 1 5"/>'
                 '<numeric name="sensor_range" data="0.4"/></custom><worldbody>'
                 '<geom type="plane" size="10 10 0.1"/></worldbody></mujoco>')
    windows = []
    for seed in (21, 22):
        s = settings_from_options(seed=seed, wind_mps=wind_mps, turbulence="mean_wind")
        r = fly_mission(str(p), MissionSettings(controller=controller, disturbances=s, max_time_s=70.0,
                                                arrival=(0.5, 0.5, 60.0)))
        err = np.linalg.norm(r.states[1000:, [X, Y, Z]] - [3.0, 1.0, 5.0], axis=1)
        windows += [err[i:i + 50].max() for i in range(0, len(err) - 50, 25)]
        sigma_u = r.extra["disturbances"]["wind"]["derived"]["sigma_u_mps"]
    allowance = TURBULENCE_HOLD_ALLOWANCE_S * sigma_u
    assert np.percentile(windows, 95) <= allowance
    assert np.median(windows) > allowance / 3


def test_the_imu_is_read_at_the_end_of_the_period(tmp_path):
    """The error-state filter's accelerometer at the end of a period against the specific
    force of the state then, computed from MuJoCo's own forward pass on a copy; the
    rangefinders' readings are left as the period's last step gave them (bit for bit)."""
    s = DisturbanceSettings(seed=1, wind=WindSettings(speed_mps=5.0), position_fix=PositionFixSettings(noise_m=0.02))
    mission = prepare_mission("paper-2", MissionSettings(max_time_s=1.0, disturbances=s))
    dw, plant = mission.disturbed, mission.plant
    source = dw.state_source
    source.begin(plant)
    source.state(plant, None)  # period 0
    thrusts = np.array([1.7, 1.5, 1.4, 1.8])
    plant.step_period(thrusts)
    d, m = plant.data, plant.model
    cones = mission.world.cone_rangefinder_adr
    rays = d.sensordata[cones].copy()
    copy = mujoco.MjData(m)
    copy.qpos[:], copy.qvel[:], copy.ctrl[:] = d.qpos, d.qvel, d.ctrl
    copy.xfrc_applied[:] = d.xfrc_applied
    copy.time = d.time
    mujoco.mj_forward(m, copy)
    want = copy.sensordata[dw._accel_adr:dw._accel_adr + 3].copy()
    before = d.sensordata[dw._accel_adr:dw._accel_adr + 3].copy()
    source.state(plant, 0.0)
    np.testing.assert_allclose(d.sensordata[dw._accel_adr:dw._accel_adr + 3], want, atol=1e-12)
    assert np.abs(before - want).max() > 1e-3  # the reading at the last step's start differs
    np.testing.assert_array_equal(d.sensordata[cones], rays)


# -- the named worlds ----------------------------------------------------------------------------
def test_every_named_world_is_a_documented_file_that_loads():
    for name in WORLDS:
        path = world_file(name)
        assert path == WORLDS_DIR / f"{name}.toml" and path.is_file()
        s = load_disturbances(path)
        text = path.read_text()
        assert text.lstrip().startswith("#")  # documented
        assert s.calm == (name == "calm")
    d = load_disturbances(world_file("degraded"))
    assert d.infrared.near_reading == "minimum" and d.position_fix.rate_hz == 5.0
    assert d.imu.gyro_bias_radps > 0 and d.position_fix.markov_sigma_m > 0
    assert load_disturbances(world_file("gusty")).wind.gusts


def test_world_options_build_the_files_settings_with_the_options_on_top():
    s = settings_from_options(world="breezy", seed=9, wind_mps=5.0)
    base = load_disturbances(world_file("breezy"))
    assert s == dataclasses.replace(base, seed=9, wind=dataclasses.replace(base.wind, speed_mps=5.0))
    with pytest.raises(ValueError, match="world 'windy' is unknown: choose one of calm, breezy"):
        settings_from_options(world="windy")
    with pytest.raises(ValueError, match="both give the whole world"):
        settings_from_options(world="calm", disturbances_file="scenarios/disturbances.toml")


def test_the_calm_world_flies_the_paper_flight_bit_for_bit():
    plain = fly_mission("paper-2", MissionSettings(max_time_s=3.0))
    calm = fly_mission("paper-2", MissionSettings(max_time_s=3.0, disturbances=settings_from_options(world="calm")))
    np.testing.assert_array_equal(calm.states, plain.states)
    np.testing.assert_array_equal(calm.inputs, plain.inputs)


def test_fly_with_a_named_world_records_it_and_bad_worlds_exit_2(tmp_path, capsys):
    out = tmp_path / "deg"
    code = main(["fly", "paper-2", "--world", "degraded", "--seconds", "3", "--no-video", "-q",
                 "--out", str(out)])
    assert code in (0, 1)
    d = load_result(out)
    w = d["disturbances"]
    assert w["infrared"]["near_reading"] == "minimum" and w["estimator"]["kind"] == "eskf"
    assert w["position_fix"]["effective_rate_hz"] == 5.0 and w["position_fix"]["effective_latency_s"] == 0.1
    assert d["disturbance_series"]["covariance_pv"].shape[1:] == (6, 6)
    for args, message in ((["--world", "stormy"], "--world"), (["--world", "calm", "--disturbances",
                                                                "scenarios/disturbances.toml"], "give one")):
        bad = tmp_path / "bad"
        assert main(["fly", "paper-2", *args, "--no-video", "-q", "--out", str(bad)]) == 2
        assert message in capsys.readouterr().err and not bad.exists()


def test_a_campaign_sweeps_the_named_worlds_as_one_axis():
    """The campaign axis `world` takes exactly the named worlds (its choices are written
    out so the grid imports no MuJoCo) and builds each row's world from its file with
    the row's seed, as `quadbug fly --world NAME --seed N` does; "calm" is the plain
    flight's settings."""
    from quadbug_mj.campaigns import AXES, campaign_from_options
    from quadbug_mj.campaigns.grid import mission_settings_of
    assert AXES["world"].choices == WORLDS
    campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="4", axes={"world": ["degraded", "calm"]})
    with pytest.raises(ValueError, match="world must be one of calm, breezy, gusty, degraded"):
        campaign_from_options(maps=["paper-2"], planners=["bug2"], seeds="0", axes={"world": ["stormy"]})
    row = mission_settings_of("bug2", (("world", "degraded"),), 4)
    assert row.disturbances == settings_from_options(world="degraded", seed=4)
    assert row.disturbances.seed == 4 and row.disturbances.imu.gyro_bias_radps > 0
    calm = mission_settings_of("bug2", (("world", "calm"),), 4)
    assert calm.disturbances.calm


@pytest.mark.parametrize("make, refused", [
    (lambda: WindSettings(w20_mps=40.0), None), (lambda: WindSettings(w20_mps=39.5), None),
    (lambda: WindSettings(w20_mps=40.5), r"wind\.w20_mps = 40\.5"),
    (lambda: VehicleFaults(mass_error=1.0), None),
    (lambda: VehicleFaults(mass_error=1.5), r"vehicle\.mass_error = 1\.5 must be <= 1"),
    (lambda: VehicleFaults(mass_error=-0.5), None),
    (lambda: VehicleFaults(mass_error=-0.6), r"vehicle\.mass_error = -0\.6 must be >= -0\.5"),
    (lambda: WindSettings(roughness_m=2.0), None),
    (lambda: WindSettings(roughness_m=2.5), r"wind\.roughness_m = 2\.5 must be <= 2"),
    (lambda: WindSettings(altitude_m=0.1), None),
    (lambda: WindSettings(altitude_m=0.0), r"wind\.altitude_m = 0 must be > 0"),
    (lambda: VehicleFaults(motor_time_constant_s=0.5), None),
    (lambda: VehicleFaults(motor_time_constant_s=0.6), r"vehicle\.motor_time_constant_s = 0\.6 must be <= 0\.5"),
    (lambda: InfraredFaults(stuck=((0, 1.0), (31, 2.0))), None),
    (lambda: InfraredFaults(stuck=((32, 1.0),)), r"infrared\.stuck entry \(32, 1\.0\)"),
    (lambda: InfraredFaults(stuck=((True, 1.0),)), r"infrared\.stuck entry \(True, 1\.0\)"),
])
def test_settings_bounds_are_inclusive_at_their_ends(make, refused):
    """The documented ranges (W20 0-40 m/s, z0 up to 2 m, a Dryden altitude above 0, a
    mass error -0.5 to 1, a motor lag up to 0.5 s, stuck sensors 0-31 by whole number),
    their ends accepted, just beyond them refused by name."""
    if refused is None:
        make()
    else:
        with pytest.raises(ValueError, match=refused):
            make()


def test_a_rotor_fault_before_the_flight_is_refused():
    from quadbug_mj.disturbances import RotorFault
    assert RotorFault(2, 0.8, 0.0).time_s == 0.0
    with pytest.raises(ValueError, match=r"rotor fault.time_s = -0.5 must be >= 0"):
        RotorFault(2, 0.8, -0.5)


def test_a_gust_blows_only_within_its_window():
    """A 1-cosine gust from t = 2 s for 4 s, across a steady wind: the field's cross
    component is zero before it starts and after it ends, and (V/2)(1 - cos 2 pi s)
    inside (CS-25.341's shape), sampled every 0.25 s."""
    from quadbug_mj.disturbances import Gust
    g = Gust(start_s=2.0, duration_s=4.0, speed_mps=3.0, from_deg=180.0)   # from the south: +y
    field = WindField(WindSettings(speed_mps=1.0, from_deg=270.0, gusts=(g,)), altitude_m=5.0, step_s=0.25,
                      rng=np.random.default_rng(0))
    t = 0.25 * np.arange(40)
    v = np.array([field.velocity(x) for x in t])
    s = (t - 2.0) / 4.0
    want = np.where((s >= 0) & (s <= 1), 1.5 * (1 - np.cos(2 * np.pi * s)), 0.0)
    np.testing.assert_allclose(v[:, 1], want, atol=1e-12)
    # (the mean wind from 270 deg has a cross component of 1.8e-16 m/s: cos 270 deg in floating point)
    assert np.abs(v[t < 2.0, 1]).max() < 1e-12 and np.abs(v[t > 6.0, 1]).max() < 1e-12
    assert v[:, 1].max() == pytest.approx(3.0)


@pytest.mark.parametrize("estimator, noise_m, rate_hz", [("eskf", 0.2, 50.0), ("eskf", 0.07, 5.0),
                                                       ("position", 0.12, 10.0)])
def test_the_hover_error_sigma_bounds_a_monte_carlo_of_the_filter_at_rest(estimator, noise_m, rate_hz):
    """hover_error_sigma_m against the filter itself fed seeded white fixes at rest for
    240 s: the error's spread is at most sigma_e (the filter's P is its own claim, a
    little above what exact IMU readings leave) and not far below it (>= 0.6 sigma_e:
    the floors' slack), and the truth's mean rate over the 1 s hold (here the error's
    change / 1 s, per axis) spreads at most sqrt(2) sigma_e, the arrival tolerance's
    premise. Tolerances: 6 % for a spread measured on about 240 independent seconds
    (1 / sqrt(2 x 240) is 4.6 %)."""
    from quadbug_mj.disturbances import eskf_filter, position_filter

    ts, g = 0.02, 9.81
    s = DisturbanceSettings(estimator=estimator, position_fix=PositionFixSettings(noise_m=noise_m, rate_hz=rate_hz))
    sigma_e = hover_error_sigma_m(s, ts, g)
    f = (eskf_filter if estimator == "eskf" else position_filter)(s, ts, g)
    f.start([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], np.zeros(3))
    rng = np.random.default_rng(2712)
    every = int(round(1.0 / (rate_hz * ts)))
    n, skip, hold = 12500, 500, int(round(1.0 / ts))
    err = np.empty((n, 2))
    for k in range(1, n + 1):
        fix = (k, np.array([0.0, 0.0, 5.0]) + noise_m * rng.standard_normal(3)) if k % every == 0 else None
        f.step_state(np.array([0.0, 0.0, g]), np.zeros(3), fix)
        err[k - 1] = f.position[:2]
    err = err[skip:]
    spread = err.std(axis=0)
    rate = (err[hold:] - err[:-hold]) / (hold * ts)
    assert (spread <= 1.06 * sigma_e).all() and (spread >= 0.6 * sigma_e).all(), (spread, sigma_e)
    assert (rate.std(axis=0) <= 1.06 * math.sqrt(2) * sigma_e).all(), (rate.std(axis=0), sigma_e)
    assert sigma_e > noise_m / 20  # a real filter error, not a value that hides the term


def test_a_noisy_fix_at_the_goal_is_reached_not_missed():
    """paper-2 flown on the estimate of a 0.2 m fix (seed 10): the vehicle sits within a few
    cm of the goal, far inside the 0.41 m radius, but its mean rate over a 1 s hold follows
    the filter's error (about 2.5 cm/s in 3-D); with the speed tolerance of 1 cm/s alone no
    hold was ever slow enough and the flight ended MISSED at 24.8 s. Reached, on the
    truth, within the derived tolerance."""
    ms = MissionSettings(disturbances=DisturbanceSettings(seed=10, position_fix=PositionFixSettings(noise_m=0.2)))
    r = fly_mission("paper-2", ms)
    assert r.outcome is Outcome.REACHED, r.message
    assert r.extra["state_source"] == "estimate" and r.contacts == 0
    goal = np.array([9.0, 9.0, 5.0])
    assert np.linalg.norm(r.states[-1, [X, Y, Z]] - goal) <= 0.01 + 2 * 0.2
    assert r.extra["final_error_m"] <= 0.01 + 2 * 0.2
