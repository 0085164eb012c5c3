"""planning/base.py by value: its look-up tables, memory and scripted steps.

Issue 14's mutation run showed the boundary-following tables, the leave
table, the "way is clear" cache, the leave's speed ramp and the passage test
checked only by flight outcome, where a wrong margin still flies. Here each
is held against something written independently:

* the fan table against shapely's point-to-polyline distance (bit j set iff
  the distance from the cell centre minus half the cell diagonal is below the
  standoff, resp. the relaxed standoff ``rho - c/4``), the leave table against
  a scalar re-implementation of its docstring (five samples a cell) with the
  corridor computed here from the settings;
* the tables' outer ring (zeroed, where points off the table are clipped):
  every reference point of the fan lies farther than the standoff from it;
* the memory ring buffer against a ``collections.deque`` of the same size;
* scripted steps (positions and scans chosen by hand, no flight) against
  hand-computed references: the reference keeps the standoff from a point
  seen long before, with no new reading since; the reference just after a
  leave ramps from the speed already along the m-line; a doorway is a
  passage only below ``2 rho + 0.1 m`` and with the wall going on beyond;
  the lap at the minimum standoff records its own hit heading.

Non-default settings (range 0.3 m, 0.7 m/s, a_lat 3 m/s^2, following right,
a 0.3 s ramp, an m-line off the origin) so a factor of 1 or a zero cannot
hide a slip.
"""

from __future__ import annotations

import collections
import math

import numpy as np
import pytest
import shapely

from quadbug_mj.planning import Bug2Planner, Mode, OnlineBug2Planner, PlannerSettings, RangeScan
from quadbug_mj.planning.follow import CELL_M as _CELL_M
from quadbug_mj.planning.follow import MIN_LAP_FRACTION

ODD = PlannerSettings(sensor_range_m=0.3, speed_mps=0.7, max_lateral_accel_mps2=3.0, follow="right")


def _geometries(settings):
    planner = Bug2Planner((0.3, -0.2), (8.0, 1.0), settings)
    out = [("nominal", planner._nominal, settings.effective_clearance_m)]
    if planner._tight_geometry is not None:
        out.append(("tight", planner._tight_geometry, settings.min_clearance_m))
    return out


def _grid(g):
    """Cell centres of a geometry's tables: (n, half width W, axis)."""
    n = g["_cells"]
    half_width = (g["_grid_offset"] - 0.5) * _CELL_M
    assert n == int(round(2 * half_width / _CELL_M)) + 1
    return n, half_width, -half_width + _CELL_M * np.arange(n)


@pytest.mark.parametrize("settings", [ODD, PlannerSettings()], ids=["odd", "default"])
def test_fan_table_bits_are_the_shapely_distances(settings):
    """Bit j (16 + j) of a cell: shapely's distance from the cell centre to the
    polyline through arc j's reference points, minus half the cell diagonal,
    is below the standoff (the relaxed standoff). Cells within 1e-9 m of a
    threshold are left out (float round-off of two distance formulas, far
    below the 1 cm cell); the outer ring is all clear by construction."""
    for name, g, clearance in _geometries(settings):
        n, _, axis = _grid(g)
        table = g["_table"].reshape(n, n)
        rho, relaxed = g["_rho"], g["_rho"] - 0.25 * clearance
        assert rho == pytest.approx(settings.vehicle_radius_m + clearance, abs=1e-15)
        xs, ys = np.meshgrid(axis, axis)  # row = iy, as the table
        pts = shapely.points(xs.ravel(), ys.ravel())
        for j, arc in enumerate(g["_fan"]):
            line = shapely.LineString(np.c_[arc.real, arc.imag])
            low = (shapely.distance(pts, line) - _CELL_M * math.sqrt(0.5)).reshape(n, n)
            for bit, threshold in ((j, rho), (16 + j, relaxed)):
                got = (table >> bit) & 1
                want = (low < threshold).astype(int)
                want[0, :] = want[-1, :] = want[:, 0] = want[:, -1] = 0
                clear_cut = np.abs(low - threshold) > 1e-9
                bad = (got != want) & clear_cut
                assert not bad.any(), (name, j, bit, int(bad.sum()))
                assert want[clear_cut].sum() > 50  # the arc's band is on the table
        k = len(g["_fan"])
        assert ((table & 0xFFFF) >> k).max() == 0 and (table >> (16 + k)).max() == 0  # no bit beyond K


@pytest.mark.parametrize("settings", [ODD, PlannerSettings()], ids=["odd", "default"])
def test_tables_outer_ring_lies_beyond_the_standoff_of_every_reference_point(settings):
    """Points off the table are clipped onto its outer ring, which is all clear:
    sound only if every point mapped there (|x| or |y| beyond W - cell/2, the
    inner edge of the ring) is farther than the standoff from every reference
    point of the fan (and from the leave test's reach, leave_free + rho along
    the line). Hand geometry: the Chebyshev distance from a point z to that
    square is W - cell/2 - max(|Re z|, |Im z|)."""
    for name, g, _ in _geometries(settings):
        _, half_width, _ = _grid(g)
        inner = half_width - 0.5 * _CELL_M
        fan = g["_fan"]
        margin = inner - np.maximum(np.abs(fan.real), np.abs(fan.imag)).max()
        assert margin > g["_rho"], (name, margin, g["_rho"])
        assert inner > settings.effective_leave_free_m + g["_rho"], name


def _leave_blocked_by_hand(axis, cell, rho, corridor, leave_free):
    """The leave table's docstring, one scalar corner at a time: a cell is blocked when
    all four of its corners are."""
    n = axis.size
    out = np.zeros((n, n), bool)
    for iy in range(1, n - 1):  # the outer ring stays clear
        for ix in range(1, n - 1):
            out[iy, ix] = all(
                x > 0 and abs(y) < corridor and x - math.sqrt(max(rho * rho - y * y, 0.0)) < leave_free
                for x, y in ((axis[ix] + dx * cell, axis[iy] + dy * cell)
                             for dx, dy in ((-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5))))
    return out


@pytest.mark.parametrize("settings", [ODD, PlannerSettings(leave_free_m=0.12, clearance_m=0.15)],
                         ids=["odd", "leave_free_0.12"])
def test_leave_table_is_its_docstring_with_the_free_runs_corridor(settings):
    """The leave table against a scalar loop over the four corners of a cell, with
    the corridor written out here from the settings: rho - clearance / 4 (the
    free run's corridor, ``_corridor2``). Exact booleans: the samples are
    whole multiples of half a cell, the same floats on both sides."""
    for name, g, clearance in _geometries(settings):
        n, _, axis = _grid(g)
        rho = settings.vehicle_radius_m + clearance
        corridor = rho - 0.25 * clearance
        assert g["_corridor2"] == pytest.approx(corridor ** 2, rel=1e-12)
        want = _leave_blocked_by_hand(axis, _CELL_M, rho, corridor, settings.effective_leave_free_m)
        got = g["_leave_blocked"].reshape(n, n)
        assert want.sum() > 100, name
        assert np.array_equal(got, want), (name, int((got != want).sum()))


def test_leave_table_rejects_only_leaves_the_free_run_rejects():
    """Soundness of the quick reject, against the exact free run: 4000 random points
    (seeded) near the corridor, points just behind the vehicle inside the standoff
    among them; a point on a blocked cell must make ``_free_run`` along +x from the
    origin shorter than leave_free (else a leave that was due is refused: a false
    "unreachable" on a generated map). And the table is worth its look-up: it catches
    most of the points that block (the cells along the region's edge are the rest)."""
    planner = Bug2Planner((0.3, -0.2), (8.0, -0.2), ODD)
    g = planner._nominal
    n, _, _ = _grid(g)
    rng = np.random.default_rng(1414)
    pts = rng.uniform(-0.1, 0.7, 4000) + 1j * rng.uniform(-0.6, 0.6, 4000)
    leave_free = ODD.effective_leave_free_m
    blocked_exact = np.array([planner._free_run(np.array([p]), 1.0 + 0j) < leave_free for p in pts])
    gi = np.floor(pts.real / _CELL_M + g["_grid_offset"]).astype(int)
    gj = np.floor(pts.imag / _CELL_M + g["_grid_offset"]).astype(int)
    on_table = g["_leave_blocked"][gj * n + gi]
    assert blocked_exact.sum() > 200
    assert blocked_exact[on_table].all()
    assert on_table[blocked_exact].mean() > 0.8
    behind = (pts.real < 0) & (pts.real > -_CELL_M) & (np.abs(pts.imag) < g["_rho"] - 0.05)
    assert behind.sum() > 10 and not on_table[behind].any()


def test_tables_are_read_only():
    """The tables are cached (lru_cache) and shared by every planner with the
    same geometry: a write through one planner would change the others."""
    planner = Bug2Planner((0.3, -0.2), (8.0, 1.0), ODD)
    for key in ("_table", "_leave_blocked"):
        table = planner._nominal[key]
        assert not table.flags.writeable, key
        with pytest.raises(ValueError):
            table[table.size // 2] = 1


def _scan(points, origin=(0.0, 0.0)):
    """A RangeScan whose beams from ``origin`` end on ``points`` (k, 2)."""
    pts = np.asarray(points, float).reshape(-1, 2)
    o = np.broadcast_to(np.asarray(origin, float), pts.shape).copy()
    v = pts - o
    d = np.linalg.norm(v, axis=1)
    return RangeScan(origins_xy=o, directions_xy=v / d[:, None], distances_m=d, range_m=10.0)


def _empty_scan():
    return RangeScan(origins_xy=np.zeros((3, 2)), directions_xy=np.tile((1.0, 0.0), (3, 1)),
                     distances_m=np.full(3, np.inf), range_m=0.3)


@pytest.mark.parametrize("dtype", [np.float32, np.int64])
def test_as_complex_converts_an_array_that_is_not_float64(dtype):
    """float32 (8 bytes a point) and int64 (16 bytes, the size of a complex128, so a
    raw view would read the integers' bits as floats): both become x + iy exactly."""
    from quadbug_mj.planning.memory import as_complex
    xy = np.array([[1, 2], [3, -4], [5, 7]], dtype=dtype)
    np.testing.assert_array_equal(as_complex(xy), np.array([1 + 2j, 3 - 4j, 5 + 7j]))


def test_an_empty_scan_adds_no_points_and_names_no_new_slots():
    """The slots a scan wrote (what the follower grows its boundary from): three for a
    scan of three hits, then none for a scan that hit nothing, the three kept."""
    planner = Bug2Planner((0.3, -0.2), (50.0, -0.2), PlannerSettings(memory_size=16))
    assert planner._remember(_scan([(10.0, 30.0), (10.5, 30.0), (11.0, 30.0)], origin=(10.0, 29.0))) == 3
    # the slots named hold this scan's points (1e-12: a unit direction times its length)
    np.testing.assert_allclose(planner._mem[planner._new_slots], [10 + 30j, 10.5 + 30j, 11 + 30j], atol=1e-12)
    assert planner._remember(_empty_scan()) == 0
    assert planner._new_slots.size == 0 and len(planner.memory_xy) == 3


def test_memory_ring_keeps_the_last_points_as_a_deque_does():
    """Scans of 5, 5, 6 (fills the 16 slots exactly), 7 (wraps), 20 (more than
    the memory) and 3 points, against a deque(maxlen=16)."""
    s = PlannerSettings(memory_size=16)
    planner = Bug2Planner((0.3, -0.2), (50.0, -0.2), s)
    ref = collections.deque(maxlen=16)
    k = 0
    for count in (5, 5, 6, 7, 20, 3):
        pts = [(10.0 + 0.01 * (k + i), 30.0) for i in range(count)]  # far away: never in the way
        k += count
        ref.extend(pts)
        planner._remember(_scan(pts, origin=(10.0, 29.0)))
        got = sorted(map(tuple, np.round(planner.memory_xy, 9)))
        want = sorted((round(x, 9), round(y, 9)) for x, y in ref)
        assert got == want, count


@pytest.mark.parametrize("cls", [Bug2Planner, OnlineBug2Planner])
def test_reference_keeps_the_standoff_from_a_point_seen_long_before(cls):
    """One point on the m-line 3 m ahead, seen once; then only empty scans while
    the vehicle moves along the line 0.1 m a period (the cache of "way clear"
    must expire in time: it holds only while the vehicle is nearer its last
    check than (distance to memory - look-ahead - standoff)). Every reference
    point of every GO step keeps the standoff from the point (to 1e-9 of it:
    round-off of the cut), and the hit comes at the first step whose free run
    (distance - standoff, on the line) is within hit_gap."""
    s = ODD
    start = np.array([0.3, -0.2])
    u = np.array([math.cos(0.3), math.sin(0.3)])  # an m-line off the axes
    planner = cls(start, start + 8.0 * u, s)
    wall = start + 3.0 * u
    rho = s.standoff_m
    hit_at = None
    for k in range(40):
        pos = start + 0.1 * k * u
        step = planner.step(0.02 * k, pos, _scan([wall], origin=wall - 0.2 * u) if k == 0 else _empty_scan())
        if step.mode is Mode.FOLLOW_BOUNDARY:
            hit_at = k
            break
        gap = np.linalg.norm(step.reference_xy - wall, axis=1).min()
        assert gap >= rho * (1 - 1e-9), (k, gap, rho)
    # the hit: at the first step whose free run (distance - standoff) is <= hit_gap
    want = next(k for k in range(40) if 3.0 - 0.1 * k - rho <= s.effective_hit_gap_m + 1e-12)
    assert hit_at == want


LEAVE = PlannerSettings(sensor_range_m=0.4, speed_ramp_s=0.3)  # 15 ramp steps < N = 20


def _leave_step(theta_deg: float, ahead_m: float | None = None, q_m: float = 0.6,
                settings: PlannerSettings = LEAVE, tight_before_m: float | None = None):
    """A Bug2 hit at the start, then one step at P on the m-line 2 m on, whose
    nearest memory point q makes the followed tangent point theta from the
    m-line direction (tangent = normal * (-i) when following left, normal
    from q to P): q = P - q_m i e^{i theta}. Optionally a point ahead on the
    line, ``ahead_m`` beyond the standoff; optionally the follower flew the minimum
    standoff ``tight_before_m`` of path before P (state set by hand: the crowded stretch
    of a lap is seconds of flight). Returns (planner, P, step)."""
    s = settings
    start = np.array([0.5, 0.25])  # off the origin: base != 0
    planner = Bug2Planner(start, start + (4.0, 0.0), s)
    # every remembered point on one boundary (the hit's point and q are 2 m apart): these
    # tests are of the leave reference's shape; which points the boundary has, test_invariants
    planner._link_m, planner._bridge_m = 10.0, math.inf  # (no gap between them to bridge)
    first = planner.step(0.0, start, _scan([start + (s.standoff_m + 0.5 * s.effective_hit_gap_m, 0.0)]))
    assert first.mode is Mode.FOLLOW_BOUNDARY
    p = complex(*(start + (2.0, 0.0)))
    q = p - 1j * q_m * complex(math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg)))
    pts = [(q.real, q.imag)]
    if ahead_m is not None:
        pts.append((p.real + s.standoff_m + ahead_m, p.imag))
    if tight_before_m is not None:  # the odometer reads 2 m more at P
        planner._tight_at_m = planner._follow_m + 2.0 - tight_before_m
    step = planner.step(0.02, np.array((p.real, p.imag)), _scan(pts, origin=(p.real, p.imag)))
    return planner, np.array((p.real, p.imag)), step


@pytest.mark.parametrize("theta_deg, along", [(0.0, 1.0), (-60.0, 0.5), (-90.0, 0.0), (180.0, 0.0)])
def test_leave_ramps_from_the_speed_already_along_the_m_line(theta_deg, along):
    """Right after a leave the reference ramps as from a phase of
    max(cos theta, 0) * ramp_steps periods: distance of point k =
    v Ts sum_{i=1..k} min((phase + i) / ramp_steps, 1) (speed rising linearly
    over speed_ramp_s); along the m-line already at speed, no ramp at all."""
    s = LEAVE
    planner, p, step = _leave_step(theta_deg)
    assert step.mode is Mode.GO_TO_GOAL and planner.events[-1].kind == "leave"
    ramp_steps = s.speed_ramp_s / s.sample_time_s
    phase = along * ramp_steps
    frac = np.minimum((phase + np.arange(1, s.horizon_steps + 1)) / ramp_steps, 1.0)
    dist = np.cumsum(frac) * s.effective_speed_mps * s.sample_time_s
    want = p + dist[:, None] * np.array([1.0, 0.0])
    np.testing.assert_allclose(step.reference_xy, want, atol=1e-9)  # round-off of complex arithmetic


def test_leave_reference_stops_at_the_free_run():
    """At a leave with a point ahead on the line, 0.2 m beyond the standoff
    (more than leave_free, less than the look-ahead), the reference runs at
    full speed (tangent along the line) and stops 0.2 m on: exactly the
    standoff from that point, with the m-line starting off the origin."""
    s = LEAVE
    planner, p, step = _leave_step(0.0, ahead_m=0.2)
    assert step.mode is Mode.GO_TO_GOAL and planner.events[-1].kind == "leave"
    k = np.arange(1, s.horizon_steps + 1)
    dist = np.minimum(k * s.effective_speed_mps * s.sample_time_s, 0.2)
    np.testing.assert_allclose(step.reference_xy, p + dist[:, None] * np.array([1.0, 0.0]), atol=1e-9)


@pytest.mark.parametrize("ahead_m, beside_m, adaptive, tight_before_m, leaves", [
    (0.2, 0.45, True, 0.3, True), (0.2, 0.45, False, 0.3, False), (0.2, 0.40, True, 0.3, False),
    (0.2, 0.56, True, 0.3, True), (0.4, 0.45, True, 0.3, False), (0.2, 0.45, True, 1.2, False),
    (0.2, 0.45, True, None, False)])
def test_a_leave_blocked_at_the_standoff_is_tried_at_the_minimum_when_hugging(
        ahead_m, beside_m, adaptive, tight_before_m, leaves):
    """At the m-line crossing the followed wall point q lies ``ahead_m`` ahead and
    ``beside_m`` beside the line. Range 0.4 m: standoff 0.58 m, corridor 0.58 - 0.2 / 4
    = 0.53 m; minimum 0.43 m, corridor 0.43 - 0.05 / 4 = 0.4175 m; hugging below
    (0.58 + 0.43) / 2 = 0.505 m from q. At (0.2, 0.45), 0.49 m from the vehicle, q is in
    the standoff's corridor and blocks it within leave_free (0.2 - sqrt(0.58^2 - 0.45^2)
    = -0.17 m < 0.1) and lies beside the minimum's corridor: the adaptive planner tries
    the minimum and leaves, GO_TO_GOAL held at the minimum standoff; the fixed standoff
    has no minimum to try (no leave). At (0.2, 0.40) q is in the minimum's corridor too
    (0.2 - sqrt(0.43^2 - 0.40^2) = 0.04 m < 0.1: no leave); at (0.2, 0.56) beside the
    standoff's (a leave at the standoff, GO not held tight). At (0.4, 0.45), 0.60 m off,
    the follower keeps the standoff (0.4 - 0.37 = 0.03 m < 0.1: blocked there) and is not
    hugging: it follows on, no leave at the minimum. Hugging means within 1 m of path
    (HUG_AFTER_TIGHT_M) of flying the minimum standoff: 0.3 m before, as just out of a
    crowded gap; not 1.2 m before, nor never in this flight (a follower that drifted in at
    a corner). Every reference point keeps the standoff in force."""
    s = PlannerSettings(sensor_range_m=0.4, speed_ramp_s=0.3, adaptive_standoff=adaptive)
    assert (s.standoff_m - s.effective_clearance_m / 4, s.min_standoff_m - s.min_clearance_m / 4,
            (s.standoff_m + s.min_standoff_m) / 2) == pytest.approx((0.53, 0.4175, 0.505))
    q_m = math.hypot(ahead_m, beside_m)
    theta_deg = math.degrees(math.atan2(ahead_m, beside_m))  # q = P + q_m (sin theta, -cos theta)
    planner, p, step = _leave_step(theta_deg, q_m=q_m, settings=s, tight_before_m=tight_before_m)
    left = planner.events[-1].kind == "leave"
    assert left == leaves and (step.mode is Mode.GO_TO_GOAL) == leaves
    if leaves:
        tight = beside_m < 0.53
        assert planner._tight_go == tight and planner.tight == tight
        rho = s.min_standoff_m if tight else s.standoff_m
        q = p + (ahead_m, -beside_m)
        assert np.linalg.norm(step.reference_xy - q, axis=1).min() >= rho - 1e-9
        if tight:  # beside the corridor and over the minimum: nothing to keep clear of
            np.testing.assert_allclose(step.reference_xy[:, 1], p[1], atol=1e-9)
    else:
        assert step.mode is Mode.FOLLOW_BOUNDARY


def test_go_stays_at_the_minimum_while_the_wall_it_left_is_within_the_standoff():
    """After a leave at the minimum standoff (q 0.2 m ahead, 0.45 m beside, as above), two
    steps on the m-line with nothing new seen: 0.4 m on, q lies 0.2 m behind, 0.49 m from
    the vehicle, inside the standoff (0.58 m) though neither ahead nor beside the line's
    corridor: GO stays at the minimum standoff and its reference keeps that from q; 1.2 m
    on (q 1.04 m off) it is back at the standoff."""
    s = PlannerSettings(sensor_range_m=0.4, speed_ramp_s=0.3)
    theta_deg = math.degrees(math.atan2(0.2, 0.45))
    planner, p, step = _leave_step(theta_deg, q_m=math.hypot(0.2, 0.45), settings=s, tight_before_m=0.3)
    assert planner.events[-1].kind == "leave" and planner.tight
    q = p + (0.2, -0.45)
    for on_m, tight in ((0.4, True), (1.2, False)):
        pos = p + (on_m, 0.0)
        step = planner.step(0.04 + on_m, pos, _empty_scan())
        assert step.mode is Mode.GO_TO_GOAL and planner.tight == tight, on_m
        rho = s.min_standoff_m if tight else s.standoff_m
        assert np.linalg.norm(step.reference_xy - q, axis=1).min() >= rho - 1e-9  # round-off


def _passage(width_m: float, beyond_gap_m: float | None, m_followed: bool = True, planner=None):
    """Memory (relative to the vehicle at 0): the followed point q = 0.5 i, a
    point m at ``width_m`` from q along +x, and (optionally) a wall point on
    the far side of q, ``beyond_gap_m`` from the probe point q - 0.12 (q - m)/|q - m|."""
    planner = planner or Bug2Planner((0.3, -0.2), (8.0, 1.0), PlannerSettings())
    q = 0.5j
    rel = [q, q + width_m]
    if beyond_gap_m is not None:
        rel.append(q - 0.12 - beyond_gap_m)
    rel = np.array(rel + [complex(50.0, 50.0)] * 4)  # empty slots far away
    planner._followed = np.ones(len(rel), bool)  # every point on the followed boundary
    planner._followed[1] = m_followed
    return planner._passage_across(0j, rel, rel[0])


def test_passage_is_an_opening_only_the_minimum_standoff_fits():
    """Bounds by hand, default settings: 2 (R + c_min) = 0.86 m <= width <
    2 (R + c) + 0.1 m = 1.26 m, and the wall going on within 0.05 m of the
    probe 0.12 m beyond q. Widths and gaps 0.01 m inside or outside them."""
    s = PlannerSettings()
    lo, hi = 2 * s.min_standoff_m, 2 * s.standoff_m + 0.1
    assert (lo, hi) == pytest.approx((0.86, 1.26))
    assert _passage(hi - 0.01, 0.0)
    assert _passage(lo + 0.01, 0.0)
    assert not _passage(hi + 0.01, 0.0)  # the standoff's follower passes it
    assert not _passage(lo - 0.01, 0.0)  # not even the minimum standoff fits
    assert _passage(1.0, 0.04)
    assert not _passage(1.0, 0.06)  # the wall ends at q: a corner, not a doorway
    assert not _passage(1.0, None)


@pytest.mark.parametrize("offset_m, passage", [(0.08, True), (0.12, False)])
def test_an_opening_whose_far_side_was_on_the_hit_obstacle_at_the_hit_counts_at_once(offset_m, passage):
    """A door beside the hit point: its far side m, not followed now (the memory forgot
    the hit obstacle's points since the hit), lies ``offset_m`` from a point of the hit
    obstacle as the hit flooded it. Within OPENING_NEAR_M (0.1 m) it is on the followed
    boundary: the opening counts now, before the lap closes at the hit point in the
    door's mouth; 0.12 m off it is kept for the lap as any other far side."""
    from quadbug_mj.planning.follow import OPENING_NEAR_M
    assert OPENING_NEAR_M == 0.1
    planner = Bug2Planner((0.3, -0.2), (8.0, 1.0), PlannerSettings())
    planner._seed_pts = np.array([0.5j + 1.0 + offset_m * 1j, 5.0 + 5.0j])
    assert _passage(1.0, 0.0, m_followed=False, planner=planner) is passage
    assert planner._openings.size == (0 if passage else 1)


def test_an_opening_counts_once_its_far_side_is_on_the_followed_boundary():
    """A doorway whose far side m is not (yet) on the followed boundary (a gap to
    another obstacle, or the other side of a door in a wall that goes round the room)
    is no passage now; m is kept, and the passage counts when a point joins the
    followed boundary within 0.1 m of it (the lap linked the two sides), not when one
    joins 0.2 m away (the memory of another place)."""
    planner = Bug2Planner((0.3, -0.2), (8.0, 1.0), PlannerSettings())
    assert not _passage(1.0, 0.0, m_followed=False, planner=planner)
    np.testing.assert_allclose(planner._openings, [0.5j + 1.0])
    assert not _passage(1.0, 0.0, m_followed=False, planner=planner)  # kept once
    assert planner._openings.size == 1
    planner._followed = np.zeros(planner._mem.size, bool)  # the planner's own memory again
    for offset, confirmed in ((0.2, False), (0.08, True)):
        slots = planner._write(np.array([0.5j + 1.0 + offset * 1j]))
        planner._followed[slots] = True
        planner._joined = [slots]
        assert planner._opening_confirmed() is confirmed
    planner._seed_followed(int(slots[0]))  # a new episode forgets them
    assert planner._openings.size == 0


def test_the_lap_at_the_minimum_standoff_takes_its_own_hit_heading():
    """A lap at the standoff closes (back at its hit point, heading within 90
    deg of the hit's) after a passage was seen: the planner goes to the minimum
    standoff with the hit point here, and its next step records that step's
    tangent as the new hit heading (the lap closure compares against it).
    State set by hand (a lap flown is minutes of simulation): one wall point q
    0.6 m below P, off the m-line; tangent by hand, following left: the unit
    normal from q to the vehicle turned by -90 deg."""
    planner = Bug2Planner((0.3, -0.2), (8.0, -0.2), PlannerSettings())
    p = np.array([1.0, 1.0])
    q = p - (0.0, 0.6)
    planner._remember(_scan([q], origin=p))
    planner._followed[planner._new_slots] = True  # q is the followed boundary
    planner.mode = Mode.FOLLOW_BOUNDARY
    planner._hit_c, planner._departed, planner._passage_seen = complex(*p), True, True
    planner._lap_m = 10.0  # a lap flown
    planner._return_d = 0.0  # the step before was as near: the closest approach is here
    planner._hit_heading = complex(math.cos(math.radians(60)), math.sin(math.radians(60)))
    planner.step(1.0, p, _empty_scan())
    assert planner.tight and planner.mode is Mode.FOLLOW_BOUNDARY and not planner._departed
    p2 = p + (0.02, 0.0)
    planner.step(1.02, p2, _empty_scan())
    normal = complex(*(p2 - q)) / np.linalg.norm(p2 - q)
    assert planner._hit_heading == pytest.approx(normal * -1j, abs=1e-12)  # round-off of one division
    assert planner.hit_point_xy.tolist() == p.tolist()  # the hit point of the tight lap: where it began


@pytest.mark.parametrize("before_m", [math.inf, 5.26])
def test_a_near_lap_leaves_halfway_between_the_near_miss_and_the_hit(before_m):
    """A lap closes (back at its hit point, a lap flown, no opening seen) after passing a
    point 5.25 m from the goal with the way free, the hit point 5.31 m: a near lap (event
    "near lap"), whose leave threshold is halfway, 5.28 m, or the previous leave's
    threshold when that is lower (5.26 m: every leave stays below the one before). State
    set by hand as in the tight-lap test; one wall point 0.6 m below the vehicle."""
    planner = Bug2Planner((0.3, -0.2), (8.0, -0.2), PlannerSettings())
    p = np.array([1.0, 1.0])
    planner._remember(_scan([p - (0.0, 0.6)], origin=p))
    planner._followed[planner._new_slots] = True
    planner.mode = Mode.FOLLOW_BOUNDARY
    planner._hit_c, planner._departed, planner._passage_seen = complex(*p), True, False
    planner._lap_m, planner._return_d = 10.0, 0.0
    planner._hit_heading = complex(math.cos(math.radians(60)), math.sin(math.radians(60)))
    planner._hit_d, planner._near_miss_d, planner._leave_below_before = 5.31, 5.25, before_m
    planner.step(1.0, p, _empty_scan())
    assert [e.kind for e in planner.events] == ["near lap"] and planner._near_lap
    assert planner._leave_below_m == pytest.approx(min(before_m, 5.28), abs=1e-12)
    assert planner.mode is Mode.FOLLOW_BOUNDARY and not planner._departed and planner._lap_m == 0.0


def test_the_line_reference_brakes_to_stop_at_the_free_run():
    """With max_accel a (2 m/s^2 here), a free run s_max shorter than the braking distance
    v^2 / 2a (0.7^2 / 4 = 0.12 m > 0.05 m) caps the reference's speed at sqrt(2 a s_max)
    = 0.447 m/s: point k at min(k Ts v_stop, s_max); past the ramp. By hand from the
    kinematics of a stop within s_max."""
    s = PlannerSettings(speed_mps=0.7, max_accel_mps2=2.0)
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    planner._ramp_phase = planner._ramp_steps  # the ramp is over
    u = complex(math.cos(0.3), math.sin(0.3))
    ref = planner._line_reference(0.5 + 0.2j, u, 0.05)
    k = np.arange(1, s.horizon_steps + 1)
    want = np.minimum(k * s.sample_time_s * math.sqrt(2 * 2.0 * 0.05), 0.05)
    rel = (ref - (0.5 + 0.2j)) * u.conjugate()  # along and across u (1e-12: round-off)
    np.testing.assert_allclose(rel.real, want, atol=1e-12)
    np.testing.assert_allclose(rel.imag, 0.0, atol=1e-12)


def test_fan_is_the_documented_one_most_inward_first():
    """The fan's curvatures times the standoff are those of the module
    docstring (step 4), in that order: the first clear arc is taken, so the
    order is the preference, most inward (toward the obstacle) first."""
    from quadbug_mj.planning.follow import FAN_CURVATURE_TIMES_STANDOFF as fan

    assert fan == (1.0, 0.6, 0.3, 0.1, 0.0, -0.3, -0.7, -1.2, -2.0, -3.0, -4.5)
    assert all(a > b for a, b in zip(fan, fan[1:]))


@pytest.mark.parametrize("follow", ["left", "right"])
def test_boundary_reference_on_a_remembered_point_keeps_a_unit_normal(follow):
    """The vehicle exactly on its nearest remembered point (no direction from
    it): the fallback normal is +x, a unit vector, so the tangent is a unit
    vector (-y following left, +y following right, hand rotation by -+90 deg)
    and the fan starts on the followed offset curve, standoff + 2 cm out."""
    s = PlannerSettings(follow=follow)
    planner = Bug2Planner((0.3, -0.2), (8.0, 1.0), s)
    pos = complex(1.0, 1.0)
    rel = np.array([0j] + [complex(50.0, 50.0)] * 3)
    planner._dist = np.abs(rel)
    ref, tangent, _ = planner._boundary_reference(pos, rel, complex(rel[0]), 0.0)
    assert tangent == (-1j if follow == "left" else 1j)
    first = ref[0] - pos  # one step along the fan from the offset curve's point
    along = (first * np.conj(tangent)).real
    # normal = +1: the real part of the rest is the offset along it; a first step
    # of arc s = v Ts bends by at most |kappa| s^2 / 2 = (4.5 / 0.58) 0.02^2 / 2 = 1.6 mm
    assert (first - along * tangent).real == pytest.approx(s.standoff_m + 0.02, abs=2e-3)


# -- Bug2 off its m-line; bridges across the gaps a link spans -------------------------
def test_bug2_off_its_m_line_measures_the_free_run_on_the_m_line():
    """Bug2's reference runs on the m-line, so its free run is the m-line's, from the
    vehicle's projection on it (0.26 m off, as just after a leave): a point that blocks
    only the vehicle's own parallel line is no hit (the lap it started never met the
    m-line again: a false "unreachable"); a point that blocks only the m-line cuts the
    reference where the standoff from it begins (by the formula of the module doc)."""
    s = PlannerSettings()
    rho = s.standoff_m
    pos = np.array([1.0, -0.26])
    # 0.39 m from the vehicle's line, 0.65 m from the m-line (y = 0)
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    step = planner.step(0.0, pos, _scan([(1.4, -0.65)], origin=pos))
    assert step.mode is Mode.GO_TO_GOAL and not planner.events
    np.testing.assert_allclose(step.reference_xy[:, 1], 0.0, atol=1e-12)  # on the m-line
    assert np.hypot(*(step.reference_xy - (1.4, -0.65)).T).min() >= rho
    # 0.45 m from the m-line, 0.71 m from the vehicle's line
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    step = planner.step(0.0, pos, _scan([(1.5, 0.45)], origin=pos))
    free = 0.5 - math.sqrt(rho ** 2 - 0.45 ** 2)
    assert step.mode is Mode.GO_TO_GOAL and free > s.effective_hit_gap_m
    assert step.reference_xy[:, 0].max() == pytest.approx(1.0 + free, abs=1e-9)
    assert np.hypot(*(step.reference_xy - (1.5, 0.45)).T).min() >= rho - 1e-9


@pytest.mark.parametrize("gap_m, bridged", [(0.88, True), (0.82, True), (0.78, False), (0.95, False),
                                            (0.05, False)])
def test_a_link_that_spans_a_gap_the_least_standoff_fits_is_bridged(gap_m, bridged):
    """Two walls whose nearest points are ``gap_m`` apart. Under the link (2 (R + c_min)
    + 4 cm = 0.90 m) they are one boundary; a gap of at least 2 (0.43 - 0.05 / 4 - 0.02)
    = 0.795 m between them (the fan's relaxed standoff less the tracker's cut fits) gets
    a followed point at the link's midpoint, so no follower slips through and orbits one
    wall alone; 0.78 m needs none. Over the link: the other wall is not followed and
    nothing is written; a link along one wall (5 cm) needs no bridge. The shut gap:
    every point of the segment between the two nearest points lies within the minimum
    standoff of a remembered point."""
    s = PlannerSettings()
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    wall_a = [complex(-1.0 + 0.05 * k, 0.0) for k in range(21)]  # x in [-1, 0], y = 0
    # from x = gap_m on, 0.2 m apart: only its first point lies within the link of wall_a
    # (the bridge is the one link across the gap, none to its farther points)
    wall_b = [complex(gap_m + 0.2 * k, 0.0) for k in range(6)]
    slots = planner._write(np.array(wall_a + wall_b))
    planner._seed_followed(int(slots[0]))
    before = set(planner._mem[planner._followed].tolist())
    followed = planner._mem[planner._followed]
    assert (np.abs(followed - complex(gap_m, 0.0)).min() < 1e-12) == (gap_m < planner._link_m)
    new = set(followed.tolist()) - set(wall_a) - set(wall_b)
    assert bool(new) == bridged and planner._bridged == bridged
    if bridged:
        (mid,) = new
        assert mid == pytest.approx(complex(gap_m / 2, 0.0), abs=1e-12) and mid in before
        seg = np.linspace(0.0, gap_m, 101) + 0j
        mem = planner._mem[planner._mem.real < 1e8]
        assert np.abs(seg[:, None] - mem[None, :]).min(axis=1).max() < s.min_standoff_m


@pytest.mark.parametrize("grow", [False, True], ids=["flood", "joining"])
@pytest.mark.parametrize("here, linked", [(0.425 + 0.05j, False), (0.425 - 0.29j, False),
                                          (0.425 + 0.31j, True), (-0.4 + 0.45j, True)])
def test_no_link_needing_a_bridge_is_made_across_the_vehicle(grow, here, linked):
    """Two walls 0.85 m apart (a link that needs a bridge, 0.795-0.90 m). With the vehicle
    within ACROSS_M (0.3 m) of the segment between their nearest points (5 cm, 29 cm off
    it) it is in the gap already: the far wall does not join the followed boundary
    through that link and no bridge is written on or beside it; 31 cm off the segment,
    or beside wall a away from the gap, the link and its bridge are made. Whether the
    far wall joins by the hit's flood over the memory or as new points seen next to a
    followed boundary."""
    from quadbug_mj.planning.follow import ACROSS_M
    assert ACROSS_M == 0.3
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), PlannerSettings())
    wall_a = [complex(-1.0 + 0.05 * k, 0.0) for k in range(21)]  # x in [-1, 0], y = 0
    wall_b = [complex(0.85 + 0.2 * k, 0.0) for k in range(6)]  # only 0.85 + 0j links to wall_a
    planner._here = here
    if grow:
        slots_a = planner._write(np.array(wall_a))
        planner._seed_followed(int(slots_a[0]))
        planner._new_slots = planner._write(np.array(wall_b))
        planner._here = here
        planner._grow_followed()
    else:
        slots = planner._write(np.array(wall_a + wall_b))
        planner._seed_followed(int(slots[0]))
    followed = set(planner._mem[planner._followed].tolist())
    assert (0.85 + 0j in followed) == linked and planner._bridged == linked
    assert set(wall_a) <= followed  # wall a itself is linked along its own points (5 cm)


def _bridged_walls(gap_m=0.85):
    """A planner following wall A (x in [-1, 0]) with wall B from x = gap_m on: one link
    across the gap, bridged at its midpoint (the test above)."""
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), PlannerSettings())
    wall_a = [complex(-1.0 + 0.05 * k, 0.0) for k in range(21)]
    wall_b = [complex(gap_m + 0.2 * k, 0.0) for k in range(6)]
    slots = planner._write(np.array(wall_a + wall_b))
    planner._seed_followed(int(slots[0]))
    assert planner._bridged and planner._virtual.sum() == 1
    return planner


@pytest.mark.parametrize("height_m, followed", [(0.82, False), (0.40, True)])
@pytest.mark.parametrize("seen", ["before the hit", "after it"])
def test_a_bridge_point_links_only_what_its_ends_link(height_m, followed, seen):
    """A point above the middle of a bridged 0.85 m gap, ``height_m`` over the bridge
    point: at 0.82 m it is within a link (0.90 m) of the bridge point but 0.924 m from
    both ends of the gap, so a disc of the minimum standoff (0.86 m) passes between it
    and either end: another obstacle, not followed (a pole so placed was orbited for
    ever). At 0.40 m it is 0.59 m from the ends: one boundary. Whether the point was in
    the memory at the hit (the flood) or seen later (a new scan)."""
    gap = 0.85
    p = complex(gap / 2, height_m)
    ends = np.array([0.0, gap])
    assert (np.abs(ends - p).min() < 0.90) == followed  # the geometric answer
    if seen == "before the hit":
        planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), PlannerSettings())
        wall_a = [complex(-1.0 + 0.05 * k, 0.0) for k in range(21)]
        wall_b = [complex(gap + 0.2 * k, 0.0) for k in range(6)]
        slots = planner._write(np.array(wall_a + wall_b + [p]))
        planner._seed_followed(int(slots[0]))
        assert planner._bridged != followed  # a linked point shuts the gap itself
    else:
        planner = _bridged_walls(gap)
        planner._new_slots = planner._write(np.array([p]))
        planner._here = complex(0.4, -0.6)
        planner._grow_followed()
    mem = planner._mem[planner._followed]
    assert (np.abs(mem - p).min() < 1e-12) == followed


def test_a_bridge_that_leaves_the_memory_is_written_again_near_the_vehicle():
    """The memory holds a few scans: 160 points of other readings overwrite a bridge
    point. The gap it shut must stay shut while its episode lasts: the next following
    step near it (1 m away, within BRIDGE_KEEP_M = 2 m) writes it again, followed and a
    bridge, with the link's two ends; from 2.5 m away nothing is written (nothing there
    reaches it); a new episode forgets it."""
    planner = _bridged_walls()
    mid = complex(0.425, 0.0)
    far = np.full(160, complex(40.0, 40.0)) + 0.01 * np.arange(160)
    planner._write(far)
    assert np.abs(planner._mem - mid).min() > 1.0  # gone
    planner._new_slots = planner._ring[:0]
    planner._here = mid + 2.5j
    planner._grow_followed()
    assert np.abs(planner._mem - mid).min() > 1.0
    planner._here = mid + 1.0j
    planner._grow_followed()
    i = int(np.abs(planner._mem - mid).argmin())
    assert planner._mem[i] == mid and planner._followed[i] and planner._virtual[i]
    for end in (0.0, 0.85):  # the link's ends come back with it: seen points, followed
        i = int(np.abs(planner._mem - end).argmin())
        assert planner._mem[i] == end and planner._followed[i] and not planner._virtual[i]
    before = planner._mem.copy()
    planner._here = mid + 1.0j
    planner._grow_followed()  # still there: not written twice
    np.testing.assert_array_equal(planner._mem, before)
    # what links to the far end links to the shut gap, though the far wall left the memory:
    # a point 0.59 m from that end (0.68 m from the midpoint, more than half a link)
    planner._write(far)
    planner._here = mid + 1.0j
    planner._grow_followed()
    p = complex(0.85 + 0.2, 0.555)
    assert abs(p - 0.85) < 0.6 and abs(p - mid) > 0.45 + 0.2
    planner._new_slots = planner._write(np.array([p]))
    planner._here = mid + 1.0j
    planner._grow_followed()
    assert planner._followed[planner._new_slots].all()
    planner._write(far)
    planner._seed_followed(int(np.flatnonzero(planner._mem.real < 1e8)[0]))  # a new episode
    planner._new_slots = planner._ring[:0]
    planner._here = mid + 1.0j
    planner._grow_followed()
    assert np.abs(planner._mem - mid).min() > 1.0


@pytest.mark.parametrize("b_m, looped, kept", [(0.449, True, True), (0.41, True, True),
                                               (0.399, True, False), (0.449, False, False)])
def test_after_a_loop_the_follower_keeps_its_side_across_a_channel(b_m, looped, kept):
    """The vehicle in a channel: followed point A 0.452 m to its south, followed on the
    last step; followed point B ``b_m`` to its north (180 deg round, past the 120 deg of
    SIDE_FLIP_COS). After a loop, B nearer by 3 mm or 4.2 cm: A is kept (SIDE_HYST_M =
    5 cm); by 5.3 cm: B is taken. Before a loop the nearest is taken. A point 90 deg
    round (a corner, not across) is taken when nearer, whatever the hysteresis; a new
    episode has no side yet."""
    from quadbug_mj.planning.follow import SIDE_FLIP_COS, SIDE_HYST_M
    assert (SIDE_FLIP_COS, SIDE_HYST_M) == (-0.5, 0.05)
    pos = 1.0 + 1.0j

    def nearest(points):
        planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), PlannerSettings())
        slots = planner._write(np.array(points) + pos)
        planner._followed[slots] = True
        planner._side = -1j  # A's direction, the last step's
        planner._keep_side = looped
        rel = planner._mem - pos
        q, _, _ = planner._followed_point(pos, rel, np.abs(rel))
        return planner, q

    planner, q = nearest([-0.452j, b_m * 1j])
    assert q == pytest.approx(-0.452j if kept else b_m * 1j, abs=1e-12)
    assert planner._side == pytest.approx(-1j if kept else 1j, abs=1e-12)
    planner, q = nearest([-0.452j, 0.40 + 0j])
    assert q == pytest.approx(0.40, abs=1e-12)  # 90 deg round: the nearest, as always
    b = 0.44 * np.exp(1j * math.radians(10.0))  # 100 deg round from A's -90: not across either
    planner, q = nearest([-0.452j, b])
    assert q == pytest.approx(b, abs=1e-12)
    planner._seed_followed(0)
    assert planner._side == 0


# -- gaps under the link; loops away from the hit point; held still in GO ------------
@pytest.mark.parametrize("theta_deg", [0.0, 37.0])
@pytest.mark.parametrize("half_gap_m, shut", [(0.44, True), (0.465, False)])
def test_a_gap_under_the_link_ends_the_free_run_where_the_line_crosses_it(theta_deg, half_gap_m, shut):
    """Two points either side of the line, beside the minimum standoff's corridor (their
    own standoff discs leave the line free). 0.88 m apart (under the link, 0.90 m) the
    follower treats the gap as shut, so the free run ends the standoff before the line
    crosses their segment: at x = 1.5 + 0.1 * 0.5 = 1.55 by the similar triangles of a
    segment from (1.5, +g) to (1.6, -g), minus rho_min; its seed is the nearer point.
    0.93 m apart (over the link) nothing ends it. In a frame turned by theta."""
    s = PlannerSettings()
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    planner._go_tight(True)
    rho = planner._rho
    assert rho == pytest.approx(s.min_standoff_m) and half_gap_m ** 2 >= planner._corridor2
    u = complex(math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg)))
    pts = np.array([complex(1.5, half_gap_m), complex(1.6, -half_gap_m)]) * u
    assert (abs(pts[0] - pts[1]) < planner._link_m) == shut
    run = planner._free_run(pts, u)
    if shut:
        assert run == pytest.approx(1.55 - rho, abs=1e-12)
        assert planner._block_i == 0
    else:
        assert run == math.inf


def _lap_along(planner, points):
    """Feed the lap test a path (complex points) as the follower would: the lap's path
    length accumulates; returns the lap length at the first loop, else None."""
    prev = points[0]
    for k in range(1, len(points)):
        p = points[k]
        planner._lap_m += abs(p - prev)
        heading = p - prev
        prev = p
        if planner._looped(p, heading):
            return planner._lap_m
    return None


@pytest.mark.parametrize("radius_m", [1.0, 0.3])
def test_a_loop_away_from_the_hit_point_is_seen_after_the_shortest_lap(radius_m):
    """Round a circle 5 m from the hit point, 2 mm steps. A crumb every 0.25 m; a pass
    within the return radius (0.25 m) of a crumb laid at least 0.9 * 2 pi rho_min
    (2.43 m) of path before, moving the same way, is a loop. Radius 1 m: seen on
    the second pass at the first crumb due past its start, within one crumb spacing
    before 2 pi. Radius 0.3 m (1.88 m round, under the shortest lap): not on the
    second pass, on the third (by 2 * 1.88 m)."""
    s = PlannerSettings()
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    planner._hit_c, planner._lap_m = 0j, 0.0
    planner._reset_crumbs()
    t = np.arange(0.0, 4 * 2 * math.pi * max(radius_m, 0.5), 0.002 / radius_m)
    circle = 5.0 + radius_m * np.exp(1j * t)
    lap = _lap_along(planner, circle)
    perimeter = 2 * math.pi * radius_m
    shortest = 0.9 * 2 * math.pi * s.min_standoff_m
    passes = math.ceil(shortest / perimeter)  # revisits before the first crumb is old enough
    assert lap is not None
    assert passes * perimeter - 2 * s.return_radius_m - 0.25 <= lap <= passes * perimeter + 0.25 + 0.01


def test_a_path_back_the_other_way_or_past_the_hit_point_is_no_loop():
    """Out along a line and back along it (a U-turn: the way back moves the other way)
    is no loop; nor are passes round the hit point within 2 return radii of it (no
    crumbs are laid there: passing there is a lap, the lap test's to judge)."""
    s = PlannerSettings()
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    planner._hit_c, planner._lap_m = 0j, 0.0
    planner._reset_crumbs()
    out = np.linspace(0.0, 4.0, 2001) + 0.0j
    assert _lap_along(planner, np.concatenate([out, out[::-1]])) is None
    planner._lap_m = 0.0
    planner._reset_crumbs()
    r = 2 * s.return_radius_m - 0.01  # a circle within 2 return radii of the hit point
    t = np.arange(0.0, 3 * 2 * math.pi, 0.01)
    assert _lap_along(planner, r * np.exp(1j * t)) is None
    planner._lap_m = 0.0
    planner._reset_crumbs()
    assert _lap_along(planner, (r + 0.02) * np.exp(1j * t)) is not None  # just outside: crumbs


@pytest.mark.parametrize("side_m, creep_m, held", [(0.6, 0.0, True), (0.6, 0.04, True), (0.6, 0.1, False),
                                                   (None, 0.0, False)])
def test_held_still_in_go_beside_an_obstacle_is_a_hit(side_m, creep_m, held):
    """The vehicle moves ``creep_m`` in 3.1 s (the watchdog's 3 s) while its reference
    runs on: with a point beside the way (outside the corridor, within look-ahead +
    standoff) and under HELD_MOVE_M (5 cm) moved, that is a hit on that point, an episode
    of following at the minimum standoff (held still is a stall for the follower too);
    creeping 10 cm is slow progress, no hit; in free space nothing happens (the planner
    has nothing to follow there)."""
    s = PlannerSettings()
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    for k in range(156):  # 3.1 s at 0.02 s
        pos = np.array([creep_m * k / 150, 0.0])
        scan = _scan([(0.3, side_m)], origin=pos) if side_m is not None else _empty_scan()
        if side_m is not None:
            assert 0.3 ** 2 + side_m ** 2 <= planner._reach_m ** 2 and side_m ** 2 >= planner._corridor2
        step = planner.step(0.02 * k, pos, scan)
    kinds = [e.kind for e in planner.events]
    assert (kinds[:1] == ["hit"]) == held and (step.mode is Mode.FOLLOW_BOUNDARY) == held
    if held:  # held still: the lap starts at the minimum standoff too (the same step's stall)
        assert kinds == ["hit", "stall"] and planner._tight_lap
        assert [e.time_s for e in planner.events] == pytest.approx([3.0, 3.0], abs=0.021)


def test_a_lap_closes_at_its_closest_approach_to_the_hit_point():
    """Back towards the hit point H along a straight line through it, moving the way the
    vehicle moved after the hit, after a lap's worth of path: the lap does not close
    while each step comes nearer H (the door beside H not yet seen whole), and closes at
    the first step no nearer than the one before: the step past H, where the distance
    grows again, 1 cm beyond H here."""
    planner = Bug2Planner((0.3, -0.2), (8.0, -0.2), PlannerSettings())
    planner._hit_c, planner._departed, planner._lap_m = 1.0 + 1.0j, True, 10.0
    planner._hit_heading = 1.0 + 0.0j
    xs = np.arange(-0.2, 0.2001, 0.01)  # from 0.2 m before H to 0.2 m past it, 1 cm steps
    closed = [x for x in xs if planner._returned(complex(1.0 + x, 1.0), 1.0 + 0.0j)]
    assert closed[0] == pytest.approx(0.01, abs=1e-9)
    planner._return_d = math.inf
    planner._hit_heading = -1.0 + 0.0j  # the other way: never
    assert not any(planner._returned(complex(1.0 + x, 1.0), 1.0 + 0.0j) for x in xs)


def test_a_lap_needs_a_departure_beyond_the_shortest_laps_diameter():
    """The lap test starts counting once the vehicle has been farther from its hit point
    than 2 return radii (0.5 m) and than the diameter of the shortest lap (round a point
    at the minimum standoff, 0.9 * 2 * 0.43 = 0.774 m): a closed path round an obstacle
    gets that far from each of its points. Out to exactly 0.774 m (a dither in a pocket
    beside the hit point) it has not departed, so coming back within the return radius
    closes nothing; from 1 mm farther, the second step back at the same distance (the
    closest approach) closes the lap. With a return radius of 0.45 m, 2 of them (0.9 m)
    rule."""
    for radius_m, out_m, closes in ((0.25, 0.774, False), (0.25, 0.775, True), (0.45, 0.899, False),
                                    (0.45, 0.901, True)):
        planner = Bug2Planner((0.3, -0.2), (8.0, -0.2), PlannerSettings(return_radius_m=radius_m))
        assert MIN_LAP_FRACTION * 2.0 * planner.settings.min_standoff_m == pytest.approx(0.774, abs=1e-12)
        planner._hit_c, planner._departed, planner._lap_m = 0j, False, 10.0
        planner._hit_heading, planner._return_d = 1.0 + 0.0j, math.inf
        steps = [complex(out_m, 0.0), complex(0.1, 0.0), complex(0.1, 0.0)]
        assert [planner._returned(p, 1.0 + 0.0j) for p in steps] == [False, False, closes]


def test_a_crumb_as_old_as_the_shortest_lap_makes_a_loop_and_a_new_lap_has_none():
    """A crumb laid at lap distance 0, 1 m from the hit point; the follower back on it,
    moving the same way, after exactly the shortest lap (0.9 * 2 pi rho_min of path): a
    loop (old enough counts from equality). After a new lap begins (a reset), the
    previous lap's crumbs are gone: the same pass is no loop."""
    s = PlannerSettings()
    shortest = MIN_LAP_FRACTION * 2.0 * math.pi * s.min_standoff_m
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    planner._hit_c = 0j
    for reset_between in (False, True):
        planner._reset_crumbs()
        planner._lap_m = 0.0
        assert not planner._looped(1.0 + 0.0j, 1.0 + 0.0j)  # lays the crumb
        if reset_between:
            planner._reset_crumbs()
        planner._lap_m = shortest
        assert planner._looped(1.0 + 0.0j, 1.0 + 0.0j) == (not reset_between)


def test_a_point_within_half_a_link_of_a_bridge_point_links_without_its_ends():
    """Only a bridge point in the memory (its ends forgotten, not yet written again): a
    new point 0.40 m from it, within half a link (0.45 m), joins the boundary; one 0.50 m
    from it does not (each distance counts half a link more: 0.85 and 0.95 m)."""
    for dist_m, joins in ((0.40, True), (0.50, False)):
        planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), PlannerSettings())
        slot = planner._write(np.array([2.0 + 2.0j]))
        planner._followed[slot] = planner._virtual[slot] = True
        planner._seed_followed(int(slot[0]))
        planner._new_slots = planner._write(np.array([complex(2.0 + dist_m, 2.0)]))
        planner._here = complex(2.0, 1.0)
        planner._grow_followed()
        assert bool(planner._followed[planner._new_slots][0]) == joins


@pytest.mark.parametrize("when", ["at the link", "when it is written again"])
def test_a_bridge_over_a_gap_that_reads_narrower_is_not_kept(when):
    """Walls at x <= 0 and x >= 0.86 m: the 0.86 m link between their ends gets a bridge
    (the tests above). Two seen points, one each side of the link's bisector, 0.66 m
    apart within 0.48 m (half the link + NARROWER_NEAR_M) of its midpoint, show the gap
    narrower than a disc at the relaxed standoff slips through (0.795 m): no bridge is
    made, or a kept one is dropped the next time it would be written again (it narrowed
    a passage beside the gap: a bridge point of a concave junction). Without them the
    bridge is made and kept (the control)."""
    from quadbug_mj.planning.follow import NARROWER_NEAR_M
    p, q = 0.10 + 0.30j, 0.76 + 0.30j
    mid = 0.43 + 0j
    assert abs(p - q) < 0.795 and max(abs(p - mid), abs(q - mid)) < 0.43 + NARROWER_NEAR_M
    assert min(abs(p - mid), abs(q - mid)) > 0.3  # beyond BRIDGE_NEAR_M: that rule alone keeps it
    wall_a = [complex(-1.0 + 0.05 * k, 0.0) for k in range(21)]
    wall_b = [complex(0.86 + 0.2 * k, 0.0) for k in range(6)]
    for seen in (False, True):
        planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), PlannerSettings())
        extra = [p, q] if (seen and when == "at the link") else []
        slots = planner._write(np.array(wall_a + wall_b + extra))
        planner._seed_followed(int(slots[0]))
        if when == "at the link":
            assert planner._bridged == (not seen) and planner._bridge_pts.shape[0] == (0 if seen else 1)
            continue
        assert planner._bridge_pts.shape[0] == 1
        planner._write(np.full(160, complex(40.0, 40.0)))  # the memory forgets it all
        if seen:
            planner._write(np.array([p, q]))
        planner._new_slots = planner._ring[:0]
        planner._here = mid + 1.0j
        planner._grow_followed()
        restored = np.abs(planner._mem - mid).min() < 1e-12
        assert restored == (not seen) and planner._bridge_pts.shape[0] == (0 if seen else 1)


def test_held_still_at_the_minimum_standoff_the_follower_keeps_then_flips_its_side():
    """Held still beside one point (the held-still hit of the test above, whose lap is
    at the minimum standoff from its first stall at 3 s): the stall at 6 s keeps the side
    the follower follows (the unit vector to the point, unchanged), the stall at 9 s takes
    the other side (that vector negated), each time with the event "stall"."""
    s = PlannerSettings()
    planner = Bug2Planner((0.0, 0.0), (6.0, 0.0), s)
    pos = np.array([0.0, 0.0])
    sides = {}
    for k in range(456):  # 9.1 s at 0.02 s
        n_events = len(planner.events)
        planner.step(0.02 * k, pos, _scan([(0.3, 0.6)], origin=pos))
        if len(planner.events) > n_events and planner.events[-1].kind == "stall":
            sides[round(planner.events[-1].time_s)] = planner._side
    assert [e.kind for e in planner.events] == ["hit", "stall", "stall", "stall"]
    to_point = complex(0.3, 0.6) / abs(complex(0.3, 0.6))
    assert sides[6] == pytest.approx(to_point, abs=1e-9) and planner._keep_side
    assert sides[9] == pytest.approx(-to_point, abs=1e-9)


def test_as_complex_reads_an_array_whose_last_axis_is_not_contiguous():
    """A Fortran-ordered (n, 2) array (its x and y columns apart in memory) cannot be
    viewed as complex in place: it is copied, and the points are the same."""
    from quadbug_mj.planning.memory import as_complex
    xy = np.asfortranarray(np.array([[1.0, 2.0], [3.5, -4.0], [0.25, 7.0]]))
    assert not xy.flags.c_contiguous
    np.testing.assert_array_equal(as_complex(xy), xy[:, 0] + 1j * xy[:, 1])
