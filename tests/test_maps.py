"""Maps: the paper's three scenarios meet their design requirements, footprints are
right, and bad maps fail with a MapError that names the problem.

Geometry is checked in 2-D with shapely on the footprints (quadbug_mj.maps.loading).
Shortest paths: a visibility graph over the footprints grown by a clearance
(shapely buffer, 4 segments a quarter circle), searched with Dijkstra (scipy).
The vertices of a buffered polygon lie on the true offset curve and its edges cut
inside it by at most r (1 - cos(pi/8)) = 0.044 m at r = 0.58 m, so the lengths are
those of a path with a clearance between r - 0.044 and r.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import LineString, Point
from shapely.ops import unary_union
from shapely.prepared import prep

from quadbug_mj.errors import MapError
from quadbug_mj.maps.loading import MapSpec, builtin_maps, check_endpoints, load_map

PAPER_MAPS = ("paper-1", "paper-2", "paper-3")
# Section 3 of the paper (scenario 1's goal from Table 2).
PAPER_ENDPOINTS = {
    "paper-1": ((1, 1, 5), (2, 9, 5)),
    "paper-2": ((1, 1, 5), (9, 9, 5)),
    "paper-3": ((1.5, 7.5, 5), (9, 2, 5)),
}
VEHICLE_RADIUS_M = 0.38  # circumscribed radius of models/quadrotor.xml (0.23 + 0.15)
STANDOFF_M = VEHICLE_RADIUS_M + 0.2  # wall-following distance of the centre
MIN_CORRIDOR_M = 1.5  # ~ 2 x standoff + slack: the brief's corridor width
ENDPOINT_CLEARANCE_M = 0.8


def shortest_path_length(map_spec: MapSpec, clearance_m: float) -> float:
    """Visibility-graph shortest path start -> goal around footprints grown by clearance."""
    grown = unary_union([p.buffer(clearance_m, quad_segs=4) for p in map_spec.footprints])
    blocked = prep(grown.buffer(-1e-7))  # segments may run along the grown boundary
    pts = [tuple(map_spec.start_xyz[:2]), tuple(map_spec.goal_xyz[:2])]
    for g in getattr(grown, "geoms", [grown]):
        for ring in (g.exterior, *g.interiors):
            pts += list(ring.coords)[:-1]
    pts = np.asarray(pts)
    rows, cols, w = [], [], []
    for i, j in itertools.combinations(range(len(pts)), 2):
        if not blocked.intersects(LineString([pts[i], pts[j]])):
            d = float(np.hypot(*(pts[i] - pts[j])))
            rows += [i, j]
            cols += [j, i]
            w += [d, d]
    graph = csr_matrix((w, (rows, cols)), shape=(len(pts), len(pts)))
    return float(dijkstra(graph, indices=0)[1])


@pytest.fixture(scope="module", params=PAPER_MAPS)
def paper_map(request) -> MapSpec:
    return load_map(request.param)


def test_builtin_maps_are_listed():
    maps = builtin_maps()
    assert set(PAPER_MAPS) <= set(maps)
    assert all(p.is_file() for p in maps.values())


def test_numerics_are_the_papers(paper_map):
    start, goal = PAPER_ENDPOINTS[paper_map.name]
    assert paper_map.start_xyz == start and paper_map.goal_xyz == goal
    assert paper_map.sensor_range_m == 0.4  # sections 3-1 and 4-1
    assert paper_map.obstacle_names and len(paper_map.obstacle_names) == len(paper_map.footprints)
    assert "ground" not in paper_map.obstacle_names


def test_straight_line_is_blocked_at_least_twice(paper_map):
    line = LineString([paper_map.start_xyz[:2], paper_map.goal_xyz[:2]])
    inside = line.intersection(paper_map.obstacles)
    pieces = [g for g in getattr(inside, "geoms", [inside]) if g.length > 1e-9]
    assert len(pieces) >= 2, f"{paper_map.name}: the line crosses {len(pieces)} obstacles"


def test_start_and_goal_are_clear(paper_map):
    for xyz in (paper_map.start_xyz, paper_map.goal_xyz):
        assert paper_map.obstacles.distance(Point(xyz[:2])) >= ENDPOINT_CLEARANCE_M


def test_gaps_are_closed_or_wide(paper_map):
    """Two obstacles either touch (one wall) or leave >= 1.5 m between them, so
    every corridor a wall follower can enter is wide enough."""
    fp = dict(zip(paper_map.obstacle_names, paper_map.footprints))
    for (a, pa), (b, pb) in itertools.combinations(fp.items(), 2):
        d = pa.distance(pb)
        assert d < 1e-9 or d >= MIN_CORRIDOR_M, f"{paper_map.name}: {a} - {b} gap {d:.3f} m"


def test_goal_reachable_through_wide_corridors(paper_map):
    """A path exists with half the corridor width of clearance: the corridors it
    uses are >= 1.5 m wide."""
    assert math.isfinite(shortest_path_length(paper_map, MIN_CORRIDOR_M / 2))


def test_spiral_forces_long_wall_following():
    m = load_map("paper-3")
    line = LineString([m.start_xyz[:2], m.goal_xyz[:2]])
    assert line.intersects(m.obstacles)  # the goal is not visible from the start
    straight = line.length
    shortest = shortest_path_length(m, STANDOFF_M)
    # design value 12.3 m vs 9.30 m; the 0.044 m buffer chord error is far below this
    assert shortest >= 1.3 * straight, (shortest, straight)
    # the start sits in the spiral's outer lane, where its west and top legs meet:
    # walls within 1.5 m to the west, the north and towards the goal
    sx, sy = m.start_xyz[:2]
    gx, gy = m.goal_xyz[:2]
    towards_goal = (sx + 1.5 * (gx - sx) / straight, sy + 1.5 * (gy - sy) / straight)
    for end in ((sx - 1.5, sy), (sx, sy + 1.5), towards_goal):
        assert LineString([(sx, sy), end]).intersects(m.obstacles), end


def test_rotated_box_footprint_is_exact():
    m = load_map("paper-1")
    fp = dict(zip(m.obstacle_names, m.footprints))["protrusion_east"]
    # box 1.6 x 0.3 half-sizes, yaw 25 deg about (8.6, 4.6): corners by hand
    c, s = math.cos(math.radians(25)), math.sin(math.radians(25))
    corners = [(8.6 + c * x - s * y, 4.6 + s * x + c * y) for x in (-1.6, 1.6) for y in (-0.3, 0.3)]
    assert fp.area == pytest.approx(3.2 * 0.6, rel=1e-12)
    for corner in corners:
        assert fp.exterior.distance(Point(corner)) < 1e-9


def _write(tmp_path: Path, body: str, custom: str = "", name: str = "m.xml", asset: str = "") -> Path:
    path = tmp_path / name
    path.write_text(f"<mujoco><custom>{custom}</custom><asset>{asset}</asset>"
                    f"<worldbody>{body}</worldbody></mujoco>")
    return path


def test_footprints_of_every_geom_type(tmp_path):
    n = 32
    circ = n * math.tan(math.pi / n)  # area of a circumscribed n-gon of unit radius
    path = _write(tmp_path, """
        <geom name="cyl" type="cylinder" pos="0 0 5" size="0.5 5"/>
        <geom name="cap" type="capsule" fromto="3 0 5 5 0 5" size="0.25"/>
        <geom name="ball" type="sphere" pos="0 3 5" size="0.4"/>
        <geom name="ell" type="ellipsoid" pos="3 3 5" size="0.6 0.3 1"/>
        <geom name="prism" type="mesh" mesh="tri" pos="6 6 0"/>
        <geom name="high" type="box" pos="0 -3 9" size="0.5 0.5 0.5"/>
        <geom name="ghost" type="box" pos="0 -6 5" size="0.5 0.5 5" contype="0" conaffinity="0"/>
        <body name="static" pos="-3 0 0" euler="0 0 90"><geom name="child" type="box" pos="1 0 5" size="0.2 0.1 5"/></body>
        <geom name="ground" type="plane" size="20 20 0.1"/>""",
        asset='<mesh name="tri" vertex="0 0 0  1 0 0  0 1 0  0 0 10  1 0 10  0 1 10"/>')
    m = load_map(path, altitude_band_m=(4.5, 5.5))
    fp = dict(zip(m.obstacle_names, m.footprints))
    assert set(fp) == {"cyl", "cap", "ball", "ell", "prism", "child"}  # high: above, ghost: visual
    assert fp["cyl"].area == pytest.approx(circ * 0.25, rel=1e-9)
    # capsule lying along x: a 2 m long rectangle as wide as the 32-gon across its
    # vertices (2 r / cos(pi / n)), plus the 32-gon
    assert fp["cap"].area == pytest.approx(2 * 0.5 / math.cos(math.pi / n) + circ * 0.25 ** 2, rel=1e-9)
    assert fp["ball"].area == pytest.approx(circ * 0.16, rel=1e-9)
    assert fp["ell"].area >= math.pi * 0.6 * 0.3  # circumscribing
    assert fp["ell"].area <= math.pi * 0.6 * 0.3 * 1.05
    # the triangle prism lands where its vertices say, despite MuJoCo re-centring meshes;
    # MuJoCo keeps mesh vertices in float32 (relative precision 6e-8), hence 1e-6
    assert fp["prism"].area == pytest.approx(0.5, abs=1e-6)
    assert fp["prism"].bounds == pytest.approx((6, 6, 7, 7), abs=1e-6)
    # the child body is rotated 90 deg about z at (-3, 0): its box lands at (-3, 1)
    assert fp["child"].centroid.coords[0] == pytest.approx((-3, 1), abs=1e-9)
    assert fp["child"].bounds == pytest.approx((-3.1, 0.8, -2.9, 1.2), abs=1e-9)


def test_empty_world_is_fine(tmp_path):
    m = load_map(_write(tmp_path, '<geom name="ground" type="plane" size="5 5 0.1"/>'))
    assert m.footprints == () and m.bounds is None and m.start_xyz is None
    check_endpoints(m, (0, 0, 5), (1, 1, 5), VEHICLE_RADIUS_M)


WALL = '<geom name="wall" type="box" pos="3 0 5" size="0.5 2 5"/>'
BAD_MAPS = [
    # (id, how to make the source, exception, message fragment)
    ("missing file", lambda t: t / "nope.xml", MapError, "no such file"),
    ("not a builtin", lambda t: "paper-9", MapError, "paper-1"),
    ("broken xml", lambda t: (t / "b.xml", (t / "b.xml").write_text("<mujoco><worldbody>"))[0],
     MapError, "not a readable MJCF"),
    ("not xml", lambda t: (t / "c.xml", (t / "c.xml").write_text("hello"))[0], MapError, "XML"),
    ("compile error", lambda t: _write(t, '<geom type="mesh" mesh="missing"/>'), MapError,
     "does not compile"),
    ("free joint", lambda t: _write(t, '<body name="crate" pos="1 1 1"><freejoint/>'
                                       '<geom type="box" size=".1 .1 .1"/></body>'),
     MapError, "'crate'"),
    ("start inside", lambda t: _write(t, WALL, '<numeric name="start" data="3 0 5"/>'),
     MapError, "start (3, 0, 5) is inside obstacle 'wall'"),
    ("goal inside", lambda t: _write(t, WALL, '<numeric name="goal" data="3.2 1 5"/>'),
     MapError, "goal (3.2, 1, 5) is inside obstacle 'wall'"),
    ("start too near", lambda t: _write(t, WALL, '<numeric name="start" data="2.3 0 5"/>'),
     MapError, "within the vehicle radius"),
    ("start of 2 numbers", lambda t: _write(t, WALL, '<numeric name="start" data="1 1"/>'),
     MapError, "'start' has 2 numbers"),
    ("goal of 4 numbers", lambda t: _write(t, WALL, '<numeric name="goal" data="1 1 5 0"/>'),
     MapError, "'goal' has 4 numbers"),
    ("range of 2 numbers", lambda t: _write(t, WALL, '<numeric name="sensor_range" data="0.4 0.2"/>'),
     MapError, "needs 1"),
    ("negative range", lambda t: _write(t, WALL, '<numeric name="sensor_range" data="-0.4"/>'),
     MapError, "must be > 0"),
]


@pytest.mark.parametrize("make, exc, fragment", [b[1:] for b in BAD_MAPS], ids=[b[0] for b in BAD_MAPS])
def test_bad_maps(tmp_path, make, exc, fragment):
    source = make(tmp_path)
    with pytest.raises(exc) as info:
        load_map(source)
    assert fragment in str(info.value)
    if isinstance(source, Path):
        assert source.name in str(info.value)  # the message names the file


def test_check_endpoints_table(tmp_path):
    m = load_map(_write(tmp_path, WALL))
    cases = [  # (start, goal, fragment)
        ((3, 0, 5), None, "inside obstacle 'wall'"),
        (None, (2.45, 0, 5), "0.050 m from obstacle 'wall'"),
        ((0, 0, float("nan")), None, "not finite"),
        ((0, 0), None, "must have 3 numbers"),
    ]
    for start, goal, fragment in cases:
        with pytest.raises(MapError) as info:
            check_endpoints(m, start, goal, VEHICLE_RADIUS_M)
        assert fragment in str(info.value), (start, goal, str(info.value))
    check_endpoints(m, (2.5 - VEHICLE_RADIUS_M - 1e-9, 0, 5), (0, 0, 5), VEHICLE_RADIUS_M)  # just clear


def test_a_large_height_field_is_drawn_by_pooled_cells_where_it_rises(tmp_path):
    """257 x 257 samples over 25.6 x 25.6 m (0.1 m apart) are max-pooled in 3 x 3
    blocks (ceil(257 / 128) = 3). The samples of XML rows and columns 100..105 rise to
    6 m, into the band 4.5..5.5. Columns: pooled cells 33..35, each 0.3 m, from sample
    99 - 1/2 to 107 + 1/2, i.e. -12.8 + 0.1 x (98.5 .. 107.5) = -2.95 .. -2.05 m about
    the field's centre x = 15. Rows: MuJoCo reads the XML's first row at +y (its ray
    finds the raise at y = 17.5), so data rows 151..156, pooled 50..52: 2.15 .. 3.05 m
    about y = 15 (1e-9: sums of tenths)."""
    n = 257
    z = np.zeros((n, n))
    z[100:106, 100:106] = 1.0
    elevation = " ".join("1" if v else "0" for v in z.ravel())
    path = _write(tmp_path, '<geom name="field" type="hfield" hfield="h" pos="15 15 0"/>',
                  asset=f'<hfield name="h" nrow="{n}" ncol="{n}" size="12.8 12.8 6 0.1" elevation="{elevation}"/>')
    m = load_map(path, altitude_band_m=(4.5, 5.5))
    fp = dict(zip(m.obstacle_names, m.footprints))
    assert fp["field"].bounds == pytest.approx((12.05, 17.15, 12.95, 18.05), abs=1e-9)
    assert fp["field"].area == pytest.approx(0.9 * 0.9, abs=1e-9)
    import mujoco  # the surface itself, by MuJoCo's ray: raised at y = 17.5, not at 12.5
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    down = np.array([0.0, 0.0, -1.0])
    assert 10 - mujoco.mj_rayHfield(model, data, 0, np.array([12.5, 17.5, 10.0]), down) == pytest.approx(6.0)
    assert 10 - mujoco.mj_rayHfield(model, data, 0, np.array([12.5, 12.5, 10.0]), down) == pytest.approx(0.0)


def test_a_wall_plane_is_its_rectangle_with_a_slab_behind(tmp_path):
    """A plane turned to face +x (zaxis 1 0 0) at (4, 2, 5), size 2 x 3: in the plane
    its local y runs along world y (+-3 m) and its local x along world z; the slab is
    0.05 m behind the face: the footprint is x 3.95..4, y -1..5. Size 0 draws 50 m."""
    path = _write(tmp_path, '<geom name="wall" type="plane" pos="4 2 5" zaxis="1 0 0" size="2 3 0.1"/>')
    fp = dict(zip(*(lambda m: (m.obstacle_names, m.footprints))(load_map(path, altitude_band_m=(4.5, 5.5)))))
    assert fp["wall"].bounds == pytest.approx((3.95, -1.0, 4.0, 5.0), abs=1e-9)
    path = _write(tmp_path, '<geom name="wall" type="plane" pos="4 2 5" zaxis="1 0 0" size="0 0 0.1"/>',
                  name="inf.xml")
    fp = dict(zip(*(lambda m: (m.obstacle_names, m.footprints))(load_map(path, altitude_band_m=(4.5, 5.5)))))
    assert fp["wall"].bounds == pytest.approx((3.95, -48.0, 4.0, 52.0), abs=1e-9)


def test_a_height_field_inside_the_band_is_drawn_and_one_under_its_floor_is_not(tmp_path):
    """A raise to 5.0 m: inside the band 4.5..5.5 (above its floor, under its ceiling),
    so drawn; the band moved up to 5.2..6.2 leaves it under the floor: not drawn."""
    n = 5
    elevation = " ".join("1" if (i, j) == (2, 2) else "0" for i in range(n) for j in range(n))
    path = _write(tmp_path, '<geom name="field" type="hfield" hfield="h" pos="5 5 0"/>',
                  asset=f'<hfield name="h" nrow="{n}" ncol="{n}" size="2 2 5 0.1" elevation="{elevation}"/>')
    fp = dict(zip(*(lambda m: (m.obstacle_names, m.footprints))(load_map(path, altitude_band_m=(4.5, 5.5)))))
    assert fp["field"].bounds == pytest.approx((4.5, 4.5, 5.5, 5.5), abs=1e-9)  # the 1 m cell round (5, 5)
    assert "field" not in load_map(path, altitude_band_m=(5.2, 6.2)).obstacle_names


@pytest.mark.parametrize("start", [(1.0, math.nan, 5.0), (1.0, 2.0), (1.0, math.inf, 5.0)])
def test_an_endpoint_that_is_not_three_finite_numbers_is_refused(tmp_path, start):
    path = _write(tmp_path, '<geom name="ground" type="plane" size="20 20 0.1"/>')
    with pytest.raises(MapError, match=r"start .* must be 3 finite numbers \(x, y, z\) \[m\]"):
        load_map(path, start_xyz=start, goal_xyz=(3.0, 3.0, 5.0))


def test_the_altitude_limits_and_the_default_band(tmp_path):
    """No endpoints: the band is the paper's 5 m +- 0.5 m. An endpoint at 0.6 m is flown
    (above MIN_ALTITUDE_M = 0.5 m), one at 0.4 m refused naming the limit."""
    path = _write(tmp_path, '<geom name="ground" type="plane" size="20 20 0.1"/>')
    assert load_map(path).altitude_band_m == (4.5, 5.5)
    assert load_map(path, start_xyz=(1.0, 1.0, 0.6), goal_xyz=(3.0, 1.0, 0.6)).start_xyz == (1.0, 1.0, 0.6)
    with pytest.raises(MapError, match=r"the start altitude z = 0.4 m is below 0.5 m"):
        load_map(path, start_xyz=(1.0, 1.0, 0.4), goal_xyz=(3.0, 1.0, 0.6))
