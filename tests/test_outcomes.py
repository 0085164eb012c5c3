"""How a flight ends (flight.py): arrival, the source's verdict, contacts, the
time limit, divergence, and the record's summary figures.

The flight loop is driven here by a scripted plant and controller (the
interfaces fly() uses), so the step at which each rule must fire is known in
advance and exact: arrival after ``ceil(hold_s / Ts)`` settled periods
*after* the first settled one, a verdict at the step the source gives it, a
touch ending the flight at once, or not with ``stop_on_contact=False``. The
real MuJoCo closed loop is tested in tests/test_flight.py.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from quadbug_mj.sim.dynamics import DX, DY, DZ, PHI, PSI, THETA, X, Y, Z
from quadbug_mj.mission.flight import Arrival, FlightResult, FlightSettings, Outcome, fly
from quadbug_mj.sim.plant import PlantDiverged

TS = 0.02
GOAL = (3.0, -2.0, 5.0)


class ScriptedPlant:
    """A plant whose state at period k is ``path(k)`` (12-state rows)."""

    control_period_s = TS

    def __init__(self, path, touch_at=None, diverge_at=None):
        self.path = path
        self.k = 0
        self.touch_at = touch_at
        self.diverge_at = diverge_at
        self.touched = False
        self.contact_count = 0
        self.min_clearance_m = 0.25
        self.steps: list[np.ndarray] = []
        self.began = 0
        self.psi_prev: list = []  # what fly() passed to state(): yaw unwrapping

        class Data:
            ctrl = np.full(4, 6.38 / 4)
            time = 0.0
        self.data = Data()
        self.actuator_ids = np.arange(4)

    def begin_flight(self):
        self.began += 1
        self.k = 0

    def state(self, psi_prev=None):
        self.psi_prev.append(psi_prev)
        return np.array(self.path(self.k), dtype=float)

    def step_period(self, thrusts):
        self.steps.append(np.array(thrusts))
        self.k += 1
        self.data.time = self.k * TS
        if self.diverge_at is not None and self.k >= self.diverge_at:
            raise PlantDiverged(f"MuJoCo warned at step {self.k}")
        if self.touch_at is not None and self.k >= self.touch_at:
            self.touched = True
            self.contact_count += 1


class ScriptedController:
    class settings:  # noqa: N801 (the attribute fly() reads)
        sample_time_s = TS
        prediction_horizon = 5

    class model:  # noqa: N801
        @staticmethod
        def inputs_from_thrusts(t):
            return np.array([np.sum(t), 0.0, 0.0, 0.0])

    def __init__(self, fail_at=None):
        self.fail_at = fail_at
        self.calls = 0
        self.resets = 0

    def reset(self, x, u):  # a reset forgets the steps before it, as the real controllers do
        self.resets += 1
        self.calls = 0

    def step(self, x, ref, want_prediction=False):
        self.calls += 1
        if self.fail_at is not None and self.calls > self.fail_at:
            raise FloatingPointError("singular Hessian")

        class Cs:
            inputs = np.array([6.38, 0.01 * self.calls, 0.0, 0.0])
            thrusts_n = np.full(4, 6.38 / 4) + 1e-3 * self.calls
            saturated = self.calls % 3 == 0
            predicted_outputs = np.full((5, 4), float(self.calls))
        return Cs()


class Source:
    def __init__(self, verdict_at=None, fail_at=None):
        self.calls = 0
        self.verdict_at = verdict_at
        self.fail_at = fail_at

    def reference(self, t, x):
        self.calls += 1
        if self.fail_at is not None and self.calls > self.fail_at:
            raise ValueError("reference contains NaN")
        r = np.zeros((5, 4))
        r[:, :3] = GOAL
        r[:, 0] += t  # a row that tells the time it was issued at
        return r

    def verdict(self):
        if self.verdict_at is not None and self.calls > self.verdict_at:
            return Outcome.UNREACHABLE, "back at the hit point"
        return None


def row(pos, vel=(0.0, 0.0, 0.0), angles=(0.0, 0.0, 0.0)):
    x = np.zeros(12)
    x[[X, Y, Z]] = pos
    x[[DX, DY, DZ]] = vel
    x[[PHI, THETA, PSI]] = angles
    return x


# Where the scripted vehicle settles: 5/256 m (19.5 mm) from the goal, a 3-4-5
# triangle of binary fractions, so its distance is exact in floating point.
OFF = np.array([3.0, -4.0, 0.0]) / 256.0
OFF_M = 5.0 / 256.0


def approach(arrive_k, offset_m=0.5, speed=0.0):
    """Away from the goal by offset_m until period arrive_k, then OFF from it (moving at speed)."""
    goal = np.array(GOAL)

    def path(k):
        if k < arrive_k:
            return row(goal + [offset_m, 0.0, 0.0])
        return row(goal + OFF, vel=(speed, 0.0, 0.0))
    return path


@pytest.mark.parametrize("hold_s, hold_steps", [(1.0, 50), (0.37, 19), (0.0, 0), (0.5, 25)])
def test_arrival_after_exactly_the_hold(hold_s, hold_steps):
    """Settled (19.5 mm from the goal, at rest) from period 30 on: REACHED at
    the check of period 30 + hold_steps (the (hold_steps + 1)-th settled one),
    hold_steps = ceil(hold_s / Ts); the periods before it were flown."""
    plant = ScriptedPlant(approach(30))
    arrival = Arrival(GOAL, radius_m=0.02, speed_mps=0.01, hold_s=hold_s)
    r = fly(plant, ScriptedController(), Source(), FlightSettings(max_time_s=10.0, arrival=arrival))
    assert r.outcome is Outcome.REACHED
    assert len(r.times_s) == 30 + hold_steps
    assert f"within {0.02} m" in r.message and f"for {hold_s} s" in r.message
    np.testing.assert_array_equal(r.final_position, np.array(GOAL) + OFF)


@pytest.mark.parametrize("radius_m, speed_mps, speed, reached", [
    (0.02, 0.01, 0.0, True),            # 19.5 mm <= 20 mm, at rest
    (0.019, 0.01, 0.0, False),          # 19.5 mm > 19 mm: never within the radius
    (OFF_M, 0.01, 0.0, True),           # exactly on the radius counts (<=)
    (0.02, 0.01, 0.011, False),         # too fast at the goal
    (0.02, 1 / 128, 1 / 128, True),     # exactly at the speed limit counts (<=)
    (0.02, 1 / 128, 1 / 128 + 1e-9, False),
])
def test_arrival_needs_both_radius_and_speed(radius_m, speed_mps, speed, reached):
    plant = ScriptedPlant(approach(10, speed=speed))
    arrival = Arrival(GOAL, radius_m=radius_m, speed_mps=speed_mps, hold_s=0.2)
    r = fly(plant, ScriptedController(), Source(), FlightSettings(max_time_s=2.0, arrival=arrival))
    assert r.outcome is (Outcome.REACHED if reached else Outcome.TIMEOUT)
    if not reached:
        assert len(r.times_s) == 100 and "not settled at the goal after 2.0 s" in r.message


@pytest.mark.parametrize("vel, reached", [((0.0, 0.006, 0.0), True), ((0.0, 0.0, 0.006), True),
                                         ((0.0, 0.012, 0.0), False), ((0.0, 0.0, -0.012), False),
                                         ((0.006, 0.006, 0.006), False)])
def test_arrival_speed_is_the_norm_of_all_three_velocities(vel, reached):
    """|v| = sqrt(vx^2 + vy^2 + vz^2) against 0.01 m/s: 6 mm/s on one axis is
    slow enough, 12 mm/s is not, nor 6 mm/s on all three (10.4 mm/s)."""
    goal = np.array(GOAL)
    r = fly(ScriptedPlant(lambda k: row(goal, vel=vel)), ScriptedController(), Source(),
            FlightSettings(max_time_s=1.0, arrival=Arrival(GOAL, hold_s=0.2)))
    assert r.outcome is (Outcome.REACHED if reached else Outcome.TIMEOUT)


def test_arrival_defaults_and_settings_are_frozen():
    """The documented defaults (1 cm, 1 cm/s, held 1 s) and immutable settings."""
    import dataclasses
    a = Arrival(GOAL)
    assert (a.radius_m, a.speed_mps, a.hold_s) == (0.01, 0.01, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.radius_m = 1.0
    f = FlightSettings()
    assert (f.max_time_s, f.arrival, f.stop_on_contact, f.record_prediction) == (60.0, None, True, False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.max_time_s = 1.0


def test_settling_restarts_when_the_vehicle_leaves_the_goal():
    """At the goal for 5 periods, off for one, then at it for good: the hold of
    0.2 s (10 periods) counts from the return."""
    goal = np.array(GOAL)

    def path(k):
        return row(goal + ([0.3, 0, 0] if k < 10 or k == 15 else [0.0, 0.0, 0.0]))
    r = fly(ScriptedPlant(path), ScriptedController(), Source(),
            FlightSettings(max_time_s=5.0, arrival=Arrival(GOAL, hold_s=0.2)))
    assert r.outcome is Outcome.REACHED and len(r.times_s) == 16 + 10


def test_no_goal_completes_the_time_limit():
    plant = ScriptedPlant(approach(0))
    r = fly(plant, ScriptedController(), Source(), FlightSettings(max_time_s=1.3))
    assert r.outcome is Outcome.COMPLETED and len(r.times_s) == 65 and len(plant.steps) == 65
    assert r.message == "flew the reference for 1.3 s"
    assert r.sim_time_s == pytest.approx(1.3, abs=1e-12)


def test_verdict_ends_the_flight_at_its_step():
    src = Source(verdict_at=7)
    plant = ScriptedPlant(approach(1000))
    r = fly(plant, ScriptedController(), src, FlightSettings(max_time_s=5.0, arrival=Arrival(GOAL)))
    assert r.outcome is Outcome.UNREACHABLE and r.message == "back at the hit point"
    assert len(r.times_s) == 7 and len(plant.steps) == 7  # the 8th reference brought the verdict


def test_contact_ends_the_flight_unless_told_otherwise():
    plant = ScriptedPlant(approach(1000), touch_at=12)
    r = fly(plant, ScriptedController(), Source(), FlightSettings(max_time_s=5.0, arrival=Arrival(GOAL)))
    assert r.outcome is Outcome.COLLISION and len(r.times_s) == 12 and r.contacts == 1
    assert "t = 0.240 s" in r.message
    plant = ScriptedPlant(approach(1000), touch_at=12)
    r = fly(plant, ScriptedController(), Source(),
            FlightSettings(max_time_s=1.0, arrival=Arrival(GOAL), stop_on_contact=False))
    assert r.outcome is Outcome.TIMEOUT and len(r.times_s) == 50 and r.contacts == 50 - 12 + 1


def test_divergence_of_the_plant_or_the_controller():
    r = fly(ScriptedPlant(approach(1000), diverge_at=9), ScriptedController(), Source(),
            FlightSettings(max_time_s=5.0))
    assert r.outcome is Outcome.DIVERGED and r.message == "MuJoCo warned at step 9" and len(r.times_s) == 9
    plant = ScriptedPlant(approach(1000))
    r = fly(plant, ScriptedController(fail_at=4), Source(), FlightSettings(max_time_s=5.0))
    assert r.outcome is Outcome.DIVERGED and len(r.times_s) == 4 and len(plant.steps) == 4
    assert r.message == "controller failed at t = 0.08 s: singular Hessian"


def test_a_failing_source_names_the_time():
    with pytest.raises(ValueError, match=r"reference source failed at t = 0\.06 s: reference contains NaN"):
        fly(ScriptedPlant(approach(1000)), ScriptedController(), Source(fail_at=3), FlightSettings(max_time_s=1.0))


def test_periods_must_agree():
    plant = ScriptedPlant(approach(0))
    plant.control_period_s = 0.025
    with pytest.raises(ValueError, match="differs"):
        fly(plant, ScriptedController(), Source(), FlightSettings(max_time_s=1.0))


def test_the_record_rows_line_up():
    """Row k: the state at t_k, the reference issued at t_(k-1) (the start pose
    at k = 0), the inputs and thrusts applied over [t_k, t_k + Ts); the
    predictions when asked; progress once per simulated second."""
    calls = []
    plant = ScriptedPlant(lambda k: row((0.1 * k, 0.0, 5.0), angles=(0.0, 0.0, 0.2 + 0.01 * k)))
    ctrl = ScriptedController()
    r = fly(plant, ctrl, Source(), FlightSettings(max_time_s=2.5, record_prediction=True), progress=calls.append)
    n = 125
    assert len(r.times_s) == n
    np.testing.assert_allclose(r.times_s, TS * np.arange(n), atol=1e-12)
    np.testing.assert_array_equal(r.positions[:, 0], 0.1 * np.arange(n))
    np.testing.assert_array_equal(r.references[0], [0.0, 0.0, 5.0, 0.2])
    # each state read unwraps yaw from the one before (none before the first)
    # reset, one warm-up step before the clock (the kernels compile), reset for the flight
    assert plant.psi_prev[0] is None and ctrl.resets == 2
    np.testing.assert_allclose(plant.psi_prev[1:], 0.2 + 0.01 * np.r_[0, np.arange(n)], atol=1e-12)
    # the controller's time per step and the wall time are durations, not clock readings
    assert 0.0 <= r.controller_time_s.min() and r.controller_time_s.max() < 1.0
    assert 0.0 < r.wall_time_s < 600.0
    # the flying thread's CPU time over the same span: at most the wall time (one
    # thread), plus the CPU clock's resolution (1 ms is far above Linux's)
    assert 0.0 <= r.cpu_time_s <= r.wall_time_s + 1e-3
    t_ms = r.controller_time_s * 1e3
    assert r.controller_ms == {"median": float(np.median(t_ms)), "p99": float(np.percentile(t_ms, 99))}
    np.testing.assert_allclose(r.references[1:, 0], GOAL[0] + r.times_s[:-1], atol=1e-12)
    np.testing.assert_array_equal(r.thrusts_n, np.array(plant.steps))
    np.testing.assert_allclose(r.inputs[:, 1], 0.01 * np.arange(1, n + 1))
    assert r.saturation_count == n // 3
    np.testing.assert_array_equal(r.predictions[:, 0, 0], np.arange(1, n + 1))
    assert calls == [1.0, 2.0]
    assert plant.began == 1
    np.testing.assert_array_equal(r.final_position, (0.1 * n, 0.0, 5.0))
    # path length to the final position: n steps of 0.1 m
    assert r.path_length_m == pytest.approx(0.1 * n, rel=1e-12)
    assert r.max_tilt_deg == 0.0 and r.controller_ms["p99"] >= r.controller_ms["median"] >= 0.0


def test_summary_figures_against_their_definitions():
    """Tilt = arccos(cos phi cos theta); tracking error = |position - reference|."""
    phi, theta = math.radians(20.0), math.radians(-35.0)

    def path(k):
        return row((0.0, 0.0, 5.0), angles=(phi * (k == 3), theta * (k == 3), 0.0))
    r = fly(ScriptedPlant(path), ScriptedController(), Source(), FlightSettings(max_time_s=0.2))
    expect = math.degrees(math.acos(math.cos(phi) * math.cos(theta)))
    assert r.max_tilt_deg == pytest.approx(expect, abs=1e-9)
    assert r.tilts_deg[3] == pytest.approx(expect, abs=1e-9) and r.tilts_deg[2] == 0.0
    # reference rows from t_1 on are at GOAL + (t, 0, 0); the vehicle stays at (0, 0, 5)
    d = np.linalg.norm(np.array(GOAL) + [r.times_s[4 - 1], 0.0, 0.0] - [0.0, 0.0, 5.0])
    assert r.tracking_errors_m[4] == pytest.approx(d, abs=1e-12)
    assert r.max_tracking_error_m == pytest.approx(r.tracking_errors_m.max())
    assert r.realtime_factor == pytest.approx(r.sim_time_s / r.wall_time_s)
    d = json.loads(json.dumps(r.to_dict()))
    assert d["outcome"] == "completed" and d["contacts"] == 0 and d["min_clearance_m"] == 0.25
    assert d["saturation_count"] == r.saturation_count and len(d["series"]["state"]) == 10
    assert "series" not in r.to_dict(series=False)


def test_empty_record_figures():
    r = FlightResult(outcome=Outcome.TIMEOUT, message="", sample_time_s=TS, times_s=np.zeros(0),
                     states=np.zeros((0, 12)), references=np.zeros((0, 4)), inputs=np.zeros((0, 4)),
                     thrusts_n=np.zeros((0, 4)), controller_time_s=np.zeros(0), saturated=np.zeros(0, bool),
                     predictions=None, final_state=np.zeros(12), wall_time_s=0.0, contacts=0,
                     min_clearance_m=None,
                     extra={"a": np.float64(1.5), "b": (np.int64(2), Outcome.REACHED), "c": np.eye(2)})
    assert r.max_tilt_deg == 0.0 and r.max_tracking_error_m == 0.0
    assert r.controller_ms == {"median": 0.0, "p99": 0.0}
    assert r.realtime_factor == math.inf
    d = r.to_dict(series=False)
    assert d["a"] == 1.5 and d["b"] == [2, "reached"] and d["c"] == [[1.0, 0.0], [0.0, 1.0]]
    assert type(d["a"]) is float and type(d["b"][0]) is int


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(goal_xyz=(1.0, 2.0)), "three finite numbers"),
    (dict(goal_xyz=(1.0, math.nan, 2.0)), "three finite numbers"),
    (dict(goal_xyz=GOAL, radius_m=0.0), "radius_m > 0"),
    (dict(goal_xyz=GOAL, speed_mps=-0.1), "speed_mps > 0"),
    (dict(goal_xyz=GOAL, speed_mps=0.0), "speed_mps > 0"),
    (dict(goal_xyz=GOAL, hold_s=-1.0), "hold_s >= 0"),
])
def test_bad_arrival(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        Arrival(**kwargs)


@pytest.mark.parametrize("seconds", [0.0, -1.0, math.nan, math.inf, 24 * 3600.0 + 1.0])
def test_bad_time_limit(seconds):
    with pytest.raises(ValueError, match="max_time_s must be a positive number of seconds"):
        FlightSettings(max_time_s=seconds)


def test_longest_time_limit_is_accepted():
    assert FlightSettings(max_time_s=24 * 3600.0).max_time_s == 86400.0


# ------------------------------------------------------ arrival judged on the truth
class ScriptedEstimate:
    """A state source whose estimate is the truth shifted by ``offset`` (an estimator
    that is off by a constant): what the controller flies on, not what is judged."""

    def __init__(self, offset):
        self.offset = np.asarray(offset, float)

    def begin(self, plant):
        return self.state(plant, None)

    def state(self, plant, psi_prev):
        x = plant.state().copy()
        x[[X, Y, Z]] += self.offset
        return x


def test_an_estimate_at_the_goal_while_the_truth_is_not_ends_missed():
    """The estimate sits at the goal, 0.5 m from the true vehicle at rest: never REACHED
    (arrival is judged on the truth, 1 cm); MISSED once the estimate has held its band
    (2 cm, 5 cm/s) for the hold plus MISSED_AFTER_S, at the check of period 50 + 250,
    the message naming the true distance."""
    from quadbug_mj.mission.flight import MISSED_AFTER_S

    goal = np.array(GOAL)
    plant = ScriptedPlant(lambda k: row(goal + [0.5, 0.0, 0.0]))  # the truth stays 0.5 m off
    arrival = Arrival(GOAL, radius_m=0.01, speed_mps=0.01, hold_s=1.0, estimate_band=(0.02, 0.05))
    r = fly(plant, ScriptedController(), Source(), FlightSettings(max_time_s=30.0, arrival=arrival),
            state_source=ScriptedEstimate((-0.5, 0.0, 0.0)))
    assert r.outcome is Outcome.MISSED
    assert len(r.times_s) == 50 + int(round(MISSED_AFTER_S / TS))
    assert "0.500 m from it" in r.message
    assert r.extra["goal_first_entered_s"] is None and r.extra["arrival"]["judged_on"] == "truth"


def test_the_estimates_band_is_its_radius_and_its_speed():
    """The estimate at rest 3 cm from the goal, band (2 cm, 5 cm/s): outside its
    radius, never settled, TIMEOUT (not MISSED); at 1.5 cm it settles and the flight
    ends MISSED. The band's two numbers are not interchangeable."""
    goal = np.array(GOAL)
    arrival = Arrival(GOAL, radius_m=0.01, speed_mps=0.01, hold_s=1.0, estimate_band=(0.02, 0.05))
    outcomes = []
    for off in (0.03, 0.015):
        plant = ScriptedPlant(lambda k: row(goal + [0.5, 0.0, 0.0]))
        r = fly(plant, ScriptedController(), Source(), FlightSettings(max_time_s=8.0, arrival=arrival),
                state_source=ScriptedEstimate((-0.5 + off, 0.0, 0.0)))
        outcomes.append(r.outcome)
    assert outcomes == [Outcome.TIMEOUT, Outcome.MISSED]


def test_the_arrival_message_quotes_the_tolerance_to_six_decimals():
    arrival = Arrival(GOAL, radius_m=1 / 30, speed_mps=1 / 81, hold_s=0.5)
    r = fly(ScriptedPlant(approach(30)), ScriptedController(), Source(),
            FlightSettings(max_time_s=10.0, arrival=arrival))
    assert r.outcome is Outcome.REACHED
    assert r.message == "settled within 0.033333 m of the goal at under 0.012346 m/s (every period) for 0.5 s"


def test_the_truth_at_the_goal_is_reached_whatever_the_estimate_says():
    """The truth settles 19.5 mm from the goal (a 2 cm radius) while the estimate is
    0.3 m off: REACHED on the truth, at the same period as with an exact state."""
    arrival = Arrival(GOAL, radius_m=0.02, speed_mps=0.01, hold_s=1.0, estimate_band=(0.02, 0.05))
    exact = fly(ScriptedPlant(approach(30)), ScriptedController(), Source(),
                FlightSettings(max_time_s=10.0, arrival=arrival))
    off = fly(ScriptedPlant(approach(30)), ScriptedController(), Source(),
              FlightSettings(max_time_s=10.0, arrival=arrival), state_source=ScriptedEstimate((0.3, 0.0, 0.0)))
    assert exact.outcome is off.outcome is Outcome.REACHED
    assert len(exact.times_s) == len(off.times_s) == 80
    assert off.extra["goal_first_entered_s"] == pytest.approx(30 * TS)
    assert off.extra["arrival_hold"]["error_max_m"] == pytest.approx(OFF_M)


def jitter(arrive_k, amplitude_m, period_steps):
    """OFF from the goal from arrive_k on, plus a triangle-wave jitter along x of
    ``amplitude_m`` (speed 4 amplitude / period), as turbulence shakes a vehicle that
    holds its place."""
    goal = np.array(GOAL)

    def path(k):
        if k < arrive_k:
            return row(goal + [0.5, 0.0, 0.0])
        phase = (k - arrive_k) % period_steps / period_steps
        tri = 4 * phase - 1 if phase < 0.5 else 3 - 4 * phase  # -1..1..-1
        v = 4 * amplitude_m / (period_steps * TS) * (1 if phase < 0.5 else -1)
        return row(goal + OFF + [amplitude_m * tri, 0.0, 0.0], vel=(v, 0.0, 0.0))
    return path


def test_jitter_holds_over_the_hold_mean_not_every_period():
    """A vehicle 3 mm of jitter about a point 19.5 mm from the goal, at 6 cm/s: with the
    speed judged every period (the paper's calm rule) it never arrives; judged as the
    mean velocity over the hold (a disturbed world's) it arrives, after the hold, since
    the jitter's net displacement over 50 periods (two whole waves) is 0."""
    every = Arrival(GOAL, radius_m=0.025, speed_mps=0.01, hold_s=1.0)
    mean = Arrival(GOAL, radius_m=0.025, speed_mps=0.01, hold_s=1.0, speed_over_hold=True)
    r = fly(ScriptedPlant(jitter(30, 0.003, 25)), ScriptedController(), Source(),
            FlightSettings(max_time_s=4.0, arrival=every))
    assert r.outcome is Outcome.TIMEOUT
    r = fly(ScriptedPlant(jitter(30, 0.003, 25)), ScriptedController(), Source(),
            FlightSettings(max_time_s=4.0, arrival=mean))
    assert r.outcome is Outcome.REACHED and len(r.times_s) == 80
    assert "mean over the hold" in r.message


def test_a_slow_drift_inside_the_radius_is_no_arrival_over_the_hold_mean():
    """Drifting at 3 cm/s through a 0.5 m radius (the speed judged as the mean over the
    hold, limit 1 cm/s): never settled, TIMEOUT; the record's mean speed over the last
    hold is the drift's, net displacement over the hold's 50 periods. Stopped at period
    50, it arrives once at most 16 of the hold's 50 periods moved (16 x 0.6 mm / 1 s =
    0.96 cm/s; 17 give 1.02): at period 50 + 34 = 84."""
    goal = np.array(GOAL)
    drift = 0.03  # m/s: 0.6 mm a period

    def path(k):
        return row(goal + [-0.3 + drift * TS * k, 0.0, 0.0], vel=(drift, 0.0, 0.0))
    mean = Arrival(GOAL, radius_m=0.5, speed_mps=0.01, hold_s=1.0, speed_over_hold=True)
    r = fly(ScriptedPlant(path), ScriptedController(), Source(), FlightSettings(max_time_s=4.0, arrival=mean))
    assert r.outcome is Outcome.TIMEOUT
    assert r.extra["goal_first_entered_s"] == 0.0
    assert r.extra["arrival_hold"]["mean_speed_mps"] == pytest.approx(drift, rel=1e-9)
    # stopped at the same place after 1 s: it arrives, a hold later
    r = fly(ScriptedPlant(lambda k: path(min(k, 50))), ScriptedController(), Source(),
            FlightSettings(max_time_s=4.0, arrival=mean))
    assert r.outcome is Outcome.REACHED and len(r.times_s) == 84  # the rows before the one that arrived


def test_arrival_is_recorded_with_its_tolerance_and_source():
    arrival = Arrival(GOAL, radius_m=0.03, speed_mps=0.02, hold_s=0.5, speed_over_hold=True, source="user")
    r = fly(ScriptedPlant(approach(30)), ScriptedController(), Source(),
            FlightSettings(max_time_s=10.0, arrival=arrival))
    assert r.extra["arrival"] == {"radius_m": 0.03, "speed_mps": 0.02, "hold_s": 0.5,
                                  "speed_judged": "mean over the hold", "judged_on": "truth",
                                  "source": "user", "estimate_band": None}


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(radius_m=float("nan")), "finite"), (dict(speed_mps=0.0), "speed_mps > 0"),
    (dict(hold_s=-1.0), "hold_s >= 0"), (dict(estimate_band=(0.02,)), "estimate_band"),
    (dict(estimate_band=(0.02, -1.0)), "estimate_band"),
])
def test_bad_arrivals_are_refused(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        Arrival(GOAL, **kwargs)


def test_raw_thrusts_sent_to_the_loop_skip_the_controller_and_are_recorded():
    """flight_periods driven with Period(thrusts_n=...): the plant gets those thrusts,
    the controller is never stepped, the records say no saturation, no controller time,
    the inputs of those thrusts and no prediction."""
    from quadbug_mj.mission.flight import Period, flight_periods
    plant, ctrl = ScriptedPlant(approach(1000)), ScriptedController()
    gen = flight_periods(plant, ctrl, FlightSettings(max_time_s=0.1, record_prediction=True))
    next(gen)
    sent = [np.array([1.0, 2.0, 3.0, 4.0]) * (k + 1) for k in range(5)]
    try:
        for u in sent:
            gen.send(Period(None, None, u))
    except StopIteration as stop:
        r = stop.value
    assert r.outcome is Outcome.COMPLETED and len(r.times_s) == 5
    np.testing.assert_array_equal(plant.steps[-5:], sent)
    assert ctrl.calls == 0  # the warm-up step was forgotten by the reset; none since
    assert not r.saturated.any() and (r.controller_time_s == 0).all() and np.isnan(r.predictions).all()
    np.testing.assert_array_equal(r.inputs[:, 0], [10.0 * (k + 1) for k in range(5)])  # sum of the thrusts
