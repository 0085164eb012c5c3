"""The Bug family beside the paper's planners: Bug1, Com, Com1, Alg1, Alg2, DistBug.

Each planner's leave rule is pinned at its threshold with scripted positions and
readings (the harness of tests/test_invariants.py: one beam per seen point, the m-line
off the origin at 0.5 rad, non-default margins), its termination on an enclosed goal
(the laps its proof needs), Bug1's and Alg1's path bounds on seeded random maps, and
every flight ends with tests/invariants.py's checker, which re-derives each planner's
rule from the records (planning/com.py, alg.py, bug1.py, distbug.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from invariants import PlannerRecorder, check_planner_invariants, checked_run
from quadbug_mj.planning import (BUILTIN_PLANNERS, Alg1Planner, Alg2Planner, Bug1Planner, Bug2Planner, Com1Planner,
                                 ComPlanner, DistBugPlanner, Mode, OnlineBug2Planner, PlannerSettings,
                                 TangentBugPlanner, VisBugPlanner)
from quadbug_mj.planning.distbug import free_range_m
from quadbug_mj.planning.scan import RangeScan
from quadbug_mj.planning.sim2d import Outcome, run
from test_invariants import START, U, scan_of, world
from test_planning import BOUND_SLACK_M, BOUND_SLACK_REL, box, bug2_bound_m, random_map, ring_wall

FAMILY = (Bug1Planner, ComPlanner, Com1Planner, Alg1Planner, Alg2Planner, DistBugPlanner, TangentBugPlanner,
          VisBugPlanner)


class Script:
    """Step a planner through line-frame positions (x along the m-line from START, y
    to its left), one step per Ts, seeing chosen points on a ring of ``range_m``."""

    def __init__(self, cls, range_m=0.4, **settings):
        settings.setdefault("adaptive_standoff", False)
        self.range_m = range_m
        self.settings = PlannerSettings(sensor_range_m=range_m, **settings)
        self.planner = cls(START, START + 10.0 * U, self.settings)
        self.k = 0

    def step(self, x, y=0.0, points=()):
        here = world(x, y)
        seen = [world(*p) for p in points]
        plan = self.planner.step(self.k * 0.02, here, scan_of(here, seen, self.range_m))
        self.k += 1
        return plan

    def kinds(self):
        return [e.kind for e in self.planner.events]


def blocker(x, y=0.0):
    """A point ahead-left of (x, y) that blocks the way at once (a hit there) and lies
    behind the vehicle once it is 0.05 m farther along (tests/test_invariants.py)."""
    return [(x + 0.05, y + 0.5)]


def test_every_family_planner_is_built_in_by_its_name():
    names = {"bug1": Bug1Planner, "com": ComPlanner, "com1": Com1Planner, "alg1": Alg1Planner,
             "alg2": Alg2Planner, "distbug": DistBugPlanner, "tangentbug": TangentBugPlanner,
             "visbug": VisBugPlanner}
    for name, cls in names.items():
        assert BUILTIN_PLANNERS[name] is cls
    assert {"bug2", "online-bug2"} <= set(BUILTIN_PLANNERS)


# ------------------------------------------------------------------ leave rules
@pytest.mark.parametrize("margin", [0.17, 0.12])
def test_com_leaves_where_the_way_is_free_without_progress(margin):
    """Com asks no progress: 0.06 m past its hit point, the blocking point behind, it
    leaves; Com1 and online-Bug2 (closer by less than the margin) follow on."""
    for cls, leaves in ((ComPlanner, True), (Com1Planner, False), (OnlineBug2Planner, False)):
        s = Script(cls, progress_margin_m=margin)
        assert s.step(0.0, points=blocker(0.0)).mode is Mode.FOLLOW_BOUNDARY
        s.step(0.0, points=blocker(0.0))  # the way still blocked: no leave
        assert s.kinds() == ["hit"]
        mode = s.step(0.06).mode
        assert (mode is Mode.GO_TO_GOAL) is leaves, (cls.__name__, s.kinds())


@pytest.mark.parametrize("cls", [Com1Planner, Alg2Planner])
@pytest.mark.parametrize("margin", [0.17, 0.12])
def test_com1_leaves_only_closer_than_ever(cls, margin):
    """Com1 and Alg2: the threshold is the closest the vehicle has ever been (here 9.0 m,
    at x = 1 before it was pushed back and hit at 9.5 m), not the hit point: 0.01 m
    short of 9.0 - margin no leave (online-Bug2 leaves there: its threshold is the hit
    point's), 0.01 m past it a leave."""
    for planner_cls, threshold in ((cls, 9.0), (OnlineBug2Planner, 9.5)):
        s = Script(planner_cls, progress_margin_m=margin)
        s.step(1.0)
        s.step(0.5, points=blocker(0.5))
        assert s.kinds() == ["hit"]
        assert s.step(10.0 - (threshold - margin) - 0.01).mode is Mode.FOLLOW_BOUNDARY
        if planner_cls is cls:
            assert s.step(10.0 - (9.5 - margin) + 0.01).mode is Mode.FOLLOW_BOUNDARY  # online's leave: not Com1's
        assert s.step(10.0 - (threshold - margin) + 0.01).mode is Mode.GO_TO_GOAL, planner_cls.__name__
        assert s.kinds() == ["hit", "leave"]


@pytest.mark.parametrize("step_m", [0.1, 0.15])
def test_distbug_leaves_when_the_free_range_promises_a_step_of_progress(step_m):
    """DistBug on a 2 m lookout ring: the vehicle was at 9.0 m from the goal (x = 1),
    was pushed back and hit at x = 0.5 (9.5 m); at x = 0.56 (9.44 m) a leave needs
    d - F <= d_min - step, F >= 0.44 + step. An obstacle point straight ahead on the line at rho + F from the
    vehicle (beyond the follow range: the memory and the follower's leave test never
    see it) sets F: 0.01 m short, no leave; 0.01 m past, a leave."""
    need = (10.0 - 0.56) - 9.0 + step_m
    for f, leaves in ((need - 0.01, False), (need + 0.01, True)):
        s = Script(DistBugPlanner, range_m=2.0, progress_margin_m=step_m)
        rho = s.settings.standoff_m
        s.step(1.0)
        s.step(0.5, points=blocker(0.5))
        assert s.kinds() == ["hit"]
        x = 0.56  # the blocker behind
        mode = s.step(x, points=[(x + rho + f, 0.0)]).mode
        assert s.planner.free_range_m == pytest.approx(f, abs=1e-9)
        assert (mode is Mode.GO_TO_GOAL) is leaves, (f, s.kinds())


def test_distbug_hit_farther_than_its_leave_promised_leaves_only_as_online_bug2():
    """On a 2 m lookout (proof 1.8 m; margin 0.17 m): a leave by the second rule at
    d = 9.85 m (F = 1.8 m, d - F <= d_min - step) promises the next hit within
    d_min - step / 2 = 9.765 m; a hit 0.05 m on, at 9.80 m, breaks it (event "broken
    promise"). That episode leaves only closer than the hit and d_min by the margin
    (9.63 m): not at 9.7 m, 2 m off the line with the way free and F = 1.8 m (where the
    second rule alone would), at 9.6 m yes. Without the check the same leave and hit repeat for ever where
    the ring misses an edge (indoor-29208 with a 0.05 m fix)."""
    s = Script(DistBugPlanner, range_m=2.0, progress_margin_m=0.17)
    s.step(0.0, points=blocker(0.0))
    assert s.step(0.2, -1.0).mode is Mode.GO_TO_GOAL and s.kinds() == ["hit", "leave"]
    d_leave = math.hypot(9.8, 1.0)
    assert s.planner.free_range_m == pytest.approx(1.8)
    assert s.step(0.25, -1.0, points=blocker(0.25, -1.0)).mode is Mode.FOLLOW_BOUNDARY
    assert s.kinds() == ["hit", "leave", "hit", "broken promise"]
    d_hit = math.hypot(9.75, 1.0)
    assert d_hit > d_leave - 0.5 * 0.17  # farther than promised
    for d, leaves in ((9.7, False), (9.6, True)):  # 2 m off the line, clear of the blocker
        x = 10.0 - math.sqrt(d * d - 4.0)
        if not leaves:  # the second rule alone would leave here
            f = s.planner.free_range(complex(*world(x, -2.0)))
            assert f == pytest.approx(1.8) and d - f <= min(d_hit, d_leave) - 0.17
        mode = s.step(x, -2.0).mode
        assert (mode is Mode.GO_TO_GOAL) is leaves and (s.kinds()[-1] == "leave") is leaves


def test_distbug_free_range_against_a_hand_worked_disc():
    """A disc of radius 0.5 moving along +x meets a point at (2, 0.3) after
    2 - sqrt(0.25 - 0.09) = 1.6 m; points behind or beside it never stop it; the
    ring's limit caps the range."""
    pts = np.array([2 + 0.3j, -1 + 0j, 1 + 0.6j])
    assert free_range_m(pts, 1 + 0j, 0.5, 5.0) == pytest.approx(1.6, abs=1e-12)
    assert free_range_m(pts, 1 + 0j, 0.5, 1.2) == 1.2
    assert free_range_m(pts * 1j, 1j, 0.5, 5.0) == pytest.approx(1.6, abs=1e-12)  # turned with u
    assert free_range_m(np.zeros(0, complex), 1 + 0j, 0.5, 3.0) == 3.0


@pytest.mark.parametrize("cls", [Alg1Planner, Alg2Planner])
def test_alg_turns_back_at_a_hit_beside_a_stored_hit_point(cls):
    """Alg1 and Alg2 store their hit and leave points; a hit within the return radius
    of a stored one follows the other way (event "reverse"), the next hit the usual
    way again."""
    s = Script(cls, progress_margin_m=0.1, return_radius_m=0.3)
    s.step(0.0, points=blocker(0.0))
    assert s.planner.following_side == "left"
    s.step(0.2)  # 0.2 m closer on the m-line, the way free: a leave (H and L stored)
    assert s.kinds() == ["hit", "leave"]
    s.step(0.1, points=blocker(0.1))  # pushed back: a hit 0.1 m from both
    assert s.kinds() == ["hit", "leave", "hit", "reverse"]
    assert s.planner.following_side == "right"
    s.step(0.35)  # closer than that hit and the leave by the margin: a leave
    assert s.kinds()[-1] == "leave"
    s.step(2.0, points=blocker(2.0))  # a hit far from every stored point: the settings' side
    assert s.kinds()[-1] == "hit" and s.planner.following_side == "left"


def test_alg_turns_back_once_while_following_at_a_stored_point():
    """While following, back within the return radius of a stored point (away from the
    episode's own hit point): one turn back ("reverse"), not a second."""
    s = Script(Alg2Planner, progress_margin_m=0.1, return_radius_m=0.3)
    s.step(0.0, points=blocker(0.0))
    s.step(0.2)
    s.step(3.0, points=blocker(3.0))  # a hit 2.8 m on
    assert s.kinds() == ["hit", "leave", "hit"]
    s.step(2.0, 1.0)  # away from this hit point (departed)
    s.step(0.1, 0.1)  # beside the stored hit point of the first episode
    assert s.kinds() == ["hit", "leave", "hit", "reverse"] and s.planner.following_side == "right"
    s.step(1.5, 1.0)
    s.step(0.15, 0.1)
    assert s.kinds().count("reverse") == 1


@pytest.mark.parametrize("cls", [Alg1Planner, Alg2Planner])
def test_alg_turns_back_once_an_episode_past_two_stored_points(cls):
    """Two earlier episodes stored hit and leave points at x = 0, 0.2 and 3.0, 3.2 (margin
    0.1 m, return radius 0.3 m); the third, from a hit at x = 6, comes beside the second's
    (one "reverse": the follower turns right), departs, and comes beside the first's: no
    second turn back, the side kept. Every event's distance is its point's to the goal."""
    s = Script(cls, progress_margin_m=0.1, return_radius_m=0.3)
    for x in (0.0, 3.0):
        s.step(x, points=blocker(x))
        s.step(x + 0.2)
    s.step(6.0, points=blocker(6.0))
    assert s.kinds() == ["hit", "leave", "hit", "leave", "hit"]
    s.step(5.0, 1.0)
    s.step(3.1, 0.1)
    assert s.kinds()[-1] == "reverse" and s.planner.following_side == "right"
    s.step(2.0, 1.0)
    s.step(0.1, 0.1)
    assert s.kinds().count("reverse") == 1 and s.planner.following_side == "right"
    goal = s.planner.goal_xy
    for e in s.planner.events:
        assert e.distance_to_goal_m == pytest.approx(float(np.hypot(*(e.position_xy - goal))), abs=1e-12)


@pytest.mark.parametrize("range_m, wall_x, low, end_y", [(2.0, 2.0, -1.0, 0.5), (1.2, 1.2, -0.6, 0.4)])
def test_tangent_bug_heads_for_the_tangent_of_an_endpoint_it_sees(range_m, wall_x, low, end_y):
    """A wall across the way, seen whole from the origin, its upper end nearer the line
    than its lower one: the motion to goal heads for the point where the line from the
    vehicle touches the upper end's disc of the standoff (hand-worked: the end E seen
    from the origin, standoff rho: the tangent at angle arg(E) + asin(rho / |E|), at
    sqrt(|E|^2 - rho^2)), and keeps it a step on (the tangent from there)."""
    s = PlannerSettings(sensor_range_m=range_m)
    rho = s.standoff_m
    planner = TangentBugPlanner(np.zeros(2), np.array([6.0, 0.0]), s)
    ys = np.linspace(low, end_y, 16)
    plan = planner.step(0.0, np.zeros(2), scan_of(np.zeros(2), np.c_[np.full_like(ys, wall_x), ys], range_m))
    end = complex(wall_x, end_y)
    heading = np.angle(end) + math.asin(rho / abs(end))
    tangent = math.sqrt(abs(end) ** 2 - rho ** 2) * complex(math.cos(heading), math.sin(heading))
    assert plan.mode is Mode.GO_TO_GOAL
    assert complex(*planner.subgoal_xy) == pytest.approx(tangent, abs=1e-9)
    np.testing.assert_allclose(plan.m_line_xy[1], planner.subgoal_xy)
    # 5 cm on toward it, the same end seen: its heuristic falls, the heading is kept (the
    # tangent from there), no switch to the goal
    p1 = 0.05 * tangent / abs(tangent)
    here = np.array([p1.real, p1.imag])
    planner.step(0.02, here, scan_of(here, np.c_[np.full_like(ys, wall_x), ys], range_m))
    rel = end - p1
    heading = np.angle(rel) + math.asin(rho / abs(rel))
    tangent1 = p1 + math.sqrt(abs(rel) ** 2 - rho ** 2) * complex(math.cos(heading), math.sin(heading))
    assert complex(*planner.subgoal_xy) == pytest.approx(tangent1, abs=1e-9)


@pytest.mark.parametrize("range_m", [2.0, 1.2])
def test_tangent_bug_heads_for_the_goal_when_its_way_is_free_beside_a_wall(range_m):
    """A wall beside the way (from 0.1 m past the standoff up): the ring sees its lower end,
    an endpoint as in the test above, but the disc toward the goal passes below it
    (its free range reaches the ring's proof: independent disc-clearance check here), so
    the motion to goal heads for the goal itself, not the endpoint's tangent."""
    s = PlannerSettings(sensor_range_m=range_m)
    wall_x = 0.5 * range_m
    planner = TangentBugPlanner(np.zeros(2), np.array([6.0, 0.0]), s)
    ys = np.linspace(s.standoff_m + 0.1, s.standoff_m + 0.3, 12)
    wall = np.c_[np.full_like(ys, wall_x), ys]
    seen = scan_of(np.zeros(2), wall, range_m)
    # and 32 beams all round that see nothing (the wall's ends are then endpoints)
    a = np.linspace(0.0, 2.0 * np.pi, 32, endpoint=False) + 0.05
    free = np.c_[np.cos(a), np.sin(a)]
    scan = RangeScan(np.r_[seen.origins_xy, s.vehicle_radius_m * free], np.r_[seen.directions_xy, free],
                     np.r_[seen.distances_m, np.full(32, np.inf)], range_m)
    plan = planner.step(0.0, np.zeros(2), scan)
    assert np.abs(wall[:, 1]).min() > s.standoff_m  # the disc along y = 0 clears every point
    assert plan.mode is Mode.GO_TO_GOAL
    np.testing.assert_allclose(planner.subgoal_xy, [6.0, 0.0], atol=0.0)


def test_tangent_bug_with_a_range_near_zero_flies_as_a_contact_bug():
    """Kamon et al.: with a range near zero TangentBug reduces to a contact bug. On a
    0.12 m ring (F at most range - clearance = 0.06 m) its flight on a seeded random map
    reaches the goal, and every leave passes the checker's d(x, T) - F < d_followed - delta
    with F <= 0.06 m: a leave only closer to the goal than every point of the followed
    boundary, grown by the standoff, by nearly delta."""
    s = PlannerSettings(sensor_range_m=0.12, clearance_m=0.06, min_clearance_m=0.05)
    for seed in SEEDS[:1]:
        polygons, start, goal = random_map(seed)
        result = checked_run(TangentBugPlanner(start, goal, s), polygons, start, goal, max_time_s=200.0)
        assert result.outcome is Outcome.REACHED and result.min_clearance_m > 0.0, seed


@pytest.mark.parametrize("margin", [0.6, 0.72])
def test_visbug_cuts_to_the_m_line_point_its_ring_proves_and_no_farther(margin):
    """VisBug on the paper's ring (its proof reaches R + 0.4 - standoff = 0.2 m): 0.12 m
    beside the m-line (on the side away from the hit's blocker, behind it) the points in
    sight span +-0.16 m of the projection; the cut needs one closer than the hit point by
    the margin, along > margin. At along = margin - 0.17 m, just short, no leave; 0.02 m
    farther, a leave toward Q = (margin + 0.01, 0) (recorded in ``shortcuts``), and the
    next step flies toward Q, not along the line."""
    s = Script(VisBugPlanner, progress_margin_m=margin)
    s.step(0.0, points=blocker(0.0))
    reach = s.settings.vehicle_radius_m + s.settings.sensor_range_m - s.settings.standoff_m
    half = math.sqrt(reach ** 2 - 0.12 ** 2)
    a_short = margin - half - 0.01
    assert s.step(a_short, -0.12).mode is Mode.FOLLOW_BOUNDARY and s.kinds() == ["hit"]
    a_past = margin - half + 0.01
    assert s.step(a_past, -0.12).mode is Mode.GO_TO_GOAL and s.kinds() == ["hit", "leave"]
    (t, q), = s.planner.shortcuts
    np.testing.assert_allclose(q, world(a_past + half), atol=1e-9)
    plan = s.step(a_past, -0.12)
    toward = plan.reference_xy[-1] - world(a_past, -0.12)
    to_q = q - world(a_past, -0.12)
    assert float(toward @ to_q) / (np.linalg.norm(toward) * np.linalg.norm(to_q)) > 0.999


def test_visbug_cuts_only_where_its_memory_leaves_the_way_free():
    """On a 2 m lookout (proof 1.8 m): a point P = (1.25, -1.2) seen at (1.25, -1.85) (1.85 m
    off the m-line, past the proof: no cut there) and not seen again. From (0.9, -1.75) the
    m-line points in sight span along 0.17 (the margin) to 0.9 + sqrt(1.8^2 - 1.75^2); the
    straight way to each of them passes within the standoff of P (checked here on 400 of
    them, by the point-to-segment distance), so VisBug does not cut; without P it cuts to the
    farthest (analytic)."""
    margin, reach = 0.17, 1.8
    x3 = (0.9, -1.75)
    p = (1.25, -1.2)
    half = math.sqrt(reach ** 2 - x3[1] ** 2)
    for remembered in (False, True):
        s = Script(VisBugPlanner, range_m=2.0, progress_margin_m=margin)
        assert s.settings.vehicle_radius_m + 2.0 - s.settings.standoff_m == pytest.approx(reach)
        s.step(0.0, points=blocker(0.0))
        assert s.step(1.25, -1.85, points=[p] if remembered else ()).mode is Mode.FOLLOW_BOUNDARY
        mode = s.step(*x3).mode
        if not remembered:
            assert mode is Mode.GO_TO_GOAL and s.kinds() == ["hit", "leave"]
            np.testing.assert_allclose(s.planner.shortcuts[0][1], world(x3[0] + half), atol=1e-9)
            continue
        a, q = np.array(x3), np.stack([np.linspace(margin, x3[0] + half, 400), np.zeros(400)], axis=1)
        d = q - a
        t = np.clip(((np.array(p) - a) @ d.T) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        gap = np.linalg.norm(a + t[:, None] * d - np.array(p), axis=1)
        assert gap.max() < s.settings.standoff_m  # every cut runs into P: none is free
        assert mode is Mode.FOLLOW_BOUNDARY and s.kinds() == ["hit"] and not s.planner.shortcuts


def test_visbug_does_not_cut_through_a_gap_its_follower_treats_as_shut():
    """Two remembered posts 1.19 m apart at y = -1.1 (each seen once from 1.85 m off the
    m-line, where no cut is in the proof), straight above (0.8, -1.75): the disc of the
    standoff (0.58 m) would pass between them (0.595 m each side of the vertical way), but
    they are closer than the follower's link (1.2 m): a shut gap. Every straight way from
    there to an m-line point in sight crosses the segment between the posts (checked on
    400 of them), so VisBug does not cut; without the posts it cuts."""
    margin, reach = 0.17, 1.8
    x3 = np.array([0.8, -1.75])
    posts = np.array([[0.8 - 0.595, -1.1], [0.8 + 0.595, -1.1]])
    half = math.sqrt(reach ** 2 - x3[1] ** 2)
    for remembered in (False, True):
        s = Script(VisBugPlanner, range_m=2.0, progress_margin_m=margin)
        assert 2 * s.settings.standoff_m < posts[1, 0] - posts[0, 0] < s.planner._link_m
        s.step(0.0, points=blocker(0.0))
        for post in posts:
            assert s.step(post[0], -1.85, points=[tuple(post)] if remembered else ()).mode is Mode.FOLLOW_BOUNDARY
        mode = s.step(*x3).mode
        if not remembered:
            assert mode is Mode.GO_TO_GOAL and s.kinds() == ["hit", "leave"]
            continue
        along = np.linspace(max(x3[0] - half, margin), x3[0] + half, 400)
        # the way to (a, 0) meets y = -1.1 at x3 + (a - x3) (0.65 / 1.75): between the posts?
        cross_x = x3[0] + (along - x3[0]) * (-1.1 - x3[1]) / (0.0 - x3[1])
        assert ((cross_x > posts[0, 0]) & (cross_x < posts[1, 0])).all()
        assert mode is Mode.FOLLOW_BOUNDARY and s.kinds() == ["hit"] and not s.planner.shortcuts


# ------------------------------------------------------------ flights (sim2d)
def grown_perimeter(polygons, standoff_m) -> float:
    return sum(Polygon(p).buffer(standoff_m).exterior.length for p in polygons)


@pytest.mark.parametrize("cls", FAMILY)
def test_enclosed_goal_unreachable_after_the_laps_its_proof_needs(cls):
    """A goal inside a closed square ring: every planner here ends "unreachable"; DistBug,
    TangentBug, Com, Com1 and Alg2 after a fallback lap under the hit point's threshold
    and online-Bug2's local free test (their own rules are no proof), Bug1, Alg1 and
    VisBug after one lap (Bug2's and Bug1's proofs). The path
    is the way to the ring plus that many perimeters of its outside grown by the standoff
    (the curve the centre follows): within 10 % (the corners are flown inside the
    offset curve, the approach and the closing's return radius)."""
    s = PlannerSettings(return_radius_m=0.3, progress_margin_m=0.12)
    walls = ring_wall(5.0, 0.0, 3.0, 0.2)
    start, goal = np.array([0.0, 0.2]), np.array([5.0, 0.0])
    rec = PlannerRecorder(cls(start, goal, s))
    result = run(rec, walls, start, goal, max_time_s=200.0)
    counts = check_planner_invariants(rec)
    assert result.outcome is Outcome.UNREACHABLE and result.min_clearance_m > 0.0
    kinds = [e.kind for e in result.events]
    laps = 2 if cls in (DistBugPlanner, TangentBugPlanner, ComPlanner, Com1Planner, Alg2Planner) else 1
    assert kinds == (["hit", "fallback lap", "unreachable"] if laps == 2 else ["hit", "unreachable"])
    assert counts["return_checks"] > 0
    outside = Polygon([(3.5, -1.5), (6.5, -1.5), (6.5, 1.5), (3.5, 1.5)]).buffer(s.standoff_m).exterior.length
    approach = 3.5 - s.standoff_m
    assert 0.9 * laps * outside < result.path_length_m - approach < 1.1 * laps * outside + s.return_radius_m


SEEDS = (11, 257, 4093)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("follow", ["left", "right"])
def test_family_on_random_maps_reaches_within_its_bound(seed, follow):
    """Seeded random maps of disjoint convex obstacles (reachable): every planner but Com
    reaches the goal; Com never claims "unreachable" there (a false verdict) and never
    touches; Bug1 within Lumelsky and Stepanov's D + 1.5 sum p_i, VisBug within Bug2's
    bound, Alg1 within Bug2's bound plus one perimeter per obstacle (its way back), on
    the grown obstacles with the
    Bug2 test's tracking slack (tests/test_planning.py); every flight's invariants."""
    polygons, start, goal = random_map(seed)
    s = PlannerSettings(follow=follow, progress_margin_m=0.12)
    d = float(np.linalg.norm(goal - start))
    p_sum = grown_perimeter(polygons, s.standoff_m)
    for cls in FAMILY:
        result = checked_run(cls(start, goal, s), polygons, start, goal, max_time_s=150.0)
        assert result.min_clearance_m > 0.0, (seed, cls.__name__)
        if cls is ComPlanner:
            assert result.outcome is not Outcome.UNREACHABLE
            continue
        assert result.outcome is Outcome.REACHED, (seed, follow, cls.__name__, result.outcome)
        if cls is Bug1Planner:
            assert result.path_length_m <= (d + 1.5 * p_sum) * (1 + BOUND_SLACK_REL) + BOUND_SLACK_M
        if cls is VisBugPlanner:  # at most Bug2's bound (Lumelsky and Skewis)
            bound = bug2_bound_m(polygons, start, goal, s.standoff_m)
            assert result.path_length_m <= bound * (1 + BOUND_SLACK_REL) + BOUND_SLACK_M
        if cls is Alg1Planner:
            bound = bug2_bound_m(polygons, start, goal, s.standoff_m) + p_sum
            assert result.path_length_m <= bound * (1 + BOUND_SLACK_REL) + BOUND_SLACK_M


def test_bug1_goes_round_the_whole_obstacle_and_leaves_at_its_closest_point():
    """A 1.6 x 1.0 m box across the line: Bug1 flies all round it (the path's bearing
    from the box's centre sweeps a full turn before the "closest" event), then leaves
    within the return radius of the offset curve's point nearest the goal (analytic:
    the goal lies beyond the box's far face, so that point is the far face's foot of the
    perpendicular, pushed out by the standoff)."""
    s = PlannerSettings(return_radius_m=0.3)
    start, goal = np.array([0.0, 0.0]), np.array([6.0, 0.3])
    rec = PlannerRecorder(Bug1Planner(start, goal, s))
    result = run(rec, [box(3.0, 0.0, 1.0, 1.6)], start, goal, max_time_s=120.0)
    check_planner_invariants(rec)
    assert result.outcome is Outcome.REACHED
    kinds = [e.kind for e in result.events]
    assert kinds[:3] == ["hit", "closest", "leave"]
    t_closest = result.events[1].time_s
    k = int(round(t_closest / s.sample_time_s))
    rel = result.path_xy[:k + 1] - np.array([3.0, 0.0])
    sweep = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    assert abs(sweep[-1] - sweep[0]) > 2 * math.pi - 0.35  # all round, to the return radius
    foot = np.array([3.5 + s.standoff_m, 0.3])  # the far face x = 3.5, the goal's y
    assert np.linalg.norm(result.events[2].position_xy - foot) < s.return_radius_m


@pytest.mark.parametrize("follow", ["left", "right"])
def test_bug1_follows_the_settings_side_and_flies_the_shorter_way_to_its_closest_point(follow):
    """A 1.0 x 1.6 m box across the line, the goal 0.5 m to its left beyond it: the
    closest point lies 0.4 of the lap round one way and 0.6 the other. Either side, Bug1
    starts round the box as online-Bug2 does (its positions 0.3 s after the hit are
    online-Bug2's: the settings' side) and flies from "closest" to "leave" at most half a
    lap (turning back when the point lies beyond half: following right), plus the return
    radius."""
    s = PlannerSettings(return_radius_m=0.3, follow=follow)
    start, goal = np.array([0.0, 0.0]), np.array([6.0, 0.5])
    obstacles = [box(3.0, 0.0, 1.0, 1.6)]
    rec = PlannerRecorder(Bug1Planner(start, goal, s))
    r = run(rec, obstacles, start, goal, max_time_s=120.0)
    check_planner_invariants(rec)
    other = run(OnlineBug2Planner(start, goal, s), obstacles, start, goal, max_time_s=120.0)
    assert r.outcome is Outcome.REACHED and [e.kind for e in r.events][:3] == ["hit", "closest", "leave"]
    k_hit, k_closest, k_leave = (int(round(e.time_s / s.sample_time_s)) for e in r.events[:3])
    k_other = int(round(other.events[0].time_s / s.sample_time_s))
    assert k_other == k_hit
    np.testing.assert_allclose(r.path_xy[k_hit:k_hit + 16], other.path_xy[k_hit:k_hit + 16], atol=1e-9)

    def flown(a, b):
        return float(np.linalg.norm(np.diff(r.path_xy[a:b + 1], axis=0), axis=1).sum())

    lap = flown(k_hit, k_closest)
    assert flown(k_closest, k_leave) <= 0.5 * lap + s.return_radius_m


def test_bug1_that_cannot_leave_at_its_closest_point_flies_a_fallback_lap_then_says_unreachable():
    """Scripted (margin 0.17 m, return radius 0.3 m): a hit at H = (0, 0); on the lap
    L = (0.5, -1) is closer than H with the way free, so the lap's closing at H is
    "closest" (no verdict) and leave_point_xy is L; at L the way is shut (a point ahead),
    so no leave, and the next closing is a "fallback lap", not a verdict; only the
    fallback lap's own closing, with no leave on it, is "unreachable"."""
    r = 0.3
    s = Script(Bug1Planner, progress_margin_m=0.17, return_radius_m=r)
    s.step(0.0, points=blocker(0.0))
    assert s.step(0.5, -1.0).mode is Mode.FOLLOW_BOUNDARY  # a candidate, no leave while exploring
    np.testing.assert_allclose(s.planner.leave_point_xy, world(0.5, -1.0), atol=1e-12)

    def lap(shut):  # out from near H and back within the return radius (the closest approach last)
        modes = []
        for c in (0.5 * r, 1.5 * r, r - 0.01, 2 * r + 0.05, 2 * r + 1.5, 2 * r + 0.05, r + 0.02, r - 0.01, r - 0.005):
            modes.append(s.step(-c, 0.0, points=blocker(-c) if shut else ()).mode)
        return modes

    lap(False)
    assert s.kinds() == ["hit", "closest"]
    for _ in range(2):  # at L with the way shut: no leave
        assert s.step(0.5, -1.0, points=[(0.55, -0.5)]).mode is Mode.FOLLOW_BOUNDARY
    modes = lap(True)
    assert s.kinds() == ["hit", "closest", "fallback lap", "unreachable"]
    first = modes.index(Mode.UNREACHABLE)
    assert Mode.UNREACHABLE not in modes[:first] and all(m is Mode.UNREACHABLE for m in modes[first:])


def test_bug1_on_its_fallback_lap_leaves_where_online_bug2_would():
    """As above up to the fallback lap (the way at L shut); on that lap a point 0.7 m on,
    closer than H by more than the margin with the way free, is a leave (online-Bug2's
    rule, not "the closest point" any more), and the vehicle goes to the goal."""
    r = 0.3
    s = Script(Bug1Planner, progress_margin_m=0.17, return_radius_m=r)
    s.step(0.0, points=blocker(0.0))
    s.step(0.5, -1.0)
    for c in (0.5 * r, 1.5 * r, r - 0.01, 2 * r + 0.05, 2 * r + 1.5, 2 * r + 0.05, r + 0.02, r - 0.01, r - 0.005):
        s.step(-c, 0.0)
    assert s.kinds() == ["hit", "closest"]
    for _ in range(2):
        s.step(0.5, -1.0, points=[(0.55, -0.5)])
    for c in (0.5 * r, 1.5 * r, r - 0.01, 2 * r + 0.05, 2 * r + 1.5, 2 * r + 0.05, r + 0.02, r - 0.01, r - 0.005):
        s.step(-c, 0.0, points=blocker(-c))
        if s.kinds()[-1] == "fallback lap":
            break
    assert s.kinds() == ["hit", "closest", "fallback lap"]
    assert s.step(0.7, 0.4).mode is Mode.GO_TO_GOAL
    assert s.kinds() == ["hit", "closest", "fallback lap", "leave"]


def test_com_does_not_terminate_in_a_trap_the_others_leave():
    """A long U-shaped trap open away from the goal (Lumelsky and Stepanov's example of
    Com's failure): Com leaves each arm's outside as soon as the way looks clear, flies
    back into the cup and circles until the time runs out; the terminating planners
    reach the goal."""
    trap = [box(6.0, 5.0, 0.4, 6.0), box(4.5, 8.0, 3.4, 0.4), box(4.5, 2.0, 3.4, 0.4)]
    start, goal = np.array([1.0, 5.0]), np.array([9.5, 5.0])
    s = PlannerSettings()
    for cls in FAMILY:
        result = checked_run(cls(start, goal, s), trap, start, goal, max_time_s=60.0)
        assert result.min_clearance_m > 0.0
        expected = Outcome.TIMEOUT if cls is ComPlanner else Outcome.REACHED
        assert result.outcome is expected, (cls.__name__, result.outcome)


# ------------------------------------------------------------ flights (MuJoCo)
@pytest.mark.long
@pytest.mark.parametrize("name", ["bug1", "com", "com1", "alg1", "alg2", "distbug", "tangentbug", "visbug"])
def test_family_flies_the_papers_scenario_2_in_mujoco(name):
    """Each planner by its name on the paper's scenario 2 (MuJoCo's plant, the default
    controller): reached, no contact, the truth within the arrival radius, and the
    planner's invariants on the MuJoCo flight; Bug1 flies at least a lap of the first
    obstacle more than online-Bug2 (its whole lap before leaving)."""
    from invariants import checked_fly_mission
    from quadbug_mj.mission import MissionSettings

    result = checked_fly_mission("paper-2", MissionSettings(planner=name))
    assert result.outcome.value == "reached", (name, result.outcome)
    assert result.contacts == 0 and result.min_clearance_m > 0.0
    if name == "bug1":
        online = checked_fly_mission("paper-2", MissionSettings(planner="online-bug2"))
        assert result.path_length_m > online.path_length_m + 2.0 * math.pi * 0.38


@pytest.mark.parametrize("cls", [Bug2Planner, Alg1Planner])
def test_bug2_after_a_leave_beyond_the_goal_flies_back_along_the_line(cls):
    """A leave on the m-line's extension beyond the goal (a boundary round the goal
    crosses it there) flies the line back to the goal from the vehicle's projection, a
    look-ahead at a time: no reference point farther than the look-ahead (the flight
    speed x N Ts, 0.4 m) from the vehicle, every one nearer the goal than the vehicle.
    (The segment's end put all 20 on the goal, 1 m off through what lay between: a
    contact on indoor seed 29991.)"""
    s = Script(cls, progress_margin_m=0.12)
    s.step(8.0, points=blocker(8.0))
    assert s.kinds() == ["hit"]
    s.step(11.0)  # 1 m beyond the goal on the line's extension, the way back free
    assert s.kinds() == ["hit", "leave"]
    plan = s.step(11.0)
    here, goal = world(11.0), world(10.0)
    look = s.settings.effective_speed_mps * s.settings.horizon_steps * s.settings.sample_time_s
    reach = np.linalg.norm(plan.reference_xy - here, axis=1)
    assert plan.mode is Mode.GO_TO_GOAL and reach.max() <= look + 1e-9
    assert (np.linalg.norm(plan.reference_xy - goal, axis=1) < 1.0).all()


@pytest.mark.long
def test_paper_scripts_fly_the_planners_named(tmp_path):
    """``scenarios/paper_2.py --planner bug1 --planner tangentbug``: those two flights,
    their folders and the comparison figure read back; an unknown name exits 2 before
    any folder is made."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "scenarios" / "paper_2.py"
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    r = subprocess.run([sys.executable, str(script), "--no-video", "--out", str(tmp_path),
                        "--planner", "bug1", "--planner", "tangentbug"], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    for name in ("bug1", "tangentbug"):
        result = json.loads((tmp_path / f"paper-2-{name}" / "result.json").read_text())
        assert result["outcome"] == "reached" and result["planner"] == name
    assert not (tmp_path / "paper-2-bug2").exists()
    assert (tmp_path / "paper-2-comparison.png").read_bytes()[:4] == b"\x89PNG"
    bad = tmp_path / "bad"
    r = subprocess.run([sys.executable, str(script), "--no-video", "--out", str(bad), "--planner", "bug3"],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 2 and "bug3" in r.stderr and "Traceback" not in r.stderr
    assert not bad.exists()


def test_tangent_bug_motion_to_goal_cannot_circle_an_obstacle():
    """Two boxes on the paper's ring: heading for endpoint after endpoint of what it sees,
    the motion to goal went round the second box for ever (the heuristic never rising by
    delta on any one endpoint). The watchdog (no delta nearer the goal over 2 pi (R +
    range) of path) sends it straight to a hit: reached, with the invariants."""
    polygons = [box(4.0, 5.0, 0.6, 3.0), box(7.0, 5.5, 0.6, 4.0)]
    start, goal = np.array([1.0, 5.0]), np.array([9.5, 5.0])
    result = checked_run(TangentBugPlanner(start, goal, PlannerSettings()), polygons, start, goal, max_time_s=120.0)
    assert result.outcome is Outcome.REACHED and result.min_clearance_m > 0.0


def test_visbug_cut_beyond_the_goal_flies_straight_to_its_point():
    """A cut from beyond the goal (along 10.1 of 10, 0.12 m beside the line; the goal,
    0.16 m away, is the m-line point nearest it in sight): the motion flies straight at
    that point, the first reference point on the segment to it. (Ending the cut once
    past Q's along-coordinate flew Bug2's line back from the projection instead, which
    inside a room's corner lay in its wall: a hit at once, a threshold never reached, a
    false "unreachable" on indoor seeds 29039 and 29046.)"""
    s = Script(VisBugPlanner, progress_margin_m=0.12)
    s.step(9.5, points=blocker(9.5))
    assert s.kinds() == ["hit"]
    s.step(10.1, -0.12)
    assert s.kinds() == ["hit", "leave"]
    (t, q), = s.planner.shortcuts
    np.testing.assert_allclose(q, world(10.0), atol=1e-9)
    plan = s.step(10.1, -0.12)
    here = world(10.1, -0.12)
    first, to_q = plan.reference_xy[0] - here, q - here
    assert float(first @ to_q) / (np.linalg.norm(first) * np.linalg.norm(to_q)) > 0.999


def test_visbug_after_a_failed_cut_proves_nothing_without_a_fallback_lap():
    """On a 2 m lookout (proof 1.8 m): a cut from (0.5, -1) toward Q = (2.0, 0) meets an
    obstacle before the m-line, a hit 0.9 m off it. Bug2's proof needs its hit point on
    the line: the lap back at that hit is a "fallback lap" (not "unreachable"), which
    leaves under online-Bug2's rule (0.7 m on, closer than that hit by the margin, the way
    free) and flies straight at the goal (the m-line's projection 0.9 m to the side
    would run through whatever lies between); no cut after the failed one."""
    r = 0.3
    s = Script(VisBugPlanner, range_m=2.0, progress_margin_m=0.6, return_radius_m=r)
    s.step(0.0, points=blocker(0.0))
    s.step(0.5, -1.0)
    assert s.kinds() == ["hit", "leave"] and len(s.planner.shortcuts) == 1
    x2, y2 = 0.6, -0.9
    s.step(x2, y2, points=[(1.10, -0.58)])  # ahead on the way to Q: blocked at once
    assert s.kinds() == ["hit", "leave", "hit"]
    for c in (0.5 * r, 1.5 * r, r - 0.01, 2 * r + 0.05, 2 * r + 1.5, 2 * r + 0.05, r + 0.02, r - 0.01):
        s.step(x2 - c, y2)
    assert s.kinds() == ["hit", "leave", "hit"]
    assert s.step(x2 - (r - 0.005), y2).mode is Mode.FOLLOW_BOUNDARY
    assert s.kinds() == ["hit", "leave", "hit", "fallback lap"]
    assert s.step(x2 + 0.7, y2).mode is Mode.GO_TO_GOAL and s.kinds()[-1] == "leave"
    assert len(s.planner.shortcuts) == 1
    here = world(x2 + 0.7, y2)
    plan = s.step(x2 + 0.7, y2)
    first, to_goal = plan.reference_xy[0] - here, world(10.0) - here
    assert float(first @ to_goal) / (np.linalg.norm(first) * np.linalg.norm(to_goal)) > 0.999
