"""Every flight ends in a true verdict: maps built to tempt the follower into the wrong one.

Three seeded families of maps, flown in the pure-numpy 2-D world with the vehicle's
infrared cones (``quadbug_mj.planning.sim2d``), both planners:

* ``beside``: the obstacle on the m-line with a wall beside it across a passage of
  0.92-1.6 m (a passage the vehicle fits through): the follower that switched to the
  nearer wall across it lapped the arena for ever;
* ``shut``: the goal shut in a walled box of 1.2-2 m, the box 1.2 m from the arena's
  wall: the follower crossed the passage to the arena wall and lapped it ("timeout",
  742 m);
* ``poles``: a cluster of thin poles across the m-line, gaps from 0.4 to 1.6 m (those
  under 2 (R + c_min) + 4 cm make one boundary).

The independent references: the map's geometric truth (``map_truth``: a disc of
R + c_min through shapely's grown footprints; marginal maps, whose verdict rests on a
passage within 4 cm of the disc, are drawn again), and Lumelsky and Stepanov's bound
for Bug2, ``D + 1/2 sum_i n_i p_i`` over the grown obstacles (the footprints closer
than the link distance merged, grown by the standoff; ``n_i`` the m-line's crossings
of grown obstacle ``i``'s boundary, ``p_i`` its perimeter), plus a second lap of the
perimeter at the minimum standoff for each lap the planner flew there, plus the
tracking slack of ``test_planning`` (0.5 m + 3 %). Every flight: the verdict equals the
truth, no timeout, no contact (the vehicle circle never meets a polygon).
"""

from __future__ import annotations

import dataclasses

import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon
from shapely.ops import unary_union

from quadbug_mj.maps.generators.truth import map_truth
from quadbug_mj.maps.loading import MapSpec
from quadbug_mj.planning import Bug2Planner, OnlineBug2Planner, PlannerSettings
from quadbug_mj.planning.follow import LINK_MARGIN_M
from quadbug_mj.planning.sim2d import Outcome, run

PLANNERS = (Bug2Planner, OnlineBug2Planner)
S = PlannerSettings()
LINK_M = 2 * S.min_standoff_m + LINK_MARGIN_M
# test_planning's tracking slack: the lagged vehicle turns up to hit_gap early,
# overshoots corners by up to ~0.15 m and settles at each hit and leave.
BOUND_SLACK_M, BOUND_SLACK_REL = 0.5, 0.03
SEEDS = range(5)


def rect(x0, y0, x1, y1) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)


def ring(x0, y0, x1, y1, t=0.15) -> list[np.ndarray]:
    """A closed walled box: its inside x0..x1, y0..y1, walls t thick."""
    return [rect(x0 - t, y0 - t, x1 + t, y0), rect(x0 - t, y1, x1 + t, y1 + t),
            rect(x0 - t, y0, x0, y1), rect(x1, y0, x1 + t, y1)]


def pole(x, y, r) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    return np.c_[x + r / math.cos(math.pi / 8) * np.cos(a), y + r / math.cos(math.pi / 8) * np.sin(a)]


def beside(rng):
    """The hit obstacle on the m-line, a wall beside it across a passage the vehicle
    fits through, on the side the follower turns to (or the other)."""
    w, h = rng.uniform(0.8, 2.0), rng.uniform(1.0, 2.5)
    cx, cy = 4.0, rng.uniform(-0.3, 0.3)
    gap = rng.uniform(0.92, 1.6)
    side = rng.choice([-1.0, 1.0])
    top = cy + side * h / 2
    x0, x1 = cx - rng.uniform(0.5, 1.5), cx + rng.uniform(0.5, 1.5)
    wall = rect(x0, top + gap, x1, top + gap + 0.3) if side > 0 else rect(x0, top - gap - 0.3, x1, top - gap)
    return [rect(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2), wall], (0.0, 0.0), (8.0, rng.uniform(-0.5, 0.5))


def shut(rng):
    """An arena 0..8 x 0..6 whose goal is shut in a walled box of 1.2-2 m, the box 1.2 m
    from the arena's east wall."""
    size = rng.uniform(1.2, 2.0)
    x1 = 8.0 - 1.2 - 0.15  # the box's outer face 1.2 m from the arena wall's inner face
    x0, y0 = x1 - size, rng.uniform(1.0, 6.0 - 1.0 - size)
    goal = (x0 + size / 2, y0 + size / 2)
    return ring(0.0, 0.0, 8.0, 6.0, 0.2) + ring(x0, y0, x1, y0 + size), (1.0, rng.uniform(1.0, 5.0)), goal


def poles(rng):
    """Thin poles (2-4 cm) in a band across the m-line, gaps of 0.4-1.6 m."""
    out, y = [], -3.0
    x = rng.uniform(3.0, 5.0)
    while y < 3.0:  # bounded: y grows by at least 0.4
        out.append(pole(x + rng.uniform(-0.3, 0.3), y, rng.uniform(0.02, 0.04)))
        y += rng.uniform(0.4, 1.6)
    return out, (0.0, rng.uniform(-0.5, 0.5)), (8.0, rng.uniform(-0.5, 0.5))


FAMILIES = {"beside": beside, "shut": shut, "poles": poles}


def truth_of(polys, start, goal):
    fp = tuple(Polygon(p) for p in polys)
    spec = MapSpec(name="t", path=Path("t.xml"), start_xyz=(*start, 5.0), goal_xyz=(*goal, 5.0),
                   sensor_range_m=0.4, altitude_band_m=(4.5, 5.5), obstacle_names=tuple(f"o{i}" for i in range(len(fp))),
                   footprints=fp, bounds=None)
    return map_truth(spec)


def tempting_map(family: str, seed: int):
    """The first non-marginal draw of ``family`` from ``seed`` on."""
    rng = np.random.default_rng(seed)
    for _ in range(20):  # bounded: marginal draws are rare
        polys, start, goal = FAMILIES[family](rng)
        truth = truth_of(polys, start, goal)
        if not truth.marginal:
            return polys, np.asarray(start, float), np.asarray(goal, float), truth
    raise AssertionError("20 marginal draws in a row")


def bug2_bound_m(polys, start, goal, laps_at_minimum: int) -> float:
    """Lumelsky and Stepanov's bound over the grown obstacles (module doc)."""
    merged = unary_union([Polygon(p).buffer(LINK_M / 2) for p in polys])
    line = LineString([tuple(start), tuple(goal)])
    total = float(np.linalg.norm(goal - start))
    perimeters = []
    for comp in getattr(merged, "geoms", [merged]):
        members = [Polygon(p) for p in polys if Polygon(p).intersects(comp)]
        grown = unary_union([m.buffer(S.standoff_m) for m in members])
        rings = [g.exterior for g in getattr(grown, "geoms", [grown])] + [
            i for g in getattr(grown, "geoms", [grown]) for i in g.interiors]
        p_i = sum(r.length for r in rings)
        n_i = sum(len(getattr(c, "geoms", [c])) for c in (line.intersection(r) for r in rings) if not c.is_empty)
        total += 0.5 * n_i * p_i
        perimeters.append(unary_union([m.buffer(S.min_standoff_m) for m in members]).length)
    return total + laps_at_minimum * max(perimeters, default=0.0)


@pytest.mark.parametrize("family", sorted(FAMILIES))
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("cls", PLANNERS, ids=lambda c: c.__name__)
def test_the_verdict_is_the_truth_on_tempting_maps(family, seed, cls):
    polys, start, goal, truth = tempting_map(family, 1000 * seed + 7)
    planner = cls(start, goal, S)
    result = run(planner, polys, start, goal, max_time_s=400.0, cones=True)
    assert result.outcome is not Outcome.TIMEOUT, (family, seed, result.path_length_m)
    assert result.min_clearance_m > 0.0, (family, seed, result.outcome)
    want = Outcome.REACHED if truth.reachable else Outcome.UNREACHABLE
    assert result.outcome is want, (family, seed, result.outcome, truth)
    tight_laps = sum(e.kind == "tight lap" for e in result.events)
    if cls is Bug2Planner:
        bound = bug2_bound_m(polys, start, goal, tight_laps)
        assert result.path_length_m <= bound * (1 + BOUND_SLACK_REL) + BOUND_SLACK_M, (family, seed)


def test_the_families_tempt_what_they_should():
    """The maps are what the module doc says: 'shut' goals are unreachable, the
    'beside' passages wider than the link distance (not one boundary), and some
    'poles' gaps under it (one boundary) and some over it."""
    for seed in SEEDS:
        polys, start, goal, truth = tempting_map("shut", 1000 * seed + 7)
        assert not truth.reachable
        polys, start, goal, truth = tempting_map("beside", 1000 * seed + 7)
        assert truth.reachable and Polygon(polys[0]).distance(Polygon(polys[1])) > LINK_M
    gaps = []
    for seed in SEEDS:
        polys, *_ = tempting_map("poles", 1000 * seed + 7)
        gaps += [Polygon(a).distance(Polygon(b)) for a, b in zip(polys, polys[1:])]
    assert min(gaps) < LINK_M < max(gaps)


# ------------------------------------------------------------------ MuJoCo flights
def write_boxes_map(tmp_path: Path, rects, start, goal, name="m") -> Path:
    """An MJCF map of axis-aligned boxes (the rects' bounds), 0-10 m high, flown at 5 m."""
    geoms = []
    for i, r in enumerate(rects):
        (x0, y0), (x1, y1) = np.min(r, axis=0), np.max(r, axis=0)
        geoms.append(f'<geom name="b{i}" type="box" pos="{(x0 + x1) / 2:.4f} {(y0 + y1) / 2:.4f} 5" '
                     f'size="{(x1 - x0) / 2:.4f} {(y1 - y0) / 2:.4f} 5"/>')
    path = tmp_path / f"{name}.xml"
    path.write_text(f'''<mujoco><custom>
  <numeric name="start" data="{start[0]} {start[1]} 5"/><numeric name="goal" data="{goal[0]} {goal[1]} 5"/>
</custom><worldbody><geom type="plane" size="20 20 0.1"/>{"".join(geoms)}</worldbody></mujoco>''')
    return path


@pytest.mark.long
@pytest.mark.parametrize("planner", ["bug2", "online-bug2"])
def test_a_goal_shut_in_a_box_beside_the_arena_wall_is_proven_unreachable(tmp_path, planner):
    """The issue's case on MuJoCo's plant: the goal inside a 1.5 m walled box whose outer
    face is 1.2 m from the arena's wall. Both planners used to cross the passage to the
    arena wall and lap the arena until the time limit (742 m, "timeout"); the follower
    stays on the box: "unreachable" after about one lap of it, no contact."""
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    x1 = 8.0 - 1.2 - 0.15
    rects = ring(0.0, 0.0, 8.0, 6.0, 0.2) + ring(x1 - 1.5, 2.25, x1, 3.75)
    path = write_boxes_map(tmp_path, rects, (1.0, 3.0), (x1 - 0.75, 3.0))
    r = fly_mission(path, MissionSettings(planner=planner))
    assert r.outcome.value == "unreachable", r.message
    assert r.contacts == 0
    box_lap = Polygon(rect(x1 - 1.5 - 0.15, 2.1, x1 + 0.15, 3.9)).buffer(S.standoff_m).length
    assert r.path_length_m <= (x1 - 1.5 - 1.0) + 2 * box_lap  # the way there and at most two laps


@pytest.mark.long
def test_a_passage_beside_the_hit_obstacle_is_not_followed_across(tmp_path):
    """A box on the line and a wall 1.0 m beside it (a passage the vehicle fits): reached,
    within the Bug2 bound, no contact."""
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    rects = [rect(3.0, -0.8, 4.5, 0.8), rect(2.5, 1.8, 5.5, 2.1)]
    path = write_boxes_map(tmp_path, rects, (0.5, 0.0), (8.0, 0.2))
    r = fly_mission(path, MissionSettings(planner="bug2", follow="left"))
    assert r.outcome.value == "reached" and r.contacts == 0
    bound = bug2_bound_m(rects, np.array([0.5, 0.0]), np.array([8.0, 0.2]), 0)
    assert r.path_length_m <= bound * (1 + BOUND_SLACK_REL) + BOUND_SLACK_M


@pytest.mark.long
@pytest.mark.parametrize("map_name", ["paper-2", "paper-3"])
def test_arrival_in_a_6_mps_wind_with_light_turbulence_is_reached_on_the_truth(map_name):
    """The issue's wind: 6 m/s and light turbulence, flown with the paper's PFC (with the
    measured drag, 6 m/s and two sigmas of this turbulence need 33 deg of tilt: the
    constrained controller's 30 deg limit is blown into paper-3's spiral). The vehicle
    holds the goal to centimetres and its instantaneous speed jitters by decimetres a
    second, so the paper's every-period 1 cm/s test timed out on every such flight;
    judged on the hold (the derived tolerance of a disturbed world: the turbulence's
    push added), it arrives, the true final error within the radius (measured 41-78 mm)."""
    from quadbug_mj.disturbances.settings import settings_from_options
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    r = fly_mission(map_name, MissionSettings(controller="pfc", disturbances=settings_from_options(
        seed=1, wind_mps=6.0, turbulence="light")))
    assert r.outcome.value == "reached", r.message
    a = r.extra["arrival"]
    # the derived radius: the paper's 1 cm plus the turbulence's push on a hover
    # (TURBULENCE_HOLD_ALLOWANCE_S x sigma_u, light at 5 m: sigma_u 1.50 m/s)
    from quadbug_mj.mission.assembly import PAPER_ARRIVAL, TURBULENCE_HOLD_ALLOWANCE_S
    sigma_u = r.extra["disturbances"]["wind"]["derived"]["sigma_u_mps"]
    assert sigma_u == pytest.approx(1.50, abs=0.01)
    assert a["source"] == "derived" and a["speed_judged"] == "mean over the hold"
    assert a["radius_m"] == pytest.approx(PAPER_ARRIVAL[0] + TURBULENCE_HOLD_ALLOWANCE_S * sigma_u, rel=1e-12)
    assert r.extra["final_error_m"] <= a["radius_m"]
    assert r.extra["arrival_hold"]["error_max_m"] <= a["radius_m"]
    assert r.extra["arrival_hold"]["mean_speed_mps"] <= a["speed_mps"]
    # the jitter the paper's every-period 1 cm/s rule failed on
    assert r.extra["arrival_hold"]["speed_max_mps"] > PAPER_ARRIVAL[1]


@pytest.mark.long
def test_an_estimate_that_arrives_far_from_the_truth_is_not_reached():
    """2 cm of noise and a bias that walks 0.05 m / sqrt(s), seed 3: the true position is
    unobservable. The earlier position filter (not told of the walk) settles its
    estimate at the goal while the true vehicle is 0.89 m from it: the flight ends
    "missed" (it used to report "reached" and exit 0). The error-state filter models the
    walk: its own sigma grows with the truth's error (NEES of the last period's position
    under 11.3, chi-square(3)'s 99 %), its estimate never settles, and the flight times out:
    neither is "reached"."""
    from scipy.stats import chi2
    from quadbug_mj.disturbances.settings import DisturbanceSettings, PositionFixSettings
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission
    from quadbug_mj.sim.dynamics import X, Y, Z

    d = DisturbanceSettings(seed=3, estimator="position",
                            position_fix=PositionFixSettings(noise_m=0.02, bias_walk_mps05=0.05))
    r = fly_mission("paper-2", MissionSettings(disturbances=d))
    assert r.outcome.value == "missed", r.message
    assert r.extra["final_error_m"] > 0.5 and "the estimate is off" in r.message
    e = fly_mission("paper-2", MissionSettings(disturbances=dataclasses.replace(d, estimator="eskf"),
                                               max_time_s=120.0))
    assert e.outcome.value == "timeout" and e.extra["final_error_m"] > 0.5
    s = e.extra["disturbance_series"]
    v = s["estimate"][-1, [X, Y, Z]] - e.states[-1, [X, Y, Z]]
    assert v @ np.linalg.solve(s["covariance_pv"][-1][:3, :3], v) < chi2.ppf(0.99, 3)


@pytest.mark.parametrize("family, seed, planner, why", [
    ("boxes", 5134, "bug2", "the leave table rejected the due leave: a followed point just behind"),
    ("forest", 5027, "bug2", "Bug2 0.26 m off its m-line after a leave hit a pole the m-line clears"),
    ("boxes", 5115, "bug2", "a stall's tight lap slipped through a 0.899 m gap and orbited one box"),
    ("rooms", 5113, "online-bug2", "a door's far side, not yet known to be the same wall, was no passage"),
    ("boxes", 7021, "bug2", "the follower turned round for ever in a bay whose 1.1 m mouth the standoff does not fit"),
    ("boxes", 7152, "online-bug2", "GO flew into a pocket through a 0.887 m gap the follower treats as shut"),
    ("forest", 7106, "online-bug2", "GO aimed between poles 0.86 m apart: the controller's wall margin held it still"),
    ("rooms", 7246, "bug2", "the lap closed over a door beside the hit point before its far side was seen again"),
    ("forest", 9017, "bug2", "the follower slipped through a 0.85 m link between cone points round one pole"),
    ("boxes", 11140, "bug2", "at the crossing just out of a crowded gap the standoff blocked the leave the minimum fits"),
    ("forest", 17006, "bug2", "the lap round a pole 0.61 m from the goal crossed the m-line only beyond the goal"),
    ("forest", 17045, "bug2", "a bridge point left the memory: the pocket behind it shuttled until the lap closed"),
    ("boxes", 11156, "bug2", "a bridge point left the memory: the follower turned in a channel for ever"),
    ("forest", 19094, "online-bug2", "a bridge point left the memory: a pole 0.89 m from a disc was orbited alone"),
    ("forest", 19119, "bug2", "a pole 0.9 m from a bridge point (0.92 m from the poles) was linked and orbited"),
    ("forest", 19119, "online-bug2", "a pole 0.9 m from a bridge point (0.92 m from the poles) was linked and orbited"),
    ("forest", 7225, "bug2", "after a loop the follower turned back at each end of a channel round a pocket"),
    ("forest", 15200, "bug2", "after a loop the follower turned back at each end of a channel round a pocket"),
    ("forest", 15200, "online-bug2", "after a loop the follower turned back at each end of a channel round a pocket"),
    ("forest", 17167, "online-bug2", "a kept bridge without its ends: a pole 0.59 m from its far end was no boundary"),
    ("forest", 21174, "bug2", "the hit seeded on a pole the line clears at the minimum standoff: hugged above the line"),
    ("forest", 21242, "bug2", "stalled at the end of a pocket at the minimum standoff: turned back and forth for ever"),
    ("forest", 21140, "bug2", "a kept bridge over a concave junction's mouth narrowed a 0.92 m passage beside it"),
    ("rooms", 23154, "bug2", "the lap closed in a door's mouth at the hit point as the door's far side was seen again"),
    ("rooms", 23154, "online-bug2", "the lap closed in a door's mouth at the hit point as the door's far side was seen again"),
])
def test_generated_maps_that_once_gave_a_wrong_verdict_are_reached(tmp_path, family, seed, planner, why):
    """Maps of the 1000-map campaign's draws (seeds 5000-5249, 7000-7249, 9000-9249,
    11000-11249, 15000-15249, 17000-17249, 19000-19249, 21000-21249, 23000-23249) that a planner, or a rule tried
    on the way, got wrong, each for the reason given, flown on MuJoCo's plant: the truth
    says reachable (and not marginal), the flight reaches with no contact."""
    from quadbug_mj.maps.generators import generate_map
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    path = tmp_path / f"{family}-{seed}.xml"
    _, truth = generate_map(family, seed, path)
    assert truth.reachable and not truth.marginal
    r = fly_mission(path, MissionSettings(planner=planner))
    assert r.outcome.value == "reached", (why, r.message)
    assert r.contacts == 0


@pytest.mark.parametrize("family, seed, planner, outcome", [("city", 8018, "bug2", "reached"),
                                                         ("city", 8233, "bug2", "reached"),
                                                         ("rooms", 8309, "online-bug2", "unreachable"),
                                                         ("boxes", 8508, "online-bug2", "reached")])
def test_noisy_maps_that_once_gave_a_wrong_verdict_get_the_true_one(tmp_path, family, seed, planner, outcome):
    """Maps of the disturbed campaign (4 m/s wind from 250 deg, light turbulence, 1 cm
    infrared noise, 2 % dropout, 2 cm fix noise, seeded by the map's seed as a campaign
    row is). ``city``: a 0.95 m street read 0.896 m across while the vehicle flew down
    it; the link bridged the street behind it, the follower orbited one block alone and
    said "unreachable". ``rooms`` 8309 (the goal shut away): a door the vehicle came
    through read shut later, and the follower circled the room behind it for ever, a
    cycle not through its hit point (a timeout). ``boxes`` 8508: a dither in a pocket
    beside the hit point piled up a lap's length of path 0.64 m from it, and the lap
    closed (a false "unreachable"). The truth (not marginal, even in the
    noise-widened band) is the outcome; no contact."""
    from quadbug_mj.disturbances.settings import settings_from_options
    from quadbug_mj.maps.generators import generate_map
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    path = tmp_path / f"{family}-{seed}.xml"
    spec, truth = generate_map(family, seed, path)
    assert truth.reachable == (outcome == "reached") and not truth.marginal
    assert not map_truth(spec, ir_noise_m=0.01).marginal
    d = settings_from_options(seed=seed, wind_mps=4.0, wind_from_deg=250.0, turbulence="light", ir_noise_m=0.01,
                              ir_dropout=0.02, gps_noise_m=0.02)
    r = fly_mission(path, MissionSettings(planner=planner, disturbances=d))
    assert r.outcome.value == outcome, r.message
    assert r.contacts == 0
