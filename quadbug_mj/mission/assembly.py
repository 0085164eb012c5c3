"""A mission: a map, a planner that sees only its sensors, and the flight core.

``fly_mission(map, MissionSettings(...))`` is the whole of the paper's method
(Fig. 4): MuJoCo rangefinders feed Bug2 or online-Bug2 (:mod:`quadbug_mj.planning`),
whose next ``p`` reference points the re-linearised PFC tracks
(:mod:`quadbug_mj.control.pfc`) on the MuJoCo plant (:mod:`quadbug_mj.sim.plant`).

Everything that can be checked is checked before the first step
(:func:`prepare_mission`): the map loads and compiles, start and goal are finite,
inside no obstacle and clear of them by the vehicle radius, the sensor range
and speed are positive, the planner name is known. A flight then ends as
reached (settled at the goal, :class:`quadbug_mj.mission.flight.Arrival`), unreachable
(the planner's proof), collision (a vehicle geom touched an obstacle),
timeout or diverged.

The planner gets the vehicle's (x, y) and one :class:`RangeScan` a period; the
reference altitude is the goal's z and the yaw reference 0 (the paper's
missions keep altitude and attitude, section 2-2).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import mujoco
import numpy as np
import shapely

from quadbug_mj.sim import _kernels
from quadbug_mj.control import CONTROLLERS, ConstraintSettings, SpeedDecision, govern_speed, make_controller
from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController
from quadbug_mj.disturbances import DisturbanceSettings, DisturbedWorld
from quadbug_mj.sim.dynamics import QuadrotorModel, X, Y, Z
from quadbug_mj.errors import MapError
from quadbug_mj.mission.flight import MAX_FLIGHT_TIME_S, Arrival, FlightResult, FlightSettings, Outcome, fly
from quadbug_mj.maps.loading import MapSpec, check_endpoints, load_map
from quadbug_mj.maps.meshes import (MeshObstacle, add_mesh_footprints, footprint, footprint_polygons,
    mesh_edit_spec, validate_mesh)
from quadbug_mj.planning import Bug2Planner, Mode, OnlineBug2Planner, PlannerSettings
from quadbug_mj.sim.plant import DEFAULT_TIMESTEP_S, Plant
from quadbug_mj.sim.records import grown_rows
from quadbug_mj.sim.ir_ring import default_sensor_range_m
from quadbug_mj.sim.sensing import rays_needed, read_scan
from quadbug_mj.sim.world import World, build_world

__all__ = ["PLANNERS", "MissionSettings", "Mission", "PlannerReference", "prepare_mission",
           "fly_mission"]

PLANNERS = {"bug2": Bug2Planner, "online-bug2": OnlineBug2Planner}
#: Lowest start or goal altitude [m]: the vehicle stands 0.06 m above its centre
#: (rotor discs) and sinks while it starts; 0.5 m keeps it clear of the ground.
MIN_ALTITUDE_M = 0.5


@dataclass(frozen=True)
class MissionSettings:
    """One mission's choices; ``None`` takes the map's value or the default.

    Attributes:
        planner: "bug2" or "online-bug2".
        start_xyz, goal_xyz: override the map's ``start`` / ``goal`` numerics [m].
        sensor_range_m: infrared range; default the map's ``sensor_range``.
        speed_mps: flight speed; default range / (p Ts), the paper's look-ahead.
        follow: "left" or "right", the way the vehicle turns at a hit point;
            default the map's ``follow`` text, else "left".
        clearance_m: standoff beyond the vehicle's circle while following.
        max_time_s: time limit; default from the map (see :func:`default_time_limit_s`).
        physics_timestep_s: MuJoCo's timestep; divides Ts = 0.02 s.
        record_prediction: keep the controller's predicted horizon (videos).
        pfc: controller settings (horizons, weights: the cost of both controllers).
        controller: "constrained" (default: the QP with thrust, tilt and
            sensed-wall constraints, :mod:`quadbug_mj.control`) or "pfc" (the
            paper's unconstrained PFC, rotor commands clipped afterwards).
        max_tilt_deg: the tilt limit [deg] of the constrained controller and of
            the speed governor (default 30).
        speed_governor: cap the speed at the one from which the vehicle stops
            within its sensor range under ``max_tilt_deg``
            (:mod:`quadbug_mj.control.constrained.governor`); False flies the speed asked.
        constraints: the constrained controller's other settings (its
            ``max_tilt_deg`` is replaced by this mission's).
        disturbances: wind, sensor and vehicle faults and the seed
            (:mod:`quadbug_mj.disturbances`); None: the paper's calm world.
        sensor_cones: True (default): each infrared sensor is its MJCF cone of
            rays reporting the nearest hit; False: the paper's single ray.
        adaptive_standoff: True (default): the planner flies at the minimum
            standoff R + c_min where the standoff does not fit
            (:class:`PlannerSettings`); False: the paper's fixed standoff.
    """

    planner: str = "bug2"
    start_xyz: tuple[float, float, float] | None = None
    goal_xyz: tuple[float, float, float] | None = None
    sensor_range_m: float | None = None
    speed_mps: float | None = None
    follow: str | None = None
    clearance_m: float | None = None
    max_time_s: float | None = None
    physics_timestep_s: float = DEFAULT_TIMESTEP_S
    record_prediction: bool = False
    pfc: PfcSettings = field(default_factory=PfcSettings)
    controller: str = CONTROLLERS[0]
    max_tilt_deg: float = 30.0
    speed_governor: bool = True
    constraints: ConstraintSettings = field(default_factory=ConstraintSettings)

    disturbances: DisturbanceSettings | None = None
    sensor_cones: bool = True
    adaptive_standoff: bool = True

    def __post_init__(self) -> None:
        for name in ("sensor_cones", "adaptive_standoff"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.disturbances is not None and not isinstance(self.disturbances, DisturbanceSettings):
            raise ValueError(f"disturbances must be DisturbanceSettings or None, got {self.disturbances!r}")
        for name, allowed in (("planner", tuple(PLANNERS)), ("follow", (None, "left", "right")),
                              ("controller", tuple(CONTROLLERS))):
            v = getattr(self, name)
            if v not in allowed or (v is not None and not isinstance(v, str)):
                raise ValueError(f"{_label(name)} = {v!r} is not one of "
                                 f"{', '.join(repr(a) for a in allowed if a is not None)}")
        for name in ("sensor_range_m", "speed_mps", "clearance_m", "max_time_s"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _real(name, v))
        object.__setattr__(self, "physics_timestep_s", _real("physics_timestep_s", self.physics_timestep_s))
        if isinstance(self.max_tilt_deg, (bool, np.bool_)) or not isinstance(self.max_tilt_deg, numbers.Real):
            raise ValueError(f"{_label('max_tilt_deg')} must be a number, got {self.max_tilt_deg!r}")
        object.__setattr__(self, "max_tilt_deg", float(self.max_tilt_deg))  # range: ConstraintSettings
        if not isinstance(self.speed_governor, (bool, np.bool_)):
            raise ValueError(f"speed_governor must be True or False, got {self.speed_governor!r}")
        if not isinstance(self.constraints, ConstraintSettings):
            raise ValueError(f"constraints must be a ConstraintSettings, got {type(self.constraints).__name__}")
        self.constraint_settings  # ValueError for a bad tilt limit, before any work
        for name in ("start_xyz", "goal_xyz"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _point(name, v))
        if not isinstance(self.record_prediction, (bool, np.bool_)):
            raise ValueError(f"record_prediction must be True or False, got {self.record_prediction!r}")
        if not isinstance(self.pfc, PfcSettings):
            raise ValueError(f"pfc must be a PfcSettings, got {type(self.pfc).__name__}")
        if self.sensor_range_m is not None:
            check_sensor_range(self.sensor_range_m, _label("sensor_range_m"))
        if self.speed_mps is not None and not MIN_SPEED_MPS <= self.speed_mps <= MAX_SPEED_MPS:
            raise ValueError(
                f"{_label('speed_mps')} = {self.speed_mps:g} m/s is outside the allowed "
                f"{MIN_SPEED_MPS:g}..{MAX_SPEED_MPS:g} m/s (slower than twice the 1 cm/s arrival "
                "speed would count cruising as settled; faster, the vehicle cannot stop within its "
                "sensors' reach and the planner's look-ahead tables grow with the square of the speed)")
        if self.max_time_s is not None and not self.pfc.sample_time_s <= self.max_time_s <= MAX_FLIGHT_TIME_S:
            raise ValueError(f"max_time_s must lie between one control period ({self.pfc.sample_time_s:g} s) "
                             f"and {MAX_FLIGHT_TIME_S:g} s (24 h), got {self.max_time_s:g} (option --seconds)")

    @property
    def constraint_settings(self) -> ConstraintSettings:
        """The constrained controller's settings with this mission's tilt limit."""
        return dataclasses.replace(self.constraints, max_tilt_deg=self.max_tilt_deg)


#: Command-line options of the settings' fields, so that both name the same thing.
OPTION_OF = {"sensor_range_m": "--sensor-range", "speed_mps": "--speed", "max_time_s": "--seconds",
             "start_xyz": "--start", "goal_xyz": "--goal", "planner": "--planner", "follow": "--follow",
             "controller": "--controller", "max_tilt_deg": "--max-tilt"}
#: Allowed flight speeds [m/s] (MissionSettings.speed_mps and --speed).
MIN_SPEED_MPS, MAX_SPEED_MPS = 0.02, 5.0
#: Allowed sensor ranges [m]: from 5 cm (the hit gap, range / 8, is then 6 mm)
#: to 1.5 m (the planner's hit gap must stay below its 0.25 m return radius,
#: i.e. range < 2 m; the paper uses 0.2 and 0.4).
MIN_SENSOR_RANGE_M, MAX_SENSOR_RANGE_M = 0.05, 1.5


def _label(name: str) -> str:
    return f"{name} ({OPTION_OF[name]})" if name in OPTION_OF else name


def _real(name: str, v) -> float:
    """A real number as float: Python and numpy numbers accepted, booleans refused."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise ValueError(f"{_label(name)} must be a number, got {v!r} ({type(v).__name__})")
    f = float(v)
    if not (math.isfinite(f) and f > 0):
        raise ValueError(f"{_label(name)} must be a positive number, got {v!r}")
    return f


def _point(name: str, v) -> tuple[float, float, float]:
    items = list(v) if isinstance(v, (list, tuple, np.ndarray)) else None
    if items is None or len(items) != 3 or any(
            isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real) for x in items):
        raise ValueError(f"{_label(name)} must be three finite numbers (x, y, z) in metres, got {v!r}")
    out = tuple(float(x) for x in items)
    if not all(math.isfinite(x) for x in out):
        raise ValueError(f"{_label(name)} must be three finite numbers (x, y, z) in metres, got {v!r}")
    return out


def check_sensor_range(range_m: float, what: str) -> None:
    """ValueError naming ``what`` unless MIN_SENSOR_RANGE_M <= range_m <= MAX_SENSOR_RANGE_M."""
    if not MIN_SENSOR_RANGE_M <= range_m <= MAX_SENSOR_RANGE_M:
        raise ValueError(
            f"{what} = {range_m:g} m is outside the allowed {MIN_SENSOR_RANGE_M:g}..{MAX_SENSOR_RANGE_M:g} m "
            "(above 1.5 m the planner's hit gap, range / 8, reaches its 0.25 m return radius; "
            "the paper uses 0.2 and 0.4)")


#: Rows of the planner's records (scans, m-lines) before they first double.
PLANNER_RECORD_ROWS = 4096


class PlannerReference:
    """The reference source of a mission: sense, plan, lift to (x, y, z, psi).

    Records, per control period, the scan distances, the planner's mode and
    m-line, for figures and videos.
    """

    def __init__(self, world: World, planner, altitude_m: float, max_steps: int,
                 scan: Callable[[World], Any] | None = None) -> None:
        self.world, self.planner, self.altitude_m = world, planner, altitude_m
        # the ring as the planner gets it: exact (the paper's) or with its faults
        self._read_scan = read_scan if scan is None else scan
        n = planner.settings.horizon_steps
        self._ref = np.zeros((n, 4))
        self._ref[:, 2] = altitude_m
        # grown by doubling up to max_steps: a 24 h limit (slow speed, big map) must not
        # allocate 1 GB of scans before the first step of what may be a short flight
        self._max_steps = max_steps
        n0 = min(max_steps, PLANNER_RECORD_ROWS)
        self.scan_m = np.full((n0, len(world.rangefinder_ids)), np.inf)
        self.modes: list[str] = []
        self.m_lines = np.zeros((n0, 2, 2))
        self._k = 0
        self._scan = None
        self._hits_xy = np.empty((len(world.ir_site_ids), 2))

    def reference(self, time_s: float, state: np.ndarray) -> np.ndarray:
        scan = self._read_scan(self.world)
        self._scan = scan
        plan = self.planner.step(time_s, state[[X, Y]], scan)
        k = self._k
        if k == len(self.scan_m) and k < self._max_steps:
            # rows k.. are written before they are read: no fill, so memory not yet used
            # is not touched (the resident size follows the rows written)
            n = min(2 * k, self._max_steps)
            self.scan_m = grown_rows(self.scan_m, n)
            self.m_lines = grown_rows(self.m_lines, n)
        if k < len(self.scan_m):
            self.scan_m[k] = scan.distances_m
            self.m_lines[k, 0], self.m_lines[k, 1] = plan.m_line_xy
        self.modes.append(plan.mode.value)
        self._k += 1
        self._ref[:, :2] = plan.reference_xy
        return self._ref

    def obstacle_points_xy(self) -> np.ndarray:
        """(k, 2) world xy of this period's range hits (for the constrained
        controller's wall rows)."""
        if self._scan is None:
            return np.zeros((0, 2))
        scan = self._scan  # into one buffer, reused every period (the controller copies)
        if len(self._hits_xy) < len(scan.distances_m):
            self._hits_xy = np.empty((len(scan.distances_m), 2))
        n = _kernels.hit_points_kernel(scan.origins_xy, scan.directions_xy, scan.distances_m, self._hits_xy)
        return self._hits_xy[:n]

    def warm_up(self) -> None:
        """Read the sensors once (no planning): loads the compiled scan kernels
        before the flight's clock starts."""
        rays_needed(self.world)
        self.world.rays_skipped = False
        scan = read_scan(self.world)
        _kernels.hit_points_kernel(scan.origins_xy, scan.directions_xy, scan.distances_m,
                                   self._hits_xy.copy())

    def verdict(self) -> tuple[Outcome, str] | None:
        if self.planner.mode is Mode.UNREACHABLE:
            ev = self.planner.events[-1]
            return (Outcome.UNREACHABLE,
                    f"the planner returned to its hit point at ({ev.position_xy[0]:.2f}, "
                    f"{ev.position_xy[1]:.2f}) after following the boundary: the goal is unreachable")
        return None


#: Arrival judged on a state estimate: within 2 cm of the goal at under 5 cm/s for
#: 1 s. The estimate's own noise (about 5 mm and 2 cm/s with a 2 cm fix) keeps it
#: from settling in the calm band of 1 cm and 1 cm/s.
ESTIMATED_ARRIVAL_RADIUS_M = 0.02
ESTIMATED_ARRIVAL_SPEED_MPS = 0.05


def disturbance_record(settings: DisturbanceSettings | None, disturbed: DisturbedWorld | None,
                       result: FlightResult) -> dict[str, Any]:
    """What result.json says of the world of a flight: the seed, every effective setting,
    the estimation error (median, max; 0 on the exact state) and the per-period
    estimate and wind."""
    settings = settings if settings is not None else DisturbanceSettings()
    n = len(result.times_s)
    out: dict[str, Any] = {"seed": settings.seed,
                           "disturbances": (disturbed.effective() if disturbed is not None
                                            else settings.to_dict())}
    errors = np.zeros(n)
    series: dict[str, Any] = {}
    if disturbed is not None:
        if disturbed.state_source is not None:
            est = disturbed.estimates[:n]
            errors = np.linalg.norm(est[:, [X, Y, Z]] - result.states[:, [X, Y, Z]], axis=1)
            series["estimate"] = est.copy()
            # (horizontal, vertical) x (var p, cov pv, var v)
            series["covariance_pv"] = disturbed.covariances[:n].copy()
        if disturbed.wind is not None:
            series["wind_mps"] = disturbed.wind_mps[:n].copy()
    out["estimation_error_m"] = {"median": float(np.median(errors)) if n else 0.0,
                                 "max": float(errors.max()) if n else 0.0}
    out["state_source"] = "estimate" if disturbed is not None and disturbed.state_source else "truth"
    out["disturbance_series"] = series
    return out


def default_time_limit_s(map_spec: MapSpec, start, goal, speed_mps: float, standoff_m: float) -> float:
    """Generous time limit: four times Lumelsky & Stepanov's Bug2 bound
    (D + sum of the grown obstacles' perimeters, taking every n_i = 2) at the
    flight speed, plus 30 s to start and settle, at most ``MAX_FLIGHT_TIME_S``
    (big maps and slow speeds: the default then still fits). The planner never
    sees it."""
    d = float(np.linalg.norm(np.asarray(goal[:2]) - np.asarray(start[:2])))
    perimeter = (float(shapely.length(shapely.buffer(np.array(map_spec.footprints, dtype=object), standoff_m)).sum())
                 if map_spec.footprints else 0.0)
    return min(30.0 + 4.0 * (d + perimeter) / speed_mps, MAX_FLIGHT_TIME_S)


@dataclass
class Mission:
    """A validated, compiled mission, ready to fly (see :func:`prepare_mission`)."""

    map_spec: MapSpec
    settings: MissionSettings
    world: World
    plant: Plant
    controller: PredictiveFunctionalController
    planner: Any
    start_xyz: np.ndarray
    goal_xyz: np.ndarray
    sensor_range_m: float
    planner_settings: PlannerSettings
    max_time_s: float
    meshes: tuple[MeshObstacle, ...] = ()
    speed: SpeedDecision | None = None
    flown: bool = False
    disturbed: DisturbedWorld | None = None

    def fly(self, progress: Callable[[float], None] | None = None) -> FlightResult:
        """Fly the mission. A Mission flies once (the planner keeps its memory and
        the world its state): prepare a new one for another flight."""
        if self.flown:
            raise RuntimeError("this Mission has flown already; call prepare_mission() again for another flight")
        self.flown = True
        ts = self.settings.pfc.sample_time_s
        max_steps = int(self.max_time_s / ts) + 2
        dw = self.disturbed
        source = PlannerReference(self.world, self.planner, float(self.goal_xyz[2]), max_steps,
                                  scan=dw.scan if dw is not None and dw.faulty_scan else None)
        estimated = dw is not None and dw.state_source is not None
        # with an estimated state, arrival is judged on the estimate (the truth is not
        # known on board) with a band its noise can settle in (README, "A real world")
        arrival = (Arrival(tuple(self.goal_xyz), radius_m=ESTIMATED_ARRIVAL_RADIUS_M,
                           speed_mps=ESTIMATED_ARRIVAL_SPEED_MPS) if estimated
                   else Arrival(tuple(self.goal_xyz)))
        flight = FlightSettings(max_time_s=self.max_time_s, arrival=arrival,
                                record_prediction=self.settings.record_prediction)
        result = fly(self.plant, self.controller, source, flight, progress=progress,
                     state_source=None if dw is None else dw.state_source)
        n = len(result.times_s)
        result.extra.update(disturbance_record(self.settings.disturbances, dw, result))
        err = float(np.linalg.norm(result.final_position - self.goal_xyz))
        result.extra.update({
            "planner": self.settings.planner,
            "map": self.map_spec.name,
            "map_path": str(self.map_spec.path),
            "start": self.start_xyz.tolist(),
            "goal": self.goal_xyz.tolist(),
            "sensor_range_m": self.sensor_range_m,
            "speed_mps": self.planner_settings.effective_speed_mps,
            "speed_requested_mps": (self.speed.requested_mps if self.speed is not None
                                    else self.planner_settings.effective_speed_mps),
            "speed_cap_mps": None if self.speed is None else self.speed.cap_mps,
            "speed_governor": self.settings.speed_governor,
            "follow": self.planner_settings.follow,
            "standoff_m": self.planner_settings.standoff_m,
            "min_standoff_m": self.planner_settings.min_standoff_m,
            "adaptive_standoff": self.planner_settings.adaptive_standoff,
            "sensor_cones": self.world.ir_ring.has_cones,
            "rays_per_period": self.world.ir_ring.ray_count,
            "final_error_m": err,
            "events": [{"time_s": e.time_s, "kind": e.kind,
                        "position": [float(e.position_xy[0]), float(e.position_xy[1])],
                        "distance_to_goal_m": e.distance_to_goal_m} for e in self.planner.events],
            "meshes": [{"path": str(ob.path), "pos": list(ob.pos_xyz), "scale": ob.scale,
                        "yaw_deg": ob.yaw_deg} for ob in self.meshes],
            "mujoco_version": mujoco.__version__,
            "physics_notices": list(self.world.physics_notices),
        })
        # per-period planner records (numpy; to_dict turns them into lists)
        result.extra["planner_series"] = {
            "scan_m": np.where(np.isfinite(source.scan_m[:n]), source.scan_m[:n], -1.0),
            "mode": source.modes[:n],
            "m_line": source.m_lines[:n],
        }
        return result


def prepare_mission(map_source: str | Path | MapSpec, settings: MissionSettings = MissionSettings(),
                    *, edit_spec: Callable[[mujoco.MjSpec], None] | None = None,
                    meshes: Sequence[MeshObstacle] = ()) -> Mission:
    """Load, validate and compile everything a mission needs; fly nothing.

    ``meshes`` are obstacle meshes added to the map (:mod:`quadbug_mj.maps.meshes`):
    validated first, their true footprints join the map's for the endpoint
    checks, concave ones collide through convex parts.

    Raises:
        MeshError: a mesh cannot be used (before anything else is done).
        MapError: the map cannot be used (unreadable, not static, start or goal
            inside / too near an obstacle, missing start, goal or range).
        ValueError: bad settings (timestep, planner, numbers).
    """
    if not isinstance(settings, MissionSettings):
        raise TypeError(f"settings must be a MissionSettings, got {settings!r}; "
                        "pass MissionSettings(...) or leave it out for the defaults")
    if edit_spec is not None and not callable(edit_spec):
        raise TypeError(f"edit_spec must be a function of an MjSpec, got {edit_spec!r}")
    if isinstance(meshes, (str, Path, MeshObstacle)):
        raise TypeError("meshes must be a sequence of MeshObstacle, e.g. meshes=[MeshObstacle(path)]")
    for ob in meshes:  # MeshError before any other work (reading and checking only)
        if not isinstance(ob, MeshObstacle):
            raise TypeError(f"meshes must be MeshObstacle, got {type(ob).__name__}")
        validate_mesh(ob.path, scale=ob.scale)
    if not isinstance(map_source, (str, Path, MapSpec)):
        raise TypeError(f"map_source must be a built-in map name, a file path or a MapSpec, "
                        f"got {map_source!r}")
    for name in ("start_xyz", "goal_xyz"):  # before any map work: below the ground is no map's fault
        p = getattr(settings, name)
        if p is not None and p[2] < MIN_ALTITUDE_M:
            raise MapError(f"the {name[:-4]} altitude z = {p[2]:g} m is below {MIN_ALTITUDE_M} m "
                           f"({OPTION_OF[name]}): the rotor discs would touch the ground; fly higher "
                           "(the paper flies at 5 m)")
    # the endpoints flown (not the map's own, when overridden) decide the altitude band
    # and are checked in 3-D (quadbug_mj.maps.clearance)
    if isinstance(map_source, MapSpec):
        map_spec = map_source
        if settings.start_xyz is not None or settings.goal_xyz is not None:
            map_spec = load_map(map_spec.path, start_xyz=settings.start_xyz, goal_xyz=settings.goal_xyz)
    else:
        map_spec = load_map(map_source, start_xyz=settings.start_xyz, goal_xyz=settings.goal_xyz)
    if meshes:
        map_spec = add_mesh_footprints(map_spec, meshes)
    start = settings.start_xyz if settings.start_xyz is not None else map_spec.start_xyz
    goal = settings.goal_xyz if settings.goal_xyz is not None else map_spec.goal_xyz
    if start is None:
        raise MapError(f"{map_spec.path}: the map has no 'start' numeric; add "
                       "<numeric name=\"start\" data=\"x y z\"/> to its <custom> or pass a start (--start)")
    if goal is None:
        raise MapError(f"{map_spec.path}: the map has no 'goal' numeric; add "
                       "<numeric name=\"goal\" data=\"x y z\"/> to its <custom> or pass a goal (--goal)")
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    rng = settings.sensor_range_m if settings.sensor_range_m is not None else map_spec.sensor_range_m
    if rng is None:  # the range belongs to the vehicle: its model's ir_range (the paper's 0.4 m)
        rng = default_sensor_range_m()
    elif settings.sensor_range_m is None:
        try:
            check_sensor_range(float(rng), f"map {map_spec.path}: its numeric sensor_range")
        except ValueError as exc:
            raise MapError(f"{exc}; change the map's numeric or pass --sensor-range") from None
    if np.linalg.norm(goal[:2] - start[:2]) < 1e-6:
        raise ValueError(f"start {start.tolist()} and goal {goal.tolist()} are the same point in the plane")
    if map_spec.area_xy is not None:
        xmin, ymin, xmax, ymax = map_spec.area_xy
        for name, p in (("start", start), ("goal", goal)):
            if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
                raise MapError(
                    f"{map_spec.path}: the {name} {p.tolist()} lies outside the map's area "
                    f"x {xmin:g}..{xmax:g}, y {ymin:g}..{ymax:g} m; pass a point inside it")
    for name, p in (("start", start), ("goal", goal)):
        if p[2] < MIN_ALTITUDE_M:
            raise MapError(f"{map_spec.path}: the {name} altitude z = {p[2]:g} m is below {MIN_ALTITUDE_M} m: "
                           "the rotor discs would touch the ground; fly higher (the paper flies at 5 m)")
    for label, p in (("start", start), ("goal", goal)) if meshes else ():
        # the user meshes' true cross-sections at the endpoint's own altitude (cheap, before
        # their decomposition; the map's own geoms were judged in 3-D by load_map): inside or
        # beside a mesh is refused here; under or over one, by the composed world's 3-D check
        band = (float(p[2]) - 1e-3, float(p[2]) + 1e-3)
        names, polys = [], []
        for i, ob in enumerate(meshes):
            for poly in footprint_polygons(footprint(ob, band)):
                names.append(f"mesh{i}")
                polys.append(poly)
        only = replace(map_spec, obstacle_names=tuple(names), footprints=tuple(polys), altitude_band_m=band)
        check_endpoints(only, p if label == "start" else None, p if label == "goal" else None)
    follow = settings.follow or map_spec.follow or "left"
    try:
        planner_settings = PlannerSettings(
            sample_time_s=settings.pfc.sample_time_s, horizon_steps=settings.pfc.prediction_horizon,
            sensor_range_m=float(rng), speed_mps=settings.speed_mps, follow=follow,
            clearance_m=settings.clearance_m, adaptive_standoff=settings.adaptive_standoff)
    except ValueError as exc:
        raise ValueError(f"the planner cannot use these settings (sensor range {float(rng):g} m, "
                         f"clearance {settings.clearance_m}): {exc}") from None
    speed = planner_settings.effective_speed_mps
    if not MIN_SPEED_MPS <= speed <= MAX_SPEED_MPS:
        raise ValueError(f"the flight speed {speed:g} m/s that the sensor range gives is outside the allowed "
                         f"{MIN_SPEED_MPS:g}..{MAX_SPEED_MPS:g} m/s; pass --speed (speed_mps)")
    line_s = float(np.linalg.norm(goal[:2] - start[:2])) / speed
    if settings.max_time_s is None and line_s > MAX_FLIGHT_TIME_S:
        raise ValueError(f"{_label('speed_mps')} = {speed:g} m/s: the straight line alone takes {line_s:.0f} s, "
                         f"beyond the {MAX_FLIGHT_TIME_S:g} s cap on a flight; fly faster than "
                         f"{line_s * speed / MAX_FLIGHT_TIME_S:.3g} m/s")
    if meshes:  # every check passed: now the (cached) convex decomposition
        mesh_edit, user_edit = mesh_edit_spec(meshes), edit_spec

        def edit_spec(spec: mujoco.MjSpec) -> None:  # the meshes, then the caller's edit
            mesh_edit(spec)
            if user_edit is not None:
                user_edit(spec)
    world = build_world(map_spec, start_xyz=start, sensor_range_m=float(rng),
                        physics_timestep_s=settings.physics_timestep_s,
                        control_period_s=settings.pfc.sample_time_s, edit_spec=edit_spec,
                        start_checked=True, sensor_cones=settings.sensor_cones)
    plant = Plant(world.model, world.data, control_period_s=settings.pfc.sample_time_s,
                  prefix=world.vehicle_prefix, contact_probe=world.contacts,
                  probe_distance_m=world.clearance_probe_m)
    plant.sensor_gate = lambda: rays_needed(world)  # cast the ring only when it can hit something
    controller = make_controller(settings.controller, QuadrotorModel(plant.params), settings.pfc,
                                 settings.constraint_settings)
    speed = None
    if settings.speed_governor:
        speed = govern_speed(planner_settings.effective_speed_mps, float(rng), settings.max_tilt_deg,
                             plant.params.gravity_mps2)
        if speed.capped:
            planner_settings = dataclasses.replace(planner_settings, speed_mps=speed.flown_mps)
    planner = PLANNERS[settings.planner](start[:2], goal[:2], planner_settings)
    # 3-D, on the composed world (user meshes and the convex parts of concave ones included)
    world.check_clearance([("start", start), ("goal", goal)])
    # at the speed flown (the governor's, when it capped the one asked)
    max_time = settings.max_time_s or default_time_limit_s(
        map_spec, start, goal, planner_settings.effective_speed_mps, planner_settings.standoff_m)
    # after the controller took the nominal model: the plant's errors, wind and faults
    disturbed = DisturbedWorld.build(settings.disturbances, world, plant, altitude_m=float(goal[2]),
                                     max_steps=int(max_time / settings.pfc.sample_time_s) + 2)
    if disturbed is not None and disturbed.state_source is not None:
        # the estimator reads MuJoCo's IMU every period: sensors stay on (the gate skips
        # every sensor, not only the rays)
        plant.sensor_gate = None
    return Mission(disturbed=disturbed, map_spec=map_spec, settings=settings, world=world, plant=plant,
                   controller=controller, planner=planner, start_xyz=start, goal_xyz=goal,
                   sensor_range_m=float(rng), planner_settings=planner_settings, max_time_s=max_time,
                   meshes=tuple(meshes), speed=speed)


def fly_mission(map_source: str | Path | MapSpec, settings: MissionSettings = MissionSettings(),
                *, edit_spec: Callable[[mujoco.MjSpec], None] | None = None,
                meshes: Sequence[MeshObstacle] = (),
                progress: Callable[[float], None] | None = None) -> FlightResult:
    """Prepare and fly one mission (see :func:`prepare_mission`)."""
    return prepare_mission(map_source, settings, edit_spec=edit_spec, meshes=meshes).fly(progress=progress)
