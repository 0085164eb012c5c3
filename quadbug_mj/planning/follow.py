"""Boundary following: the fan of arcs, its look-up table, the keep-clear pass, passages.

A mixin of :class:`~quadbug_mj.planning.base.BugPlannerBase` (sections "Boundary
following", "Fan look-up table", "Keep-clear pass" and "Adaptive standoff" of its
module doc). It reads the geometry in force (``_rho``, ``_fan``, ``_table``,
``_follow_r``, ...) that the base puts in place. ``numpy`` only.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from quadbug_mj.planning.memory import FAR_M

__all__ = ["BoundaryFollowing", "fan_table", "FAN_CURVATURE_TIMES_STANDOFF", "CELL_M", "FOLLOW_EXTRA_M",
           "LINK_MARGIN_M"]
# Curvatures of the boundary-following fan, times the standoff; most inward
# first (see the module docstring, step 4).
FAN_CURVATURE_TIMES_STANDOFF = (1.0, 0.6, 0.3, 0.1, 0.0, -0.3, -0.7, -1.2, -2.0, -3.0, -4.5)
# Cell of the fan's clearance look-up table; the followed offset curve lies
# FOLLOW_EXTRA_M beyond the standoff so that the table, conservative by half a
# cell diagonal twice (point to cell centre, cell centre to arc), can prove the
# standoff for an arc running along a straight wall: 2 * 0.0071 < 0.02.
CELL_M = 0.01
FOLLOW_EXTRA_M = 0.02


_KEEP_CLEAR_PASSES = 3
# Passage detection (BugPlannerBase._passage_across): openings up to 2 (R + c)
# plus this count (the standoff's follower needs its 2 cm offset and a table
# cell each side, and tracks with some lag); the wall must go on 0.12 m beyond
# the opening's edge, seen within 5 cm of that point (memory points lie every
# few cm along a followed wall; a corner's other leg lies >= 7.6 cm off it).
_PASSAGE_MARGIN_M = 0.1
_PASSAGE_PROBE_M = 0.12


_PASSAGE_NEAR_M = 0.05


@functools.lru_cache(maxsize=16)
def fan_table(arcs_key: tuple, half_width_m: float, cell_m: float, standoff_m: float,
               relaxed_m: float) -> np.ndarray:
    """Bit-mask look-up table of the fan (module docstring, "Fan look-up table").

    Returns an (n*n,) int64 array over the cells centred at
    ``(-W + ix*cell, -W + iy*cell)`` of the arc frame, index ``iy*n + ix``. Bit
    ``j`` is set when some point of the cell may lie closer than ``standoff_m``
    to the polyline through the reference points of arc ``j`` (distance from
    the cell centre minus half the cell diagonal); bit ``16 + j`` the same for
    ``relaxed_m``. The outermost ring of cells is all clear: points clipped onto
    it lie farther than ``W - look-ahead`` (> standoff) from every arc point.
    """
    arcs = np.asarray(arcs_key, dtype=complex)  # (K, N)
    n = int(round(2 * half_width_m / cell_m)) + 1
    axis = -half_width_m + cell_m * np.arange(n)
    cells = (axis[None, :] + 1j * axis[:, None]).ravel()  # row = iy
    bits = np.zeros(n * n, dtype=np.int64)
    for j in range(arcs.shape[0]):  # bounded: K candidates
        a = arcs[j, :-1]
        e = arcs[j, 1:] - a
        ee = np.maximum((e * e.conj()).real, 1e-30)
        dist = np.abs(cells - arcs[j, -1])
        ca = cells[:, None] - a[None, :]
        t = np.clip((ca * e.conj()[None, :]).real / ee[None, :], 0.0, 1.0)
        dist = np.minimum(dist, np.abs(ca - t * e[None, :]).min(axis=1))
        low = dist - cell_m * math.sqrt(0.5)
        bits |= (low < standoff_m).astype(np.int64) << j
        bits |= (low < relaxed_m).astype(np.int64) << (16 + j)
    grid = bits.reshape(n, n)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 0
    bits.setflags(write=False)
    return bits


#: Obstacles closer together than 2 x (the least standoff) + this are one boundary for
#: the follower (BoundaryFollowing): it follows its curve FOLLOW_EXTRA_M outside the
#: standoff, so orbiting one obstacle with another 2 (R + c_min) + 2 cm away would leave
#: the other within the standoff; 4 cm are those 2 cm each side. The truth calls the
#: passages in this band marginal (quadbug_mj.maps.generators.truth.MARGINAL_BAND_M).
LINK_MARGIN_M = 0.04
#: A link at least 2 (rho_min - c_min / 4 - TRACK_CUT_M) long (0.795 m by default) gets a
#: bridge point (BoundaryFollowing._bridge): the fan proves its arcs clear at the relaxed
#: standoff rho - c / 4 where the standoff's are not, and the tracker cuts a curve by up
#: to 2 cm, so the vehicle can slip between two points that far apart (a 0.85 m link
#: between infrared-cone points, whose surfaces were 0.904 m apart, was slipped through
#: round one pole and the lap closed on it: a false "unreachable").
TRACK_CUT_M = 0.02
#: A bridge point (BoundaryFollowing._bridge) is not written where a remembered point
#: already lies this near the midpoint of the link: a link shorter than 2 (R + c_min)
#: + 4 cm leaves a disc of the bridged radius (rho_min - c_min / 4 - TRACK_CUT_M =
#: 0.3975 m) crossing it at most 5 cm either side of the midpoint, within 0.35 m of that
#: point, so the gap is shut already (and
#: the links along one wall, or across a corner or a curve, have such a point near their
#: midpoint: only a link across free space is bridged). At most _MAX_BRIDGES a step.
BRIDGE_NEAR_M = 0.3
_MAX_BRIDGES = 8
#: A link that would need a bridge is not made while the vehicle is between its two
#: points, its centre within this of their segment (BoundaryFollowing._across): the
#: vehicle is in that gap already, so the disc fits there as measured, and a bridge
#: written onto it would shut the gap behind it, the follower passing on round one side
#: alone, never back at its hit point (a 0.95 m street whose noisy points came 0.896 m
#: apart with the vehicle 3 cm off their segment: a false "unreachable", ``city`` seeds
#: 8018 and 8233 in a 4 m/s wind with 1 cm infrared noise). Points across a gap are seen
#: one side at a time (a 0.4 m sensor does not reach both sides of a 0.8 m gap at
#: once), so the far side of a gap the vehicle approaches is read well before it is
#: within this of the segment (the regression maps of the verdict tests).
ACROSS_M = 0.3
#: Bridges (midpoint and ends) are kept for their episode (BoundaryFollowing._restore_bridges):
#: at most _MAX_EPISODE_BRIDGES, written again when lost within this distance of the vehicle
#: (look-ahead 0.4 m + the standoff 0.58 m + a link 0.9 m by default: no reference point,
#: link or keep-clear push of this step reaches a point farther away).
BRIDGE_KEEP_M = 2.0
_MAX_EPISODE_BRIDGES = 85
_BRIDGE_MID = np.array((True, False, False))  # which of a bridge row's points is virtual
#: A bridge is not needed (BoundaryFollowing._gap_narrower) when two seen points within
#: half the link + this of its midpoint, one each side, are closer than the bridge
#: length: the cone's samples lie every few cm along a surface, 5 cm takes in the nearest
#: ones beside the link's ends.
NARROWER_NEAR_M = 0.05
#: A kept far side of an opening (BoundaryFollowing._passage_across) is on the followed
#: boundary when a followed point joins this near it: the memory samples a wall end
#: every few cm from each side, a beam's spacing is 11 cm at the standoff; at most
#: _MAX_OPENINGS are kept a lap.
OPENING_NEAR_M = 0.1
_MAX_OPENINGS = 32
#: A return to the hit point counts as a lap only after a path of at least this share
#: of the shortest lap (round a point obstacle at the minimum standoff, 2.7 m): the
#: tracker cuts that circle's chords by a few per cent; a vehicle that dithers near its
#: hit point has not been round anything.
MIN_LAP_FRACTION = 0.9
#: The loop test (BoundaryFollowing._looped): a crumb of the lap's path every this much
#: of it (the return radius: a pass within it of a crumb is a pass within twice of the
#: path), at most _MAX_CRUMBS a lap (1 km of path; later crumbs are not laid).
CRUMB_M = 0.25
_MAX_CRUMBS = 4096
#: After a loop (the follower back on its own path, event "loop") the follower keeps the
#: side it follows (BoundaryFollowing._followed_point): a nearest followed point more
#: than 120 deg round from the last step's (SIDE_FLIP_COS: across the vehicle, in a
#: channel between two parts of one boundary) is taken only when it is nearer than the
#: kept side's nearest point by SIDE_HYST_M. In a channel a little wider than the link
#: the two sides lie within millimetres of each other from its middle, and a follower
#: that took the nearer each step turned back at each end of a channel round a pocket
#: of three poles for ever (0.452 against 0.453 m, a timeout: ``forest`` seeds 7225 and
#: 15200); 5 cm are the follow curve's 2 cm and the tracker's 2-3 cm. Before a loop the
#: nearest is taken: turning back at the mouth of a notch whose far end is bridged is
#: the merged boundary's way.
SIDE_FLIP_COS = -0.5
SIDE_HYST_M = 0.05
#: Hysteresis of the crowded follower (BoundaryFollowing._crowding): it goes to the
#: minimum standoff when another obstacle's point comes within the standoff (+ the
#: follow curve's 2 cm) of the vehicle, and back when that point is farther than the
#: standoff + this: more than the 0.15 m the vehicle moves away from it by hugging the
#: followed wall at the minimum standoff, so the two do not alternate.
CROWD_RELEASE_M = 0.2


class BoundaryFollowing:
    """Mixin: the boundary-following reference and the lap and passage tests (module doc).

    The followed boundary. At a hit the point that blocked the free run is the seed;
    the followed boundary is every remembered point linked to it by a chain of points
    closer together than ``link_m`` = 2 (R + c_min) + :data:`LINK_MARGIN_M` (twice the
    least standoff the planner flies; 2 (R + c) + the margin with the paper's fixed
    standoff): a disc of that standoff cannot follow between two such points, so they
    are one grown obstacle. Points of
    another obstacle across a passage the vehicle fits through are never linked, so
    they are never followed in its place; they are kept clear of, and while one lies
    within the standoff of the vehicle the follower flies the minimum standoff at the
    tight speed (it is *crowded*). Slots the memory writes again forget their flag; the
    last followed point is kept as an anchor that new points link to, so a boundary
    that left the memory for a moment is taken up again where it was.
    """

    def _init_followed(self, link_m: float, bridge_m: float) -> None:
        self._link_m = link_m
        self._bridge_m = bridge_m
        # the shortest lap there is (round a point at the minimum standoff), less the
        # tracker's cut: its length and its diameter (_looped, _returned)
        self._shortest_lap_m = MIN_LAP_FRACTION * 2.0 * math.pi * self.settings.min_standoff_m
        self._shortest_across_m = MIN_LAP_FRACTION * 2.0 * self.settings.min_standoff_m
        self._anchor: complex | None = None
        # the anchor is a bridge point (_link_distance); read only once _anchor is set, which sets it
        self._anchor_virtual = False  # pragma: no mutate (equivalent: see above)
        self._side = 0j  # unit vector to the followed point of the last step (_followed_point)
        self._here = complex(math.inf, math.inf)  # the vehicle's position this step (_across)
        self._crowded = False
        self._bridged = False  # this step wrote bridge points into the memory
        # this episode's bridges, a row each: its midpoint and the link's two ends, and the
        # memory slots they were written to (-1: not in the memory); _restore_bridges
        # writes one again when its slot is overwritten
        self._bridge_pts = np.zeros((0, 3), complex)
        self._bridge_slots = np.zeros((0, 3), np.int64)
        self._joined: list[np.ndarray] = []  # slots that joined the followed boundary this step
        self._openings = np.zeros(0, complex)  # far sides of openings not yet known to be followed
        self._seed_pts = np.zeros(0, complex)  # the hit obstacle's points at the hit (_seed_followed)
        self._crumbs = np.zeros(_MAX_CRUMBS, complex)  # the lap's path, every CRUMB_M (_looped)
        self._crumb_heads = np.zeros(_MAX_CRUMBS, complex)
        self._crumb_laps = np.zeros(_MAX_CRUMBS)
        self._crumb_count = 0
        self._crumb_due_m = 0.0
        self._return_d = math.inf  # the last step's distance to the hit point (_returned)

    def _seed_followed(self, i: int) -> None:
        """At a hit: the followed boundary is the one of remembered point ``i``."""
        self._openings = self._openings[:0]
        self._bridge_pts, self._bridge_slots = self._bridge_pts[:0], self._bridge_slots[:0]
        self._followed[:] = False
        self._followed[i] = True
        self._anchor = complex(self._mem[i])
        self._anchor_virtual = bool(self._virtual[i])
        self._side = 0j  # no side followed yet this episode (_followed_point)
        self._crowded = False
        self._flood(np.array([i]))
        # the hit obstacle as flooded at the hit: an opening's far side on it is on the
        # followed boundary though the memory has forgotten it since (_passage_across)
        self._seed_pts = self._mem[self._followed & ~self._virtual].copy()

    def _restore_bridges(self) -> None:
        """Write this episode's bridges again (midpoint and ends, followed) whose memory
        slots were overwritten, within BRIDGE_KEEP_M of the vehicle (``_here``). The memory holds a
        few scans (160 points by default, 5-8 scans beside a wall), and a gap once shut
        must stay shut: the link that made the bridge is not made again when both sides
        are followed already (a pole 0.89 m from a large obstacle, bridged at the hit,
        was orbited alone once the bridge had left the memory, and its lap closed: a
        false "unreachable", ``forest`` seed 19094). Points seen near the midpoint are
        seen again as the vehicle comes back; a bridge point never is. The ends are kept
        with it: what links to the shut gap links to them (a pole 0.59 m from the far
        end, 0.68 m from the midpoint, is on the boundary; the far obstacle had left the
        memory, ``forest`` seed 17167)."""
        slots = self._bridge_slots
        if slots.size == 0:
            return
        pts = self._bridge_pts
        lost = (slots < 0) | (self._mem[slots] != pts) | (self._virtual[slots] != _BRIDGE_MID)
        due = lost.any(axis=1) & (np.abs(pts[:, 0] - self._here) < BRIDGE_KEEP_M)
        if not due.any():
            return
        rows = np.flatnonzero(due)
        narrow = np.array([self._gap_narrower(pts[k]) for k in rows])  # bounded: the episode's bridges
        if narrow.any():  # not needed: the gap reads narrower than a disc slips through
            keep = np.ones(pts.shape[0], bool)
            keep[rows[narrow]] = False
            self._bridge_pts, self._bridge_slots = pts, slots = pts[keep], slots[keep]
            lost, due = lost[keep], due[keep]
        lost = lost & due[:, None]
        if not lost.any():
            return
        new = self._write(pts[lost])
        self._followed[new] = True
        self._virtual[new] = np.broadcast_to(_BRIDGE_MID, lost.shape)[lost]
        self._bridge_slots[lost] = new
        self._bridged = True

    def _gap_narrower(self, row: np.ndarray) -> bool:
        """Whether the gap a bridge (midpoint, ends a and b) spans reads narrower than
        ``bridge_m`` in the memory: two seen points within ``|a - b| / 2 + 5 cm`` of the
        midpoint, on either side of the link's perpendicular bisector (one on each
        obstacle), closer together than that. A link between two far samples of a
        concave junction (0.86 m apart where the surfaces are 0.78 m apart) bridged the
        junction's mouth: the bridge point, 0.38 m off the surfaces, narrowed a 0.92 m
        passage beside it to 0.85 m, less than the vehicle needs (``forest`` seed
        21140)."""
        m, a, b = row
        radius = 0.5 * abs(a - b) + NARROWER_NEAR_M
        seen = self._mem[(self._mem.real < 0.5 * FAR_M) & ~self._virtual]
        near = seen[np.abs(seen - m) < radius]  # pragma: no mutate (a boundary: at radius to the bit)
        if near.size < 2:
            return False
        side = ((near - m) * (b - a).conjugate()).real > 0.0
        if side.all() or not side.any():
            return False
        return bool(np.abs(near[side][:, None] - near[~side][None, :]).min() < self._bridge_m)

    def _grow_followed(self) -> None:
        """This scan's new points that link to the followed boundary (or its anchor)
        join it, with every point they bridge to; lost bridge points are written again
        (:meth:`_restore_bridges`)."""
        self._restore_bridges()
        new = self._new_slots
        if new.size == 0:
            return
        f = self._followed
        seed_slots = np.flatnonzero(f)
        anchor = self._anchor
        if seed_slots.size == 0 and anchor is None:
            return
        pts = self._mem[new]
        seeds = self._mem[seed_slots]
        virtual = self._virtual[seed_slots]
        if seed_slots.size:
            d = self._link_distance(pts, seeds, virtual)
            j = d.argmin(axis=1)
            dmin = d[np.arange(new.size), j]
        if anchor is not None:  # not in the memory (slot -1), or again in it: a seed after the others
            d_anchor = np.abs(pts - anchor) + (0.5 * self._link_m if self._anchor_virtual else 0.0)
            m = seed_slots.size
            at = d_anchor < dmin if m else None  # the first minimum: the anchor only when nearer
            if not m or at.any():
                j = np.where(at, m, j) if m else np.zeros(new.size, np.int64)
                dmin = np.where(at, d_anchor, dmin) if m else d_anchor
                seeds = np.append(seeds, anchor)
                seed_slots = np.append(seed_slots, -1)
                virtual = np.append(virtual, self._anchor_virtual)
        near = dmin < self._link_m
        wide = near & (dmin >= self._bridge_m)
        if wide.any():
            wide &= ~virtual[j]
        if wide.any():  # no link across the vehicle (ACROSS_M)
            w = np.flatnonzero(wide)
            across = self._across(self._mem[new[w]], seeds[j[w]])
            near[w[across]] = wide[w[across]] = False
        joined = new[near]
        if joined.size:
            f[joined] = True
            self._joined.append(joined)
            bridges = [(self._mem[new[wide]], seeds[j[wide]], new[wide], seed_slots[j[wide]])] if wide.any() else []
            self._flood(joined, bridges)

    def _link_distance(self, pts: np.ndarray, sources: np.ndarray, virtual: np.ndarray) -> np.ndarray:
        """(k, m) distances from ``pts`` to link ``sources`` as the link test reads them:
        a bridge point (``virtual``) stands for the shut gap between its two ends, each
        at most half a link from it, so a point links to it only within half a link (as
        near as the ends; its distance counts half a link more). A point within a link
        of a bridge point but farther than a link from both ends is across a passage a
        disc of the least standoff fits (between it and either end): another obstacle,
        never followed in its place (a pole 0.92 m from a chain of poles, 0.898 m from a
        bridge point between two of them, was orbited for ever, ``forest`` seed 19119)."""
        d = np.abs(pts[:, None] - sources[None, :])
        if virtual.any():
            d += virtual * (0.5 * self._link_m)
        return d

    def _flood(self, frontier: np.ndarray, bridges: list | None = None) -> None:
        """Flag every remembered point chained to ``frontier`` by links < link_m (half
        that from a bridge point, :meth:`_link_distance`); a link at least ``bridge_m``
        long between seen points (a gap a disc of the least standoff could pass) gets its
        midpoint written as a followed point (:meth:`_bridge`)."""
        f = self._followed
        bridges = [] if bridges is None else bridges
        valid = self._mem.real < 0.5 * FAR_M
        for _ in range(f.size):  # bounded: each pass flags at least one point or stops
            todo = np.flatnonzero(~f & valid)
            if todo.size == 0 or frontier.size == 0:
                break
            virtual = self._virtual[frontier]
            d = self._link_distance(self._mem[todo], self._mem[frontier], virtual)
            j = d.argmin(axis=1)
            dmin = d[np.arange(todo.size), j]
            linked = dmin < self._link_m
            wide = linked & (dmin >= self._bridge_m) & ~virtual[j]
            if wide.any():  # no link across the vehicle (ACROSS_M)
                w = np.flatnonzero(wide)
                across = self._across(self._mem[todo[w]], self._mem[frontier[j[w]]])
                linked[w[across]] = wide[w[across]] = False
            if wide.any():
                a, b = todo[wide], frontier[j[wide]]
                bridges.append((self._mem[a], self._mem[b], a, b))
            frontier = todo[linked]
            f[frontier] = True
            self._joined.append(frontier)
        if bridges:
            self._bridge(*(np.concatenate(part) for part in zip(*bridges)))

    def _across(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether the vehicle (``self._here``) lies within ACROSS_M of each segment a-b."""
        if not math.isfinite(self._here.real):  # no step yet (the memory filled by hand)
            return np.zeros(a.size, bool)
        ab = b - a
        t = np.clip(((self._here - a) * ab.conjugate()).real / np.maximum(np.abs(ab) ** 2, 1e-18), 0.0, 1.0)
        return np.abs(a + t * ab - self._here) < ACROSS_M

    def _bridge(self, a: np.ndarray, b: np.ndarray, a_slots: np.ndarray, b_slots: np.ndarray) -> None:
        """Close the gaps the links ``a``-``b`` span (their memory slots, -1 where not in
        it): write each midpoint as a followed point unless a remembered point already
        lies within BRIDGE_NEAR_M of it; the bridge, midpoint and ends, is kept for the
        episode (:meth:`_restore_bridges`). Two points closer
        than the link are one boundary; a gap between them that the follower fits at
        its relaxed standoff less the tracker's cut (``bridge_m``, TRACK_CUT_M) would let
        it slip through and orbit one side alone, never back at its hit point. A disc of the
        least standoff crossing the segment between the two points crosses it within
        2 cm of the midpoint (the link is at most 4 cm longer than the disc), so within
        0.02 m of the bridge point (or 0.32 m of the point that made one unneeded): the
        gap is shut."""
        keep: list[int] = []
        mids = 0.5 * (a + b)
        # (a seen point within BRIDGE_NEAR_M of a midpoint is within 0.74 m of the far end too,
        # so _gap_narrower refuses that bridge as well; only a bridge point of an earlier
        # episode there tells the two apart, which no test builds: the mutant that empties
        # `valid` survives for that reason)
        valid = self._mem[self._mem.real < 0.5 * FAR_M]  # pragma: no mutate (equivalent: see above)
        room = _MAX_EPISODE_BRIDGES - self._bridge_pts.shape[0]
        for k in range(min(mids.size, _MAX_BRIDGES, room)):  # bounded: a few links a step span a gap
            m = mids[k]
            if ((valid.size == 0 or np.abs(valid - m).min() >= BRIDGE_NEAR_M)
                    and all(abs(m - mids[i]) >= BRIDGE_NEAR_M for i in keep)
                    and not self._gap_narrower(np.array((m, a[k], b[k])))):
                keep.append(k)
        if keep:
            pts = mids[keep]
            slots = self._write(pts)
            self._followed[slots] = True
            self._virtual[slots] = True
            self._bridged = True
            self._bridge_pts = np.concatenate((self._bridge_pts, np.stack((pts, a[keep], b[keep]), axis=1)))
            self._bridge_slots = np.concatenate(
                (self._bridge_slots, np.stack((slots, a_slots[keep], b_slots[keep]), axis=1)))

    def _followed_point(self, pos: complex, rel: np.ndarray, dist: np.ndarray) -> tuple[complex, float, float]:
        """(q relative to the vehicle, |q|, distance to the nearest point of any other
        obstacle): q is the nearest point of the followed boundary, else its anchor."""
        f = self._followed
        if f.any():
            d_f = np.where(f, dist, math.inf)
            i = int(d_f.argmin())
            side = self._side
            if self._keep_side and side != 0 and (rel[i] * side.conjugate()).real < SIDE_FLIP_COS * dist[i]:
                # after a loop, the nearest point across the vehicle from the side it
                # followed (a channel between two parts of the boundary): that side is kept
                # while its nearest point is within SIDE_HYST_M of the other's
                kept = np.where((rel * side.conjugate()).real > 0.0, d_f, math.inf)
                j = int(kept.argmin())
                if kept[j] < dist[i] + SIDE_HYST_M:
                    i = j
            if dist[i] > 0.0:
                self._side = complex(rel[i]) / float(dist[i])
            self._anchor = complex(self._mem[i])
            self._anchor_virtual = bool(self._virtual[i])
            q_rel, d_q = complex(rel[i]), float(dist[i])
        else:  # the boundary left the memory: the last point known of it
            q_rel = (self._anchor if self._anchor is not None else pos) - pos
            d_q = abs(q_rel)
        others = dist[~f]
        d_other = float(others.min()) if others.size else math.inf
        return q_rel, d_q, d_other

    def _crowding(self, d_other: float) -> bool:
        """Whether another obstacle is too near to follow at the standoff (class doc)."""
        rho = self._nominal["_rho"]
        if d_other < rho + FOLLOW_EXTRA_M:
            self._crowded = True
        elif d_other > rho + CROWD_RELEASE_M:
            self._crowded = False
        return self._crowded

    def _boundary_reference(self, pos: complex, rel: np.ndarray, q_rel: complex, d_near: float):
        """Boundary-following reference about the followed point ``q`` (module doc);
        returns (ref, heading, crowded): ``crowded`` when an arc is proven clear of the
        followed boundary's points but none of every point (another obstacle closes the
        way the standoff's follower would take: the minimum standoff's is owed)."""
        normal = -q_rel / d_near if d_near > 1e-9 else 1.0 + 0j  # outward, from q to the vehicle
        tangent = normal * (-1j * self._turn)  # -90 deg for "left", +90 deg for "right"
        base = pos + q_rel + self._follow_r * normal  # on the followed offset curve
        # Memory in grid units of the arc frame, clipped onto the table.
        scale = tangent.conjugate() / CELL_M
        g = (rel * scale + ((pos - base) * scale + self._grid_offset * (1 + 1j))).view(np.float64)
        # Clip both sides in one call: negative cells wrap to huge unsigned
        # values, and both ends land on the (all-clear) last cell.
        gi = np.minimum(g.astype(np.int64).view(np.uint64), self._cells - 1)
        bits = self._table.take(gi[1::2] * self._cells + gi[0::2])
        mask = int(np.bitwise_or.reduce(bits))
        strict = mask & 0xFFFF
        j = (~strict & (strict + 1)).bit_length() - 1  # first arc proven clear
        if j < self._fan_count:
            return base + self._fan[j] * tangent, tangent, False
        # no arc proven clear: a concave corner of the followed boundary, or another
        # obstacle across the way; the best relaxed arc, pushed out
        own = int(np.bitwise_or.reduce(bits[self._followed])) & 0xFFFF if self._followed.any() else 0
        crowded = (~own & (own + 1)).bit_length() - 1 < self._fan_count
        relaxed = mask >> 16
        j = min((~relaxed & (relaxed + 1)).bit_length() - 1, self._fan_count - 1)
        return self._keep_clear(base + self._fan[j] * tangent, pos), tangent, crowded

    def _keep_clear(self, ref: np.ndarray, pos: complex) -> np.ndarray:
        """Push reference points out to the standoff from their nearest remembered point."""
        # Only points within (farthest reference point + standoff) of the
        # vehicle can be within the standoff of a reference point; one more
        # standoff covers points moved by the push-out itself.
        mem = self._mem[self._dist < float(np.abs(ref - pos).max()) + 2.0 * self._rho]
        if mem.size == 0:
            return ref
        for _ in range(_KEEP_CLEAR_PASSES):  # bounded: a few passes suffice between two walls
            diff = ref[:, None] - mem[None, :]
            dist = np.abs(diff)
            j = dist.argmin(axis=1)
            rows = np.arange(ref.shape[0])
            dmin = dist[rows, j]
            # (round-off: a push to rho is idempotent, so the tolerance's mutants are equivalent)
            bad = np.flatnonzero(dmin < self._rho * (1.0 - 1e-9))  # pragma: no mutate
            if bad.size == 0:
                break
            off = diff[bad, j[bad]]
            dm = np.maximum(dmin[bad], 1e-12)
            ref = ref.copy()
            ref[bad] = mem[j[bad]] + off * (self._rho / dm)
        return ref

    def _passage_across(self, pos: complex, rel: np.ndarray, q_rel: complex) -> bool:
        """Is there an opening in the followed boundary next to ``q`` that only the
        minimum standoff fits? A remembered point ``m`` with
        ``2 (R + c_min) <= |m - q| < 2 (R + c) + 0.1 m`` whose midpoint with ``q`` is at
        least ``R + c_min`` from every remembered point: a disc of the minimum
        standoff fits between them (a doorway), the standoff's does not. If
        this lap closes, a lap at the minimum standoff is owed before the
        verdict. Pairs on one straight wall have their midpoint on the wall;
        across a corner the wall does not go on beyond ``q`` along ``q - m``
        (that way lies inside the wall), which the last test rejects: neither
        counts. A false "passage" costs a lap, never a verdict.

        The opening must be one *in the followed boundary*: ``m`` followed too. A gap
        to another obstacle is no reason for a second lap (the follower stays on its
        own obstacle and flies such gaps crowded, at the minimum standoff). The two
        sides of a door in a wall that goes round a room are one boundary, but are
        known to be only once the lap has linked them: a far side not followed yet
        is kept (:meth:`_opening_confirmed`) and counts when a followed point
        joins within OPENING_NEAR_M of it during the lap, or at once when it lies that
        near a point of the hit obstacle as it was flooded at the hit."""
        # hi: 2 (R + c) and the follow-curve offset and a table cell each side,
        # the narrowest opening the standoff's follower is sure to pass
        lo, hi = 2.0 * self._tight_geometry["_rho"], 2.0 * self._rho + _PASSAGE_MARGIN_M
        width = np.abs(rel - q_rel)
        cand = np.flatnonzero((width >= lo) & (width < hi))
        if cand.size == 0:  # pragma: no mutate (equivalent: the tests below find nothing in an empty set)
            return False
        mid = 0.5 * (rel[cand] + q_rel)  # (k,) relative to the vehicle
        near = np.abs(mid[:, None] - rel[None, :]).min(axis=1)
        ok = near >= 0.5 * lo
        if not ok.any():
            return False
        # the wall goes on beyond q, away from m (a doorway in a wall, not a corner)
        cand = cand[ok]
        away = (q_rel - rel[cand]) / width[cand]
        beyond = q_rel + _PASSAGE_PROBE_M * away
        cand = cand[np.abs(beyond[:, None] - rel[None, :]).min(axis=1) < _PASSAGE_NEAR_M]
        if cand.size == 0:
            return False
        if self._followed[cand].any():
            return True
        far = rel[cand] + pos  # far sides on no followed boundary yet: kept for the lap
        if self._seed_pts.size and np.abs(far[:, None] - self._seed_pts[None, :]).min() < OPENING_NEAR_M:
            # on the hit obstacle as it was at the hit: a door beside the hit point whose
            # far side the lap comes back to only after the memory forgot it (the lap
            # closed at the hit point in the door's mouth, just as the far side was seen
            # again: a false "unreachable", rooms seed 23154)
            return True
        if self._openings.size:
            far = far[np.abs(far[:, None] - self._openings[None, :]).min(axis=1) >= OPENING_NEAR_M]
        self._openings = np.append(self._openings, far[:_MAX_OPENINGS - self._openings.size])
        return False

    def _opening_confirmed(self) -> bool:
        """A kept far side of an opening (:meth:`_passage_across`) that the followed
        boundary has reached since: this step's joined points, within OPENING_NEAR_M."""
        if not self._joined or self._openings.size == 0:
            return False
        joined = self._mem[np.concatenate(self._joined)]
        return bool(joined.size) and bool(
            (np.abs(joined[:, None] - self._openings[None, :]).min(axis=0) < OPENING_NEAR_M).any())

    def _reset_crumbs(self) -> None:
        """A new lap (a hit, a tight lap, a near lap): no crumbs yet."""
        self._crumb_count = 0
        self._crumb_due_m = 0.0

    def _looped(self, pos: complex, heading: complex) -> bool:
        """Whether the follower is back on a stretch of this lap's path away from the
        hit point, moving the same way, after at least the shortest lap there is since:
        a cycle that does not pass the hit point (it never closes the lap and never
        meets the m-line: a bay whose mouth the standoff does not fit turns the follower
        round inside it). Lays a crumb every CRUMB_M of the lap's path; tested when one
        is due, against the crumbs laid farther than 2 return radii from the hit point
        (a pass by the hit point is a lap, :meth:`_returned`)."""
        if self._lap_m < self._crumb_due_m:
            return False
        self._crumb_due_m = self._lap_m + CRUMB_M
        n = self._crumb_count
        r = self.settings.return_radius_m
        if n:
            old = self._crumb_laps[:n] <= self._lap_m - self._shortest_lap_m
            if old.any():
                near = np.abs(self._crumbs[:n] - pos) < r
                ahead = (self._crumb_heads[:n] * heading.conjugate()).real > 0.0  # pragma: no mutate (a boundary)
                if (old & near & ahead).any():
                    return True
        if n < _MAX_CRUMBS and abs(pos - self._hit_c) > 2.0 * r:
            self._crumbs[n], self._crumb_heads[n], self._crumb_laps[n] = pos, heading, self._lap_m
            self._crumb_count = n + 1
        return False

    def _returned(self, pos: complex, heading: complex) -> bool:
        """Whether the lap closes here: within the return radius of the hit point, moving
        the same way as just after the hit, after a path of at least the shortest lap
        there is (round a point at the minimum standoff), at the closest approach (the
        first such step no nearer the hit point than the one before: a door beside the
        hit point is seen whole, both sides in the memory, before the lap closes)."""
        r = self.settings.return_radius_m
        dist = abs(pos - self._hit_c)
        before, self._return_d = self._return_d, dist
        if not self._departed:
            # beyond 2 return radii, and beyond the diameter of the shortest lap (round a
            # point at the minimum standoff, less the tracker's cut): a closed path round
            # an obstacle gets that far from any of its points; a dither in a pocket near
            # the hit point that piled up a lap's length of path did not (0.64 m: its lap
            # closed, a false "unreachable", boxes seed 8508 in noise)
            self._departed = dist > max(2.0 * r, self._shortest_across_m)
            return False
        return (dist < r and dist >= before and (heading * self._hit_heading.conjugate()).real > 0.0
                and self._lap_m >= self._shortest_lap_m)
