"""The constrained Delta-u predictive controller: the paper's PFC with rotor
thrust, increment, tilt and sensed-wall constraints, solved as a QP every step.

Same model, prediction and cost as :class:`quadbug_mj.control.pfc.PredictiveFunctionalController`
(re-linearised at every step, eq. 12-26); the QP and its constraints are in
:mod:`quadbug_mj.control.constrained.qp`. ``step(state, reference)`` maps the measured
12-state and the next p reference rows to rotor thrusts, like the PFC;
``observe_obstacles(points_xy)`` gives it the range hits of the current scan
(the flight loop calls it when the reference source senses). Units: SI, angles
in radians inside, degrees in the settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadbug_mj.control import _kernels
from quadbug_mj.control.pfc import (ZOH_ORDER, ControlStep, PfcSettings, PredictiveFunctionalController,
    check_step_arguments)
from quadbug_mj.sim.dynamics import (DPHI, DTHETA, DX, DY, DZ, N_INPUTS, PHI, PSI, THETA, X, Y, Z,
    QuadrotorModel)
from quadbug_mj.control.constrained._qp_kernels import assemble_qp, finish_step
from quadbug_mj.control.constrained.qp import DaqpSolver, tilt_directions

__all__ = ["ConstraintSettings", "ConstrainedController", "MAX_TILT_LIMIT_DEG"]

#: Largest tilt limit accepted [deg]: the tilt rows are linear in (phi, theta)
#: about level flight (the model's small-angle rate states, dynamics.py).
MAX_TILT_LIMIT_DEG = 60.0
#: Most range hits one step takes (32 beams).
MAX_HITS = 64
#: A step whose tilt or wall slack exceeds this used its slack (the report's slack_steps).
_SLACK_USED = 1e-6


@dataclass(frozen=True)
class ConstraintSettings:
    """Constraints of the QP (see :mod:`quadbug_mj.control.constrained.qp`).

    Attributes:
        max_tilt_deg: the tilt limit a [deg], 0 < a <= 60 (default 30: a common
            autopilot limit for a delivery multirotor, which leaves g tan 30 =
            5.7 m/s^2 of horizontal acceleration).
        tilt_every_steps: impose the tilt rows on predicted steps s, 2s, ..., p
            (default 2: every 40 ms; the attitude moves little in 20 ms).
        max_increment_fraction: |dU_j| per step at most this fraction of each
            input's full range (U1: 4 T_max, U2 and U3: 2 T_max, U4: 4 T_max d/kf);
            default 0.25, so the full range takes four periods (80 ms, about a
            rotor's spin-up time).
        min_thrust_fraction: rotor thrusts are kept in [f T_max, T_max] (default
            f = 0.05, inside the actuators' [0, T_max]): an idle speed, as
            multirotor ESCs keep, and it keeps the linearisation away from the
            infinite slope of the rotor speed W = sqrt(T/kf) at T = 0, where the
            gyroscopic term's Jacobian dominated B (seen at 1.4 m/s in a concave
            corner of scenario 3: a tilt slack of 90 deg planned).
        max_yaw_torque_fraction: |U4| at most this fraction of the largest yaw
            torque 2 T_max d/kf (default 0.25): the yaw, which matters least for
            staying upright, never takes the thrust margin roll and pitch need
            (without it, at 1.4 m/s before a wall, the QP spent the rotors on
            yaw and lost the roll).
        terminal_tilt_time_s: tau of the terminal tilt rows, which bound
            (phi, theta) + tau (dphi, dtheta) at the last predicted step like the
            tilt: without them the horizon may end on a tilt rate that the next
            steps cannot arrest within the limit (seen at 1.4 m/s before a wall:
            the vehicle rolled over). Default 0.2 s.
        walls: turn the range-hit half-planes on (True) or off.
        wall_standoff_m: d, distance kept from every hit by the predicted
            centre positions; default 0.45 m = the vehicle's circle 0.38 m +
            0.07 m, below the planner's 0.58 m standoff so that it binds only
            where the reference cuts in by more than about 0.1 m.
        wall_every_steps, hits_per_step: the wall rows: the ``hits_per_step``
            hits nearest to each ``wall_every_steps``-th predicted position.
        wall_reach_m: hits farther than this from a predicted position are
            ignored for it (it cannot reach them within the horizon's error).
        tilt_slack_weights, wall_slack_weights: (quadratic, linear) weights of
            the slacks, per rad^2 / rad and m^2 / m; the linear weight is the
            exact penalty: no slack while the hard problem is feasible, tested
            on random problems, where a wall weight of 1e2 or 1e3 was not
            exact). Tilt outranks walls (1 deg of tilt costs about 5e3, 1 cm of
            wall margin 1e2): when both cannot hold (a wall seen too late), the
            vehicle gives up some of the 7 cm wall margin rather than tilt past
            its limit (with equal weights (1e5, 1e3), a 1.4 m/s flight of
            scenario 3 planned 87 deg of tilt slack before a wall).
        primal_tol, iter_limit: DAQP's feasibility tolerance and iteration cap.
    """

    max_tilt_deg: float = 30.0
    tilt_every_steps: int = 2
    max_increment_fraction: float = 0.25
    min_thrust_fraction: float = 0.05
    terminal_tilt_time_s: float = 0.2
    max_yaw_torque_fraction: float = 0.25
    walls: bool = True
    wall_standoff_m: float = 0.45
    wall_every_steps: int = 2
    hits_per_step: int = 2
    wall_reach_m: float = 1.5
    tilt_slack_weights: tuple[float, float] = (1e7, 1e5)
    wall_slack_weights: tuple[float, float] = (1e4, 1e4)
    primal_tol: float = 1e-6
    iter_limit: int = 1000

    def __post_init__(self) -> None:
        a = self.max_tilt_deg
        if not (isinstance(a, (int, float)) and math.isfinite(a) and 0 < a <= MAX_TILT_LIMIT_DEG):
            raise ValueError(f"max tilt must be a number of degrees in (0, {MAX_TILT_LIMIT_DEG:g}], got {a!r}; "
                             "e.g. --max-tilt 20")
        for name in ("tilt_every_steps", "wall_every_steps", "hits_per_step", "iter_limit"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"ConstraintSettings: {name} must be an integer >= 1, got {v!r}")
        if not (math.isfinite(self.max_increment_fraction) and 0 < self.max_increment_fraction <= 1):
            raise ValueError("ConstraintSettings: max_increment_fraction must lie in (0, 1], got "
                             f"{self.max_increment_fraction!r}")
        if not (math.isfinite(self.min_thrust_fraction) and 0 <= self.min_thrust_fraction < 0.25):
            raise ValueError("ConstraintSettings: min_thrust_fraction must lie in [0, 0.25) (hover needs "
                             f"a quarter of the range), got {self.min_thrust_fraction!r}")
        if not (math.isfinite(self.max_yaw_torque_fraction) and 0 < self.max_yaw_torque_fraction <= 1):
            raise ValueError("ConstraintSettings: max_yaw_torque_fraction must lie in (0, 1], got "
                             f"{self.max_yaw_torque_fraction!r}")
        if not (math.isfinite(self.terminal_tilt_time_s) and self.terminal_tilt_time_s >= 0):
            raise ValueError("ConstraintSettings: terminal_tilt_time_s must be >= 0, got "
                             f"{self.terminal_tilt_time_s!r}")
        for name in ("wall_standoff_m", "wall_reach_m", "primal_tol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"ConstraintSettings: {name} must be > 0, got {v!r}")
        for name in ("tilt_slack_weights", "wall_slack_weights"):
            w = getattr(self, name)
            if len(w) != 2 or not all(math.isfinite(v) and v > 0 for v in w):
                raise ValueError(f"ConstraintSettings: {name} must be two weights > 0, got {w!r}")

    @property
    def tilt_bound_rad(self) -> float:
        """Apothem of the tilt octagon inscribed in the disc of radius a."""
        return math.radians(self.max_tilt_deg) * math.cos(math.pi / 8)


@dataclass
class ConstraintReport:
    """Counts over a flight (reset with the controller)."""

    steps: int = 0
    active_steps: int = 0          # the unconstrained move violated a row: the QP was solved
    qp_iterations: int = 0
    qp_iterations_max: int = 0
    qp_failures: int = 0           # solver failed; the clipped unconstrained move was applied
    slack_steps: int = 0           # a soft row had to be relaxed (slack > 1e-6)
    tilt_slack_max_rad: float = 0.0
    wall_slack_max_m: float = 0.0
    wall_rows_max: int = 0
    failure_messages: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "steps": self.steps,
            "constraint_active_steps": self.active_steps,
            "qp_iterations_total": self.qp_iterations,
            "qp_iterations_max": self.qp_iterations_max,
            "qp_failures": self.qp_failures,
            "slack_steps": self.slack_steps,
            "tilt_slack_max_deg": math.degrees(self.tilt_slack_max_rad),
            "wall_slack_max_m": self.wall_slack_max_m,
            "wall_rows_max": self.wall_rows_max,
            "qp_failure_messages": list(self.failure_messages),  # step() keeps at most 5
        }


def _every(k: int, p: int) -> np.ndarray:
    """The predicted steps k, 2k, ... before p, and p itself (the horizon's end is
    always constrained)."""
    return np.append(np.arange(k, p, k, dtype=np.int64), p)


class ConstrainedController(PredictiveFunctionalController):
    """Constrained re-linearised Delta-u predictive controller (module docstring).

    Args:
        model: the analytic model.
        settings: the PFC's settings (horizons, weights, reference trajectory):
            the cost is the PFC's.
        constraints: the constraints.
    """

    name = "constrained"

    def __init__(self, model: QuadrotorModel, settings: PfcSettings = PfcSettings(),
                 constraints: ConstraintSettings = ConstraintSettings()) -> None:
        super().__init__(model, settings)
        self.constraints = constraints
        # the tilt outputs are needed for the tilt rows, weighted or not
        outs = [X, Y, Z, PSI, PHI, THETA]
        w = list(settings.output_weights) + [settings.tilt_weight] * 2
        if settings.velocity_weight:  # weights are >= 0 (PfcSettings): a zero one drops its outputs
            outs += [DX, DY, DZ]
            w += [settings.velocity_weight] * 3
        self._rate_pos = len(outs)   # tilt rates: unweighted outputs for the terminal rows
        outs += [DPHI, DTHETA]
        w += [0.0, 0.0]
        self.output_indices = np.array(outs, dtype=np.int64)
        self._q = np.asarray(w, float)
        self._no = len(outs)
        p, m = self._p, self._m
        tmax = self._thrust_max
        yaw_range = 4.0 * tmax * model.params.drag_nms2 / model.params.kf_ns2
        frac = constraints.max_increment_fraction
        self._du_max = frac * np.array([4.0 * tmax, 2.0 * tmax, 2.0 * tmax, yaw_range])
        self._tilt_steps = _every(constraints.tilt_every_steps, p)
        self._tilt_dirs = tilt_directions(8)
        if constraints.walls:
            self._wall_steps = _every(constraints.wall_every_steps, p)
        else:
            self._wall_steps = np.zeros(0, np.int64)
        nd = m * N_INPUTS
        self.n_variables = nd + 2
        self._yaw_max = constraints.max_yaw_torque_fraction * yaw_range / 2.0
        self.n_rows = (m * N_INPUTS + m + (len(self._tilt_steps) + 1) * len(self._tilt_dirs)
                       + len(self._wall_steps) * constraints.hits_per_step)
        self._hess = np.zeros((self.n_variables, self.n_variables))
        self._f = np.zeros(self.n_variables)
        self._a = np.zeros((self.n_rows, self.n_variables))
        self._bl = np.zeros(self.n_variables + self.n_rows)
        self._bu = np.zeros(self.n_variables + self.n_rows)
        self._du_unc = np.zeros(nd)
        self._g = np.zeros((p, self._no, N_INPUTS))
        self._free = np.zeros((p, self._no))
        self._pred_xy = np.zeros((p, 2))
        self._nominal = np.zeros((p, 2))
        self._hits = np.zeros((MAX_HITS, 2))  # pragma: no mutate (the kernels read columns 0 and 1 only)
        self._n_hits = 0
        self._slack_quad = np.array([constraints.tilt_slack_weights[0], constraints.wall_slack_weights[0]])
        self._slack_lin = np.array([constraints.tilt_slack_weights[1], constraints.wall_slack_weights[1]])
        self.solver = DaqpSolver(primal_tol=constraints.primal_tol, iter_limit=constraints.iter_limit)
        self.report = ConstraintReport()
        self.last_active = False
        self.reset()

    def reset(self, state: np.ndarray | None = None, inputs: np.ndarray | None = None) -> None:
        super().reset(state, inputs)
        if hasattr(self, "solver"):
            self.solver.reset()
            self.report = ConstraintReport()
            self._n_hits = 0
            self._has_nominal = False

    def observe_obstacles(self, points_xy: np.ndarray) -> None:
        """The range hits [m, world xy] the next step keeps its standoff from."""
        pts = np.asarray(points_xy, float)  # an (n, 2) float array as it is, no copy
        if pts.size and (pts.ndim != 2 or pts.shape[1] != 2):
            raise ValueError(f"obstacle points must be an (n, 2) array of world x, y [m], got shape {pts.shape}")
        pts = pts.reshape(-1, 2)
        n, finite = _kernels.copy_finite_points(pts, self._hits)  # the first MAX_HITS
        if not finite:
            raise ValueError("obstacle points contain NaN or infinite values")
        self._n_hits = n

    def last_problem(self) -> tuple[np.ndarray, ...]:
        """Copies of the last step's QP (H, f, A, b_lower, b_upper), for tests."""
        return self._hess.copy(), self._f.copy(), self._a.copy(), self._bl.copy(), self._bu.copy()

    def step(self, state: np.ndarray, reference: np.ndarray, *,
             want_prediction: bool = False) -> ControlStep:
        state, reference = check_step_arguments(state, reference, self._p)
        has_prev = self._x_prev is not None
        if not self._has_nominal:
            self._nominal[:, 0], self._nominal[:, 1] = state[X], state[Y]
        model, c = self.model, self.constraints
        ok, unc_feasible, n_wall = assemble_qp(
            state, self._x_prev if has_prev else state, has_prev, self._u_prev, reference,
            self._alpha, self._n_vel, self.output_indices, self._q, self._r, self._m,
            self.settings.sample_time_s, ZOH_ORDER, model.kernel_consts, model.mixer_inv,
            model.spin_sign, c.min_thrust_fraction * self._thrust_max, self._thrust_max, self._du_max, self._yaw_max, c.tilt_bound_rad, self._tilt_steps,
            self._tilt_dirs, self._rate_pos, c.terminal_tilt_time_s, self._hits, self._n_hits, self._nominal, c.wall_standoff_m,
            self._wall_steps, c.hits_per_step, c.wall_reach_m, self._slack_quad, self._slack_lin,
            c.primal_tol, self._hess, self._f, self._a, self._bl, self._bu, self._du_unc,
            self._g, self._free)
        if not ok:
            raise FloatingPointError(
                f"PFC Hessian is not positive definite at state {state}; check the weights")
        rep = self.report
        rep.steps += 1
        rep.wall_rows_max = max(rep.wall_rows_max, n_wall)
        saturated = False
        self.last_active = not unc_feasible
        if unc_feasible:
            du = self._du_unc
        else:
            rep.active_steps += 1
            sol = self.solver.solve(self._hess, self._f, self._a, self._bl, self._bu)
            rep.qp_iterations += sol.iterations
            rep.qp_iterations_max = max(rep.qp_iterations_max, sol.iterations)
            if sol.exitflag in (1, 2) and np.isfinite(sol.z).all():
                du = sol.z[:self._m * N_INPUTS]
                s_tilt, s_wall = float(sol.z[-2]), float(sol.z[-1])
                if max(s_tilt, s_wall) > _SLACK_USED:  # pragma: no mutate (>= differs only at exactly 1e-6)
                    rep.slack_steps += 1
                rep.tilt_slack_max_rad = max(rep.tilt_slack_max_rad, s_tilt)
                rep.wall_slack_max_m = max(rep.wall_slack_max_m, s_wall)
            else:  # counted and reported (result.json), never silent
                rep.qp_failures += 1
                if len(rep.failure_messages) < 5:  # pragma: no mutate (it grows by one: < 5 and != 5 stop it alike)
                    rep.failure_messages.append(f"step {rep.steps}: DAQP exit flag {sol.exitflag}")
                du = self._du_unc
                saturated = True
        # the QP keeps the thrusts in range to its primal tolerance; beyond that
        # (a failed solve) the PFC's priority clipping applies. Then the nominal
        # positions of the next step's wall rows: this solution's prediction, one
        # step on (both in one compiled call)
        u, thrusts = np.empty(N_INPUTS), np.empty(N_INPUTS)
        if not finish_step(self._g, self._free, du, self._m, self._u_prev, model.mixer_inv,
                           self._thrust_max, 10.0 * c.primal_tol, self._pred_xy, self._nominal,  # pragma: no mutate (a margin on DAQP's tolerance: 11x holds as well)
                           u, thrusts):
            saturated = True
            u = self._saturate(u)
            thrusts = np.clip(model.mixer_inv @ u, 0.0, self._thrust_max)
        self._has_nominal = True
        predicted = None
        if want_prediction:
            predicted = np.zeros((self._p, 4))
            _kernels.predict_outputs(self._g, self._free, du, self._m, 4, predicted)
        self._x_prev = state.copy()
        self._u_prev = u
        return ControlStep(inputs=u.copy(), thrusts_n=thrusts, saturated=saturated,
                           predicted_outputs=predicted)
