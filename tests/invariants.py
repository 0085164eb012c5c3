"""The planners' invariants, checked after every flight of the property tests
(sim2d) and the mission tests (MuJoCo).

:class:`PlannerRecorder` wraps a planner and keeps, per step, the position and
scan it was given and the plan and memory it answered with;
:func:`check_planner_invariants` then re-derives from those records alone (not
from the planner's internals) what Bug2 / online-Bug2 must have done:

* **memory**: after every step the remembered points are exactly the last
  ``memory_size`` hit points of the scans so far (the ring buffer; a lookout ring's
  scans at its follow range, ``RangeScan.near``);
* **followed boundary**: after every boundary-following step the points the
  planner follows are closed under linking: no other remembered point lies within
  the link distance 2 (R + c_min) + 4 cm of one of them (one obstacle is followed,
  with what lies too close to it to pass between, and nothing across a passage);
* **leave rule**: every leave is closer to the goal than every earlier hit and
  leave point by more than ``progress_margin_m`` (the termination argument of
  ``planning/online_bug2.py``), or passes its planner's own rule (Com: none; Com1 and
  Alg2: closer than every position flown before the hit; DistBug: F >= d or
  d - F <= d_min - delta; Com, Com1, Alg2: the way clear toward the goal for the ring's
  proof; TangentBug: d - F < d_followed - delta as well; VisBug's cut:
  the m-line point it cuts to closer, in sight and reached straight; after a "fallback
  lap": closer than the hit point; Bug1: only after its "closest"), F and d_followed
  recomputed from the records; Bug2 leaves only on its m-line (within the
  tolerance, or crossing it since the last step); the free run toward the goal
  over the followed boundary's points is at least ``min(leave_free, distance to
  goal)`` (another obstacle ahead is hit next); so there are at most
  ``D / delta + 1`` hits;
* **unreachable**: declared at the *first* step of a boundary episode, after
  the vehicle has been more than ``2 return_radius_m`` from the hit point, that
  is back within ``return_radius_m`` of it moving the same way as at the hit
  (heading = the boundary tangent from the nearest followed point), and never
  otherwise; a "tight lap" event starts the lap again from its own position;
* **standoff**: no reference point of a GO_TO_GOAL or FOLLOW_BOUNDARY step is
  closer than the standoff in force (the minimum standoff while the planner flies
  it) to a remembered obstacle point;
* **modes and events**: the mode after each step is the one the events imply;
  events sit at recorded steps with their true distance to the goal; AT_GOAL
  and UNREACHABLE hold a fixed reference.

Tolerances: 1e-9 relative on the standoff (the push-out is exact to rounding);
1e-12 m on recomputed positions and distances (the same float operations); an
unreachable test whose distance or heading lies within 1e-9 of its threshold is
ambiguous and accepted either way.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from quadbug_mj.planning import (Alg2Planner, Bug1Planner, Bug2Planner, Com1Planner, ComPlanner, DistBugPlanner,
                                 Mode, OnlineBug2Planner, TangentBugPlanner, VisBugPlanner)
from quadbug_mj.planning import sim2d
from quadbug_mj.planning.follow import LINK_MARGIN_M

_EPS = 1e-9
#: events inside a boundary episode: the shared ones and the family's ("closest": Bug1
#: flies on to its closest point; "reverse": Alg1, Alg2 turn back; "fallback lap": a lap
#: under the hit point's threshold; "cycle": the lap starts again on a cycle)
_IN_EPISODE = ("tight lap", "stall", "loop", "near lap", "closest", "reverse", "fallback lap", "cycle",
               "broken promise")
#: events that start a lap at their own position (its return test against it)
_LAP_START = ("hit", "tight lap", "closest", "reverse", "cycle")
#: events at a lap's closing (back at its start moving the same way)
_CLOSING = ("unreachable", "tight lap", "near lap", "closest", "fallback lap")


class PlannerRecorder:
    """A planner (or a wrapper of one) that records every step."""

    def __init__(self, planner) -> None:
        self.inner = planner
        self.settings = planner.settings
        self.times: list[float] = []
        self.positions: list[np.ndarray] = []
        self.scan_points: list[np.ndarray] = []
        self.plans: list = []
        self.memories: list[np.ndarray] = []
        self.followed: list[np.ndarray] = []
        self.tight: list[bool] = []
        self.turns: list[float] = []
        self.scan_all: list[np.ndarray] = []
        self.has_near: list[bool] = []

    @property
    def planner(self):
        """The innermost planner (wrappers expose theirs as ``.planner``)."""
        p = self.inner
        while not isinstance(p, (Bug2Planner, OnlineBug2Planner)):
            p = p.planner
        return p

    @property
    def events(self):
        return self.planner.events

    @property
    def mode(self):
        return self.planner.mode

    @property
    def memory_xy(self):
        return self.planner.memory_xy

    def step(self, time_s, position_xy, scan):
        plan = self.inner.step(time_s, position_xy, scan)
        self.times.append(float(time_s))
        self.positions.append(np.array(position_xy, dtype=float).reshape(2))
        # the points the memory takes: a lookout ring's at its follow range (RangeScan.near),
        # and every hit of the ring (what the range planners prove free space against)
        self.scan_points.append((scan if scan.near is None else scan.near).points_xy.copy())
        self.scan_all.append(scan.points_xy.copy())
        self.has_near.append(scan.near is not None)
        self.plans.append(plan)
        self.memories.append(self.planner.memory_xy)
        self.followed.append(self.planner.followed_xy)
        self.tight.append(self.planner.tight)
        self.turns.append(1.0 if self.planner.following_side == "left" else -1.0)
        return plan


def _free_run_m(memory: np.ndarray, pos: np.ndarray, u: np.ndarray, rho: float, corridor: float) -> float:
    """How far the centre can move along unit u before coming within rho of a
    remembered point in the corridor ahead (planning/base.py docstring)."""
    if len(memory) == 0:
        return math.inf
    rel = memory - pos
    a = rel @ u
    b = rel[:, 0] * u[1] - rel[:, 1] * u[0]
    ahead = (a > 0.0) & (np.abs(b) < corridor)
    if not ahead.any():
        return math.inf
    return max(0.0, float((a[ahead] - np.sqrt(np.maximum(rho * rho - b[ahead] ** 2, 0.0))).min()))


def free_range_m(points: np.ndarray, u: complex, rho: float, limit_m: float) -> float:
    """How far the disc of radius rho at the origin moves along unit u before one of
    ``points`` (complex) lies on its rim, capped at limit_m: the least root t >= 0 of
    |p - t u| = rho over the points the disc meets ahead, solved per point as a
    quadratic (an independent reading of planning/distbug.py's corridor formula)."""
    p = np.asarray(points, complex)
    a = (p * np.conj(u)).real  # along u
    c = np.abs(p) ** 2 - rho * rho
    disc = a * a - c
    t = np.where((disc >= 0.0) & (a > 0.0), a - np.sqrt(np.maximum(disc, 0.0)), np.inf)
    t = np.maximum(t, 0.0)  # already within rho ahead: no room
    return float(min(t.min(initial=np.inf), limit_m))


def _seen_free_m(rec: PlannerRecorder, k: int, toward: np.ndarray, rho: float, limit_m: float) -> float:
    """The free range of step ``k`` from the vehicle toward the point ``toward``, past
    what the planner remembered and the whole ring saw (:func:`free_range_m`)."""
    v = toward - rec.positions[k]
    pts = np.concatenate([rec.memories[k], rec.scan_all[k]]) - rec.positions[k]
    return free_range_m(pts[:, 0] + 1j * pts[:, 1], complex(*(v / np.hypot(*v))), rho, limit_m)


def check_planner_invariants(rec: PlannerRecorder) -> dict[str, int]:
    """Assert every invariant of the module docstring on a recorded flight.

    Returns counts (steps, hits, leaves, follow_steps, return_checks) so a
    test can also assert that the flight exercised what it meant to.
    """
    planner = rec.planner
    s = planner.settings
    bug2 = isinstance(planner, Bug2Planner)
    goal = planner.goal_xy
    start = planner.start_xy
    n = len(rec.plans)
    assert n == len(rec.positions) > 0, "no step recorded"
    rho = s.standoff_m
    proof = max(s.vehicle_radius_m + s.sensor_range_m - rho, 0.0)  # how far the ring proves free space
    corridor = rho - 0.25 * s.effective_clearance_m
    r = s.return_radius_m
    delta = s.progress_margin_m
    times = np.asarray(rec.times)
    pos = np.asarray(rec.positions)

    # ---- events at recorded steps, with their true distance to the goal
    step_of = []
    for e in planner.events:
        ks = np.flatnonzero(times == e.time_s)
        assert len(ks) == 1, f"event {e.kind} at t = {e.time_s} is at {len(ks)} recorded steps, not one"
        k = int(ks[0])
        np.testing.assert_array_equal(e.position_xy, pos[k])
        step_of.append(k)
        assert e.distance_to_goal_m == np.hypot(*(e.position_xy - goal)), e
    kinds = [e.kind for e in planner.events]
    # ---- event grammar: (hit lap* leave)* [hit lap*] [unreachable | goal], nothing after
    # the end; lap = "tight lap" | "stall" | "loop" | "near lap", inside an episode only
    expect_hit = True
    for i, kind in enumerate(kinds):
        if kind in ("goal", "unreachable"):
            assert i == len(kinds) - 1, f"events after the end: {kinds}"
            assert kind == "goal" or not expect_hit, f"unreachable outside a boundary episode: {kinds}"
            continue
        if kind in _IN_EPISODE:
            assert not expect_hit, f"{kind} outside a boundary episode: {kinds}"
            continue
        assert kind == ("hit" if expect_hit else "leave"), f"events out of order: {kinds}"
        expect_hit = not expect_hit

    # ---- mode after every step, as the events imply
    mode = Mode.GO_TO_GOAL
    ev_at = {}
    for e, k in zip(planner.events, step_of):
        ev_at.setdefault(k, []).append(e.kind)
    implied = {"hit": Mode.FOLLOW_BOUNDARY, "leave": Mode.GO_TO_GOAL, "goal": Mode.AT_GOAL,
               "unreachable": Mode.UNREACHABLE, "tight lap": Mode.FOLLOW_BOUNDARY, "stall": Mode.FOLLOW_BOUNDARY,
               "loop": Mode.FOLLOW_BOUNDARY, "near lap": Mode.FOLLOW_BOUNDARY,
               **{kind: Mode.FOLLOW_BOUNDARY for kind in _IN_EPISODE}}
    for k in range(n):
        for kind in ev_at.get(k, []):
            mode = implied[kind]
        assert rec.plans[k].mode is mode, (k, rec.plans[k].mode, mode, ev_at.get(k))
        ref = rec.plans[k].reference_xy
        assert ref.shape == (s.horizon_steps, 2) and np.isfinite(ref).all()
        if mode in (Mode.AT_GOAL, Mode.UNREACHABLE):
            held = goal if mode is Mode.AT_GOAL else planner.events[-1].position_xy
            np.testing.assert_array_equal(ref, np.broadcast_to(held, ref.shape))

    # ---- memory: the last memory_size hit points seen (compared as sorted
    # complex numbers x + iy: numpy sorts them by x, then y)
    recent = np.zeros(0, complex)
    lookout = s.near_range_m < s.sensor_range_m
    for k in range(n):
        pts = rec.scan_points[k]
        if lookout and not rec.has_near[k] and len(pts):
            # a lookout ring without its near reading (sim2d's): the memory keeps the hits
            # within R + follow range of the centre (planning/memory.py)
            pts = pts[np.hypot(*(pts - pos[k]).T) <= s.vehicle_radius_m + s.near_range_m]
        if len(pts):
            recent = np.concatenate([recent, pts[:, 0] + 1j * pts[:, 1]])[-s.memory_size:]
        got = rec.memories[k]
        assert len(got) == len(recent), (k, len(got), len(recent))
        if len(got):
            err = np.abs(np.sort(got[:, 0] + 1j * got[:, 1]) - np.sort(recent)).max()
            assert err <= 1e-12, f"step {k}: the memory is not the last {s.memory_size} points seen ({err})"

    # ---- standoff of every reference point from every remembered point. Bug2
    # cuts its m-line reference at the free run measured on the line through the
    # vehicle, which runs parallel to the m-line at the vehicle's cross-track
    # offset: there a point may come closer by at most that offset.
    line = goal - start
    line_len = float(np.hypot(*line))
    u_line = line / line_len
    checked = [k for k in range(n) if rec.plans[k].mode in (Mode.GO_TO_GOAL, Mode.FOLLOW_BOUNDARY)
               and len(rec.memories[k])]
    width = max((len(rec.memories[k]) for k in checked), default=0)
    for c0 in range(0, len(checked), 256):  # vectorised over 256 steps at a time
        ks = checked[c0:c0 + 256]
        mem = np.full((len(ks), width), 1e9 + 1e9j)
        for i, k in enumerate(ks):
            m = rec.memories[k]
            mem[i, :len(m)] = m[:, 0] + 1j * m[:, 1]
        ref = np.array([rec.plans[k].reference_xy for k in ks])
        ref = ref[..., 0] + 1j * ref[..., 1]
        d = np.abs(ref[:, :, None] - mem[:, None, :]).min(axis=(1, 2))
        slack = np.zeros(len(ks))
        if bug2:
            go = np.array([rec.plans[k].mode is Mode.GO_TO_GOAL for k in ks])
            rel = pos[ks] - start
            slack[go] = np.abs(rel[go, 0] * u_line[1] - rel[go, 1] * u_line[0])
        # the standoff in force at each step: the minimum one while the planner is tight
        rho_k = np.where([rec.tight[k] for k in ks], s.min_standoff_m, rho)
        bad = np.flatnonzero(d < rho_k * (1 - _EPS) - slack)
        assert not len(bad), (f"step {ks[bad[0]]}: a reference point {d[bad[0]]:.5f} m from a seen point, "
                              f"standoff {rho_k[bad[0]]} (slack {slack[bad[0]]:.5f})")

    # ---- leave rule (each planner's; the free way is every planner's)
    hits = leaves = 0
    earlier: list[float] = []
    d_path = np.hypot(*(pos - goal).T)  # the distance to the goal at every step
    d_hit, k_hit, fallback, closest_seen, broken = math.inf, 0, False, False, math.inf
    promise = math.inf  # DistBug: the next hit's distance a second-rule leave promised
    for e, k in zip(planner.events, step_of):
        if e.kind == "hit":
            hits += 1
            earlier.append(e.distance_to_goal_m)
            d_hit, k_hit, fallback, closest_seen, broken = e.distance_to_goal_m, k, False, False, math.inf
            if isinstance(planner, DistBugPlanner):
                # a hit farther than the promise is declared a broken promise, and only such a hit
                nxt_kinds = [x.kind for x in planner.events if x.time_s == e.time_s]
                assert ("broken promise" in nxt_kinds) == (d_hit > promise), (
                    f"DistBug hit at {d_hit:.4f} m, promised {promise:.4f}, events {nxt_kinds}")
                promise = math.inf
        elif e.kind == "broken promise":
            broken = min(d_hit, float(d_path[:k + 1].min()))
        elif e.kind == "fallback lap":
            fallback = True
        elif e.kind == "closest":
            closest_seen = True
        elif e.kind == "leave":
            leaves += 1
            d = e.distance_to_goal_m
            cut = dict((t, q) for t, q in getattr(planner, "shortcuts", ())).get(e.time_s)
            if cut is not None:
                # VisBug's cut to the m-line point Q: Q on the segment, closer than every
                # earlier hit and leave by delta, within the ring's proof and reached
                # straight past everything seen (the disc of the standoff)
                rel_q = cut - start
                assert abs(float(rel_q[0] * u_line[1] - rel_q[1] * u_line[0])) < 1e-9
                assert -1e-12 <= float(rel_q @ u_line) <= line_len + 1e-12
                d_q = float(np.hypot(*(cut - goal)))
                assert d_q < min(earlier) - delta, f"VisBug cut to {d_q:.4f} m, earlier {earlier}"
                v = cut - pos[k]
                dist_q = float(np.hypot(*v))
                assert dist_q <= proof + 1e-9, f"VisBug cut {dist_q:.3f} m, beyond the ring's proof {proof:.3f}"
                if dist_q > 1e-9:
                    f = _seen_free_m(rec, k, cut, rho, proof)
                    assert f >= dist_q - 1e-9, f"VisBug cut {dist_q:.3f} m through what it saw (free {f:.3f})"
                    free = _free_run_m(rec.followed[k], pos[k], v / dist_q, rho if not rec.tight[k]
                                       else s.min_standoff_m, corridor)
                    assert free >= min(s.effective_leave_free_m, dist_q) - 1e-12
                earlier.append(d_q)
                continue
            if fallback:  # a lap under the hit point's threshold (online-Bug2's rule)
                assert d < d_hit - delta, f"fallback leave at {d:.4f} m, hit at {d_hit:.4f}"
            elif broken < math.inf:  # DistBug after a broken promise: closer than hit and d_min
                assert d < broken - delta, f"DistBug leave at {d:.4f} m after a broken promise ({broken:.4f})"
            elif isinstance(planner, ComPlanner):
                pass  # no progress asked (the way clear as far as the ring reads: below)
            elif isinstance(planner, (Com1Planner, Alg2Planner)):
                ever = float(d_path[:k_hit + 1].min())
                assert d < ever - delta, (
                    f"Com1 leave at {d:.4f} m, not closer than ever before the hit ({ever:.4f}) by {delta}")
            elif isinstance(planner, DistBugPlanner):
                d_min = float(d_path[:k + 1].min())
                f = _seen_free_m(rec, k, goal, rho, proof)
                assert f >= d - 1e-9 or d - f <= d_min - delta + 1e-9, (
                    f"DistBug left at {d:.4f} m with F = {f:.4f}, d_min = {d_min:.4f}")
                if f < d - 1e-9:  # by the second rule: the next hit within d_min - step / 2
                    promise = d_min - 0.5 * delta
            else:
                assert d < min(earlier) - delta, (
                    f"leave at {d:.4f} m from the goal, not closer than the earlier hits and leaves "
                    f"{earlier} by progress_margin_m = {delta}")
            if isinstance(planner, (ComPlanner, Com1Planner)) and not fallback:
                # McGuire et al.'s "way free": the disc toward the goal for the ring's proof
                need = min(d, proof)
                f = _seen_free_m(rec, k, goal, rho, need)
                assert f >= need * (1 - 1e-9), f"{type(planner).__name__} left with the way clear for {f:.3f} m only"
            if isinstance(planner, TangentBugPlanner) and not fallback:
                # d_reach = d - F below the followed boundary's least distance to the goal
                # (its remembered points less the standoff, over the episode) by delta
                f = _seen_free_m(rec, k, goal, rho, proof)
                fol = [rec.followed[j] for j in range(k_hit, k + 1) if len(rec.followed[j])]
                d_followed = min(float(np.hypot(*(x - goal).T).min()) for x in fol) - rho
                assert d - f < d_followed - delta + 1e-9, (
                    f"TangentBug left at d_reach {d - f:.4f} m, d_followed {d_followed:.4f} m")
            if isinstance(planner, Bug1Planner):
                assert closest_seen, "Bug1 left before its lap closed (no 'closest' event in the episode)"
                assert d < d_hit - delta, f"Bug1 leave at {d:.4f} m, hit at {d_hit:.4f}"
            earlier.append(d)
            if bug2 and not fallback:
                rel = pos[k] - start
                along = float(rel @ u_line)
                offset = abs(float(rel[0] * u_line[1] - rel[1] * u_line[0]))
                moved = float(np.hypot(*(pos[k] - pos[k - 1]))) if k else 0.0
                assert -1e-12 <= along <= line_len + 1e-12, f"Bug2 left off its m-line segment: {along}"
                assert offset <= max(s.m_line_tolerance_m, moved) + 1e-12, (
                    f"Bug2 left {offset:.4f} m off its m-line (tolerance {s.m_line_tolerance_m}, "
                    f"moved {moved:.4f})")
            if bug2 and not (fallback and isinstance(planner, VisBugPlanner)):  # along the fixed m-line
                u = u_line
                remaining = line_len - min(max(float((pos[k] - start) @ u_line), 0.0), line_len)
            else:
                u = (goal - pos[k]) / np.hypot(*(goal - pos[k]))
                remaining = float(np.hypot(*(goal - pos[k])))
            # at the standoff in force after the leave (a way blocked at the standoff is
            # tried at the minimum one, and GO_TO_GOAL then flies at the minimum)
            rho_l, corridor_l = ((s.min_standoff_m, s.min_standoff_m - 0.25 * s.min_clearance_m)
                                 if rec.tight[k] else (rho, corridor))
            free = _free_run_m(rec.followed[k], pos[k], u, rho_l, corridor_l)
            assert free >= min(s.effective_leave_free_m, remaining) - 1e-12, (
                f"left with the way to the goal blocked after {free:.4f} m (standoff {rho_l})")
    if not isinstance(planner, ComPlanner):  # Com asks no progress: no bound on its hits
        assert hits <= math.hypot(*(goal - start)) / delta + 1

    # ---- the followed boundary is closed under linking, at every following step
    link = 2.0 * (s.min_standoff_m if s.adaptive_standoff else s.standoff_m) + LINK_MARGIN_M
    for k in range(n):
        if rec.plans[k].mode is not Mode.FOLLOW_BOUNDARY or not len(rec.followed[k]):
            continue
        fol, mem = rec.followed[k], rec.memories[k]
        near = np.linalg.norm(mem[:, None, :] - fol[None, :, :], axis=2).min(axis=1) < link
        followed_set = {tuple(p) for p in fol}
        missing = [tuple(p) for p, ok in zip(mem, near) if ok and tuple(p) not in followed_set]
        assert not missing, f"step {k}: remembered points within {link} m of the followed boundary not on it: {missing[:3]}"

    # ---- a lap closes (unreachable, or a planner's next lap) exactly at the first step back
    # at its start (the closest approach), moving the same way, and never otherwise
    return_checks = follow_steps = 0
    turns = np.asarray(rec.turns)

    def tangent(k, turn):
        mem = rec.followed[k] if len(rec.followed[k]) else rec.memories[k]
        q = mem[np.linalg.norm(mem - pos[k], axis=1).argmin()]
        nrm = (pos[k] - q) / np.hypot(*(pos[k] - q))
        return turn * np.array([nrm[1], -nrm[0]])  # normal * (-i turn)

    events = list(zip(planner.events, step_of))
    for i, (e, kh) in enumerate(events):
        if e.kind not in _LAP_START or (i + 1 < len(events) and events[i + 1][1] == kh
                                        and events[i + 1][0].kind in _LAP_START):
            continue  # (a turn back at the hit itself: the lap starts with it)
        hit_xy = e.position_xy
        # the heading of a lap is taken at its first step (a hit's own, the next for the others)
        # (the side in force then: a turn back takes effect from the step after its event,
        # at a hit from the hit's own step)
        t_hit = tangent(kh if e.kind == "hit" else min(kh + 1, n - 1), turns[kh])
        departed, before = False, math.inf
        k0 = kh + 1
        for j in range(i + 1, len(events) + 1):
            nxt, k_end = (events[j] if j < len(events) else (None, n - 1))
            if nxt is not None and nxt.kind in ("stall", "loop"):
                continue  # the lap and its start stay
            if nxt is not None and nxt.kind == "goal":
                k_end -= 1  # the goal step checks nothing else
            declared = None
            for k in range(k0, k_end + 1):
                follow_steps += 1
                dist = float(np.hypot(*(pos[k] - hit_xy)))
                before, nearer = dist, dist < before - _EPS  # a lap closes at the closest approach
                if not departed:
                    departed = dist > 2.0 * r
                    continue
                return_checks += 1
                dot = float(tangent(k, turns[k - 1]) @ t_hit)  # the side in force at the return test
                clearly = dist < r - _EPS and dot > _EPS and not nearer
                maybe = dist < r + _EPS and dot > -_EPS
                if nxt is not None and nxt.kind in _CLOSING and k == k_end:
                    assert maybe, (f"{nxt.kind} declared {dist:.4f} m from the lap's start (return radius {r}) "
                                   f"with heading product {dot:.3f}")
                    assert not nearer, f"{nxt.kind} declared {dist:.4f} m from the lap's start while still nearing it"
                    declared = k
                else:
                    assert not clearly, (
                        f"step {k}: back {dist:.4f} m from the lap's start (< return radius {r}) moving the "
                        f"same way, but no closing ({nxt.kind if nxt else 'end'} next)")
            if nxt is not None and nxt.kind in _CLOSING:
                assert declared == k_end, f"{nxt.kind} declared before the vehicle had left the lap's start"
            if nxt is not None and nxt.kind in ("near lap", "fallback lap"):
                departed, before, k0 = False, math.inf, k_end + 1  # one more lap from the same start
                continue
            break
    return {"steps": n, "hits": hits, "leaves": leaves, "follow_steps": follow_steps,
            "return_checks": return_checks}


def checked_run(planner, polygons, start_xy, goal_xy, max_time_s: float, **kwargs) -> sim2d.SimResult:
    """:func:`quadbug_mj.planning.sim2d.run`, then every invariant on the flight."""
    rec = planner if isinstance(planner, PlannerRecorder) else PlannerRecorder(planner)
    result = sim2d.run(rec, polygons, start_xy, goal_xy, max_time_s, **kwargs)
    check_planner_invariants(rec)
    return result


def with_planner_settings(mission, **overrides):
    """Give a prepared mission a planner of the same kind with some settings
    changed (e.g. progress_margin_m, return_radius_m), recording it."""
    settings = dataclasses.replace(mission.planner_settings, **overrides)
    inner = mission.planner.planner if isinstance(mission.planner, PlannerRecorder) else mission.planner
    planner = type(inner)(inner.start_xy, inner.goal_xy, settings)
    mission.planner_settings = settings
    mission.planner = PlannerRecorder(planner)
    return mission


def checked_fly(mission, **fly_kwargs):
    """Fly a prepared mission with its planner recorded, then check every invariant.
    Returns the FlightResult (``result.extra['invariants']`` holds the counts)."""
    if not isinstance(mission.planner, PlannerRecorder):
        mission.planner = PlannerRecorder(mission.planner)
    result = mission.fly(**fly_kwargs)
    result.extra["invariants"] = check_planner_invariants(mission.planner)
    return result


def checked_fly_mission(map_source, settings=None, *, planner_overrides=None, **kwargs):
    """:func:`quadbug_mj.mission.assembly.fly_mission` with every invariant checked."""
    from quadbug_mj.mission.assembly import MissionSettings, prepare_mission

    progress = kwargs.pop("progress", None)
    mission = prepare_mission(map_source, settings if settings is not None else MissionSettings(), **kwargs)
    if planner_overrides:
        with_planner_settings(mission, **planner_overrides)
    return checked_fly(mission, progress=progress)
