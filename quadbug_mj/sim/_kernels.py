"""Compiled (numba) kernels of the simulation's hot path: the analytic model's Jacobians and
discretisation, the state read from MuJoCo, the ring's scan, contacts, the plant's rotor
commands and warning counters.

The controllers' kernels (which call the model's) are :mod:`quadbug_mj.control._kernels`.

Each is a few small array operations that numpy would spend microseconds of call
overhead on, once or several times a control period. The mathematics is documented in
:mod:`quadbug_mj.sim.dynamics` (eq. 7, Jacobians, the zero-order hold); the kernels
follow it line by line and the tests check them against finite differences, scipy's
expm and MuJoCo's own read-outs.

Compiled functions are cached on disk next to this file (``cache=True``), so
only the first run on a machine pays the compile time (a few seconds).
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Every kernel is compiled by numba and cached on disk (module doc). The cache flag
# changes no number a kernel computes, so its True -> False mutant is equivalent.
compiled = numba.njit(cache=True)  # pragma: no mutate

# indices of eq. 6 (duplicated as literals so the kernels compile standalone)
_PHI, _DPHI, _THETA, _DTHETA, _PSI, _DPSI, _Z, _DZ, _X, _DX, _Y, _DY = range(12)

# consts layout for the kernels
C_A1, C_A2, C_A3, C_A4, C_A5, C_B1, C_B2, C_B3, C_MASS, C_KF, C_FLOOR = range(11)


@compiled
def jacobians_kernel(x, u, consts, mixer_inv, spin_sign, a, b):
    """Fill A = df/dx (12 x 12) and B = df/du (12 x 4) of eq. 7, z up."""
    a1, a2, a3, a4, a5 = consts[C_A1], consts[C_A2], consts[C_A3], consts[C_A4], consts[C_A5]
    mass, kf, floor = consts[C_MASS], consts[C_KF], consts[C_FLOOR]
    dphi, dtheta, dpsi = x[_DPHI], x[_DTHETA], x[_DPSI]
    sph, cph = math.sin(x[_PHI]), math.cos(x[_PHI])
    sth, cth = math.sin(x[_THETA]), math.cos(x[_THETA])
    sps, cps = math.sin(x[_PSI]), math.cos(x[_PSI])
    # Omega_r (eq. 5) and its gradient in u: dW/dT = W / (2 T), T = M^-1 u
    wr = 0.0
    dwr = np.zeros(4)  # pragma: no mutate (one slot a rotor; a 5th would go unused)
    for i in range(4):
        t = 0.0
        for k in range(4):
            t += mixer_inv[i, k] * u[k]
        if t < floor:
            t = floor
        w = math.sqrt(t / kf)
        wr += spin_sign[i] * w
        c = spin_sign[i] * w / (2.0 * t)
        for k in range(4):
            dwr[k] += c * mixer_inv[i, k]
    u1m = u[0] / mass
    ux = cph * sth * cps + sph * sps
    uy = cph * sth * sps - sph * cps
    uz = cph * cth
    a.fill(0.0)
    b.fill(0.0)
    a[_PHI, _DPHI] = 1.0
    a[_DPHI, _DTHETA] = a1 * dpsi - a2 * wr
    a[_DPHI, _DPSI] = a1 * dtheta
    a[_THETA, _DTHETA] = 1.0
    a[_DTHETA, _DPHI] = a3 * dpsi + a4 * wr
    a[_DTHETA, _DPSI] = a3 * dphi
    a[_PSI, _DPSI] = 1.0
    a[_DPSI, _DPHI] = a5 * dtheta
    a[_DPSI, _DTHETA] = a5 * dphi
    a[_Z, _DZ] = 1.0
    a[_DZ, _PHI] = -sph * cth * u1m
    a[_DZ, _THETA] = -cph * sth * u1m
    a[_X, _DX] = 1.0
    a[_DX, _PHI] = (-sph * sth * cps + cph * sps) * u1m
    a[_DX, _THETA] = cph * cth * cps * u1m
    a[_DX, _PSI] = -uy * u1m          # d(u_x)/dpsi = -u_y
    a[_Y, _DY] = 1.0
    a[_DY, _PHI] = (-sph * sth * sps - cph * cps) * u1m
    a[_DY, _THETA] = cph * cth * sps * u1m
    a[_DY, _PSI] = ux * u1m           # d(u_y)/dpsi = u_x
    for k in range(4):
        b[_DPHI, k] = -a2 * dtheta * dwr[k]
        b[_DTHETA, k] = a4 * dphi * dwr[k]
    b[_DPHI, 1] += consts[C_B1]
    b[_DTHETA, 2] += consts[C_B2]
    b[_DPSI, 3] = consts[C_B3]
    b[_DZ, 0] = uz / mass
    b[_DX, 0] = ux / mass
    b[_DY, 0] = uy / mass


@compiled
def matmul_into(x, y, out):
    """out = x @ y with plain loops (at 12 x 12 a BLAS call costs more than the
    arithmetic)."""
    n, k = x.shape
    m = y.shape[1]
    for i in range(n):
        for j in range(m):
            s = 0.0
            for t in range(k):
                s += x[i, t] * y[t, j]
            out[i, j] = s


@compiled
def zoh_kernel(a, b, sample_time_s, order):
    """Ad = e^{AT}, Bd = int_0^T e^{As} ds B by a Horner-evaluated Taylor series:
    E = I + AT/2! + (AT)^2/3! + ... ; Ad = I + AT E ; Bd = T E B.

    A of eq. 7 has about 20 non-zeros in 144, so the products A E run over the
    non-zeros only.
    """
    n = len(a)
    rows = np.empty(n * n, np.int64)
    cols = np.empty(n * n, np.int64)
    vals = np.empty(n * n)
    nnz = 0
    for i in range(n):
        for j in range(n):
            if a[i, j] != 0.0:
                rows[nnz], cols[nnz], vals[nnz] = i, j, a[i, j] * sample_time_s
                nnz += 1
    e = np.eye(n)
    for t in range(nnz):
        e[rows[t], cols[t]] += vals[t] * (1.0 / order)
    prod = np.empty((n, n))
    for k in range(order - 1, 0, -1):
        prod.fill(0.0)
        for t in range(nnz):
            r, c, v = rows[t], cols[t], vals[t]
            for j in range(n):
                prod[r, j] += v * e[c, j]
        if k == 1:
            break
        for i in range(n):
            for j in range(n):
                e[i, j] = prod[i, j] * (1.0 / k) + (1.0 if i == j else 0.0)
    # now e = E and prod = AT E
    ad = prod
    for i in range(n):
        ad[i, i] += 1.0
    bd = np.empty((n, b.shape[1]))
    matmul_into(e, b, bd)
    for i in range(n):
        for j in range(b.shape[1]):
            bd[i, j] *= sample_time_s
    return ad, bd


@compiled
def scan_kernel(raw, site_xpos, site_xmat, cutoff, origins, dirs, dist):
    """Planar ring scan from rangefinder readings (see :mod:`quadbug_mj.sim.sensing`).

    raw: (n,) readings; site_xpos (n, 3), site_xmat (n, 9) of the sensor sites.
    Fills origins (n, 2), unit planar directions (n, 2), planar distances (n,)
    with inf where nothing is in range (reading <= 0 or >= cutoff) or the beam
    has no planar direction. (Outputs are passed in: returning arrays from a
    compiled function costs more than the loop.)
    """
    n = len(raw)
    for i in range(n):
        origins[i, 0] = site_xpos[i, 0]
        origins[i, 1] = site_xpos[i, 1]
        zx, zy = site_xmat[i, 2], site_xmat[i, 5]   # column 2 of the row-major 3x3
        norm = math.sqrt(zx * zx + zy * zy)
        if norm > 1e-9:
            dirs[i, 0], dirs[i, 1] = zx / norm, zy / norm
        else:
            dirs[i, 0], dirs[i, 1] = 1.0, 0.0
        r = raw[i]
        dist[i] = r * norm if (r > 0.0 and r < cutoff and norm > 1e-9) else np.inf


@compiled
def state_kernel(qpos, qvel, psi_prev, has_prev, out):
    """The paper's 12 states from a free joint's qpos (7) and qvel (6); see
    :func:`quadbug_mj.sim.dynamics.state_from_mujoco` for the conventions."""
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    s = max(-1.0, min(1.0, s))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    if has_prev:
        psi += 2.0 * math.pi * np.round((psi_prev - psi) / (2.0 * math.pi))
    p, q, r = qvel[3], qvel[4], qvel[5]
    sph, cph = math.sin(phi), math.cos(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    out[_PHI], out[_THETA], out[_PSI] = phi, theta, psi
    out[_DPHI] = p + (sph * q + cph * r) * tth
    out[_DTHETA] = cph * q - sph * r
    out[_DPSI] = (sph * q + cph * r) / cth
    out[_X], out[_Y], out[_Z] = qpos[0], qpos[1], qpos[2]
    out[_DX], out[_DY], out[_DZ] = qvel[0], qvel[1], qvel[2]


@compiled
def contacts_kernel(geom, dist, ncon, is_vehicle_geom):
    """(found, min_distance) over the contacts between a vehicle geom and any
    other geom: ``geom`` (ncon, 2) and ``dist`` (ncon,) of mjData.contact,
    ``is_vehicle_geom`` a 0/1 table over geom ids."""
    dmin = np.inf
    found = False
    for i in range(ncon):
        if is_vehicle_geom[geom[i, 0]] + is_vehicle_geom[geom[i, 1]] == 1:
            found = True
            if dist[i] < dmin:
                dmin = dist[i]
    return found, dmin


@compiled
def controls_kernel(thrusts, actuator_ids, spin, kf, jr, qvel, qvel_adr, xmat, body, ctrl, xfrc):
    """Write the rotor thrusts to ``ctrl`` and the rotors' gyroscopic torque
    Jr Omega_r (-q, p, 0) (body frame, Omega_r = sum_i spin_i sqrt(T_i / kf))
    to ``xfrc[body, 3:6]`` in the world frame (``xmat`` row-major body-to-world);
    see :meth:`quadbug_mj.sim.plant.Plant.set_controls`."""
    omega_r = 0.0
    for i in range(len(actuator_ids)):
        t = thrusts[i]
        ctrl[actuator_ids[i]] = t
        omega_r += spin[i] * math.sqrt(max(t, 0.0) / kf)
    h = jr * omega_r
    tx = -h * qvel[qvel_adr + 4]
    ty = h * qvel[qvel_adr + 3]
    for r in range(3):
        xfrc[body, 3 + r] = xmat[body, 3 * r] * tx + xmat[body, 3 * r + 1] * ty


@compiled
def far_kernel(qvel, qvel_adr, sample_time_s, clear_m):
    """True when twice the vehicle's reach over one period,
    (|v| + 0.5 |omega|) Ts + 2 g Ts^2, is less than ``clear_m`` (see
    :meth:`quadbug_mj.sim.plant.Plant._provably_far`)."""
    a = qvel_adr
    speed = math.sqrt(qvel[a] * qvel[a] + qvel[a + 1] * qvel[a + 1] + qvel[a + 2] * qvel[a + 2])
    spin = math.sqrt(qvel[a + 3] * qvel[a + 3] + qvel[a + 4] * qvel[a + 4] + qvel[a + 5] * qvel[a + 5])
    reach = (speed + 0.5 * spin) * sample_time_s + 2.0 * 9.81 * sample_time_s * sample_time_s
    return 2.0 * reach < clear_m


@compiled
def warnings_kernel(numbers, qpos, z_adr):
    """(sum of MuJoCo's warning counters, whether qpos[z_adr] is finite)."""
    n = 0
    for i in range(len(numbers)):
        n += numbers[i]
    return n, math.isfinite(qpos[z_adr])


@compiled
def hit_points_kernel(origins, dirs, dist, out):
    """out[:n] = origin + distance * direction of the beams with a finite
    distance, in beam order; returns n (RangeScan.points_xy without allocating)."""
    n = 0
    for i in range(len(dist)):
        d = dist[i]
        if d < np.inf:
            out[n, 0] = origins[i, 0] + d * dirs[i, 0]
            out[n, 1] = origins[i, 1] + d * dirs[i, 1]
            n += 1
    return n


@compiled
def free_joint_state_kernel(qpos_all, qvel_all, qpos_adr, qvel_adr, psi_prev, has_prev, out):
    """:func:`state_kernel` on the free joint at (qpos_adr, qvel_adr) of mjData's
    whole qpos and qvel (the slices are taken here, at no cost)."""
    state_kernel(qpos_all[qpos_adr:qpos_adr + 7], qvel_all[qvel_adr:qvel_adr + 6], psi_prev, has_prev, out)  # pragma: no mutate (state_kernel reads the first 7 and 6: a longer slice is the same state)


