"""The paper's 12-state quadrotor model (eq. 1-9), its Jacobians, and the one
conversion between MuJoCo's state and the paper's.

Frames and conventions (stated once, here):

* World frame: x east, y north, **z up** (MuJoCo's). The paper's eq. 7 writes
  ``ddz = g - u_z U1 / m`` with z pointing down, while its scenarios fly at
  z = +5 m; we use z up throughout, so ``ddz = u_z U1 / m - g``.
* Body frame: x forward, z along the thrust. Attitude as Z-Y-X Euler angles
  (yaw psi, pitch theta, roll phi): R = Rz(psi) Ry(theta) Rx(phi). The third
  column of R is the direction cosine vector (u_x, u_y, u_z) of eq. 8.
* Quaternions are (w, x, y, z), MuJoCo's order.
* State (eq. 6), indices below: [phi, dphi, theta, dtheta, psi, dpsi, z, dz,
  x, dx, y, dy]. The rate states are the time derivatives of the Euler angles.
  Eq. 7 (like ref. [20]) uses them in place of the body rates (p, q, r); that is
  exact at level attitude and a small-angle approximation elsewhere, which is
  the main difference between this model and the rigid body MuJoCo integrates.
* Inputs (eq. 1-4): u = [U1, U2, U3, U4]: U1 total thrust [N], U2 = T4 - T2 and
  U3 = T1 - T3 thrust differences [N] (torques l U2 and l U3), U4 yaw torque
  [N m] = (d/kf)(T1 - T2 + T3 - T4). Eq. 4 prints kf for U4; the reaction torque
  uses the drag coefficient d (Table 1, ref. [20]); see the field notes.
  Rotor thrusts T_i = kf W_i^2 are what MuJoCo's actuators take.
* Gyroscopic term: the rotors' net angular momentum along body +z is
  Jr Omega_r with Omega_r = -W1 + W2 - W3 + W4 (eq. 5): rotors 1 and 3 spin
  about -z (their reaction torque pushes the body's yaw positive). The torque on
  the body is -omega x (Jr Omega_r e_z) = Jr Omega_r (-q, p, 0), so
  ``ddphi`` gets ``-a2 dtheta Omega_r`` and ``ddtheta`` gets ``+a4 dphi Omega_r``.
  Eq. 7 prints ``+`` for both terms, which no single spin convention gives; ref.
  [20] has opposite signs for the two, as here.

Units: SI, angles in radians. numpy (and numba for the Jacobians), no mujoco.
"""

from __future__ import annotations

import math

import numpy as np

from quadbug_mj.sim import _kernels
from quadbug_mj.sim.vehicle import VehicleParams

__all__ = [
    "PHI", "DPHI", "THETA", "DTHETA", "PSI", "DPSI", "Z", "DZ", "X", "DX", "Y", "DY",
    "N_STATES", "N_INPUTS", "QuadrotorModel", "discretize_zoh",
    "state_from_mujoco", "mujoco_from_state", "euler_from_quat", "quat_from_euler",
]

# The 12-state layout of eq. 6, defined once.
PHI, DPHI, THETA, DTHETA, PSI, DPSI, Z, DZ, X, DX, Y, DY = range(12)
N_STATES = 12
N_INPUTS = 4
# Smallest rotor thrust at which d(Omega_r)/dT is evaluated: W = sqrt(T/kf) has an
# infinite slope at T = 0. 1e-3 N is 0.06 % of the hover thrust.
_THRUST_FLOOR_N = 1e-3


class QuadrotorModel:
    """Eq. 7 with the constants of eq. 9, for one :class:`VehicleParams`.

    ``f``, ``jacobians`` return new arrays; ``jacobians_into`` fills caller
    buffers (the controller's hot path).
    """

    def __init__(self, params: VehicleParams) -> None:
        self.params = params
        ixx, iyy, izz = params.inertia_kgm2
        jr, l = params.rotor_inertia_kgm2, params.arm_length_m
        # eq. 9
        self.a1 = (iyy - izz) / ixx
        self.a2 = jr / ixx
        self.a3 = (izz - ixx) / iyy
        self.a4 = jr / iyy
        self.a5 = (ixx - iyy) / izz
        self.b1 = l / ixx
        self.b2 = l / iyy
        self.b3 = 1.0 / izz
        self.mass = params.mass_kg
        self.g = params.gravity_mps2
        self.kf = params.kf_ns2
        gear = np.asarray(params.yaw_gear_m)
        # u = M T (eq. 1-4, with d/kf and signs from the actuator gears)
        self.mixer = np.array([[1.0, 1.0, 1.0, 1.0],
                               [0.0, -1.0, 0.0, 1.0],
                               [1.0, 0.0, -1.0, 0.0],
                               gear])
        self.mixer_inv = np.linalg.inv(self.mixer)
        # Spin sign of each rotor along body +z: opposite to its reaction torque.
        self.spin_sign = -np.sign(gear)
        self.hover_input = np.array([params.mass_kg * params.gravity_mps2, 0.0, 0.0, 0.0])
        k = np.zeros(11)
        k[[_kernels.C_A1, _kernels.C_A2, _kernels.C_A3, _kernels.C_A4, _kernels.C_A5]] = (
            self.a1, self.a2, self.a3, self.a4, self.a5)
        k[[_kernels.C_B1, _kernels.C_B2, _kernels.C_B3]] = self.b1, self.b2, self.b3
        k[[_kernels.C_MASS, _kernels.C_KF, _kernels.C_FLOOR]] = self.mass, self.kf, _THRUST_FLOOR_N
        self.kernel_consts = k

    # -- inputs -----------------------------------------------------------
    def thrusts_from_inputs(self, u: np.ndarray) -> np.ndarray:
        """Rotor thrusts T [N] that produce u = [U1, U2, U3, U4] (eq. 1-4)."""
        return self.mixer_inv @ u

    def inputs_from_thrusts(self, thrusts: np.ndarray) -> np.ndarray:
        """u = [U1, U2, U3, U4] from rotor thrusts T [N]."""
        return self.mixer @ thrusts

    def omega_r(self, u: np.ndarray) -> float:
        """Residual rotor speed Omega_r [rad/s] of eq. 5 for inputs u."""
        t = np.maximum(self.mixer_inv @ u, 0.0)
        return float(self.spin_sign @ np.sqrt(t / self.kf))

    # -- eq. 7 ---------------------------------------------------------------
    def f(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dX/dt = f(X, U), eq. 7 in the z-up frame."""
        dphi, dtheta, dpsi = x[DPHI], x[DTHETA], x[DPSI]
        sph, cph = math.sin(x[PHI]), math.cos(x[PHI])
        sth, cth = math.sin(x[THETA]), math.cos(x[THETA])
        sps, cps = math.sin(x[PSI]), math.cos(x[PSI])
        wr = self.omega_r(u)
        u1m = u[0] / self.mass
        xdot = np.empty(N_STATES)
        xdot[PHI] = dphi
        xdot[DPHI] = self.a1 * dtheta * dpsi - self.a2 * dtheta * wr + self.b1 * u[1]
        xdot[THETA] = dtheta
        xdot[DTHETA] = self.a3 * dphi * dpsi + self.a4 * dphi * wr + self.b2 * u[2]
        xdot[PSI] = dpsi
        xdot[DPSI] = self.a5 * dtheta * dphi + self.b3 * u[3]
        xdot[Z] = x[DZ]
        xdot[DZ] = cph * cth * u1m - self.g
        xdot[X] = x[DX]
        xdot[DX] = (cph * sth * cps + sph * sps) * u1m
        xdot[Y] = x[DY]
        xdot[DY] = (cph * sth * sps - sph * cps) * u1m
        return xdot

    def jacobians(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A = df/dX (12 x 12) and B = df/dU (12 x 4) at (x, u), analytic."""
        a = np.zeros((N_STATES, N_STATES))
        b = np.zeros((N_STATES, N_INPUTS))
        self.jacobians_into(x, u, a, b)
        return a, b

    def jacobians_into(self, x, u, a: np.ndarray, b: np.ndarray) -> None:
        """Fill A (12 x 12) and B (12 x 4) in place; compiled, see
        :func:`quadbug_mj.sim._kernels.jacobians_kernel` (the controller calls it too)."""
        _kernels.jacobians_kernel(np.asarray(x, float), np.asarray(u, float), self.kernel_consts,
                                  self.mixer_inv, self.spin_sign, a, b)


def discretize_zoh(a: np.ndarray, b: np.ndarray, sample_time_s: float,
                   order: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation: Ad = e^{A T}, Bd = int_0^T e^{A s} ds B.

    A truncated Taylor series evaluated by Horner's rule (compiled:
    :func:`quadbug_mj.sim._kernels.zoh_kernel`, which the controller calls). For this
    model ||A T|| is about 0.2 at T = 0.02 s (gravity times T, and the rate
    couplings), so the truncation error of order 10 is below 0.2^11 / 11! ~ 5e-16
    and of order 6 (the controller's choice) below 0.2^7 / 7! ~ 3e-9 relative;
    ``tests/test_dynamics.py`` checks it against scipy's expm.
    """
    if not (isinstance(order, int) and order >= 2):
        raise ValueError(f"order must be an integer >= 2, got {order!r}")
    return _kernels.zoh_kernel(np.ascontiguousarray(a, float), np.ascontiguousarray(b, float),
                               float(sample_time_s), order)


# -- the one conversion between MuJoCo's state and the paper's ------------------

def euler_from_quat(q_wxyz: np.ndarray) -> tuple[float, float, float]:
    """Z-Y-X Euler angles (phi, theta, psi) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q_wxyz
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    theta = math.asin(max(-1.0, min(1.0, s)))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of Z-Y-X Euler angles."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return np.array([cr * cp * cy + sr * sp * sy,
                     sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


def state_from_mujoco(qpos: np.ndarray, qvel: np.ndarray, psi_prev: float | None = None,
                      out: np.ndarray | None = None) -> np.ndarray:
    """The paper's 12 states from a free joint's qpos (7) and qvel (6).

    MuJoCo's free joint: qpos = position, quaternion (w, x, y, z); qvel = linear
    velocity in the world frame, angular velocity (p, q, r) in the body frame.
    Euler rates follow from the body rates by the Z-Y-X kinematics
    ``[dphi, dtheta, dpsi] = W(phi, theta)^-1 [p, q, r]``.
    ``psi_prev`` unwraps yaw to the branch nearest the previous value, so a
    reference in yaw stays continuous across +-pi.
    (Compiled: :func:`quadbug_mj.sim._kernels.state_kernel` does the arithmetic.)
    """
    x = np.empty(N_STATES) if out is None else out
    _kernels.state_kernel(np.ascontiguousarray(qpos, float), np.ascontiguousarray(qvel, float),
                          0.0 if psi_prev is None else float(psi_prev), psi_prev is not None, x)
    return x


def mujoco_from_state(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Free-joint (qpos, qvel) of a 12-state vector; the inverse of
    :func:`state_from_mujoco`."""
    phi, theta = x[PHI], x[THETA]
    sph, cph, sth, cth = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    dphi, dtheta, dpsi = x[DPHI], x[DTHETA], x[DPSI]
    # [p, q, r] = W [dphi, dtheta, dpsi]
    p = dphi - sth * dpsi
    q = cph * dtheta + sph * cth * dpsi
    r = -sph * dtheta + cph * cth * dpsi
    qpos = np.concatenate([[x[X], x[Y], x[Z]], quat_from_euler(phi, theta, x[PSI])])
    qvel = np.array([x[DX], x[DY], x[DZ], p, q, r])
    return qpos, qvel
