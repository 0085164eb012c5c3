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
   "unreachable"), arrival (settled at the goal, judged on MuJoCo's true state), a
   contact, the time limit; with an estimated state, an estimate that settled at the
   goal while the vehicle did not (MISSED).

A flight returns a :class:`FlightResult`: an :class:`Outcome`, a message, the
time series and the summary figures; ``to_dict`` gives plain JSON types.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from quadbug_mj.errors import PlannerError
from quadbug_mj.sim import _kernels
from quadbug_mj.control.pfc import PredictiveFunctionalController
from quadbug_mj.sim.dynamics import PHI, THETA, X, Y, Z, DX, DY, DZ, PSI
from quadbug_mj.sim.plant import Plant, PlantDiverged
from quadbug_mj.sim.records import RECORD_CHUNK_ROWS, grown_rows

__all__ = ["Outcome", "Arrival", "FlightSettings", "FlightResult", "fly", "flight_periods", "Period",
           "MAX_FLIGHT_TIME_S"]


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
    MISSED = "missed"            # the estimate settled at the goal, the vehicle did not


#: How long [s] after its estimate arrived (held the estimate's band for the hold) the
#: true vehicle has to arrive before the flight ends MISSED: the estimate's own error
#: changes slowly, so a vehicle that has not arrived in this time will not.
MISSED_AFTER_S = 5.0


@dataclass(frozen=True)
class Arrival:
    """When a flight counts as arrived, judged on MuJoCo's true state: within
    ``radius_m`` of the goal and slower than ``speed_mps``, both held for ``hold_s``.
    The final position is read at the end of that hold.

    The defaults are the paper's calm world: 1 cm and 1 cm/s, held 1 s (50 control
    periods): the vehicle has stopped within the final-error requirement (<= 0.01 m)
    and stays there while the controller's integral action removes what offset is left.

    Attributes:
        speed_over_hold: judge the speed as the mean velocity over the hold (net
            displacement / ``hold_s``) instead of at every period: in turbulence the
            vehicle holds its place to millimetres while its instantaneous speed
            jitters by centimetres a second (a disturbed world's arrival).
        estimate_band: (radius_m, speed_mps) the state estimate must hold for the
            controller to believe it has arrived; when it has for ``hold_s`` +
            :data:`MISSED_AFTER_S` while the truth has not, the flight ends MISSED.
            None: the state is exact.
        source: where the tolerance came from: "paper" (the defaults), "derived"
            (from the disturbances, :func:`quadbug_mj.mission.assembly.arrival_for`)
            or "user" (``--arrival``).
    """

    goal_xyz: tuple[float, float, float]
    radius_m: float = 0.01
    speed_mps: float = 0.01
    hold_s: float = 1.0
    speed_over_hold: bool = False
    estimate_band: tuple[float, float] | None = None
    source: str = "paper"

    def __post_init__(self) -> None:
        g = np.asarray(self.goal_xyz, float)
        if g.shape != (3,) or not np.isfinite(g).all():
            raise ValueError(f"goal must be three finite numbers, got {self.goal_xyz!r}")
        numbers = (self.radius_m, self.speed_mps, self.hold_s)
        if not (all(isinstance(v, (int, float)) and math.isfinite(v) for v in numbers)
                and self.radius_m > 0 and self.speed_mps > 0 and self.hold_s >= 0):
            raise ValueError(f"Arrival needs finite radius_m > 0, speed_mps > 0, hold_s >= 0: {self}")
        if self.estimate_band is not None and not (len(self.estimate_band) == 2
                                                   and all(v > 0 for v in self.estimate_band)):
            raise ValueError(f"Arrival.estimate_band must be (radius_m > 0, speed_mps > 0): {self}")

    def to_dict(self) -> dict[str, Any]:
        return {"radius_m": self.radius_m, "speed_mps": self.speed_mps, "hold_s": self.hold_s,
                "speed_judged": "mean over the hold" if self.speed_over_hold else "every period",
                "judged_on": "truth", "source": self.source,
                "estimate_band": None if self.estimate_band is None else list(self.estimate_band)}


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
                             f"(24 h), got {self.max_time_s:g}")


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
        # (a product of two cosines is never below -1: the clip's lower end is round-off's)
        return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))  # pragma: no mutate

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
    verdict = getattr(source, "verdict", None)
    periods = flight_periods(plant, controller, settings, progress=progress, state_source=state_source,
                             sensed=getattr(source, "obstacle_points_xy", None),
                             warm_up=getattr(source, "warm_up", None))
    try:
        t, x = next(periods)
        while True:
            try:
                ref = source.reference(t, x)
            except PlannerError:  # a plug-in's failure names the plug-in and the period already
                raise
            except ValueError as exc:
                raise ValueError(f"reference source failed at t = {t:.2f} s: {exc}") from exc
            t, x = periods.send(Period(ref, None if verdict is None else verdict()))
    except StopIteration as stop:
        return stop.value


class Period(NamedTuple):
    """What the caller of :func:`flight_periods` answers each period with.

    Attributes:
        reference: (p, 4) reference rows (x, y, z, psi) for the controller; ignored
            when ``thrusts_n`` is given.
        verdict: (Outcome, message) to end the flight before this period's control
            (a planner's "unreachable"), or None.
        thrusts_n: (4,) rotor thrusts [N] to hold for the period instead of the
            controller's (raw rotor commands), or None.
    """

    reference: np.ndarray | None
    verdict: tuple[Outcome, str] | None = None
    thrusts_n: np.ndarray | None = None


def flight_periods(plant: Plant, controller: PredictiveFunctionalController,
                   settings: FlightSettings = FlightSettings(), *, progress=None, state_source=None,  # pragma: no mutate (/ for *: keywords work alike)
                   sensed=None, warm_up=None):
    """The closed loop as a generator, one control period a turn: it yields
    ``(time_s, x)`` (the state the controller and the source see) at the start of
    every period, is sent a :class:`Period` in answer, and returns the
    :class:`FlightResult` when the flight ends (``StopIteration.value``).

    :func:`fly` drives it with a reference source; the environments of
    :mod:`quadbug_mj.envs` drive it with a policy's actions: one loop, one truth.
    ``sensed`` (a callable giving the (k, 2) range hits of this period) feeds a
    controller with ``observe_obstacles``; ``warm_up`` is called once before the
    clock starts (the source's compiled kernels).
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
    # a controller that keeps off what the sensors see gets the source's range hits
    observe = getattr(controller, "observe_obstacles", None)
    if observe is None or sensed is None:
        observe = None
    arrival = settings.arrival
    goal = np.asarray(arrival.goal_xyz, float) if arrival else None
    hold_steps = int(math.ceil(arrival.hold_s / ts - 1e-9)) if arrival else 0
    settled = 0
    est_band = arrival.estimate_band if arrival is not None and state_source is not None else None
    est_settled, est_arrived_k, missed_steps = 0, -1, int(math.ceil(MISSED_AFTER_S / ts - 1e-9))
    first_entered_s = None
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
    if warm_up is not None:
        warm_up()
    # the contact kernel: mjData.contact's fields are strided views (numba layout
    # 'A'), or contiguous ones ('C') when there is a single contact: both
    table = np.zeros(1, np.int8)
    # (the warm-up's arrays only pick the compiled signatures: their sizes do not matter)
    _kernels.contacts_kernel(np.zeros((2, 4), np.int32)[:, :2], np.zeros(4)[::2], 0, table)  # pragma: no mutate
    _kernels.contacts_kernel(np.zeros((1, 2), np.int32), np.zeros(1), 0, table)  # pragma: no mutate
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
        if arrival is not None:  # on MuJoCo's true state, whatever the controller believes
            dist = math.sqrt((x_true[X] - goal[0]) ** 2 + (x_true[Y] - goal[1]) ** 2 + (x_true[Z] - goal[2]) ** 2)
            inside = dist <= arrival.radius_m
            if inside and first_entered_s is None:
                first_entered_s = t
            if arrival.speed_over_hold:
                slow = True  # judged once the hold is complete, on its mean velocity
            else:
                slow = math.sqrt(x_true[DX] ** 2 + x_true[DY] ** 2 + x_true[DZ] ** 2) <= arrival.speed_mps
            settled = settled + 1 if (inside and slow) else 0
            if settled > hold_steps and (not arrival.speed_over_hold or _hold_mean_speed(
                    states, k, hold_steps, ts) <= arrival.speed_mps):
                outcome = Outcome.REACHED
                message = (f"settled within {round(arrival.radius_m, 6)} m of the goal at under "
                           f"{round(arrival.speed_mps, 6)} m/s "
                           f"({'mean over the hold' if arrival.speed_over_hold else 'every period'}) "
                           f"for {round(arrival.hold_s, 6)} s")
                break
            if est_band is not None:
                est_dist = math.sqrt((x[X] - goal[0]) ** 2 + (x[Y] - goal[1]) ** 2 + (x[Z] - goal[2]) ** 2)
                est_speed = math.sqrt(x[DX] ** 2 + x[DY] ** 2 + x[DZ] ** 2)
                est_settled = est_settled + 1 if (est_dist <= est_band[0] and est_speed <= est_band[1]) else 0
                if est_settled > hold_steps and est_arrived_k < 0:
                    est_arrived_k = k  # the controller believes it has arrived
                if est_arrived_k >= 0 and k - est_arrived_k >= missed_steps:
                    outcome = Outcome.MISSED
                    message = (f"the estimate settled at the goal (within {est_band[0]:g} m at under "
                               f"{est_band[1]:g} m/s for {arrival.hold_s:g} s, at t = {est_arrived_k * ts:.2f} s) "
                               f"and {MISSED_AFTER_S:g} s later the vehicle was still {dist:.3f} m from it: "
                               "the estimate is off, not the vehicle at the goal")
                    break
        answer = yield t, x
        if answer.verdict is not None:
            outcome, message = answer.verdict
            break
        if answer.thrusts_n is None:
            ref = answer.reference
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
            thrusts[k] = u_n = cs.thrusts_n
            sat[k] = cs.saturated
            if preds is not None:
                preds[k] = cs.predicted_outputs
            ref_prev = ref[0].copy()  # a source may reuse its array
        else:  # raw rotor commands: no controller; the record keeps the last reference
            u_n = answer.thrusts_n
            ctrl_t[k] = 0.0
            inputs[k] = controller.model.inputs_from_thrusts(u_n)
            thrusts[k] = u_n
            sat[k] = False
            if preds is not None:
                preds[k] = np.nan
        k += 1
        try:
            plant.step_period(u_n)
        except PlantDiverged as exc:
            outcome, message = Outcome.DIVERGED, str(exc)
            break
        if plant.touched and settings.stop_on_contact:
            outcome = Outcome.COLLISION
            message = f"the vehicle touched an obstacle at t = {plant.data.time:.3f} s"
            break
        # (at least one period a report; max(2, ...) is the same below a 0.67 s period)
        if progress is not None and k % max(1, int(round(1.0 / ts))) == 0:  # pragma: no mutate
            progress(k * ts)
    wall = time.perf_counter() - t0
    cpu = time.thread_time() - cpu0
    if outcome is None:
        if arrival is not None:
            outcome = Outcome.TIMEOUT
            message = f"not settled at the goal after {settings.max_time_s:.1f} s"
        else:
            outcome = Outcome.COMPLETED
            message = f"flew the reference for {round(settings.max_time_s, 6)} s"
    # rows 0..k-1 are complete control periods (state, reference, input)
    from quadbug_mj.control import controller_record  # (constrained imports control, as this module does)

    return FlightResult(
        outcome=outcome, message=message, sample_time_s=ts,
        times_s=times[:k].copy(), states=states[:k].copy(), references=refs[:k].copy(),
        inputs=inputs[:k].copy(), thrusts_n=thrusts[:k].copy(), controller_time_s=ctrl_t[:k].copy(),
        saturated=sat[:k].copy(), predictions=None if preds is None else preds[:k].copy(),
        final_state=plant.state(psi_prev=x_true[PSI]), wall_time_s=wall,
        contacts=plant.contact_count, min_clearance_m=plant.min_clearance_m,
        extra={**controller_record(controller), **_arrival_record(arrival, states, k, hold_steps, ts,
                                                                   first_entered_s, outcome)},
        cpu_time_s=cpu)


def _hold_mean_speed(states: np.ndarray, k: int, hold_steps: int, ts: float) -> float:
    """The mean speed over the hold that ends at row k: net displacement / its time."""
    d = states[k, [X, Y, Z]] - states[k - hold_steps, [X, Y, Z]]
    return float(math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)) / (hold_steps * ts)


def _arrival_record(arrival: Arrival | None, states: np.ndarray, k: int, hold_steps: int, ts: float,
                    first_entered_s: float | None, outcome: Outcome) -> dict[str, Any]:
    """What result.json says about arrival: the tolerance that judged it, when the
    true vehicle first came within its radius of the goal, and over the last hold
    (the hold that counted, when it reached) its largest true error and speed."""
    if arrival is None:
        return {}
    # the hold that counted ends at row k (REACHED breaks after writing it); otherwise
    # the last hold's worth of the rows flown
    end = k + 1 if outcome is Outcome.REACHED else k
    rows = states[max(0, end - hold_steps - 1):end]
    if len(rows):
        err = np.linalg.norm(rows[:, [X, Y, Z]] - np.asarray(arrival.goal_xyz, float), axis=1)
        speed = np.linalg.norm(rows[:, [DX, DY, DZ]], axis=1)
        hold = {"error_max_m": float(err.max()), "speed_max_mps": float(speed.max()),
                "mean_speed_mps": float(np.linalg.norm(rows[-1, [X, Y, Z]] - rows[0, [X, Y, Z]]))
                / max(ts * (len(rows) - 1), ts)}
    else:
        hold = {"error_max_m": None, "speed_max_mps": None, "mean_speed_mps": None}
    return {"arrival": arrival.to_dict(), "goal_first_entered_s": first_entered_s, "arrival_hold": hold}
