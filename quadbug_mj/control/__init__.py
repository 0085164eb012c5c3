"""Control: a controller maps (state, reference over the horizon) to rotor thrusts.

Owns the paper's predictive functional control (:mod:`.pfc`: the Delta-u linear MPC
re-linearised on the 12-state model every step, eq. 10-26), its compiled kernels
(:mod:`._kernels`), and the constrained controller (:mod:`.constrained`: rotor-thrust,
increment, tilt and sensed-wall constraints in the same cost, a QP every step, and
the speed governor).

May import: :mod:`quadbug_mj.errors` and :mod:`quadbug_mj.sim` (the analytic model
it linearises). It never sees a map, a planner or MuJoCo's state directly.

Interface:

* :func:`make_controller` ``("constrained" | "pfc", model, pfc, constraints)``:
  the controller a mission flies; ``"pfc"`` is the paper's unconstrained PFC with
  its rotor clipping (:data:`CONTROLLERS`);
* :class:`PfcSettings`, :class:`PredictiveFunctionalController`;
* :class:`ConstrainedController` (``step(state, reference)`` like the PFC, plus
  ``observe_obstacles(points_xy)``) with :class:`ConstraintSettings`;
* :func:`govern_speed` with :class:`GovernorSettings`;
* :func:`controller_record`: what result.json says about a flight's controller.
"""

from __future__ import annotations

from quadbug_mj.control.pfc import PfcSettings, PredictiveFunctionalController
from quadbug_mj.sim.dynamics import QuadrotorModel
from quadbug_mj.control.constrained.controller import (MAX_TILT_LIMIT_DEG, ConstrainedController,
    ConstraintReport, ConstraintSettings)
from quadbug_mj.control.constrained.governor import (GovernorSettings, SpeedDecision, braking_decel_mps2,
    govern_speed, holdable_tilt_deg, stopping_speed_mps)

__all__ = ["CONTROLLERS", "PfcSettings", "PredictiveFunctionalController", "controller_record",
           "ConstrainedController", "ConstraintReport", "ConstraintSettings",
           "GovernorSettings", "MAX_TILT_LIMIT_DEG", "SpeedDecision", "braking_decel_mps2", "govern_speed",
           "holdable_tilt_deg",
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
