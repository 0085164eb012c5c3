"""A mission: a map, a planner that sees only its sensors, and the flight core.

``fly_mission(map, MissionSettings(...))`` is the whole of the paper's method
(Fig. 4): MuJoCo rangefinders feed Bug2 or online-Bug2 (:mod:`quadbug_mj.planning`),
whose next ``p`` reference points the re-linearised PFC tracks
(:mod:`quadbug_mj.control`) on the MuJoCo plant (:mod:`quadbug_mj.plant`).

Everything that can be checked is checked before the first step
(:func:`prepare_mission`): the map loads and compiles, start and goal are finite,
inside no obstacle and clear of them by the vehicle radius, the sensor range
and speed are positive, the planner name is known. A flight then ends as
reached (settled at the goal, :class:`quadbug_mj.flight.Arrival`), unreachable
(the planner's proof), collision (a vehicle geom touched an obstacle),
timeout or diverged.

The planner gets the vehicle's (x, y) and one :class:`RangeScan` a period; the
reference altitude is the goal's z and the yaw reference 0 (the paper's
missions keep altitude and attitude, section 2-2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import mujoco
import numpy as np

from .control import PfcSettings, PredictiveFunctionalController
from .dynamics import QuadrotorModel, X, Y
from .errors import MapError
from .flight import MAX_FLIGHT_TIME_S, Arrival, FlightResult, FlightSettings, Outcome, fly
from .maps import MapSpec, check_endpoints, load_map
from .meshes import MeshObstacle, add_mesh_footprints, mesh_edit_spec, validate_mesh
from .planning import Bug2Planner, Mode, OnlineBug2Planner, PlannerSettings
from .plant import DEFAULT_TIMESTEP_S, Plant
from .ir_ring import default_sensor_range_m
from .sensing import rays_needed, read_scan
from .world import World, build_world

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
        pfc: controller settings.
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
    sensor_cones: bool = True
    adaptive_standoff: bool = True

    def __post_init__(self) -> None:
        for name in ("sensor_cones", "adaptive_standoff"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.follow not in (None, "left", "right"):
            raise ValueError(f"follow must be 'left' or 'right', got {self.follow!r}")
        if self.planner not in PLANNERS:
            raise ValueError(f"unknown planner {self.planner!r}: choose one of {', '.join(PLANNERS)}")
        for name in ("sensor_range_m", "speed_mps", "clearance_m", "max_time_s"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if self.max_time_s is not None and not self.pfc.sample_time_s <= self.max_time_s <= MAX_FLIGHT_TIME_S:
            raise ValueError(f"max_time_s must lie between one control period ({self.pfc.sample_time_s} s) "
                             f"and {MAX_FLIGHT_TIME_S:g} s, got {self.max_time_s!r}")
        for name in ("start_xyz", "goal_xyz"):
            v = getattr(self, name)
            if v is not None:
                a = np.asarray(v, dtype=float)
                if a.shape != (3,) or not np.isfinite(a).all():
                    raise ValueError(f"{name} must be three finite numbers (x, y, z) in metres, got {v!r}")


class PlannerReference:
    """The reference source of a mission: sense, plan, lift to (x, y, z, psi).

    Records, per control period, the scan distances, the planner's mode and
    m-line, for figures and videos.
    """

    def __init__(self, world: World, planner, altitude_m: float, max_steps: int) -> None:
        self.world, self.planner, self.altitude_m = world, planner, altitude_m
        n = planner.settings.horizon_steps
        self._ref = np.zeros((n, 4))
        self._ref[:, 2] = altitude_m
        self.scan_m = np.full((max_steps, len(world.rangefinder_ids)), np.inf)
        self.modes: list[str] = []
        self.m_lines = np.zeros((max_steps, 2, 2))
        self._k = 0

    def reference(self, time_s: float, state: np.ndarray) -> np.ndarray:
        scan = read_scan(self.world)
        plan = self.planner.step(time_s, state[[X, Y]], scan)
        k = self._k
        if k < len(self.scan_m):
            self.scan_m[k] = scan.distances_m
            self.m_lines[k, 0], self.m_lines[k, 1] = plan.m_line_xy
        self.modes.append(plan.mode.value)
        self._k += 1
        self._ref[:, :2] = plan.reference_xy
        return self._ref

    def warm_up(self) -> None:
        """Read the sensors once (no planning): loads the compiled scan kernels
        before the flight's clock starts."""
        rays_needed(self.world)
        self.world.rays_skipped = False
        read_scan(self.world)

    def verdict(self) -> tuple[Outcome, str] | None:
        if self.planner.mode is Mode.UNREACHABLE:
            ev = self.planner.events[-1]
            return (Outcome.UNREACHABLE,
                    f"the planner returned to its hit point at ({ev.position_xy[0]:.2f}, "
                    f"{ev.position_xy[1]:.2f}) after following the boundary: the goal is unreachable")
        return None


def default_time_limit_s(map_spec: MapSpec, start, goal, speed_mps: float, standoff_m: float) -> float:
    """Generous time limit: four times Lumelsky & Stepanov's Bug2 bound
    (D + sum of the grown obstacles' perimeters, taking every n_i = 2) at the
    flight speed, plus 30 s to start and settle. The planner never sees it."""
    d = float(np.linalg.norm(np.asarray(goal[:2]) - np.asarray(start[:2])))
    perimeter = sum(p.buffer(standoff_m).length for p in map_spec.footprints) if map_spec.footprints else 0.0
    return 30.0 + 4.0 * (d + perimeter) / speed_mps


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
    flown: bool = False

    def fly(self, progress: Callable[[float], None] | None = None) -> FlightResult:
        """Fly the mission. A Mission flies once (the planner keeps its memory and
        the world its state): prepare a new one for another flight."""
        if self.flown:
            raise RuntimeError("this Mission has flown already; call prepare_mission() again for another flight")
        self.flown = True
        ts = self.settings.pfc.sample_time_s
        max_steps = int(self.max_time_s / ts) + 2
        source = PlannerReference(self.world, self.planner, float(self.goal_xyz[2]), max_steps)
        flight = FlightSettings(max_time_s=self.max_time_s, arrival=Arrival(tuple(self.goal_xyz)),
                                record_prediction=self.settings.record_prediction)
        result = fly(self.plant, self.controller, source, flight, progress=progress)
        n = len(result.times_s)
        err = float(np.linalg.norm(result.final_position - self.goal_xyz))
        result.extra.update({
            "planner": self.settings.planner,
            "map": self.map_spec.name,
            "map_path": str(self.map_spec.path),
            "start": self.start_xyz.tolist(),
            "goal": self.goal_xyz.tolist(),
            "sensor_range_m": self.sensor_range_m,
            "speed_mps": self.planner_settings.effective_speed_mps,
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

    ``meshes`` are obstacle meshes added to the map (:mod:`quadbug_mj.meshes`):
    validated first, their true footprints join the map's for the endpoint
    checks, concave ones collide through convex parts.

    Raises:
        MeshError: a mesh cannot be used (before anything else is done).
        MapError: the map cannot be used (unreadable, not static, start or goal
            inside / too near an obstacle, missing start, goal or range).
        ValueError: bad settings (timestep, planner, numbers).
    """
    for ob in meshes:  # MeshError before any other work (reading and checking only)
        if not isinstance(ob, MeshObstacle):
            raise TypeError(f"meshes must be MeshObstacle, got {type(ob).__name__}")
        validate_mesh(ob.path, scale=ob.scale)
    map_spec = map_source if isinstance(map_source, MapSpec) else load_map(map_source)
    if meshes:
        map_spec = add_mesh_footprints(map_spec, meshes)
    start = settings.start_xyz if settings.start_xyz is not None else map_spec.start_xyz
    goal = settings.goal_xyz if settings.goal_xyz is not None else map_spec.goal_xyz
    if start is None:
        raise MapError(f"{map_spec.path}: the map has no 'start' numeric; add "
                       "<numeric name=\"start\" data=\"x y z\"/> to its <custom> or pass a start")
    if goal is None:
        raise MapError(f"{map_spec.path}: the map has no 'goal' numeric; add "
                       "<numeric name=\"goal\" data=\"x y z\"/> to its <custom> or pass a goal")
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    rng = settings.sensor_range_m if settings.sensor_range_m is not None else map_spec.sensor_range_m
    if rng is None:  # the range belongs to the vehicle: its model's ir_range (the paper's 0.4 m)
        rng = default_sensor_range_m()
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
    check_endpoints(map_spec, start, goal)
    follow = settings.follow or map_spec.follow or "left"
    planner_settings = PlannerSettings(
        sample_time_s=settings.pfc.sample_time_s, horizon_steps=settings.pfc.prediction_horizon,
        sensor_range_m=float(rng), speed_mps=settings.speed_mps, follow=follow,
        clearance_m=settings.clearance_m, adaptive_standoff=settings.adaptive_standoff)
    if meshes:  # every check passed: now the (cached) convex decomposition
        mesh_edit, user_edit = mesh_edit_spec(meshes), edit_spec

        def edit_spec(spec: mujoco.MjSpec) -> None:  # the meshes, then the caller's edit
            mesh_edit(spec)
            if user_edit is not None:
                user_edit(spec)
    world = build_world(map_spec, start_xyz=start, sensor_range_m=float(rng),
                        physics_timestep_s=settings.physics_timestep_s,
                        control_period_s=settings.pfc.sample_time_s, edit_spec=edit_spec,
                        sensor_cones=settings.sensor_cones)
    plant = Plant(world.model, world.data, control_period_s=settings.pfc.sample_time_s,
                  prefix=world.vehicle_prefix, contact_probe=world.contacts,
                  probe_distance_m=world.clearance_probe_m)
    plant.sensor_gate = lambda: rays_needed(world)  # cast the ring only when it can hit something
    controller = PredictiveFunctionalController(QuadrotorModel(plant.params), settings.pfc)
    planner = PLANNERS[settings.planner](start[:2], goal[:2], planner_settings)
    max_time = settings.max_time_s or default_time_limit_s(
        map_spec, start, goal, planner_settings.effective_speed_mps, planner_settings.standoff_m)
    return Mission(map_spec=map_spec, settings=settings, world=world, plant=plant,
                   controller=controller, planner=planner, start_xyz=start, goal_xyz=goal,
                   sensor_range_m=float(rng), planner_settings=planner_settings, max_time_s=max_time,
                   meshes=tuple(meshes))


def fly_mission(map_source: str | Path | MapSpec, settings: MissionSettings = MissionSettings(),
                *, edit_spec: Callable[[mujoco.MjSpec], None] | None = None,
                meshes: Sequence[MeshObstacle] = (),
                progress: Callable[[float], None] | None = None) -> FlightResult:
    """Prepare and fly one mission (see :func:`prepare_mission`)."""
    return prepare_mission(map_source, settings, edit_spec=edit_spec, meshes=meshes).fly(progress=progress)
