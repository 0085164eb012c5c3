"""The closed loop: MuJoCo plant, PFC every Ts, a reference source, and the
record of the flight.

Every control period k:

1. read the 12-state from MuJoCo (:meth:`Plant.state`);
2. ask the reference source for the next p reference rows (a planner reads its
   sensors here, once per period);
3. run the controller on (state, reference) and time it;
4. hold the rotor thrusts for Ts of physics (:meth:`Plant.step_period`), which
   checks MuJoCo's warnings and the vehicle's contacts;
5. check how the flight ends: the source's own verdict (a planner's
   "unreachable"), arrival (settled at the goal), a contact, the time limit.

A flight returns a :class:`FlightResult`: an :class:`Outcome`, a message, the
time series and the summary figures; ``to_dict`` gives plain JSON types.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadbug_mj.sim import _kernels
from quadbug_mj.control.pfc import PredictiveFunctionalController
from quadbug_mj.sim.dynamics import PHI, THETA, X, Y, Z, DX, DY, DZ, PSI
from quadbug_mj.sim.plant import Plant, PlantDiverged
from quadbug_mj.sim.records import RECORD_CHUNK_ROWS, grown_rows

__all__ = ["Outcome", "Arrival", "FlightSettings", "FlightResult", "fly", "MAX_FLIGHT_TIME_S"]


#: Longest flight (simulated seconds), 50 record rows a second.
MAX_FLIGHT_TIME_S = 24 * 3600.0


class Outcome(str, enum.Enum):
    """How a flight ended."""

    REACHED = "reached"          # settled at the goal
    COMPLETED = "completed"      # a timed reference ran to its end (no goal)
    UNREACHABLE = "unreachable"  # the planner proved the goal cannot be reached
    COLLISION = "collision"      # a vehicle geom touched an obstacle
    TIMEOUT = "timeout"          # the time limit passed first
    DIVERGED = "diverged"        # MuJoCo warned / the state blew up


@dataclass(frozen=True)
class Arrival:
    """When a flight counts as arrived: within ``radius_m`` of the goal and
    slower than ``speed_mps``, both held for ``hold_s``. The final position is
    read at the end of that hold.

    The defaults: 1 cm and 1 cm/s, held 1 s (50 control periods): the vehicle
    has stopped within the final-error requirement (<= 0.01 m) and stays there
    while the controller's integral action removes what offset is left.
    """

    goal_xyz: tuple[float, float, float]
    radius_m: float = 0.01
    speed_mps: float = 0.01
    hold_s: float = 1.0

    def __post_init__(self) -> None:
        g = np.asarray(self.goal_xyz, float)
        if g.shape != (3,) or not np.isfinite(g).all():
            raise ValueError(f"goal must be three finite numbers, got {self.goal_xyz!r}")
        if not (self.radius_m > 0 and self.speed_mps > 0 and self.hold_s >= 0):
            raise ValueError(f"Arrival needs radius_m > 0, speed_mps > 0, hold_s >= 0: {self}")


@dataclass(frozen=True)
class FlightSettings:
    """Limits of one flight.

    Attributes:
        max_time_s: simulated time after which a flight that has not ended
            otherwise ends (TIMEOUT if it had a goal, COMPLETED if not).
        arrival: the goal and how arrival is judged; None for timed references.
        stop_on_contact: end the flight at the first touch (a real vehicle
            that hits a wall with a propeller does not fly on).
        record_prediction: keep the controller's predicted horizon every step
            (for videos); costs a little time.
    """

    max_time_s: float = 60.0
    arrival: Arrival | None = None
    stop_on_contact: bool = True
    record_prediction: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_time_s) and 0 < self.max_time_s <= MAX_FLIGHT_TIME_S):
            raise ValueError(f"max_time_s must be a positive number of seconds up to {MAX_FLIGHT_TIME_S:g} "
                             f"(24 h), got {self.max_time_s}")


@dataclass
class FlightResult:
    """Everything one flight produced. Arrays are per control period."""

    outcome: Outcome
    message: str
    sample_time_s: float
    times_s: np.ndarray            # (n,)
    states: np.ndarray             # (n, 12) paper states at t_k
    references: np.ndarray         # (n, 4) reference for t_k (row 0 issued at t_{k-1})
    inputs: np.ndarray             # (n, 4) applied U over [t_k, t_k + Ts)
    thrusts_n: np.ndarray          # (n, 4)
    controller_time_s: np.ndarray  # (n,)
    saturated: np.ndarray          # (n,) bool
    predictions: np.ndarray | None  # (n, p, 4) when recorded
    final_state: np.ndarray        # (12,) where the flight ended (after settling, if it arrived)
    wall_time_s: float
    contacts: int
    min_clearance_m: float | None
    extra: dict[str, Any] = field(default_factory=dict)
    #: CPU time of the flying thread over the same span as ``wall_time_s`` (for
    #: benchmarks on a shared machine; not in the summary)
    cpu_time_s: float = math.nan

    # -- summary figures -----------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        return self.states[:, [X, Y, Z]]

    @property
    def final_position(self) -> np.ndarray:
        return self.final_state[[X, Y, Z]]

    @property
    def sim_time_s(self) -> float:
        return float(len(self.times_s) * self.sample_time_s)

    @property
    def realtime_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    @property
    def tracking_errors_m(self) -> np.ndarray:
        """Distance between the position at t_k and the reference for t_k."""
        return np.linalg.norm(self.positions - self.references[:, :3], axis=1)

    @property
    def max_tracking_error_m(self) -> float:
        e = self.tracking_errors_m
        return float(e.max()) if len(e) else 0.0

    @property
    def tilts_deg(self) -> np.ndarray:
        """Angle between the thrust axis and the vertical, arccos(cos phi cos theta)."""
        c = np.cos(self.states[:, PHI]) * np.cos(self.states[:, THETA])
        return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))

    @property
    def max_tilt_deg(self) -> float:
        t = self.tilts_deg
        return float(t.max()) if len(t) else 0.0

    @property
    def saturation_count(self) -> int:
        return int(self.saturated.sum())

    @property
    def controller_ms(self) -> dict[str, float]:
        t = self.controller_time_s * 1e3
        if not len(t):
            return {"median": 0.0, "p99": 0.0}
        return {"median": float(np.median(t)), "p99": float(np.percentile(t, 99))}

    @property
    def path_length_m(self) -> float:
        """Length of the flown path, sampled every Ts (to the final position)."""
        pts = np.vstack([self.positions, self.final_position])
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())

    def summary(self) -> dict[str, Any]:
        return {
            "outcome": self.outcome.value,
            "message": self.message,
            "final_position": self.final_position.tolist(),
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "realtime_factor": self.realtime_factor,
            "max_tracking_error_m": self.max_tracking_error_m,
            "max_tilt_deg": self.max_tilt_deg,
            "saturation_count": self.saturation_count,
            "controller_ms": self.controller_ms,
            "path_length_m": self.path_length_m,
            "contacts": self.contacts,
            "min_clearance_m": self.min_clearance_m,
        }

    def series_arrays(self) -> dict[str, np.ndarray]:
        """The per-period records under their result names (``series`` of
        :meth:`to_dict`, and of ``series.npz``: :mod:`quadbug_mj.outputs.files`)."""
        return {"time_s": self.times_s, "state": self.states, "reference": self.references,
                "inputs": self.inputs, "thrusts_n": self.thrusts_n,
                "controller_time_s": self.controller_time_s, "saturated": self.saturated}

    def to_dict(self, series: bool = True) -> dict[str, Any]:
        """JSON-ready: the summary, the extra fields (a mission adds its
        planner, map, goal, events, ...), and the time series as lists (all in
        JSON: the Python API's form; ``quadbug fly`` writes the series to
        ``series.npz`` instead, :func:`quadbug_mj.outputs.files.write_series`)."""
        d = self.summary() | _jsonable(self.extra)
        if series:
            d["series"] = {k: v.tolist() for k, v in self.series_arrays().items()}
        return d


def _jsonable(v):
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, enum.Enum):
        return v.value
    return v


def _grown(records, rows: int):
    """Each record (or None) copied into a new buffer of ``rows`` rows."""
    return [None if a is None else grown_rows(a, rows) for a in records]


def fly(plant: Plant, controller: PredictiveFunctionalController, source,
        settings: FlightSettings = FlightSettings(), *, progress=None, state_source=None) -> FlightResult:
    """Fly one closed loop from the plant's current state.

    Args:
        plant: the MuJoCo plant, already at its initial state.
        controller: the PFC; it is reset to the current state and hover input.
        source: a reference source (``reference(time_s, state) -> (p, 4)``);
            a source may also have ``verdict() -> (Outcome, message) | None``
            (a planner that proved the goal unreachable) and
            ``obstacle_points_xy() -> (k, 2)``, the range hits it sensed this
            period, which go to a controller with ``observe_obstacles`` (the
            constrained controller's wall rows) before its step.
        settings: limits; ``settings.arrival`` turns on arrival at a goal.
        progress: optional callable(sim_time_s) called every simulated second.
        state_source: what the controller, the source and arrival see; None: MuJoCo's
            exact state (the paper's). Else an object with ``begin(plant) -> x0`` and
            ``state(plant, psi_prev) -> x``, called once before and once every period
            (a state estimator, :mod:`quadbug_mj.disturbances`). The records and the
            result are always MuJoCo's true state.
    """
    ts = controller.settings.sample_time_s
    if abs(ts - plant.control_period_s) > 1e-12:
        raise ValueError(f"controller period {ts} s differs from the plant's {plant.control_period_s} s")
    n_max = int(math.floor(settings.max_time_s / ts + 1e-9))
    p = controller.settings.prediction_horizon
    # the records grow by doubling (RECORD_CHUNK_ROWS first, at most n_max): the loop
    # writes row k; a full buffer is copied into one twice its size, log2(n / chunk) times
    rows = min(n_max, RECORD_CHUNK_ROWS)
    times = np.empty(rows)
    states = np.empty((rows, 12))
    refs = np.empty((rows, 4))
    inputs = np.empty((rows, 4))
    thrusts = np.empty((rows, 4))
    ctrl_t = np.empty(rows)
    sat = np.zeros(rows, bool)
    preds = np.empty((rows, p, 4)) if settings.record_prediction else None
    verdict = getattr(source, "verdict", None)
    # a controller that keeps off what the sensors see gets the source's range hits
    observe = getattr(controller, "observe_obstacles", None)
    sensed = getattr(source, "obstacle_points_xy", None)
    if observe is None or sensed is None:
        observe = None
    arrival = settings.arrival
    goal = np.asarray(arrival.goal_xyz, float) if arrival else None
    hold_steps = int(math.ceil(arrival.hold_s / ts - 1e-9)) if arrival else 0
    settled = 0
    want_pred = settings.record_prediction

    plant.begin_flight()
    x = x_true = plant.state()
    u0 = controller.model.inputs_from_thrusts(plant.data.ctrl[plant.actuator_ids])
    # Compile (or load from numba's cache) every kernel before the clock starts,
    # so the real-time factor is the flight's own: one controller step on the
    # hover reference, then a fresh reset; the source reads its sensors once.
    controller.reset(x, u0)
    plant_warm_up = getattr(plant, "warm_up", None)  # (a plant stand-in may have none)
    if plant_warm_up is not None:
        plant_warm_up()
    if observe is not None:
        observe(np.zeros((0, 2)))  # pragma: no mutate (the warm-up's call only picks the compiled signature)
    controller.step(x, np.tile(np.append(x[[X, Y, Z]], x[PSI]), (p, 1)))
    warm_up = getattr(source, "warm_up", None)
    if warm_up is not None:
        warm_up()
    # the contact kernel: mjData.contact's fields are strided views (numba layout
    # 'A'), or contiguous ones ('C') when there is a single contact: both
    table = np.zeros(1, np.int8)
    _kernels.contacts_kernel(np.zeros((2, 4), np.int32)[:, :2], np.zeros(4)[::2], 0, table)
    _kernels.contacts_kernel(np.zeros((1, 2), np.int32), np.zeros(1), 0, table)
    if state_source is not None:
        x = state_source.begin(plant)
    controller.reset(x, u0)
    ref_prev = np.append(x[[X, Y, Z]], x[PSI])
    outcome, message = None, ""
    t0 = time.perf_counter()
    cpu0 = time.thread_time()
    k = 0
    while k < n_max:
        if k == rows:
            rows = min(2 * rows, n_max)
            times, states, refs, inputs, thrusts, ctrl_t, sat, preds = _grown(
                (times, states, refs, inputs, thrusts, ctrl_t, sat, preds), rows)
        t = k * ts
        x_true = plant.state(psi_prev=x_true[PSI])
        x = x_true if state_source is None else state_source.state(plant, x[PSI])
        times[k] = t
        states[k] = x_true
        refs[k] = ref_prev
        if arrival is not None:
            dist = math.sqrt((x[X] - goal[0]) ** 2 + (x[Y] - goal[1]) ** 2 + (x[Z] - goal[2]) ** 2)
            speed = math.sqrt(x[DX] ** 2 + x[DY] ** 2 + x[DZ] ** 2)
            settled = settled + 1 if (dist <= arrival.radius_m and speed <= arrival.speed_mps) else 0
            if settled > hold_steps:
                outcome = Outcome.REACHED
                message = f"settled within {arrival.radius_m} m of the goal for {arrival.hold_s} s"
                break
        try:
            ref = source.reference(t, x)
        except ValueError as exc:
            raise ValueError(f"reference source failed at t = {t:.2f} s: {exc}") from exc
        if verdict is not None:
            v = verdict()
            if v is not None:
                outcome, message = v
                break
        c0 = time.perf_counter()
        try:
            if observe is not None:
                observe(sensed())
            cs = controller.step(x, ref, want_prediction=want_pred)
        except FloatingPointError as exc:  # the linearised problem broke down
            outcome, message = Outcome.DIVERGED, f"controller failed at t = {t:.2f} s: {exc}"
            break
        ctrl_t[k] = time.perf_counter() - c0
        inputs[k] = cs.inputs
        thrusts[k] = cs.thrusts_n
        sat[k] = cs.saturated
        if preds is not None:
            preds[k] = cs.predicted_outputs
        ref_prev = ref[0].copy()  # a source may reuse its array
        k += 1
        try:
            plant.step_period(cs.thrusts_n)
        except PlantDiverged as exc:
            outcome, message = Outcome.DIVERGED, str(exc)
            break
        if plant.touched and settings.stop_on_contact:
            outcome = Outcome.COLLISION
            message = f"the vehicle touched an obstacle at t = {plant.data.time:.3f} s"
            break
        if progress is not None and k % max(1, int(round(1.0 / ts))) == 0:
            progress(k * ts)
    wall = time.perf_counter() - t0
    cpu = time.thread_time() - cpu0
    if outcome is None:
        if arrival is not None:
            outcome = Outcome.TIMEOUT
            message = f"not settled at the goal after {settings.max_time_s} s"
        else:
            outcome = Outcome.COMPLETED
            message = f"flew the reference for {settings.max_time_s} s"
    # rows 0..k-1 are complete control periods (state, reference, input)
    from quadbug_mj.control import controller_record  # (constrained imports control, as this module does)

    return FlightResult(
        outcome=outcome, message=message, sample_time_s=ts,
        times_s=times[:k].copy(), states=states[:k].copy(), references=refs[:k].copy(),
        inputs=inputs[:k].copy(), thrusts_n=thrusts[:k].copy(), controller_time_s=ctrl_t[:k].copy(),
        saturated=sat[:k].copy(), predictions=None if preds is None else preds[:k].copy(),
        final_state=plant.state(psi_prev=x_true[PSI]), wall_time_s=wall,
        contacts=plant.contact_count, min_clearance_m=plant.min_clearance_m,
        extra=controller_record(controller), cpu_time_s=cpu)
