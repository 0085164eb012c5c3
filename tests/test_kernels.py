"""The small compiled kernels called directly, on inputs whose answers are
known by construction: the extreme at every position of the array, the vehicle
geom in either slot of a contact, beams tilted by a known angle, readings at
the cutoff's edges.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from quadbug_mj import _kernels


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7])
def test_min_max_finds_the_extremes_at_every_position(n):
    for lo_at, hi_at in itertools.product(range(n), range(n)):
        if n > 1 and lo_at == hi_at:
            continue
        v = np.linspace(0.2, 0.8, n)
        v[lo_at] = -1.5
        v[hi_at] = 3.25 if n > 1 else -1.5
        assert _kernels.min_max(v) == (v.min(), v.max())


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
