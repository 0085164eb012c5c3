"""The constrained predictive controller, its QP and the speed governor (issue 11).

What each test holds the code against:

* the QP's solution: quadprog (Goldfarb & Idnani's dual method, a second and
  independent solver) on random problems of the controller's size;
* the QP's rows: a literal numpy prediction of the Delta-u model (scipy's expm
  for the discretisation), not the compiled kernels;
* "no active constraint": the unconstrained PFC's own move;
* the governor: its closed-form root put back into the stopping equation;
* flights: MuJoCo's true state (tilt from its quaternion, contacts, distances).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from quadbug_mj.mission import references
from quadbug_mj.control import (ConstrainedController, ConstraintSettings, GovernorSettings,
                                    govern_speed, make_controller, stopping_speed_mps)
from quadbug_mj.control.constrained.qp import INF, DaqpSolver, solve_reference, tilt_directions
from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController
from quadbug_mj.sim.dynamics import DPHI, DTHETA, DX, DY, DZ, PHI, PSI, THETA, X, Y, Z, QuadrotorModel
from quadbug_mj.mission.flight import FlightSettings, Outcome, fly
from quadbug_mj.maps.loading import load_map
from quadbug_mj.sim.plant import Plant
from quadbug_mj.sim.sensing import read_scan
from quadbug_mj.sim.vehicle import VehicleParams
from quadbug_mj.sim.world import build_world

PARAMS = VehicleParams.from_xml()
MODEL = QuadrotorModel(PARAMS)
# Non-default weights, so a missing factor in the QP's cost shows.
PFC = PfcSettings(output_weights=(2.0, 1.5, 3.0, 0.5), tilt_weight=0.7, velocity_weight=1.3,
                  input_weights=(0.5, 2.0, 1.5, 3.0))
HOVER = MODEL.hover_input


def random_case(rng, *, tilt_deg=25.0, offset_m=1.5, n_hits=6, hit_min_m=0.45, speed_mps=1.5):
    """A state (tilted, moving), its predecessor, a reference and range hits."""
    x = np.zeros(12)
    x[[X, Y, Z]] = rng.uniform(-1, 1, 3) + [0, 0, 5]
    x[[PHI, THETA]] = np.radians(rng.uniform(-tilt_deg, tilt_deg, 2))
    x[PSI] = rng.uniform(-0.3, 0.3)
    x[[DPHI, DTHETA]] = rng.uniform(-1, 1, 2)
    x[[DX, DY]] = rng.uniform(-speed_mps, speed_mps, 2)
    x_prev = x.copy()
    x_prev[[X, Y]] -= 0.02 * x[[DX, DY]]
    x_prev[[PHI, THETA]] -= 0.02 * x[[DPHI, DTHETA]]
    target = x[[X, Y, Z]] + rng.uniform(-offset_m, offset_m, 3) * [1, 1, 0.3]
    s = np.linspace(0.05, 1.0, 20)[:, None]
    ref = np.column_stack([x[[X, Y, Z]] + s * (target - x[[X, Y, Z]]), np.zeros(20)])
    ang = rng.uniform(0, 2 * math.pi, n_hits)
    dist = rng.uniform(hit_min_m, 0.78, n_hits)
    hits = x[[X, Y]] + dist[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    u_prev = HOVER + rng.uniform(-0.3, 0.3, 4) * [1, 0.5, 0.5, 0.01]
    return x, x_prev, ref, hits, u_prev


def stepped(controller, x, x_prev, ref, hits, u_prev):
    controller.reset(x_prev, u_prev)
    if hasattr(controller, "observe_obstacles"):
        controller.observe_obstacles(hits)
    return controller.step(x, ref)


# -- the QP against a second solver --------------------------------------------------
def test_qp_solutions_match_quadprog_on_random_controller_problems():
    """60 random problems of the controller's size (42 variables, 158 rows):
    DAQP and quadprog agree. Both are active-set methods that end on the exact
    KKT point of their active set, but DAQP counts a row violated by less than its
    primal tolerance (1e-6) as satisfied; a tilt row's gradient is ~1e-2 rad per N,
    so that can move z by 1e-6 / 1e-2 = 1e-4 and the cost by about 1e-6 relative.
    Both solutions satisfy every row to 1e-6. At least a third of the problems
    have active rows and some need slack: the comparison is not of unconstrained
    minima only."""
    rng = np.random.default_rng(11)
    active = slack = 0
    for trial in range(60):
        cs = ConstraintSettings(max_tilt_deg=float(rng.uniform(10, 30)))
        c = ConstrainedController(MODEL, PFC, cs)
        case = random_case(rng)
        out = stepped(c, *case)
        hess, f, a, bl, bu = c.last_problem()
        assert hess.shape == (42, 42) and a.shape == (158, 42)
        z_ref = solve_reference(hess, f, a, bl, bu)
        z_daqp = DaqpSolver().solve(hess, f, a, bl, bu)
        assert z_daqp.exitflag in (1, 2), trial
        assert np.abs(z_daqp.z - z_ref).max() < 1e-4 * (1 + np.abs(z_ref).max()), trial
        cost = lambda z: 0.5 * z @ hess @ z + f @ z  # noqa: E731
        assert cost(z_daqp.z) == pytest.approx(cost(z_ref), rel=1e-6, abs=1e-6)
        for z in (z_daqp.z, z_ref):
            az = np.concatenate([z, a @ z])
            assert (az >= bl - 1e-6).all() and (az <= bu + 1e-6).all()
        # the controller applied the first move of that solution (warm-started solver)
        if c.last_active and not out.saturated:
            active += 1
            np.testing.assert_allclose(out.inputs - case[4], z_ref[:4], atol=1e-4)
        if z_ref[-2] > 1e-6 or z_ref[-1] > 1e-6:
            slack += 1
    assert active >= 20 and slack >= 3, (active, slack)


def test_slack_is_an_exact_penalty_while_the_hard_problem_is_feasible():
    """Where the QP with its soft rows made hard (slacks fixed at 0) is feasible,
    the soft QP's solution is the hard one and uses no slack: the linear slack
    weights exceed the multipliers (quadprog solves both; 1e-6 as above)."""
    rng = np.random.default_rng(17)
    hard_feasible = 0
    for _ in range(30):
        c = ConstrainedController(MODEL, PFC, ConstraintSettings(max_tilt_deg=float(rng.uniform(15, 30))))
        stepped(c, *random_case(rng, tilt_deg=10.0))
        hess, f, a, bl, bu = c.last_problem()
        if not c.last_active:
            continue
        z_soft = solve_reference(hess, f, a, bl, bu)
        bu_hard = bu.copy()
        bu_hard[40:42] = 0.0
        try:
            z_hard = solve_reference(hess, f, a, bl, bu_hard)
        except ValueError:   # quadprog: "constraints are inconsistent, no solution"
            continue
        hard_feasible += 1
        assert z_soft[40:42].max() < 1e-6
        assert np.abs(z_soft - z_hard).max() < 1e-6 * (1 + np.abs(z_hard).max())
    assert hard_feasible >= 5


def _small_qp(upper=1.0, sign=1.0):
    """min z'z - (1, 2, -0.5) z subject to z1 + z2 + z3 <= upper: binding at 1."""
    n = 3
    hess, f, a = sign * 2.0 * np.eye(n), np.array([-1.0, -2.0, 0.5]), np.ones((1, n))
    bl = np.concatenate([np.full(n, -INF), [-INF]])
    bu = np.concatenate([np.full(n, INF), [upper]])
    return hess, f, a, bl, bu


def test_the_solver_keeps_its_workspace_only_after_a_success():
    """Warm start: the same problem again takes fewer iterations (the active set
    is kept). A problem DAQP refuses (a negative definite Hessian, exit -5, in
    setup or in the update of a kept workspace; bounds that cross, exit -1 in
    setup) gives NaN, its flag and 0 iterations; the next good problem is solved
    from a fresh workspace."""
    solver = DaqpSolver()
    first = solver.solve(*_small_qp())
    again = solver.solve(*_small_qp())
    assert first.exitflag == again.exitflag == 1
    np.testing.assert_allclose(again.z, first.z, atol=1e-12)
    np.testing.assert_allclose(first.z, solve_reference(*_small_qp()), atol=1e-9)
    assert again.iterations < first.iterations
    bad = solver.solve(*_small_qp(sign=-1.0))            # update of the kept workspace
    assert bad.exitflag == -5 and bad.iterations == 0 and np.isnan(bad.z).all()
    fresh = solver.solve(*_small_qp())
    assert fresh.exitflag == 1 and fresh.iterations == first.iterations   # cold again
    for problem, flag in ((_small_qp(sign=-1.0), -5), (_small_qp(upper=-1.0), None)):
        hess, f, a, bl, bu = problem
        if flag is None:   # crossing bounds: lower 1 > upper -1 on the row
            bl[-1], bu[-1], flag = 1.0, -1.0, -1
        sol = DaqpSolver().solve(hess, f, a, bl, bu)   # in setup
        assert sol.exitflag == flag and sol.iterations == 0 and np.isnan(sol.z).all()


def test_warm_started_solver_follows_a_sequence_of_random_dense_problems():
    """The warm start (DAQP's workspace and active set kept across updates) gives
    the same solutions as quadprog from scratch on a drifting sequence of random
    strictly convex QPs of the controller's size."""
    rng = np.random.default_rng(5)
    n, rows = 42, 158
    m = rng.normal(size=(80, n))
    hess0 = m.T @ m + np.eye(n)
    a = rng.normal(size=(rows, n))
    solver = DaqpSolver()
    iters = []
    for k in range(40):
        hess = hess0 * (1 + 0.05 * math.sin(k / 5))
        f = rng.normal(size=n) * 3 + 5 * math.cos(k / 7)
        bu = np.concatenate([np.full(n, 2.0), np.abs(rng.normal(size=rows)) + 0.3])
        bl = np.concatenate([np.full(n, -2.0), np.full(rows, -INF)])
        sol = solver.solve(hess, f, a, bl, bu)
        iters.append(sol.iterations)
        assert sol.exitflag == 1
        z_ref = solve_reference(hess, f, a, bl, bu)
        assert np.abs(sol.z - z_ref).max() < 1e-6 * (1 + np.abs(z_ref).max())
    assert max(iters) > 0


def test_no_active_constraint_gives_the_unconstrained_pfc_move():
    """Small offsets near hover, no hits: every row is slack, and the constrained
    controller applies exactly the PFC's move (same weights, non-default), step
    after step. 1e-12: the same arithmetic in the same order (one kernel)."""
    c = ConstrainedController(MODEL, PFC, ConstraintSettings(max_tilt_deg=20.0))
    pfc = PredictiveFunctionalController(MODEL, PFC)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = np.zeros(12)
        x[[X, Y, Z]] = rng.uniform(-1, 1, 3) + [0, 0, 5]
        x[[PHI, THETA]] = np.radians(rng.uniform(-1, 1, 2))
        x[[DX, DY]] = rng.uniform(-0.05, 0.05, 2)
        x_prev = x.copy()
        x_prev[[X, Y]] -= 0.02 * x[[DX, DY]]
        ref = np.tile(np.append(x[[X, Y, Z]] + rng.uniform(-0.05, 0.05, 3), 0.0), (20, 1))
        u_prev = HOVER + rng.uniform(-0.02, 0.02, 4) * [1, 0.1, 0.1, 0.001]
        a = stepped(c, x, x_prev, ref, np.zeros((0, 2)), u_prev)
        b = stepped(pfc, x, x_prev, ref, None, u_prev)
        assert not c.last_active
        np.testing.assert_allclose(a.inputs, b.inputs, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.thrusts_n, b.thrusts_n, rtol=0, atol=1e-12)
    assert c.report.active_steps == 0 and c.report.qp_iterations == 0
    assert c.report.wall_rows_max == 0 and c.report.slack_steps == 0   # no hits, no rows
    d = c.report.to_dict()  # nothing relaxed: the largest slacks are 0, not a sentinel
    assert d["tilt_slack_max_deg"] == 0.0 and d["wall_slack_max_m"] == 0.0 and d["qp_failure_messages"] == []


def test_a_binding_tilt_limit_changes_the_move():
    """A 2 m step: the PFC's move tilts past 10 deg in the prediction, the
    constrained one (10 deg) is different and solved by the QP."""
    x = np.zeros(12)
    x[Z] = 5.0
    ref = np.tile([2.0, 0.0, 5.0, 0.0], (20, 1))
    c = ConstrainedController(MODEL, PFC, ConstraintSettings(max_tilt_deg=10.0))
    pfc = PredictiveFunctionalController(MODEL, PFC)
    a = stepped(c, x, x, ref, np.zeros((0, 2)), HOVER)
    b = stepped(pfc, x, x, ref, None, HOVER)
    assert c.last_active and c.report.active_steps == 1
    assert np.abs(a.inputs - b.inputs).max() > 1e-3
    # feasible: the exact penalty leaves the slacks at zero, and no slack step is counted
    assert c.report.slack_steps == 0 and c.report.tilt_slack_max_rad < 1e-6 and c.report.wall_slack_max_m < 1e-6


# -- the rows against a literal prediction --------------------------------------------
def literal_prediction(x, x_prev, u_prev, du, p=20, m=10, ts=0.02):
    """The Delta-u model of eq. 14-20 stepped forward in numpy: Ad, Bd from scipy's
    expm of the analytic Jacobians at (x, u_prev)."""
    a, b = MODEL.jacobians(x, u_prev)
    big = np.zeros((16, 16))
    big[:12, :12], big[:12, 12:] = a, b
    e = scipy.linalg.expm(big * ts)
    ad, bd = e[:12, :12], e[:12, 12:]
    dx, xs, u, us = x - x_prev, [x.copy()], u_prev.copy(), []
    cur = x.copy()
    for i in range(p):
        step = du[i] if i < m else np.zeros(4)
        u = u + step
        dx = ad @ dx + bd @ step
        cur = cur + dx
        xs.append(cur.copy())
        us.append(u.copy())
    return np.array(xs[1:]), np.array(us)


def test_rows_are_the_predicted_thrusts_tilts_and_wall_distances():
    """For random moves dU, each row A z of the assembled QP equals the literal
    prediction: rotor thrusts M^-1 u_j, the tilt directions n . (phi_i, theta_i),
    and the wall rows keep their meaning (n . p_i - n . h against the standoff).
    Tolerance 1e-7: the kernel's Taylor hold (error < 3e-9 per step, dynamics.py)
    accumulated over 20 steps of moves of size 1."""
    rng = np.random.default_rng(8)
    cs = ConstraintSettings(max_tilt_deg=25.0)
    for _ in range(5):
        c = ConstrainedController(MODEL, PFC, cs)
        x, x_prev, ref, hits, u_prev = random_case(rng)
        stepped(c, x, x_prev, ref, hits, u_prev)
        _, _, a, bl, bu = c.last_problem()
        nz = c.n_variables
        du = rng.normal(size=(10, 4)) * [0.5, 0.1, 0.1, 0.002]
        z = np.concatenate([du.ravel(), [0.0, 0.0]])
        xs, us = literal_prediction(x, x_prev, u_prev, du)
        az = a @ z
        t_prev = MODEL.mixer_inv @ u_prev
        for j in range(10):          # thrust rows: A z = T_j - T_prev
            np.testing.assert_allclose(az[4 * j:4 * j + 4], MODEL.mixer_inv @ us[j] - t_prev, atol=1e-9)
        yaw0 = 40
        for j in range(10):          # yaw rows: A z = U4_j - U4_prev
            assert az[yaw0 + j] == pytest.approx(us[j][3] - u_prev[3], abs=1e-12)
        dirs = tilt_directions(8)
        row = 50
        for s in range(2, 21, 2):    # tilt rows: A z + n . free = n . (phi, theta)_s
            for d in dirs:
                free_part = cs.tilt_bound_rad - bu[nz + row]
                assert az[row] + free_part == pytest.approx(d @ xs[s - 1][[PHI, THETA]], abs=1e-7)
                row += 1
        tau = cs.terminal_tilt_time_s
        end = xs[19]
        for d in dirs:               # terminal rows: the tilt extrapolated by tau of its rate
            free_part = cs.tilt_bound_rad - bu[nz + row]
            want = d @ (end[[PHI, THETA]] + tau * end[[DPHI, DTHETA]])
            assert az[row] + free_part == pytest.approx(want, abs=1e-7)
            assert a[row, 40] == -1.0 and a[row, 41] == 0.0      # the tilt slack only
            row += 1
        n_wall = 0
        while row < a.shape[0] and bl[nz + row] > -INF / 2:
            n_wall += 1
            row += 1
        assert n_wall == 20  # 10 steps x 2 nearest hits, all within reach
        # wall rows (2 per step 2, 4, .., 20): A z = n . (p_s(dU) - p_s(0)) for a unit n,
        # fitted here by least squares on 6 random moves; the row's slack weight is 1
        free_xy = literal_prediction(x, x_prev, u_prev, np.zeros((10, 4)))[0][:, [X, Y]]
        moves = [rng.normal(size=(10, 4)) * [0.5, 0.1, 0.1, 0.002] for _ in range(6)]
        shifts = [literal_prediction(x, x_prev, u_prev, mv)[0][:, [X, Y]] - free_xy for mv in moves]
        for k in range(n_wall):
            r, s_step = row - n_wall + k, 2 * (k // 2 + 1)
            lhs = np.array([a[r, :40] @ mv.ravel() for mv in moves])
            dp = np.array([sh[s_step - 1] for sh in shifts])
            n_fit, *_ = np.linalg.lstsq(dp, lhs, rcond=None)
            # 1e-6: the hold's 1e-7 over moves of size ~1 against a metre-sized shift
            np.testing.assert_allclose(dp @ n_fit, lhs, atol=1e-6)
            assert np.linalg.norm(n_fit) == pytest.approx(1.0, abs=1e-5)
            assert a[r, 41] == 1.0 and a[r, 40] == 0.0


def test_the_constrained_steps_are_every_kth_and_the_horizons_end():
    """_every(k, p): hand-worked lists; the end p is always in, once."""
    from quadbug_mj.control.constrained.controller import _every

    assert _every(3, 20).tolist() == [3, 6, 9, 12, 15, 18, 20]
    assert _every(2, 20).tolist() == [2, 4, 6, 8, 10, 12, 14, 16, 18, 20]
    assert _every(1, 4).tolist() == [1, 2, 3, 4]
    assert _every(7, 7).tolist() == [7] and _every(9, 7).tolist() == [7]


def test_tilt_rows_every_third_step_end_on_the_last_predicted_step():
    """tilt_every_steps = 3 on a 20-step horizon (20 not a multiple of 3): the tilt rows
    are on steps 3, 6, ..., 18 and on 20, each equal to the literal prediction's
    n . (phi, theta)_s (1e-7: the kernel's Taylor hold, as in the test above); then the
    8 terminal rows. No walls, so nothing follows them."""
    rng = np.random.default_rng(21)
    cs = ConstraintSettings(max_tilt_deg=25.0, tilt_every_steps=3, walls=False)
    c = ConstrainedController(MODEL, PFC, cs)
    steps = [3, 6, 9, 12, 15, 18, 20]
    assert c.n_rows == 40 + 10 + (len(steps) + 1) * 8
    x, x_prev, ref, hits, u_prev = random_case(rng)
    stepped(c, x, x_prev, ref, hits, u_prev)
    _, _, a, _, bu = c.last_problem()
    assert a.shape[0] == c.n_rows
    nz = c.n_variables
    du = rng.normal(size=(10, 4)) * [0.5, 0.1, 0.1, 0.002]
    z = np.concatenate([du.ravel(), [0.0, 0.0]])
    xs, _ = literal_prediction(x, x_prev, u_prev, du)
    az = a @ z
    row = 50
    for s in steps:
        for d in tilt_directions(8):
            free_part = cs.tilt_bound_rad - bu[nz + row]
            assert az[row] + free_part == pytest.approx(d @ xs[s - 1][[PHI, THETA]], abs=1e-7), (s, d)
            assert a[row, 40] == -1.0 and a[row, 41] == 0.0  # the tilt slack only
            row += 1
    for d in tilt_directions(8):  # the terminal rows, at step 20
        free_part = cs.tilt_bound_rad - bu[nz + row]
        want = d @ (xs[19][[PHI, THETA]] + cs.terminal_tilt_time_s * xs[19][[DPHI, DTHETA]])
        assert az[row] + free_part == pytest.approx(want, abs=1e-7)
        row += 1
    assert row == a.shape[0]


def test_wall_rows_every_third_step_end_on_the_last_predicted_step():
    """wall_every_steps = 3, 1 hit a step, one hit ahead within reach (0.6 m, diagonal): the
    wall rows are on steps 3, 6, ..., 18, 20, each A z = -n . (p_s(dU) - p_s(0)) for
    the unit n toward the hit from the nominal position (here the state's: the first
    step), the row bounding the distance n . (h - p_s) from below; tolerance 1e-6 as
    in the rows test above."""
    rng = np.random.default_rng(5)
    cs = ConstraintSettings(max_tilt_deg=25.0, wall_every_steps=3, hits_per_step=1)
    c = ConstrainedController(MODEL, PFC, cs)
    steps = [3, 6, 9, 12, 15, 18, 20]
    assert c.n_rows == 40 + 10 + (10 + 1) * 8 + len(steps)
    x, x_prev, ref, _, u_prev = random_case(rng, speed_mps=0.3)
    hit = x[[X, Y]] + [0.4, 0.45]  # diagonal: n is the direction from the vehicle itself, both components
    assert abs(x[X]) > 0.1 and abs(x[Y]) > 0.1  # a nominal at the origin's x or y would turn n away
    stepped(c, x, x_prev, ref, hit[None, :], u_prev)
    _, _, a, bl, _ = c.last_problem()
    nz = c.n_variables
    first = 50 + 11 * 8
    assert (bl[nz + first:nz + first + len(steps)] > -INF / 2).all()
    free_xy = literal_prediction(x, x_prev, u_prev, np.zeros((10, 4)))[0][:, [X, Y]]
    for k, s in enumerate(steps):
        mv = rng.normal(size=(10, 4)) * [0.5, 0.1, 0.1, 0.002]
        shift = literal_prediction(x, x_prev, u_prev, mv)[0][s - 1, [X, Y]] - free_xy[s - 1]
        n = (hit - x[[X, Y]]) / np.linalg.norm(hit - x[[X, Y]])
        assert a[first + k, :40] @ mv.ravel() == pytest.approx(-(n @ shift), abs=1e-6), s
        assert a[first + k, 41] == 1.0 and a[first + k, 40] == 0.0  # the wall slack only


def test_bounds_are_the_documented_ones():
    """Increments: a fraction of each input's range (U1 4 T_max, U2 and U3 2 T_max, U4
    4 T_max d/kf); slacks in [0, inf); thrust rows [T_min - T_prev, T_max - T_prev]
    with T_min a fraction of T_max; yaw rows +-fraction * 2 T_max d/kf - U4_prev.
    Non-default fractions, so a constant in place of a setting shows."""
    cs = ConstraintSettings(max_increment_fraction=0.3, min_thrust_fraction=0.1,
                            max_yaw_torque_fraction=0.4)
    c = ConstrainedController(MODEL, PFC, cs)
    x = np.zeros(12)
    x[Z] = 5.0
    u_prev = HOVER + [0.2, 0.1, -0.05, 0.004]
    stepped(c, x, x, np.tile([0.5, 0, 5.0, 0], (20, 1)), np.zeros((0, 2)), u_prev)
    _, _, _, bl, bu = c.last_problem()
    tmax, gear = PARAMS.thrust_max_n, PARAMS.drag_nms2 / PARAMS.kf_ns2
    ranges = np.array([4 * tmax, 2 * tmax, 2 * tmax, 4 * tmax * gear])
    np.testing.assert_allclose(bu[:40], np.tile(0.3 * ranges, 10), rtol=1e-12)
    np.testing.assert_allclose(bl[:40], -np.tile(0.3 * ranges, 10), rtol=1e-12)
    assert (bl[40:42] == 0).all() and (bu[40:42] >= INF).all()
    t_prev = MODEL.mixer_inv @ u_prev
    np.testing.assert_allclose(bl[42:46], 0.1 * tmax - t_prev, rtol=1e-12)
    np.testing.assert_allclose(bu[42:46], tmax - t_prev, rtol=1e-12)
    np.testing.assert_allclose(bu[82:92], 0.4 * 2 * tmax * gear - u_prev[3], rtol=1e-12)
    np.testing.assert_allclose(bl[82:92], -0.4 * 2 * tmax * gear - u_prev[3], rtol=1e-12)


def test_wall_rows_keep_the_predicted_positions_off_the_hits():
    """At the QP's solution, the literal predicted position of every constrained
    step is at least standoff - slack from the two hits nearest to it (the
    half-plane is tangent to the disc |p - h| >= d, so it is conservative).
    1e-5 m: the solver's tolerance and the hold's error over the horizon."""
    rng = np.random.default_rng(21)
    cs = ConstraintSettings(max_tilt_deg=30.0)
    checked = no_slack = 0
    for _ in range(10):
        c = ConstrainedController(MODEL, PFC, cs)
        x, x_prev, ref, hits, u_prev = random_case(rng, tilt_deg=3.0, n_hits=8, offset_m=0.3,
                                                   hit_min_m=0.6, speed_mps=0.3)
        stepped(c, x, x_prev, ref, hits, u_prev)
        hess, f, a, bl, bu = c.last_problem()
        z = solve_reference(hess, f, a, bl, bu)
        no_slack += z[-1] < 1e-6
        xs, _ = literal_prediction(x, x_prev, u_prev, z[:40].reshape(10, 4))
        for s in range(2, 21, 2):
            # the nominal positions of a first step are the vehicle's own
            d = np.linalg.norm(hits - x[[X, Y]], axis=1)
            for h in hits[np.argsort(d)[:2]]:
                assert np.linalg.norm(xs[s - 1][[X, Y]] - h) >= cs.wall_standoff_m - z[-1] - 1e-5
                checked += 1
    assert checked == 200
    # the hits lie 0.6-0.78 m out and the vehicle moves slowly: most cases need
    # no slack (a half-plane turned the wrong way would need it in every case)
    assert no_slack >= 6, no_slack


def test_tilt_octagon_lies_inside_the_tilt_limit():
    """arccos(cos phi cos theta) <= |(phi, theta)| (so a bound on the vector bounds
    the tilt), and every point of the octagon with apothem a cos(pi/8) has
    |(phi, theta)| <= a (its vertices are on the circle)."""
    g = np.radians(np.linspace(-60, 60, 241))
    phi, theta = np.meshgrid(g, g)
    tilt = np.arccos(np.cos(phi) * np.cos(theta))
    assert (tilt <= np.hypot(phi, theta) + 1e-12).all()
    cs = ConstraintSettings(max_tilt_deg=20.0)
    dirs = tilt_directions(8)
    pts = np.column_stack([phi.ravel(), theta.ravel()])
    inside = (pts @ dirs.T <= cs.tilt_bound_rad).all(axis=1)
    assert inside.sum() > 100
    assert np.hypot(*pts[inside].T).max() <= math.radians(20.0) + 1e-12


# -- infeasible steps and solver failures ----------------------------------------------
def test_an_infeasible_tilt_is_met_with_slack_counted_not_a_crash():
    """Rolled 45 deg and still rolling, the 20 deg limit cannot hold within the
    horizon: the step uses tilt slack (reported), keeps the thrusts in range, and
    its QP is quadprog's."""
    x = np.zeros(12)
    x[Z], x[PHI], x[DPHI] = 5.0, math.radians(45), 2.0
    c = ConstrainedController(MODEL, PFC, ConstraintSettings(max_tilt_deg=20.0))
    out = stepped(c, x, x, np.tile([0, 0, 5.0, 0], (20, 1)), np.zeros((0, 2)), HOVER)
    assert c.report.slack_steps == 1 and c.report.tilt_slack_max_rad > 0.1
    assert c.report.qp_failures == 0
    assert (out.thrusts_n >= 0).all() and (out.thrusts_n <= PARAMS.thrust_max_n).all()
    hess, f, a, bl, bu = c.last_problem()
    assert solve_reference(hess, f, a, bl, bu)[-2] == pytest.approx(c.report.tilt_slack_max_rad, rel=1e-6)
    # the roll torque opposes the roll
    assert out.inputs[1] < 0


def test_a_solver_failure_is_counted_and_reported():
    """An iteration cap of 1 makes DAQP stop short on a problem that needs more:
    the step applies the clipped unconstrained move, flags it saturated, and the
    report counts the failure with its exit flag."""
    x = np.zeros(12)
    x[Z] = 5.0
    ref = np.tile([3.0, 2.0, 5.0, 0.0], (20, 1))
    c = ConstrainedController(MODEL, PFC, ConstraintSettings(max_tilt_deg=10.0, iter_limit=1))
    out = stepped(c, x, x, ref, np.zeros((0, 2)), HOVER)
    assert c.report.qp_failures == 1 and out.saturated
    assert "exit flag" in c.report.failure_messages[0]
    assert np.isfinite(out.thrusts_n).all()
    assert (out.thrusts_n >= 0).all() and (out.thrusts_n <= PARAMS.thrust_max_n).all()
    assert c.report.to_dict()["qp_failures"] == 1


@pytest.mark.parametrize("kwargs, fragment", [
    ({"max_tilt_deg": 0.0}, "max tilt"),
    ({"max_tilt_deg": -5.0}, "max tilt"),
    ({"max_tilt_deg": 61.0}, "max tilt"),
    ({"max_tilt_deg": float("nan")}, "max tilt"),
    ({"max_tilt_deg": "20"}, "max tilt"),
    ({"tilt_every_steps": 0}, "tilt_every_steps"),
    ({"max_increment_fraction": 0.0}, "max_increment_fraction"),
    ({"max_yaw_torque_fraction": 2.0}, "max_yaw_torque_fraction"),
    ({"max_yaw_torque_fraction": 0.0}, "max_yaw_torque_fraction"),  # (0, 1]: no yaw at all is refused
    ({"max_yaw_torque_fraction": -0.5}, "max_yaw_torque_fraction"),
    ({"min_thrust_fraction": 0.3}, "min_thrust_fraction"),
    ({"wall_standoff_m": -0.1}, "wall_standoff_m"),
    ({"wall_standoff_m": 0.0}, "wall_standoff_m must be > 0"),  # > 0, not >= 0: each of the three
    ({"wall_reach_m": 0.0}, "wall_reach_m must be > 0"),
    ({"primal_tol": 0.0}, "primal_tol must be > 0"),
    ({"tilt_slack_weights": (1.0,)}, "tilt_slack_weights"),
    ({"terminal_tilt_time_s": float("inf")}, "terminal_tilt_time_s"),
    ({"max_increment_fraction": 1.5}, "max_increment_fraction"),
    ({"tilt_slack_weights": (-1.0, 1e5)}, "tilt_slack_weights"),
    ({"tilt_slack_weights": (float("inf"), 1e5)}, "tilt_slack_weights"),
    ({"wall_slack_weights": (1e4, 0.0)}, "wall_slack_weights"),
])
def test_bad_constraint_settings(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        ConstraintSettings(**kwargs)


def test_the_slacks_are_weighted_by_their_own_weights():
    """The QP's two slack variables (tilt, wall) carry their (quadratic, linear)
    weights, four different numbers here: the Hessian's last two diagonal entries
    in the ratio of the quadratic ones, the linear term equal to the linear ones."""
    x = np.zeros(12)
    x[Z] = 5.0
    cs = ConstraintSettings(tilt_slack_weights=(2e7, 3e5), wall_slack_weights=(5e4, 7e3))
    c = ConstrainedController(MODEL, PFC, cs)
    stepped(c, x, x, np.tile([0.0, 0.0, 5.0, 0.0], (20, 1)), np.array([[0.3, 0.0]]), HOVER)
    hess, f, *_ = c.last_problem()
    scale = hess[-2, -2] / 2e7   # 1 or 2: the QP's 1/2 z'Hz convention
    assert scale in (1.0, 2.0)
    assert hess[-1, -1] == pytest.approx(scale * 5e4, rel=1e-12)
    assert (f[-2], f[-1]) == (3e5, 7e3)


def test_the_default_slack_weights_cost_what_the_docstring_says():
    """ConstraintSettings' doc: 1 deg of tilt slack costs about 5e3, 1 cm of wall slack
    about 1e2 (quadratic w_q s^2 + linear w_l s), so tilt outranks walls; "about": 10 %."""
    cs = ConstraintSettings()
    (tq, tl), (wq, wl) = cs.tilt_slack_weights, cs.wall_slack_weights
    s = math.radians(1.0)
    assert tq * s ** 2 + tl * s == pytest.approx(5e3, rel=0.1)
    assert wq * 0.01 ** 2 + wl * 0.01 == pytest.approx(1e2, rel=0.1)


def test_settings_at_their_upper_limits_are_accepted():
    # (and slack weights below 1: any positive weight is one)
    assert ConstraintSettings(wall_slack_weights=(0.5, 0.25)).wall_slack_weights == (0.5, 0.25)
    cs = ConstraintSettings(max_increment_fraction=1.0, max_yaw_torque_fraction=1.0, max_tilt_deg=60.0)
    assert cs.max_increment_fraction == 1.0 and cs.max_yaw_torque_fraction == 1.0 and cs.max_tilt_deg == 60.0


@pytest.mark.parametrize("velocity_weight, extra", [(0.0, []), (0.4, [DX, DY, DZ])])
def test_a_zero_velocity_weight_drops_the_velocity_outputs(velocity_weight, extra):
    """The outputs: x, y, z, psi, the tilts (weighted or not, for the tilt rows),
    the velocities only when weighted, and the tilt rates (unweighted, for the
    terminal rows)."""
    c = ConstrainedController(MODEL, PfcSettings(velocity_weight=velocity_weight))
    assert c.output_indices.tolist() == [X, Y, Z, PSI, PHI, THETA, *extra, DPHI, DTHETA]


def test_a_hit_inside_the_standoff_is_met_with_wall_slack_reported():
    """Hovering 0.3 m from a hit with a 0.45 m wall standoff: the first wall rows
    (at the vehicle's own position) cannot hold, so the QP uses wall slack, about
    0.15 m; the report gives the wall slack (the QP's last variable) and counts the
    step, with no tilt slack."""
    x = np.zeros(12)
    x[Z] = 5.0
    c = ConstrainedController(MODEL, PFC, ConstraintSettings(max_tilt_deg=20.0))
    stepped(c, x, x, np.tile([0.0, 0.0, 5.0, 0.0], (20, 1)), np.array([[0.3, 0.0]]), HOVER)
    hess, f, a, bl, bu = c.last_problem()
    z = solve_reference(hess, f, a, bl, bu)
    assert c.last_active and c.report.slack_steps == 1
    assert c.report.wall_slack_max_m == pytest.approx(z[-1], abs=1e-6)  # DAQP vs quadprog: primal_tol
    assert 0.1 < c.report.wall_slack_max_m < 0.2
    assert c.report.tilt_slack_max_rad < 1e-6


def test_a_constrained_prediction_is_the_pfcs_when_nothing_binds():
    """Near hover with no hits nothing binds: the predicted (x, y, z, psi) over the
    horizon are the PFC's (tested against the literal construction in
    test_control.py); 1e-12: one kernel, the same arithmetic."""
    x = np.zeros(12)
    x[[X, Y, Z]] = [0.3, -0.2, 5.0]
    ref = np.tile([0.35, -0.18, 5.02, 0.01], (20, 1))
    c = ConstrainedController(MODEL, PFC, ConstraintSettings(max_tilt_deg=20.0))
    pfc = PredictiveFunctionalController(MODEL, PFC)
    c.reset(x, HOVER)
    pfc.reset(x, HOVER)
    c.observe_obstacles(np.zeros((0, 2)))
    a = c.step(x, ref, want_prediction=True)
    b = pfc.step(x, ref, want_prediction=True)
    assert not c.last_active
    assert a.predicted_outputs.shape == (20, 4)
    np.testing.assert_allclose(a.predicted_outputs, b.predicted_outputs, rtol=0, atol=1e-12)
    assert c.step(x, ref).predicted_outputs is None


def test_make_controller_names():
    assert isinstance(make_controller("constrained", MODEL), ConstrainedController)
    assert type(make_controller("pfc", MODEL)) is PredictiveFunctionalController
    with pytest.raises(ValueError, match="constrained, pfc"):
        make_controller("lqr", MODEL)


def test_obstacle_points_must_be_finite():
    c = ConstrainedController(MODEL)
    with pytest.raises(ValueError, match="NaN"):
        c.observe_obstacles(np.array([[1.0, np.nan]]))


def test_obstacle_points_are_taken_as_n_by_2_and_nothing_else():
    """A list of pairs or an empty list are converted; a (2, 3) array (three
    points stored as rows of x and of y) is refused, not read as garbage."""
    c = ConstrainedController(MODEL)
    c.observe_obstacles([[1.0, 2.0], [3.0, 4.0]])
    assert c._n_hits == 2 and c._hits[:2].tolist() == [[1.0, 2.0], [3.0, 4.0]]
    c.observe_obstacles([])
    assert c._n_hits == 0
    with pytest.raises(ValueError, match=r"\(n, 2\) array .* got shape \(2, 3\)"):
        c.observe_obstacles(np.zeros((2, 3)))


# -- the speed governor ------------------------------------------------------------
@pytest.mark.parametrize("range_m, tilt_deg", [(0.4, 30.0), (0.4, 20.0), (0.3, 12.5), (1.5, 45.0)])
def test_governed_speed_stops_within_the_sensed_room(range_m, tilt_deg):
    """v t + v^2 / (2 eta g tan a) = range - margin at the cap (the root put back
    into the stopping equation, to rounding), with non-default margins too."""
    for gs in (GovernorSettings(), GovernorSettings(stop_margin_m=0.08, reaction_time_s=0.15,
                                                    braking_efficiency=0.7)):
        v = stopping_speed_mps(range_m, tilt_deg, 9.81, gs)
        b = gs.braking_efficiency * 9.81 * math.tan(math.radians(tilt_deg))
        assert v * gs.reaction_time_s + v * v / (2 * b) == pytest.approx(range_m - gs.stop_margin_m, rel=1e-12)


def test_governor_caps_and_passes():
    d = govern_speed(3.0, 0.4, 30.0, 9.81)
    assert d.capped and d.flown_mps == d.cap_mps < 3.0 and d.requested_mps == 3.0
    assert "asked 3.00 m/s" in d.message(0.4, 30.0)
    slow = govern_speed(1.0, 0.4, 30.0, 9.81)
    assert not slow.capped and slow.flown_mps == 1.0
    # a lower tilt limit or a shorter range never allows more speed
    assert govern_speed(3.0, 0.4, 20.0, 9.81).cap_mps < d.cap_mps
    assert govern_speed(3.0, 0.3, 30.0, 9.81).cap_mps < d.cap_mps
    with pytest.raises(ValueError, match="no room to stop"):
        govern_speed(1.0, 0.04, 30.0, 9.81)


# -- flights --------------------------------------------------------------------------
WALL_XML = """<mujoco>
  <worldbody>
    <geom name="ground" type="plane" size="10 10 0.1"/>
    <geom name="block" type="box" pos="3 -1 5" size="1 1 5"/>
  </worldbody>
</mujoco>"""


class SensedLine:
    """A timed reference that senses: a straight line that cuts the block's
    corner, with this period's range hits for the controller."""

    def __init__(self, world, line):
        self.world, self.line, self._scan = world, line, None

    def reference(self, time_s, state):
        self._scan = read_scan(self.world)
        return self.line.reference(time_s, state)

    def obstacle_points_xy(self):
        return self._scan.points_xy


def block_distance(xy):
    """Distance of centre positions from the block [2, 4] x [-2, 0] (analytic)."""
    dx = np.maximum(np.maximum(2.0 - xy[:, 0], xy[:, 0] - 4.0), 0.0)
    dy = np.maximum(np.maximum(-2.0 - xy[:, 1], xy[:, 1] - 0.0), 0.0)
    return np.hypot(dx, dy)


def corner_flight(tmp_path, controller_name, stop_on_contact=True):
    path = tmp_path / "block.xml"
    path.write_text(WALL_XML)
    world = build_world(load_map(path), start_xyz=(0.0, 0.2, 5.0), sensor_range_m=0.4)
    plant = Plant(world.model, world.data, control_period_s=0.02, prefix=world.vehicle_prefix,
                  contact_probe=world.contacts, probe_distance_m=world.clearance_probe_m)
    ctl = make_controller(controller_name, QuadrotorModel(plant.params), PfcSettings(),
                          ConstraintSettings(max_tilt_deg=30.0))
    # along y = 0.2 past the block's top face: the vehicle's circle (0.38 m) cuts in 0.18 m
    line = references.line((0.0, 0.2, 5.0), (1.0, 0.0, 0.0), 1.0)
    r = fly(plant, ctl, SensedLine(world, line), FlightSettings(max_time_s=6.0, stop_on_contact=stop_on_contact))
    return r


def check_invariants(r, tilt_limit_deg=None, tol_deg=1.0):
    """What every flight here must satisfy: finite records, thrusts in range,
    and (constrained) the tilt limit, scored on MuJoCo's state."""
    assert np.isfinite(r.states).all() and np.isfinite(r.thrusts_n).all()
    assert (r.thrusts_n >= 0).all() and (r.thrusts_n <= PARAMS.thrust_max_n).all()
    if tilt_limit_deg is not None:
        assert r.max_tilt_deg <= tilt_limit_deg + tol_deg
        assert r.extra["qp_failures"] == 0


def test_a_reference_into_a_corner_constrained_keeps_the_standoff_pfc_does_not(tmp_path):
    """Witness for the wall rows: the same line, 0.2 m from the block's face, flown
    by both controllers. The constrained one keeps its centre >= 0.45 - 0.03 m
    from the block with no contact (0.03 m: the hits are points 11.25 deg apart
    (3 mm dip between them at 0.45 m) and the prediction's error over the horizon
    (a few cm at 1 m/s)); the PFC tracks the line into the block."""
    con = corner_flight(tmp_path, "constrained")
    check_invariants(con, 30.0)
    assert con.outcome is Outcome.COMPLETED and con.contacts == 0
    past = (con.positions[:, 0] > 2.0) & (con.positions[:, 0] < 4.0)
    assert past.sum() > 50   # it flew past the block, not stopped before it
    assert block_distance(con.positions[:, :2]).min() >= 0.45 - 0.03
    assert con.extra["constraint_active_steps"] > 0 and con.extra["controller"] == "constrained"
    pfc = corner_flight(tmp_path, "pfc")
    check_invariants(pfc)
    assert pfc.outcome is Outcome.COLLISION and pfc.contacts > 0
    assert pfc.extra["controller"] == "pfc" and pfc.extra["max_tilt_limit_deg"] is None


# -- the paper's six flights, limited --------------------------------------------------
PAPER = [(m, p) for m in ("paper-1", "paper-2", "paper-3") for p in ("bug2", "online-bug2")]
# The tilt rows bound the linear prediction (every other step and the horizon's end);
# MuJoCo's tilt after a step differs from the predicted one by the linearisation
# error; in these twelve flights the peak ended at most 0.01 deg over the limit
# (README). 1 deg leaves room for a different machine's rounding and the
# state-dependent linearisation, and is still 5 % of the tighter limit.
TILT_TOL_DEG = 1.0


def check_paper_flight(r, tilt_limit_deg):
    check_invariants(r, tilt_limit_deg, TILT_TOL_DEG)
    assert r.outcome is Outcome.REACHED, r.message
    assert r.contacts == 0
    assert r.extra["final_error_m"] <= 0.01
    assert r.extra["controller"] == "constrained"
    assert r.extra["max_tilt_limit_deg"] == tilt_limit_deg


@pytest.mark.long
@pytest.mark.parametrize("map_name, planner", PAPER)
def test_paper_flights_at_max_tilt_20(map_name, planner):
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    r = fly_mission(map_name, MissionSettings(planner=planner, max_tilt_deg=20.0))
    check_paper_flight(r, 20.0)
    # 1 m/s is below the 20 deg governor cap (1.16 m/s): flown as asked
    assert r.extra["speed_mps"] == pytest.approx(1.0) and r.extra["speed_requested_mps"] == pytest.approx(1.0)


@pytest.mark.long
@pytest.mark.parametrize("map_name, planner", PAPER)
def test_paper_flights_asked_for_3_mps(map_name, planner):
    """Asked for 3 m/s (every PFC flight collides at 2 m/s): capped by the governor
    to the stopping speed at 30 deg within the 0.4 m range, reached, no contact,
    within the tilt limit; result.json's speeds say so."""
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    r = fly_mission(map_name, MissionSettings(planner=planner, speed_mps=3.0))
    check_paper_flight(r, 30.0)
    cap = stopping_speed_mps(0.4, 30.0, PARAMS.gravity_mps2)
    assert r.extra["speed_requested_mps"] == 3.0
    assert r.extra["speed_mps"] == pytest.approx(cap) and r.extra["speed_cap_mps"] == pytest.approx(cap)
    assert cap < 1.5


# -- the command line ------------------------------------------------------------------
HOP = ["fly", "paper-2", "--goal", "3", "1", "5", "-q", "--no-video"]


def run_cli(args):
    import contextlib
    import io

    from quadbug_mj import cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(args)
    return code, out.getvalue(), err.getvalue()


def test_cli_caps_a_speed_prints_it_and_records_it(tmp_path):
    import json

    code, out, _ = run_cli(HOP + ["--speed", "3", "--max-tilt", "25", "--out", str(tmp_path / "o")])
    assert code == 0, out
    cap = stopping_speed_mps(0.4, 25.0, PARAMS.gravity_mps2)
    assert f"speed capped: asked 3.00 m/s, flying {cap:.2f} m/s" in out
    d = json.loads((tmp_path / "o" / "result.json").read_text())
    assert d["speed_requested_mps"] == 3.0 and d["speed_mps"] == pytest.approx(cap)
    assert d["controller"] == "constrained" and d["max_tilt_limit_deg"] == 25.0
    assert d["max_tilt_deg"] <= 25.0 + TILT_TOL_DEG
    for key in ("constraint_active_steps", "qp_iterations_total", "qp_iterations_max", "qp_failures",
                "slack_steps", "tilt_slack_max_deg", "wall_slack_max_m"):
        assert isinstance(d[key], (int, float)), key
    assert d["qp_failures"] == 0 and d["constraint_active_steps"] <= d["steps"]


def test_cli_flies_the_papers_pfc_on_request(tmp_path):
    import json

    code, out, _ = run_cli(HOP + ["--controller", "pfc", "--out", str(tmp_path / "o")])
    assert code == 0, out
    d = json.loads((tmp_path / "o" / "result.json").read_text())
    assert d["controller"] == "pfc" and d["max_tilt_limit_deg"] is None
    assert d["speed_mps"] == pytest.approx(1.0) and "speed capped" not in out


def test_cli_without_governor_flies_the_speed_asked(tmp_path):
    import json

    code, out, _ = run_cli(HOP + ["--speed", "1.3", "--max-tilt", "20", "--no-speed-governor",
                                  "--out", str(tmp_path / "o")])
    d = json.loads((tmp_path / "o" / "result.json").read_text())
    assert d["speed_mps"] == pytest.approx(1.3) and d["speed_governor"] is False
    assert "speed capped" not in out


@pytest.mark.parametrize("extra, fragment", [
    (["--max-tilt", "0"], "max tilt"),
    (["--max-tilt", "75"], "max tilt"),
    (["--max-tilt", "nan"], "max tilt"),
    (["--max-tilt", "steep"], "--max-tilt"),
    (["--controller", "lqr"], "--controller"),
    # more than the vehicle can hold: a third of its thrust kept for attitude (41.4 deg)
    (["--max-tilt", "45"], "more than this vehicle can hold"),
    (["--max-tilt", "41.5"], "choose at most 41.4 deg"),
    (["--arrival", "0.02", "0.01"], "--arrival"),
    (["--arrival", "0", "0.01", "1"], "the radius 0 is outside 0.001..1"),
    (["--arrival", "0.02", "0.01", "nan"], "the hold nan is outside"),
    (["--arrival", "0.02", "2", "1"], "the speed 2 is outside 0.001..0.5"),
])
def test_cli_refuses_bad_controller_options_before_writing(tmp_path, extra, fragment):
    out = tmp_path / "never"
    code, _, err = run_cli(HOP + extra + ["--out", str(out)])
    assert code == 2 and fragment in err
    assert not out.exists()


def test_help_names_the_new_options():
    code, out, _ = run_cli(["fly", "--help"])
    assert code == 0
    for opt in ("--controller", "--max-tilt", "--no-speed-governor", "speed_requested_mps"):
        assert opt in out


def test_paper_command_takes_the_controller_options_and_validates_them_first(tmp_path):
    """All six missions are built from the options before any is flown: a bad
    tilt limit ends with exit 2 and nothing written."""
    out = tmp_path / "paper"
    code, _, err = run_cli(["paper", "--no-video", "--max-tilt", "70", "--out", str(out)])
    assert code == 2 and "max tilt" in err and not out.exists()
    code, text, _ = run_cli(["paper", "--help"])
    assert code == 0 and "--controller" in text and "--max-tilt" in text


def test_without_the_governor_a_fast_request_hits_a_wall():
    """The governor's witness: asked for 2 m/s with the governor off, the
    constrained controller keeps its tilt limit but cannot stop for the spiral's
    first wall, seen 0.78 m out (measured: a collision at 0.7 s); with the
    governor the same map is reached (test_paper_flights_asked_for_3_mps)."""
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    r = fly_mission("paper-3", MissionSettings(speed_mps=2.0, speed_governor=False))
    check_invariants(r, 30.0, TILT_TOL_DEG)
    assert r.outcome is Outcome.COLLISION and r.extra["speed_mps"] == 2.0
    assert r.extra["speed_cap_mps"] is None and r.sim_time_s < 3.0


def test_the_holdable_tilt_is_the_thrust_a_third_short():
    """Holding altitude at tilt a takes m g / cos(a) of the rotors' 4 T_max; a third is
    kept for attitude: cos(a) = m g / (2/3 4 T_max), 41.4 deg for the paper's vehicle, by
    hand; a quarter kept would allow 48.2 deg, nothing kept 60 (hover at 60 deg needs all
    the thrust there is)."""
    from quadbug_mj.control import holdable_tilt_deg

    m, g, t = PARAMS.mass_kg, PARAMS.gravity_mps2, PARAMS.thrust_max_n
    assert holdable_tilt_deg(m, g, t) == pytest.approx(math.degrees(math.acos(m * g / (8.0 / 3.0 * t))))
    assert holdable_tilt_deg(m, g, t) == pytest.approx(41.41, abs=0.01)
    assert holdable_tilt_deg(m, g, t, reserve=0.25) == pytest.approx(48.2, abs=0.05)
    assert holdable_tilt_deg(m, g, t, reserve=0.0) == pytest.approx(60.0, abs=0.05)
    assert holdable_tilt_deg(m, g, 1.0) == 0.0  # cannot even hover


def test_the_pfc_says_it_does_not_enforce_a_tilt_limit(tmp_path):
    code, _, err = run_cli(HOP + ["--controller", "pfc", "--max-tilt", "20", "--out", str(tmp_path / "o")])
    assert code == 0 and "--controller pfc does not enforce --max-tilt 20" in err
    code, _, err = run_cli(HOP + ["--controller", "pfc", "--out", str(tmp_path / "p")])
    assert code == 0 and "does not enforce" not in err  # no limit asked, nothing to say
    code, _, err = run_cli(HOP + ["--max-tilt", "20", "--out", str(tmp_path / "q")])
    assert code == 0 and "does not enforce" not in err  # the constrained controller does


@pytest.mark.long
@pytest.mark.parametrize("planner", ["bug2", "online-bug2"])
@pytest.mark.parametrize("map_name", ["paper-1", "paper-2", "paper-3"])
def test_at_the_highest_tilt_limit_and_speed_the_tilt_holds(map_name, planner):
    """The highest allowed --max-tilt (41.4 deg) with --speed 5 (the highest) at the
    longest range (1.5 m: the governor's highest cap, 3.84 m/s): the peak tilt of
    MuJoCo's true state stays within the limit + TILT_TOL_DEG, the flight reaches, no
    contact (measured: 39.8-41.2 deg; at 45 deg with a quarter kept, paper-1 broke its
    limit and touched)."""
    from quadbug_mj.mission.assembly import MissionSettings, fly_mission

    r = fly_mission(map_name, MissionSettings(planner=planner, max_tilt_deg=41.4, speed_mps=5.0,
                                              sensor_range_m=1.5))
    assert r.outcome.value == "reached" and r.contacts == 0
    assert r.extra["speed_mps"] == pytest.approx(stopping_speed_mps(1.5, 41.4, PARAMS.gravity_mps2))
    assert r.max_tilt_deg <= 41.4 + TILT_TOL_DEG
