"""The constrained Delta-u QP of one control step, and its solver (DAQP).

Variables ``z = [dU; s_tilt; s_wall]``: the m = 10 input increments of the PFC
(4 each, :mod:`quadbug_mj.control.pfc`) and two slacks. With the condensed PFC
problem ``J(dU) = dU' H dU - 2 rhs' dU`` (eq. 25-26, Q in the Hessian):

    minimise   J(dU) + sum_c (w2_c s_c^2 + w1_c s_c)            c in {tilt, wall}
    subject to -dU_max <= dU_j <= dU_max                          (increments, hard)
               T_min <= M^-1 (u(k-1) + sum_{l<=j} dU_l) <= T_max  (rotor thrusts, hard)
               |U4(k-1) + sum_{l<=j} dU4_l| <= U4_max             (yaw torque, hard)
               n_d . (phi_i, theta_i) <= a cos(pi/8) + s_tilt      (tilt, soft)
               n_d . ((phi, theta)_p + tau (dphi, dtheta)_p) <= a cos(pi/8) + s_tilt
                                                                  (terminal tilt, soft)
               n_h . (p_i - h) >= d - s_wall                      (walls, soft)
               s_tilt, s_wall >= 0

Rows in this order: 4 m thrust, m yaw, 8 per tilt step, 8 terminal, then the
wall rows (unused ones with infinite bounds); 158 rows for the defaults.

* Rotor thrusts: within [T_min, T_max] of the actuators' [0, T_max], T_min =
  5 % of T_max (an idle speed; it keeps the linearised rotor speed sqrt(T/kf)
  off its infinite slope at 0). ``u = M T`` is the input allocation (eq. 1-4), so a thrust is
  linear in the increments; after the control horizon u stays at u(k+m-1), so
  the m moves cover the whole prediction. The bounds are widened to contain
  dU = 0 (u(k-1) may sit a solver tolerance outside), so these rows are always
  feasible together with the increment bounds.
* Yaw torque: at most a quarter of the largest yaw torque, so that yaw (which
  matters least for staying upright) never takes the thrust margin roll and
  pitch need: the priority of the PFC's mixer, as a constraint.
* Tilt: the predicted roll phi_i and pitch theta_i are rows of the prediction
  ``Y = F x + Phi dU`` (the tilt outputs). The tilt angle arccos(cos phi cos theta)
  is at most |(phi, theta)| (tested), and the octagon of the eight directions
  n_d at 45 deg with apothem a cos(pi/8) lies inside the disc |(phi, theta)| <= a:
  a tilt of at most ``a`` in the model, whatever the direction (along an axis the
  octagon allows 0.924 a). Imposed on every ``tilt_every_steps``-th predicted step.
  The terminal rows bound the tilt extrapolated by tau = 0.2 s of its rate at
  the horizon's end, so that a plan cannot end on a tilt rate that the next
  steps cannot arrest within the limit.
* Walls: each range hit h near the vehicle gives the half-plane through h with
  inner normal n_h = (p_nom - h)/|p_nom - h|, p_nom the predicted position of
  the previous step's solution (or the vehicle's, when that lies behind h). It is
  the tangent of the disc |p - h| >= d at p_nom, so it is conservative: a point
  of the half-plane is at least d from h. The ``hits_per_step`` hits nearest to
  p_nom (within ``reach_m``) constrain every ``wall_every_steps``-th step.
* Soft rows have one slack per kind (the largest violation of the kind), with a
  linear weight (an exact penalty: no slack while the hard problem is feasible
  and the multipliers stay below it) and a quadratic one (keeps H positive
  definite). The QP is therefore always feasible; a solver failure is counted
  and the step falls back, reported, to the clipped unconstrained move.

Solver: DAQP (Arnstrom, Bemporad & Axehill, "A dual active-set solver for
embedded quadratic programming using recursive LDL' updates", IEEE TAC 2022),
made for small dense MPC QPs, warm-started by keeping its workspace and active
set from step to step (``daqp.Model.update``). Measured against proxsuite,
OSQP and quadprog on problems of this size: ``benchmarks/bench_qp.py``.

Shortcut, exact: when the unconstrained minimiser (the PFC's move, already
computed) satisfies every row, it is the QP's unique solution (all multipliers
zero) and the solver is not called.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadbug_mj.control.constrained._qp_kernels import INF

__all__ = ["QpSolution", "DaqpSolver", "solve_reference", "INF"]

#: DAQP exit flags that mean "optimal" (1) and "optimal with soft rows relaxed" (2).
_DAQP_OK = (1, 2)  # pragma: no mutate (2 needs soft rows, which this solver never declares: only 1 occurs)


@dataclass
class QpSolution:
    """What a solve returned: z, the exit flag, iterations (0: not called)."""

    z: np.ndarray
    exitflag: int
    iterations: int


class DaqpSolver:
    """DAQP workspace kept across control steps (warm start).

    ``solve(H, f, A, b_lower, b_upper)`` with DAQP's layout: the first ``n``
    entries of the bounds are simple bounds on z, the rest bound the rows A z.
    """

    def __init__(self, *, primal_tol: float = 1e-6, iter_limit: int = 1000) -> None:  # pragma: no mutate (defaults for tests and benchmarks; the controller passes ConstraintSettings')
        import daqp  # the solver dependency (pyproject.toml)

        self._daqp = daqp
        self._model = None
        self._primal_tol = primal_tol
        self._iter_limit = iter_limit

    def reset(self) -> None:
        """Forget the warm start (a new flight)."""
        self._model = None

    def solve(self, hess: np.ndarray, f: np.ndarray, a_rows: np.ndarray,
              b_lower: np.ndarray, b_upper: np.ndarray) -> QpSolution:
        if self._model is None:
            model = self._daqp.Model()
            sense = np.zeros(len(b_upper), dtype=np.int32)
            flag, _ = model.setup(hess, f, a_rows, b_upper, b_lower, sense)
            if flag != 1:  # DAQP's setup: 1 made, a negative code otherwise
                return QpSolution(np.full(len(f), np.nan), int(flag), 0)
            model.settings = {"primal_tol": self._primal_tol, "iter_limit": self._iter_limit}
            self._model = model
        else:
            flag = self._model.update(H=hess, f=f, A=a_rows, bupper=b_upper, blower=b_lower)
            if flag != 0:  # DAQP's update: 0 done, a negative code otherwise
                self._model = None   # a broken workspace is not reused
                return QpSolution(np.full(len(f), np.nan), int(flag), 0)
        z, _, exitflag, info = self._model.solve()
        if exitflag not in _DAQP_OK:
            self._model = None
        return QpSolution(np.asarray(z, float), int(exitflag), int(info["iterations"]))


def solve_reference(hess: np.ndarray, f: np.ndarray, a_rows: np.ndarray,
                    b_lower: np.ndarray, b_upper: np.ndarray) -> np.ndarray:
    """The same QP by quadprog (Goldfarb & Idnani's dual method), an independent
    solver for the tests: ``min 0.5 z'Hz + f'z``, ``b_lower <= [z; A z] <= b_upper``;
    infinite bounds dropped."""
    import quadprog

    n = len(f)
    rows = np.vstack([np.eye(n), a_rows])
    keep_lo = b_lower > -INF / 2  # pragma: no mutate (bounds are finite or exactly -INF)
    keep_hi = b_upper < INF / 2  # pragma: no mutate (bounds are finite or exactly INF)
    c = np.vstack([rows[keep_lo], -rows[keep_hi]]).T
    b = np.concatenate([b_lower[keep_lo], -b_upper[keep_hi]])
    return quadprog.solve_qp(hess, -f, c, b)[0]


def tilt_directions(n_dirs: int) -> np.ndarray:
    """(n, 2) unit vectors in the (phi, theta) plane, 360/n deg apart."""
    ang = 2.0 * math.pi * np.arange(n_dirs) / n_dirs
    return np.column_stack([np.cos(ang), np.sin(ang)])
