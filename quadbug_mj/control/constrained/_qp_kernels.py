"""Compiled assembly of the constrained Delta-u QP (see :mod:`quadbug_mj.control.constrained.qp`).

One kernel builds, from the same condensed problem as the unconstrained PFC
(:func:`quadbug_mj.control._kernels.pfc_problem`), the QP's Hessian, linear term,
constraint rows and bounds in the layout DAQP takes, solves the unconstrained
problem by Cholesky and checks it against every constraint. Only when a
constraint would be violated does the caller hand the QP to the solver.
"""

from __future__ import annotations

import math

import numpy as np

from quadbug_mj.control import _kernels

#: A bound that stands for "none" (DAQP treats |b| >= 1e30 as infinite).
INF = 1e30  # pragma: no mutate (1e30 + 1 is the same double)


@_kernels.compiled
def assemble_qp(x, x_prev, has_prev, u_prev, reference, alpha, n_vel, out_idx, q_diag, r_diag,
                m_moves, sample_time_s, order, consts, mixer_inv, spin_sign,
                thrust_min, thrust_max, du_max, yaw_max, tilt_bound_rad, tilt_steps, tilt_dirs, rate_pos, terminal_time_s,
                hits_xy, n_hits, nominal_xy, standoff_m, wall_steps, hits_per_step, reach_m,
                slack_quad, slack_lin, feas_tol,
                hess_full, f_full, a_rows, b_lower, b_upper, du_unc, g_out, free_out):
    """Fill the QP of one control step; return (ok, unconstrained_feasible, n_wall_rows).

    Variables z = [dU (m*4); s_tilt; s_wall]. Cost 0.5 z' H z + f' z with
    H = 2 blockdiag(H_pfc, slack_quad), f = [-2 rhs; slack_lin] (so that the dU
    part is the PFC cost J = dU' H_pfc dU - 2 rhs' dU). Bounds and rows as
    documented in :mod:`quadbug_mj.control.constrained.qp`. out_idx must list phi and
    theta at positions 4 and 5 (the tilt outputs) and their rates at rate_pos,
    rate_pos + 1 (weight 0: they enter only the terminal tilt rows).

    ``ok`` is False when H_pfc is not positive definite. ``du_unc`` gets the
    unconstrained minimiser H_pfc^-1 rhs; ``unconstrained_feasible`` is True when
    [du_unc; 0; 0] satisfies every bound and row to ``feas_tol``: it is then the
    QP's solution (strictly convex, every multiplier zero).
    """
    g, free, hess, rhs = _kernels.pfc_problem(
        x, x_prev, has_prev, u_prev, reference, alpha, 2, n_vel, out_idx, q_diag, r_diag,
        m_moves, sample_time_s, order, consts, mixer_inv, spin_sign)
    ni = 4
    nd = m_moves * ni
    nz = nd + 2
    p = g.shape[0]
    for i in range(p):  # plain loops: slice assignments cost seconds of compile time
        for o in range(g.shape[1]):
            free_out[i, o] = free[i, o]
            for k in range(ni):
                g_out[i, o, k] = g[i, o, k]
    ok = _kernels.cholesky_solve(hess, rhs, du_unc)
    # -- cost
    hess_full.fill(0.0)
    for r in range(nd):
        for c in range(nd):
            hess_full[r, c] = 2.0 * hess[r, c]
        f_full[r] = -2.0 * rhs[r]
    hess_full[nd, nd] = 2.0 * slack_quad[0]
    hess_full[nd + 1, nd + 1] = 2.0 * slack_quad[1]
    f_full[nd] = slack_lin[0]
    f_full[nd + 1] = slack_lin[1]
    # -- simple bounds: increments, slacks
    for r in range(nd):
        b_lower[r] = -du_max[r % ni]
        b_upper[r] = du_max[r % ni]
    b_lower[nd], b_upper[nd] = 0.0, INF
    b_lower[nd + 1], b_upper[nd + 1] = 0.0, INF
    a_rows.fill(0.0)
    row = 0
    # -- rotor thrusts T_j = M^-1 (u_prev + sum_{l<=j} du_l) in [T_min, T_max]; the
    # bounds are widened to contain dU = 0, so the hard rows are always feasible
    for j in range(m_moves):
        for rot in range(ni):
            t_prev = 0.0
            for k in range(ni):
                t_prev += mixer_inv[rot, k] * u_prev[k]
            for l in range(j + 1):
                for k in range(ni):
                    a_rows[row, l * ni + k] = mixer_inv[rot, k]
            b_lower[nz + row] = min(thrust_min - t_prev, 0.0)
            b_upper[nz + row] = max(thrust_max - t_prev, 0.0)
            row += 1
    # -- yaw torque |U4_j| <= yaw_max: yaw never takes the rotors' margin that
    # roll and pitch need (the priority of the PFC's mixer, as a constraint)
    for j in range(m_moves):
        for l in range(j + 1):
            a_rows[row, l * ni + 3] = 1.0
        b_lower[nz + row] = min(-yaw_max - u_prev[3], 0.0)
        b_upper[nz + row] = max(yaw_max - u_prev[3], 0.0)
        row += 1
    # -- tilt: n_d . (phi_i, theta_i) - s_tilt <= bound, every direction d
    n_dirs = tilt_dirs.shape[0]
    for ii in range(tilt_steps.shape[0]):
        i = tilt_steps[ii] - 1
        for dd in range(n_dirs):
            cph, cth = tilt_dirs[dd, 0], tilt_dirs[dd, 1]
            for j in range(min(i + 1, m_moves)):
                for k in range(ni):
                    a_rows[row, j * ni + k] = cph * g[i - j, 4, k] + cth * g[i - j, 5, k]
            a_rows[row, nd] = -1.0
            b_lower[nz + row] = -INF
            b_upper[nz + row] = tilt_bound_rad - (cph * free[i, 4] + cth * free[i, 5])
            row += 1
    # -- terminal tilt: n_d . ((phi, theta) + tau (dphi, dtheta)) at step p, so the
    # horizon does not end on a tilt rate that the next steps cannot arrest
    i = p - 1
    for dd in range(n_dirs):
        cph, cth = tilt_dirs[dd, 0], tilt_dirs[dd, 1]
        for j in range(min(i + 1, m_moves)):
            for k in range(ni):
                a_rows[row, j * ni + k] = (cph * (g[i - j, 4, k] + terminal_time_s * g[i - j, rate_pos, k])
                                           + cth * (g[i - j, 5, k] + terminal_time_s * g[i - j, rate_pos + 1, k]))
        a_rows[row, nd] = -1.0
        b_lower[nz + row] = -INF
        b_upper[nz + row] = tilt_bound_rad - (cph * (free[i, 4] + terminal_time_s * free[i, rate_pos])
                                              + cth * (free[i, 5] + terminal_time_s * free[i, rate_pos + 1]))
        row += 1
    # -- walls: n . (x_i, y_i) + s_wall >= standoff + n . h for the hits nearest
    # to the nominal position of step i; n from h toward the nominal position
    n_wall = 0
    used = np.zeros(n_hits, np.bool_)
    for ii in range(wall_steps.shape[0]):
        i = wall_steps[ii] - 1
        px, py = nominal_xy[i, 0], nominal_xy[i, 1]
        for h in range(n_hits):
            used[h] = False
        for _ in range(hits_per_step):
            best, best_d = -1, reach_m
            for h in range(n_hits):
                if used[h]:
                    continue
                dx, dy = px - hits_xy[h, 0], py - hits_xy[h, 1]
                dist = math.sqrt(dx * dx + dy * dy)
                if dist < best_d:
                    best, best_d = h, dist
            if best >= 0:
                used[best] = True
                hx, hy = hits_xy[best, 0], hits_xy[best, 1]
                nx, ny = px - hx, py - hy
                # a nominal point behind the hit (seen from the vehicle) would turn
                # the half-plane into the wall: take the vehicle's own direction
                vx, vy = x[8] - hx, x[10] - hy
                if nx * vx + ny * vy <= 0.0 or best_d < 1e-6:
                    nx, ny = vx, vy
                nn = math.sqrt(nx * nx + ny * ny)
                if nn > 1e-9:
                    nx, ny = nx / nn, ny / nn
                    for j in range(min(i + 1, m_moves)):
                        for k in range(ni):
                            a_rows[row, j * ni + k] = nx * g[i - j, 0, k] + ny * g[i - j, 1, k]
                    a_rows[row, nd + 1] = 1.0
                    b_lower[nz + row] = standoff_m + nx * hx + ny * hy - (nx * free[i, 0] + ny * free[i, 1])
                    b_upper[nz + row] = INF
                    row += 1
                    n_wall += 1
    n_rows = a_rows.shape[0]
    for r in range(row, n_rows):   # unused rows: no constraint
        b_lower[nz + r] = -INF
        b_upper[nz + r] = INF
    if not ok:
        return False, False, n_wall
    feasible = True
    for r in range(nd):
        if du_unc[r] < b_lower[r] - feas_tol or du_unc[r] > b_upper[r] + feas_tol:  # pragma: no mutate (the boundary of a tolerance)
            feasible = False
    if feasible:
        for r in range(row):
            acc = 0.0
            for c in range(nd):
                acc += a_rows[r, c] * du_unc[c]
            if acc < b_lower[nz + r] - feas_tol or acc > b_upper[nz + r] + feas_tol:
                feasible = False
                break
    return True, feasible, n_wall


@_kernels.compiled
def finish_step(g, free, du, m_moves, u_prev, mixer_inv, thrust_max, tol, pred_xy, nominal_xy,
                u_out, thrusts_out):
    """What follows the QP's solution ``du``: the input u = u_prev + du_0 and its
    rotor thrusts M^-1 u clipped to [0, T_max] (into ``u_out``, ``thrusts_out``),
    and the next step's nominal positions (this solution's predicted x, y, one
    step on, the last extrapolated linearly). Returns False, with ``u_out``
    set and ``thrusts_out`` unclipped, when a thrust leaves [-tol, T_max + tol]:
    the caller then applies the PFC's priority saturation."""
    in_range = _kernels.apply_increment(u_prev, du, mixer_inv, thrust_max, tol, u_out, thrusts_out)
    _kernels.predict_outputs(g, free, du, m_moves, 2, pred_xy)
    p = pred_xy.shape[0]
    for i in range(p - 1):
        nominal_xy[i, 0] = pred_xy[i + 1, 0]
        nominal_xy[i, 1] = pred_xy[i + 1, 1]
    nominal_xy[p - 1, 0] = 2.0 * pred_xy[p - 1, 0] - pred_xy[p - 2, 0]
    nominal_xy[p - 1, 1] = 2.0 * pred_xy[p - 1, 1] - pred_xy[p - 2, 1]
    return in_range
