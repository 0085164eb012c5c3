"""A mission assembled as one pipeline, and flown.

``fly_mission(map, MissionSettings(...))`` is the whole of the paper's method
(Fig. 4): MuJoCo rangefinders feed Bug2 or online-Bug2 (:mod:`quadbug_mj.planning`),
whose next ``p`` reference points the re-linearised PFC tracks
(:mod:`quadbug_mj.control`) on the MuJoCo plant (:mod:`quadbug_mj.sim.plant`).

:func:`prepare_mission` checks everything that can be checked before the first step,
in one straight line: the settings (on construction), the user's meshes (read and
checked), the map loaded with its endpoints judged once, in 3-D
(:func:`quadbug_mj.maps.loading.load_map`), the planner's settings and speed, then the
world, the plant, the controller, the speed governor, the planner and the
disturbances are built. A flight then ends as reached (settled at the goal,
:class:`quadbug_mj.mission.flight.Arrival`), unreachable (the planner's proof),
collision (a vehicle geom touched an obstacle), timeout or diverged.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import mujoco
import numpy as np
import shapely

from quadbug_mj.control import SpeedDecision, braking_decel_mps2, govern_speed, holdable_tilt_deg, make_controller
from quadbug_mj.control.pfc import PredictiveFunctionalController
from quadbug_mj.disturbances import DisturbanceSettings, DisturbedWorld, hover_error_sigma_m
from quadbug_mj.errors import MapError
from quadbug_mj.maps.loading import MapSpec, load_map
from quadbug_mj.maps.meshes import MeshObstacle, validate_mesh
from quadbug_mj.mission.flight import MAX_FLIGHT_TIME_S, Arrival, FlightResult, FlightSettings, fly
from quadbug_mj.mission.reference import PlannerReference
from quadbug_mj.mission.settings import (MAX_SPEED_MPS, MIN_SPEED_MPS, PLANNERS, MissionSettings,
                                         option_label, check_follow_range, check_sensor_range)
from quadbug_mj.disturbances.wind import turbulence_parameters
from quadbug_mj.planning import PlannerSettings, make_planner
from quadbug_mj.sim.dynamics import QuadrotorModel, X, Y, Z
from quadbug_mj.sim.ir_ring import default_sensor_range_m
from quadbug_mj.sim.plant import Plant
from quadbug_mj.sim.sensing import rays_needed
from quadbug_mj.sim.world import World, build_world

__all__ = ["PLANNERS", "MissionSettings", "Mission", "PlannerReference", "prepare_mission", "fly_mission",
           "default_time_limit_s", "disturbance_record", "arrival_for", "PAPER_ARRIVAL"]


#: The band a state estimate settles in when the controller believes it has arrived:
#: within 2 cm of the goal at under 5 cm/s. The estimate's own noise (about 5 mm and
#: 2 cm/s with a 2 cm fix) keeps it from settling in the calm band of 1 cm and 1 cm/s.
#: Arrival itself is judged on the truth (:func:`arrival_for`); an estimate that has
#: settled in this band while the truth has not ends the flight MISSED.
ESTIMATED_ARRIVAL_RADIUS_M = 0.02
ESTIMATED_ARRIVAL_SPEED_MPS = 0.05
#: The paper's calm arrival: within 1 cm of the goal at under 1 cm/s, held 1 s.
PAPER_ARRIVAL = (0.01, 0.01, 1.0)
#: How far turbulence moves a hovering vehicle within a 1 s hold, per m/s of Dryden's
#: sigma_u [m / (m/s)]: the 95th percentile of the largest error of 1 s windows of a
#: 50 s hover in MIL-F-8785C turbulence from the mean wind (1.5-9 m/s; sigma_u
#: 0.3-1.8 m/s) with the measured drag was 0.058-0.073 sigma_u for the paper's PFC and
#: the constrained controller alike (tests/test_faithful_world.py flies it again).
TURBULENCE_HOLD_ALLOWANCE_S = 0.08


def arrival_for(goal_xyz, disturbances: DisturbanceSettings | None, estimated: bool,
                user: tuple[float, float, float] | None = None, *, sample_time_s: float = 0.02,
                gravity_mps2: float = 9.81) -> Arrival:
    """The tolerance that judges a flight's arrival, on MuJoCo's true state.

    * The paper's calm world (no disturbance): :data:`PAPER_ARRIVAL`, the speed
      judged every period.
    * A disturbed world: the radius is the paper's 1 cm plus two standard deviations
      of the position fix's error, white and Gauss-Markov (the part of the estimate's
      error the vehicle cannot know: the controller settles the estimate, the truth
      lies about that far off; a Gauss-Markov error of 2 cm / 1 s leaves the best
      filter 1.4-1.6 cm a axis, its steady-state Riccati solution); the speed 1 cm/s
      plus, with a Gauss-Markov error e, two standard deviations of its mean rate over
      the hold T, sigma sqrt(2 (1 - exp(-T / tau))) / T (the truth wanders with the
      estimate's error while the estimate holds still); flown on the estimate, the
      same for the error the filter leaves of the fix's white noise: two of sqrt(2)
      sigma_e / T, sigma_e the filter's steady-state position sigma at hover
      (:func:`~quadbug_mj.disturbances.hover_error_sigma_m`, for ``sample_time_s``;
      sqrt(2) sigma_e bounds the change's sigma over T for an error correlated
      positively over it: 0.43-0.63 at 1 s for 0.05-0.2 m fixes); in turbulence both grow by
      what it moves a hovering vehicle within the hold
      (:data:`TURBULENCE_HOLD_ALLOWANCE_S` sigma_u, and that over the hold); the speed
      judged as the mean velocity over the 1 s hold (in turbulence the vehicle holds its place to
      millimetres while its instantaneous speed jitters by centimetres a second). A fix whose bias walks is not in the
      radius: the vehicle really is off the goal then, and the flight says so.
    * ``user`` (``--arrival RADIUS SPEED HOLD``): those numbers, the speed judged as
      the world asks (mean over the hold when disturbed).

    With an estimated state the estimate's band (:data:`ESTIMATED_ARRIVAL_RADIUS_M`,
    ``_SPEED_MPS``) is passed on, for the MISSED verdict.
    """
    disturbed = disturbances is not None and not disturbances.calm
    band = (ESTIMATED_ARRIVAL_RADIUS_M, ESTIMATED_ARRIVAL_SPEED_MPS) if estimated else None
    if user is not None:
        radius, speed, hold = user
        source = "user"
    elif disturbed:
        fix = disturbances.position_fix
        radius = PAPER_ARRIVAL[0] + 2.0 * math.hypot(fix.noise_m, fix.markov_sigma_m)
        hold = PAPER_ARRIVAL[2]
        speed = PAPER_ARRIVAL[1]
        if fix.markov_sigma_m > 0:  # the fix error's mean rate over the hold, two sigmas
            tau = fix.markov_time_s
            speed += 2.0 * fix.markov_sigma_m * math.sqrt(2.0 * (1.0 - math.exp(-hold / tau))) / hold
        if estimated and fix.noise_m > 0:  # the filtered white noise's change over the hold, two sigmas
            sigma_e = hover_error_sigma_m(disturbances, sample_time_s, gravity_mps2)
            speed += 2.0 * math.sqrt(2.0) * sigma_e / hold
        sigma_u = turbulence_parameters(disturbances.wind, float(goal_xyz[2]))["sigma_u_mps"]
        if sigma_u > 0:  # the turbulence's push within the hold (TURBULENCE_HOLD_ALLOWANCE_S)
            radius += TURBULENCE_HOLD_ALLOWANCE_S * sigma_u
            speed += TURBULENCE_HOLD_ALLOWANCE_S * sigma_u / hold
        source = "derived"
    else:
        radius, speed, hold = PAPER_ARRIVAL
        source = "paper"
    return Arrival(tuple(goal_xyz), radius_m=float(radius), speed_mps=float(speed), hold_s=float(hold),
                   speed_over_hold=disturbed, estimate_band=band, source=source)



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
            # the covariance of (x, y, z, vx, vy, vz), (n, 6, 6)
            series["covariance_pv"] = disturbed.covariances[:n].copy()
            if disturbed.settings.estimator == "eskf":
                series["attitude_sigma_rad"] = disturbed.attitude_sigmas[:n].copy()
                series["nis"] = disturbed.nis[:n].copy()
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
        source, flight = self.begin()
        dw = self.disturbed
        result = fly(self.plant, self.controller, source, flight, progress=progress,
                     state_source=None if dw is None else dw.state_source)
        return self.record(result, source)

    def begin(self, planner=None) -> tuple[PlannerReference, FlightSettings]:
        """The mission's reference source (its planner, or ``planner``: a stand-in
        with ``settings``, ``mode``, ``events`` and ``step``) and the flight's limits
        and arrival; marks the mission flown. :meth:`fly` uses it, and so do the
        environments (:mod:`quadbug_mj.envs`), which drive
        :func:`~quadbug_mj.mission.flight.flight_periods` themselves."""
        if self.flown:
            raise RuntimeError("this Mission has flown already; call prepare_mission() again for another flight")
        self.flown = True
        ts = self.settings.pfc.sample_time_s
        max_steps = int(self.max_time_s / ts) + 2
        dw = self.disturbed
        source = PlannerReference(self.world, self.planner if planner is None else planner, float(self.goal_xyz[2]),
                                  max_steps, scan=dw.scan if dw is not None and dw.faulty_scan else None)
        estimated = dw is not None and dw.state_source is not None
        arrival = arrival_for(self.goal_xyz, self.settings.disturbances, estimated, self.settings.arrival,
                              sample_time_s=ts, gravity_mps2=self.plant.params.gravity_mps2)
        flight = FlightSettings(max_time_s=self.max_time_s, arrival=arrival,
                                record_prediction=self.settings.record_prediction)
        return source, flight

    def record(self, result: FlightResult, source: PlannerReference) -> FlightResult:
        """Add the mission's records to a flown result (result.json's fields)."""
        dw = self.disturbed
        n = len(result.times_s)
        result.extra.update(disturbance_record(self.settings.disturbances, dw, result))
        err = float(np.linalg.norm(result.final_position - self.goal_xyz))
        result.extra.update({
            "planner": self.settings.planner,
            "planner_params": dict(self.settings.planner_params),
            "map": self.map_spec.name,
            "map_path": str(self.map_spec.path),
            "start": self.start_xyz.tolist(),
            "goal": self.goal_xyz.tolist(),
            "sensor_range_m": self.sensor_range_m,
            "follow_range_m": self.planner_settings.near_range_m,  # below the sensor range: a lookout ring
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
                        "distance_to_goal_m": e.distance_to_goal_m} for e in source.planner.events],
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
    """Load, validate and compile everything a mission needs; fly nothing (module doc).

    ``meshes`` are obstacle meshes added to the map (:mod:`quadbug_mj.maps.meshes`):
    validated first, their true footprints join the map's and the endpoints are
    judged against them; concave ones collide through convex parts. ``edit_spec``
    changes the map's MjSpec (its geoms are judged too).

    Raises:
        MeshError: a mesh cannot be used (before anything else is done).
        MapError: the map cannot be used (unreadable, not static, start or goal
            missing, too low, outside the area, inside / under / over / too near an
            obstacle, one point in the plane, a bad sensor range numeric).
        ValueError: bad settings (timestep, planner, numbers).
    """
    # 1. the arguments and the meshes (reading and checking only)
    if not isinstance(settings, MissionSettings):
        raise TypeError(f"settings must be a MissionSettings, got {settings!r}; "
                        "pass MissionSettings(...) or leave it out for the defaults")
    if edit_spec is not None and not callable(edit_spec):
        raise TypeError(f"edit_spec must be a function of an MjSpec, got {edit_spec!r}")
    if isinstance(meshes, (str, Path, MeshObstacle)):
        raise TypeError("meshes must be a sequence of MeshObstacle, e.g. meshes=[MeshObstacle(path)]")
    for ob in meshes:
        if not isinstance(ob, MeshObstacle):
            raise TypeError(f"meshes must be MeshObstacle, got {type(ob).__name__}")
        validate_mesh(ob.path, scale=ob.scale)
    if not isinstance(map_source, (str, Path, MapSpec)):
        raise TypeError(f"map_source must be a built-in map name, a file path or a MapSpec, "
                        f"got {map_source!r}")
    # 2. the map, with the endpoints flown judged once, in 3-D (quadbug_mj.maps.loading)
    overrides = settings.start_xyz is not None or settings.goal_xyz is not None
    if isinstance(map_source, MapSpec) and not (overrides or meshes or edit_spec is not None):
        map_spec = map_source  # judged when it was loaded
        if map_spec.start_xyz is None or map_spec.goal_xyz is None:
            map_spec = load_map(map_spec.path, endpoints_required=True)  # says what is missing
    else:
        map_spec = load_map(map_source.path if isinstance(map_source, MapSpec) else map_source,
                            start_xyz=settings.start_xyz, goal_xyz=settings.goal_xyz, meshes=meshes,
                            edit_spec=edit_spec, endpoints_required=True)
    start, goal = np.asarray(map_spec.start_xyz, float), np.asarray(map_spec.goal_xyz, float)
    # 3. the sensor range and the planner's settings, at the speed asked
    rng = settings.sensor_range_m if settings.sensor_range_m is not None else map_spec.sensor_range_m
    if rng is None:  # the range belongs to the vehicle: its model's ir_range (the paper's 0.4 m)
        rng = default_sensor_range_m()
    elif settings.sensor_range_m is None:
        try:
            check_sensor_range(float(rng), f"map {map_spec.path}: its numeric sensor_range")
        except ValueError as exc:
            raise MapError(f"{exc}; change the map's numeric or pass --sensor-range") from None
    rng = float(rng)
    if settings.follow_range_m is not None and settings.sensor_range_m is None:
        check_follow_range(settings.follow_range_m, rng)  # against the map's (or the vehicle's) range
    try:
        planner_settings = PlannerSettings(
            sample_time_s=settings.pfc.sample_time_s, horizon_steps=settings.pfc.prediction_horizon,
            sensor_range_m=rng, follow_range_m=settings.follow_range_m, speed_mps=settings.speed_mps,
            follow=settings.follow or map_spec.follow or "left",
            clearance_m=settings.clearance_m, adaptive_standoff=settings.adaptive_standoff)
    except ValueError as exc:
        raise ValueError(f"the planner cannot use these settings (sensor range {rng:g} m, "
                         f"clearance {settings.clearance_m}): {exc}") from None
    speed = planner_settings.effective_speed_mps
    if not MIN_SPEED_MPS <= speed <= MAX_SPEED_MPS:
        raise ValueError(f"the flight speed {speed:g} m/s that the follow range gives is outside the allowed "
                         f"{MIN_SPEED_MPS:g}..{MAX_SPEED_MPS:g} m/s; pass --speed (speed_mps)")
    line_s = float(np.linalg.norm(goal[:2] - start[:2])) / speed
    if settings.max_time_s is None and line_s > MAX_FLIGHT_TIME_S:
        raise ValueError(f"{option_label('speed_mps')} = {speed:g} m/s: the straight line alone takes {line_s:.0f} s, "
                         f"beyond the {MAX_FLIGHT_TIME_S:g} s cap on a flight; fly faster than "
                         f"{line_s * speed / MAX_FLIGHT_TIME_S:.3g} m/s")
    # 4. the world (the meshes' convex parts, cached, only now), plant and controller
    world_edit = edit_spec
    if meshes:
        from quadbug_mj.maps.meshes import mesh_edit_spec

        mesh_edit, user_edit = mesh_edit_spec(meshes), edit_spec

        def world_edit(spec: mujoco.MjSpec) -> None:  # the meshes, then the caller's edit
            mesh_edit(spec)
            if user_edit is not None:
                user_edit(spec)
    world = build_world(map_spec, start_xyz=start, sensor_range_m=rng,
                        physics_timestep_s=settings.physics_timestep_s,
                        control_period_s=settings.pfc.sample_time_s, edit_spec=world_edit,
                        sensor_cones=settings.sensor_cones, follow_range_m=planner_settings.near_range_m)
    plant = Plant(world.model, world.data, control_period_s=settings.pfc.sample_time_s,
                  prefix=world.vehicle_prefix, contact_probe=world.contacts,
                  probe_distance_m=world.clearance_probe_m)
    plant.sensor_gate = lambda: rays_needed(world)  # cast the ring only when it can hit something
    holdable = holdable_tilt_deg(plant.params.mass_kg, plant.params.gravity_mps2, plant.params.thrust_max_n)
    if settings.max_tilt_deg > holdable:
        raise ValueError(
            f"{option_label('max_tilt_deg')} = {settings.max_tilt_deg:g} deg is more than this vehicle can "
            f"hold: holding its altitude there takes {100.0 / math.cos(math.radians(min(settings.max_tilt_deg, 89.0))) * plant.params.mass_kg * plant.params.gravity_mps2 / (4 * plant.params.thrust_max_n):.0f} % "
            f"of its thrust, and a third must stay for attitude (quadbug_mj.control.holdable_tilt_deg); "
            f"choose at most {math.floor(holdable * 10) / 10:g} deg")
    controller = make_controller(settings.controller, QuadrotorModel(plant.params), settings.pfc,
                                 settings.constraint_settings)
    # 5. the speed flown (the governor's cap) and the planner
    decision = None
    if settings.speed_governor:
        # stopping within the follow range: a lookout ring's farther hits reach no memory and
        # no wall row (the planners brake on what they remember), so they buy no braking room
        decision = govern_speed(planner_settings.effective_speed_mps, planner_settings.near_range_m,
                                settings.max_tilt_deg, plant.params.gravity_mps2)
        if decision.capped:
            planner_settings = dataclasses.replace(planner_settings, speed_mps=decision.flown_mps)
        if settings.controller == "constrained":  # its tilt limit: the reference accelerates and brakes within it
            planner_settings = dataclasses.replace(planner_settings, max_accel_mps2=braking_decel_mps2(
                settings.max_tilt_deg, plant.params.gravity_mps2))
    planner = make_planner(settings.planner, start[:2], goal[:2], planner_settings, settings.planner_params)
    max_time = settings.max_time_s or default_time_limit_s(
        map_spec, start, goal, planner_settings.effective_speed_mps, planner_settings.standoff_m)
    # 6. after the controller took the nominal model: the plant's errors, wind and faults
    disturbed = DisturbedWorld.build(settings.disturbances, world, plant, altitude_m=float(goal[2]),
                                     max_steps=int(max_time / settings.pfc.sample_time_s) + 2)
    if disturbed is not None and disturbed.state_source is not None and not disturbed.reads_imu_itself:
        # the position filter reads MuJoCo's IMU from the last step's sensor stage: sensors
        # stay on (the gate skips every sensor, not only the rays); the error-state filter
        # runs the IMU's own stages at the period's end, so the rays' gate stays
        plant.sensor_gate = None
    return Mission(disturbed=disturbed, map_spec=map_spec, settings=settings, world=world, plant=plant,
                   controller=controller, planner=planner, start_xyz=start, goal_xyz=goal,
                   sensor_range_m=rng, planner_settings=planner_settings, max_time_s=max_time,
                   meshes=tuple(meshes), speed=decision)


def fly_mission(map_source: str | Path | MapSpec, settings: MissionSettings = MissionSettings(),
                *, edit_spec: Callable[[mujoco.MjSpec], None] | None = None,
                meshes: Sequence[MeshObstacle] = (),
                progress: Callable[[float], None] | None = None) -> FlightResult:
    """Prepare and fly one mission (see :func:`prepare_mission`)."""
    return prepare_mission(map_source, settings, edit_spec=edit_spec, meshes=meshes).fly(progress=progress)
