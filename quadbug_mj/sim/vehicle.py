"""The vehicle's parameters, read from the compiled MuJoCo model.

The compiled model of ``models/quadrotor.xml`` is the single source of truth: the
analytic model (:mod:`quadbug_mj.sim.dynamics`) and the controller take every number
from a :class:`VehicleParams` built here, never from constants of their own.
``tests/test_vehicle.py`` checks the numbers against Table 1 of the paper.

Units: SI (kg, m, N, s). Frame: body x forward, z along the thrust.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["VEHICLE_XML", "VehicleParams", "ROTOR_NAMES", "ACTUATOR_NAMES", "IR_NAMES",
           "VEHICLE_BODY", "FREE_JOINT"]

VEHICLE_XML = Path(__file__).resolve().parents[2] / "models" / "quadrotor.xml"
ROTOR_NAMES = ("rotor1", "rotor2", "rotor3", "rotor4")
ACTUATOR_NAMES = ("thrust1", "thrust2", "thrust3", "thrust4")
IR_NAMES = tuple(f"ir{i:02d}" for i in range(32))
VEHICLE_BODY = "quadrotor"
FREE_JOINT = "root"


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the quadrotor (paper, Table 1).

    Attributes:
        mass_kg: m.
        inertia_kgm2: (Ixx, Iyy, Izz), principal, about the centre of mass.
        arm_length_m: l, centre to rotor axis.
        kf_ns2: thrust coefficient, T = kf W^2.
        drag_nms2: drag (reaction torque) coefficient d, Q = d W^2.
        rotor_inertia_kgm2: Jr.
        propeller_radius_m: R_rad.
        thrust_max_n: per-rotor thrust limit (actuator ctrlrange).
        gravity_mps2: g > 0 (world gravity is -g along z).
        yaw_gear_m: d / kf with the sign of each rotor (+, -, +, -).
    """

    mass_kg: float
    inertia_kgm2: tuple[float, float, float]
    arm_length_m: float
    kf_ns2: float
    drag_nms2: float
    rotor_inertia_kgm2: float
    propeller_radius_m: float
    thrust_max_n: float
    gravity_mps2: float
    yaw_gear_m: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        values = (self.mass_kg, *self.inertia_kgm2, self.arm_length_m, self.kf_ns2,
                  self.drag_nms2, self.rotor_inertia_kgm2, self.thrust_max_n, self.gravity_mps2)
        if not all(np.isfinite(v) and v > 0 for v in values):
            raise ValueError(f"VehicleParams: every parameter must be finite and > 0, got {self}")

    @property
    def hover_thrust_n(self) -> float:
        """Thrust of each rotor in hover, m g / 4."""
        return self.mass_kg * self.gravity_mps2 / 4.0

    @classmethod
    def from_model(cls, model, prefix: str = "") -> "VehicleParams":
        """Read the parameters from a compiled ``mujoco.MjModel``.

        ``prefix`` is the name prefix the vehicle got when it was attached to a map.
        """
        import mujoco  # only here: dynamics and control stay mujoco-free

        def obj_id(kind, name):
            i = mujoco.mj_name2id(model, kind, prefix + name)
            if i < 0:
                raise ValueError(f"vehicle model has no {kind.name[6:].lower()} named {prefix + name!r}")
            return i

        def numeric(name):
            i = obj_id(mujoco.mjtObj.mjOBJ_NUMERIC, name)
            adr = model.numeric_adr[i]
            return float(model.numeric_data[adr])

        body = obj_id(mujoco.mjtObj.mjOBJ_BODY, VEHICLE_BODY)
        sites = [obj_id(mujoco.mjtObj.mjOBJ_SITE, n) for n in ROTOR_NAMES]
        acts = [obj_id(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ACTUATOR_NAMES]
        arms = [float(np.hypot(*model.site_pos[s][:2])) for s in sites]
        if max(arms) - min(arms) > 1e-9:
            raise ValueError(f"rotor sites are not on one circle: arm lengths {arms}")
        ranges = model.actuator_ctrlrange[acts]
        return cls(
            mass_kg=float(model.body_mass[body]),
            inertia_kgm2=tuple(float(v) for v in model.body_inertia[body]),
            arm_length_m=arms[0],
            kf_ns2=numeric("kf"),
            drag_nms2=numeric("drag"),
            rotor_inertia_kgm2=numeric("rotor_inertia"),
            propeller_radius_m=numeric("propeller_radius"),
            thrust_max_n=float(ranges[:, 1].min()),
            gravity_mps2=float(-model.opt.gravity[2]),
            yaw_gear_m=tuple(float(v) for v in model.actuator_gear[acts, 5]),
        )

    @classmethod
    def from_xml(cls, path: Path = VEHICLE_XML) -> "VehicleParams":
        """Compile ``models/quadrotor.xml`` (or another vehicle file) and read it."""
        import mujoco

        return cls.from_model(mujoco.MjModel.from_xml_path(str(path)))
