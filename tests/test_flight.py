"""Closed-loop flights of the flight core on the MuJoCo plant: hover, steps, a
line, a circle, a push; bad inputs; divergence; the result record.

Bounds are what the defaults achieve (measured in benchmarks/tune_pfc.py and
the note of issue 2) with a margin; each is stated where it is asserted.
"""

import json
import math

import numpy as np
import pytest

from quadbug_mj.mission import references
from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController
from quadbug_mj.sim.dynamics import QuadrotorModel
from quadbug_mj.mission.flight import FlightSettings, Outcome, fly
from quadbug_mj.sim.plant import Plant, substeps_per_period

HOME = np.array([0.0, 0.0, 5.0])


def controller(plant, **kw):
    return PredictiveFunctionalController(QuadrotorModel(plant.params), PfcSettings(**kw))


def test_hover_from_the_keyframe_holds_within_1mm_for_10s():
    plant = Plant.from_vehicle()
    r = fly(plant, controller(plant), references.hold(HOME), FlightSettings(max_time_s=10.0))
    assert r.outcome is Outcome.COMPLETED
    assert r.sim_time_s == pytest.approx(10.0)
    assert np.linalg.norm(r.positions - HOME, axis=1).max() < 1e-3
    assert r.max_tilt_deg < 0.1


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_1m_steps_settle(axis):
    """Overshoot <= 5 %, settling into the 2 % band within 3.0 s, tilt < 30 deg,
    the other axes within 3 cm (measured: 0 %, 2.48 s, 24.6 deg, 1.0 cm)."""
    plant = Plant.from_vehicle()
    offset = np.zeros(3)
    offset[axis] = 1.0
    r = fly(plant, controller(plant), references.step(HOME, offset, 0.0), FlightSettings(max_time_s=6.0))
    assert r.outcome is Outcome.COMPLETED
    pos = r.positions[:, axis] - HOME[axis]
    assert pos.max() <= 1.05
    outside = np.nonzero(np.abs(pos - 1.0) > 0.02)[0]
    assert r.times_s[outside[-1] + 1] <= 3.0
    assert abs(r.final_position[axis] - HOME[axis] - 1.0) < 1e-3  # integral action: no offset
    others = [j for j in range(3) if j != axis]
    assert np.abs(r.positions[:, others] - HOME[others]).max() < 0.03
    assert r.max_tilt_deg < 30.0
    assert r.saturation_count == 0


def test_straight_line_at_1mps_is_tracked():
    """A standing start at 1 m/s along a diagonal: after 3 s the cross-track error
    stays below 1 cm and the lag behind the reference point below 2 cm
    (measured 0.1 mm and 2.3 mm); peak tilt below 30 deg (measured 24.5)."""
    plant = Plant.from_vehicle()
    r = fly(plant, controller(plant), references.line(HOME, [1, 1, 0], 1.0), FlightSettings(max_time_s=12.0))
    late = r.times_s > 3.0
    p = r.positions[late]
    cross = np.abs(p[:, 0] - p[:, 1]) / math.sqrt(2)
    assert cross.max() < 0.01
    assert r.tracking_errors_m[late].max() < 0.02
    assert np.abs(p[:, 2] - 5.0).max() < 0.01
    assert r.max_tilt_deg < 30.0


def test_circle_is_tracked():
    """Radius 2 m at 1 m/s (centripetal 0.5 m/s^2): after one transient second the
    radial error stays below 2 cm (measured 7 mm), tracking error below 3 cm."""
    plant = Plant.from_vehicle()
    x = plant.state()
    x[8], x[11] = 2.0, 1.0  # on the circle, moving along it
    plant.set_state(x)
    r = fly(plant, controller(plant), references.circle(HOME, 2.0, 1.0), FlightSettings(max_time_s=15.0))
    late = r.times_s > 5.0
    radius = np.hypot(r.positions[late, 0], r.positions[late, 1])
    assert np.abs(radius - 2.0).max() < 0.02
    assert r.tracking_errors_m[late].max() < 0.03
    # the steady tilt of a coordinated turn: atan(v^2 / (R g)) = 2.9 deg
    assert r.tilts_deg[late].mean() == pytest.approx(math.degrees(math.atan(0.5 / 9.81)), abs=0.5)


def test_a_push_is_rejected():
    """3 N for 0.1 s through MuJoCo's xfrc_applied (an impulse of 0.3 N s, 0.46 m/s):
    the vehicle is displaced (more than 2 cm) and back within 1 mm by t = 6 s."""
    plant = Plant.from_vehicle()
    hold = references.hold(HOME)

    class Push:
        def reference(self, t, x):
            plant.data.xfrc_applied[plant.body_id, :3] = [3.0, 0.0, 0.0] if 1.0 <= t < 1.1 else 0.0
            return hold.reference(t, x)

    r = fly(plant, controller(plant), Push(), FlightSettings(max_time_s=6.0))
    deviation = np.linalg.norm(r.positions - HOME, axis=1)
    assert deviation.max() > 0.02
    assert np.linalg.norm(r.final_position - HOME) < 1e-3


def test_timestep_choice_does_not_change_the_flight():
    """5 ms physics (the default) against 1 ms: the 1 m step differs by < 5 mm.
    MuJoCo's Euler integration is first order: its position error is about half
    a step of motion at the peak speed (~1 m/s x 2.5 ms); measured 2.6 mm."""
    runs = []
    for dt in (0.005, 0.001):
        plant = Plant.from_vehicle(timestep_s=dt)
        r = fly(plant, controller(plant), references.step(HOME, [1, 0, 0], 0.0), FlightSettings(max_time_s=4.0))
        runs.append(r.positions)
    assert np.abs(runs[0] - runs[1]).max() < 5e-3


@pytest.mark.parametrize("timestep", [0.003, 0.0015, 0.0, -0.002, math.nan, 0.03])
def test_timestep_that_does_not_divide_ts_is_refused(timestep):
    with pytest.raises(ValueError, match="timestep"):
        Plant.from_vehicle(timestep_s=timestep)


def test_substeps_counted_exactly():
    assert substeps_per_period(0.02, 0.005) == 4
    assert substeps_per_period(0.02, 0.002) == 10
    assert substeps_per_period(0.02, 0.0001) == 200


def test_nan_reference_is_refused_before_flying():
    plant = Plant.from_vehicle()
    bad = references.TimedReference(lambda t: np.column_stack([t * np.nan, t, t, t]))
    q0 = plant.qpos.copy()
    with pytest.raises(ValueError, match="NaN or infinite"):
        fly(plant, controller(plant), bad, FlightSettings(max_time_s=1.0))
    np.testing.assert_array_equal(plant.qpos, q0)  # nothing was stepped


def test_blow_up_ends_as_diverged_not_a_silent_reset(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    plant = Plant.from_vehicle()
    hold = references.hold(HOME)

    class Kick:
        def reference(self, t, x):
            if t >= 0.5:  # an absurd force: MuJoCo flags bad accelerations and resets
                plant.data.xfrc_applied[plant.body_id, :3] = [1e12, 0.0, 0.0]
            return hold.reference(t, x)

    r = fly(plant, controller(plant), Kick(), FlightSettings(max_time_s=3.0))
    assert r.outcome is Outcome.DIVERGED
    assert "MuJoCo warned" in r.message
    assert r.sim_time_s < 0.6


def test_result_is_json_serialisable_and_reads_back():
    plant = Plant.from_vehicle()
    r = fly(plant, controller(plant), references.step(HOME, [0.2, 0, 0], 0.0), FlightSettings(max_time_s=1.0))
    text = json.dumps(r.to_dict())
    back = json.loads(text)
    assert back["outcome"] == "completed"
    assert back["max_tilt_deg"] == pytest.approx(r.max_tilt_deg)
    assert back["controller_ms"]["p99"] >= back["controller_ms"]["median"] > 0
    np.testing.assert_allclose(back["series"]["state"], r.states)
    assert len(back["series"]["time_s"]) == 50
