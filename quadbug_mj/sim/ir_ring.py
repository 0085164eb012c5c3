"""The infrared ring of the vehicle model: sensors, their cones, their rays.

Everything here is read from the vehicle MJCF (``models/quadrotor.xml``), never
from constants in code: the custom numerics ``ir_sensor_count``,
``ir_ring_radius`` [m], ``ir_cone_half_angle`` [deg], ``ir_rays_per_cone`` and
``ir_range`` [m], and the rangefinders themselves. Sensor ``i`` is the
rangefinder ``irNN`` (its cone's axis, the paper's single ray) plus the
rangefinders ``irNN_rK`` (the cone's other rays, same origin); see
``models/make_ir_ring.py``.

Reach of a ray. The sensor range ``r`` is measured radially beyond the ring: a
ray at angle ``delta`` from its sensor's axis, leaving the ring of radius ``R``,
reaches the circle ``R + r`` around the vehicle centre after

    t(delta) = -R cos(delta) + sqrt((R + r)^2 - R^2 sin(delta)^2)

(``t(0) = r``). That is each ray's cutoff, so a cone covers its whole sector
of the annulus ``R .. R + r`` and no off-axis ray sees farther out than the axis.

Units: metres, degrees only in the MJCF numerics and ``half_angle_deg``.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass

import numpy as np

__all__ = ["IrRing", "ray_reach_m", "default_sensor_range_m", "is_cone_ray", "is_ring_ray"]

_AXIS = re.compile(r"^ir(\d\d)$")
_CONE = re.compile(r"^ir(\d\d)_r(\d+)$")


def is_cone_ray(name: str) -> bool:
    """True for the name of a cone's extra ray (its site and rangefinder, ``irNN_rK``),
    not the sensor's axis ray ``irNN``."""
    return _CONE.match(name) is not None


def is_ring_ray(name: str) -> bool:
    """True for the name of any ray of the ring: an axis ``irNN`` or a cone's ``irNN_rK``."""
    return _AXIS.match(name) is not None or _CONE.match(name) is not None


def ray_reach_m(ring_radius_m: float, range_m: float, delta_rad: np.ndarray | float) -> np.ndarray:
    """Length of a ray at ``delta`` from its axis that ends on the circle R + range (module doc)."""
    d = np.asarray(delta_rad, float)
    r = ring_radius_m
    return -r * np.cos(d) + np.sqrt((r + range_m) ** 2 - (r * np.sin(d)) ** 2)


@dataclass(frozen=True)
class IrRing:
    """The ring of a compiled model (ids are the compiled model's).

    Attributes:
        sensor_count: number of sensors (cones).
        ring_radius_m: radius of the ring the sensors sit on [m].
        half_angle_deg: cone half-angle [deg].
        rays_per_cone: rays sampling each cone (its axis included).
        default_range_m: the model's ``ir_range`` [m] (the paper's 0.4).
        axis_sensor_ids: (sensor_count,) rangefinder ids of the axis rays, sensor order.
        cone_sensor_ids: (k,) rangefinder ids of the other rays (empty when the
            cones were stripped); cone_owner: (k,) the sensor index each belongs to;
            cone_delta_rad: (k,) each ray's angle from its axis.
    """

    sensor_count: int
    ring_radius_m: float
    half_angle_deg: float
    rays_per_cone: int
    default_range_m: float
    axis_sensor_ids: np.ndarray
    cone_sensor_ids: np.ndarray
    cone_owner: np.ndarray
    cone_delta_rad: np.ndarray

    @classmethod
    def from_model(cls, model, prefix: str = "") -> "IrRing":
        """Read the ring of ``model`` (a compiled ``mujoco.MjModel``); ``prefix``
        is the vehicle's name prefix in a composed world."""
        import mujoco

        def numeric(name: str) -> float:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + name)
            if i < 0:
                raise ValueError(f"the vehicle model has no numeric {prefix + name!r}; add "
                                 f"<numeric name=\"{name}\" .../> to its <custom> (see models/quadrotor.xml)")
            return float(model.numeric_data[model.numeric_adr[i]])

        n = int(numeric("ir_sensor_count"))
        radius, half = numeric("ir_ring_radius"), numeric("ir_cone_half_angle")
        rays, rng = int(numeric("ir_rays_per_cone")), numeric("ir_range")
        if not (n >= 1 and rays >= 1 and radius >= 0 and 0 <= half < 90 and rng > 0):
            raise ValueError(f"vehicle ring numerics out of range: ir_sensor_count={n}, ir_rays_per_cone={rays}, "
                             f"ir_ring_radius={radius}, ir_cone_half_angle={half}, ir_range={rng}")
        found: dict[int, int] = {}  # sensor index -> its axis rangefinder's id
        cone, owner = [], []
        for s in range(model.nsensor):
            if model.sensor_type[s] != mujoco.mjtSensor.mjSENS_RANGEFINDER:
                continue
            name = model.sensor(s).name
            if not name.startswith(prefix):
                continue
            name = name[len(prefix):]
            m = _AXIS.match(name)
            if m:  # an axis past the count is stored too, never read (only 0..n-1 are)
                found[int(m.group(1))] = s
                continue
            m = _CONE.match(name)
            if m and int(m.group(1)) < n:
                cone.append(s)
                owner.append(int(m.group(1)))
        missing = [f"{prefix}ir{i:02d}" for i in range(n) if i not in found]
        if missing:
            raise ValueError(f"the vehicle model lacks the axis rangefinders {missing[:4]}"
                             f"{'...' if len(missing) > 4 else ''}; regenerate the ring with models/make_ir_ring.py")
        axis = np.array([found[i] for i in range(n)], np.intp)
        cone_ids = np.asarray(cone, np.intp)
        owner_arr = np.asarray(owner, np.intp)
        delta = np.zeros(len(cone_ids))
        for j, (s, o) in enumerate(zip(cone_ids, owner_arr)):
            za = _site_zaxis(model, int(model.sensor_objid[s]))
            zo = _site_zaxis(model, int(model.sensor_objid[axis[o]]))
            delta[j] = math.atan2(zo[0] * za[1] - zo[1] * za[0], zo[0] * za[0] + zo[1] * za[1])
        if len(cone_ids):  # a ring without cone rays has none to leave its cone
            widest = float(np.abs(delta).max())
            allowed = math.radians(half) + 1e-6  # the file's zaxes are written to 9-12 digits
            if widest > allowed:  # pragma: no mutate (> and >= differ only at exactly the tolerance's end)
                raise ValueError(f"a cone ray leaves its axis by {math.degrees(widest):.2f} deg, more than "
                                 f"ir_cone_half_angle = {half} deg; regenerate with models/make_ir_ring.py")
        return cls(sensor_count=n, ring_radius_m=radius, half_angle_deg=half, rays_per_cone=rays,
                   default_range_m=rng, axis_sensor_ids=axis, cone_sensor_ids=cone_ids,
                   cone_owner=owner_arr, cone_delta_rad=delta)

    @property
    def has_cones(self) -> bool:
        """True when the cones' extra rays are in the model (not stripped)."""
        return bool(self.cone_sensor_ids.size)

    @property
    def ray_count(self) -> int:
        """Rays cast every control period."""
        return self.sensor_count + len(self.cone_sensor_ids)


def _site_zaxis(model, site: int) -> np.ndarray:
    import mujoco

    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, model.site_quat[site])
    return mat.reshape(3, 3)[:, 2]


def default_sensor_range_m(vehicle_xml=None) -> float:
    """The vehicle model's ``ir_range`` [m] (0.4, the paper's), for maps that set none."""
    from quadbug_mj.sim.vehicle import VEHICLE_XML

    return _default_range(str(vehicle_xml if vehicle_xml is not None else VEHICLE_XML))


@functools.lru_cache(maxsize=8)
def _default_range(path: str) -> float:
    import mujoco

    spec = mujoco.MjSpec.from_file(path)  # parsing is enough: no compile
    for num in spec.numerics:
        if num.name == "ir_range":
            return float(num.data[0])
    raise ValueError(f"{path}: no <numeric name=\"ir_range\" data=\"0.4\"/> in the vehicle's <custom>")
