"""The small compiled kernels called directly, on inputs whose answers are
known by construction: thrusts against numpy's product, the vehicle
geom in either slot of a contact, beams tilted by a known angle, readings at
the cutoff's edges.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from quadbug_mj.control import _kernels as control_kernels
from quadbug_mj.sim import _kernels


MIXER_INV = np.array([[0.25, 0.0, -0.5, 10.0],      # a non-symmetric M^-1 (row sums differ),
                      [0.25, -0.5, 0.0, -10.0],     # so a transposed or mis-indexed product shows
                      [0.25, 0.0, 0.5, 10.0],
                      [0.25, 0.5, 0.0, -12.0]])


@pytest.mark.parametrize("du0, in_range", [
    # u = (5.2 + du0, 0.4, -0.15, 0.006): thrusts 0.25 U1 + (0.135, -0.26, -0.015, 0.128)
    (0.0, True),         # 1.04 .. 1.435 N, inside [0, 2]
    (5.0, False),        # U1 = 10.2: 2.29 .. 2.685 N > T_max + tol
    (-4.26, False),      # U1 = 0.94: rotor 2 at -0.025 N < -tol
    (-4.18, True),       # U1 = 1.02: rotor 2 at -0.005 N, within tol = 0.01: clipped to 0
])
def test_apply_increment_against_numpy(du0, in_range):
    u_prev = np.array([5.2, 0.3, -0.2, 0.01])
    du = np.array([du0, 0.1, 0.05, -0.004, 9.0, 9.0])   # only the first move's four entries count
    u, thr = np.empty(4), np.empty(4)
    ok = control_kernels.apply_increment(u_prev, du, MIXER_INV, 2.0, 0.01, u, thr)
    u_ref = u_prev + du[:4]
    t_ref = MIXER_INV @ u_ref
    assert ok is in_range
    np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-15)
    expect = np.clip(t_ref, 0.0, 2.0) if in_range else t_ref   # unclipped when the caller saturates
    np.testing.assert_allclose(thr, expect, rtol=0, atol=1e-14)  # 4-term sums: a few ulps


@pytest.mark.parametrize("u1, tol, thrust", [
    (0.0, 0.0, 0.0),      # every rotor exactly at 0 N with no tolerance
    (-2.0, 0.5, -0.5),    # exactly at -tol (binary-exact values: 0.25 * -2 = -0.5)
    (8.0, 0.0, 2.0),      # exactly at T_max = 2 N
    (10.0, 0.5, 2.5),     # exactly at T_max + tol
])
def test_apply_increment_range_is_closed(u1, tol, thrust):
    """[-tol, T_max + tol] includes its ends: a thrust exactly on one is in range
    (not saturated), and clipped into [0, T_max]."""
    u, thr = np.empty(4), np.empty(4)
    ok = control_kernels.apply_increment(np.array([u1, 0.0, 0.0, 0.0]), np.zeros(4), MIXER_INV, 2.0, tol, u, thr)
    assert (MIXER_INV @ u == thrust).all()
    assert ok is True
    np.testing.assert_array_equal(thr, np.full(4, min(max(thrust, 0.0), 2.0)))


def test_hit_points_kernel_is_range_scan_points():
    from quadbug_mj.planning.scan import RangeScan
    rng = np.random.default_rng(3)
    ang = rng.uniform(0, 2 * np.pi, 7)
    dist = rng.uniform(0.2, 0.4, 7)
    dist[[0, 3, 6]] = np.inf                      # the first, a middle and the last beam miss
    scan = RangeScan(origins_xy=rng.normal(size=(7, 2)), directions_xy=np.stack([np.cos(ang), np.sin(ang)], 1),
                     distances_m=dist, range_m=0.4)
    out = np.full((7, 2), np.nan)
    n = _kernels.hit_points_kernel(scan.origins_xy, scan.directions_xy, scan.distances_m, out)
    assert n == 4
    np.testing.assert_array_equal(out[:n], scan.points_xy)   # same products, same order: exact


def test_copy_finite_points_copies_a_prefix_and_checks_every_row():
    pts = np.arange(12.0).reshape(6, 2)
    out = np.zeros((4, 2))
    assert control_kernels.copy_finite_points(pts, out) == (4, True)
    np.testing.assert_array_equal(out, pts[:4])
    for col in (0, 1):                            # either coordinate, beyond what is copied: still refused
        bad = pts.copy()
        bad[5, col] = np.nan
        assert control_kernels.copy_finite_points(bad, np.zeros((4, 2)))[1] is False
    bad = pts.copy()
    bad[1, 0] = np.inf                            # within the copied rows too
    assert control_kernels.copy_finite_points(bad, np.zeros((4, 2)))[1] is False
    assert control_kernels.copy_finite_points(pts[:2], out) == (2, True)


def test_free_joint_state_kernel_is_state_from_mujoco_at_an_offset():
    from quadbug_mj.sim.dynamics import state_from_mujoco, quat_from_euler
    qpos = np.concatenate([[9.0, 9.0], [1.0, -2.0, 3.0], quat_from_euler(0.2, -0.3, 2.9), [7.0]])
    qvel = np.array([5.0, 0.4, -0.1, 0.3, 0.2, -0.6, 0.5, 8.0])
    out = np.empty(12)
    _kernels.free_joint_state_kernel(qpos, qvel, 2, 1, -3.0, True, out)
    np.testing.assert_array_equal(out, state_from_mujoco(qpos[2:9], qvel[1:7], -3.0))


def test_contacts_kernel_reads_every_entry_in_either_slot():
    is_vehicle = np.array([0, 0, 1, 1, 0], np.int8)          # geoms 2 and 3 are the vehicle's
    geom = np.array([[2, 0],        # vehicle-obstacle, vehicle first
                     [4, 3],        # obstacle-vehicle, vehicle second
                     [0, 4],        # two obstacles: not the vehicle's
                     [1, 0]])       # two obstacles
    dist = np.array([0.30, 0.12, -0.5, -0.2])
    for order in itertools.permutations(range(4)):
        idx = list(order)
        found, dmin = _kernels.contacts_kernel(geom[idx], dist[idx], 4, is_vehicle)
        assert found is True and dmin == 0.12
    # only the first n entries count (MuJoCo's arrays are longer than ncon)
    found, dmin = _kernels.contacts_kernel(geom, dist, 1, is_vehicle)
    assert found is True and dmin == 0.30
    found, dmin = _kernels.contacts_kernel(geom[2:], dist[2:], 2, is_vehicle)
    assert found is False and dmin == math.inf
    found, dmin = _kernels.contacts_kernel(geom, dist, 0, is_vehicle)
    assert found is False
    # a negative distance is kept as it is (a touch), and the smallest wins
    found, dmin = _kernels.contacts_kernel(geom[:2], np.array([-0.01, -0.03]), 2, is_vehicle)
    assert found is True and dmin == -0.03


def site_xmat_tilted(yaw, tilt):
    """Row-major rotation whose third column (the beam axis) points at azimuth
    ``yaw`` and elevation ``tilt`` above the plane."""
    z_axis = np.array([math.cos(tilt) * math.cos(yaw), math.cos(tilt) * math.sin(yaw), math.sin(tilt)])
    helper = np.array([0.0, 0.0, 1.0]) if abs(z_axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x_axis = np.cross(helper, z_axis)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    return np.column_stack([x_axis, y_axis, z_axis]).reshape(-1)


def test_scan_kernel_projects_readings_onto_the_plane():
    cutoff = 0.4
    yaws = [0.0, 0.7, 2.5, -1.9, 1.1, 0.3, -0.4, 3.0]
    tilts = [0.0, 0.3, -0.2, 0.0, 0.1, 0.0, 0.0, math.pi / 2]
    raw = np.array([0.25, 0.3, 0.1, 0.4, 0.39, 0.0, -0.4, 0.2])
    n = len(raw)
    xpos = np.column_stack([np.arange(n) * 0.1, -np.arange(n) * 0.2, np.full(n, 5.0)])
    xmat = np.array([site_xmat_tilted(y, t) for y, t in zip(yaws, tilts)])
    origins, dirs, dist = np.empty((n, 2)), np.empty((n, 2)), np.empty(n)
    _kernels.scan_kernel(raw, xpos, xmat, cutoff, origins, dirs, dist)
    np.testing.assert_array_equal(origins, xpos[:, :2])
    for i in range(n - 1):      # planar beams: direction is the azimuth
        np.testing.assert_allclose(dirs[i], [math.cos(yaws[i]), math.sin(yaws[i])], atol=1e-12)
    # in range: reading times cos(elevation); at or beyond the cutoff, 0 and
    # below (MuJoCo's "no hit" -c): nothing
    expected = [0.25, 0.3 * math.cos(0.3), 0.1 * math.cos(0.2), math.inf, 0.39 * math.cos(0.1),
                math.inf, math.inf, math.inf]
    np.testing.assert_allclose(dist, expected, rtol=1e-12)
    # a beam straight up has no planar direction: a unit placeholder, no distance
    np.testing.assert_array_equal(dirs[-1], [1.0, 0.0])
