"""Compiled (numba) kernels of the controllers' hot path.

One control step of the re-linearised PFC is a few dozen small matrix products
(12 x 12, p = 20 blocks). In numpy each product costs a microsecond or more of
call overhead on this project's machines, which put a step near 0.35 ms; the
same arithmetic compiled with numba takes a few tens of microseconds. The
mathematics is documented in :mod:`quadbug_mj.sim.dynamics` (eq. 7, Jacobians, whose
kernels this module calls) and :mod:`quadbug_mj.control.pfc` (eq. 14-26); the kernels
follow it line by line and the tests check them against finite differences, scipy's
expm and a plain numpy prediction.

Compiled functions are cached on disk next to this file (``cache=True``), so
only the first run on a machine pays the compile time (a few seconds).
"""

from __future__ import annotations

import math

import numpy as np

from quadbug_mj.sim._kernels import compiled, jacobians_kernel, matmul_into, zoh_kernel


@compiled
def pfc_kernel(x, x_prev, has_prev, u_prev, reference, alpha, n_tilt, n_vel, out_idx,
               q_diag, r_diag, m_moves, sample_time_s, order, consts, mixer_inv, spin_sign,
               want_prediction, du, predicted):
    """One unconstrained PFC solve (eq. 12-26), linearised at (x, u_prev).

    Args and outputs as :func:`pfc_problem`, plus: du (m*4,) the optimal
    increments (NaN if the Hessian is not positive definite); predicted: (p, 4)
    predicted (x, y, z, psi) when want_prediction, else untouched.
    """
    g, free, hess, rhs = pfc_problem(x, x_prev, has_prev, u_prev, reference, alpha, n_tilt, n_vel,
                                     out_idx, q_diag, r_diag, m_moves, sample_time_s, order, consts,
                                     mixer_inv, spin_sign)
    if not cholesky_solve(hess, rhs, du):
        du.fill(np.nan)
        return
    if want_prediction:          # free + Phi du, for overlays
        predict_outputs(g, free, du, m_moves, 4, predicted)


@compiled
def predict_outputs(g, free, du, m_moves, n_out, predicted):
    """predicted[i, o] = free[i, o] + sum_j G_{i-j}[o] du_j for the first n_out outputs."""
    p = g.shape[0]
    ni = g.shape[2]
    for i in range(p):
        for o in range(n_out):
            acc = free[i, o]
            for j in range(min(i + 1, m_moves)):
                for k in range(ni):
                    acc += g[i - j, o, k] * du[j * ni + k]
            predicted[i, o] = acc


@compiled
def cholesky_solve(hess, rhs, out):
    """out = hess^-1 rhs by Cholesky (H = L L', L z = rhs, L' out = z); False
    (out untouched) when hess is not positive definite."""
    nc = len(hess)
    chol = np.zeros((nc, nc))
    for r in range(nc):
        for c in range(r + 1):
            acc = hess[r, c]
            for t in range(c):
                acc -= chol[r, t] * chol[c, t]
            if r == c:
                if not acc > 0.0:
                    return False
                chol[r, r] = math.sqrt(acc)
            else:
                chol[r, c] = acc / chol[c, c]
    z = np.empty(nc)
    for r in range(nc):
        acc = rhs[r]
        for c in range(r):
            acc -= chol[r, c] * z[c]
        z[r] = acc / chol[r, r]
    for r in range(nc - 1, -1, -1):
        acc = z[r]
        for c in range(r + 1, nc):
            acc -= chol[c, r] * out[c]
        out[r] = acc / chol[r, r]
    return True


@compiled
def pfc_problem(x, x_prev, has_prev, u_prev, reference, alpha, n_tilt, n_vel, out_idx,
                q_diag, r_diag, m_moves, sample_time_s, order, consts, mixer_inv, spin_sign):
    """The condensed PFC problem (eq. 12-25), linearised at (x, u_prev):
    J(dU) = dU' H dU - 2 rhs' dU + const, minimiser H^-1 rhs (eq. 26 with Q).

    Args:
        reference: (p, 4) planned (x, y, z, psi) for k+1..k+p.
        alpha: exp(-Ts / tau) of the PFC reference trajectory, 0 for none.
        n_tilt, n_vel: 2 / 3 when roll-pitch / velocities are outputs, else 0;
            out_idx lists the output states in the order (x, y, z, psi,
            [phi, theta], [dx, dy, dz]).
        q_diag: (no,) output weights (the same at every predicted step);
        r_diag: (4,) input-increment weights (the same at every move).
    Returns:
        (g, free, hess, rhs): the step response G (p, no, 4), the free
        response (p, no), the Hessian H (m*4, m*4) and rhs (m*4,).

    G_d = C sum_{l<=d} Ad^l Bd is the step response; Phi is block lower-
    triangular Toeplitz with block (i, j) = G_{i-j}, and Q is the same at every
    step, so (Phi' Q Phi)_{jl} = sum_{s=0}^{p-1-l} G_{s+l-j}' Q G_s (j <= l) and
    (Phi' Q e)_j = sum_{i>=j} G_{i-j}' Q e_i: Phi itself is never formed.
    """
    p = reference.shape[0]
    no = len(out_idx)
    ni = 4
    a = np.empty((12, 12))
    b = np.empty((12, 4))
    jacobians_kernel(x, u_prev, consts, mixer_inv, spin_sign, a, b)
    ad, bd = zoh_kernel(a, b, sample_time_s, order)

    # reference of every output: PFC reference trajectory, zero tilt, path velocity
    ref = np.zeros((p, no))
    c0 = np.empty(4)  # pragma: no mutate (4 outputs x, y, z, psi; a 5th slot would go unused)
    for o in range(4):
        c0[o] = 2.0 * reference[0, o] - reference[1, o] if p > 1 else reference[0, o]  # pragma: no mutate (p >= 1: p > 1 and p != 1 agree)
    ap = 1.0
    for i in range(p):
        ap *= alpha
        for o in range(4):
            ref[i, o] = reference[i, o] - ap * (c0[o] - x[out_idx[o]])
    if n_vel:
        v0 = 4 + n_tilt
        for i in range(p):
            for o in range(3):
                prev = ref[i - 1, o] if i > 0 else x[out_idx[o]]
                ref[i, v0 + o] = (ref[i, o] - prev) / sample_time_s

    # step response G and free response y + C sum_{j<=i} Ad^j dx, by iterating
    # W_l = Ad^l Bd and v_l = Ad^l dx (matrix-vector work, no powers of Ad)
    g = np.empty((p, no, ni))
    free = np.empty((p, no))
    w_cur = bd.copy()
    w_next = np.empty((12, ni))
    v_cur = np.empty(12)
    v_next = np.empty(12)
    for c in range(12):
        v_cur[c] = x[c] - x_prev[c] if has_prev else 0.0
    cum = np.empty(no)
    for o in range(no):
        cum[o] = x[out_idx[o]]
    for i in range(p):
        for o in range(no):
            row = out_idx[o]
            for k in range(ni):
                g[i, o, k] = w_cur[row, k] + (g[i - 1, o, k] if i > 0 else 0.0)
        matmul_into(ad, w_cur, w_next)
        w_cur, w_next = w_next, w_cur
        if has_prev:
            for r in range(12):
                acc = 0.0
                for c in range(12):
                    acc += ad[r, c] * v_cur[c]
                v_next[r] = acc
            v_cur, v_next = v_next, v_cur
            for o in range(no):
                cum[o] += v_cur[out_idx[o]]
        for o in range(no):
            free[i, o] = cum[o]

    # Hessian: prefix sums over s of G_{s+d}' Q G_s; block (j, l), l - j = d, is
    # the prefix up to s = p - 1 - l
    nc = m_moves * ni
    hess = np.zeros((nc, nc))
    block = np.zeros((ni, ni))
    gq = np.empty((p, no, ni))
    for i in range(p):
        for o in range(no):
            for k in range(ni):
                gq[i, o, k] = g[i, o, k] * q_diag[o]
    for d in range(m_moves):
        block.fill(0.0)
        for s in range(p - d):
            for k1 in range(ni):
                for k2 in range(ni):
                    acc = 0.0
                    for o in range(no):
                        acc += gq[s + d, o, k1] * g[s, o, k2]
                    block[k1, k2] += acc
            l = p - 1 - s
            if l < m_moves and l - d >= 0:
                j = l - d
                for k1 in range(ni):
                    for k2 in range(ni):
                        hess[j * ni + k1, l * ni + k2] = block[k1, k2]
                        hess[l * ni + k2, j * ni + k1] = block[k1, k2]
    for k in range(nc):
        hess[k, k] += r_diag[k % ni]
    rhs = np.zeros(nc)
    for j in range(m_moves):
        for i in range(j, p):
            for o in range(no):
                e = ref[i, o] - free[i, o]
                for k in range(ni):
                    rhs[j * ni + k] += gq[i - j, o, k] * e

    return g, free, hess, rhs


@compiled
def copy_finite_points(pts, out):
    """Copy the first min(len(pts), len(out)) rows of pts into out; returns
    (rows copied, every value of pts finite)."""
    finite = True
    for i in range(pts.shape[0]):
        if not (math.isfinite(pts[i, 0]) and math.isfinite(pts[i, 1])):
            finite = False
    n = min(pts.shape[0], out.shape[0])
    for i in range(n):
        out[i, 0] = pts[i, 0]
        out[i, 1] = pts[i, 1]
    return n, finite


@compiled
def apply_increment(u_prev, du, mixer_inv, thrust_max, tol, u_out, thrusts_out):
    """u = u_prev + du[:4] and its rotor thrusts M^-1 u (into ``u_out``,
    ``thrusts_out``). Returns True when every thrust is in [-tol, T_max + tol],
    and then clips them to [0, T_max]; False leaves them unclipped (the caller
    saturates u by priority)."""
    ni = 4
    for k in range(ni):
        u_out[k] = u_prev[k] + du[k]
    in_range = True
    for r in range(ni):
        t = 0.0
        for k in range(ni):
            t += mixer_inv[r, k] * u_out[k]
        thrusts_out[r] = t
        if t < -tol or t > thrust_max + tol:
            in_range = False
    if in_range:
        for r in range(ni):
            thrusts_out[r] = min(max(thrusts_out[r], 0.0), thrust_max)
    return in_range
