"""The Gymnasium and dm_env environments of the navigation task.

Oracles: Gymnasium's own env_checker; a second episode of the same seed; the flight
``quadbug fly`` flies with the same planner on the map ``quadbug generate`` writes
(bit for bit); a fresh environment reset with the seed the vector environment drew;
Newton's law for raw full thrust; the BARN formula worked by hand; the reward summed
by hand from the flight's own records."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import dm_env  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import quadbug_mj.envs  # noqa: E402,F401  (registers the ids)
from quadbug_mj.cli import main  # noqa: E402
from quadbug_mj.disturbances.settings import settings_from_options  # noqa: E402
from quadbug_mj.envs import (DISTURBED_WORLD, ENV_IDS, NavigateDmEnv, NavigateEnv, PlannerPolicy,  # noqa: E402
                             RewardSettings, TaskSettings, barn_score)
from quadbug_mj.mission import MissionSettings, fly_mission  # noqa: E402
from quadbug_mj.sim.dynamics import DX, DY, X, Y, Z  # noqa: E402


def _episode(env, seed, policy=None, limit=10_000):
    """Every (obs, reward, terminated, truncated, info) of one episode."""
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, info)]
    for _ in range(limit):
        action = policy(obs, info) if policy is not None else np.array([0.8, -0.3], np.float32)
        obs, r, term, trunc, info = env.step(action)
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            break
    return out


def _assert_invariants(steps, env):
    """Every observation inside its space, float32; rewards finite; one end, at the end."""
    for obs, r, term, trunc, _ in steps:
        assert env.observation_space.contains(obs), obs
        assert all(v.dtype == np.float32 for v in obs.values())
        assert math.isfinite(r)
    ends = [i for i, s in enumerate(steps) if s[2] or s[3]]
    assert ends == [len(steps) - 1]


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_passes_on_every_registered_id(env_id):
    env = gym.make(env_id, max_time_s=2.0)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_check_env_passes_with_rendering_and_every_action():
    for action in ("velocity", "waypoint", "reference", "rotors"):
        env = gym.make("quadbug/Navigate-Boxes-v0", action=action, max_time_s=1.0,
                       render_mode="rgb_array" if action == "velocity" else None)
        check_env(env.unwrapped, skip_render_check=action != "velocity")
        env.close()
    env = gym.make("quadbug/Navigate-v0", render_mode="rgb_array", width=320, height=240)
    env.reset(seed=4)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 10  # a picture, not a fill
    env.close()


def test_the_same_seed_replays_bit_for_bit_and_another_differs():
    """A whole episode (cut at 3 s) twice at seed 11 in the disturbed world: the same
    observations, rewards and infos; seed 12 another map and another wind."""
    make = lambda: gym.make("quadbug/Navigate-Disturbed-v0", max_time_s=3.0)  # noqa: E731
    a, b, c = make(), make(), make()
    ea, eb, ec = _episode(a, 11), _episode(b, 11), _episode(c, 12)
    _assert_invariants(ea, a)
    assert len(ea) == len(eb) == 151 and ea[-1][3] and ea[-1][4]["outcome"] == "timeout"
    for (o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2) in zip(ea, eb):
        assert all(np.array_equal(o1[k], o2[k]) for k in o1) and r1 == r2 and (t1, u1) == (t2, u2)
        assert i1.keys() == i2.keys() and all(np.array_equal(i1["scan"][k], i2["scan"][k]) for k in i1["scan"])
        assert i1["time_s"] == i2["time_s"] and np.array_equal(i1["position_xy"], i2["position_xy"])
    assert ea[0][4]["map"] != ec[0][4]["map"]
    assert not np.array_equal(ea[50][0]["velocity"], ec[50][0]["velocity"])  # another wind, another start
    # reset() without a seed continues from the seeded generator: the same next map
    assert a.reset()[1]["map"] == b.reset()[1]["map"]
    for e in (a, b, c):
        e.close()


def test_the_same_seed_replays_in_the_calm_world_after_other_episodes():
    env = gym.make("quadbug/Navigate-Forest-v0", max_time_s=1.0)
    first = _episode(env, 5)
    _episode(env, 6)
    again = _episode(env, 5)
    assert all(np.array_equal(x[0]["goal"], y[0]["goal"]) and x[1] == y[1] for x, y in zip(first, again))
    env.close()


def test_a_wrapped_bug2_flies_as_quadbug_fly_on_the_generated_map(tmp_path):
    """Map boxes-0005 written by 'quadbug generate', flown by 'quadbug fly --planner
    bug2': the same true trajectory, inputs and verdict as Bug2 as a policy through
    the environment at seed 5."""
    path = tmp_path / "boxes-0005.xml"
    assert main(["generate", "boxes", "--seed", "5", "--out", str(path)]) == 0
    assert main(["fly", str(path), "--planner", "bug2", "--no-video", "--out", str(tmp_path / "f"), "-q"]) == 0
    series = np.load(tmp_path / "f" / "series.npz")
    env = gym.make("quadbug/Navigate-Boxes-v0", action="reference")
    steps = _episode(env, 5, PlannerPolicy("bug2"))
    _assert_invariants(steps, env)
    r = env.unwrapped.result
    assert steps[-1][4]["outcome"] == r.outcome.value == "reached" and steps[-1][2]
    np.testing.assert_array_equal(r.states, series["series/state"])
    np.testing.assert_array_equal(r.inputs, series["series/inputs"])
    assert len(steps) - 1 == len(r.states)  # one step a control period
    env.close()


def test_a_wrapped_online_bug2_flies_as_fly_mission_in_the_disturbed_world():
    env = gym.make("quadbug/Navigate-Forest-Disturbed-v0", action="reference")
    steps = _episode(env, 7, PlannerPolicy("online-bug2"))
    r_env = env.unwrapped.result
    mission = env.unwrapped.task.mission
    r = fly_mission(mission.map_spec.path, MissionSettings(planner="online-bug2",
                                                           disturbances=settings_from_options(seed=7, **DISTURBED_WORLD)))
    assert r.outcome is r_env.outcome and r.message == r_env.message
    np.testing.assert_array_equal(r.states, r_env.states)
    np.testing.assert_array_equal(r.extra["disturbance_series"]["estimate"], r_env.extra["disturbance_series"]["estimate"])
    # the observation is the estimate the planner flew on, not the truth
    k = 100
    est = r.extra["disturbance_series"]["estimate"][k]
    np.testing.assert_array_equal(steps[k][0]["goal"], (mission.goal_xyz - est[[X, Y, Z]]).astype(np.float32))
    assert not np.array_equal(est[[X, Y]], r.states[k, [X, Y]])
    env.close()


#: rooms-0034: the goal in a closed room (the map's truth: unreachable, not marginal)
SEED_CLOSED_ROOM = 34


def test_an_unreachable_goal_proven_by_the_wrapped_planner_terminates_and_is_rewarded_by_the_truth():
    """rooms-0034, a closed room: Bug2's verdict through the environment ends the
    episode terminated with the success reward, the truth agreeing; a false verdict
    (claimed at once on a reachable map) costs the contact weight."""
    rw = RewardSettings(progress=0.0, clearance=0.0, success=3.25, contact=1.5)
    env = NavigateEnv(settings=TaskSettings(family="rooms", action="reference", reward=rw))
    steps = _episode(env, SEED_CLOSED_ROOM, PlannerPolicy("bug2"))
    last = steps[-1]
    assert not steps[0][4]["reachable"]
    assert last[4]["outcome"] == "unreachable" and last[2] and not last[3]
    assert last[1] == pytest.approx(3.25)
    assert last[4]["barn_score"] is None
    obs, info = env.reset(seed=3)  # rooms-0003: reachable
    assert info["reachable"]
    obs, r, term, trunc, info = env.step({"reference_xy": np.tile(info["position_xy"], (20, 1)), "unreachable": 1})
    assert term and info["outcome"] == "unreachable" and r == pytest.approx(-1.5)
    assert info["message"] == "the planner 'policy' declared the goal unreachable"
    env.close()


def test_the_reward_is_the_sum_of_its_terms_from_the_flights_own_records():
    """Non-default weights; the progress terms telescope to progress x (d_0 - d_end) on
    the true positions, the clearance term counts the periods whose nearest reading was
    under 0.05 m, and the arrival adds the success weight."""
    rw = RewardSettings(progress=2.5, clearance=0.3, success=7.5, contact=4.0)
    env = NavigateEnv(settings=TaskSettings(family="forest", action="reference", reward=rw))
    steps = _episode(env, 7, PlannerPolicy("bug2"))
    r = env.result
    assert r.outcome.value == "reached"
    goal = np.asarray(steps[0][4]["goal_xy"].tolist() + [env.task.mission.goal_xyz[2]])
    d0 = np.linalg.norm(r.states[0, [X, Y, Z]] - goal)
    d_end = np.linalg.norm(r.final_position - goal)
    scans = r.extra["planner_series"]["scan_m"]  # -1: no hit
    close = int(((scans >= 0) & (scans < 0.05)).any(axis=1)[1:].sum())  # the periods after a step
    expected = 2.5 * (d0 - d_end) - 0.3 * close + 7.5
    assert sum(s[1] for s in steps) == pytest.approx(expected, abs=1e-9)
    b = steps[-1][4]["barn_score"]
    t_opt = env.task.truth.shortest_path_m / env.task.mission.planner_settings.effective_speed_mps
    assert b == pytest.approx(t_opt / min(max(r.sim_time_s, 2 * t_opt), 8 * t_opt))
    env.close()


def test_barn_score_worked_by_hand():
    assert barn_score(True, 10.0, 4.0) == pytest.approx(0.4)     # inside [2, 8] x optimal
    assert barn_score(True, 5.0, 4.0) == pytest.approx(0.5)      # faster than 2x: clipped at 0.5
    assert barn_score(True, 40.0, 4.0) == pytest.approx(0.125)   # slower than 8x: 1/8
    assert barn_score(False, 10.0, 4.0) == 0.0


def test_full_raw_thrust_lifts_the_vehicle_as_newton_says():
    """action "rotors" at +1: every rotor at its maximum; over 0.1 s from hover the
    height rises by (4 T_max / m - g) t^2 / 2 (drag at under 1 m/s and the rotor
    time constant are a few per cent of it: 10 %)."""
    env = NavigateEnv(settings=TaskSettings(family="boxes", action="rotors"))
    obs, info = env.reset(seed=2)
    p = env.task.mission.plant.params
    z0 = env.task.mission.plant.state()[Z]
    for _ in range(5):
        obs, *_ = env.step(np.ones(4, np.float32))
    dz = env.task.mission.plant.state()[Z] - z0
    a = 4 * p.thrust_max_n / p.mass_kg - p.gravity_mps2
    assert dz == pytest.approx(0.5 * a * 0.1 ** 2, rel=0.10)
    env.close()


def test_a_velocity_command_is_flown_at_its_speed():
    """[0, 0.6] from paper-1's start toward its goal (the first 2 s: nothing in range):
    the vehicle settles at 0.6 of the mission's speed along y (5 %: the controller's
    lag behind a ramp is a steady offset, not a speed error)."""
    env = NavigateEnv(settings=TaskSettings(map="paper-1", action="velocity"))
    env.reset(seed=0)
    for _ in range(100):
        obs, r, term, trunc, info = env.step(np.array([0.0, 0.6], np.float32))
        assert (obs["ranges"] == np.float32(env.task.range_m)).all()  # open air
    speed = env.task.mission.planner_settings.effective_speed_mps
    v = env.task.mission.plant.state()[[DX, DY]]
    assert v[1] == pytest.approx(0.6 * speed, rel=0.05) and abs(v[0]) < 0.01 * speed
    env.close()


def test_vector_environments_of_four_autoreset_on_the_next_step():
    """SyncVectorEnv and AsyncVectorEnv of 4 (Gymnasium's NEXT_STEP autoreset): the step
    after an episode ends returns the next episode's first observation, reward 0, and
    it is the observation a fresh environment gives at the seed the vector env drew."""
    for mode in ("sync", "async"):
        envs = gym.make_vec("quadbug/Navigate-v0", num_envs=4, vectorization_mode=mode,
                            max_time_s=0.2)
        obs, info = envs.reset(seed=[1, 2, 3, 4])
        assert obs["ranges"].shape == (4, 32) and list(info["map"]) == ["forest-0001", "city-0002", "rooms-0003",
                                                                          "boxes-0004"]
        for k in range(10):
            obs, r, term, trunc, info = envs.step(np.zeros((4, 2), np.float32))
        assert trunc.all() and not term.any()
        obs2, r2, term2, trunc2, info2 = envs.step(np.zeros((4, 2), np.float32))
        assert (r2 == 0).all() and not trunc2.any() and not term2.any()
        # env 0's next seed is the first draw of its generator seeded with 1
        fresh = NavigateEnv(max_time_s=0.2)
        fresh.reset(seed=1)
        o, i = fresh.reset()
        assert i["map"] == info2["map"][0]
        np.testing.assert_array_equal(o["goal"], obs2["goal"][0])
        fresh.close()
        envs.close()


def test_dm_env_gives_specs_timesteps_and_discounts():
    env = NavigateDmEnv(family="boxes", action="reference", seed=5)
    spec = env.observation_spec()
    ts = env.reset()
    assert ts.first() and ts.reward is None
    for k, v in ts.observation.items():
        spec[k].validate(v)
    policy = PlannerPolicy("bug2")
    info = env.info
    n = 0
    while not ts.last():
        ts = env.step(policy(ts.observation, info))
        info = env.info
        n += 1
        assert ts.discount == (0.0 if ts.last() else 1.0)
    assert info["outcome"] == "reached" and n == len(env.result.states)
    assert env.step(None).first()  # a step after the last resets, as dm_env asks
    # a cut at the time limit is a truncation: discount 1
    cut = NavigateDmEnv(family="boxes", seed=5, max_time_s=0.1)
    ts = cut.reset()
    while not ts.last():
        ts = cut.step(np.zeros(2, np.float32))
    assert ts.discount == 1.0 and cut.info["outcome"] == "timeout"
    assert cut.step(np.zeros(2, np.float32)).first()  # after a truncation too, a step resets
    assert isinstance(env.action_spec()["unreachable"], dm_env.specs.DiscreteArray)
    for e in (env, cut):
        e.close()


@pytest.mark.parametrize("kwargs, error, fragment", [
    (dict(family="lava"), ValueError, "family 'lava' is not one of"),
    (dict(world="stormy"), ValueError, "world 'stormy' is not one of calm, disturbed"),
    (dict(action="jump"), ValueError, "action 'jump' is not one of velocity"),
    (dict(render_mode="human"), ValueError, "render_mode 'human' is not one of"),
    (dict(reward=RewardSettings(progress=1.0), mission=3), ValueError, "mission must be a MissionSettings"),
    (dict(max_time_s=-1.0), ValueError, "max_time_s (--seconds) must be a positive number"),
    (dict(map="no/such/map.xml"), ValueError, "no/such/map.xml"),
])
def test_bad_settings_are_named_before_any_flight(kwargs, error, fragment):
    with pytest.raises(error, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        NavigateEnv(**kwargs)


def test_rendering_without_an_opengl_backend_is_refused_with_the_fix():
    """MUJOCO_GL naming a backend whose library is missing (OSMesa, here): rgb_array
    rendering is refused at construction with the install hint, and an environment
    that does not render still flies."""
    import ctypes.util
    import os
    import subprocess
    import sys
    if ctypes.util.find_library("OSMesa") is not None:
        pytest.skip("OSMesa is installed here: not a missing backend")
    code = ("from quadbug_mj.errors import RenderError\n"
            "from quadbug_mj.envs import NavigateEnv\n"
            "try:\n    NavigateEnv(render_mode='rgb_array')\nexcept RenderError as e:\n    print('refused:', e)\n"
            "env = NavigateEnv(family='boxes', max_time_s=0.1)\nenv.reset(seed=1)\n"
            "print('flew:', env.step([0.0, 0.0])[4]['time_s'])\n")
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"} | {"MUJOCO_GL": "osmesa"}
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    refused = p.stdout.splitlines()[0]
    for fragment in ("refused: MuJoCo cannot render (MUJOCO_GL=osmesa)", "libegl1", "render_mode=None"):
        assert fragment in refused
    assert p.stdout.splitlines()[1] == "flew: 0.02"


def test_bad_actions_and_calls_out_of_order_are_named():
    with pytest.raises(ValueError, match="RewardSettings.success must be a finite number >= 0"):
        RewardSettings(success=-1.0)
    env = NavigateEnv(family="boxes", max_time_s=0.04)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinity"):
        env.step(np.array([np.nan, 0.0]))
    env.step(np.zeros(2))
    d_before = env.task._true_distance()
    obs, r, term, trunc, info = env.step(np.zeros(2))
    assert trunc and not term and info["outcome"] == "timeout"
    # a cut flight earns its progress only: no end term
    assert r == pytest.approx(1.0 * (d_before - env.task._true_distance()), abs=1e-12)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="seed must be a whole number >= 0"):
        env.task.reset(-1)
    env.close()
    ref_env = NavigateEnv(family="boxes", action="reference")
    ref_env.reset(seed=0)
    with pytest.raises(ValueError, match=r"reference_xy must be 20 x 2 finite positions, got shape \(3, 2\)"):
        ref_env.step({"reference_xy": np.zeros((3, 2)), "unreachable": 0})
    ref_env.close()


def test_the_environments_worlds_are_the_commands_worlds():
    """"disturbed" is DISTURBED_WORLD through the options' builder, a named world its
    file, each with the reset's seed: what `quadbug fly --world NAME --seed N` flies."""
    from quadbug_mj.disturbances.settings import WORLDS as NAMED
    from quadbug_mj.disturbances.settings import settings_from_options
    from quadbug_mj.envs.task import WORLDS as TASK_WORLDS
    assert set(NAMED) <= set(TASK_WORLDS)
    env = NavigateEnv(family="boxes", world="disturbed")
    env.reset(seed=6)
    assert env.unwrapped.task.mission.settings.disturbances == settings_from_options(seed=6, **DISTURBED_WORLD)
    env.close()
    env = NavigateEnv(family="boxes", world="degraded")
    env.reset(seed=8)
    assert env.unwrapped.task.mission.settings.disturbances == settings_from_options(world="degraded", seed=8)
    env.close()


def test_waypoint_and_velocity_actions_worked_by_hand():
    """The plan of an action against the look-ahead p Ts v: a waypoint at the full
    look-ahead ends the reference there, one at a quarter is reached and held, zero
    holds the position; a velocity of norm 2 is cut to the speed."""
    env = NavigateEnv(family="boxes", action="waypoint")
    env.reset(seed=1)
    t = env.task
    s = t.mission.planner_settings
    look = s.horizon_steps * s.sample_time_s * s.effective_speed_mps
    pos = t._x[[X, Y]]
    ref = t._plan(np.array([1.0, 0.0]))[0].reference_xy
    np.testing.assert_allclose(ref[-1], pos + [look, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.diff(ref[:, 0]), s.effective_speed_mps * s.sample_time_s, atol=1e-12)
    ref = t._plan(np.array([0.0, -0.25]))[0].reference_xy
    np.testing.assert_allclose(ref[-6:], np.tile(pos + [0.0, -0.25 * look], (6, 1)), atol=1e-12)
    np.testing.assert_allclose(t._plan(np.zeros(2))[0].reference_xy, np.tile(pos, (20, 1)), atol=1e-12)
    env.close()
    env = NavigateEnv(family="boxes", action="velocity")
    env.reset(seed=1)
    ref = env.task._plan(np.array([1.0, 1.0]))[0].reference_xy  # clipped to the box, then to norm 1
    step = ref[-1] - env.task._x[[X, Y]]
    assert np.linalg.norm(step) == pytest.approx(look, rel=1e-12) and step[0] == pytest.approx(step[1])
    env.close()


def test_the_info_scan_is_what_the_flight_recorded_and_old_maps_are_removed():
    """Every period's info scan against the flight's own planner records (scan_m, -1 for
    no hit); after three resets the task's folder holds only the current map."""
    env = NavigateEnv(family="forest", action="reference", max_time_s=8.0)
    steps = _episode(env, 7, PlannerPolicy("bug2"))
    rec = env.result.extra["planner_series"]["scan_m"]
    assert len(rec) == len(steps) - 1
    for k in range(len(rec)):
        d = steps[k][4]["scan"]["distances_m"]
        np.testing.assert_array_equal(np.where(np.isfinite(d), d, -1.0), rec[k])
    assert (rec > 0).any()  # the forest's poles were in view: rows that matter
    for seed in (4, 5):
        env.reset(seed=seed)
    files = sorted(p.name for p in env.task._folder.iterdir())
    assert files == ["forest-0005.xml"]
    env.close()
    assert not env.task._folder.exists()


def test_the_spaces_are_the_documented_ones():
    """docs/environments.md: ranges in [0, range] (32,), goal and velocity unbounded
    (float32's range), attitude within +-2 pi, float32; actions in [-1, 1] (2,) or (4,)
    for rotors, the reference within 10 km with a two-valued verdict; 50 frames a
    second, one a control period."""
    big = np.finfo(np.float32).max
    env = NavigateEnv(family="boxes")
    o = env.observation_space
    assert o["ranges"] == gym.spaces.Box(0.0, 0.4, (32,), np.float32)
    assert o["goal"] == o["velocity"] == gym.spaces.Box(-big, big, (3,), np.float32)
    assert o["attitude"] == gym.spaces.Box(-2 * np.pi, 2 * np.pi, (3,), np.float32)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert env.metadata["render_fps"] == round(1 / env.task.mission.planner_settings.sample_time_s)
    env.close()
    env = NavigateEnv(family="boxes", action="rotors")
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    env.close()
    env = NavigateEnv(family="boxes", action="reference")
    assert env.action_space["reference_xy"] == gym.spaces.Box(-1e4, 1e4, (20, 2), np.float64)
    assert env.action_space["unreachable"] == gym.spaces.Discrete(2)
    env.close()


def test_unseeded_resets_draw_their_seed_as_gymnasium_seeds_the_generator():
    """reset(seed=1), then reset(): the second flight's seed is the first draw in
    [0, 2^31 - 1) of Gymnasium's own generator for seed 1."""
    from gymnasium.utils import seeding
    env = NavigateEnv(family="boxes", max_time_s=0.1)
    env.reset(seed=1)
    _, info = env.reset()
    rng, _ = seeding.np_random(1)
    assert info["seed"] == int(rng.integers(0, 2 ** 31 - 1))
    assert info["map"] == f"boxes-{info['seed']:04d}"
    env.close()


def test_the_default_frame_is_640_by_480():
    env = NavigateEnv(family="boxes", render_mode="rgb_array")
    env.reset(seed=2)
    assert env.render().shape == (480, 640, 3)
    env.close()
    plain = NavigateEnv(family="boxes")
    assert plain.render() is None  # no render mode: nothing drawn
    plain.close()


def test_dm_specs_are_the_gymnasium_spaces_and_its_seeds_replay():
    """The dm_env specs against the Gymnasium environment's spaces (shape, dtype,
    bounds) for every action; NavigateDmEnv(seed=9) flies seed 9 first, then the first
    draw in [0, 2^31 - 1) of numpy's generator seeded with 9; the default seed is 0."""
    for action in ("velocity", "waypoint", "rotors", "reference"):
        g = NavigateEnv(family="boxes", action=action)
        d = NavigateDmEnv(family="boxes", action=action)
        for k, space in g.observation_space.items():
            spec = d.observation_spec()[k]
            assert spec.shape == space.shape and spec.dtype == space.dtype
            if hasattr(spec, "minimum"):
                np.testing.assert_array_equal(np.broadcast_to(spec.minimum, space.shape).astype(np.float32), space.low)
                np.testing.assert_array_equal(np.broadcast_to(spec.maximum, space.shape).astype(np.float32), space.high)
        a = d.action_spec()
        if action == "reference":
            assert a["reference_xy"].shape == g.action_space["reference_xy"].shape
            assert a["unreachable"].num_values == g.action_space["unreachable"].n
        else:
            assert a.shape == g.action_space.shape and a.dtype == g.action_space.dtype
            np.testing.assert_array_equal(np.broadcast_to(a.minimum, a.shape), g.action_space.low)
            np.testing.assert_array_equal(np.broadcast_to(a.maximum, a.shape), g.action_space.high)
        g.close()
        d.close()
    env = NavigateDmEnv(family="boxes", seed=9, max_time_s=0.04)
    env.reset()
    assert env.info["seed"] == 9
    while not env.step(np.zeros(2, np.float32)).last():
        pass
    env.reset()
    assert env.info["seed"] == int(np.random.default_rng(9).integers(0, 2 ** 31 - 1))
    env.close()
    env = NavigateDmEnv(family="boxes")
    env.reset()
    assert env.info["seed"] == 0
    env.close()


def test_the_papers_controller_flies_the_environment_as_it_flies_quadbug_fly():
    """mission=MissionSettings(controller="pfc", sensor_cones=False, adaptive_standoff=False):
    the paper's method through the environment, the same flight as fly_mission with it."""
    paper = MissionSettings(controller="pfc", sensor_cones=False, adaptive_standoff=False)
    env = NavigateEnv(family="city", action="reference", mission=paper)
    steps = _episode(env, 2, PlannerPolicy("online-bug2"))
    r = fly_mission(env.task.mission.map_spec.path, dataclasses.replace(paper, planner="online-bug2"))
    assert r.outcome is env.result.outcome and steps[-1][4]["outcome"] == r.outcome.value
    np.testing.assert_array_equal(r.states, env.result.states)
    assert env.result.extra["controller"] == "pfc" and env.result.extra["sensor_cones"] is False
    env.close()


def test_more_bad_inputs_named_and_close_twice(tmp_path):
    """A reward weight true/false, a seed true, a fixed map without endpoints: refused
    with the setting named; an action beyond [-1, 1] is clipped to it (a waypoint at
    twice the look-ahead is the look-ahead's, a rotor at 3 is the rotor's maximum);
    close() twice is harmless."""
    from quadbug_mj.errors import MapError
    with pytest.raises(ValueError, match="RewardSettings.success must be a finite number >= 0, got True"):
        RewardSettings(success=True)
    bare = tmp_path / "bare.xml"
    bare.write_text('<mujoco><worldbody><geom name="box" type="box" size="1 1 3" pos="5 5 3"/></worldbody></mujoco>')
    with pytest.raises(MapError, match="start"):
        NavigateEnv(map=str(bare))
    env = NavigateEnv(family="boxes", action="waypoint")
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, got True"):
        env.task.reset(True)
    env.reset(seed=1)
    np.testing.assert_array_equal(env.task._plan(np.array([2.0, 0.0]))[0].reference_xy,
                                  env.task._plan(np.array([1.0, 0.0]))[0].reference_xy)
    env.close()
    env.close()
    env = NavigateEnv(family="boxes", action="rotors", max_time_s=0.1)
    env.reset(seed=1)
    _, thrusts = env.task._plan(np.array([3.0, 1.0, 0.0, -5.0]))
    tmax = env.task.mission.plant.params.thrust_max_n
    np.testing.assert_allclose(thrusts, [tmax, tmax, 0.5 * tmax, 0.0])
    while not env.step(np.array([0.2, 0.1, 0.1, 0.2], np.float32))[3]:
        pass
    r = env.result  # raw thrusts: no controller, nothing saturated, the inputs those of the thrusts
    assert not r.saturated.any() and (r.controller_time_s == 0).all()
    np.testing.assert_allclose(r.thrusts_n, np.tile(0.5 * tmax * np.array([1.2, 1.1, 1.1, 1.2]), (5, 1)))
    model = env.task.mission.controller.model
    np.testing.assert_allclose(r.inputs[0], model.inputs_from_thrusts(r.thrusts_n[0]))
    env.close()
