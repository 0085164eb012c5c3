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
