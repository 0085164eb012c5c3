"""The plant: MuJoCo integrating the rigid quadrotor, stepped once per control period.

The controller runs every Ts; MuJoCo runs ``substeps = Ts / timestep`` physics
steps in between with the rotor thrusts held (zero-order hold, as a real ESC
holds its command). What MuJoCo does not model by itself is added here:

* the rotors' gyroscopic torque Jr Omega_r (-q, p, 0) of eq. 7 (the rotors are
  not separate bodies in the model), applied as an external body torque held
  over the period with the rotor speeds of that period;
* when a flight is disturbed (:mod:`quadbug_mj.disturbances`), ``disturbance``
  sets the wind once a period and the rotors' delivered thrust before every
  physics step (the gyroscopic torque keeps the commanded rotor speeds).

Every period the plant checks MuJoCo's warning counters: MuJoCo resets mjData
silently on NaN or huge accelerations (field notes), so any new warning ends the
flight as *diverged* instead (:class:`PlantDiverged`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np

from quadbug_mj.sim import _kernels
from quadbug_mj.sim.dynamics import mujoco_from_state
from quadbug_mj.sim.vehicle import ACTUATOR_NAMES, FREE_JOINT, VEHICLE_BODY, VEHICLE_XML, VehicleParams

__all__ = ["Plant", "PlantDiverged", "substeps_per_period", "DEFAULT_TIMESTEP_S"]

#: Physics timestep: 4 substeps per Ts = 0.02 s. The attitude dynamics under
#: PFC have time constants of tenths of a second and MuJoCo's default contact
#: time constant is 0.02 s (it needs timestep <= 0.01 s), so 5 ms resolves both;
#: tests/test_flight.py compares a flight at 5 ms with one at 1 ms.
DEFAULT_TIMESTEP_S = 0.005


class PlantDiverged(RuntimeError):
    """MuJoCo raised a warning (NaN, huge acceleration, ...) or the state left
    the finite numbers: the simulation can no longer be trusted."""


def substeps_per_period(control_period_s: float, timestep_s: float) -> int:
    """Number of physics steps in one control period; refuses a timestep that
    does not divide the period exactly (to 1e-9 of a step)."""
    if not (math.isfinite(timestep_s) and timestep_s > 0):
        raise ValueError(f"physics timestep must be a positive number of seconds, got {timestep_s}")
    ratio = control_period_s / timestep_s
    n = round(ratio)
    tolerance = 1e-9 * ratio  # 1e-9 of a step, relative to the number of steps
    exact = abs(ratio - n) <= tolerance  # pragma: no mutate (<= and < differ only at exactly the tolerance)
    if n < 1 or not exact:
        raise ValueError(
            f"physics timestep {timestep_s} s does not divide the control period "
            f"{control_period_s} s exactly (ratio {ratio:.6g}); use e.g. "
            f"{control_period_s / max(1, math.ceil(ratio)):.6g} s")
    return n


class Plant:
    """A compiled model holding the vehicle, with its state and actuators by name.

    Args:
        model, data: the compiled MuJoCo model and its data.
        control_period_s: Ts; must be a whole number of ``model.opt.timestep``.
        prefix: the name prefix of the vehicle's elements (after attaching).
        contact_probe: optional callable run after every physics substep in
            which MuJoCo has contacts; it returns (touching, min_distance_m)
            between the vehicle and the obstacles (see :mod:`quadbug_mj.sim.world`).
        probe_distance_m: the distance within which MuJoCo reports contacts
            (the vehicle geoms' gap, see :mod:`quadbug_mj.sim.world`). When a period
            ends with no contact at all, the vehicle is farther than this from
            everything, and collision detection is skipped in the next period's
            substeps but its last, as long as the vehicle cannot cover the
            distance within the period (checked from its speed, see
            :meth:`step_period`). None: detect in every substep.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *,
                 control_period_s: float = 0.02, prefix: str = "",
                 contact_probe: Callable[[], tuple[bool, float | None]] | None = None,
                 probe_distance_m: float | None = None) -> None:
        if probe_distance_m is not None and contact_probe is None:
            raise ValueError("Plant: probe_distance_m needs a contact_probe (the distances that prove "
                             "the vehicle far come from the probe); pass both or neither")
        self.model, self.data = model, data
        self.control_period_s = control_period_s
        self.substeps = substeps_per_period(control_period_s, model.opt.timestep)
        self.params = VehicleParams.from_model(model, prefix)
        jnt = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, prefix + FREE_JOINT)
        if jnt < 0 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"model has no free joint named {prefix + FREE_JOINT!r}")
        self.body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, prefix + VEHICLE_BODY)
        self.qpos_adr = int(model.jnt_qposadr[jnt])
        self.qvel_adr = int(model.jnt_dofadr[jnt])
        self.actuator_ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, prefix + n)
                                      for n in ACTUATOR_NAMES])
        self.contact_probe = contact_probe
        # optional: called at the start of each period; False = no ray can hit
        # anything, so the sensor stage is skipped in the last substep too
        # (quadbug_mj.sim.sensing.rays_needed)
        self.sensor_gate: Callable[[], bool] | None = None
        # rangefinders are read once per control period: compute them only in the
        # last physics substep (they are a third of a bare step's cost)
        self._sensor_bit = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self._flags = int(model.opt.disableflags)
        self._contact_bit = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self._probe_distance = probe_distance_m
        self._far = False  # proven farther than the probe distance from everything
        p = self.params
        self._kf = p.kf_ns2
        self._jr = p.rotor_inertia_kgm2
        self._spin = -np.sign(np.asarray(p.yaw_gear_m, float))
        # views of mjData's (and mjModel's) buffers, made once: they never move, and
        # making a view costs as much as what a period does with it
        self._warning_numbers = data.warning.number
        self._opt = model.opt
        self._ctrl, self._qpos_all, self._qvel_all = data.ctrl, data.qpos, data.qvel
        self._xmat, self._xfrc = data.xmat, data.xfrc_applied
        self._warnings = self._warning_count()
        # disturbances (quadbug_mj.disturbances.DisturbedWorld): None in the paper's calm
        # world; else before_period(model, time) sets opt.wind once a period, and when
        # per_substep, substep(model, thrusts, time) -> the thrusts the rotors deliver
        # over each physics step
        self.disturbance = None
        self.reset_contacts()

    def reset_contacts(self) -> None:
        """Forget contacts and clearance recorded so far."""
        self.touched = False
        self.contact_count = 0          # physics substeps with a touch
        self.min_clearance_m: float | None = None

    def begin_flight(self) -> None:
        """Start a flight from the current mjData: forget the last flight's contacts,
        take MuJoCo's warning counters as they are now (a reset clears them), and
        prove nothing far until the first contact check."""
        self.reset_contacts()
        self._far = False
        self._warnings = self._warning_count()

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) the period's kernels on scratch
        copies, so that a flight's clock does not time a compile; no side effects."""
        _kernels.controls_kernel(self._ctrl[self.actuator_ids], self.actuator_ids, self._spin, self._kf,
                                 self._jr, self._qvel_all.copy(), self.qvel_adr, self._xmat.copy(),
                                 self.body_id, self._ctrl.copy(), self._xfrc.copy())
        # (what these calls return is not used: their arguments only pick the signature compiled)
        _kernels.far_kernel(self._qvel_all, self.qvel_adr, self.control_period_s, 1.0)  # pragma: no mutate
        _kernels.warnings_kernel(self._warning_numbers, self._qpos_all, self.qpos_adr + 2)  # pragma: no mutate
        self.state()
        self.state(0.0)

    @classmethod
    def from_vehicle(cls, *, timestep_s: float = DEFAULT_TIMESTEP_S, control_period_s: float = 0.02,
                     xml_path=VEHICLE_XML) -> "Plant":
        """The vehicle alone in empty space (no map), at its hover keyframe."""
        substeps_per_period(control_period_s, timestep_s)
        model = mujoco.MjModel.from_xml_path(str(xml_path))
        model.opt.timestep = timestep_s
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_forward(model, data)
        return cls(model, data, control_period_s=control_period_s)

    # -- state ------------------------------------------------------------------
    @property
    def qpos(self) -> np.ndarray:
        return self.data.qpos[self.qpos_adr:self.qpos_adr + 7]

    @property
    def qvel(self) -> np.ndarray:
        return self.data.qvel[self.qvel_adr:self.qvel_adr + 6]  # pragma: no mutate (the vehicle, attached last, has the last 6 dofs: a longer slice is the same)

    def state(self, psi_prev: float | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """The paper's 12 states read from MuJoCo (:func:`~quadbug_mj.sim.dynamics.state_from_mujoco`)."""
        x = np.empty(12) if out is None else out
        has_prev = psi_prev is not None
        prev = float(psi_prev) if has_prev else 0.0  # pragma: no mutate (the kernel reads it only with has_prev)
        _kernels.free_joint_state_kernel(self._qpos_all, self._qvel_all, self.qpos_adr, self.qvel_adr,
                                         prev, has_prev, x)
        return x

    def set_state(self, x: np.ndarray, thrusts_n: np.ndarray | None = None) -> None:
        """Place the vehicle at a 12-state (and hover thrusts unless given)."""
        qpos, qvel = mujoco_from_state(x)
        self.qpos[:] = qpos
        self.qvel[:] = qvel
        self.data.ctrl[self.actuator_ids] = (np.full(4, self.params.hover_thrust_n)
                                             if thrusts_n is None else thrusts_n)
        mujoco.mj_forward(self.model, self.data)
        self._warnings = self._warning_count()
        self._far = False

    # -- stepping -----------------------------------------------------------------
    def _probe(self, probe) -> float | None:
        """Record what the contact probe reports now; return the distance."""
        touching, dist = probe()
        if dist is not None:
            self.min_clearance_m = dist if self.min_clearance_m is None else min(self.min_clearance_m, dist)
        if touching:
            self.touched = True
            self.contact_count += 1
        return dist

    def _provably_far(self, distance_m: float | None) -> bool:
        """True when no vehicle geom can touch anything during the next period.

        ``distance_m`` is the smallest vehicle-obstacle distance MuJoCo reported
        at the end of this period (None: nothing within the probe distance). The
        vehicle's motion over Ts is bounded by
        reach = (|v| + r_max |omega|) Ts + a_max Ts^2 / 2 with r_max = 0.5 m
        (beyond every vehicle geom) and a_max = 4 g (thrust-to-weight 2 plus
        gravity, doubled for margin). Far means twice that reach is less than
        the distance (or, with nothing reported, than the probe distance).
        """
        if self._probe_distance is None:
            return False
        clear = self._probe_distance if distance_m is None else distance_m
        return _kernels.far_kernel(self._qvel_all, self.qvel_adr, self.control_period_s, clear)

    @property
    def far_from_everything(self) -> bool:
        """True when the last period proved that no vehicle geom can touch anything in
        the next (:meth:`_provably_far`): nothing touches now either."""
        return self._far

    def _warning_count(self) -> int:
        return int(_kernels.warnings_kernel(self._warning_numbers, self._qpos_all, self.qpos_adr + 2)[0])

    def set_controls(self, thrusts_n: np.ndarray) -> None:
        """Set the rotor thrusts and the rotors' gyroscopic torque they imply.

        The torque -omega x (Jr Omega_r e_z) = Jr Omega_r (-q, p, 0) (body frame,
        see :mod:`quadbug_mj.sim.dynamics`) is computed from the body rates now and
        held as an external torque, like the thrusts, over the control period.
        """
        _kernels.controls_kernel(np.asarray(thrusts_n, float), self.actuator_ids, self._spin, self._kf,
                                 self._jr, self._qvel_all, self.qvel_adr, self._xmat, self.body_id,
                                 self._ctrl, self._xfrc)

    def step_period(self, thrusts_n: np.ndarray) -> None:
        """Hold the rotor thrusts for one control period.

        Raises:
            PlantDiverged: MuJoCo warned (and may have reset its data) or the state
                is no longer finite.
        """
        m, d = self.model, self.data
        self.set_controls(thrusts_n)
        probe = self.contact_probe
        opt = self._opt
        last = self.substeps - 1
        far = self._far
        off = self._flags | self._sensor_bit
        if far:  # no touch is possible in this period: detect only in its last substep
            off |= self._contact_bit
        end_distance = None
        hook = self.disturbance
        if hook is not None:  # the wind of this period
            hook.before_period(m, d.time)
            if not hook.per_substep:
                hook = None
        gate = self.sensor_gate
        final = self._flags if gate is None or gate() else self._flags | self._sensor_bit
        if far and last and hook is None:  # no touch possible: all but the last step in one call
            opt.disableflags = off
            mujoco.mj_step(m, d, last)
            opt.disableflags = final
            mujoco.mj_step(m, d)
            opt.disableflags = self._flags
            if d.ncon:  # far needs a probe distance, hence a probe (__init__)
                end_distance = self._probe(probe)
        else:
            for i in range(self.substeps):
                if hook is not None:  # the rotors' own thrust (lag, faults), every physics step
                    d.ctrl[self.actuator_ids] = hook.substep(m, thrusts_n, d.time)
                opt.disableflags = final if i == last else off
                mujoco.mj_step(m, d)
                if probe is not None and d.ncon:
                    dist = self._probe(probe)
                    if i == last:
                        end_distance = dist
            opt.disableflags = self._flags
        self._far = self._provably_far(end_distance)
        count, finite = _kernels.warnings_kernel(self._warning_numbers, self._qpos_all, self.qpos_adr + 2)
        if count != self._warnings or not finite:
            self._warnings = count
            names = [mujoco.mjtWarning(i).name for i in range(len(d.warning.number))
                     if d.warning.number[i]]
            raise PlantDiverged(
                f"MuJoCo warned ({', '.join(names) or 'non-finite state'}) at t = {d.time:.3f} s: "
                "the simulation blew up (NaN or huge accelerations); MuJoCo would have reset "
                "its data silently, so the flight is ended here")
