"""Whole missions on MuJoCo: the paper's three maps with both planners, an
enclosed goal, refused endpoints, seeded random maps, and the planner's
blindness to the map."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point
from shapely.geometry import box as shapely_box

from quadbug_mj.errors import MapError
from quadbug_mj.mission.flight import Outcome
from quadbug_mj.maps.loading import load_map
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission

# every mission flown here ends with the planner invariants checked
from invariants import checked_fly, checked_fly_mission as fly_mission

PAPER = ("paper-1", "paper-2", "paper-3")
PLANNERS = ("bug2", "online-bug2")


@pytest.fixture(scope="module")
def paper_flights():
    return {(m, p): fly_mission(m, MissionSettings(planner=p)) for m in PAPER for p in PLANNERS}


@pytest.mark.long
@pytest.mark.parametrize("map_name", PAPER)
@pytest.mark.parametrize("planner", PLANNERS)
def test_paper_flights_reach_without_contact(paper_flights, map_name, planner):
    r = paper_flights[(map_name, planner)]
    assert r.outcome is Outcome.REACHED, r.message
    assert r.contacts == 0
    # issue 3: at most 0.01 m (the paper reports 0.009 to 0.12 m)
    assert r.extra["final_error_m"] <= 0.01
    # every part of the vehicle stayed clear: the planners keep 0.2 m between the
    # vehicle's circle and what they saw; tracking through corners may use up to
    # half of it (measured 0.12-0.15 m in MuJoCo's geom distances)
    assert r.min_clearance_m is not None and r.min_clearance_m > 0.1
    assert r.max_tilt_deg < 60.0  # far below the paper's 80 deg limit
    kinds = [e["kind"] for e in r.extra["events"]]
    assert kinds.count("hit") >= 1 and kinds.count("hit") == kinds.count("leave")
    assert kinds[-1] == "goal"


@pytest.mark.long
@pytest.mark.parametrize("map_name", PAPER)
def test_online_bug2_flies_a_shorter_path(paper_flights, map_name):
    """The paper's finding (section 4) holds on each of our maps."""
    bug2 = paper_flights[(map_name, "bug2")].path_length_m
    online = paper_flights[(map_name, "online-bug2")].path_length_m
    assert online < bug2


@pytest.mark.long
def test_final_position_is_read_after_settling(paper_flights):
    r = paper_flights[("paper-2", "online-bug2")]
    # the last second was spent within 1 cm of the goal at under 1 cm/s (Arrival)
    # (the last 50 records: a time comparison at the boundary can pick up, by
    # rounding, the record before the hold began)
    last = slice(-int(round(1.0 / r.sample_time_s)), None)
    goal = np.array(r.extra["goal"])
    assert np.linalg.norm(r.positions[last] - goal, axis=1).max() <= 0.01
    speeds = np.linalg.norm(r.states[last][:, [9, 11, 7]], axis=1)
    assert speeds.max() <= 0.01


def write_map(path, boxes, start, goal, sensor_range=0.4, area=None):
    """An MJCF map of axis-aligned boxes (x0, y0, x1, y1), 0..10 m high."""
    geoms = "\n".join(
        f'<geom name="b{i}" type="box" pos="{(x0 + x1) / 2} {(y0 + y1) / 2} 5" '
        f'size="{(x1 - x0) / 2} {(y1 - y0) / 2} 5"/>' for i, (x0, y0, x1, y1) in enumerate(boxes))
    area_xml = "" if area is None else f'<numeric name="area" data="{" ".join(map(str, area))}"/>'
    path.write_text(f"""<mujoco><custom>
      <numeric name="start" data="{start[0]} {start[1]} {start[2]}"/>
      <numeric name="goal" data="{goal[0]} {goal[1]} {goal[2]}"/>
      <numeric name="sensor_range" data="{sensor_range}"/>{area_xml}</custom>
      <worldbody><geom name="ground" type="plane" size="20 20 0.1"/>{geoms}</worldbody></mujoco>""")
    return path


def ring(cx, cy, half, t):
    return [(cx - half, cy - half, cx + half, cy - half + t), (cx - half, cy + half - t, cx + half, cy + half),
            (cx - half, cy - half + t, cx - half + t, cy + half - t),
            (cx + half - t, cy - half + t, cx + half, cy + half - t)]


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("follow", ["left", "right"])
def test_enclosed_goal_is_unreachable_after_about_one_lap(tmp_path, planner, follow):
    # a closed 4 m square wall around the goal; the start outside
    path = write_map(tmp_path / "enclosed.xml", ring(6.0, 5.0, 2.0, 0.2), (1, 5, 5), (6, 5, 5))
    r = fly_mission(path, MissionSettings(planner=planner, follow=follow))
    assert r.outcome is Outcome.UNREACHABLE, r.message
    assert r.contacts == 0
    # one lap of the wall grown by the standoff (0.58 m): 4 * 4 m + 2 pi 0.58 = 19.6 m,
    # plus the 2.4 m approach; "about one lap": between 0.8 and 1.5 laps
    lap = 4 * 4.0 + 2 * math.pi * 0.58
    assert 0.8 * lap < r.path_length_m - 2.4 < 1.5 * lap


@pytest.mark.parametrize("which, point", [("start", (5.0, 5.0, 5.0)), ("goal", (5.0, 5.0, 5.0))])
def test_endpoint_inside_an_obstacle_is_refused_before_flying(tmp_path, which, point):
    start, goal = ((1, 1, 5), (9, 9, 5))
    kw = {f"{which}_xyz": point}
    path = write_map(tmp_path / "m.xml", [(4, 4, 6, 6)], start, goal)
    with pytest.raises(MapError, match=f"{which} .* inside obstacle"):
        prepare_mission(path, MissionSettings(**kw))


def test_goal_outside_the_area_is_refused(tmp_path):
    with pytest.raises(MapError, match="outside the map's area"):
        prepare_mission("paper-2", MissionSettings(goal_xyz=(12.0, 9.0, 5.0)))


def random_boxes(seed, count=3):
    """Boxes in the square (2..8)^2 whose footprints grown by 0.85 m (the standoff
    0.58 m plus room for tracking) are disjoint and clear of start (1, 1) and goal
    (9, 9): in open space around convex obstacles the goal is always reachable."""
    rng = np.random.default_rng(seed)
    boxes = []
    for _ in range(500):  # bounded rejection sampling
        if len(boxes) == count:
            break
        w, h = rng.uniform(0.6, 2.2, 2)
        cx, cy = rng.uniform(2.5, 7.5, 2)
        b = shapely_box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
        grown = b.buffer(0.85)
        if any(grown.intersects(shapely_box(*o).buffer(0.85)) for o in boxes):
            continue
        if grown.contains(Point(1, 1)) or grown.contains(Point(9, 9)):
            continue
        boxes.append(b.bounds)
    return boxes


@pytest.mark.parametrize("seed", range(6))
def test_random_maps_reached_without_contact_within_the_bug2_bound(tmp_path, seed):
    boxes = random_boxes(seed)
    path = write_map(tmp_path / f"random{seed}.xml", boxes, (1, 1, 5), (9, 9, 5))
    results = {p: fly_mission(path, MissionSettings(planner=p)) for p in PLANNERS}
    for p, r in results.items():
        assert r.outcome is Outcome.REACHED, (p, r.message)
        assert r.contacts == 0
    # Lumelsky & Stepanov (1987): Bug2's path is at most D + 1/2 sum n_i p_i, with p_i the
    # perimeter of obstacle i grown by the standoff and n_i the m-line's crossings of it.
    # The flown path adds the start transient and the tracking of corners: slack 10 % + 0.5 m.
    standoff = results["bug2"].extra["standoff_m"]
    m_line = LineString([(1, 1), (9, 9)])
    bound = m_line.length
    for b in boxes:
        grown = shapely_box(*b).buffer(standoff)
        inter = m_line.intersection(grown.exterior)
        n = 0 if inter.is_empty else len(getattr(inter, "geoms", [inter]))
        bound += 0.5 * n * grown.exterior.length
    assert results["bug2"].path_length_m <= 1.1 * bound + 0.5


def test_planner_sees_only_its_sensors(tmp_path):
    """Two maps equal near the first part of the flight and different far away
    (beyond every sensor's reach): the planner's references are identical there."""
    near = [(3.0, 2.5, 4.0, 4.0)]
    far = near + [(8.5, 0.2, 9.5, 1.0)]  # 4.5 m from anything flown in the first 3 s
    a = prepare_mission(write_map(tmp_path / "a.xml", near, (1, 1, 5), (6, 6, 5)), MissionSettings())
    b = prepare_mission(write_map(tmp_path / "b.xml", far, (1, 1, 5), (6, 6, 5)), MissionSettings())
    ra = checked_fly(a)
    rb = checked_fly(b)
    k = int(3.0 / 0.02)
    np.testing.assert_array_equal(ra.references[:k], rb.references[:k])
    np.testing.assert_array_equal(ra.states[:k], rb.states[:k])


def test_speed_defaults_to_range_over_horizon(tmp_path):
    m = prepare_mission("paper-2", MissionSettings(sensor_range_m=0.3))
    assert m.planner_settings.effective_speed_mps == pytest.approx(0.3 / (20 * 0.02))
    m = prepare_mission("paper-2", MissionSettings(speed_mps=0.6))
    assert m.planner_settings.effective_speed_mps == pytest.approx(0.6)


def test_every_paper_map_has_its_follow_direction():
    assert {n: load_map(n).follow for n in PAPER} == {"paper-1": "right", "paper-2": "left",
                                                      "paper-3": "right"}


@pytest.mark.long
def test_the_spiral_forces_long_wall_following(paper_flights):
    """With its follow direction, scenario 3 winds through the spiral: the path is
    several times the straight distance (9.30 m) and most of it is wall following."""
    for planner in PLANNERS:
        r = paper_flights[("paper-3", planner)]
        assert r.path_length_m > 4 * 9.30
        events = r.extra["events"]
        following = sum(b["time_s"] - a["time_s"] for a, b in zip(events, events[1:])
                        if a["kind"] == "hit" and b["kind"] == "leave")
        assert following > 0.6 * r.sim_time_s


@pytest.mark.parametrize("speed", [0.5, 2.0])
def test_flying_into_a_wall_ends_as_collision(tmp_path, speed):
    """The contact check sees a real touch, also with the detection skipped while the
    vehicle is provably far (Plant._provably_far): a line straight through a wall."""
    from quadbug_mj.mission import references
    from quadbug_mj.mission.flight import FlightSettings, fly
    path = write_map(tmp_path / "wall.xml", [(4.0, -5.0, 4.4, 5.0)], (1, 0, 5), (8, 0, 5))
    m = prepare_mission(path, MissionSettings())
    r = fly(m.plant, m.controller, references.line((1, 0, 5), (1, 0, 0), speed),
            FlightSettings(max_time_s=10.0))
    assert r.outcome is Outcome.COLLISION
    assert r.contacts >= 1
    # it touched where the wall is: the rotor discs reach 0.38 m ahead of the centre
    assert 4.0 - 0.38 - 0.05 < r.final_position[0] < 4.0


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("follow", ["left", "right"])
def test_a_corner_met_head_on_is_seen_in_time(planner, follow):
    """The m-line from (1, 1) to (3.25, 4.6) runs exactly through the corner (2, 2.6)
    of a rectangle. With 16 rays the corner sat in the blind wedge between two
    beams, was seen 0.25 m out instead of 0.4 m and the vehicle touched it; with
    the 32 of models/quadrotor.xml it stops at the standoff and goes round."""
    r = fly_mission("paper-2", MissionSettings(planner=planner, follow=follow, goal_xyz=(3.25, 4.6, 5.0)))
    assert r.outcome is Outcome.REACHED, r.message
    assert r.contacts == 0 and r.min_clearance_m > 0.05


def test_a_plant_flies_again_after_a_collision(tmp_path):
    """fly() starts every flight afresh: the last flight's touch, its contact
    count and MuJoCo's (reset) warning counters do not carry over."""
    from quadbug_mj.mission import references
    from quadbug_mj.mission.flight import FlightSettings, fly
    path = write_map(tmp_path / "wall.xml", [(4.0, -5.0, 4.4, 5.0)], (1, 0, 5), (8, 0, 5))
    m = prepare_mission(path, MissionSettings())
    first = fly(m.plant, m.controller, references.line((1, 0, 5), (1, 0, 0), 1.0), FlightSettings(max_time_s=8.0))
    assert first.outcome is Outcome.COLLISION
    m.world.reset((1.0, 0.0, 5.0))
    again = fly(m.plant, m.controller, references.hold((1, 0, 5)), FlightSettings(max_time_s=2.0))
    assert again.outcome is Outcome.COMPLETED and again.contacts == 0


def test_a_mission_flies_once():
    m = prepare_mission("paper-2", MissionSettings(max_time_s=0.2))
    m.fly()
    with pytest.raises(RuntimeError, match="flown already"):
        m.fly()


@pytest.mark.parametrize("kwargs, exc, fragment", [
    (dict(max_time_s=1e300), ValueError, "max_time_s must lie between"),
    (dict(max_time_s=0.001), ValueError, "max_time_s must lie between"),
    (dict(start_xyz=(1.0, 1.0, 0.1)), MapError, "start altitude z = 0.1 m is below 0.5 m"),
    (dict(goal_xyz=(9.0, 9.0, -3.0)), MapError, "goal altitude z = -3 m is below"),
])
def test_bad_mission_settings_are_refused_before_flying(kwargs, exc, fragment):
    with pytest.raises(exc, match=fragment):
        prepare_mission("paper-2", MissionSettings(**kwargs))


def test_recorded_reference_is_the_row_issued_one_period_before(tmp_path):
    """FlightResult.references[k] is the reference for t_k: row 0 of what the
    source returned at t_(k-1) (and the start pose at k = 0)."""
    from quadbug_mj.mission.flight import FlightSettings, fly
    issued = []

    class Recording:
        def reference(self, t, x):
            rows = np.column_stack([1.0 + 0.01 * np.arange(1, 21) + t, np.zeros(20), np.full(20, 5.0),
                                    np.zeros(20)])
            issued.append(rows[0].copy())
            return rows  # a new array each call

    m = prepare_mission(write_map(tmp_path / "open.xml", [], (1, 0, 5), (8, 0, 5)), MissionSettings())
    r = fly(m.plant, m.controller, Recording(), FlightSettings(max_time_s=0.5))
    np.testing.assert_array_equal(r.references[1:], np.array(issued[:-1]))
    np.testing.assert_allclose(r.references[0, :3], (1, 0, 5))
