"""Flights in a disturbed world (issue 9): hovering in a steady wind, the calm world
bit for bit, the estimator's consistency, seeded determinism, the paper's six
flights in wind with faulty sensors, a rotor fault, and the command line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import fsolve
from scipy.stats import chi2

from quadbug_mj.mission import references
from quadbug_mj.cli import main
from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController
from quadbug_mj.disturbances import (DisturbanceSettings, DisturbedWorld, ImuSettings, InfraredFaults,
                                     PositionFixSettings, RotorFault, VehicleFaults, WindSettings)
from quadbug_mj.disturbances.drag import DragCoefficients, drag_force_body
from quadbug_mj.disturbances.wind import WindField, inertia_box_drag, wind_vector
from quadbug_mj.sim.dynamics import DX, DY, DZ, PHI, PSI, THETA, X, Y, Z, QuadrotorModel, quat_from_euler
from quadbug_mj.mission.flight import FlightSettings, Outcome, fly
from quadbug_mj.maps.loading import load_map
from quadbug_mj.mission.assembly import MissionSettings, fly_mission, prepare_mission
from quadbug_mj.outputs.files import load_result
from quadbug_mj.sim.plant import Plant
from quadbug_mj.sim.world import build_world

PAPER = ("paper-1", "paper-2", "paper-3")
PLANNERS = ("bug2", "online-bug2")


def issue_set(seed: int, **vehicle) -> DisturbanceSettings:
    """The issue's world: 4 m/s wind, light turbulence, 1 cm infrared noise with 2 %
    dropouts, a 2 cm position fix (flown on the Kalman estimate)."""
    return DisturbanceSettings(
        seed=seed, wind=WindSettings(speed_mps=4.0, from_deg=250.0, turbulence="light"),
        infrared=InfraredFaults(noise_m=0.01, dropout=0.02),
        position_fix=PositionFixSettings(noise_m=0.02), vehicle=VehicleFaults(**vehicle))


def check_invariants(r, final_error_max_m: float | None = None) -> None:
    """What every disturbed flight must show, scored on MuJoCo's true state; the final
    error within ``final_error_max_m`` (None: the arrival's derived radius)."""
    assert r.outcome is Outcome.REACHED, r.message
    assert r.contacts == 0
    assert r.min_clearance_m is not None and r.min_clearance_m > 0.0
    bound = r.extra["arrival"]["radius_m"] if final_error_max_m is None else final_error_max_m
    assert r.extra["final_error_m"] <= bound
    assert r.max_tilt_deg < 60.0
    assert np.isfinite(r.states).all()
    est = r.extra["estimation_error_m"]
    # the estimate stays within a few of its own sigmas (5 mm at a 2 cm fix): 5 cm at worst
    assert r.extra["state_source"] == "estimate" and 0 < est["median"] < 0.02 and est["max"] < 0.05


# -- hovering in a steady wind -----------------------------------------------------------
def _empty_world(tmp_path: Path):
    """An empty map (a ground plane) compiled with the vehicle at (5, 5, 5), and its plant."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    p = tmp_path / "empty.xml"
    p.write_text('<mujoco><custom><numeric name="start" data="5 5 5"/><numeric name="goal" data="6 5 5"/>'
                 '<numeric name="sensor_range" data="0.4"/></custom><worldbody>'
                 '<geom type="plane" size="20 20 0.1"/></worldbody></mujoco>')
    world = build_world(load_map(p))
    plant = Plant(world.model, world.data, prefix=world.vehicle_prefix, contact_probe=world.contacts,
                  probe_distance_m=world.clearance_probe_m)
    return world, plant


@pytest.mark.parametrize("drag_model, dev_max_m, dev_late_m, tilt_min_deg", [
    ("inertia_box", 0.03, 0.01, 3.0),   # measured 18 mm, 5.5 mm; tilt 3.3 deg
    ("measured", 0.10, 0.04, 14.0),     # measured 79 mm, 29 mm; tilt 15.2 deg
])
def test_hover_in_a_steady_4mps_wind_holds_position_tilted_by_the_drag(tmp_path, drag_model, dev_max_m,
                                                                       dev_late_m, tilt_min_deg):
    """A 4 m/s wind from 240 deg starts at t = 0 on a vehicle hovering at (5, 5, 5).

    Bounds (the figures measured in the parameters, with a margin of about a third):
    the PFC holds the vehicle near its place throughout and after 10 s (its Delta-u
    form removes most of the offset; with the measured drag, 1.75 N, a 3 cm offset is
    left: the linear model holds no disturbance state). The attitude in the last 5 s
    against the equilibrium the drag predicts: T R e_z + R f(R' w) = m g e_z with the
    model's drag f (MuJoCo's inertia box, or :func:`drag_force_body` at the
    thrust T / 4 a rotor), solved with fsolve, to 0.02 deg (a residual acceleration
    of 3 mm/s^2 would tilt it by that; the vehicle is creeping at under 1 mm/s).
    """
    world, plant = _empty_world(tmp_path)
    ctl = PredictiveFunctionalController(QuadrotorModel(plant.params), PfcSettings())
    settings = DisturbanceSettings(wind=WindSettings(speed_mps=4.0, from_deg=240.0, drag_model=drag_model))
    dw = DisturbedWorld(settings, world, plant, altitude_m=5.0, max_steps=1000)
    assert dw.state_source is None and plant.disturbance is dw
    r = fly(plant, ctl, references.hold((5.0, 5.0, 5.0)), FlightSettings(max_time_s=15.0))
    dev = np.linalg.norm(r.positions - [5.0, 5.0, 5.0], axis=1)
    assert dev.max() < dev_max_m and dev[r.times_s >= 10.0].max() < dev_late_m
    p = plant.params
    w = wind_vector(4.0, 240.0)
    rho, mu = settings.wind.air_density_kgpm3, settings.wind.air_viscosity_pas
    coefficients = DragCoefficients.from_model(world.model, world.vehicle_prefix)
    last = r.times_s >= 10.0
    psi = r.states[last, PSI].mean()  # the yaw the vehicle holds (0.1 deg): at a 15 deg tilt it moves
    #                                   the roll and pitch of the equilibrium by 0.02 deg

    def balance(u):
        phi, theta, thrust = u
        q = quat_from_euler(phi, theta, psi)
        wq, xq, yq, zq = q
        rot = np.array([[1 - 2 * (yq * yq + zq * zq), 2 * (xq * yq - wq * zq), 2 * (xq * zq + wq * yq)],
                        [2 * (xq * yq + wq * zq), 1 - 2 * (xq * xq + zq * zq), 2 * (yq * zq - wq * xq)],
                        [2 * (xq * zq - wq * yq), 2 * (yq * zq + wq * xq), 1 - 2 * (xq * xq + yq * yq)]])
        if drag_model == "inertia_box":
            drag = rot @ inertia_box_drag(rot.T @ w, p.mass_kg, p.inertia_kgm2, rho, mu)
        else:
            drag = rot @ drag_force_body(coefficients, rot.T @ -w, np.full(4, thrust / 4), rho)
        return thrust * rot[:, 2] + drag - [0, 0, p.mass_kg * p.gravity_mps2]

    phi, theta, _ = fsolve(balance, [0.0, 0.0, p.mass_kg * p.gravity_mps2], xtol=1e-13)
    assert math.degrees(abs(r.states[last, PHI].mean() - phi)) < 0.02
    assert math.degrees(abs(r.states[last, THETA].mean() - theta)) < 0.02
    assert math.degrees(math.hypot(phi, theta)) > tilt_min_deg  # a real tilt into the wind


def test_model_errors_and_motor_lag_are_in_the_plant_not_the_controller(tmp_path):
    """A plant 20 % heavier with 10 % less inertia and 30 ms motors: the controller keeps
    Table 1's model, and its integral action settles the hover at the plant's weight:
    the mean total thrust of the last 4 s is 1.2 m g to 0.5 % (the position creeping
    back at under 1 mm/s needs no force worth that), the position back within 1 cm."""
    world, plant = _empty_world(tmp_path)
    p = plant.params
    ctl = PredictiveFunctionalController(QuadrotorModel(p), PfcSettings())
    faults = VehicleFaults(mass_error=0.2, inertia_error=-0.1, motor_time_constant_s=0.03)
    DisturbedWorld(DisturbanceSettings(vehicle=faults), world, plant, altitude_m=5.0, max_steps=1000)
    assert world.model.body_mass[plant.body_id] == pytest.approx(1.2 * p.mass_kg)
    np.testing.assert_allclose(world.model.body_inertia[plant.body_id], 0.9 * np.array(p.inertia_kgm2))
    assert ctl.model.mass == p.mass_kg
    r = fly(plant, ctl, references.hold((5.0, 5.0, 5.0)), FlightSettings(max_time_s=12.0))
    last = r.times_s >= 8.0
    assert r.thrusts_n[last].sum(axis=1).mean() == pytest.approx(1.2 * p.mass_kg * p.gravity_mps2, rel=0.005)
    assert np.linalg.norm(r.positions[last] - [5.0, 5.0, 5.0], axis=1).max() < 0.01
    assert np.linalg.norm(r.positions - [5.0, 5.0, 5.0], axis=1).max() < 0.5  # it sank, and came back


# -- the calm world, bit for bit ---------------------------------------------------------
def test_calm_settings_and_an_inert_layer_fly_the_plain_flight_bit_for_bit():
    """No settings, the calm settings with another seed, and an active disturbance
    layer that changes nothing (a rotor keeping all its thrust, flown physics step by
    physics step) give the same flight to the last bit."""
    def run(d):
        m = prepare_mission("paper-2", MissionSettings(max_time_s=6.0, disturbances=d))
        return m, m.fly()

    m0, plain = run(None)
    m1, calm = run(DisturbanceSettings(seed=99))
    m2, inert = run(DisturbanceSettings(vehicle=VehicleFaults(rotor_faults=(RotorFault(2, 1.0, 0.0),))))
    assert m0.disturbed is None and m1.disturbed is None and m2.disturbed is not None
    assert m2.plant.disturbance is m2.disturbed and m2.disturbed.per_substep
    for r in (calm, inert):
        np.testing.assert_array_equal(r.states, plain.states)
        np.testing.assert_array_equal(r.inputs, plain.inputs)
        np.testing.assert_array_equal(r.final_state, plain.final_state)
    assert len(plain.times_s) == 300  # the whole 6 s was flown
    assert plain.extra["seed"] == 0 and calm.extra["seed"] == 99
    assert plain.extra["estimation_error_m"] == {"median": 0.0, "max": 0.0}


# -- the estimator -------------------------------------------------------------------------
def test_position_filter_error_is_consistent_with_its_covariance():
    """The earlier filter (``estimator = "position"``, kept to compare; the error-state
    filter's consistency is tests/test_faithful_world.py's).
    NEES (Bar-Shalom et al. 2001, sec. 5.4) of position and velocity on 4 seeded 20 s
    flights of scenario 2 with the IMU (0.05 m/s^2, 0.002 rad/s noise) and a 2 cm fix.
    Samples 1 s apart (the filter's time constant is ~0.4 s: taken as independent),
    6 degrees of freedom each: the sum over the N samples is chi-square(6 N); the mean
    must lie in its two-sided 99 % interval."""
    nees = []
    for seed in (1, 2, 3, 4):
        ds = DisturbanceSettings(seed=seed, estimator="position", position_fix=PositionFixSettings(noise_m=0.02),
                                 imu=ImuSettings(accel_noise_mps2=0.05, gyro_noise_radps=0.002))
        r = fly_mission("paper-2", MissionSettings(max_time_s=20.0, disturbances=ds))
        assert r.extra["state_source"] == "estimate"
        s = r.extra["disturbance_series"]
        est, cov = s["estimate"], s["covariance_pv"]
        assert cov.shape == (len(r.times_s), 6, 6)
        for k in range(50, len(r.times_s), 50):
            cols = [X, Y, Z, DX, DY, DZ]
            v = est[k, cols] - r.states[k, cols]
            nees.append(v @ np.linalg.solve(cov[k], v))
    n = len(nees)
    lo, hi = chi2.ppf([0.005, 0.995], 6 * n) / n
    assert lo < np.mean(nees) < hi, (np.mean(nees), lo, hi, n)


# -- seeds ------------------------------------------------------------------------------------
WALL = {"wall_time_s", "realtime_factor", "controller_ms", "wall_time_with_outputs_s",
        "realtime_factor_with_outputs", "outputs"}


def _result_json(tmp_path, name, *args):
    out = tmp_path / name
    code = main(["fly", "paper-2", "--no-video", "-q", "--seconds", "4", "--out", str(out), *args])
    assert code in (0, 1)
    d = load_result(out)  # the summary and series.npz
    for k in WALL | {"series_file"}:  # (its checksum covers the controller's wall times)
        d.pop(k, None)
    d["series"].pop("controller_time_s")
    return d


def _same(a, b) -> bool:
    """Equal, arrays bit for bit (same dtype and shape)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype
                and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))  # (NaN: a period without a fix)
    return a == b


def test_same_seed_same_result_json_another_seed_another(tmp_path):
    args = ["--wind", "4", "--turbulence", "light", "--ir-noise", "0.01", "--ir-dropout", "0.02",
            "--gps-noise", "0.02", "--rotor-fault", "3", "0.8", "3"]
    a = _result_json(tmp_path, "a", *args, "--seed", "7")
    b = _result_json(tmp_path, "b", *args, "--seed", "7")
    c = _result_json(tmp_path, "c", *args, "--seed", "8")
    assert _same(a, b)
    assert not np.array_equal(a["series"]["state"], c["series"]["state"])
    assert a["seed"] == 7 and c["seed"] == 8
    d = a["disturbances"]
    assert d["wind"]["speed_mps"] == 4.0 and d["wind"]["turbulence"] == "light" and d["wind"]["drag_on"]
    assert d["wind"]["derived"]["sigma_u_mps"] == pytest.approx(1.5, abs=0.01)
    assert d["infrared"] == {"noise_m": 0.01, "noise_per_m": 0.0, "dropout": 0.02, "min_range_m": 0.0,
                             "near_reading": "lost", "stuck": []}
    assert d["position_fix"]["noise_m"] == 0.02 and d["estimated"]
    assert d["vehicle"]["rotor_faults"] == [{"rotor": 3, "fraction": 0.8, "time_s": 3.0}]
    assert a["state_source"] == "estimate" and a["estimation_error_m"]["max"] > 0
    # the recorded wind is the field of the seed's first generator (turbulence), period by period
    wind = a["disturbance_series"]["wind_mps"]
    assert len(wind) == len(a["series"]["time_s"])
    rng = np.random.default_rng(np.random.SeedSequence(7).spawn(4)[0])
    field = WindField(WindSettings(speed_mps=4.0, turbulence="light"), altitude_m=5.0, step_s=0.02, rng=rng)
    np.testing.assert_allclose(wind, [field.velocity(0.02 * k) for k in range(len(wind))], rtol=1e-12)


# -- the paper's six flights in the issue's world ------------------------------------------
@pytest.fixture(scope="module")
def disturbed_paper_flights():
    return {(m, p, s): fly_mission(m, MissionSettings(planner=p, disturbances=issue_set(s)))
            for s in (1, 2) for m in PAPER for p in PLANNERS}


@pytest.mark.long
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("map_name", PAPER)
@pytest.mark.parametrize("planner", PLANNERS)
def test_paper_flights_in_wind_with_faulty_sensors_reach_the_goal(disturbed_paper_flights, map_name,
                                                                  planner, seed):
    """Arrival is judged on the truth: the final error within the derived radius (5 cm for
    the 2 cm fix, plus 12 cm for light turbulence's sigma_u of 1.5 m/s with the measured
    drag; measured 0.019-0.094 m), and the contacts are the truth's."""
    r = disturbed_paper_flights[(map_name, planner, seed)]
    assert r.extra["arrival"]["radius_m"] == pytest.approx(0.01 + 0.04 + 0.08 * 1.50, abs=0.002)
    check_invariants(r)


@pytest.mark.long
@pytest.mark.parametrize("planner", PLANNERS)
def test_a_rotor_at_70_percent_from_mid_flight_is_survived(planner):
    calm = fly_mission("paper-2", MissionSettings(planner=planner, disturbances=issue_set(3)))
    mid = 0.5 * calm.sim_time_s
    r = fly_mission("paper-2", MissionSettings(
        planner=planner, disturbances=issue_set(3, rotor_faults=(RotorFault(1, 0.7, mid),))))
    check_invariants(r, 0.05)
    after = r.times_s >= mid + 1.0
    # the controller, unaware of the fault, commands rotor 1 above rotors 3 to hold pitch:
    # its delivered thrust (0.7 x command) matches rotor 3's on average
    assert (0.7 * r.thrusts_n[after, 0]).mean() == pytest.approx(r.thrusts_n[after, 2].mean(), rel=0.05)


# -- the command line --------------------------------------------------------------------------
@pytest.mark.parametrize("args, message", [
    (["--ir-noise", "-0.01"], "--ir-noise -0.01"),
    (["--ir-dropout", "1.5"], "probability lies in [0, 1]"),
    (["--gps-noise", "-1"], "--gps-noise -1"),
    (["--rotor-fault", "5", "0.7", "3"], "the rotors are 1-4"),
    (["--rotor-fault", "1", "0.3", "3"], "too little to hover"),
    (["--rotor-fault", "one", "0.7", "3"], "ROTOR (1-4) FRACTION (0-1) TIME (s)"),
    (["--wind", "-2"], "--wind -2"),
    (["--seed", "-1"], "seed"),
    (["--disturbances", "nope.toml"], "cannot be read"),
])
def test_bad_disturbance_options_exit_2_and_write_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["fly", "paper-2", "--no-video", "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_unknown_turbulence_level_is_a_usage_error(tmp_path, capsys):
    assert main(["fly", "paper-2", "--no-video", "--out", str(tmp_path / "o"), "--turbulence", "gale"]) == 2
    assert "invalid choice: 'gale'" in capsys.readouterr().err


def test_help_lists_every_disturbance_option(capsys):
    assert main(["fly", "--help"]) == 0
    text = capsys.readouterr().out
    for opt in ("--seed", "--wind ", "--wind-dir", "--turbulence", "--ir-noise", "--ir-dropout",
                "--gps-noise", "--rotor-fault", "--disturbances"):
        assert opt in text
