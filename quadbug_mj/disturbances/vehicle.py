"""Vehicle faults and model errors in the plant (the controller keeps the nominal model).

* Motor lag: each rotor's thrust T follows its command c as dT/dt = (c - T) / tau.
  Over a physics step h with c held, the thrust MuJoCo is given is the exact mean
  of that response over the step, c + (T0 - c) (tau / h) (1 - exp(-h / tau)), and
  the thrust at its end is c + (T0 - c) exp(-h / tau).
* Rotor fault: from ``time_s`` on, rotor i delivers ``fraction`` of its thrust.
* Mass and inertia errors: the plant's body mass and inertia are scaled in
  MuJoCo's model after the controller has been built from the nominal ones.

Hover authority (:func:`check_hover_authority`): holding yaw needs
T1 + T3 = T2 + T4, and holding roll and pitch T1 = T3, T2 = T4; so with a rotor
limited to f T_max all four rotors are limited to f T_max, and hover needs
4 f T_max >= m g: f >= m g / (4 T_max) = 0.5 for the paper's vehicle (thrust to
weight 2). A fault below that is refused before flying.
"""

from __future__ import annotations

import math

import numpy as np

from quadbug_mj.sim.vehicle import VehicleParams
from quadbug_mj.disturbances.settings import VehicleFaults

__all__ = ["check_hover_authority", "RotorActuation", "apply_model_errors"]


def check_hover_authority(faults: VehicleFaults, params: VehicleParams) -> None:
    """ValueError if a rotor fault leaves too little thrust to hover (module doc)."""
    mass = params.mass_kg * (1.0 + faults.mass_error)
    need = mass * params.gravity_mps2 / (4.0 * params.thrust_max_n)
    for f in faults.rotor_faults:
        if f.fraction < need:
            raise ValueError(
                f"rotor fault: rotor {f.rotor} at {f.fraction:g} of its thrust leaves too little to hover "
                f"with yaw held: each rotor must reach m g / 4 = {mass * params.gravity_mps2 / 4:.3f} N, "
                f"i.e. a fraction >= {need:.3f} of its {params.thrust_max_n:.3f} N limit; give a larger fraction")
    if need > 1.0:
        raise ValueError(f"vehicle.mass_error {faults.mass_error:g}: the plant ({mass:.3f} kg) is too heavy "
                         f"to hover on four rotors of {params.thrust_max_n:.3f} N; give a smaller mass error")


class RotorActuation:
    """The thrust each physics step actually delivers (module doc)."""

    def __init__(self, faults: VehicleFaults, step_s: float, hover_thrust_n: float) -> None:
        self.faults = faults
        tau = faults.motor_time_constant_s
        self._lag = tau > 0
        self._decay = math.exp(-step_s / tau) if tau > 0 else 0.0
        self._mean = tau / step_s * (1.0 - self._decay) if tau > 0 else 0.0
        self._thrust = np.full(4, hover_thrust_n)   # the rotors start at hover
        self._faults = [(f.rotor - 1, f.fraction, f.time_s) for f in faults.rotor_faults]

    @property
    def thrust_n(self) -> np.ndarray:
        """The rotors' own thrust now (before faults)."""
        return self._thrust

    def delivered_now(self, time_s: float) -> np.ndarray:
        """The thrusts the rotors deliver now (their own thrust with the faults due by
        ``time_s``), a new array: what the rotor drag scales with."""
        out = self._thrust.copy()
        for i, frac, t in self._faults:
            if time_s >= t:
                out[i] *= frac
        return out

    def step(self, command_n: np.ndarray, time_s: float) -> np.ndarray:
        """The thrusts over the physics step starting at ``time_s`` (a new array)."""
        c = np.asarray(command_n, float)
        if self._lag:
            t0 = self._thrust
            out = c + (t0 - c) * self._mean
            self._thrust = c + (t0 - c) * self._decay
        else:
            out = c.copy()
            self._thrust = out.copy()
        for i, frac, t in self._faults:
            if time_s >= t:
                out[i] *= frac
        return out


def apply_model_errors(model, body_id: int, faults: VehicleFaults) -> None:
    """Scale the plant's mass and inertia in MuJoCo's model (in place)."""
    if faults.mass_error:
        model.body_mass[body_id] *= 1.0 + faults.mass_error
    if faults.inertia_error:
        model.body_inertia[body_id] *= 1.0 + faults.inertia_error
