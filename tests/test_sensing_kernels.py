"""sensing.py's compiled kernels and its skipped-reading path, by value.

* ``ring_kernel`` on a hand-made ring of three sensors with two cone rays each,
  whose readings hit every branch of the module docstring's rules: a hit is a
  reading in ``(0, cutoff)`` (MuJoCo reads ``-cutoff`` for no hit and the
  cutoff itself for a hit beyond it; each cone ray has its own cutoff), the
  planar distance is the reading times the length of the beam's horizontal
  part, a beam with no horizontal part has no reading (and the axis ray's
  direction falls back to +x), a sensor keeps the strictly nearest of its
  rays (the first of equal ones). The expected values are written out by hand.
* ``reach_kernel`` against numpy: the distance from a point to an oriented box
  (``R^T (c - p)`` into the box frame, clamped to the half-sizes) for rotated,
  off-centre boxes (scipy's rotations).
* ``read_scan`` when the plant skipped casting: every distance inf exactly at
  the time the skip was for, the rays' own readings at any other time.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadbug_mj.maps.loading import load_map
from quadbug_mj.sim.sensing import reach_kernel, read_scan, ring_kernel
from quadbug_mj.sim.world import build_world
from test_world import wall_map


def _xmat(z):
    """A site_xmat row whose z axis (columns 2, 5, 8) is ``z``; ring_kernel reads only those."""
    m = np.zeros(9)
    m[[2, 5, 8]] = z
    return m


def _ring(readings, skipped=False):
    """Three sensors (sites 0-2), six cone rays (sites 3-8, two a sensor)."""
    z = [
        (math.cos(0.5), math.sin(0.5), 0.0),  # sensor 0: level, 0.5 rad
        (0.36, 0.48, 0.8),                     # sensor 1: tilted up, horizontal part 0.6
        (0.0, 0.0, 1.0),                       # sensor 2: straight up, no planar direction
        (0.0, 1.0, 0.0),                       # ray 3 (sensor 0): +y, level
        (-1.0, 0.0, 0.0),                      # ray 4 (sensor 0): -x, level
        (0.0, 0.0, 1.0),                       # ray 5 (sensor 1): straight up
        (0.64, 0.48, 0.6),                     # ray 6 (sensor 1): horizontal part 0.8
        (0.0, -1.0, 0.0),                      # ray 7 (sensor 2)
        (0.0, 0.0, -1.0),                      # ray 8 (sensor 2): straight down
    ]
    site_xmat = np.array([_xmat(v) for v in z])
    site_xpos = np.array([[0.1 * k, -0.2 * k + 1.0, 5.0 + k] for k in range(9)])
    sensordata = np.array(readings, float)
    axis_adr = np.array([0, 1, 2])
    axis_sites = np.array([0, 1, 2])
    cone_adr = np.array([3, 4, 5, 6, 7, 8])
    cone_sites = np.array([3, 4, 5, 6, 7, 8])
    cone_cutoff = np.array([0.45, 0.45, 0.35, 0.35, 0.45, 0.45])
    owner = np.array([0, 0, 1, 1, 2, 2])
    origins, dirs, dist = (np.full((3, 2), np.nan), np.full((3, 2), np.nan), np.full(3, np.nan))
    ring_kernel(sensordata, axis_adr, axis_sites, cone_adr, cone_sites, cone_cutoff, owner,
                site_xpos, site_xmat, 0.4, skipped, origins, dirs, dist)
    return origins, dirs, dist, site_xpos


def test_ring_kernel_by_hand():
    """Readings (axis cutoff 0.4; cones 0.45 / 0.35 as listed in _ring):
    sensor 0: axis 0.25 (planar 0.25), ray 3 0.16 (planar 0.16, nearer: kept),
    ray 4 0.16 (equal, not nearer: ray 3 stays);
    sensor 1: axis -0.4 (no hit), ray 5 0.2 but vertical (no reading; the
    next ray still counts), ray 6 0.3 (planar 0.3 * 0.8 = 0.24, along (0.8, 0.6));
    sensor 2: axis 0.1 but vertical (no reading, direction +x), ray 7 0.0
    (not a hit), ray 8 0.2 but vertical: nothing."""
    origins, dirs, dist, xpos = _ring([0.25, -0.4, 0.1, 0.16, 0.16, 0.2, 0.3, 0.0, 0.2])
    np.testing.assert_array_equal(origins, xpos[:3, :2])
    assert dist[0] == 0.16 and dirs[0].tolist() == [0.0, 1.0]
    assert dist[1] == pytest.approx(0.24, abs=1e-15)  # one product and one square root
    np.testing.assert_allclose(dirs[1], (0.8, 0.6), atol=1e-15)  # a division by the norm: round-off
    assert dist[2] == math.inf and dirs[2].tolist() == [1.0, 0.0]


def test_ring_kernel_axis_rays_alone_and_cutoffs():
    """Cone rays with no hit (-cutoff, exactly their cutoff, 0): each sensor is
    its axis ray: 0.39 (< 0.4) counts, 0.4 (the cutoff) and 0 do not; a
    reading of 0.3 on the tilted axis is 0.3 * 0.6 planar, along (0.6, 0.8)."""
    origins, dirs, dist, _ = _ring([0.39, 0.3, 0.4, -0.45, 0.45, 0.0, -0.35, 0.45, 0.0])
    assert dist[0] == 0.39
    np.testing.assert_allclose(dirs[0], (math.cos(0.5), math.sin(0.5)), atol=1e-15)  # a division by the norm: round-off
    assert dist[1] == pytest.approx(0.18, abs=1e-15)
    np.testing.assert_allclose(dirs[1], (0.6, 0.8), atol=1e-15)  # a division by the norm: round-off
    assert dist[2] == math.inf and dirs[2].tolist() == [1.0, 0.0]
    # the axis at exactly its cutoff, a cone ray just inside its own (larger) one;
    # sensor 1's cone ray at exactly its own cutoff (0.35)
    _, dirs, dist, _ = _ring([0.4, -0.4, -0.4, 0.449, 0.45, 0.35, 0.35, -0.45, -0.45])
    assert dist[0] == 0.449 and dirs[0].tolist() == [0.0, 1.0]
    assert dist[1] == math.inf
    # a reading of exactly 0 on an axis ray is no hit either
    _, _, dist, _ = _ring([0.0, 0.2, -0.4, -0.45, -0.45, -0.35, -0.35, -0.45, -0.45])
    assert dist[0] == math.inf and dist[1] == pytest.approx(0.12, abs=1e-15)


def test_ring_kernel_skipped_reads_nothing_but_places_the_beams():
    """``skipped``: nothing was cast, so every distance is inf whatever the
    stale readings say; origins and directions are still the sites'."""
    origins, dirs, dist, xpos = _ring([0.25, 0.3, 0.1, 0.16, 0.16, 0.3, 0.3, 0.2, 0.2], skipped=True)
    assert np.isinf(dist).all()
    np.testing.assert_array_equal(origins, xpos[:3, :2])
    np.testing.assert_allclose(dirs, [(math.cos(0.5), math.sin(0.5)), (0.6, 0.8), (1.0, 0.0)], atol=1e-15)  # a division by the norm: round-off


def test_reach_kernel_is_the_distance_to_an_oriented_box():
    """600 seeded cases: a box (half-sizes 0.05-1 m, centre offset in its own
    frame, random rotation) and a point; the kernel says "within reach" iff
    numpy's point-to-box distance is below the reach. Cases within 1e-9 m of
    the reach are left out (round-off of two formulas)."""
    rng = np.random.default_rng(14)
    n = 600
    rot = Rotation.random(n, random_state=rng)
    geom_xmat = rot.as_matrix().reshape(n, 9)  # row-major, as MuJoCo's geom_xmat
    geom_xpos = rng.uniform(-1.0, 1.0, (n, 3))
    aabb = np.c_[rng.uniform(-0.3, 0.3, (n, 3)), rng.uniform(0.05, 1.0, (n, 3))]
    centres = rng.uniform(-2.5, 2.5, (n, 3))
    reach = 1.03
    ids = np.arange(1)
    checked = inside = 0
    for k in range(n):
        local = rot[k].as_matrix().T @ (centres[k] - geom_xpos[k])
        excess = np.maximum(np.abs(local - aabb[k, :3]) - aabb[k, 3:], 0.0)
        d = float(np.linalg.norm(excess))
        if abs(d - reach) < 1e-9:
            continue
        got = reach_kernel(centres[k], ids, geom_xpos[k:k + 1], geom_xmat[k:k + 1], aabb[k:k + 1], reach)
        assert got == (d < reach), (k, d)
        checked += 1
        inside += d < reach
    assert checked > 590 and 100 < inside < checked - 100  # both answers well represented
    # several geoms: within reach as soon as one is
    far = np.array([[9.0, 9.0, 9.0]] * 2)
    assert not reach_kernel(np.zeros(3), np.arange(2), far, geom_xmat[:2], aabb[:2], reach)
    assert reach_kernel(np.zeros(3), np.arange(2), np.r_[far[:1], np.zeros((1, 3))], geom_xmat[:2], aabb[:2],
                        reach)


@pytest.mark.parametrize("cones", [False, True])
def test_read_scan_reports_nothing_only_when_the_skip_is_for_now(tmp_path, cones):
    """A wall 0.5 m ahead (the ring sees it), the clock at 1.3 s (not 0, so a
    sum and a difference of times differ). The plant's "skipped" flag for this
    time: every distance inf; the flag for another time (stale, 20 ms later)
    or no flag: the rays' readings, some hits."""
    world = build_world(load_map(wall_map(tmp_path, 0.5)), start_xyz=(0, 0, 5), sensor_cones=cones)
    world.data.time = 1.3
    mujoco.mj_forward(world.model, world.data)
    world.rays_skipped = False
    cast = read_scan(world)
    assert 5 <= cast.hit.sum() <= 12
    world.rays_skipped, world.rays_skipped_time_s = True, 1.3
    skipped = read_scan(world)
    assert not skipped.hit.any()
    np.testing.assert_array_equal(skipped.origins_xy, cast.origins_xy)
    world.rays_skipped_time_s = 1.32
    stale = read_scan(world)
    np.testing.assert_array_equal(stale.distances_m, cast.distances_m)


def test_rays_needed_marks_the_skip_for_the_next_reading(tmp_path):
    """At 1.3 s with a wall 3 m away (beyond R + range + margin) the rays are not
    needed: the skip is marked for the reading one control period later, when the
    plant will have stepped (1.32 s), so read_scan then reports nothing and a
    reading now is still the rays'. A wall 0.5 m away needs them."""
    from quadbug_mj.sim.sensing import rays_needed
    world = build_world(load_map(wall_map(tmp_path, 3.0)), start_xyz=(0, 0, 5))
    world.data.time = 1.3
    mujoco.mj_forward(world.model, world.data)
    assert rays_needed(world) is False
    assert world.rays_skipped is True
    # 1e-12 s: the round-off of one sum of two times near a second
    assert world.rays_skipped_time_s == pytest.approx(1.3 + world.control_period_s, abs=1e-12)
    (tmp_path / "near").mkdir()
    near = build_world(load_map(wall_map(tmp_path / "near", 0.5)), start_xyz=(0, 0, 5))
    mujoco.mj_forward(near.model, near.data)
    assert rays_needed(near) is True and near.rays_skipped is False
