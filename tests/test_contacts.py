"""Contact detection, counting and the divergence check, against MuJoCo's own lists.

``World.contacts`` reads ``mjData.contact`` through a compiled kernel; here every
answer is compared with a plain Python loop over *every* entry
``data.contact[:data.ncon]`` that decides "vehicle" from MuJoCo's body ids
(``model.geom_bodyid``), not from the world's geom table. The set-ups include
one with exactly one contact (a kernel that skips the first entry claims none),
contacts between two non-vehicle geoms (a free box on the ground: they must not
count), vehicle-ground contacts, and the closest pair at every position of the
list.

The plant's counting (substeps with a touch, the smallest clearance) is checked
against stepping an identical world by hand with the same loop, and its
collision-skipping shortcut against a plant that detects in every substep.
MuJoCo's warning counters end a flight as diverged (field notes: MuJoCo resets
mjData silently otherwise).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quadbug_mj.sim.dynamics import X
from quadbug_mj.maps.loading import load_map
from quadbug_mj.sim.plant import Plant, PlantDiverged
from quadbug_mj.sim.world import build_world

# MuJoCo's cylinder-box distance (its convex collider) is accurate to its
# tolerance (1e-6 by default); 1e-5 m leaves a factor 10.
DIST_TOL_M = 1e-5
# rotor3's disc: centre (0.23, 0, 0.03) in the body, radius 0.15: rim at x = 0.38
DISC_RIM_M = 0.38


def loop_contacts(world):
    """(touching, min distance, index of the closest) over every contact of mjData
    with exactly one geom on the vehicle body, by body ids: the plain reference."""
    m, d = world.model, world.data
    best, best_i = None, None
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        on_vehicle = (int(m.geom_bodyid[g1]) == world.vehicle_body_id) + \
                     (int(m.geom_bodyid[g2]) == world.vehicle_body_id)
        if on_vehicle == 1 and (best is None or c.dist < best):
            best, best_i = float(c.dist), i
    if best is None:
        return False, None, None
    return best <= 0.0, best, best_i


def assert_same_as_loop(world):
    touching, dist, index = loop_contacts(world)
    got = world.contacts()
    assert got[0] is touching
    if dist is None:
        assert got[1] is None
    else:
        assert got[1] == dist            # the same float, read from the same list
    assert world.touching() is touching
    return touching, dist, index


def box_map(tmp_path: Path) -> Path:
    path = tmp_path / "boxes.xml"
    path.write_text("""<mujoco>
      <worldbody>
        <geom name="ground" type="plane" size="20 20 0.1"/>
      </worldbody>
    </mujoco>""")
    return path


def add_ball(name, pos, radius):
    def edit(spec: mujoco.MjSpec) -> None:
        spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=list(pos),
                                size=[radius, 0, 0])
    return edit


def one_contact_world(tmp_path, gap_m, probe_m=0.1):
    """A ball in front of rotor3's disc rim, level with the disc (gap_m < 0:
    overlapping), nothing else near: with a 0.1 m probe only the disc is close
    enough (the arm's tip at x = 0.242 is 0.138 m farther back), and a
    sphere-cylinder pair gives one contact (a box-cylinder pair gives two)."""
    return build_world(load_map(box_map(tmp_path)), start_xyz=(0, 0, 5), sensor_range_m=0.4,
                       clearance_probe_m=probe_m,
                       edit_spec=add_ball("block", (DISC_RIM_M + gap_m + 0.05, 0.0, 5.03), 0.05))


@pytest.mark.parametrize("gap_m", [0.06, 0.0205, -0.013, -0.031])
def test_exactly_one_contact_is_counted(tmp_path, gap_m):
    world = one_contact_world(tmp_path, gap_m)
    d = world.data
    assert d.ncon == 1                    # the set-up: exactly one pair, the first entry
    block = world.model.geom("block").id
    disc = world.model.geom("vehicle/rotor3_disc").id
    assert sorted(int(g) for g in d.contact[0].geom) == sorted([block, disc])
    touching, dist, index = assert_same_as_loop(world)
    assert index == 0
    # the analytic distance: the box face is gap_m from the disc's rim
    assert dist == pytest.approx(gap_m, abs=DIST_TOL_M)
    assert touching is (gap_m <= 0)


def test_a_contact_beyond_the_probe_is_not_reported(tmp_path):
    world = one_contact_world(tmp_path, 0.12)   # 0.12 m > the 0.1 m probe
    assert world.data.ncon == 0
    assert world.contacts() == (False, None)


def scene(tmp_path, seed):
    """Posts and walls around the start, a loose box resting on the ground
    (box-ground contacts that are not the vehicle's), the vehicle low enough for
    the ground to be within the probe on some draws."""
    rng = np.random.default_rng(seed)

    def edit(spec: mujoco.MjSpec) -> None:
        for k in range(6):
            a = 2 * math.pi * k / 6 + rng.uniform(-0.3, 0.3)
            r = rng.uniform(0.45, 0.7)
            spec.worldbody.add_geom(name=f"post{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                    pos=[r * math.cos(a), r * math.sin(a), 1.0],
                                    size=[rng.uniform(0.03, 0.1), rng.uniform(0.03, 0.1), 1.0],
                                    euler=[0, 0, rng.uniform(0, math.pi)])
        loose = spec.worldbody.add_body(name="loose", pos=[3.0, 3.0, 0.099])
        loose.add_freejoint()
        loose.add_geom(name="loose_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1])

    return build_world(load_map(box_map(tmp_path)), start_xyz=(0, 0, 1.0), sensor_range_m=0.4,
                       edit_spec=edit, vehicle_radius_m=0.0)


def place(world, xyz, euler):
    from quadbug_mj.sim.dynamics import quat_from_euler
    world.qpos[:3] = xyz
    world.qpos[3:] = quat_from_euler(*euler)
    mujoco.mj_forward(world.model, world.data)


def test_contacts_equal_a_plain_loop_over_every_entry(tmp_path):
    """Many poses among posts, near the ground, beside a loose box: the world's
    answer equals the loop's at every pose; the set-up covers the closest pair
    as the vehicle's first entry and as a later one, and the loose box's
    touching contacts with the ground ahead of the vehicle's in the list
    (the one-contact test above has the vehicle's pair at index 0)."""
    positions_of_closest = set()
    touches = near_misses = with_foreign = 0
    for seed in range(3):
        world = scene(tmp_path, seed)
        rng = np.random.default_rng(100 + seed)
        m = world.model
        for _ in range(40):
            xyz = [rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35), rng.uniform(0.05, 0.5)]
            place(world, xyz, rng.uniform(-0.4, 0.4, 3))
            touching, dist, index = assert_same_as_loop(world)
            d = world.data
            foreign = [i for i in range(d.ncon)
                       if world.vehicle_body_id not in (m.geom_bodyid[d.contact[i].geom[0]],
                                                         m.geom_bodyid[d.contact[i].geom[1]])]
            with_foreign += bool(foreign)
            if index is not None:
                first_own = min(set(range(d.ncon)) - set(foreign))
                positions_of_closest.add("first" if index == first_own else "later")
                touches += touching
                near_misses += not touching
    # the set-up is what the docstring says: both orders, touches and near misses,
    # and the loose box's own (penetrating) contacts with the ground in the list
    assert positions_of_closest == {"first", "later"}
    assert touches > 5 and near_misses > 5
    assert with_foreign > 10


def test_foreign_contacts_alone_are_not_the_vehicles(tmp_path):
    """Only the loose box touches the ground (dist < 0): no vehicle contact in
    the list at all (the vehicle is 1 m above the 2 m posts)."""
    world = scene(tmp_path, 0)
    place(world, (0.0, 0.0, 3.0), (0.0, 0.0, 0.0))
    d, m = world.data, world.model
    # let the loose box settle on the ground: it stays in contact with it
    for _ in range(50):
        mujoco.mj_step(m, d)
    loose = m.geom("loose_box").id
    assert any(loose in (int(c.geom[0]), int(c.geom[1])) and c.dist <= 0 for c in d.contact[:d.ncon])
    assert d.ncon > 0
    touching, dist, _ = assert_same_as_loop(world)
    assert touching is False and dist is None       # contacts, none of them the vehicle's
    assert world.contacts() == (False, None)


def test_vehicle_on_the_ground_touches_it(tmp_path):
    world = scene(tmp_path, 1)
    place(world, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # the hub (half height 0.025) below the ground
    touching, dist, _ = assert_same_as_loop(world)
    assert touching is True
    assert dist == pytest.approx(-0.025, abs=DIST_TOL_M)   # the hub's bottom face


# -- the plant's counting -------------------------------------------------------

def world_and_plant(tmp_path, gap_m, probe_distance_m=None, name="a"):
    sub = tmp_path / name
    sub.mkdir()
    world = one_contact_world(sub, gap_m)
    plant = Plant(world.model, world.data, control_period_s=world.control_period_s,
                  prefix=world.vehicle_prefix, contact_probe=world.contacts,
                  probe_distance_m=probe_distance_m)
    return world, plant


def test_contact_count_and_clearance_equal_stepping_by_hand(tmp_path):
    """A vehicle drifting into the block at 0.5 m/s: the plant's count of substeps
    with a touch and its smallest clearance equal those of a hand loop of
    mj_step on an identical world, checked with the plain contact loop."""
    world, plant = world_and_plant(tmp_path, 0.03, name="plant")
    ref, _ = world_and_plant(tmp_path, 0.03, name="ref")
    for w in (world, ref):
        w.qvel[0] = 0.5
        mujoco.mj_forward(w.model, w.data)
    plant.begin_flight()
    thrusts = np.full(4, world.hover_thrust_n)
    count, clearance = 0, None
    for _ in range(10):
        plant.step_period(thrusts)
        ref.data.ctrl[ref.actuator_ids] = thrusts
        for _ in range(ref.substeps):
            mujoco.mj_step(ref.model, ref.data)
            touching, dist, _ = loop_contacts(ref)
            count += touching
            if dist is not None and (clearance is None or dist < clearance):
                clearance = dist
    assert world.substeps == 10
    np.testing.assert_array_equal(world.data.qpos, ref.data.qpos)   # the same flight
    assert count > 0 and plant.touched is True
    assert plant.contact_count == count
    assert plant.min_clearance_m == clearance
    assert clearance < 0


def test_begin_flight_forgets_the_last_flights_contacts(tmp_path):
    world, plant = world_and_plant(tmp_path, -0.02, name="touch")
    plant.step_period(np.full(4, world.hover_thrust_n))
    assert plant.touched and plant.contact_count == world.substeps and plant.min_clearance_m < 0
    plant.begin_flight()
    assert plant.touched is False and plant.contact_count == 0 and plant.min_clearance_m is None


@pytest.mark.parametrize("speed_mps", [0.0, 0.8, 2.5])
def test_skipping_detection_far_away_changes_nothing(tmp_path, speed_mps):
    """The plant skips collision detection in periods it proves contact-free
    (``probe_distance_m``); flying at the block from 0.6 m, the flight, the
    count and the clearance equal those of a plant that detects every substep."""
    runs = []
    for probe, name in ((0.1, "skip"), (None, "every")):
        world, plant = world_and_plant(tmp_path, 0.6, probe_distance_m=probe, name=f"{name}{speed_mps}")
        world.qvel[0] = speed_mps
        mujoco.mj_forward(world.model, world.data)
        plant.begin_flight()
        for _ in range(40):
            plant.step_period(np.full(4, world.hover_thrust_n))
        runs.append((world.data.qpos.copy(), plant.touched, plant.contact_count, plant.min_clearance_m))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1:] == runs[1][1:]
    if speed_mps > 2:
        assert runs[1][1] is True          # the fast one reaches the block within 0.8 s


def plant_at_rest(tmp_path, probe_distance_m, name):
    world, plant = world_and_plant(tmp_path, 5.0, probe_distance_m=probe_distance_m, name=name)
    return world, plant


# reach = (|v| + 0.5 |omega|) Ts + 2 g Ts^2 (Plant._provably_far's bound), Ts = 0.02 s
TS = 0.02


def reach_m(speed, spin):
    return (speed + 0.5 * spin) * TS + 2.0 * 9.81 * TS * TS


@pytest.mark.parametrize("speed, spin, distance, far", [
    (0.0, 0.0, None, True),                                   # nothing within a 0.1 m probe
    (1.0, 0.0, 2 * reach_m(1.0, 0.0) * 1.001, True),           # just beyond twice the reach
    (1.0, 0.0, 2 * reach_m(1.0, 0.0) * 0.999, False),          # just within
    (0.3, 4.0, 2 * reach_m(0.3, 4.0) * 1.001, True),
    (0.3, 4.0, 2 * reach_m(0.3, 4.0) * 0.999, False),
    (2.2, 0.0, None, False),                                   # 2 reach = 0.1037 > the 0.1 m probe
    (2.0, 0.0, None, True),                                    # 2 reach = 0.0957 < 0.1
    (0.0, 0.0, 2.0 * (0.0 * TS + 2.0 * 9.81 * TS * TS), False),  # exactly 2 reach: not less
])
def test_provably_far_is_the_documented_bound(tmp_path, speed, spin, distance, far):
    """Far means 2 reach < distance (or the probe distance when nothing is
    reported), with reach from the speed, the spin and 4 g (plant docstring)."""
    world, plant = plant_at_rest(tmp_path, 0.1, name=f"far{speed}{spin}{distance}")
    plant.qvel[:3] = [speed * 0.6, speed * 0.8, 0.0]
    plant.qvel[3:] = [spin * 0.48, spin * 0.64, spin * 0.6]   # |omega| = spin, all axes
    assert plant._provably_far(distance) is far
    # and without a probe distance nothing is ever proven far
    world2, plant2 = plant_at_rest(tmp_path, None, name=f"nofar{speed}{spin}{distance}")
    assert plant2._provably_far(distance) is False


# -- warnings: diverged, never a silent reset ------------------------------------

def test_new_warning_ends_the_period_as_diverged(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    world, plant = world_and_plant(tmp_path, 0.5, probe_distance_m=0.1, name="warn")
    thrusts = np.full(4, world.hover_thrust_n)
    plant.step_period(thrusts)                       # fine
    assert world.warnings() == {}
    world.data.qvel[0] = math.nan                    # MuJoCo flags and resets
    with pytest.raises(PlantDiverged, match="MuJoCo warned .*mjWARN_BADQVEL"):
        plant.step_period(thrusts)
    # MuJoCo's counter, read by name, equals the raw counter array
    expected = {mujoco.mjtWarning(i).name: int(n) for i, n in enumerate(world.data.warning.number) if n}
    assert world.warnings() == expected and "mjWARN_BADQVEL" in expected
    # the warning is now known: the next period (after MuJoCo's reset) is not a new one
    plant.step_period(thrusts)


def test_old_warnings_do_not_end_the_next_flight(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    world, plant = world_and_plant(tmp_path, 0.5, name="old")
    world.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number = 3
    plant.begin_flight()                              # takes the counters as they are
    plant.step_period(np.full(4, world.hover_thrust_n))
    world.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number = 4
    with pytest.raises(PlantDiverged, match="mjWARN_BADQACC"):
        plant.step_period(np.full(4, world.hover_thrust_n))


def test_set_state_takes_the_counters_as_they_are(tmp_path):
    world, plant = world_and_plant(tmp_path, 0.5, name="setstate")
    world.data.warning[int(mujoco.mjtWarning.mjWARN_CONTACTFULL)].number = 1
    x = np.zeros(12)
    x[6] = 5.0
    plant.set_state(x)
    plant.step_period(np.full(4, world.hover_thrust_n))   # no new warning: no raise


def test_far_is_judged_on_the_distance_at_the_end_of_the_period(tmp_path):
    """At hover thrust and level, the vehicle coasts at a constant 2.095 m/s
    toward the ball (no drag), so the rim distance falls linearly, 4.19 mm a
    substep. MuJoCo detects collisions at the start of each step, so the last
    of the period's 10 substeps reports the distance after 9 moves: 0.097 m,
    after 8 moves 0.1012 m (beyond the 0.1 m probe: no contact). Twice the
    reach is 0.0995 m: more than the end distance, so the next period is not
    provably far, even though nothing was within the probe before the last
    substep (a plant that judged on an earlier substep, or on "nothing seen",
    would call it far)."""
    speed = 2.095
    gap0 = 0.097 + speed * 0.018
    world, plant = world_and_plant(tmp_path, gap0, probe_distance_m=0.1, name="end")
    world.qvel[0] = speed
    mujoco.mj_forward(world.model, world.data)
    plant.begin_flight()
    plant.step_period(np.full(4, world.hover_thrust_n))
    _, end_distance = world.contacts()
    assert end_distance == pytest.approx(0.097, abs=1e-6)
    assert plant.min_clearance_m == end_distance       # the only substep with a contact
    assert 2 * reach_m(speed, 0.0) == pytest.approx(0.0995, abs=1e-4)
    assert plant._far is False


def test_plant_finds_the_vehicle_when_its_joint_is_not_the_first(tmp_path):
    """In the scene above the loose box's free joint comes first (joint 0): the
    plant finds the vehicle's by name and reads the vehicle's state."""
    world = scene(tmp_path, 2)
    assert world.model.jnt_qposadr[0] == 0 and world.qpos_adr == 7
    plant = Plant(world.model, world.data, control_period_s=world.control_period_s,
                  prefix=world.vehicle_prefix, contact_probe=world.contacts,
                  probe_distance_m=world.clearance_probe_m)
    np.testing.assert_array_equal(plant.qpos, world.qpos)
    assert plant.qpos_adr == world.qpos_adr and plant.qvel_adr == world.qvel_adr
    np.testing.assert_array_equal(plant.actuator_ids, world.actuator_ids)


def test_set_state_forgets_that_the_vehicle_was_far(tmp_path):
    """Periods at rest 0.6 m from the ball prove the vehicle far (collision
    detection skipped in all but the last substep); set_state then puts it
    0.02 m into the ball: the next period must detect in every substep, as the
    new state says nothing of the old distance."""
    world, plant = world_and_plant(tmp_path, 0.6, probe_distance_m=0.1, name="farthen")
    plant.begin_flight()
    thrusts = np.full(4, world.hover_thrust_n)
    for _ in range(3):
        plant.step_period(thrusts)
    assert plant._far is True and plant.contact_count == 0
    x = plant.state()
    x[X] += 0.62   # from a 0.6 m gap to 0.02 m of overlap
    plant.set_state(x)
    plant.step_period(thrusts)
    assert plant.contact_count == world.substeps   # touching in each of the 10 substeps


def test_a_plant_without_a_probe_steps_through_a_contact_and_records_none(tmp_path):
    """The probe is optional (a plant for the controller's tests): a vehicle
    overlapping the ball is still stepped by MuJoCo (it pushes the vehicle out),
    and no contact or clearance is recorded."""
    world = one_contact_world(tmp_path, -0.02)
    plant = Plant(world.model, world.data, control_period_s=world.control_period_s,
                  prefix=world.vehicle_prefix)
    assert world.contacts()[0] is True   # overlapping before the period
    plant.step_period(np.full(4, world.hover_thrust_n))
    assert plant.contact_count == 0 and plant.touched is False and plant.min_clearance_m is None
    assert world.data.ncon > 0


def test_a_probe_distance_without_a_probe_is_refused(tmp_path):
    world = one_contact_world(tmp_path, 0.5)
    with pytest.raises(ValueError, match="probe_distance_m needs a contact_probe"):
        Plant(world.model, world.data, control_period_s=world.control_period_s,
              prefix=world.vehicle_prefix, probe_distance_m=0.1)


def test_a_state_gone_non_finite_in_the_last_substep_ends_the_period_as_diverged(tmp_path, monkeypatch):
    """MuJoCo checks the state at the start of a step, so a NaN made by the last
    substep's integration would only be seen in the next period: the plant checks
    the altitude itself (here a NaN written into z after the last mj_step)."""
    import quadbug_mj.sim.plant as plant_module
    world, plant = world_and_plant(tmp_path, 0.5, name="nan")
    real = mujoco.mj_step

    end = world.data.time + world.control_period_s

    class NanAfterStep:
        def __getattr__(self, name):
            return getattr(mujoco, name)

        @staticmethod
        def mj_step(m, d, *n):
            real(m, d, *n)
            if d.time > end - 1e-9:   # after the period's last substep only
                d.qpos[world.qpos_adr + 2] = math.nan

    monkeypatch.setattr(plant_module, "mujoco", NanAfterStep())
    with pytest.raises(PlantDiverged, match="non-finite state"):
        plant.step_period(np.full(4, world.hover_thrust_n))


def test_the_rangefinders_are_read_in_the_last_substep(tmp_path):
    """Flying at 1 m/s toward a wall 0.5 m ahead, substep by substep (a
    per-substep disturbance hook that changes nothing): the plant computes the
    rangefinders only in a period's last substep, and its readings equal those of
    a twin world stepped by hand with every stage on (MuJoCo's sensors after
    mj_step are those of the state the step started from), exactly; an earlier
    substep's readings differ by the 2 mm flown in a substep."""
    from test_world import wall_map

    class Calm:  # the disturbance interface (quadbug_mj.disturbances), with no effect
        per_substep = True

        def before_period(self, model, time_s):
            pass

        def substep(self, model, thrusts_n, time_s):
            return thrusts_n

    worlds = []
    for name in ("plant", "hand"):
        (tmp_path / name).mkdir()
        w = build_world(load_map(wall_map(tmp_path / name, 0.5)), start_xyz=(0, 0, 5))
        w.qvel[0] = 1.0
        mujoco.mj_forward(w.model, w.data)
        worlds.append(w)
    world, ref = worlds
    plant = Plant(world.model, world.data, control_period_s=world.control_period_s,
                  prefix=world.vehicle_prefix, contact_probe=world.contacts,
                  probe_distance_m=world.clearance_probe_m)
    plant.disturbance = Calm()
    plant.begin_flight()
    adr = world.rangefinder_adr
    thrusts = np.full(4, world.hover_thrust_n)
    for _ in range(3):
        plant.step_period(thrusts)
        ref.data.ctrl[ref.actuator_ids] = thrusts
        for _ in range(ref.substeps):
            before = ref.data.sensordata[adr].copy()
            mujoco.mj_step(ref.model, ref.data)
        assert (ref.data.sensordata[adr] > 0).sum() >= 3
        np.testing.assert_array_equal(world.data.qpos, ref.data.qpos)
        np.testing.assert_array_equal(world.data.sensordata[adr], ref.data.sensordata[adr])
        assert np.abs(before - ref.data.sensordata[adr]).max() > 1e-3
