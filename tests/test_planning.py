"""Tests of the planning package: ray casting, Bug2, online-Bug2, sim2d.

Independent references: an analytic slab ray-box intersection, the geometry of
a wall straight ahead, the Lumelsky & Stepanov (1987) path-length bound of Bug2
computed with shapely, the reachability of maps built with disjoint grown
obstacles, and a ring that encloses the goal.
"""

from __future__ import annotations

import inspect
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings as hyp_settings, strategies as st
from shapely.geometry import LineString, Polygon

from quadbug_mj.planning import (
    Bug2Planner,
    Mode,
    OnlineBug2Planner,
    PlannerSettings,
    PlanStep,
    RangeScan,
)
from quadbug_mj.planning.sim2d import Outcome, World2D, ring_directions

from invariants import checked_run as run  # every flight here ends with the planner invariants checked

PLANNERS = (Bug2Planner, OnlineBug2Planner)
DEFAULT = PlannerSettings()


def box(cx: float, cy: float, w: float, h: float) -> np.ndarray:
    return np.array([[cx - w / 2, cy - h / 2], [cx + w / 2, cy - h / 2],
                     [cx + w / 2, cy + h / 2], [cx - w / 2, cy + h / 2]])


def ring_wall(cx: float, cy: float, size: float, thickness: float) -> list[np.ndarray]:
    """A closed square ring of four boxes around (cx, cy)."""
    h = size / 2
    return [box(cx, cy - h + thickness / 2, size, thickness),
            box(cx, cy + h - thickness / 2, size, thickness),
            box(cx - h + thickness / 2, cy, thickness, size - 2 * thickness),
            box(cx + h - thickness / 2, cy, thickness, size - 2 * thickness)]


def random_map(seed: int, count: int = 4):
    """Convex polygons whose grown versions (standoff + 0.15 m) are disjoint and
    keep clear of start and goal: in the open plane the goal is then reachable."""
    rng = np.random.default_rng(seed)
    rho = DEFAULT.standoff_m
    start = np.array([0.0, 0.0])
    goal = np.array([8.0, rng.uniform(-2.0, 2.0)])
    polygons, discs = [], []
    for _ in range(300):  # bounded rejection sampling
        if len(polygons) >= count:
            break
        centre = rng.uniform([1.5, -2.5], [6.5, 2.5])
        radius = rng.uniform(0.3, 0.9)
        ang = np.sort(rng.uniform(0.0, 2 * np.pi, int(rng.integers(3, 7))))
        if np.max(np.diff(np.r_[ang, ang[0] + 2 * np.pi])) >= np.pi:
            continue  # the centre must be inside the polygon
        if min(np.linalg.norm(centre - start), np.linalg.norm(centre - goal)) < radius + rho + 0.4:
            continue
        if any(np.linalg.norm(centre - c) < radius + r + 2 * rho + 0.3 for c, r in discs):
            continue
        polygons.append(centre + radius * np.c_[np.cos(ang), np.sin(ang)])
        discs.append((centre, radius))
    return polygons, start, goal


class Recorder:
    """Wraps a planner, keeps every PlanStep, the memory it was planned from and the
    standoff it planned at (the minimum one while the planner is tight)."""

    def __init__(self, planner):
        self.planner = planner
        self.settings = planner.settings
        self.steps: list[tuple[PlanStep, np.ndarray]] = []
        self.standoffs: list[float] = []

    @property
    def events(self):
        return self.planner.events

    def step(self, time_s, position_xy, scan):
        plan = self.planner.step(time_s, position_xy, scan)
        self.steps.append((plan, self.planner.memory_xy))
        self.standoffs.append(self.settings.min_standoff_m if self.planner.tight else self.settings.standoff_m)
        return plan


# ----------------------------------------------------------- ray casting
def slab_distance(origin, direction, lo, hi) -> float:
    """Analytic ray / axis-aligned box distance (slab method), inf on a miss."""
    with np.errstate(divide="ignore"):
        inv = 1.0 / direction
    t1, t2 = (lo - origin) * inv, (hi - origin) * inv
    t_near = np.max(np.minimum(t1, t2))
    t_far = np.min(np.maximum(t1, t2))
    if t_far < max(t_near, 0.0):
        return math.inf
    return max(t_near, 0.0)


@hyp_settings(max_examples=60, deadline=None)
@given(x=st.floats(-1.5, 1.5), y=st.floats(-1.5, 1.5),
       w=st.floats(0.2, 2.0), h=st.floats(0.2, 2.0), range_m=st.floats(0.1, 1.5))
def test_ray_cast_matches_slab_method(x, y, w, h, range_m):
    poly = box(0.0, 0.0, w, h)
    world = World2D([poly])
    centre = np.array([x, y])
    radius = DEFAULT.vehicle_radius_m
    if world.distance(centre)[0] < radius + 1e-6:
        return  # vehicle overlaps the box: beams start inside, not a sensor case
    scan = world.scan(centre, radius, range_m)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    for i in range(len(scan.distances_m)):  # every beam
        expect = slab_distance(scan.origins_xy[i], scan.directions_xy[i], lo, hi)
        expect = expect if expect <= range_m else math.inf
        # 1e-9 m: float64 rounding of two different intersection formulas
        if math.isinf(expect):
            assert math.isinf(scan.distances_m[i])
        else:
            assert scan.distances_m[i] == pytest.approx(expect, abs=1e-9)
    # RangeScan.points_xy lies on the boundary (1e-9 m: rounding)
    assert np.all(np.abs(world.distance(scan.points_xy)) < 1e-9)


def test_ring_geometry():
    dirs = ring_directions()
    angles = np.degrees(np.arctan2(dirs[:, 1], dirs[:, 0])) % 360.0
    np.testing.assert_allclose(angles, np.arange(32) * 11.25, atol=1e-9)  # rounding only
    scan = World2D([]).scan(np.array([1.0, 2.0]), 0.38, 0.4)
    np.testing.assert_allclose(np.linalg.norm(scan.origins_xy - [1.0, 2.0], axis=1), 0.38, atol=1e-12)
    assert not scan.hit.any() and scan.points_xy.shape == (0, 2)


def test_wall_dead_ahead_reads_gap_to_vehicle_circle():
    # A wall 0.3 m beyond the vehicle circle along +x reads exactly 0.3 m
    # (the reading is free distance beyond the vehicle's outermost part).
    world = World2D([box(0.38 + 0.3 + 1.0, 0.0, 2.0, 4.0)])
    scan = world.scan(np.zeros(2), 0.38, 0.4)
    assert scan.distances_m[0] == pytest.approx(0.3, abs=1e-12)


# --------------------------------------------------------- settings / API
def test_speed_follows_look_ahead_equals_range():
    # Paper section 2-4: look-ahead N * Ts * v equals the sensor range.
    assert PlannerSettings().effective_speed_mps == pytest.approx(1.0)
    assert PlannerSettings(sensor_range_m=0.2).effective_speed_mps == pytest.approx(0.5)
    assert PlannerSettings(speed_mps=0.7).effective_speed_mps == 0.7
    s = PlannerSettings()
    assert s.standoff_m == pytest.approx(0.38 + 0.2)
    assert s.effective_clearance_m < s.sensor_range_m


def test_planner_interface_takes_no_map():
    for cls in PLANNERS:
        assert list(inspect.signature(cls.step).parameters) == ["self", "time_s", "position_xy", "scan"]
        assert list(inspect.signature(cls.__init__).parameters) == ["self", "start_xy", "goal_xy", "settings"]


def test_planning_never_imports_mujoco():
    code = ("import sys, quadbug_mj.planning, quadbug_mj.planning.sim2d; "
            "assert 'mujoco' not in sys.modules, 'mujoco imported'; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


BAD_PLANNER_ARGS = [
    ((np.nan, 0.0), (1.0, 0.0), "start_xy must be finite"),
    ((0.0, 0.0), (np.inf, 0.0), "goal_xy must be finite"),
    ((0.0, 0.0), (0.0, 0.0), "equals goal_xy"),
    ((0.0, 0.0, 0.0), (1.0, 0.0), "start_xy must have shape (2,)"),
    ((0.0, 0.0), [[1.0, 0.0]], "goal_xy must have shape (2,)"),
    (("a", 0.0), (1.0, 0.0), "start_xy must be an (x, y) pair"),
]


@pytest.mark.parametrize("cls", PLANNERS)
@pytest.mark.parametrize("start, goal, fragment", BAD_PLANNER_ARGS)
def test_bad_start_goal(cls, start, goal, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        cls(start, goal, DEFAULT)


@pytest.mark.parametrize("cls", PLANNERS)
@pytest.mark.parametrize("position, fragment", [
    (np.array([np.nan, 0.0]), "position_xy must be finite"),
    (np.array([0.0, np.inf]), "position_xy must be finite"),
    (np.zeros(3), r"position_xy must have shape \(2,\)"),
    ([0.0], r"position_xy must have shape \(2,\)"),
])
def test_bad_position(cls, position, fragment):
    planner = cls((0.0, 0.0), (3.0, 0.0), DEFAULT)
    scan = World2D([]).scan(np.zeros(2), 0.38, 0.4)
    with pytest.raises(ValueError, match=fragment):
        planner.step(0.0, position, scan)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"clearance_m": 0.4}, "must be < sensor_range_m"),
    ({"follow": "up"}, "follow must be 'left' or 'right'"),
    ({"horizon_steps": 0}, "horizon_steps must be an int >= 1"),
    ({"sample_time_s": float("nan")}, "sample_time_s must be a finite number > 0"),
    ({"speed_mps": -1.0}, "speed_mps must be a finite number > 0"),
    ({"hit_gap_m": 0.15}, "need hit_gap_m"),
    ({"return_radius_m": 0.01}, "return_radius_m"),
    ({"memory_size": 4}, "memory_size must be an int >= 16"),
])
def test_bad_settings(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        PlannerSettings(**kwargs)


# ------------------------------------------------------ reference shape
@pytest.mark.parametrize("cls", PLANNERS)
def test_free_space_reference_and_flight(cls):
    start, goal = np.array([0.0, 0.0]), np.array([4.0, 3.0])
    planner = cls(start, goal, DEFAULT)
    scan = World2D([]).scan(start, 0.38, 0.4)
    plan = planner.step(0.0, start, scan)
    assert plan.reference_xy.shape == (20, 2) and plan.mode is Mode.GO_TO_GOAL
    # From rest the speed ramps up linearly over speed_ramp_s = 0.5 s (25 steps):
    # point k is k steps of (k / 25) v Ts, rounding only
    spacing = np.linalg.norm(np.diff(np.vstack([start, plan.reference_xy]), axis=0), axis=1)
    np.testing.assert_allclose(spacing, 1.0 * 0.02 * np.arange(1, 21) / 25, atol=1e-12)
    for _ in range(25):  # after the ramp: v Ts apart
        plan = planner.step(0.0, start, scan)
    spacing = np.linalg.norm(np.diff(np.vstack([start, plan.reference_xy]), axis=0), axis=1)
    np.testing.assert_allclose(spacing, 1.0 * 0.02, atol=1e-12)
    u = (goal - start) / 5.0
    np.testing.assert_allclose(plan.reference_xy, start + np.outer(spacing.cumsum(), u), atol=1e-12)
    # Near the goal the reference clamps at it (the vehicle decelerates there).
    near = goal - 0.1 * u
    plan = planner.step(0.0, near, World2D([]).scan(near, 0.38, 0.4))
    np.testing.assert_allclose(plan.reference_xy[5:], np.broadcast_to(goal, (15, 2)), atol=1e-12)
    # The whole flight: straight (a start at rest on the line never leaves it;
    # 1e-9 m is rounding) and of length D (0.5 %: the last 5 cm inside the
    # arrival tolerance are not flown).
    result = run(cls(start, goal, DEFAULT), [], start, goal, max_time_s=20.0)
    assert result.outcome is Outcome.REACHED
    rel = result.path_xy - start
    cross = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
    assert cross.max() < 1e-9
    assert result.path_length_m == pytest.approx(5.0, rel=0.01)


@pytest.mark.parametrize("cls", PLANNERS)
def test_reference_cut_short_at_wall_ahead(cls):
    # Wall x = X across the line: beam 0 (along +x) sees the point (X, 0), so
    # the free run is X - standoff exactly and the reference stops there.
    x_wall = DEFAULT.vehicle_radius_m + 0.3
    world = World2D([box(x_wall + 1.0, 0.0, 2.0, 4.0)])
    planner = cls((0.0, 0.0), (5.0, 0.0), DEFAULT)
    plan = planner.step(0.0, np.zeros(2), world.scan(np.zeros(2), 0.38, 0.4))
    stop = x_wall - DEFAULT.standoff_m
    assert plan.mode is Mode.GO_TO_GOAL
    np.testing.assert_allclose(plan.reference_xy[-1], [stop, 0.0], atol=1e-12)
    assert np.linalg.norm(plan.reference_xy[-1]) < 0.4  # shorter than the look-ahead


# ---------------------------------------------------------- flights
@pytest.mark.parametrize("cls", PLANNERS)
@pytest.mark.parametrize("follow", ["left", "right"])
@pytest.mark.parametrize("range_m", [0.4, 0.2])
def test_box_on_the_line_is_passed(cls, follow, range_m):
    s = PlannerSettings(follow=follow, sensor_range_m=range_m)
    start, goal = np.array([0.0, 0.0]), np.array([6.0, 0.3])
    rec = Recorder(cls(start, goal, s))
    result = run(rec, [box(3.0, 0.0, 1.5, 1.0)], start, goal, max_time_s=60.0)
    assert result.outcome is Outcome.REACHED
    assert result.min_clearance_m > 0.0
    kinds = [e.kind for e in result.events]
    assert kinds[0] == "hit" and "leave" in kinds
    # It went round the side it was told to: left turn = positive y.
    side = np.sign(result.path_xy[np.argmin(np.abs(result.path_xy[:, 0] - 3.0)), 1])
    assert side == (1.0 if follow == "left" else -1.0)
    assert assert_reference_keeps_standoff(rec, s) > 50  # at least a second of following


def assert_reference_keeps_standoff(rec: Recorder, s: PlannerSettings) -> int:
    """No reference point is closer than the standoff in force (the minimum standoff
    while the planner flies it) to a remembered obstacle point (1e-9 relative: the
    push-out is exact to rounding; the look-up table proves the rest conservatively).
    Returns the number of boundary-following steps checked."""
    worst = math.inf
    checked = 0
    for (plan, memory), rho in zip(rec.steps, rec.standoffs):
        if plan.mode not in (Mode.FOLLOW_BOUNDARY, Mode.GO_TO_GOAL) or len(memory) == 0:
            continue
        checked += plan.mode is Mode.FOLLOW_BOUNDARY
        d = np.linalg.norm(plan.reference_xy[:, None, :] - memory[None, :, :], axis=2).min()
        worst = min(worst, d / rho)
    assert worst >= 1 - 1e-9, worst
    return checked


@pytest.mark.parametrize("cls", PLANNERS)
@pytest.mark.parametrize("follow", ["left", "right"])
@pytest.mark.parametrize("range_m", [0.4, 0.2])
def test_enclosed_goal_is_unreachable_after_one_lap(cls, follow, range_m):
    s = PlannerSettings(follow=follow, sensor_range_m=range_m)
    start, goal = np.array([0.0, 0.0]), np.array([5.0, 0.5])
    walls = ring_wall(5.0, 0.5, 3.0, 0.2)
    result = run(cls(start, goal, s), walls, start, goal, max_time_s=200.0)
    assert result.outcome is Outcome.UNREACHABLE
    assert result.min_clearance_m > 0.0
    kinds = [e.kind for e in result.events]
    assert kinds == ["hit", "unreachable"]
    hit = result.events[0]
    # About one lap: path from the hit to the end versus the perimeter of the
    # ring's outside grown by the standoff. 0.8-1.2: the loop closes within
    # return_radius (0.25 m) of H, and concave-free square corners are cut by
    # at most the tracking lag.
    lap = Polygon(box(5.0, 0.5, 3.0, 3.0)).buffer(s.standoff_m).length
    k = int(round(hit.time_s / s.sample_time_s))
    after = np.linalg.norm(np.diff(result.path_xy[k:], axis=0), axis=1).sum()
    assert 0.8 * lap < after < 1.2 * lap
    assert np.linalg.norm(result.events[1].position_xy - hit.position_xy) < s.return_radius_m


def bug2_bound_m(polygons, start, goal, standoff_m) -> float:
    """Lumelsky & Stepanov (1987): D + 1/2 sum n_i p_i, on the grown obstacles.

    p_i: perimeter of obstacle i grown by the standoff (the curve the vehicle's
    centre follows); n_i: number of intersections of the m-line with that
    grown obstacle's boundary (counted on the grown obstacle, not the original).
    """
    line = LineString([tuple(start), tuple(goal)])
    total = float(np.linalg.norm(np.asarray(goal) - np.asarray(start)))
    for poly in polygons:
        grown = Polygon(poly).buffer(standoff_m)
        cut = line.intersection(grown.exterior)
        n_i = 0 if cut.is_empty else len(getattr(cut, "geoms", [cut]))
        total += 0.5 * n_i * grown.length
    return total


# Tracking slack added to the bound: the lagged vehicle starts turning up to
# hit_gap (0.05 m) early, overshoots corners by up to ~0.15 m (the worst
# clearance loss seen in sim2d) and settles at each hit and leave: 0.5 m + 3 %.
BOUND_SLACK_M = 0.5
BOUND_SLACK_REL = 0.03


@hyp_settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_random_maps_reached_within_bug2_bound(seed):
    polygons, start, goal = random_map(seed)
    for cls in PLANNERS:
        for follow in ("left", "right"):
            s = PlannerSettings(follow=follow)
            result = run(cls(start, goal, s), polygons, start, goal, max_time_s=120.0)
            assert result.outcome is Outcome.REACHED, (seed, cls.__name__, follow, result.outcome)
            assert result.min_clearance_m > 0.0
            if cls is Bug2Planner:
                bound = bug2_bound_m(polygons, start, goal, s.standoff_m)
                assert result.path_length_m <= bound * (1 + BOUND_SLACK_REL) + BOUND_SLACK_M


STANDARD_CASES = {
    "box": ([box(3.0, 0.0, 1.5, 1.0)], (0.0, 0.0), (6.0, 0.3)),
    "wide_wall": ([box(3.0, 0.5, 0.4, 3.0)], (0.0, 0.0), (6.0, 0.0)),
    "two_boxes": ([box(2.5, 0.2, 1.0, 1.2), box(5.5, -0.3, 1.0, 1.2)], (0.0, 0.0), (8.0, 0.0)),
}


@pytest.mark.parametrize("case", sorted(STANDARD_CASES))
@pytest.mark.parametrize("follow", ["left", "right"])
def test_online_bug2_not_longer_than_bug2(case, follow):
    polygons, start, goal = STANDARD_CASES[case]
    s = PlannerSettings(follow=follow)
    lengths = {}
    for cls in PLANNERS:
        result = run(cls(start, goal, s), polygons, start, goal, max_time_s=60.0)
        assert result.outcome is Outcome.REACHED
        lengths[cls] = result.path_length_m
    # 1 % for the tracking lag, which differs between the two paths.
    assert lengths[OnlineBug2Planner] <= 1.01 * lengths[Bug2Planner]
    bound = bug2_bound_m(polygons, start, goal, s.standoff_m)
    assert lengths[Bug2Planner] <= bound * (1 + BOUND_SLACK_REL) + BOUND_SLACK_M


@hyp_settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_reference_never_closer_than_standoff(seed):
    polygons, start, goal = random_map(seed)
    for cls in PLANNERS:
        rec = Recorder(cls(start, goal, DEFAULT))
        run(rec, polygons, start, goal, max_time_s=120.0)
        assert_reference_keeps_standoff(rec, DEFAULT)


@pytest.mark.parametrize("cls", PLANNERS)
def test_events_and_goal(cls):
    start, goal = np.array([0.0, 0.0]), np.array([6.0, 0.3])
    planner = cls(start, goal, DEFAULT)
    result = run(planner, [box(3.0, 0.0, 1.5, 1.0)], start, goal, max_time_s=60.0,
                 reach_tolerance_m=0.01)
    assert result.outcome is Outcome.REACHED
    ev = result.events
    assert [e.kind for e in ev][-1] == "goal" and planner.mode is Mode.AT_GOAL
    assert ev[-1].distance_to_goal_m <= DEFAULT.goal_tolerance_m
    times = [e.time_s for e in ev]
    assert times == sorted(times)
    for e in ev:
        assert e.distance_to_goal_m == pytest.approx(np.linalg.norm(e.position_xy - goal), abs=1e-12)
    # each leave is closer to the goal than its hit by at least the margin
    hits = [e.distance_to_goal_m for e in ev if e.kind == "hit"]
    leaves = [e.distance_to_goal_m for e in ev if e.kind == "leave"]
    assert len(leaves) >= 1
    assert all(lv < h - DEFAULT.progress_margin_m for h, lv in zip(hits, leaves))
    # After AT_GOAL the reference holds the goal.
    plan = planner.step(99.0, goal + 0.01, World2D([]).scan(goal, 0.38, 0.4))
    np.testing.assert_allclose(plan.reference_xy, np.broadcast_to(goal, (20, 2)))


@pytest.mark.parametrize("cls", PLANNERS)
def test_leave_distances_decrease_by_the_margin_over_several_episodes(cls):
    """The termination argument: every leave is closer to the goal than the last
    hit and the last leave by at least delta (progress_margin_m), and the next hit
    is closer still (the m-line only approaches the goal)."""
    polygons, start, goal = STANDARD_CASES["two_boxes"]
    result = run(cls(np.array(start), np.array(goal), DEFAULT), polygons, np.array(start), np.array(goal),
                 max_time_s=60.0)
    assert result.outcome is Outcome.REACHED
    episodes = [(e.kind, e.distance_to_goal_m) for e in result.events if e.kind in ("hit", "leave")]
    leaves = [d for k, d in episodes if k == "leave"]
    assert len(leaves) >= 2, "the case must have several boundary episodes"
    delta = DEFAULT.progress_margin_m
    assert all(b < a - delta for a, b in zip(leaves, leaves[1:]))
    for (k1, d1), (k2, d2) in zip(episodes, episodes[1:]):
        assert (k1, k2) in (("hit", "leave"), ("leave", "hit"))
        assert d2 < d1 - (delta if k2 == "leave" else 0.0)


def test_m_line_overlay():
    start, goal = np.array([0.0, 0.0]), np.array([3.0, 1.0])
    scan = World2D([]).scan(np.array([0.5, 0.5]), 0.38, 0.4)
    bug2 = Bug2Planner(start, goal, DEFAULT).step(0.0, np.array([0.5, 0.5]), scan)
    online = OnlineBug2Planner(start, goal, DEFAULT).step(0.0, np.array([0.5, 0.5]), scan)
    np.testing.assert_array_equal(bug2.m_line_xy[0], start)
    np.testing.assert_array_equal(online.m_line_xy[0], [0.5, 0.5])
    np.testing.assert_array_equal(online.m_line_xy[1], goal)


def test_range_scan_shape_check():
    with pytest.raises(ValueError, match="must both be"):
        RangeScan(np.zeros((3, 2)), np.zeros((2, 2)), np.zeros(3), 0.4)


@pytest.mark.parametrize("range_m", [0.0, -0.5, math.nan])
def test_range_scan_refuses_a_range_that_is_not_positive(range_m):
    """A sensor range of 0, a negative one (-0.5: between -1 and 0, so a bound
    off by one is caught too) or NaN is refused, naming the field."""
    with pytest.raises(ValueError, match="range_m must be > 0"):
        RangeScan(np.zeros((3, 2)), np.tile((1.0, 0.0), (3, 1)), np.full(3, np.inf), range_m)


def test_range_scan_is_immutable():
    """A scan is read by the planner after the sensors moved on (its memory of
    hits): its fields cannot be rebound after the checks of __post_init__."""
    import dataclasses

    scan = RangeScan(np.zeros((3, 2)), np.tile((1.0, 0.0), (3, 1)), np.full(3, np.inf), 0.4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        scan.range_m = -1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        scan.distances_m = np.zeros(2)
    assert scan.range_m == 0.4


def test_online_m_line_direction_is_a_unit_vector_even_at_the_goal():
    """The free run and the references take the m-line direction as a unit
    vector; online-Bug2's m-line starts at the vehicle, so at the goal itself
    (zero length) it falls back to a fixed unit direction, never to 0 (which
    would make every free run infinite)."""
    goal = np.array([2.5, -1.5])
    planner = OnlineBug2Planner(np.array([0.3, -0.2]), goal, DEFAULT)
    for pos in (complex(*goal), complex(goal[0] + 1e-13, goal[1]), complex(0.3, -0.2)):
        base, u, length, _ = planner._m_line(pos)
        assert abs(u) == pytest.approx(1.0, abs=1e-12)  # round-off of one division
        assert base == pos and length == pytest.approx(abs(complex(*goal) - pos), abs=1e-15)


def test_bug2_leaves_on_the_m_lines_extension_beyond_the_goal_back_towards_it():
    """A boundary round a goal beside a thin pole crosses the m-line's line only beyond
    the goal (forest seed 17006 of the 1000-map campaign: a false "unreachable").
    Hand-worked, start (0, 0), goal (6, 0): at (6.25, -0.01) then (6.25, 0.01) the vehicle
    crossed the line 0.25 m beyond the goal; the leave's line runs from the projection
    (6.25, 0) back along -x for 0.25 m, to the goal. On the segment it is the m-line
    from the projection, 3.5 m to go from (2.5, 0)."""
    p = Bug2Planner(np.array([0.0, 0.0]), np.array([6.0, 0.0]), PlannerSettings(m_line_tolerance_m=0.005))
    assert not p._may_leave(complex(6.25, -0.01))  # 1 cm off the line, the tolerance 5 mm: not yet
    assert p._may_leave(complex(6.25, 0.01))  # crossed since the last step
    base, u, remaining, _ = p._leave_line(complex(6.25, 0.01))
    assert base == pytest.approx(complex(6.25, 0.0)) and u == pytest.approx(-1.0)
    assert remaining == pytest.approx(0.25)
    base, u, remaining, _ = p._leave_line(complex(2.5, 0.3))
    assert base == pytest.approx(complex(2.5, 0.0)) and u == pytest.approx(1.0) and remaining == pytest.approx(3.5)
    p._prev_offset_m = -0.01
    assert not p._may_leave(complex(-1.0, 0.01))  # behind the start: no leave point
