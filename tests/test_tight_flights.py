"""Tight places flown on MuJoCo (issue 8): a doorway, a slit, a goal near a
wall, fields of thin poles. Every flight is scored on MuJoCo's true state and
contacts: the outcome, zero contacts, and the planner invariants (each leave
closer to the goal than its hit and than the previous leave by the margin).

Independent references: the maps' geometry (a doorway 0.1 m wider than
``2 (R + c_min)``, a slit 0.1 m narrower than the vehicle, a goal
``R + c_min + 0.1`` m from a wall), and the vehicle's radius.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadbug_mj.mission.flight import Outcome
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission
from quadbug_mj.planning import PlannerSettings

S = PlannerSettings()
R, C_MIN, T = S.vehicle_radius_m, S.min_clearance_m, 0.2
PLANNERS = ("bug2", "online-bug2")


def box(name, x0, y0, x1, y1) -> str:
    return (f'<geom name="{name}" type="box" pos="{(x0 + x1) / 2} {(y0 + y1) / 2} 5" '
            f'size="{(x1 - x0) / 2} {(y1 - y0) / 2} 5"/>')


def scene(geoms: list[str]) -> str:  # a plain map: no custom elements at all
    return ('<mujoco><worldbody><geom name="ground" type="plane" size="12 12 0.1"/>'
            + "".join(geoms) + "</worldbody></mujoco>")


def arena(width_m: float, W=5.0, H=4.0, wall_x=2.0, door_y=2.0) -> str:
    g = [box("s", -T, -T, W + T, 0), box("n", -T, H, W + T, H + T), box("w", -T, 0, 0, H),
         box("e", W, 0, W + T, H),
         box("d1", wall_x, 0, wall_x + T, door_y - width_m / 2),
         box("d2", wall_x, door_y + width_m / 2, wall_x + T, H)]
    return scene(g)


def pole_field(seed: int, count: int = 8, spacing_m: float = 1.5) -> str:
    """Poles of 2-3 cm radius between start (1, 1) and goal (7, 1), seeded; the
    first stands on the m-line, the others at least ``spacing_m`` apart."""
    rng = np.random.default_rng(seed)
    pts = [(rng.uniform(3.0, 5.0), 1.0)]
    for _ in range(2000):  # bounded rejection sampling
        if len(pts) >= count:
            break
        p = (rng.uniform(2.5, 5.5), rng.uniform(-0.5, 2.5))
        if all(np.hypot(p[0] - q[0], p[1] - q[1]) > spacing_m for q in pts):
            pts.append(p)
    return scene([f'<geom name="pole{i}" type="cylinder" pos="{x} {y} 5" size="{rng.uniform(0.02, 0.03)} 5"/>'
                  for i, (x, y) in enumerate(pts)])


def fly(tmp_path: Path, xml: str, start, goal, planner: str, **kw):
    path = tmp_path / "map.xml"
    path.write_text(xml)
    mission = prepare_mission(path, MissionSettings(planner=planner, start_xyz=start, goal_xyz=goal, **kw))
    result = mission.fly()
    assert mission.sensor_range_m == 0.4  # a plain map flies on the vehicle's range
    check_invariants(result, mission.planner_settings.progress_margin_m)
    return result


def check_invariants(result, margin_m: float) -> None:
    """Every leave is closer to the goal than its hit and than the previous
    leave by at least the progress margin (the termination argument)."""
    events = result.extra["events"]
    last_hit, last_leave = None, np.inf
    for e in events:
        if e["kind"] == "hit":
            last_hit = e["distance_to_goal_m"]
        elif e["kind"] == "leave":
            assert e["distance_to_goal_m"] <= last_hit - margin_m + 1e-9
            assert e["distance_to_goal_m"] <= last_leave - margin_m + 1e-9
            last_leave = e["distance_to_goal_m"]


@pytest.mark.long
@pytest.mark.parametrize("planner", PLANNERS)
def test_doorway_is_flown_with_zero_contacts(tmp_path, planner):
    width = 2 * (R + C_MIN) + 0.1
    result = fly(tmp_path, arena(width), (0.8, 1.0, 5.0), (4.0, 3.0, 5.0), planner)
    assert result.outcome is Outcome.REACHED, result.message
    assert result.contacts == 0
    # it went through the doorway: some position inside the wall's thickness
    pos = result.positions
    inside = (pos[:, 0] > 2.0) & (pos[:, 0] < 2.0 + T)
    assert inside.any() and np.all(np.abs(pos[inside, 1] - 2.0) < width / 2 - R)


@pytest.mark.long
@pytest.mark.parametrize("planner", PLANNERS)
def test_slit_is_unreachable_with_zero_contacts(tmp_path, planner):
    result = fly(tmp_path, arena(2 * R - 0.1), (0.8, 1.0, 5.0), (4.0, 3.0, 5.0), planner)
    assert result.outcome is Outcome.UNREACHABLE, result.message
    assert result.contacts == 0
    # about one lap of the start room (0..2 x 0..4 shrunk by the standoff, 7.36 m)
    # at 1 m/s plus the start and the approach: well under two; online-Bug2 may owe a
    # near lap (its lap passed a point 4.7 cm closer than the hit with the way free for
    # a look-ahead: the rule's second lap), so under three
    laps = 2 + (planner == "online-bug2" and "near lap" in [e["kind"] for e in result.extra["events"]])
    assert result.sim_time_s < laps * 7.36 / S.effective_speed_mps


@pytest.mark.long
@pytest.mark.parametrize("planner", PLANNERS)
def test_goal_near_a_wall_is_reached(tmp_path, planner):
    gap = R + C_MIN + 0.1
    goal = (3.0 - gap, 0.3, 5.0)
    result = fly(tmp_path, scene([box("wall", 3.0, -2.0, 3.2, 2.0)]), (0.0, 0.0, 5.0), goal, planner)
    assert result.outcome is Outcome.REACHED, result.message
    assert result.contacts == 0 and result.extra["final_error_m"] < 0.01
    assert gap < S.standoff_m  # nearer the wall than the standoff: a final approach


@pytest.mark.long
@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("planner", PLANNERS)
def test_thin_poles_are_passed_with_zero_contacts(tmp_path, planner, seed):
    result = fly(tmp_path, pole_field(seed), (1.0, 1.0, 5.0), (7.0, 1.0, 5.0), planner)
    assert result.outcome is Outcome.REACHED, result.message
    assert result.contacts == 0
    assert "hit" in [e["kind"] for e in result.extra["events"]]  # the pole on the m-line was met


@pytest.mark.long
def test_the_papers_single_rays_touch_a_pole_the_cones_see(tmp_path):
    """The same field (seed 2) with the paper's 32 single rays: a pole slips
    between them and the vehicle touches it (the cones pass it above)."""
    result = fly(tmp_path, pole_field(2), (1.0, 1.0, 5.0), (7.0, 1.0, 5.0), "bug2",
                 sensor_cones=False, adaptive_standoff=False)
    assert result.outcome is Outcome.COLLISION
