"""Aerodynamic drag as measured on quadrotors: rotor drag in the rotor plane plus body drag.

The force on the vehicle, in its body frame, for its velocity through the air
v = R' (v_body - w) (R the body's orientation, w the wind):

    f_rotor = -k_r (sum_i Omega_i) (v_x, v_y, 0),      Omega_i = sqrt(T_i / k_f)
    f_body  = -(rho / 1.225) |v| (c_x v_x, c_y v_y, c_z v_z)

* Rotor drag (induced drag and blade flapping) is linear in the air speed in the
  rotor plane and proportional to the rotors' speed (Faessler, Franchi and
  Scaramuzza 2018, "Differential flatness of quadrotor dynamics subject to rotor
  drag", RA-L 3(2); Kai, Allibert, Hua and Hamel 2017; Mahony, Kumar and Corke
  2012, "Multirotor aerial vehicles", RAM 19(3)). Measured on vehicles of this size
  it is 0.3-0.5 N s/m at hover (RotorPy's AscTec Hummingbird, 0.5 kg: 0.22 N s/m).
  ``rotor_drag`` of ``models/quadrotor.xml``, k_r = 4.4e-4 N s/m per rad/s, gives
  k_r 4 Omega_hover = 0.40 N s/m at the hover speed of Table 1 (225.7 rad/s).
* Body drag is the quadratic form drag of a fixed shape: c = rho C_d A / 2 at sea
  level [kg/m], ``body_drag`` of the model, (0.010, 0.010, 0.020): C_d 1.1 on the hub,
  arms and battery's side area of 0.015 m^2, and on 0.030 m^2 seen from above
  (RotorPy's Hummingbird: 0.005, 0.005, 0.010 on a vehicle of 0.17 m arms).
  It scales with the air's density.

So 0.41 N at 1 m/s, 1.75 N at 4 m/s and 3.27 N at 7 m/s along an arm of the level
vehicle at hover thrust, inside the measured band (linear 0.3-0.5 N s/m plus a
quadratic part of at most 0.02 kg/m: 1.2-2.0 N at 4 m/s). Neither term reads the
body's mass or inertia, so a model error (``vehicle.mass_error``) leaves the drag
as it is (MuJoCo's inertia-box model, ``drag_model = "inertia_box"``, rebuilds its
box from them: +20 % mass, -17 % drag).

Not modelled: the drag's moments (blade flapping tilts the rotor plane and
pitches the vehicle), and inflow: a vertical gust changes no rotor's thrust; it
acts through the body drag's vertical term only.

The force is applied at the centre of mass through ``xfrc_applied`` and held over
the control period, as the thrusts are (its time constant m / (k_r 4 Omega) = 1.6 s
is 80 periods): :func:`drag_kernel`, once a period, from the velocity, attitude and
delivered thrusts at the period's start and the period's wind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numba
import numpy as np

__all__ = ["SEA_LEVEL_DENSITY_KGPM3", "DragCoefficients", "drag_force_body", "drag_kernel"]

SEA_LEVEL_DENSITY_KGPM3 = 1.225


@dataclass(frozen=True)
class DragCoefficients:
    """The vehicle model's drag coefficients (module doc).

    Attributes:
        rotor_drag: k_r [N s/m per rad/s of one rotor's speed].
        body_drag_kgpm: (c_x, c_y, c_z) at sea level [kg/m].
        kf_ns2: the thrust coefficient, T = k_f Omega^2 (Table 1).
    """

    rotor_drag: float
    body_drag_kgpm: tuple[float, float, float]
    kf_ns2: float

    @classmethod
    def from_model(cls, model, prefix: str = "") -> "DragCoefficients":
        """Read ``rotor_drag`` and ``body_drag`` (and ``kf``) from the vehicle model's
        custom numerics; ValueError naming what is missing or wrong."""
        def numeric(name: str, size: int) -> np.ndarray:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + name)
            if i < 0:
                raise ValueError(f"the vehicle model has no <numeric name={name!r}>: the measured drag "
                                 "needs it (models/quadrotor.xml of this version has rotor_drag and "
                                 "body_drag), or choose wind.drag_model = \"inertia_box\"")
            adr, n = int(model.numeric_adr[i]), int(model.numeric_size[i])
            values = np.array(model.numeric_data[adr:adr + n], float)
            if n != size or not np.all(np.isfinite(values)) or np.any(values < 0):
                raise ValueError(f"the vehicle model's <numeric name={name!r}> must hold {size} finite "
                                 f"number(s) >= 0, got {values.tolist()}")
            return values

        body = numeric("body_drag", 3)
        return cls(rotor_drag=float(numeric("rotor_drag", 1)[0]),
                   body_drag_kgpm=(float(body[0]), float(body[1]), float(body[2])),
                   kf_ns2=float(numeric("kf", 1)[0]))

    def rotor_drag_nspm(self, thrusts_n) -> float:
        """The lumped rotor-drag coefficient k_r sum_i sqrt(T_i / k_f) [N s/m]."""
        return self.rotor_drag * sum(math.sqrt(max(float(t), 0.0) / self.kf_ns2) for t in thrusts_n)


def drag_force_body(coefficients: DragCoefficients, airspeed_body_mps, thrusts_n,
                    density_kgpm3: float = SEA_LEVEL_DENSITY_KGPM3) -> np.ndarray:
    """Body-frame drag force [N] for the vehicle's velocity through the air in the body
    frame, R' (v_body - w), the module doc's formula, written plainly (the tests'
    reference for :func:`drag_kernel`)."""
    v = np.asarray(airspeed_body_mps, float)
    k = coefficients.rotor_drag_nspm(thrusts_n)
    c = np.asarray(coefficients.body_drag_kgpm, float) * (density_kgpm3 / SEA_LEVEL_DENSITY_KGPM3)
    rotor = -k * np.array([v[0], v[1], 0.0])
    return rotor - np.linalg.norm(v) * c * v


@numba.njit(cache=True)
def drag_kernel(qvel, qvel_adr, xmat, body, wind, thrusts, thrust_ids, rotor_drag, kf, cx, cy, cz,
                xfrc):  # pragma: no cover - compiled
    """The drag of the module doc into ``xfrc[body, 0:3]`` (world frame), from the
    free joint's world velocity ``qvel[qvel_adr:+3]``, the body's orientation
    ``xmat[body]`` (row-major body-to-world), the wind and the delivered thrusts
    ``thrusts[thrust_ids]`` (mjData's ctrl and the actuators' ids: no copy);
    ``cx, cy, cz`` already scaled by the air's density."""
    wx = qvel[qvel_adr] - wind[0]
    wy = qvel[qvel_adr + 1] - wind[1]
    wz = qvel[qvel_adr + 2] - wind[2]
    m = xmat[body]
    # body-frame relative velocity: R' (v - w)
    bx = m[0] * wx + m[3] * wy + m[6] * wz
    by = m[1] * wx + m[4] * wy + m[7] * wz
    bz = m[2] * wx + m[5] * wy + m[8] * wz
    omega = 0.0
    for i in range(thrust_ids.shape[0]):
        omega += math.sqrt(max(thrusts[thrust_ids[i]], 0.0) / kf)
    k = rotor_drag * omega
    speed = math.sqrt(bx * bx + by * by + bz * bz)
    fx = -k * bx - cx * speed * bx
    fy = -k * by - cy * speed * by
    fz = -cz * speed * bz
    for r in range(3):
        xfrc[body, r] = m[3 * r] * fx + m[3 * r + 1] * fy + m[3 * r + 2] * fz
