"""State estimation: what the controller and planner fly on when the state is not exact.

One interface, :class:`InertialKalmanFilter`: every control period Ts it takes
MuJoCo's IMU (accelerometer, gyro; ``imu_accel`` / ``imu_gyro`` of
``models/quadrotor.xml``) and, when one arrives, a position fix, and returns the
paper's 12-state estimate. numpy only (no mujoco): the glue that reads MuJoCo's
sensors is :class:`quadbug_mj.disturbances.DisturbedWorld`.

The design (a loosely coupled inertial navigation filter, the usual structure of a
small autopilot's position estimator):

* Attitude: the gyro integrated, q_{k+1} = q_k (x) exp(Ts w_bar / 2) with w_bar the
  mean of the body rates read at t_k and t_{k+1} (trapezoid; exact for a rate that
  changes linearly over the period). Started from the known start attitude. The
  rate states are the gyro's body rates turned into Euler rates (the one
  conversion in :func:`quadbug_mj.sim.dynamics.state_from_mujoco`). Why not an attitude
  Kalman filter: without a magnetometer, and under accelerations, the
  accelerometer does not observe roll and pitch on a multirotor (it reads the
  thrust, not gravity), so there is nothing to correct the integrated attitude
  with; its error grows only with the gyro's noise (sigma_g sqrt(Ts t): 0.1 deg in
  a minute at 0.002 rad/s), and is below the resolution of the tests without it.
* Position, velocity and an acceleration bias, per world axis, the linear Kalman
  filter of

      p_{k+1} = p_k + Ts v_k + Ts^2 / 2 (a_k - b_k),   v_{k+1} = v_k + Ts (a_k - b_k),
      b_{k+1} = b_k + w_b,                              a_k = R(q_{k+1}) f_k + g,
      Q = sigma_a^2 G G' + diag(0, 0, sigma_b^2),       G = (Ts^2 / 2, Ts, 0)'

  with f_k the accelerometer's specific force at the end of the period (MuJoCo's
  sensor stage of the period's last physics step: the forces of that period,
  thrust and drag included), and the fix z = p + N(0, sigma_p^2). The three axes
  share the model; x and y share one 3 x 3 covariance, z has its own (its bias
  walks slower: a tilt error moves z's acceleration only to second order).
  sigma_a^2 = sigma_imu^2 + sigma_model^2: the accelerometer's noise plus the
  error of holding one sample over the period, on x and y (sigma_model 0.03 m/s^2:
  the thrust turns within a period while the vehicle tilts); on z the accelerometer's
  noise with a floor of 0.01 m/s^2. These were tuned so that the normalised
  estimation error (NEES) of the paper's scenario 2 matches its dimension
  (tests/test_disturbed_flights.py). The bias b
  takes up what the integrated attitude gets wrong: a tilt error e reads as a
  world acceleration g e. Its random walk per period on x and y, sigma_b = g Ts
  hypot(sigma_g, 0.0005 rad/s), follows the gyro's noise sigma_g, with a floor for the
  error of integrating rates sampled at 50 Hz; on z, g Ts 0.0005 rad/s. Without it, a gyro noise of 0.002 rad/s let the vehicle wander 2 cm
  (median) from a hover point following the drifting estimate; with it, 0.5 cm.
* A fix that is D periods old updates the stored estimate of its period, and the
  stored IMU inputs carry it forward again (exact for a linear filter).

Arrival with an estimated state is judged on the estimate and scored on the truth
(:mod:`quadbug_mj.mission.assembly`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from quadbug_mj.estimation.eskf import (ESKF_ACCEL_BIAS_FLOOR_MPS2, ESKF_ACCEL_FLOOR_MPS2, ESKF_ACCEL_WALK_FLOOR,
    ESKF_GYRO_BIAS_FLOOR_RADPS, ESKF_GYRO_WALK_FLOOR, ErrorStateKalmanFilter, EskfSettings)
from quadbug_mj.sim._kernels import state_kernel
from quadbug_mj.sim.dynamics import state_from_mujoco

__all__ = ["EstimatorSettings", "InertialKalmanFilter", "EskfSettings", "ErrorStateKalmanFilter",
           "quat_multiply", "nees"]

#: Spread of the acceleration within one control period that a held sample cannot follow.
MODEL_ACCEL_SIGMA_MPS2 = 0.03
#: Floor of the vertical acceleration input's noise.
VERTICAL_ACCEL_FLOOR_MPS2 = 0.01
#: Floor of the attitude error's growth [rad/s]: integrating 50 Hz rate samples.
ATTITUDE_DRIFT_FLOOR_RADPS = 0.0005


@dataclass(frozen=True)
class EstimatorSettings:
    """The filter's assumed noises (matched to the simulated sensors by
    :class:`~quadbug_mj.disturbances.DisturbedWorld`)."""

    sample_time_s: float
    accel_sigma_mps2: float        # white noise of the acceleration input, per period (x, y)
    fix_sigma_m: float             # white noise of a fix, per axis
    initial_position_sigma_m: float = 0.01
    initial_velocity_sigma_mps: float = 0.01
    vertical_accel_sigma_mps2: float | None = None  # the same on z; None: as on x, y
    bias_sigma_mps2: float = 9.81 * 0.02 * 0.002   # random walk of the bias a period (x, y)
    vertical_bias_sigma_mps2: float = 9.81 * 0.02 * 0.0005   # the same on z
    initial_bias_sigma_mps2: float = 0.02
    gravity_mps2: float = 9.81
    max_delay_steps: int = 50

    def __post_init__(self) -> None:
        for name in ("sample_time_s", "accel_sigma_mps2", "initial_position_sigma_m",
                     "initial_velocity_sigma_mps", "bias_sigma_mps2", "vertical_bias_sigma_mps2",
                     "initial_bias_sigma_mps2",
                     "gravity_mps2"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"EstimatorSettings.{name} must be > 0, got {v!r}")
        if not (isinstance(self.max_delay_steps, int) and self.max_delay_steps >= 0):
            raise ValueError(f"EstimatorSettings.max_delay_steps must be a whole number >= 0, "
                             f"got {self.max_delay_steps!r}")
        if not (math.isfinite(self.fix_sigma_m) and self.fix_sigma_m >= 0):
            raise ValueError(f"EstimatorSettings.fix_sigma_m must be >= 0, got {self.fix_sigma_m!r}")


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


@numba.njit(cache=True)
def _on_time_step(x, cov, q, gyro_prev, accel, gyro, has_fix, z, ts, gravity, r, qn, psi_prev,
                  has_psi, qpos, qvel, out):  # pragma: no cover - compiled
    """One period of the filter with a fix (if any) of this very period, in place:
    the same arithmetic as :meth:`InertialKalmanFilter.step` (tested equal), and the
    12-state estimate into ``out``. x (3 axes, 3); cov (2 groups, 6); qn (2, 4)."""
    wx = 0.5 * (gyro_prev[0] + gyro[0])
    wy = 0.5 * (gyro_prev[1] + gyro[1])
    wz = 0.5 * (gyro_prev[2] + gyro[2])
    rate = math.sqrt(wx * wx + wy * wy + wz * wz)
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    if rate > 0:
        half = 0.5 * rate * ts
        c = math.cos(half)
        sn = math.sin(half) / rate
        dw, dx, dy, dz = c, sn * wx, sn * wy, sn * wz
        qw, qx, qy, qz = (qw * dw - qx * dx - qy * dy - qz * dz, qw * dx + qx * dw + qy * dz - qz * dy,
                          qw * dy - qx * dz + qy * dw + qz * dx, qw * dz + qx * dy - qy * dx + qz * dw)
        nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw / nq, qx / nq, qy / nq, qz / nq
        q[0], q[1], q[2], q[3] = qw, qx, qy, qz
    for i in range(3):
        gyro_prev[i] = gyro[i]
    fx, fy, fz = accel[0], accel[1], accel[2]
    a0 = (1 - 2 * (qy * qy + qz * qz)) * fx + 2 * (qx * qy - qw * qz) * fy + 2 * (qx * qz + qw * qy) * fz
    a1 = 2 * (qx * qy + qw * qz) * fx + (1 - 2 * (qx * qx + qz * qz)) * fy + 2 * (qy * qz - qw * qx) * fz
    a2 = (2 * (qx * qz - qw * qy) * fx + 2 * (qy * qz + qw * qx) * fy + (1 - 2 * (qx * qx + qy * qy)) * fz
          - gravity)
    acc = (a0, a1, a2)
    h = 0.5 * ts * ts
    for i in range(3):
        p, v, b = x[i, 0], x[i, 1], x[i, 2]
        x[i, 0] = p + ts * v - h * b + h * acc[i]
        x[i, 1] = v - ts * b + ts * acc[i]
    for g in range(2):
        a, b, c, d, e, f = cov[g, 0], cov[g, 1], cov[g, 2], cov[g, 3], cov[g, 4], cov[g, 5]
        r00, r01, r02 = a + ts * b - h * c, b + ts * d - h * e, c + ts * e - h * f
        r11, r12 = d - ts * e, e - ts * f
        cov[g, 0] = r00 + ts * r01 - h * r02 + qn[g, 0]
        cov[g, 1] = r01 - ts * r02 + qn[g, 1]
        cov[g, 2] = r02
        cov[g, 3] = r11 - ts * r12 + qn[g, 2]
        cov[g, 4] = r12
        cov[g, 5] = f + qn[g, 3]
    if has_fix:
        for i in range(3):
            g = 0 if i < 2 else 1
            s = cov[g, 0] + r
            innov = z[i] - x[i, 0]
            x[i, 0] += cov[g, 0] / s * innov
            x[i, 1] += cov[g, 1] / s * innov
            x[i, 2] += cov[g, 2] / s * innov
        for g in range(2):
            a, b, c, d, e, f = cov[g, 0], cov[g, 1], cov[g, 2], cov[g, 3], cov[g, 4], cov[g, 5]
            s = a + r
            cov[g, 0] = a - a * a / s
            cov[g, 1] = b - a * b / s
            cov[g, 2] = c - a * c / s
            cov[g, 3] = d - b * b / s
            cov[g, 4] = e - b * c / s
            cov[g, 5] = f - c * c / s
    for i in range(3):
        qpos[i] = x[i, 0]
        qvel[i] = x[i, 1]
        qvel[3 + i] = gyro[i]
    qpos[3], qpos[4], qpos[5], qpos[6] = qw, qx, qy, qz
    state_kernel(qpos, qvel, psi_prev, has_psi, out)


class InertialKalmanFilter:
    """The estimator (module doc). ``start`` once, then ``step`` every period.

    Per axis (p, v, b); the covariances of x, y (shared) and z kept as their six
    numbers. With fixes on time (``max_delay_steps = 0``, the flights' case) a step
    is one compiled call (:func:`_on_time_step`); with late fixes it runs in Python
    over the stored history. ``tests/test_disturbances.py`` holds the two equal.
    """

    def __init__(self, settings: EstimatorSettings) -> None:
        self.settings = settings
        ts = settings.sample_time_s
        self._ts = ts
        h = 0.5 * ts * ts
        sz = settings.vertical_accel_sigma_mps2
        sz = settings.accel_sigma_mps2 if sz is None else sz
        # Q = sigma_a^2 G G' + diag(0, 0, sigma_b^2), G = (Ts^2 / 2, Ts, 0)
        # one for the horizontal axes, one for z (a tilt error does not reach z to first order)
        self._q = tuple((sa * sa * h * h, sa * sa * h * ts, sa * sa * ts * ts, sb ** 2)
                        for sa, sb in ((settings.accel_sigma_mps2, settings.bias_sigma_mps2),
                                       (sz, settings.vertical_bias_sigma_mps2)))
        self._r = max(settings.fix_sigma_m, 1e-6) ** 2
        self._gravity = settings.gravity_mps2
        self.k = 0

    def start(self, position_m, velocity_mps, quat_wxyz, gyro_radps) -> None:
        s = self.settings
        # per axis (p, v, b); the covariance as its six numbers (a b c / d e / f)
        self._x = tuple((float(p), float(v), 0.0) for p, v in zip(position_m, velocity_mps))
        p0 = (s.initial_position_sigma_m ** 2, 0.0, 0.0, s.initial_velocity_sigma_mps ** 2, 0.0,
              s.initial_bias_sigma_mps2 ** 2)
        self._P = (p0, p0)  # horizontal (x, y), vertical (z)
        q = [float(v) for v in quat_wxyz]
        nq = math.sqrt(sum(c * c for c in q))
        self.q = [c / nq for c in q]
        self._gyro = [float(v) for v in gyro_radps]
        self.k = 0
        # for delayed fixes: the estimate at period j and the input from j to j + 1
        self._hist: dict[int, tuple] = {0: (self._x, self._P)}
        self._inputs: dict[int, tuple] = {}
        self._compiled = self.settings.max_delay_steps == 0
        if self._compiled:  # fixes on time: arrays for the compiled step
            self._xa = np.array(self._x, float)
            self._cova = np.array(self._P, float)
            self._qa = np.array(self.q, float)
            self._ga = np.array(self._gyro, float)
            self._qn = np.array(self._q, float)
            self._buf = (np.empty(3), np.empty(3), np.empty(3), np.empty(7), np.empty(6))
            self._out = np.empty(12)

    def _predict(self, x, cov, acc):
        """x' = F x + G a, P' = F P F' + Q, F = [[1, Ts, -Ts^2/2], [0, 1, -Ts], [0, 0, 1]]."""
        ts = self._ts
        h = 0.5 * ts * ts
        x = tuple((p + ts * v - h * b + h * ai, v - ts * b + ts * ai, b) for (p, v, b), ai in zip(x, acc))
        return x, tuple(self._cov_predict(c, q) for c, q in zip(cov, self._q))

    def _cov_predict(self, cov, q):
        ts = self._ts
        h = 0.5 * ts * ts
        a, b, c, d, e, f = cov
        r00, r01, r02 = a + ts * b - h * c, b + ts * d - h * e, c + ts * e - h * f
        r11, r12 = d - ts * e, e - ts * f
        q00, q01, q11, q22 = q
        return (r00 + ts * r01 - h * r02 + q00, r01 - ts * r02 + q01, r02,
                r11 - ts * r12 + q11, r12, f + q22)

    def _update(self, x, cov, z):
        """A fix z of the position: K = P H' / (H P H' + r), H = (1, 0, 0), per group."""
        out, new = [], []
        for a, b, c, d, e, f in cov:
            s = a + self._r
            new.append(((a / s, b / s, c / s),
                        (a - a * a / s, b - a * b / s, c - a * c / s, d - b * b / s, e - b * c / s, f - c * c / s)))
        for i, ((p, v, bias), zi) in enumerate(zip(x, z)):
            k0, k1, k2 = new[0 if i < 2 else 1][0]
            innov = zi - p
            out.append((p + k0 * innov, v + k1 * innov, bias + k2 * innov))
        return tuple(out), (new[0][1], new[1][1])

    def step_state(self, accel_mps2, gyro_radps, fix, psi_prev: float | None = None) -> np.ndarray:
        """:meth:`step`, then :meth:`state` (one compiled call when fixes are on time)."""
        if not self._compiled:
            self.step(accel_mps2, gyro_radps, fix)
            return self.state(psi_prev)
        acc, gyr, z, qpos, qvel = self._buf
        acc[:] = accel_mps2
        gyr[:] = gyro_radps
        if fix is not None:
            if fix[0] != self.k + 1:
                raise ValueError(f"a fix for period {fix[0]} arrived at period {self.k + 1}: "
                                 "give max_delay_steps for late fixes")
            z[:] = fix[1]
        _on_time_step(self._xa, self._cova, self._qa, self._ga, acc, gyr, fix is not None, z, self._ts,
                      self._gravity, self._r, self._qn, 0.0 if psi_prev is None else float(psi_prev),
                      psi_prev is not None, qpos, qvel, self._out)
        self.k += 1
        return self._out.copy()

    def step(self, accel_mps2, gyro_radps, fix: tuple[int, np.ndarray] | None) -> None:
        """Advance from t_k to t_{k+1} with the IMU read at t_{k+1} and an optional fix
        (period it measures, position)."""
        if self._compiled:
            self.step_state(accel_mps2, gyro_radps, fix)
            return
        ts = self._ts
        g = gyro_radps if isinstance(gyro_radps, list) else [float(c) for c in gyro_radps]
        g0 = self._gyro
        wx, wy, wz = 0.5 * (g0[0] + g[0]), 0.5 * (g0[1] + g[1]), 0.5 * (g0[2] + g[2])
        rate = math.sqrt(wx * wx + wy * wy + wz * wz)
        qw, qx, qy, qz = self.q
        if rate > 0:
            half = 0.5 * rate * ts
            c, sn = math.cos(half), math.sin(half) / rate
            dw, dx, dy, dz = c, sn * wx, sn * wy, sn * wz
            qw, qx, qy, qz = (qw * dw - qx * dx - qy * dy - qz * dz, qw * dx + qx * dw + qy * dz - qz * dy,
                              qw * dy - qx * dz + qy * dw + qz * dx, qw * dz + qx * dy - qy * dx + qz * dw)
            nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            qw, qx, qy, qz = qw / nq, qx / nq, qy / nq, qz / nq
            self.q = [qw, qx, qy, qz]
        self._gyro = g
        fx, fy, fz = accel_mps2 if isinstance(accel_mps2, list) else (float(c) for c in accel_mps2)
        a = (  # R(q) f + g
            (1 - 2 * (qy * qy + qz * qz)) * fx + 2 * (qx * qy - qw * qz) * fy + 2 * (qx * qz + qw * qy) * fz,
            2 * (qx * qy + qw * qz) * fx + (1 - 2 * (qx * qx + qz * qz)) * fy + 2 * (qy * qz - qw * qx) * fz,
            2 * (qx * qz - qw * qy) * fx + 2 * (qy * qz + qw * qx) * fy + (1 - 2 * (qx * qx + qy * qy)) * fz
            - self._gravity)
        k0 = self.k
        self._x, self._P = self._predict(self._x, self._P, a)
        self.k = k0 + 1
        self._inputs[k0] = a
        self._hist[self.k] = (self._x, self._P)
        if fix is not None:
            j, z = fix
            if j not in self._hist:
                raise ValueError(f"a fix for period {j} is older than the filter keeps "
                                 f"({self.settings.max_delay_steps} periods)")
            x, p = self._update(*self._hist[j], z)
            self._hist[j] = (x, p)
            for i in range(j, self.k):
                x, p = self._predict(x, p, self._inputs[i])
                self._hist[i + 1] = (x, p)
            self._x, self._P = x, p
        old = self.k - self.settings.max_delay_steps - 1
        self._hist.pop(old, None)
        self._inputs.pop(old, None)

    @property
    def position(self) -> np.ndarray:
        return self._xa[:, 0].copy() if self._compiled else np.array([x[0] for x in self._x])

    @property
    def velocity(self) -> np.ndarray:
        return self._xa[:, 1].copy() if self._compiled else np.array([x[1] for x in self._x])

    @property
    def accel_bias(self) -> np.ndarray:
        return self._xa[:, 2].copy() if self._compiled else np.array([x[2] for x in self._x])

    @property
    def covariance_groups(self) -> np.ndarray:
        """(2, 6): the horizontal and vertical covariances as (pp, pv, pb, vv, vb, bb)."""
        return self._cova.copy() if self._compiled else np.array(self._P, float)

    @property
    def attitude_wxyz(self) -> np.ndarray:
        return self._qa.copy() if self._compiled else np.array(self.q)

    @property
    def P(self) -> np.ndarray:
        """The 3 x 3 covariance of (position, velocity, bias) on each horizontal axis."""
        return _sym(self.covariance_groups[0])

    @property
    def P_vertical(self) -> np.ndarray:
        """The same on z."""
        return _sym(self.covariance_groups[1])

    def state(self, psi_prev: float | None = None) -> np.ndarray:
        """The paper's 12-state estimate."""
        if self._compiled:
            x, g = self._xa, self._ga
            return state_from_mujoco(np.concatenate([x[:, 0], self._qa]), np.concatenate([x[:, 1], g]), psi_prev)
        x = self._x
        return state_from_mujoco(np.array([x[0][0], x[1][0], x[2][0], *self.q]),
                                 np.array([x[0][1], x[1][1], x[2][1], *self._gyro]), psi_prev)

    def covariance(self) -> np.ndarray:
        """(6, 6) covariance of (x, y, z, vx, vy, vz)."""
        c = np.zeros((6, 6))
        for i in range(3):
            c[np.ix_([i, 3 + i], [i, 3 + i])] = (self.P if i < 2 else self.P_vertical)[:2, :2]
        return c


def _sym(c) -> np.ndarray:
    a, b, cc, d, e, f = c
    return np.array([[a, b, cc], [b, d, e], [cc, e, f]])


def nees(error_pv: np.ndarray, covariance_pv: np.ndarray) -> float:
    """Normalised estimation error squared e' P^-1 e (Bar-Shalom, Li & Kirubarajan 2001, 5.4)."""
    e = np.asarray(error_pv, float)
    return float(e @ np.linalg.solve(covariance_pv, e))
