"""The constrained predictive controller: the PFC's cost with rotor-thrust, increment,
tilt and sensed-wall constraints, a QP every step, and the speed governor.

* :mod:`.controller`: :class:`ConstrainedController` and :class:`ConstraintSettings`;
* :mod:`.qp`: the QP's rows and the DAQP solver, warm-started; :mod:`._qp_kernels`
  its compiled assembly;
* :mod:`.governor`: the speed from which the vehicle stops within its sensor range
  under the tilt limit.

The control layer's interface (:mod:`quadbug_mj.control`) re-exports what a mission
uses.
"""
