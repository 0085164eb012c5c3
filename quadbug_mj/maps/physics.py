"""The experiment's physics belongs to the project, not to the map.

A map is an MJCF file, and MJCF can change what a flight means: ``<flag
contact="disable"/>`` lets the vehicle fly through walls with "contacts 0",
``gravity="0 0 0"`` removes the load the controller was designed for, a tiny
``<size memory="1K"/>`` ends the flight in a MuJoCo FatalError, an obstacle
with ``contype="2" conaffinity="2"`` is drawn and planned around but never
collides with the vehicle (whose geoms are contype = conaffinity = 1), and an
obstacle ``margin`` makes MuJoCo push the vehicle away before it touches.

:func:`enforce_project_physics` replaces each of these, in the map's MjSpec
before the vehicle is attached, by the project's own value, and returns one
line per replacement (the CLI prints them as notices; ``result.json`` keeps
them under ``physics_notices``):

* ``<option>``: gravity (0, 0, -9.81) m/s^2; density, viscosity and wind 0 (the
  paper's model has no aerodynamic drag); magnetic field MuJoCo's default;
  integrator Euler (MuJoCo's default, with which the 5 ms step was measured);
  friction cone pyramidal; every ``<flag>`` bit (disable and enable) off, i.e.
  MuJoCo's defaults: contacts, constraints, gravity, sensors, actuation on;
  ``override`` off. The timestep is set by :func:`quadbug_mj.sim.world.build_world`
  (it must divide the control period).
* ``<size>``: ``memory``, ``nconmax``, ``njmax``, ``nstack`` back to ``-1`` (the
  compiler sizes the arena for the composed model).
* obstacle geoms: a geom that collides with something (contype or conaffinity
  not 0) but not with the vehicle's bit 1 gets ``conaffinity |= 1``; obstacle
  ``margin`` and ``gap`` become 0 (the vehicle's own carry the clearance probe,
  see :mod:`quadbug_mj.sim.world`). Contacts are then always detected and counted.

Kept as the map sets them, since they change how MuJoCo solves a contact but
not whether one happens (a flight ends at the first touch): solver,
iterations, tolerances, ``impratio``, ``o_*`` (unused with ``override`` off),
``jacobian``, geom ``solref``/``solimp``/``friction``/``priority``.

:func:`reserved_names_used` finds names the composition reserves (the vehicle's
``vehicle/`` prefix, the ``vehicle_start`` frame, the ``hover`` keyframe).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

__all__ = ["PROJECT_GRAVITY_MPS2", "enforce_project_physics", "reserved_names_used",
           "RESERVED_NAMES", "RESERVED_PREFIX"]

PROJECT_GRAVITY_MPS2 = (0.0, 0.0, -9.81)
#: Names the composition adds to every map (quadbug_mj.sim.world.build_world).
RESERVED_PREFIX = "vehicle/"
RESERVED_NAMES = {"frame": ("vehicle_start",), "key": ("hover",)}
_VEHICLE_COLLISION_BIT = 1  # models/quadrotor.xml: contype = conaffinity = 1


def _bits(mask: int, enum) -> list[str]:
    return [name.split("_", 1)[1].lower() for name, bit in enum.__members__.items()
            if not name.startswith("mjN") and mask & int(bit)]


def _names(items, limit: int = 5) -> str:
    items = list(items)
    shown = ", ".join(repr(s) for s in items[:limit])
    return shown + (f" (+{len(items) - limit} more)" if len(items) > limit else "")


def enforce_project_physics(spec: mujoco.MjSpec, path: Path | str) -> tuple[str, ...]:
    """Replace every option of the map's ``spec`` that would change what a flight
    means by the project's value (module doc); return one notice per change."""
    notices: list[str] = []
    opt, default = spec.option, mujoco.MjSpec().option

    def vector(name: str, value) -> None:
        current = np.asarray(getattr(opt, name), float)
        if not np.allclose(current, value, rtol=0.0, atol=1e-12):
            notices.append(f"map {path}: <option {name}=\"{' '.join(f'{v:g}' for v in current)}\"> "
                           f"replaced by the project's {' '.join(f'{v:g}' for v in value)}")
            setattr(opt, name, list(value))

    vector("gravity", PROJECT_GRAVITY_MPS2)
    vector("wind", (0.0, 0.0, 0.0))
    vector("magnetic", np.asarray(default.magnetic, float))
    for name in ("density", "viscosity"):
        if float(getattr(opt, name)) != 0.0:
            notices.append(f"map {path}: <option {name}=\"{getattr(opt, name):g}\"> replaced by the "
                           "project's 0 (the paper's model has no aerodynamic drag)")
            setattr(opt, name, 0.0)
    for name, enum in (("integrator", mujoco.mjtIntegrator), ("cone", mujoco.mjtCone)):
        if int(getattr(opt, name)) != int(getattr(default, name)):
            notices.append(f"map {path}: <option {name}=\"{enum(int(getattr(opt, name))).name[6:].lower()}\"> "
                           f"replaced by the project's {enum(int(getattr(default, name))).name[6:].lower()}")
            setattr(opt, name, getattr(default, name))
    if opt.disableflags:
        notices.append(f"map {path}: <flag> disables {', '.join(_bits(opt.disableflags, mujoco.mjtDisableBit))}; "
                       "the project keeps them enabled (contacts are always detected and counted)")
        opt.disableflags = 0
    if opt.enableflags:
        notices.append(f"map {path}: <flag> enables {', '.join(_bits(opt.enableflags, mujoco.mjtEnableBit))}; "
                       "the project keeps them disabled")
        opt.enableflags = 0
    if opt.disableactuator:
        notices.append(f"map {path}: <option actuatorgroupdisable> replaced: every rotor actuator is enabled")
        opt.disableactuator = 0
    for name in ("memory", "nconmax", "njmax", "nstack"):
        if int(getattr(spec, name)) != -1:
            notices.append(f"map {path}: <size {name}=\"{int(getattr(spec, name))}\"> replaced by the "
                           "compiler's own sizing for the composed model")
            setattr(spec, name, -1)
    deaf, padded = [], []
    for i, geom in enumerate(spec.geoms):
        name = geom.name or f"geom{i}"
        if (geom.contype or geom.conaffinity) and not (
                (geom.contype | geom.conaffinity) & _VEHICLE_COLLISION_BIT):
            geom.conaffinity = int(geom.conaffinity) | _VEHICLE_COLLISION_BIT
            deaf.append(name)
        if (geom.contype or geom.conaffinity) and (geom.margin != 0.0 or geom.gap != 0.0):
            geom.margin, geom.gap = 0.0, 0.0
            padded.append(name)
    if deaf:
        notices.append(f"map {path}: geoms {_names(deaf)} would not collide with the vehicle "
                       "(contype/conaffinity without bit 1); they collide now")
    if padded:
        notices.append(f"map {path}: geoms {_names(padded)}: margin and gap replaced by 0 "
                       "(MuJoCo would push the vehicle before it touches)")
    return tuple(notices)


def reserved_names_used(spec: mujoco.MjSpec) -> list[str]:
    """Names in the map that the composition reserves, as ``"kind 'name'"``."""
    used = []
    kinds = {"body": spec.bodies, "geom": spec.geoms, "site": spec.sites, "frame": spec.frames,
             "camera": spec.cameras, "light": spec.lights, "material": spec.materials,
             "texture": spec.textures, "mesh": spec.meshes, "hfield": spec.hfields,
             "sensor": spec.sensors, "actuator": spec.actuators, "key": spec.keys,
             "numeric": spec.numerics, "text": spec.texts, "tendon": spec.tendons,
             "joint": spec.joints, "equality": spec.equalities, "pair": spec.pairs,
             "exclude": spec.excludes, "tuple": spec.tuples, "skin": spec.skins}
    for kind, items in kinds.items():
        for el in items:
            name = getattr(el, "name", "") or ""
            if name.startswith(RESERVED_PREFIX) or name in RESERVED_NAMES.get(kind, ()):
                used.append(f"{kind} {name!r}")
    return used
