"""An error-state Kalman filter: position, velocity, attitude, gyro and accelerometer biases,
and the position fix's time-correlated error.

The structure of a small autopilot's navigation filter (Sola 2017, "Quaternion
kinematics for the error-state Kalman filter", arXiv 1711.02508, sections 5-7;
PX4's EKF2 as the practical anchor): the IMU drives a nominal state, the filter
keeps the covariance of the small error about it, a fix corrects the error, the
error is injected into the nominal state and reset.

Nominal state (19 numbers): position p, velocity v (world, z up), attitude q
(w, x, y, z; body to world), gyro bias b_g, accelerometer bias b_a (body), and f,
the position fix's Gauss-Markov error (world). Error state (18): dp, dv, dtheta
(a rotation in the body frame: R_true = R exp([dtheta]x)), db_g, db_a, df.

Every control period Ts, with the accelerometer's specific force a_m and the gyro's
rate read at the period's end (and the gyro's previous reading w_0):

    w = (w_0 + w_m) / 2 - b_g                    (the trapezoid; exact for a linear rate)
    q' = q (x) exp(w Ts),       R = R(q (x) exp(w Ts / 2))   (the period's mid attitude)
    a = R (a_m - b_a) + g,      p' = p + Ts v + Ts^2 a / 2,    v' = v + Ts a
    b_g' = b_g,  b_a' = b_a,    f' = phi f,  phi = exp(-Ts / tau_f)

and the error's transition, the exact first-order Jacobian of that propagation
(Sola's eq. 269 with the mid attitude; [.]x the cross-product matrix, J_r SO(3)'s
right Jacobian, h = exp(w Ts / 2), a = a_m - b_a)

    d(a_w) = -R(q) [R(h) a]x dtheta + Ts/2 R [a]x J_r(w Ts/2) db_g - R db_a
    dp' = dp + Ts dv + Ts^2/2 d(a_w),     dv' = dv + Ts d(a_w)
    dtheta' = exp(w Ts)' dtheta - Ts J_r(w Ts) db_g
    db_g' = db_g,  db_a' = db_a,  df' = phi df

with the noise Q: the accelerometer's per-period sigma_a on (p, v) through
(Ts^2/2, Ts), the gyro's sigma_g Ts on dtheta, the biases' random walks
sigma_bw^2 Ts, and the fix error's sigma_f^2 (1 - phi^2) (plus a walk's w^2 Ts,
with phi = 1 when the fix has a walk and no Gauss-Markov error). A fix z = p + f + n,
n ~ N(0, sigma_n^2) per axis, is fused with H = [I 0 0 0 0 I]; the correction is
injected (q (x) exp(dtheta)) and the covariance reset with G = blockdiag(I, I,
I - [dtheta / 2]x, I, I, I) (Sola's eq. 287).

Without a magnetometer the yaw and the gyro's z bias are observed only while the
vehicle accelerates horizontally (the thrust turned by a yaw error reads as a
horizontal acceleration): in a hover they drift at the rate of b_g's z error.
Roll and pitch, and the horizontal accelerometer biases, are observed through the
fixes (a tilt error e reads as a world acceleration g e; a bias as a constant one,
and a gyro bias as a growing one).

A fix that is D periods old (latency) is fused at its own period and the stored
IMU inputs carry the estimate forward again: the estimate is the one a filter
that had the fix on time would give, replayed as now (:meth:`step_state`).

One compiled call a period (:func:`_eskf_period`); :class:`ErrorStateKalmanFilter`
is its interface, the shape of :class:`quadbug_mj.estimation.InertialKalmanFilter`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from quadbug_mj.sim._kernels import state_kernel

__all__ = ["EskfSettings", "ErrorStateKalmanFilter", "NOMINAL_SIZE", "ERROR_SIZE", "ESKF_ACCEL_FLOOR_MPS2",
           "ESKF_GYRO_BIAS_FLOOR_RADPS", "ESKF_ACCEL_BIAS_FLOOR_MPS2", "ESKF_GYRO_WALK_FLOOR", "ESKF_ACCEL_WALK_FLOOR"]

NOMINAL_SIZE = 19
ERROR_SIZE = 18

#: The error-state filter's floors (:mod:`.eskf`), what it assumes beyond the sensors'
#: settings: the acceleration input's noise a period (what one sample held over a
#: period misses), and the biases' initial sigmas and random walks when the IMU's
#: settings give none (small: a filter told of a bias the sensor has not is
#: conservative, its NEES low). Set so that the NEES and NIS of paper-2 lie inside
#: their chi-square 95 % bounds in five worlds on two fresh draws of 12 seeds
#: (tests/test_faithful_world.py flies a third; the settings' defaults).
ESKF_ACCEL_FLOOR_MPS2 = 0.01
ESKF_GYRO_BIAS_FLOOR_RADPS = 1e-6
ESKF_ACCEL_BIAS_FLOOR_MPS2 = 1e-5
ESKF_GYRO_WALK_FLOOR = 1e-8
ESKF_ACCEL_WALK_FLOOR = 1e-7


@dataclass(frozen=True)
class EskfSettings:
    """The filter's assumed noises (matched to the simulated sensors by
    :class:`~quadbug_mj.disturbances.DisturbedWorld`). Sigmas are per axis.

    Attributes:
        sample_time_s: Ts.
        accel_sigma_mps2: the acceleration input's white noise per period (the
            accelerometer's plus what holding one sample over a period misses).
        gyro_sigma_radps: the rate input's white noise per period.
        fix_sigma_m: the fix's white noise.
        fix_markov_sigma_m, fix_markov_time_s: the fix's Gauss-Markov error
            (stationary sigma, correlation time); sigma 0: none.
        fix_walk: a random walk of the fix's error [m/sqrt(s)], modelled in the same
            state (with no Gauss-Markov error: phi = 1, the walk alone).
        gyro_bias_sigma_radps, accel_bias_sigma_mps2: the biases' initial sigmas
            (the sensors' turn-on bias).
        gyro_bias_walk, accel_bias_walk: their random walks [rad/s/sqrt(s)],
            [m/s^2/sqrt(s)].
        initial_position_sigma_m, initial_velocity_sigma_mps,
        initial_attitude_sigma_rad: the start's uncertainty.
        max_delay_steps: the oldest fix (in periods) the filter replays.
    """

    sample_time_s: float
    accel_sigma_mps2: float
    gyro_sigma_radps: float
    fix_sigma_m: float
    fix_markov_sigma_m: float = 0.0
    fix_markov_time_s: float = 1.0
    fix_walk: float = 0.0
    gyro_bias_sigma_radps: float = ESKF_GYRO_BIAS_FLOOR_RADPS
    accel_bias_sigma_mps2: float = ESKF_ACCEL_BIAS_FLOOR_MPS2
    gyro_bias_walk: float = ESKF_GYRO_WALK_FLOOR
    accel_bias_walk: float = ESKF_ACCEL_WALK_FLOOR
    initial_position_sigma_m: float = 1e-3
    initial_velocity_sigma_mps: float = 1e-2
    initial_attitude_sigma_rad: float = 1e-3
    gravity_mps2: float = 9.81
    max_delay_steps: int = 0

    def __post_init__(self) -> None:
        for name in ("sample_time_s", "accel_sigma_mps2", "gyro_sigma_radps", "fix_markov_time_s",
                     "gyro_bias_sigma_radps", "accel_bias_sigma_mps2", "gyro_bias_walk", "accel_bias_walk",
                     "initial_position_sigma_m", "initial_velocity_sigma_mps", "initial_attitude_sigma_rad",
                     "gravity_mps2"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"EskfSettings.{name} must be a number > 0, got {v!r}")
        for name in ("fix_sigma_m", "fix_markov_sigma_m", "fix_walk"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"EskfSettings.{name} must be a number >= 0, got {v!r}")
        if not (isinstance(self.max_delay_steps, int) and self.max_delay_steps >= 0):
            raise ValueError(f"EskfSettings.max_delay_steps must be a whole number >= 0, "
                             f"got {self.max_delay_steps!r}")


# -- compiled arithmetic ---------------------------------------------------------------
@numba.njit(cache=True)
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):  # pragma: no cover - compiled
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3, a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1, a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@numba.njit(cache=True)
def _qexp(wx, wy, wz, t):  # pragma: no cover - compiled
    """exp of the rotation vector (wx, wy, wz) t as a unit quaternion."""
    n = math.sqrt(wx * wx + wy * wy + wz * wz)
    if n * t < 1e-12:
        return 1.0, 0.5 * wx * t, 0.5 * wy * t, 0.5 * wz * t
    half = 0.5 * n * t
    s = math.sin(half) / n
    return math.cos(half), s * wx, s * wy, s * wz


@numba.njit(cache=True)
def _rot(q0, q1, q2, q3, r):  # pragma: no cover - compiled
    """R(q) into r (3, 3), body to world."""
    r[0, 0] = 1 - 2 * (q2 * q2 + q3 * q3)
    r[0, 1] = 2 * (q1 * q2 - q0 * q3)
    r[0, 2] = 2 * (q1 * q3 + q0 * q2)
    r[1, 0] = 2 * (q1 * q2 + q0 * q3)
    r[1, 1] = 1 - 2 * (q1 * q1 + q3 * q3)
    r[1, 2] = 2 * (q2 * q3 - q0 * q1)
    r[2, 0] = 2 * (q1 * q3 - q0 * q2)
    r[2, 1] = 2 * (q2 * q3 + q0 * q1)
    r[2, 2] = 1 - 2 * (q1 * q1 + q2 * q2)


@numba.njit(cache=True)
def _right_jacobian(vx, vy, vz, out):  # pragma: no cover - compiled
    """SO(3)'s right Jacobian J_r(v) into out (3, 3) (Sola 2017, eq. 143)."""
    n2 = vx * vx + vy * vy + vz * vz
    n = math.sqrt(n2)
    if n < 1e-6:  # the series: I - [v]x / 2 + [v]x^2 / 6 (the next terms are below 1e-13)
        a, b = 0.5, 1.0 / 6.0
    else:
        a = (1.0 - math.cos(n)) / n2
        b = (n - math.sin(n)) / (n2 * n)
    # [v]x and [v]x^2 = v v' - |v|^2 I
    k = ((0.0, -vz, vy), (vz, 0.0, -vx), (-vy, vx, 0.0))
    v = (vx, vy, vz)
    for i in range(3):
        for j in range(3):
            k2 = v[i] * v[j] - (n2 if i == j else 0.0)
            out[i, j] = (1.0 if i == j else 0.0) - a * k[i][j] + b * k2


@numba.njit(cache=True)
def _predict(x, p, u, ts, gravity, noise, phi, f_mat, tmp, r, rt):  # pragma: no cover - compiled
    """One period of the module doc's prediction, in place on x (19) and p (18, 18),
    with F the exact first-order Jacobian of this very propagation (tested against
    finite differences). u: accel (3), previous gyro (3), gyro (3). noise: sigma_a^2,
    sigma_g^2, walk_g^2, walk_a^2, and the fix error's variance added a period.
    f_mat, tmp (18, 18), r, rt (3, 3): scratch (f_mat holds F afterwards)."""
    wx = 0.5 * (u[3] + u[6]) - x[10]
    wy = 0.5 * (u[4] + u[7]) - x[11]
    wz = 0.5 * (u[5] + u[8]) - x[12]
    q0, q1, q2, q3 = x[6], x[7], x[8], x[9]
    h0, h1, h2, h3 = _qexp(wx, wy, wz, 0.5 * ts)
    m0, m1, m2, m3 = _qmul(q0, q1, q2, q3, h0, h1, h2, h3)
    d0, d1, d2, d3 = _qexp(wx, wy, wz, ts)
    n0, n1, n2, n3 = _qmul(q0, q1, q2, q3, d0, d1, d2, d3)
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    _rot(m0, m1, m2, m3, r)    # R_m: the period's mid attitude
    _rot(d0, d1, d2, d3, rt)   # exp(w Ts): its transpose is the attitude error's transition
    rq = np.empty((3, 3))
    rh = np.empty((3, 3))
    _rot(q0, q1, q2, q3, rq)
    _rot(h0, h1, h2, h3, rh)
    ax = u[0] - x[13]
    ay = u[1] - x[14]
    az = u[2] - x[15]
    h = 0.5 * ts * ts
    for i in range(3):
        ai = r[i, 0] * ax + r[i, 1] * ay + r[i, 2] * az
        if i == 2:
            ai -= gravity
        x[i] += ts * x[3 + i] + h * ai
        x[3 + i] += ts * ai
    x[6], x[7], x[8], x[9] = n0 / nn, n1 / nn, n2 / nn, n3 / nn
    for i in range(16, 19):
        x[i] *= phi
    # the couplings (module doc), exactly to first order:
    #   d(a_world) = -R(q) [R(h) a]x dtheta + (Ts / 2) R_m [a]x J_r(w Ts / 2) db_g - R_m db_a
    #   dtheta' = exp(w Ts)' dtheta - Ts J_r(w Ts) db_g
    b0 = rh[0, 0] * ax + rh[0, 1] * ay + rh[0, 2] * az
    b1 = rh[1, 0] * ax + rh[1, 1] * ay + rh[1, 2] * az
    b2 = rh[2, 0] * ax + rh[2, 1] * ay + rh[2, 2] * az
    m_theta = np.empty((3, 3))   # R(q) [b]x
    m_bg = np.empty((3, 3))      # R_m [a]x J_r(w Ts / 2)
    jr_half = np.empty((3, 3))
    jr = np.empty((3, 3))
    _right_jacobian(wx * 0.5 * ts, wy * 0.5 * ts, wz * 0.5 * ts, jr_half)
    _right_jacobian(wx * ts, wy * ts, wz * ts, jr)
    ra = np.empty((3, 3))        # R_m [a]x
    for i in range(3):
        m_theta[i, 0] = rq[i, 1] * b2 - rq[i, 2] * b1
        m_theta[i, 1] = -rq[i, 0] * b2 + rq[i, 2] * b0
        m_theta[i, 2] = rq[i, 0] * b1 - rq[i, 1] * b0
        ra[i, 0] = r[i, 1] * az - r[i, 2] * ay
        ra[i, 1] = -r[i, 0] * az + r[i, 2] * ax
        ra[i, 2] = r[i, 0] * ay - r[i, 1] * ax
    for i in range(3):
        for j in range(3):
            m_bg[i, j] = ra[i, 0] * jr_half[0, j] + ra[i, 1] * jr_half[1, j] + ra[i, 2] * jr_half[2, j]
    for i in range(18):
        for j in range(18):
            f_mat[i, j] = 0.0
        f_mat[i, i] = 1.0
    half_ts = 0.5 * ts
    for i in range(3):
        f_mat[i, 3 + i] = ts
        f_mat[15 + i, 15 + i] = phi
        for j in range(3):
            f_mat[6 + i, 6 + j] = rt[j, i]
            f_mat[6 + i, 9 + j] = -ts * jr[i, j]
            f_mat[3 + i, 6 + j] = -ts * m_theta[i, j]
            f_mat[i, 6 + j] = -h * m_theta[i, j]
            f_mat[3 + i, 9 + j] = ts * half_ts * m_bg[i, j]
            f_mat[i, 9 + j] = h * half_ts * m_bg[i, j]
            f_mat[3 + i, 12 + j] = -ts * r[i, j]
            f_mat[i, 12 + j] = -h * r[i, j]
    # P' = F P F' + Q
    for i in range(18):
        for j in range(18):
            s = 0.0
            for k in range(18):
                fik = f_mat[i, k]
                if fik != 0.0:
                    s += fik * p[k, j]
            tmp[i, j] = s
    for i in range(18):
        for j in range(i, 18):
            s = 0.0
            for k in range(18):
                fjk = f_mat[j, k]
                if fjk != 0.0:
                    s += tmp[i, k] * fjk
            p[i, j] = s
            p[j, i] = s
    sa2, sg2, wg2, wa2, sf2 = noise[0], noise[1], noise[2], noise[3], noise[4]
    for i in range(3):
        p[i, i] += sa2 * h * h
        p[i, 3 + i] += sa2 * h * ts
        p[3 + i, i] += sa2 * h * ts
        p[3 + i, 3 + i] += sa2 * ts * ts
        p[6 + i, 6 + i] += sg2 * ts * ts
        p[9 + i, 9 + i] += wg2 * ts
        p[12 + i, 12 + i] += wa2 * ts
        p[15 + i, 15 + i] += sf2


@numba.njit(cache=True)
def _update(x, p, z, r_var, pht, k_gain, tmp):  # pragma: no cover - compiled
    """Fuse a fix z = p + f + n (module doc), in place; returns the NIS."""
    for i in range(18):
        for j in range(3):
            pht[i, j] = p[i, j] + p[i, 15 + j]
    s = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            s[i, j] = pht[i, j] + pht[15 + i, j]
        s[i, i] += r_var
    # the 3 x 3 inverse (symmetric positive definite): adjugate over determinant
    a, b, c = s[0, 0], s[0, 1], s[0, 2]
    d, e, f = s[1, 1], s[1, 2], s[2, 2]
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * c00 + b * c01 + c * c02
    si = np.empty((3, 3))
    si[0, 0], si[0, 1], si[0, 2] = c00 / det, c01 / det, c02 / det
    si[1, 1], si[1, 2] = (a * f - c * c) / det, (b * c - a * e) / det
    si[2, 2] = (a * d - b * b) / det
    si[1, 0], si[2, 0], si[2, 1] = si[0, 1], si[0, 2], si[1, 2]
    innov = np.empty(3)
    for i in range(3):
        innov[i] = z[i] - x[i] - x[16 + i]
    nis = 0.0
    for i in range(3):
        for j in range(3):
            nis += innov[i] * si[i, j] * innov[j]
    for i in range(18):
        for j in range(3):
            k_gain[i, j] = pht[i, 0] * si[0, j] + pht[i, 1] * si[1, j] + pht[i, 2] * si[2, j]
    dx = np.empty(18)
    for i in range(18):
        dx[i] = k_gain[i, 0] * innov[0] + k_gain[i, 1] * innov[1] + k_gain[i, 2] * innov[2]
    # P = P - K (P H')'
    for i in range(18):
        for j in range(i, 18):
            v = p[i, j] - (k_gain[i, 0] * pht[j, 0] + k_gain[i, 1] * pht[j, 1] + k_gain[i, 2] * pht[j, 2])
            p[i, j] = v
            p[j, i] = v
    # inject
    for i in range(6):
        x[i] += dx[i]
    e0, e1, e2, e3 = _qexp(dx[6], dx[7], dx[8], 1.0)
    q0, q1, q2, q3 = _qmul(x[6], x[7], x[8], x[9], e0, e1, e2, e3)
    nq = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    x[6], x[7], x[8], x[9] = q0 / nq, q1 / nq, q2 / nq, q3 / nq
    for i in range(9, 18):
        x[i + 1] += dx[i]
    # reset: P = G P G', G = I except its attitude block I - [dtheta / 2]x
    hx, hy, hz = 0.5 * dx[6], 0.5 * dx[7], 0.5 * dx[8]
    g = np.array([[1.0, hz, -hy], [-hz, 1.0, hx], [hy, -hx, 1.0]])
    for i in range(18):          # rows 6..8 of G P
        for j in range(3):
            tmp[j, i] = g[j, 0] * p[6, i] + g[j, 1] * p[7, i] + g[j, 2] * p[8, i]
    for i in range(18):
        for j in range(3):
            p[6 + j, i] = tmp[j, i]
    for i in range(18):          # columns 6..8 of (G P) G'
        for j in range(3):
            tmp[j, i] = p[i, 6] * g[j, 0] + p[i, 7] * g[j, 1] + p[i, 8] * g[j, 2]
    for i in range(18):
        for j in range(3):
            p[i, 6 + j] = tmp[j, i]
    return nis


@numba.njit(cache=True)
def _state12(x, gyro, psi_prev, has_psi, qpos, qvel, out):  # pragma: no cover - compiled
    for i in range(3):
        qpos[i] = x[i]
        qvel[i] = x[3 + i]
        qvel[3 + i] = gyro[i] - x[10 + i]
    qpos[3], qpos[4], qpos[5], qpos[6] = x[6], x[7], x[8], x[9]
    state_kernel(qpos, qvel, psi_prev, has_psi, out)


@numba.njit(cache=True)
def _eskf_period(x, p, u, k, fix_period, z, hist_x, hist_p, hist_u, ts, gravity, noise, phi, r_var,
                 f_mat, tmp, r, rt, pht, k_gain, psi_prev, has_psi, qpos, qvel,
                 out):  # pragma: no cover - compiled
    """Period k -> k + 1 with the inputs u, and a fix of period ``fix_period`` (-1: none)
    replayed from its period (module doc), then the 12-state estimate into ``out``.
    The history holds H = len(hist_x) periods (slot i % H). Returns the fix's NIS (-1
    without a fix)."""
    nis = _eskf_advance(x, p, u, k, fix_period, z, hist_x, hist_p, hist_u, ts, gravity, noise, phi,
                        r_var, f_mat, tmp, r, rt, pht, k_gain)
    _state12(x, u[6:9], psi_prev, has_psi, qpos, qvel, out)
    return nis


@numba.njit(cache=True)
def _eskf_advance(x, p, u, k, fix_period, z, hist_x, hist_p, hist_u, ts, gravity, noise, phi, r_var,
                  f_mat, tmp, r, rt, pht, k_gain):  # pragma: no cover - compiled
    """:func:`_eskf_period` without the 12-state output."""
    n_hist = hist_x.shape[0]
    _predict(x, p, u, ts, gravity, noise, phi, f_mat, tmp, r, rt)
    slot_u = k % n_hist
    for i in range(9):
        hist_u[slot_u, i] = u[i]
    slot = (k + 1) % n_hist
    hist_x[slot, :] = x
    hist_p[slot, :, :] = p
    if fix_period < 0:
        return -1.0
    j = fix_period
    if j == k + 1:  # on time
        nis = _update(x, p, z, r_var, pht, k_gain, tmp)
        hist_x[slot, :] = x
        hist_p[slot, :, :] = p
        return nis
    sj = j % n_hist
    x[:] = hist_x[sj]
    p[:, :] = hist_p[sj]
    nis = _update(x, p, z, r_var, pht, k_gain, tmp)
    hist_x[sj, :] = x
    hist_p[sj, :, :] = p
    for i in range(j, k + 1):
        _predict(x, p, hist_u[i % n_hist], ts, gravity, noise, phi, f_mat, tmp, r, rt)
        hist_x[(i + 1) % n_hist, :] = x
        hist_p[(i + 1) % n_hist, :, :] = p
    return nis


class ErrorStateKalmanFilter:
    """The filter of the module doc: ``start`` once, then ``step_state`` every period."""

    def __init__(self, settings: EskfSettings) -> None:
        self.settings = settings
        s = settings
        self._ts = float(s.sample_time_s)
        markov = s.fix_markov_sigma_m > 0
        self._phi = math.exp(-s.sample_time_s / s.fix_markov_time_s) if markov else 1.0
        q_fix = s.fix_markov_sigma_m ** 2 * (1.0 - self._phi ** 2) + s.fix_walk ** 2 * s.sample_time_s
        self._noise = np.array([s.accel_sigma_mps2 ** 2, s.gyro_sigma_radps ** 2, s.gyro_bias_walk ** 2,
                                s.accel_bias_walk ** 2, q_fix])
        self._r = max(s.fix_sigma_m, 1e-6) ** 2
        n_hist = s.max_delay_steps + 1
        self._hist_x = np.zeros((n_hist, NOMINAL_SIZE))
        self._hist_p = np.zeros((n_hist, ERROR_SIZE, ERROR_SIZE))
        self._hist_u = np.zeros((n_hist, 9))
        self._scratch = (np.zeros((18, 18)), np.zeros((18, 18)), np.zeros((3, 3)), np.zeros((3, 3)),
                         np.zeros((18, 3)), np.zeros((18, 3)))
        self._u = np.zeros(9)
        self._z = np.zeros(3)
        self._qpos, self._qvel, self._out = np.zeros(7), np.zeros(6), np.zeros(12)
        self.k = 0
        self.last_nis = -1.0

    def start(self, position_m, velocity_mps, quat_wxyz, gyro_radps) -> None:
        """Start at a known position, velocity and attitude; the biases unknown
        (zero, with their turn-on sigmas), the fix error at zero with its sigma."""
        s = self.settings
        x = np.zeros(NOMINAL_SIZE)
        x[0:3] = position_m
        x[3:6] = velocity_mps
        q = np.asarray(quat_wxyz, float)
        x[6:10] = q / np.linalg.norm(q)
        self._x = x
        sig = np.repeat([s.initial_position_sigma_m, s.initial_velocity_sigma_mps, s.initial_attitude_sigma_rad,
                         s.gyro_bias_sigma_radps, s.accel_bias_sigma_mps2, max(s.fix_markov_sigma_m, 0.0)], 3)
        self._p = np.diag(sig ** 2)
        self._u[6:9] = gyro_radps
        self._hist_x[0] = x
        self._hist_p[0] = self._p
        self.k = 0
        self.last_nis = -1.0

    def step_state(self, accel_mps2, gyro_radps, fix, psi_prev: float | None = None) -> np.ndarray:
        """Advance from period k to k + 1 with the IMU read at the end of the period and an
        optional fix (the period it measures, the position), and return the paper's
        12-state estimate. ValueError for a fix from the future or older than kept."""
        u = self._u
        u[3:6] = u[6:9]
        u[0:3] = accel_mps2
        u[6:9] = gyro_radps
        j = -1
        if fix is not None:
            j = int(fix[0])
            if not (self.k + 1 - self.settings.max_delay_steps <= j <= self.k + 1):
                raise ValueError(f"a fix for period {j} arrived at period {self.k + 1}: the filter replays "
                                 f"fixes up to {self.settings.max_delay_steps} periods old (max_delay_steps)")
            self._z[:] = fix[1]
        f_mat, tmp, r, rt, pht, kg = self._scratch
        nis = _eskf_period(self._x, self._p, u, self.k, j, self._z, self._hist_x, self._hist_p, self._hist_u,
                           self._ts, self.settings.gravity_mps2, self._noise, self._phi, self._r,
                           f_mat, tmp, r, rt, pht, kg, 0.0 if psi_prev is None else float(psi_prev),
                           psi_prev is not None, self._qpos, self._qvel, self._out)
        self.last_nis = nis  # -1: no fix this period
        self.k += 1
        return self._out.copy()

    def state(self, psi_prev: float | None = None) -> np.ndarray:
        """The paper's 12-state estimate (body rates: the last gyro reading less its bias)."""
        _state12(self._x, self._u[6:9], 0.0 if psi_prev is None else float(psi_prev), psi_prev is not None,
                 self._qpos, self._qvel, self._out)
        return self._out.copy()

    @property
    def position(self) -> np.ndarray:
        return self._x[0:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self._x[3:6].copy()

    @property
    def attitude_wxyz(self) -> np.ndarray:
        return self._x[6:10].copy()

    @property
    def gyro_bias(self) -> np.ndarray:
        return self._x[10:13].copy()

    @property
    def accel_bias(self) -> np.ndarray:
        return self._x[13:16].copy()

    @property
    def fix_error(self) -> np.ndarray:
        return self._x[16:19].copy()

    @property
    def P(self) -> np.ndarray:
        """The (18, 18) covariance of the error state (dp, dv, dtheta, db_g, db_a, df)."""
        return self._p.copy()

    @property
    def covariance_view(self) -> np.ndarray:
        """The (18, 18) covariance itself, not a copy (read it, never write it)."""
        return self._p

    def covariance(self) -> np.ndarray:
        """(6, 6) covariance of (x, y, z, vx, vy, vz)."""
        return self._p[:6, :6].copy()

    def attitude_sigma_rad(self) -> np.ndarray:
        """The attitude error's sigma about the body axes."""
        return np.sqrt(np.diag(self._p)[6:9])
