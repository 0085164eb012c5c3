"""Truthful verdicts in tight places (issue 8), in the pure-numpy 2-D world.

Independent references: the geometry of each map (a doorway's width against
``2 (R + c_min)``, a goal's distance to a wall), and for the property test
shapely's reachability of the goal by a disc of radius ``R + c_min``: the free
space (arena minus the obstacles grown by ``R + c_min``) must hold start and
goal in one connected piece. A planner that loops until the time limit ends
TIMEOUT and fails every test here.
"""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Point, Polygon, box as shapely_box
from shapely.ops import unary_union

from quadbug_mj.planning import Bug2Planner, Mode, OnlineBug2Planner, PlannerSettings
from quadbug_mj.planning.sim2d import Outcome, run

PLANNERS = (Bug2Planner, OnlineBug2Planner)
DEFAULT = PlannerSettings()
R = DEFAULT.vehicle_radius_m
C_MIN = DEFAULT.min_clearance_m
WALL_M = 0.2


def rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)


def arena_with_opening(width_m: float, *, wall_x: float = 2.0, door_y: float = 2.0,
                       size=(5.0, 4.0)) -> list[np.ndarray]:
    """A closed arena 0..W x 0..H split by a wall at ``wall_x`` whose only
    opening is ``width_m`` wide, centred at ``door_y`` (0: no opening)."""
    w, h = size
    t = WALL_M
    polys = [rect(-t, -t, w + t, 0.0), rect(-t, h, w + t, h + t), rect(-t, 0.0, 0.0, h), rect(w, 0.0, w + t, h)]
    if width_m > 0:
        polys.append(rect(wall_x, 0.0, wall_x + t, door_y - width_m / 2))
        polys.append(rect(wall_x, door_y + width_m / 2, wall_x + t, h))
    else:
        polys.append(rect(wall_x, 0.0, wall_x + t, h))
    return polys


def fly(cls, polys, start, goal, settings=DEFAULT, max_time_s=240.0):
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    return run(cls(start, goal, settings), polys, start, goal, max_time_s=max_time_s)


def laps_after_hit(result, lap_m: float) -> float:
    hit = [e for e in result.events if e.kind == "hit"][-1]  # the episode that ended it
    k = int(round(hit.time_s / DEFAULT.sample_time_s))
    return float(np.linalg.norm(np.diff(result.path_xy[k:], axis=0), axis=1).sum()) / lap_m


@pytest.mark.parametrize("cls", PLANNERS)
def test_doorway_just_wider_than_the_minimum_is_flown(cls):
    width = 2 * (R + C_MIN) + 0.1  # the doorway: 0.1 m wider than 2 (R + c_min)
    result = fly(cls, arena_with_opening(width), (0.8, 1.0), (4.0, 3.0))
    assert result.outcome is Outcome.REACHED, result.outcome
    assert result.min_clearance_m > 0.0
    # the paper's fixed standoff (R + c = 0.58 m > width / 2) cannot: it calls it unreachable
    paper = fly(cls, arena_with_opening(width), (0.8, 1.0), (4.0, 3.0),
                PlannerSettings(adaptive_standoff=False))
    assert paper.outcome is Outcome.UNREACHABLE


@pytest.mark.parametrize("cls", PLANNERS)
def test_slit_narrower_than_the_vehicle_is_unreachable_after_about_one_lap(cls):
    width = 2 * R - 0.1  # the slit: 0.1 m narrower than the vehicle
    result = fly(cls, arena_with_opening(width), (0.8, 1.0), (4.0, 3.0))
    assert result.outcome is Outcome.UNREACHABLE, result.outcome
    assert result.min_clearance_m > 0.0
    # One lap (not two: no lap at the minimum standoff is owed, the slit is no
    # passage) of the start room's boundary at the standoff, from the last hit:
    # the room 0..2 x 0..4 shrunk by R + c. 0.8-1.2: the lap closes within
    # return_radius of H and the concave corners are cut by the turning arcs.
    room = shapely_box(0.0, 0.0, 2.0, 4.0).buffer(-DEFAULT.standoff_m)
    assert 0.8 < laps_after_hit(result, room.length) < 1.2


@pytest.mark.parametrize("extra_m", [0.1, 0.04])
@pytest.mark.parametrize("cls", PLANNERS)
def test_goal_near_a_wall_is_reached_by_a_final_approach(cls, extra_m):
    gap = R + C_MIN + extra_m  # the goal: R + c_min + 0.1 m from the wall (< standoff 0.58)
    polys = [rect(3.0, -2.0, 3.2, 2.0)]
    goal = (3.0 - gap, 0.3)
    result = fly(cls, polys, (0.0, 0.0), goal)
    assert result.outcome is Outcome.REACHED, result.outcome
    assert result.min_clearance_m > 0.0
    assert gap < DEFAULT.standoff_m
    if extra_m < 0.05:
        # 0.47 m: beyond what the standoff's hit gap (0.05 m) forgives, the paper's
        # fixed standoff calls it unreachable (at 0.53 m it still gets there)
        paper = fly(cls, polys, (0.0, 0.0), goal, PlannerSettings(adaptive_standoff=False), max_time_s=60.0)
        assert paper.outcome is Outcome.UNREACHABLE


def test_minimum_clearance_is_validated():
    with pytest.raises(ValueError, match="min_clearance_m"):
        PlannerSettings(min_clearance_m=0.15)
    with pytest.raises(ValueError, match="min_clearance_m"):
        PlannerSettings(min_clearance_m=0.0)
    with pytest.raises(ValueError, match="min_clearance_m"):
        PlannerSettings(clearance_m=0.05, min_clearance_m=0.05)  # not below the clearance
    with pytest.raises(ValueError, match="adaptive_standoff"):
        PlannerSettings(adaptive_standoff="yes")
    s = PlannerSettings(min_clearance_m=0.08, speed_mps=0.8)
    assert s.min_standoff_m == pytest.approx(0.46)
    assert s.effective_tight_speed_mps == pytest.approx(0.4)


def reachable_by_disc(polys, area, start, goal, radius_m: float) -> bool:
    """shapely: start and goal in one connected piece of the area minus the
    obstacles grown by radius_m."""
    grown = unary_union([Polygon(p).buffer(radius_m) for p in polys])
    free = shapely_box(*area).difference(grown)
    pieces = list(free.geoms) if hasattr(free, "geoms") else [free]
    for piece in pieces:
        if piece.contains(Point(start)):
            return piece.contains(Point(goal))
    return False


def random_passage_case(seed: int):
    """A seeded arena split by a wall with one opening of random width,
    position and wall offset; start in one room, goal in the other.

    Widths are drawn away from the boundary ``2 (R + c_min)`` by 0.05 m on
    either side: that band is the tracker's tolerance (the planner flies at
    ``R + c_min + 0.02``, the follow-curve offset, with a few cm of lag), where
    neither verdict can be demanded of a real vehicle."""
    rng = np.random.default_rng(seed)
    boundary = 2 * (R + C_MIN)
    if rng.uniform() < 0.5:
        width = rng.uniform(0.5, boundary - 0.05)
    else:
        width = rng.uniform(boundary + 0.05, 1.4)
    wall_x = rng.uniform(1.8, 2.4)
    door_y = rng.uniform(0.4 + width / 2, 3.6 - width / 2)
    polys = arena_with_opening(width, wall_x=wall_x, door_y=door_y)
    margin = DEFAULT.standoff_m + 0.1
    start = (rng.uniform(margin, wall_x - margin), rng.uniform(margin, 4.0 - margin))
    goal = (rng.uniform(wall_x + WALL_M + margin, 5.0 - margin), rng.uniform(margin, 4.0 - margin))
    return polys, start, goal, width


@pytest.mark.parametrize("seed", range(6))
def test_verdict_agrees_with_geometric_reachability(seed):
    polys, start, goal, width = random_passage_case(seed)
    want = reachable_by_disc(polys, (0.0, 0.0, 5.0, 4.0), start, goal, R + C_MIN)
    assert want == (width > 2 * (R + C_MIN))  # the map is what it was drawn to be
    cls = PLANNERS[seed % 2]
    result = fly(cls, polys, start, goal, max_time_s=300.0)
    assert result.outcome in (Outcome.REACHED, Outcome.UNREACHABLE), (
        f"seed {seed}: the planner did not decide ({result.outcome.value}) in 300 s")
    assert (result.outcome is Outcome.REACHED) == want, (
        f"seed {seed}: width {width:.3f} m, {cls.__name__} says {result.outcome.value}, "
        f"geometry says {'reachable' if want else 'unreachable'}")
    assert result.min_clearance_m > 0.0


def test_planner_that_loops_fails_the_check():
    """The time limit is the guard: a planner whose lap never closes (return
    test disabled) ends TIMEOUT, which the property test rejects."""
    polys, start, goal, _ = random_passage_case(1)
    planner = Bug2Planner(np.asarray(start), np.asarray(goal), DEFAULT)
    planner._returned = lambda pos, heading: False  # a planted bug: never sees the lap close
    result = run(planner, arena_with_opening(0.0), np.asarray(start), np.asarray(goal), max_time_s=40.0)
    assert result.outcome is Outcome.TIMEOUT
    assert planner.mode is Mode.FOLLOW_BOUNDARY
