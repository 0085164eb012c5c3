"""The cone sensors (issue 8): layout from the MJCF, reach, nearest hit, thin poles.

Independent references: trigonometry of the ring (each ray's angle, origin and
its reach to the circle ``R + range``), the exact distance along a ray to a
plane wall, and a pole placed where the paper's single rays cannot see it.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quadbug_mj.sim.ir_ring import IrRing, default_sensor_range_m, ray_reach_m
from quadbug_mj.maps.loading import load_map
from quadbug_mj.sim.sensing import read_scan
from quadbug_mj.sim.vehicle import VEHICLE_XML
from quadbug_mj.sim.world import build_world

# closed-form ray-plane / ray-cylinder intersections in double precision; the
# site positions are written with 9 significant digits in quadrotor.xml
RAY_TOL_M = 1e-6


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(VEHICLE_XML))


def test_ring_numerics_and_rays_agree(model):
    ring = IrRing.from_model(model)
    n, k, h = ring.sensor_count, ring.rays_per_cone, ring.half_angle_deg
    assert (n, k, h, ring.default_range_m) == (32, 9, 12.0, 0.4)
    rangefinders = [i for i in range(model.nsensor) if model.sensor_type[i] == mujoco.mjtSensor.mjSENS_RANGEFINDER]
    assert len(ring.cone_sensor_ids) == n * (k - 1) and len(rangefinders) == n * k  # (+ the IMU block)
    want = np.linspace(-h, h, k)
    want = want[np.abs(want) > 1e-9]
    for i in range(n):
        axis_site = model.sensor_objid[ring.axis_sensor_ids[i]]
        a = 2 * math.pi * i / n
        np.testing.assert_allclose(model.site_pos[axis_site][:2], 0.38 * np.array([math.cos(a), math.sin(a)]),
                                   atol=RAY_TOL_M)
        mine = ring.cone_owner == i
        sites = model.sensor_objid[ring.cone_sensor_ids[mine]]
        # every ray of the cone leaves the axis site's point
        np.testing.assert_allclose(model.site_pos[sites], np.repeat(model.site_pos[axis_site][None], k - 1, 0),
                                   atol=1e-12)
        np.testing.assert_allclose(np.sort(np.degrees(ring.cone_delta_rad[mine])), want, atol=1e-7)


@pytest.mark.parametrize("range_m", [0.4, 0.25])
def test_every_ray_reaches_the_range_circle(tmp_path, range_m):
    world = build_world("paper-2", sensor_range_m=range_m, sensor_cones=True)
    m, d = world.model, world.data
    centre = d.xpos[world.vehicle_body_id][:2]
    ids = np.concatenate([world.rangefinder_ids, world.ir_ring.cone_sensor_ids])
    sites = m.sensor_objid[ids]
    ends = d.site_xpos[sites][:, :2] + m.sensor_cutoff[ids][:, None] * d.site_xmat[sites][:, [2, 5]]
    np.testing.assert_allclose(np.linalg.norm(ends - centre, axis=1), 0.38 + range_m, atol=RAY_TOL_M)
    assert np.all(m.sensor_cutoff[world.rangefinder_ids] == range_m)  # the axis: the range itself
    assert ray_reach_m(0.38, range_m, 0.0) == pytest.approx(range_m, abs=1e-15)


def wall_map(tmp_path: Path, face_x_m: float) -> Path:
    path = tmp_path / "wall.xml"
    path.write_text(f"""<mujoco><worldbody>
      <geom name="ground" type="plane" size="10 10 0.1"/>
      <geom name="wall" type="box" pos="{face_x_m + 0.5} 0 5" size="0.5 3 5"/>
    </worldbody></mujoco>""")
    return path


def test_a_cone_reports_its_nearest_hit(tmp_path):
    """Wall x = 0.5: the ray of sensor i at angle b = a_i + delta meets it at
    (0.5 - 0.38 cos a_i) / cos b from its origin; the sensor reports the least
    of those within each ray's reach, and that ray's direction."""
    face = 0.5
    world = build_world(load_map(wall_map(tmp_path, face)), start_xyz=(0, 0, 5), sensor_cones=True)
    scan = read_scan(world)
    ring = world.ir_ring
    deltas = np.radians(np.linspace(-12.0, 12.0, 9))
    seen = 0
    for i in range(32):
        a = 2 * math.pi * i / 32
        b = a + deltas
        with np.errstate(divide="ignore"):
            t = (face - 0.38 * math.cos(a)) / np.cos(b)
        ok = (np.cos(b) > 0) & (t > 0) & (t < ray_reach_m(0.38, 0.4, deltas))
        if ok.any():
            seen += 1
            j = int(np.argmin(np.where(ok, t, np.inf)))
            assert scan.distances_m[i] == pytest.approx(t[j], abs=RAY_TOL_M)
            np.testing.assert_allclose(scan.directions_xy[i], [math.cos(b[j]), math.sin(b[j])], atol=RAY_TOL_M)
            assert scan.points_xy[list(np.flatnonzero(scan.hit)).index(i)][0] == pytest.approx(face, abs=RAY_TOL_M)
        else:
            assert scan.distances_m[i] == math.inf
    assert seen == scan.hit.sum() and ring.has_cones
    # single rays: cos a > 0.5 / 0.78, sensors within 50.1 deg of +x (0..4, 28..31);
    # the cones' 12-deg edges see the wall from one sensor more on each side
    paper = read_scan(build_world(load_map(wall_map(tmp_path, face)), start_xyz=(0, 0, 5)))
    assert paper.hit.sum() == 9 and seen == 11


def pole_map(tmp_path: Path, xy, radius_m: float) -> Path:
    path = tmp_path / "pole.xml"
    path.write_text(f"""<mujoco><worldbody>
      <geom name="ground" type="plane" size="10 10 0.1"/>
      <geom name="pole" type="cylinder" pos="{xy[0]} {xy[1]} 5" size="{radius_m} 5"/>
    </worldbody></mujoco>""")
    return path


@pytest.mark.parametrize("radius_m", [0.02, 0.01])
def test_pole_midway_between_two_axes_near_the_edge_of_the_range_is_seen(tmp_path, radius_m):
    """A pole at 5.625 deg (midway between the axes of ir00 and ir01), its near
    side 0.37 m beyond the ring (the range is 0.4 m). The paper's single rays,
    7.5 cm apart there, miss it; the cones see it, and the hit lies on it."""
    ang = math.radians(360 / 64)
    centre = (0.38 + 0.37 + radius_m) * np.array([math.cos(ang), math.sin(ang)])
    path = pole_map(tmp_path, centre, radius_m)
    rays = read_scan(build_world(load_map(path), start_xyz=(0, 0, 5)))
    assert not rays.hit.any()
    scan = read_scan(build_world(load_map(path), start_xyz=(0, 0, 5), sensor_cones=True))
    assert scan.hit.any()
    for p in scan.points_xy:
        assert np.linalg.norm(p - centre) == pytest.approx(radius_m, abs=RAY_TOL_M)


def gap_between_rays_m(world, radius_m: float) -> float:
    """Largest gap between neighbouring rays where they cross the circle of
    ``radius_m`` about the vehicle centre (rays that reach it)."""
    m, d = world.model, world.data
    ids = np.concatenate([world.rangefinder_ids, world.ir_ring.cone_sensor_ids])
    sites = m.sensor_objid[ids]
    o = d.site_xpos[sites][:, :2] - d.xpos[world.vehicle_body_id][:2]
    u = d.site_xmat[sites][:, [2, 5]]
    b = (o * u).sum(1)
    t = -b + np.sqrt(b * b - (o * o).sum(1) + radius_m ** 2)
    p = o + t[:, None] * u
    ang = np.sort(np.arctan2(p[:, 1], p[:, 0]))
    return float((np.diff(np.append(ang, ang[0] + 2 * math.pi)) * radius_m).max())


def test_gaps_between_rays_are_as_documented():
    """The MJCF's comment: <= 2.1 cm from 0.25 m to the range beyond the ring,
    <= 4.1 cm from 0.15 m (so a pole of 2 cm radius is seen there); single
    rays leave 9-15 cm."""
    cones = build_world("paper-2", sensor_cones=True)
    rays = build_world("paper-2")
    for beyond in np.linspace(0.25, 0.4, 7):
        assert gap_between_rays_m(cones, 0.38 + beyond) <= 0.0215
    for beyond in np.linspace(0.15, 0.4, 11):
        assert gap_between_rays_m(cones, 0.38 + beyond) <= 0.0415
    assert gap_between_rays_m(rays, 0.38 + 0.15) > 0.09


def test_plain_map_takes_the_vehicles_range(tmp_path):
    assert default_sensor_range_m() == 0.4
    spec = load_map(wall_map(tmp_path, 3.0))
    assert spec.sensor_range_m is None
    assert build_world(spec, start_xyz=(0, 0, 5)).sensor_range_m == 0.4
    assert build_world(spec, start_xyz=(0, 0, 5), sensor_range_m=0.3).sensor_range_m == 0.3


def test_plain_map_flies_from_the_command_line(tmp_path):
    """A map with static geoms and no custom elements, --start and --goal: it
    flies on the paper's defaults and reaches (README, "A plain map")."""
    path = tmp_path / "plain.xml"
    path.write_text("""<mujoco model="plain"><worldbody>
      <geom name="floor" type="plane" size="6 6 0.1"/>
      <geom name="block" type="box" pos="3 3 5" size="0.6 0.6 5"/>
    </worldbody></mujoco>""")
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "quadbug_mj", "fly", str(path), "--start", "1", "1", "5",
                           "--goal", "5", "5", "5", "--no-video", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    import json

    d = json.loads((out / "result.json").read_text())
    assert d["outcome"] == "reached" and d["contacts"] == 0
    assert d["sensor_range_m"] == 0.4 and d["sensor_cones"] is True and d["rays_per_period"] == 288
    assert d["final_error_m"] < 0.01


@pytest.mark.parametrize("cones", [False, True])
def test_skipped_rays_would_have_seen_nothing(tmp_path, cones):
    """The plant skips casting when rays_needed proves nothing within reach:
    along a line toward a wall (and past it, tilted), wherever the gate says
    "not needed", the rays cast anyway (mj_forward) hit nothing; and the gate
    does let them be cast before the wall comes into range."""
    from quadbug_mj.sim.sensing import RAY_GATE_MARGIN_M, rays_needed

    face = 2.0
    world = build_world(load_map(wall_map(tmp_path, face)), start_xyz=(0, 0, 5), sensor_cones=cones)
    skipped = needed = 0
    for x in np.linspace(0.0, 1.5, 61):
        for tilt in (0.0, 0.3):
            world.qpos[:3] = (x, 0.2, 5.0)
            world.qpos[3:7] = (math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0)
            mujoco.mj_forward(world.model, world.data)
            gate = rays_needed(world)
            world.rays_skipped = False  # read what the rays see
            hits = read_scan(world).hit.any()
            if not gate:
                skipped += 1
                assert not hits, (x, tilt)
            else:
                needed += 1
            # the gate's reach: ring + range + margin from the centre to the wall face
            assert gate == (face - x < 0.38 + 0.4 + RAY_GATE_MARGIN_M + 1e-9)
    assert skipped > 20 and needed > 20


# --- what IrRing.from_model refuses (a vehicle MJCF edited by hand or by a generator) ---

VEHICLE_TEXT = Path(VEHICLE_XML).read_text()


def _numeric_line(name: str) -> str:
    line = next(ln for ln in VEHICLE_TEXT.splitlines() if f'<numeric name="{name}"' in ln)
    return line.strip()


def vehicle_with(numerics: dict[str, str] | None = None, replace: dict[str, str] | None = None,
                 drop_rangefinders: tuple[str, ...] = (), cones: bool = True) -> mujoco.MjModel:
    """The vehicle MJCF with some ring numerics set, some text replaced, some
    rangefinders removed, with ``cones=False`` every cone ray's rangefinder (the
    paper's single-ray ring; the file has no includes: the edited text compiles alone)."""
    text = VEHICLE_TEXT
    for name, data in (numerics or {}).items():
        old = _numeric_line(name)
        assert old in text
        text = text.replace(old, f'<numeric name="{name}" data="{data}"/>')
    for old, new in (replace or {}).items():
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    for name in drop_rangefinders:
        old = f'<rangefinder name="{name}" site="{name}" cutoff="0.4"/>'
        assert text.count(old) == 1, name
        text = text.replace(old, "")
    if not cones:
        text, removed = re.subn(r'<rangefinder name="ir\d\d_r\d+"[^>]*/>', "", text)
        assert removed == 32 * 8, removed
    return mujoco.MjModel.from_xml_string(text)


@pytest.mark.parametrize("numerics", [
    {"ir_sensor_count": "0"},          # no sensor at all
    {"ir_rays_per_cone": "0"},         # a cone sampled by no ray
    {"ir_ring_radius": "-0.01"},       # a ring of negative radius
    {"ir_cone_half_angle": "-1"},      # a negative half-angle
    {"ir_cone_half_angle": "90"},      # a cone as wide as a half-plane: its edge rays never leave the ring
    {"ir_cone_half_angle": "135"},     # wider still: past the half-plane, not only at it
    {"ir_range": "0"},                 # a sensor that sees nothing
    {"ir_range": "-0.4"},              # a negative range: below the bound, not only at it
])
def test_ring_numerics_out_of_range_are_refused(numerics):
    with pytest.raises(ValueError, match="vehicle ring numerics out of range") as exc:
        IrRing.from_model(vehicle_with(numerics))
    name, value = next(iter(numerics.items()))
    assert f"{name}={value}" in str(exc.value) or f"{name}={float(value)}" in str(exc.value)


def test_ring_numerics_at_the_edges_of_their_ranges_are_accepted():
    """The bounds are the documented ones: one sensor, one ray, a ring of radius
    0 and a half-angle just under 90 deg are legal (the cones of the file, at
    12 deg, stay inside 89.5)."""
    ring = IrRing.from_model(vehicle_with({"ir_sensor_count": "1", "ir_rays_per_cone": "1",
                                           "ir_ring_radius": "0", "ir_cone_half_angle": "89.5"}))
    assert (ring.sensor_count, ring.rays_per_cone, ring.ring_radius_m, ring.half_angle_deg) == (1, 1, 0.0, 89.5)
    # one sensor: its axis and the 8 extra rays of its own cone, none of the other 31's
    assert len(ring.axis_sensor_ids) == 1 and len(ring.cone_sensor_ids) == 8
    assert (ring.cone_owner == 0).all()


def test_a_single_ray_ring_may_have_a_zero_half_angle():
    """The half-angle's lower bound is legal: the paper's ring (one ray a sensor, the
    cones' 256 rangefinders removed) with ir_rays_per_cone = 1 and a half-angle of
    exactly 0 deg is read, its 32 axis rays and no cone ray; -1 deg is refused
    (test_ring_numerics_out_of_range_are_refused)."""
    ring = IrRing.from_model(vehicle_with({"ir_rays_per_cone": "1", "ir_cone_half_angle": "0"}, cones=False))
    assert (ring.sensor_count, ring.rays_per_cone, ring.half_angle_deg) == (32, 1, 0.0)
    assert not ring.has_cones and ring.ray_count == 32 and ring.cone_delta_rad.size == 0


def test_fewer_sensors_than_the_file_has_take_only_their_own_rays():
    """ir_sensor_count = 16 on a file of 32 cones: sensors 0-15 with their 16 x 8
    cone rays; the rays of ir16..ir31 (axis and cone) are not the ring's."""
    model = vehicle_with({"ir_sensor_count": "16"})
    ring = IrRing.from_model(model)
    assert ring.sensor_count == 16 and ring.ray_count == 16 * 9
    names = [model.sensor(int(s)).name for s in ring.axis_sensor_ids]
    assert names == [f"ir{i:02d}" for i in range(16)]
    assert sorted(set(ring.cone_owner.tolist())) == list(range(16))
    assert all(model.sensor(int(s)).name.startswith(f"ir{o:02d}_r")
               for s, o in zip(ring.cone_sensor_ids, ring.cone_owner))


def test_a_missing_axis_rangefinder_is_named():
    with pytest.raises(ValueError, match=r"lacks the axis rangefinders \['ir05'\]; regenerate") as exc:
        IrRing.from_model(vehicle_with(drop_rangefinders=("ir05",)))
    assert "..." not in str(exc.value)
    # four missing: all four named, nothing more to say
    with pytest.raises(ValueError) as exc:
        IrRing.from_model(vehicle_with(drop_rangefinders=("ir03", "ir07", "ir11", "ir20")))
    assert "['ir03', 'ir07', 'ir11', 'ir20']; regenerate" in str(exc.value)
    # five missing: the first four named, and "..." for the rest
    with pytest.raises(ValueError) as exc:
        IrRing.from_model(vehicle_with(drop_rangefinders=("ir03", "ir07", "ir11", "ir20", "ir30")))
    msg = str(exc.value)
    assert "['ir03', 'ir07', 'ir11', 'ir20']...;" in msg and "ir30" not in msg


def test_a_missing_numeric_is_named():
    text = VEHICLE_TEXT.replace(_numeric_line("ir_rays_per_cone"), "")
    with pytest.raises(ValueError, match="no numeric 'ir_rays_per_cone'"):
        IrRing.from_model(mujoco.MjModel.from_xml_string(text))


def test_cone_ray_angles_have_the_sign_of_the_files_zaxis(model):
    """ir00's axis is +x; its ray r1 points at (cos 12, -sin 12) in the file:
    -12 deg (clockwise); r8 at +12 deg."""
    ring = IrRing.from_model(model)
    by_name = {model.sensor(int(s)).name: d for s, d in zip(ring.cone_sensor_ids, ring.cone_delta_rad)}
    assert by_name["ir00_r1"] == pytest.approx(math.radians(-12), abs=1e-8)  # 12 significant digits in the file
    assert by_name["ir00_r8"] == pytest.approx(math.radians(12), abs=1e-8)


@pytest.mark.parametrize("half_deg", ["11.99", "6"])
def test_cones_wider_than_the_half_angle_are_refused(half_deg):
    """The file's rays reach 12 deg from their axes: a half-angle of 11.99 deg
    (0.01 deg = 1.7e-4 rad over, far beyond the 1e-6 rad the 9-12 digit file
    allows) or 6 deg is a stale ring."""
    with pytest.raises(ValueError, match=r"leaves its axis by 12.00 deg, more than ir_cone_half_angle"):
        IrRing.from_model(vehicle_with({"ir_cone_half_angle": half_deg}))
    # exactly 12 is the file's own (the rays at +-12 deg to 1e-9 rad)
    assert IrRing.from_model(vehicle_with({"ir_cone_half_angle": "12"})).half_angle_deg == 12.0


@pytest.mark.parametrize("ray, zaxis", [
    # ir00_r1 swung from -12 to -20 deg (clockwise), the other rays as they were
    ("ir00_r1", f"{math.cos(math.radians(-20)):.12f} {math.sin(math.radians(-20)):.12f} 0"),
    # ir31_r8 swung from +12 to +20 deg about ir31's axis at -11.25 deg
    ("ir31_r8", f"{math.cos(math.radians(8.75)):.12f} {math.sin(math.radians(8.75)):.12f} 0"),
])
def test_one_ray_outside_its_cone_on_either_side_is_refused(ray, zaxis):
    line = next(ln for ln in VEHICLE_TEXT.splitlines() if f'<site name="{ray}"' in ln).strip()
    old_zaxis = line.split('zaxis="')[1].split('"')[0]
    with pytest.raises(ValueError, match=r"leaves its axis by 20.00 deg, more than ir_cone_half_angle = 12.0"):
        IrRing.from_model(vehicle_with(replace={line: line.replace(old_zaxis, zaxis)}))


def test_the_ring_numerics_are_found_first_in_custom_too():
    """The look-up by name takes any numeric id, the first (id 0) included: the ring's
    block moved to the head of <custom> reads the same ring."""
    block = "\n".join(_numeric_line(n) for n in ("ir_sensor_count", "ir_ring_radius", "ir_cone_half_angle",
                                                  "ir_rays_per_cone", "ir_range"))
    text = VEHICLE_TEXT
    for n in ("ir_sensor_count", "ir_ring_radius", "ir_cone_half_angle", "ir_rays_per_cone", "ir_range"):
        text = text.replace(_numeric_line(n), "")
    assert text.count("<custom>") == 1
    model = mujoco.MjModel.from_xml_string(text.replace("<custom>", "<custom>" + block))
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "ir_sensor_count") == 0
    ring = IrRing.from_model(model)
    assert (ring.sensor_count, ring.rays_per_cone, ring.half_angle_deg, ring.default_range_m) == (32, 9, 12.0, 0.4)


def test_a_ring_without_its_cone_rays_says_so():
    """Sensors with no cone rays (the single-ray build of the paper): has_cones is False
    and a ray is cast per sensor; with them, 9 per sensor."""
    single = build_world("paper-2").ir_ring
    assert not single.has_cones and single.ray_count == 32
    cones = build_world("paper-2", sensor_cones=True).ir_ring
    assert cones.has_cones and cones.ray_count == 32 * 9
