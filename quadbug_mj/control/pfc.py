"""Predictive functional control (PFC) of the paper's section 2-3, re-linearised
at every control step on the analytic 12-state model.

Every step k (period Ts = 0.02 s):

1. Linearise eq. 7 at the measured state x(k) and the input applied last,
   u(k-1): A = df/dx, B = df/du (analytic, :mod:`quadbug_mj.sim.dynamics`).
2. Discretise with a zero-order hold: Ad, Bd (eq. 12).
3. Delta-u augmented model (eq. 14-19): state [dx(k); y(k)] with
   dx(k) = x(k) - x(k-1), input du(k) = u(k) - u(k-1), output y = C x. Working in
   increments absorbs the affine term f(x0, u0) - A x0 - B u0 of a
   linearisation away from equilibrium, and gives integral action.
4. Prediction over p steps with m moves (eq. 20): Y = F x_aug + Phi dU. With
   S_i = C Ad^i the free response is y(k) + sum_{j=1..i} S_j dx(k), and block
   (i, j) of Phi is C sum_{l=0..i-j} Ad^l Bd.
5. Minimise eq. 25, J = (Rs - Y)' Q (Rs - Y) + dU' R dU. Its minimiser is
   dU = (Phi' Q Phi + R)^-1 Phi' Q (Rs - F x_aug): eq. 26 as printed drops the Q
   in the Hessian, which is right only for Q = I (field notes). Cholesky solve.
6. Apply the first move. Rotor thrusts are brought into the actuator range
   [0, T_max] with priorities (collective, then roll/pitch, then yaw) and the
   step reports when it saturated.

The outputs and why (``PfcSettings``):

* (x, y, z, psi): the positions the planner commands and the yaw, held at 0
  (the paper flies at constant attitude; the vehicle is symmetric).
* roll and pitch with reference 0, and the velocities (dx, dy, dz) with the
  reference velocity of the planned path (differences of its points). With
  positions alone, the 0.4 s horizon (p = 20) sees only the start of the
  response through attitude (position is four integrations from a torque), so
  the optimum tilts hard and leaves the horizon with a large velocity: the
  field notes found stability only for tiny input weights, and 1 m steps
  diverged here for every weight tried. Weighting tilt and velocity over the
  horizon gives the damping the short horizon cannot see.
* A PFC reference trajectory (Richalet's "trajectoire de reference"): the
  reference starts at the measured output and joins the planned path with a
  time constant ``reference_time_constant_s``, so a step or an offset is
  corrected smoothly instead of within 0.4 s.

Tuning evidence: ``benchmarks/tune_pfc.py`` sweeps the weights on 1 m steps, a
1 m/s line and a circle; ``tests/test_control.py`` flies the band of input
weights claimed in ``PfcSettings``. Units: SI; references in metres, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadbug_mj.control import _kernels
from quadbug_mj.sim.dynamics import DX, DY, DZ, N_INPUTS, PHI, PSI, THETA, X, Y, Z, QuadrotorModel

__all__ = ["PfcSettings", "PredictiveFunctionalController", "ControlStep", "OUTPUTS"]

#: State indices of the commanded outputs, in the order of a reference row.
OUTPUTS = (X, Y, Z, PSI)
#: Taylor order of the zero-order-hold discretisation (error < 3e-9, see
#: :func:`quadbug_mj.sim.dynamics.discretize_zoh`).
ZOH_ORDER = 6  # pragma: no mutate (7 only shrinks an error already < 3e-9; the order is tested in dynamics)


@dataclass(frozen=True)
class PfcSettings:
    """Settings of the predictive functional controller.

    Attributes:
        sample_time_s: Ts, the control period (paper: 0.02 s).
        prediction_horizon: p, steps predicted (paper: 20).
        control_horizon: m, moves optimised (paper: 10); 1 <= m <= p.
        output_weights: diagonal of Q for (x, y, z, psi) at every predicted step.
        tilt_weight: Q for roll and pitch (reference 0); 0 drops these outputs.
        velocity_weight: Q for (dx, dy, dz) (reference: the path's velocity);
            0 drops these outputs.
        input_weights: diagonal of R for the increments of (U1, U2, U3, U4)
            [N, N, N, N m] at every move. Tested stable band with the default
            output weights: 0.3 to 3 on U1..U3 flown on 1 m steps, 0.1 to 10
            linearly stable at hover (``tests/test_control.py``).
        reference_time_constant_s: time constant of the PFC reference
            trajectory; 0 uses the planned points as they are.
    """

    sample_time_s: float = 0.02
    prediction_horizon: int = 20
    control_horizon: int = 10
    output_weights: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    tilt_weight: float = 1.0
    velocity_weight: float = 1.0
    input_weights: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    reference_time_constant_s: float = 0.6

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sample_time_s) and self.sample_time_s > 0):
            raise ValueError(f"PfcSettings: sample_time_s must be > 0, got {self.sample_time_s}")
        p, m = self.prediction_horizon, self.control_horizon
        if not (isinstance(p, int) and isinstance(m, int)) or p < 1 or m < 1:
            raise ValueError(
                f"PfcSettings: horizons must be positive integers, got prediction_horizon={p!r}, "
                f"control_horizon={m!r}")
        if m > p:
            raise ValueError(
                f"PfcSettings: control_horizon ({m}) cannot exceed prediction_horizon ({p}): "
                "moves after the last predicted step would not change the cost")
        weights = (("output_weights", self.output_weights), ("input_weights", self.input_weights))
        for name, w in weights:
            if len(w) != 4 or not all(math.isfinite(v) and v >= 0 for v in w):
                raise ValueError(f"PfcSettings: {name} must be 4 finite values >= 0, got {w}")
        if min(self.input_weights) <= 0.0:
            raise ValueError(
                f"PfcSettings: input_weights must be > 0 (they keep the Hessian positive "
                f"definite), got {self.input_weights}")
        for name in ("tilt_weight", "velocity_weight", "reference_time_constant_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"PfcSettings: {name} must be finite and >= 0, got {v}")


def check_step_arguments(state, reference, prediction_horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """``(state, reference)`` as float arrays, or ValueError: a (p, 4) reference of
    rows (x, y, z, psi) and a finite state (both controllers' step() inputs)."""
    reference = np.asarray(reference, float)
    if reference.shape != (prediction_horizon, 4):
        raise ValueError(
            f"reference must have shape ({prediction_horizon}, 4) = (prediction_horizon, "
            f"[x, y, z, psi]), got {reference.shape}")
    # a sum is NaN or infinite exactly when an element is (or when it overflows,
    # which a metre-scale reference cannot): one reduction instead of two
    if not math.isfinite(reference.sum()):
        raise ValueError("reference contains NaN or infinite values; check the planner's output")
    state = np.asarray(state, float)
    if not math.isfinite(state.sum()):
        raise ValueError(f"state contains NaN or infinite values: {state}")
    return state, reference


@dataclass
class ControlStep:
    """What one control step decided.

    Attributes:
        inputs: applied u = [U1, U2, U3, U4] after saturation.
        thrusts_n: applied rotor thrusts [N].
        saturated: True when the unconstrained optimum left the rotors' range.
        predicted_outputs: (p, 4) predicted (x, y, z, psi) over the horizon for
            the optimal moves, when asked for (video overlays), else None.
    """

    inputs: np.ndarray
    thrusts_n: np.ndarray
    saturated: bool
    predicted_outputs: np.ndarray | None


class PredictiveFunctionalController:
    """Re-linearised Delta-u PFC (paper section 2-3); see the module docstring.

    ``step(state, reference)`` maps the measured 12-state and the next p
    reference rows (x, y, z, psi) to rotor thrusts.
    """

    def __init__(self, model: QuadrotorModel, settings: PfcSettings = PfcSettings()) -> None:
        self.model = model
        self.settings = settings
        p, m = settings.prediction_horizon, settings.control_horizon
        outs, w = list(OUTPUTS), list(settings.output_weights)
        if settings.tilt_weight > 0:
            outs += [PHI, THETA]
            w += [settings.tilt_weight] * 2
        if settings.velocity_weight > 0:
            outs += [DX, DY, DZ]
            w += [settings.velocity_weight] * 3
        self._p, self._m, self._no = p, m, len(outs)
        self.output_indices = np.array(outs, dtype=np.int64)
        self._q = np.asarray(w, float)
        self._r = np.asarray(settings.input_weights, float)
        self._thrust_max = model.params.thrust_max_n
        self._du = np.empty(m * N_INPUTS)           # the kernel's outputs
        self._no_prediction = np.empty((p, 4))
        tau = settings.reference_time_constant_s
        self._alpha = 0.0 if tau == 0.0 else math.exp(-settings.sample_time_s / tau)
        self._n_tilt = 2 if settings.tilt_weight > 0 else 0
        self._n_vel = 3 if settings.velocity_weight > 0 else 0
        self.reset()

    def reset(self, state: np.ndarray | None = None, inputs: np.ndarray | None = None) -> None:
        """Forget the previous state (the next step takes dx(k) = 0).

        ``inputs`` is the input being applied now (default: hover).
        """
        self._x_prev = None if state is None else np.array(state, float)
        self._u_prev = (self.model.hover_input.copy() if inputs is None
                        else np.array(inputs, float))

    def step(self, state: np.ndarray, reference: np.ndarray, *,
             want_prediction: bool = False) -> ControlStep:
        """One control step.

        Args:
            state: the measured 12-state vector x(k).
            reference: (p, 4) planned rows (x, y, z, psi) for steps k+1 .. k+p.
            want_prediction: also return the predicted outputs over the horizon
                (for video overlays; costs about a tenth of a step).
        """
        state, reference = check_step_arguments(state, reference, self._p)
        has_prev = self._x_prev is not None
        model = self.model
        du = self._du
        predicted = np.zeros((self._p, 4)) if want_prediction else self._no_prediction
        _kernels.pfc_kernel(
            state, self._x_prev if has_prev else state, has_prev, self._u_prev, reference,
            self._alpha, self._n_tilt, self._n_vel, self.output_indices, self._q, self._r,
            self._m, self.settings.sample_time_s, ZOH_ORDER, model.kernel_consts,
            model.mixer_inv, model.spin_sign, want_prediction, du, predicted)
        if not math.isfinite(du[0]):
            raise FloatingPointError(
                f"PFC Hessian is not positive definite at state {state}; check the weights")
        u, thrusts = np.empty(N_INPUTS), np.empty(N_INPUTS)
        saturated = not _kernels.apply_increment(self._u_prev, du, model.mixer_inv, self._thrust_max, 0.0,
                                                 u, thrusts)
        if saturated:
            u = self._saturate(u)
            thrusts = np.clip(model.mixer_inv @ u, 0.0, self._thrust_max)
        self._x_prev = state.copy()
        self._u_prev = u
        return ControlStep(inputs=u.copy(), thrusts_n=thrusts, saturated=saturated,
                           predicted_outputs=predicted if want_prediction else None)

    def _saturate(self, u: np.ndarray) -> np.ndarray:
        """Bring u into the rotors' range [0, T_max] with priorities.

        Clipping each rotor on its own trades attitude for yaw in whatever way
        the clip falls; instead keep the collective thrust (clipped to what four
        rotors give), then as much roll/pitch as fits, then as much yaw as fits:
        the usual priority of multirotor mixers, since yaw matters least for
        staying upright.
        """
        minv, tmax = self.model.mixer_inv, self._thrust_max
        u1 = min(max(u[0], 0.0), 4.0 * tmax)
        base = minv[:, 0] * u1
        att = minv[:, 1:3] @ u[1:3]
        s_att = _largest_fraction(base, att, tmax)
        base = base + s_att * att
        s_yaw = _largest_fraction(base, minv[:, 3] * u[3], tmax)
        return np.array([u1, s_att * u[1], s_att * u[2], s_yaw * u[3]])


def _largest_fraction(base: np.ndarray, delta: np.ndarray, upper: float) -> float:
    """Largest s in [0, 1] with 0 <= base + s delta <= upper on every rotor
    (``base`` itself in range)."""
    s = 1.0
    for b, dlt in zip(base.tolist(), delta.tolist()):
        if dlt > 0.0 and b + dlt > upper:  # pragma: no mutate (dlt < 0 never lifts an in-range b above upper)
            s = min(s, (upper - b) / dlt)
        elif dlt < 0.0 and b + dlt < 0.0:  # pragma: no mutate (at b + dlt = 0 the fraction -b/dlt is 1: no change)
            s = min(s, -b / dlt)
    return max(s, 0.0)
