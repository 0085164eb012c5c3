"""Constrained predictive control (issue 11): rotor-thrust, increment, tilt and
sensed-wall constraints in the PFC's optimisation, solved as a QP every step
(:mod:`.qp`, DAQP), and the speed governor (:mod:`.governor`).

Interface:

* :class:`ConstrainedController` (``step(state, reference)`` like the PFC, plus
  ``observe_obstacles(points_xy)``) with :class:`ConstraintSettings`;
* :func:`make_controller` ``("constrained" | "pfc", model, pfc, constraints)``:
  the controller a mission flies; ``"pfc"`` is the paper's unconstrained PFC
  with its rotor clipping;
* :func:`govern_speed` with :class:`GovernorSettings`.
"""

from __future__ import annotations

from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController
from quadbug_mj.sim.dynamics import QuadrotorModel
from quadbug_mj.control.constrained.controller import (MAX_TILT_LIMIT_DEG, ConstrainedController,
    ConstraintReport, ConstraintSettings)
from quadbug_mj.control.constrained.governor import (GovernorSettings, SpeedDecision, govern_speed,
    stopping_speed_mps)

__all__ = ["CONTROLLERS", "ConstrainedController", "ConstraintReport", "ConstraintSettings",
           "GovernorSettings", "MAX_TILT_LIMIT_DEG", "SpeedDecision", "govern_speed",
           "make_controller", "stopping_speed_mps"]

#: Controller names for missions and the command line; the first is the default.
CONTROLLERS = ("constrained", "pfc")


def make_controller(name: str, model: QuadrotorModel, pfc: PfcSettings = PfcSettings(),
                    constraints: ConstraintSettings = ConstraintSettings()) -> PredictiveFunctionalController:
    """The controller called ``name`` (one of :data:`CONTROLLERS`)."""
    if name == "constrained":
        return ConstrainedController(model, pfc, constraints)
    if name == "pfc":
        return PredictiveFunctionalController(model, pfc)
    raise ValueError(f"unknown controller {name!r}: choose one of {', '.join(CONTROLLERS)}")


def controller_record(controller) -> dict:
    """What result.json records about the controller of a flight: its name, the
    tilt limit (None for the PFC, which has none) and, for the constrained
    controller, the steps with an active constraint, slack, solver iterations
    and failures (:class:`ConstraintReport`)."""
    report = getattr(controller, "report", None)
    if isinstance(controller, ConstrainedController) and report is not None:
        return {"controller": controller.name,
                "max_tilt_limit_deg": controller.constraints.max_tilt_deg,
                "wall_constraints": controller.constraints.walls,
                **report.to_dict()}
    return {"controller": "pfc", "max_tilt_limit_deg": None, "constraint_active_steps": None,
            "qp_iterations_total": None, "qp_failures": None}
