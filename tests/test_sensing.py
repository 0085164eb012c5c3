"""sensing.py with non-default poses and range: a yawed vehicle, a rolled one
(beams with no planar direction), a 0.3 m range.

Independent reference: the ray / plane distance from the ring geometry
(origins on the 0.38 m circle, beam i at 11.25 i deg in the body frame) and
the vehicle's rotation written out here; the wall's -x face is the plane
x = face. Tolerance 1e-6 m: the site positions in quadrotor.xml are given to
1e-6 m (as in tests/test_world.py).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from quadbug_mj.maps.loading import load_map
from quadbug_mj.sim.sensing import hit_points_world, read_scan
from quadbug_mj.sim.world import build_world
from test_world import RAY_TOL_M, RING_RADIUS_M, wall_map

ANGLES = 2 * math.pi * np.arange(32) / 32


def world_with(tmp_path, face, range_m, quat):
    world = build_world(load_map(wall_map(tmp_path, face)), start_xyz=(0, 0, 5), sensor_range_m=range_m)
    world.qpos[3:7] = quat
    mujoco.mj_forward(world.model, world.data)
    return world


@pytest.mark.parametrize("yaw_deg", [30.0, -52.0])
def test_yawed_ring_at_a_03m_range(tmp_path, yaw_deg):
    face, rng = 0.6, 0.3
    yaw = math.radians(yaw_deg)
    world = world_with(tmp_path, face, rng, (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))
    scan = read_scan(world)
    b = ANGLES + yaw  # world bearing of each beam
    np.testing.assert_allclose(scan.directions_xy, np.c_[np.cos(b), np.sin(b)], atol=1e-9)
    np.testing.assert_allclose(scan.origins_xy, RING_RADIUS_M * np.c_[np.cos(b), np.sin(b)], atol=RAY_TOL_M)
    with np.errstate(divide="ignore"):
        expect = (face - RING_RADIUS_M * np.cos(b)) / np.cos(b)
    # the wall is 4 m wide (|y| <= 2): every forward beam within range meets it
    in_range = (np.cos(b) > 0) & (expect < rng)
    assert 3 <= in_range.sum() < 7  # fewer than at 0.4 m (7)
    np.testing.assert_allclose(scan.distances_m[in_range], expect[in_range], atol=RAY_TOL_M)
    assert np.isinf(scan.distances_m[~in_range]).all()
    assert scan.range_m == rng
    pts = hit_points_world(world)
    assert pts.shape == (in_range.sum(), 3)
    np.testing.assert_allclose(pts[:, 0], face, atol=RAY_TOL_M)
    np.testing.assert_allclose(scan.points_xy, pts[:, :2], atol=1e-12)


def test_rolled_ring_projects_slanted_beams_and_drops_vertical_ones(tmp_path):
    """Rolled 90 deg about x: body y becomes world z. Beams 8 and 24 (body +-y)
    point straight up and down: no planar direction, no reading. Beam i has
    world direction (cos a, 0, sin a); its planar direction is (sign cos a, 0),
    its planar distance the slant distance to the plane times |cos a|, so its
    planar point lies on the face x = face."""
    face, rng = 0.6, 0.4
    world = world_with(tmp_path, face, rng, (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0))
    scan = read_scan(world)
    assert np.isinf(scan.distances_m[[8, 24]]).all()
    c = np.cos(ANGLES)
    planar = np.abs(c) > 1e-6
    np.testing.assert_allclose(scan.directions_xy[planar], np.c_[np.sign(c[planar]), np.zeros(planar.sum())],
                               atol=1e-9)
    slant = np.full(32, np.inf)
    fwd = c > 1e-6
    slant[fwd] = (face - RING_RADIUS_M * c[fwd]) / c[fwd]  # along the beam, to the plane x = face
    in_range = slant < rng
    assert in_range.sum() == 7
    planar_dist = slant[in_range] * c[in_range]  # the beam's horizontal part
    np.testing.assert_allclose(scan.distances_m[in_range], planar_dist, atol=RAY_TOL_M)
    np.testing.assert_allclose(scan.points_xy[:, 0], face, atol=RAY_TOL_M)
    assert np.isinf(scan.distances_m[~in_range]).all()
    pts = hit_points_world(world)  # 3-D: on the face, at the heights the slant gives
    np.testing.assert_allclose(pts[:, 0], face, atol=RAY_TOL_M)
    s = np.sin(ANGLES[in_range])
    np.testing.assert_allclose(pts[:, 2], 5.0 + RING_RADIUS_M * s + slant[in_range] * s, atol=RAY_TOL_M)
