"""A real world around the paper's flight: wind, sensor faults, vehicle faults, all seeded.

One interface, :class:`DisturbedWorld`, built from :class:`DisturbanceSettings` for
one compiled world and plant. The flight loop meets it in three places only, as
three roles (STYLE.md: a plant with its disturbances, a sensor model with its
faults, a state source):

* ``plant.disturbance``: called before every control period, it sets MuJoCo's
  ``opt.wind`` (:mod:`.wind`), and before every physics step it returns the
  thrusts the rotors deliver (motor lag, rotor faults: :mod:`.vehicle`);
* ``scan(world)``: the infrared ring as the planner gets it (:mod:`.sensors`),
  expressed about the *estimated* pose;
* ``state_source``: the state the controller and planner fly on, the Kalman
  estimate from the IMU and the position fix (:mod:`quadbug_mj.estimation`) or
  None for MuJoCo's exact state.

The flight is scored on MuJoCo's true state (:mod:`quadbug_mj.mission.flight` records it).

``DisturbanceSettings()`` is the paper's calm world, and :meth:`DisturbedWorld.build`
then returns None: the flight is the plain one, bit for bit. Every draw comes
from generators spawned from ``SeedSequence(seed)``: turbulence, infrared,
position fix, IMU, in that order, one each, so that adding e.g. infrared noise
does not change the turbulence a seed gives.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numba
import numpy as np

from quadbug_mj.estimation import (ATTITUDE_DRIFT_FLOOR_RADPS, ESKF_ACCEL_BIAS_FLOOR_MPS2,
    ESKF_ACCEL_FLOOR_MPS2, ESKF_ACCEL_WALK_FLOOR, ESKF_GYRO_BIAS_FLOOR_RADPS, ESKF_GYRO_WALK_FLOOR,
    MODEL_ACCEL_SIGMA_MPS2, VERTICAL_ACCEL_FLOOR_MPS2, ErrorStateKalmanFilter, EskfSettings,
    EstimatorSettings, InertialKalmanFilter)
from quadbug_mj.sim.dynamics import PSI, X, Y
from quadbug_mj.planning.scan import RangeScan
from quadbug_mj.sim.sensing import read_scan
from quadbug_mj.sim.records import RECORD_CHUNK_ROWS, grown_rows
from quadbug_mj.disturbances.sensors import ImuNoise, InfraredFaultModel, PositionFix
from quadbug_mj.disturbances.settings import (STATE_SOURCES, TURBULENCE_LEVELS, DisturbanceSettings, Gust,
    ImuSettings, InfraredFaults, PositionFixSettings, RotorFault, VehicleFaults, WindSettings,
    load_disturbances)
from quadbug_mj.disturbances.drag import SEA_LEVEL_DENSITY_KGPM3, DragCoefficients, drag_kernel
from quadbug_mj.disturbances.vehicle import RotorActuation, apply_model_errors, check_hover_authority
from quadbug_mj.disturbances.wind import WindField

__all__ = ["DisturbanceSettings", "WindSettings", "Gust", "InfraredFaults", "PositionFixSettings",
           "ImuSettings", "VehicleFaults", "RotorFault", "TURBULENCE_LEVELS", "STATE_SOURCES",
           "load_disturbances", "DisturbedWorld", "IMU_ACCEL", "IMU_GYRO", "eskf_filter", "position_filter",
           "state_filter", "hover_error_sigma_m"]

_X, _Y, _PSI = X, Y, PSI  # (module constants: the kernel compiles them in)
#: Below this yaw error the scan is only shifted to the estimated position: the turn
#: would move a hit 0.78 m from the centre (ring 0.38 + range 0.4) by under 0.1 mm.
SMALL_YAW_ERROR_RAD = 1e-4
IMU_ACCEL = "imu_accel"
IMU_GYRO = "imu_gyro"


@numba.njit(cache=True)
def _place_kernel(origins, dirs, qpos, est, psi_true, small_yaw):  # pragma: no cover - compiled
    """In place: the beams' origins and directions turned about the true position by the
    estimate's yaw error and moved to the estimated position (a yaw error under
    ``small_yaw``: moved only; the turn would move a hit 0.78 m away by under 0.1 mm)."""
    tx, ty = qpos[0], qpos[1]
    ex, ey = est[_X], est[_Y]
    dpsi = est[_PSI] - psi_true
    if abs(dpsi) < small_yaw:
        for i in range(origins.shape[0]):
            origins[i, 0] += ex - tx
            origins[i, 1] += ey - ty
        return
    c, s = math.cos(dpsi), math.sin(dpsi)
    for i in range(origins.shape[0]):
        ox, oy = origins[i, 0] - tx, origins[i, 1] - ty
        origins[i, 0] = c * ox - s * oy + ex
        origins[i, 1] = s * ox + c * oy + ey
        dx, dy = dirs[i, 0], dirs[i, 1]
        dirs[i, 0] = c * dx - s * dy
        dirs[i, 1] = s * dx + c * dy


class _StateSource:
    """The estimated state, read from MuJoCo's IMU and the simulated fix every period."""

    def __init__(self, owner: "DisturbedWorld") -> None:
        self.owner = owner

    def begin(self, plant) -> np.ndarray:
        return self.owner._begin_estimate(plant)

    def state(self, plant, psi_prev: float | None) -> np.ndarray:
        return self.owner._estimate(plant, psi_prev)


class DisturbedWorld:
    """The disturbances of one flight (module doc). Use :meth:`build`."""

    def __init__(self, settings: DisturbanceSettings, world, plant, *, altitude_m: float,
                 max_steps: int) -> None:
        self.settings, self.world, self.plant = settings, world, plant
        s = settings
        check_hover_authority(s.vehicle, plant.params)
        ts = plant.control_period_s
        self.sample_time_s = ts
        step = float(world.model.opt.timestep)
        # one generator a source; spawn(6)'s first four are spawn(4)'s: the sources added
        # later (the IMU's biases, the fix's Gauss-Markov error) leave a seed's earlier draws
        turb_rng, ir_rng, fix_rng, imu_rng, imu_bias_rng, markov_rng = (
            np.random.default_rng(c) for c in np.random.SeedSequence(s.seed).spawn(6))
        model = world.model
        # the drag: the measured rotor and body drag as a force held over each period,
        # or MuJoCo's inertia-box fluid model (opt.density, opt.viscosity)
        self.drag = None
        if s.wind.drag_on and s.wind.drag_model == "inertia_box":
            model.opt.density = s.wind.air_density_kgpm3
            model.opt.viscosity = s.wind.air_viscosity_pas
        elif s.wind.drag_on:
            self.drag = DragCoefficients.from_model(model, world.vehicle_prefix)
            scale = s.wind.air_density_kgpm3 / SEA_LEVEL_DENSITY_KGPM3
            self._drag_args = (self.drag.rotor_drag, self.drag.kf_ns2,
                               *(c * scale for c in self.drag.body_drag_kgpm))
            d = world.data  # views of mjData's and the option's buffers, made once
            self._drag_views = (d.qvel, plant.qvel_adr, d.xmat, plant.body_id, model.opt.wind, d.ctrl,
                                np.asarray(plant.actuator_ids, np.intp), d.xfrc_applied)
            self._rotor_ids = np.arange(4, dtype=np.intp)
        # the wind changes once a control period: the Dryden filters are discretised
        # exactly at Ts (their bandwidths, V/L <= 1.2 rad/s at 5 m, are far below
        # the 157 rad/s Nyquist rate of Ts)
        self.wind = (WindField(s.wind, altitude_m=altitude_m, step_s=ts, rng=turb_rng)
                     if s.wind.has_wind else None)
        self.actuation = (RotorActuation(s.vehicle, step, plant.params.hover_thrust_n)
                          if not s.vehicle.nominal else None)
        apply_model_errors(model, plant.body_id, s.vehicle)
        mujoco.mj_setConst(model, world.data)
        self.infrared = (InfraredFaultModel(s.infrared, len(world.rangefinder_ids), ir_rng)
                         if not s.infrared.exact else None)
        self.state_source = None
        self.filter = None
        #: True when the estimator computes the IMU's sensors itself each period (the
        #: plant's sensor gate may then skip a period's sensor stage)
        self.reads_imu_itself = s.estimated and s.estimator == "eskf"
        self._contact_bit = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        if s.estimated:
            obj = mujoco.mjtObj.mjOBJ_SENSOR
            ids = [mujoco.mj_name2id(model, obj, world.vehicle_prefix + n) for n in (IMU_ACCEL, IMU_GYRO)]
            if min(ids) < 0:
                raise ValueError(f"the vehicle model has no IMU sensors {IMU_ACCEL!r} and {IMU_GYRO!r}: "
                                 "use models/quadrotor.xml of this version (its IMU block)")
            self._accel_adr = int(model.sensor_adr[ids[0]])
            self._gyro_adr = int(model.sensor_adr[ids[1]])
            self.fix = PositionFix(s.position_fix, ts, fix_rng, markov_rng)
            self.imu_noise = ImuNoise(s.imu, imu_rng, ts, imu_bias_rng)
            self._imu_exact = s.imu.exact
            sd = world.data.sensordata  # views into mjData, made once
            self._accel_view = sd[self._accel_adr:self._accel_adr + 3]
            self._gyro_view = sd[self._gyro_adr:self._gyro_adr + 3]
            self.filter = state_filter(s, ts, plant.params.gravity_mps2, self.fix.delay_steps)
            self.state_source = _StateSource(self)
        self._qpos = world.data.qpos[world.qpos_adr:world.qpos_adr + 7]  # a view, made once
        self.hooks_plant = self.wind is not None or self.actuation is not None or self.drag is not None
        self.per_substep = self.actuation is not None
        # per-period records, grown by doubling up to max_steps (memory follows the time
        # flown, not the limit: a 24 h limit must not reserve its rows up front)
        self._max_steps = max_steps
        n0 = min(max_steps, RECORD_CHUNK_ROWS)
        self.estimates = np.zeros((n0, 12))
        # the estimate's covariance of (x, y, z, vx, vy, vz), its attitude's sigma about
        # the body axes (the error-state filter's; 0 for the position filter) and the
        # NIS of the fix fused in the period (-1: none, a NIS is >= 0)
        self.covariances = np.zeros((n0, 6, 6))
        self.attitude_sigmas = np.zeros((n0, 3))
        self.nis = np.full(n0, -1.0)
        self.wind_mps = np.zeros((n0, 3))
        self._k = 0
        self._periods = 0
        self._first = False
        self._psi_true = 0.0
        if self.hooks_plant:
            plant.disturbance = self

    @classmethod
    def build(cls, settings: DisturbanceSettings | None, world, plant, *, altitude_m: float,
              max_steps: int) -> "DisturbedWorld | None":
        """The disturbances of ``settings``, wired into ``plant``; None for the calm world."""
        if settings is None or settings.calm:
            return None
        return cls(settings, world, plant, altitude_m=altitude_m, max_steps=max_steps)

    # -- the plant's role ---------------------------------------------------------
    def before_period(self, model, time_s: float) -> None:
        """The air's velocity over the coming control period into ``opt.wind``."""
        if self.wind is not None:
            v = self.wind.velocity(time_s)
            model.opt.wind[:] = v
            if self._periods == len(self.wind_mps):
                self.wind_mps = grown_rows(self.wind_mps, min(2 * len(self.wind_mps), self._max_steps), fill=0.0)
            if self._periods < len(self.wind_mps):
                self.wind_mps[self._periods] = v
        if self.drag is not None:
            qvel, qvel_adr, xmat, body, wind, ctrl, ids, xfrc = self._drag_views
            if self.actuation is not None:
                ctrl, ids = self.actuation.delivered_now(time_s), self._rotor_ids
            drag_kernel(qvel, qvel_adr, xmat, body, wind, ctrl, ids, *self._drag_args, xfrc)
        self._periods += 1

    def substep(self, model, command_n: np.ndarray, time_s: float) -> np.ndarray:
        """The thrusts the rotors deliver over the physics step at ``time_s``."""
        return self.actuation.step(command_n, time_s)

    # -- the sensors' role ------------------------------------------------------------
    @property
    def faulty_scan(self) -> bool:
        return self.infrared is not None or self.state_source is not None

    def scan(self, world) -> RangeScan:
        """The ring as the planner gets it: MuJoCo's readings with their faults, placed
        about the estimated pose (the beams' geometry relative to the vehicle is
        MuJoCo's; the vehicle's position and yaw are the estimate's). One scan object:
        :func:`read_scan`'s fresh arrays are changed in place."""
        scan = read_scan(world)
        near = scan.near  # a lookout ring's reading at its follow range: the same faults and pose
        if self.infrared is not None:
            self.infrared.apply_in_place(float(world.data.time), scan.distances_m, scan.range_m,
                                         None if near is None else near.distances_m,
                                         None if near is None else near.range_m)
        if self.state_source is not None and self._k > 0:
            est = self.estimates[min(self._k, len(self.estimates)) - 1]
            _place_kernel(scan.origins_xy, scan.directions_xy, self._qpos, est, self._psi_true,
                          SMALL_YAW_ERROR_RAD)
            if near is not None:  # (its own arrays: read_scan made them apart)
                _place_kernel(near.origins_xy, near.directions_xy, self._qpos, est, self._psi_true,
                              SMALL_YAW_ERROR_RAD)
        return scan

    # -- the state source's role ------------------------------------------------------
    def _imu(self, plant):
        if self._imu_exact:  # no noise to add: MuJoCo's readings (no draws needed)
            return self._accel_view, self._gyro_view
        return self.imu_noise.apply(self._accel_view, self._gyro_view)

    def _record(self, plant, x: np.ndarray) -> None:
        k = self._k
        if k == len(self.estimates):
            rows = min(2 * len(self.estimates), self._max_steps)
            self.estimates = grown_rows(self.estimates, rows, fill=0.0)
            self.covariances = grown_rows(self.covariances, rows, fill=0.0)
            self.attitude_sigmas = grown_rows(self.attitude_sigmas, rows, fill=0.0)
            self.nis = grown_rows(self.nis, rows, fill=-1.0)
        if k < len(self.estimates):
            self.estimates[k] = x
            f = self.filter
            if self.reads_imu_itself:  # the error-state filter: from its covariance, no copies
                p = f.covariance_view
                self.covariances[k] = p[:6, :6]
                np.sqrt(p.diagonal()[6:9], out=self.attitude_sigmas[k])
                self.nis[k] = f.last_nis
            else:
                self.covariances[k] = f.covariance()
        w, qx, qy, qz = self._qpos[3:7].tolist()  # the true yaw (Z-Y-X)
        self._psi_true = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        self._k += 1

    def _begin_estimate(self, plant) -> np.ndarray:
        """Start the filter at the mission's start (known: position, at rest, attitude)."""
        mujoco.mj_forward(plant.model, plant.data)  # the IMU at the start
        _, gyro = self._imu(plant)
        self.filter.start(self._qpos[:3], plant.qvel[:3], self._qpos[3:7], gyro)
        self._first = True
        x = self.filter.state()
        self._record(plant, x)
        return x

    def _estimate(self, plant, psi_prev: float | None) -> np.ndarray:
        if self._first:  # period 0: the start estimate
            self._first = False
            return self.estimates[0].copy()
        if self.reads_imu_itself:  # the IMU at the period's end: MuJoCo's own sensor stages
            # (a step's sensor stage sees the state at the step's start, 5 ms before)
            m, d = plant.model, plant.data
            if plant.far_from_everything:  # no contact possible: collision detection skipped too
                opt = m.opt
                flags = opt.disableflags
                opt.disableflags = flags | self._contact_bit
                mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_NONE, 1)  # no sensors: no rays cast
                opt.disableflags = flags
            else:
                mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_NONE, 1)
            # the body accelerations the accelerometer reads: mj_sensorAcc would reuse the
            # last step's (its flag is left set), 9 mm/s^2 off here
            mujoco.mj_rnePostConstraint(m, d)
            mujoco.mj_sensorVel(m, d)
            mujoco.mj_sensorAcc(m, d)
        accel, gyro = self._imu(plant)
        fix = self.fix.measure(self.filter.k + 1, self._qpos[:3])
        x = self.filter.step_state(accel, gyro, fix, psi_prev)
        self._record(plant, x)
        return x

    # -- records ------------------------------------------------------------------------
    def effective(self) -> dict[str, Any]:
        """Every effective setting, with what the world derived from them."""
        d = self.settings.to_dict()
        if self.wind is not None:
            d["wind"]["derived"] = self.wind.effective()
        if self.state_source is not None:
            d["position_fix"]["effective_rate_hz"] = self.fix.effective_rate_hz
            d["position_fix"]["effective_latency_s"] = self.fix.effective_latency_s
            d["estimator"] = {"kind": self.settings.estimator,
                              **{k: v for k, v in dataclasses.asdict(self.filter.settings).items()
                                 if k != "sample_time_s"}}
        return d


def position_filter(s: DisturbanceSettings, ts: float, gravity: float, delay_steps: int = 0) -> InertialKalmanFilter:
    """The earlier filter (estimator = "position"): position, velocity, an
    acceleration bias per axis, the gyro integrated."""
    return InertialKalmanFilter(EstimatorSettings(
        sample_time_s=ts, accel_sigma_mps2=math.hypot(s.imu.accel_noise_mps2, MODEL_ACCEL_SIGMA_MPS2),
        fix_sigma_m=s.position_fix.noise_m,
        vertical_accel_sigma_mps2=math.hypot(s.imu.accel_noise_mps2, VERTICAL_ACCEL_FLOOR_MPS2),
        initial_position_sigma_m=max(s.position_fix.noise_m, 1e-3),
        bias_sigma_mps2=gravity * ts * math.hypot(s.imu.gyro_noise_radps, ATTITUDE_DRIFT_FLOOR_RADPS),
        vertical_bias_sigma_mps2=gravity * ts * ATTITUDE_DRIFT_FLOOR_RADPS,
        gravity_mps2=gravity, max_delay_steps=delay_steps))


def eskf_filter(s: DisturbanceSettings, ts: float, gravity: float, delay_steps: int = 0) -> ErrorStateKalmanFilter:
    """The error-state filter, told the simulated sensors' noises (its floors:
    what a held sample and a 50 Hz rate integration miss, and a bias that may
    drift a little even when the settings give none)."""
    imu, fix = s.imu, s.position_fix
    return ErrorStateKalmanFilter(EskfSettings(
        sample_time_s=ts, accel_sigma_mps2=math.hypot(imu.accel_noise_mps2, ESKF_ACCEL_FLOOR_MPS2),
        gyro_sigma_radps=math.hypot(imu.gyro_noise_radps, ATTITUDE_DRIFT_FLOOR_RADPS),
        fix_sigma_m=fix.noise_m, fix_markov_sigma_m=fix.markov_sigma_m,
        fix_markov_time_s=fix.markov_time_s, fix_walk=fix.bias_walk_mps05,
        gyro_bias_sigma_radps=max(imu.gyro_bias_radps, ESKF_GYRO_BIAS_FLOOR_RADPS),
        accel_bias_sigma_mps2=max(imu.accel_bias_mps2, ESKF_ACCEL_BIAS_FLOOR_MPS2),
        gyro_bias_walk=max(imu.gyro_bias_walk, ESKF_GYRO_WALK_FLOOR),
        accel_bias_walk=max(imu.accel_bias_walk, ESKF_ACCEL_WALK_FLOOR),
        # the filter starts at the known start (the true position, at rest, its attitude):
        # its own uncertainty is small, the fix's correlated error is not (f = 0, sigma_m)
        initial_position_sigma_m=1e-3,
        gravity_mps2=gravity, max_delay_steps=delay_steps))


def state_filter(s: DisturbanceSettings, ts: float, gravity: float, delay_steps: int = 0):
    """The filter of ``s.estimator``, as a flight builds it."""
    make = eskf_filter if s.estimator == "eskf" else position_filter
    return make(s, ts, gravity, delay_steps)


#: Periods the covariance recursion of :func:`hover_error_sigma_m` runs at most (100 s
#: at 50 Hz; the filters settle in a few seconds) and the relative change that ends it.
HOVER_SIGMA_MAX_PERIODS = 5000
HOVER_SIGMA_RTOL = 1e-6


def hover_error_sigma_m(settings: DisturbanceSettings, ts: float, gravity: float) -> float:
    """The largest steady-state standard deviation of the estimate's horizontal position
    error on one axis, for a vehicle hovering at rest, from the fix's white noise.

    The filter of ``settings.estimator`` is built as a flight builds it (but with the
    fix's Gauss-Markov error and bias walk taken out: the arrival tolerance counts
    those itself) and stepped on exact readings at rest, a fix every
    ``round(1 / (rate_hz ts))`` periods, on time: a Kalman filter's covariance does not
    depend on the readings' values, only on the state it is linearised about (here
    hover, held). The recursion runs until a whole fix cycle changes the largest
    variance by under :data:`HOVER_SIGMA_RTOL`; the value is the largest over that
    cycle (the prior just before a fix). 0 when the fix has no white noise."""
    fix = settings.position_fix
    if fix.noise_m <= 0.0:
        return 0.0
    white = dataclasses.replace(settings, position_fix=dataclasses.replace(
        fix, markov_sigma_m=0.0, bias_walk_mps05=0.0, latency_s=0.0))
    f = state_filter(white, ts, gravity)
    f.start([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], np.zeros(3))
    every = max(1, int(round(1.0 / (fix.rate_hz * ts))))
    accel, gyro, at = np.array([0.0, 0.0, gravity]), np.zeros(3), np.zeros(3)
    axes = (0, 1) if settings.estimator == "eskf" else (0,)  # the position filter: (p, v, b) for x and y alike
    largest, previous = 0.0, -1.0
    for k in range(1, HOVER_SIGMA_MAX_PERIODS + 1):
        f.step_state(accel, gyro, (k, at) if k % every == 0 else None)
        p = np.asarray(f.P)
        largest = max(largest, *(float(p[i, i]) for i in axes))
        if k % every == 0:  # a cycle ends with its fix: compare its largest with the last one's
            if previous > 0.0 and abs(largest - previous) <= HOVER_SIGMA_RTOL * previous:
                break
            previous, largest = largest, 0.0
    return math.sqrt(max(largest, previous))
