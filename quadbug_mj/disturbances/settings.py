"""The settings of a disturbed world, validated on construction, and their TOML form.

Every class is a frozen dataclass whose defaults are the paper's calm world:
no wind, exact range readings, an exact position fix every control period,
an exact IMU, the nominal vehicle. A bad value raises :class:`ValueError`
naming the setting, the value and the fix, before anything is built or flown.

Units are in the names (``speed_mps``, ``noise_m``, ``time_s``); angles in
degrees at this edge only. The wind direction is the direction it blows
*from*, clockwise from north (+y), as in a weather report: 270 is a westerly
wind, blowing towards +x (east).

TOML (``quadbug fly --disturbances FILE.toml``; ``scenarios/disturbances.toml``
is a documented example)::

    seed = 7
    state = "auto"            # "truth", "estimate" or "auto"
    estimator = "eskf"        # or "position" (the earlier filter)
    [wind]
    speed_mps = 4.0
    from_deg = 270
    turbulence = "light"
    [[wind.gusts]]
    start_s = 5.0
    duration_s = 2.0
    speed_mps = 3.0
    [infrared]
    noise_m = 0.01
    dropout = 0.02
    [position_fix]
    noise_m = 0.02
    [imu]
    accel_noise_mps2 = 0.05
    [vehicle]
    motor_time_constant_s = 0.03
    [[vehicle.rotor_faults]]
    rotor = 1
    fraction = 0.7
    time_s = 10.0
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["NEAR_READINGS", "ESTIMATORS", "TURBULENCE_LEVELS", "DRAG_MODELS", "DEFAULT_ROUGHNESS_M", "STATE_SOURCES", "Gust", "WindSettings", "InfraredFaults",
           "PositionFixSettings", "ImuSettings", "RotorFault", "VehicleFaults",
           "DisturbanceSettings", "load_disturbances", "OPTION_NAMES", "OPTION_KEYS", "MAX_GUSTS",
           "settings_from_options", "name_option", "WORLDS", "WORLDS_DIR", "world_file"]

#: Dryden turbulence intensities (MIL-F-8785C / MIL-HDBK-1797 low altitude): "light",
#: "moderate", "severe" are the standard's W20 (the wind at 20 ft) of 15, 30 and 45 knots;
#: "mean_wind" takes W20 from the mean wind through the standard's log profile
#: (:func:`quadbug_mj.disturbances.wind.w20_from_mean_wind`); "none": no turbulence
#: (unless ``w20_mps`` is given).
TURBULENCE_LEVELS = ("none", "light", "moderate", "severe", "mean_wind")
#: The drag models: "measured" (rotor drag plus a fixed body shape, the vehicle model's
#: coefficients, :mod:`quadbug_mj.disturbances.drag`) and MuJoCo's "inertia_box" (the
#: box with the body's inertia, the earlier model, kept to compare).
DRAG_MODELS = ("measured", "inertia_box")
#: MIL-F-8785C's surface roughness z0 for the log wind profile, 0.15 ft (its
#: Category C flight phases: terminal flight near the ground) [m].
DEFAULT_ROUGHNESS_M = 0.15 * 0.3048
#: What a ranger reads of an obstacle nearer than its minimum range (InfraredFaults).
NEAR_READINGS = ("lost", "minimum")
#: The state estimators: the error-state Kalman filter (attitude and biases,
#: :mod:`quadbug_mj.estimation.eskf`) and the earlier position filter (position,
#: velocity and an acceleration bias per axis, the gyro integrated), kept to compare.
ESTIMATORS = ("eskf", "position")
#: What the controller and planner fly on: the exact MuJoCo state (the paper's),
#: the Kalman filter's estimate, or "auto": the estimate whenever the position
#: fix or the IMU is not exact.
STATE_SOURCES = ("auto", "truth", "estimate")
#: The most [[wind.gusts]] a flight may have: a gust a minute over the longest flight
#: the tool allows (mission.flight.MAX_FLIGHT_TIME_S, 24 h), or a gust a second over
#: 24 minutes, more than any map's default time limit (paper-1..3: 4-10 minutes).
#: Every gust is a pass over each 20 s block of the wind and a record in result.json:
#: 300 000 gusts made a 22.7 MB result.json and a flight at real time.
MAX_GUSTS = 24 * 60


def _check_gust_count(n: int) -> None:
    if n > MAX_GUSTS:
        raise ValueError(f"wind.gusts has {n} gusts, more than the {MAX_GUSTS} a flight may have "
                         "(a gust a minute over the longest flight, 24 h); give fewer [[wind.gusts]]")


def _number(owner: str, name: str, value, *, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False, fix: str = "") -> float:
    """A finite number within [lo, hi] (or (lo, hi]), or a ValueError naming it."""
    label = f"{owner}.{name}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{label} must be a finite number, got {value!r}{'; ' + fix if fix else ''}")
    v = float(value)
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{label} = {v:g} must be {'>' if lo_open else '>='} {lo:g}"
                         f"{'; ' + fix if fix else ''}")
    if hi is not None and v > hi:
        raise ValueError(f"{label} = {v:g} must be <= {hi:g}{'; ' + fix if fix else ''}")
    return v


def _sigma(owner: str, name: str, value) -> float:
    return _number(owner, name, value, lo=0.0, fix="a standard deviation is >= 0 (0: none)")


def _probability(owner: str, name: str, value) -> float:
    return _number(owner, name, value, lo=0.0, hi=1.0, fix="a probability lies in [0, 1]")


@dataclass(frozen=True)
class Gust:
    """A 1-cosine gust (the discrete gust of CS-25.341(a) and MIL-F-8785C, full-cycle form).

    ``v(t) = (speed_mps / 2) (1 - cos(2 pi (t - start_s) / duration_s))`` for
    ``start_s <= t <= start_s + duration_s``, zero otherwise, horizontal, blowing
    from ``from_deg`` (None: the mean wind's direction).
    """

    start_s: float
    duration_s: float
    speed_mps: float
    from_deg: float | None = None

    def __post_init__(self) -> None:
        _number("gust", "start_s", self.start_s, lo=0.0)
        _number("gust", "duration_s", self.duration_s, lo=0.0, lo_open=True, fix="a gust lasts > 0 s")
        _number("gust", "speed_mps", self.speed_mps, lo=0.0, hi=30.0,
                fix="the peak speed of the gust, 0-30 m/s")
        if self.from_deg is not None:
            _number("gust", "from_deg", self.from_deg)


@dataclass(frozen=True)
class WindSettings:
    """Wind through the plant: MuJoCo's fluid model with ``opt.wind``.

    Attributes:
        speed_mps: mean wind speed.
        from_deg: the direction the wind blows from, clockwise from north (+y).
        turbulence: Dryden intensity (MIL-F-8785C low altitude): none, light,
            moderate, severe (W20 of 15, 30, 45 knots), or mean_wind (W20 from
            ``speed_mps`` at the Dryden altitude through the log profile
            W(h) = W20 ln(h / z0) / ln(20 ft / z0)).
        w20_mps: W20 given explicitly [m/s] (with turbulence "none" or unset);
            sigma_w = 0.1 W20.
        roughness_m: z0 of the log profile (MIL-F-8785C: 0.15 ft, the default).
        airspeed_mps: Dryden's V, the speed at which the vehicle moves through the
            frozen turbulence field; None: the mean wind plus 1 m/s (the paper's
            flight speed), at least 1 m/s.
        altitude_m: Dryden's altitude h; None: the mission's altitude.
        gusts: 1-cosine gusts.
        drag: aerodynamic drag on; None: on whenever there is any wind, gust or
            turbulence (calm air: off, the paper's model).
        drag_model: "measured" (rotor drag and a fixed body shape, the default) or
            MuJoCo's "inertia_box" (DRAG_MODELS).
        air_density_kgpm3, air_viscosity_pas: the air (ISA sea level).
    """

    speed_mps: float = 0.0
    from_deg: float = 270.0
    turbulence: str = "none"
    w20_mps: float | None = None
    roughness_m: float = DEFAULT_ROUGHNESS_M
    airspeed_mps: float | None = None
    altitude_m: float | None = None
    gusts: tuple[Gust, ...] = ()
    drag: bool | None = None
    drag_model: str = "measured"
    air_density_kgpm3: float = 1.225
    air_viscosity_pas: float = 1.81e-5

    def __post_init__(self) -> None:
        _number("wind", "speed_mps", self.speed_mps, lo=0.0, hi=30.0, fix="a mean wind of 0-30 m/s")
        _number("wind", "from_deg", self.from_deg)
        if self.turbulence not in TURBULENCE_LEVELS:
            raise ValueError(f"wind.turbulence {self.turbulence!r} is unknown: choose one of "
                             f"{', '.join(TURBULENCE_LEVELS)}")
        if self.w20_mps is not None:
            _number("wind", "w20_mps", self.w20_mps, lo=0.0, hi=40.0,
                    fix="the wind at 20 ft, 0-40 m/s (MIL-F-8785C's severe is 23 m/s)")
            if self.turbulence != "none":
                raise ValueError(f"wind.w20_mps = {self.w20_mps:g} and wind.turbulence = "
                                 f"{self.turbulence!r} both set the intensity: give one")
        _number("wind", "roughness_m", self.roughness_m, lo=0.0, hi=2.0, lo_open=True,
                fix="z0 of the log wind profile, e.g. 0.0457 m (MIL-F-8785C)")
        if self.drag_model not in DRAG_MODELS:
            raise ValueError(f"wind.drag_model {self.drag_model!r} is unknown: choose one of "
                             f"{', '.join(DRAG_MODELS)}")
        if self.airspeed_mps is not None:
            _number("wind", "airspeed_mps", self.airspeed_mps, lo=0.0, lo_open=True)
        if self.altitude_m is not None:
            _number("wind", "altitude_m", self.altitude_m, lo=0.0, lo_open=True)
        object.__setattr__(self, "gusts", tuple(self.gusts))
        _check_gust_count(len(self.gusts))
        for g in self.gusts:
            if not isinstance(g, Gust):
                raise ValueError(f"wind.gusts must hold Gust entries, got {g!r}")
        if self.drag not in (None, True, False):
            raise ValueError(f"wind.drag must be true, false or unset, got {self.drag!r}")
        _number("wind", "air_density_kgpm3", self.air_density_kgpm3, lo=0.0, hi=2.0)
        _number("wind", "air_viscosity_pas", self.air_viscosity_pas, lo=0.0, hi=1e-3)

    @property
    def has_wind(self) -> bool:
        return (self.speed_mps > 0 or self.turbulence != "none" or bool(self.w20_mps)
                or any(g.speed_mps > 0 for g in self.gusts))

    @property
    def drag_on(self) -> bool:
        return self.has_wind if self.drag is None else self.drag


@dataclass(frozen=True)
class InfraredFaults:
    """Faults of the infrared ring, applied to each planar reading.

    Attributes:
        noise_m: standard deviation of the additive Gaussian noise on a hit.
        noise_per_m: growth of that deviation with the distance:
            sigma = noise_m + noise_per_m * distance.
        dropout: probability that a reading is lost in a period (reads
            "nothing in range").
        min_range_m: readings of obstacles nearer than this are lost (read
            "nothing in range": an infrared sensor folds back below its minimum),
            or read ``min_range_m`` with ``near_reading = "minimum"``.
        near_reading: "lost" (infrared triangulation, e.g. Sharp GP2Y0A41: the
            curve folds back below 4 cm) or "minimum" (a time-of-flight ranger,
            e.g. ST's VL53L1X, datasheet DS12385: about 4 cm minimum, its error
            roughly constant with distance, +-5 mm noise and +-20 mm offset
            typical: give noise_m and leave noise_per_m at 0).
        stuck: (sensor index 0-31, time_s) pairs: from that time the sensor
            repeats its last reading.
    """

    noise_m: float = 0.0
    noise_per_m: float = 0.0
    dropout: float = 0.0
    min_range_m: float = 0.0
    near_reading: str = "lost"
    stuck: tuple[tuple[int, float], ...] = ()

    def __post_init__(self) -> None:
        _sigma("infrared", "noise_m", self.noise_m)
        _sigma("infrared", "noise_per_m", self.noise_per_m)
        _probability("infrared", "dropout", self.dropout)
        _number("infrared", "min_range_m", self.min_range_m, lo=0.0)
        if self.near_reading not in NEAR_READINGS:
            raise ValueError(f"infrared.near_reading {self.near_reading!r} is unknown: choose one of "
                             f"{', '.join(NEAR_READINGS)}")
        stuck = tuple((s[0], s[1]) if isinstance(s, (tuple, list)) and len(s) == 2 else s
                      for s in self.stuck)
        object.__setattr__(self, "stuck", stuck)
        for s in stuck:
            if not (isinstance(s, tuple) and isinstance(s[0], int) and not isinstance(s[0], bool)
                    and 0 <= s[0] <= 31):
                raise ValueError(f"infrared.stuck entry {s!r}: give [sensor index 0-31, time_s]")
            _number("infrared", "stuck time_s", s[1], lo=0.0)

    @property
    def exact(self) -> bool:
        return (self.noise_m == 0 and self.noise_per_m == 0 and self.dropout == 0
                and self.min_range_m == 0 and not self.stuck)


@dataclass(frozen=True)
class PositionFixSettings:
    """The position fix (the paper's GPS).

    Attributes:
        noise_m: standard deviation of the white noise on each axis.
        markov_sigma_m: a first-order Gauss-Markov error on each axis (GNSS's
            time-correlated error, Groves 2013, sec. 9.4; the estimator models it),
            its stationary standard deviation; 0: none.
        markov_time_s: that error's correlation time tau:
            e_{k+1} = exp(-Ts / tau) e_k + sigma sqrt(1 - exp(-2 Ts / tau)) n_k.
        bias_walk_mps05: a bias random walk on each axis, sigma growing as
            bias_walk * sqrt(t) [m / sqrt(s)] (the estimator is not told of it).
        rate_hz: fixes a second (at most one a control period, 50 Hz; GNSS
            receivers give 5-20 Hz).
        latency_s: age of a fix when it arrives (rounded to control periods).
    """

    noise_m: float = 0.0
    markov_sigma_m: float = 0.0
    markov_time_s: float = 1.0
    bias_walk_mps05: float = 0.0
    rate_hz: float = 50.0
    latency_s: float = 0.0

    def __post_init__(self) -> None:
        _sigma("position_fix", "noise_m", self.noise_m)
        _sigma("position_fix", "markov_sigma_m", self.markov_sigma_m)
        _number("position_fix", "markov_time_s", self.markov_time_s, lo=0.0, lo_open=True, hi=3600.0,
                fix="the error's correlation time, > 0 s (GNSS: about 1-100 s)")
        _sigma("position_fix", "bias_walk_mps05", self.bias_walk_mps05)
        _number("position_fix", "rate_hz", self.rate_hz, lo=0.1, hi=50.0,
                fix="between 0.1 Hz and one fix a control period (50 Hz)")
        _number("position_fix", "latency_s", self.latency_s, lo=0.0, hi=1.0, fix="0 to 1 s")

    @property
    def exact(self) -> bool:
        return (self.noise_m == 0 and self.markov_sigma_m == 0 and self.bias_walk_mps05 == 0
                and self.rate_hz >= 50.0 and self.latency_s == 0)


@dataclass(frozen=True)
class ImuSettings:
    """The IMU's errors on MuJoCo's accelerometer and gyro (read once a control period).

    Attributes:
        accel_noise_mps2, gyro_noise_radps: white noise per sample [m/s^2], [rad/s].
        accel_bias_mps2, gyro_bias_radps: the turn-on bias, drawn once a flight per
            axis from N(0, sigma^2) (a consumer MEMS gyro's residual after
            calibration: 0.1-0.5 deg/s; accelerometer: 0.02-0.1 m/s^2).
        accel_bias_walk, gyro_bias_walk: the biases' random walk (in-run drift)
            [m/s^2 / sqrt(s)], [rad/s / sqrt(s)].
    """

    accel_noise_mps2: float = 0.0
    gyro_noise_radps: float = 0.0
    accel_bias_mps2: float = 0.0
    gyro_bias_radps: float = 0.0
    accel_bias_walk: float = 0.0
    gyro_bias_walk: float = 0.0

    def __post_init__(self) -> None:
        for name in ("accel_noise_mps2", "gyro_noise_radps", "accel_bias_mps2", "gyro_bias_radps",
                     "accel_bias_walk", "gyro_bias_walk"):
            _sigma("imu", name, getattr(self, name))

    @property
    def biased(self) -> bool:
        return (self.accel_bias_mps2 > 0 or self.gyro_bias_radps > 0 or self.accel_bias_walk > 0
                or self.gyro_bias_walk > 0)

    @property
    def exact(self) -> bool:
        return self.accel_noise_mps2 == 0 and self.gyro_noise_radps == 0 and not self.biased


@dataclass(frozen=True)
class RotorFault:
    """Rotor ``rotor`` (1-4) delivers ``fraction`` of its commanded thrust from ``time_s`` on."""

    rotor: int
    fraction: float
    time_s: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.rotor, bool) or not isinstance(self.rotor, int) or not 1 <= self.rotor <= 4:
            raise ValueError(f"rotor fault: rotor {self.rotor!r} is not a rotor; the rotors are 1-4 "
                             "(1 at -x, 2 at -y, 3 at +x, 4 at +y)")
        _number("rotor fault", "fraction", self.fraction, lo=0.0, hi=1.0,
                fix="the share of the thrust the rotor keeps, in [0, 1]")
        _number("rotor fault", "time_s", self.time_s, lo=0.0)


@dataclass(frozen=True)
class VehicleFaults:
    """Vehicle faults and model errors (the controller keeps the nominal model).

    Attributes:
        rotor_faults: rotors that lose thrust.
        mass_error: the plant's mass is the nominal times (1 + mass_error).
        inertia_error: the plant's inertia is the nominal times (1 + inertia_error).
        motor_time_constant_s: first-order lag of each rotor's thrust behind its
            command (0: instantaneous, the paper's).
    """

    rotor_faults: tuple[RotorFault, ...] = ()
    mass_error: float = 0.0
    inertia_error: float = 0.0
    motor_time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotor_faults", tuple(self.rotor_faults))
        for f in self.rotor_faults:
            if not isinstance(f, RotorFault):
                raise ValueError(f"vehicle.rotor_faults must hold RotorFault entries, got {f!r}")
        rotors = [f.rotor for f in self.rotor_faults]
        if len(set(rotors)) != len(rotors):
            raise ValueError(f"vehicle.rotor_faults names a rotor twice ({rotors}); give one fault a rotor")
        _number("vehicle", "mass_error", self.mass_error, lo=-0.5, hi=1.0,
                fix="a fraction of the nominal mass, -0.5 to 1")
        _number("vehicle", "inertia_error", self.inertia_error, lo=-0.5, hi=1.0,
                fix="a fraction of the nominal inertia, -0.5 to 1")
        _number("vehicle", "motor_time_constant_s", self.motor_time_constant_s, lo=0.0, hi=0.5)

    @property
    def nominal(self) -> bool:
        return (not self.rotor_faults and self.mass_error == 0 and self.inertia_error == 0
                and self.motor_time_constant_s == 0)


@dataclass(frozen=True)
class DisturbanceSettings:
    """The whole disturbed world of one flight, and the seed of all its draws.

    ``DisturbanceSettings()`` is the paper's calm world: a flight with it is bit
    for bit the flight without it. Every random draw comes from generators spawned
    from ``numpy.random.SeedSequence(seed)``, one per source (turbulence,
    infrared, position fix, IMU), so the same seed flies the same flight.
    """

    seed: int = 0
    state: str = "auto"
    estimator: str = "eskf"
    wind: WindSettings = field(default_factory=WindSettings)
    infrared: InfraredFaults = field(default_factory=InfraredFaults)
    position_fix: PositionFixSettings = field(default_factory=PositionFixSettings)
    imu: ImuSettings = field(default_factory=ImuSettings)
    vehicle: VehicleFaults = field(default_factory=VehicleFaults)

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {self.seed!r}")
        if self.state not in STATE_SOURCES:
            raise ValueError(f"state {self.state!r} is unknown: choose one of {', '.join(STATE_SOURCES)}")
        if self.estimator not in ESTIMATORS:
            raise ValueError(f"estimator {self.estimator!r} is unknown: choose one of {', '.join(ESTIMATORS)}")

    @property
    def estimated(self) -> bool:
        """True when the controller and planner fly on the Kalman estimate."""
        if self.state == "auto":
            return not (self.position_fix.exact and self.imu.exact)
        return self.state == "estimate"

    @property
    def calm(self) -> bool:
        """The paper's world: nothing to simulate beyond the plain flight."""
        return (not self.wind.drag_on and not self.wind.has_wind and self.infrared.exact
                and not self.estimated and self.vehicle.nominal)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types, every setting (the effective ones: defaults included)."""
        d = dataclasses.asdict(self)
        d["estimated"] = self.estimated
        d["wind"]["drag_on"] = self.wind.drag_on
        return d

    @classmethod
    def from_mapping(cls, data: dict[str, Any], source: str = "settings") -> "DisturbanceSettings":
        """Build from a nested mapping (a parsed TOML file); unknown keys are refused."""
        def take(section: str, klass, table, nested: dict[str, Any] | None = None):
            if not isinstance(table, dict):
                raise ValueError(f"{source}: [{section}] must be a table, got {table!r}")
            names = {f.name for f in dataclasses.fields(klass)}
            unknown = sorted(set(table) - names)
            if unknown:
                raise ValueError(f"{source}: unknown key(s) {', '.join(unknown)} in [{section}]; "
                                 f"known: {', '.join(sorted(names))}")
            kw = dict(table)
            for key, (sub_name, sub_klass) in (nested or {}).items():
                if key in kw:
                    items = kw[key]
                    if not isinstance(items, list):
                        raise ValueError(f"{source}: {section}.{key} must be an array of tables "
                                         f"([[{section}.{key}]])")
                    if klass is WindSettings and key == "gusts":
                        _check_gust_count(len(items))  # before building them
                    kw[key] = tuple(take(f"{section}.{key}", sub_klass, it) for it in items)
            if klass is InfraredFaults and "stuck" in kw:
                kw["stuck"] = tuple(tuple(s) if isinstance(s, list) else s for s in kw["stuck"])
            try:
                return klass(**kw)
            except TypeError as exc:
                raise ValueError(f"{source}: [{section}]: {exc}") from None

        top = {"seed", "state", "estimator", "wind", "infrared", "position_fix", "imu", "vehicle"}
        unknown = sorted(set(data) - top)
        if unknown:
            raise ValueError(f"{source}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(top))}")
        try:
            return cls(
                seed=data.get("seed", 0), state=data.get("state", "auto"),
                estimator=data.get("estimator", "eskf"),
                wind=take("wind", WindSettings, data.get("wind", {}), {"gusts": ("gust", Gust)}),
                infrared=take("infrared", InfraredFaults, data.get("infrared", {})),
                position_fix=take("position_fix", PositionFixSettings, data.get("position_fix", {})),
                imu=take("imu", ImuSettings, data.get("imu", {})),
                vehicle=take("vehicle", VehicleFaults, data.get("vehicle", {}),
                             {"rotor_faults": ("rotor_fault", RotorFault)}),
            )
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(msg if msg.startswith(source) else f"{source}: {msg}") from None


def load_disturbances(path: str | Path) -> DisturbanceSettings:
    """Read a TOML file of disturbance settings (module doc); ValueError naming the file."""
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ValueError(f"disturbance file {p} cannot be read ({exc.strerror or exc}); "
                         "pass an existing TOML file, e.g. scenarios/disturbances.toml") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"disturbance file {p} is not valid UTF-8 (byte 0x{exc.object[exc.start]:02x} "
                         f"at position {exc.start}); save it as UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"disturbance file {p} is not valid TOML: {exc}") from None
    return DisturbanceSettings.from_mapping(data, source=str(p))


#: The named worlds (``--world NAME``): each a documented disturbance file in
#: scenarios/worlds/ (calm: the paper's; breezy, gusty: wind with good sensors;
#: degraded: biased, late and correlated sensors).
WORLDS = ("calm", "breezy", "gusty", "degraded")
WORLDS_DIR = Path(__file__).resolve().parents[2] / "scenarios" / "worlds"


def world_file(name: str) -> Path:
    """The file of a named world, or ``name`` itself when it names a .toml file;
    ValueError naming the known worlds."""
    if name in WORLDS:
        return WORLDS_DIR / f"{name}.toml"
    if str(name).endswith(".toml"):
        return Path(name)
    raise ValueError(f"world {name!r} is unknown: choose one of {', '.join(WORLDS)} or give a "
                     "disturbance file FILE.toml")


#: The option names :func:`settings_from_options` takes (``quadbug fly``'s parsed names).
OPTION_NAMES = ("world", "disturbances_file", "seed", "wind_mps", "wind_from_deg", "turbulence",
                "ir_noise_m", "ir_dropout", "gps_noise_m", "rotor_faults")
#: The setting each option replaces, as the message of a bad value names it.
OPTION_KEYS = {"world": "world", "seed": "seed", "wind_mps": "wind.speed_mps", "wind_from_deg": "wind.from_deg",
               "turbulence": "wind.turbulence", "ir_noise_m": "infrared.noise_m",
               "ir_dropout": "infrared.dropout", "gps_noise_m": "position_fix.noise_m",
               "rotor_faults": "vehicle.rotor_faults"}


def name_option(message: str, labels: dict[str, str]) -> str:
    """``message`` (of :func:`settings_from_options`'s ValueError) naming ``labels[option]``
    (e.g. the flag the user typed) instead of the setting that option replaces."""
    for option, label in labels.items():
        key = OPTION_KEYS.get(option)
        for head in ((f"{key} = ", f"{key} ") if key else ()):
            if message.startswith(head):
                return f"{label} {message[len(head):]}"
    return message


def settings_from_options(*, world=None, disturbances_file=None, seed=None, wind_mps=None, wind_from_deg=None,
                          turbulence=None, ir_noise_m=None, ir_dropout=None, gps_noise_m=None,
                          rotor_faults=None) -> "DisturbanceSettings | None":
    """The DisturbanceSettings of ``quadbug fly``'s disturbance options, or None when
    none is given: the file's set (or the defaults), each given option replacing its
    value; ``world`` a named world (:data:`WORLDS`) or its file. ``rotor_faults`` is a
    sequence of (rotor, fraction, time_s). The one builder
    of the command line and of the campaigns' swept world (a row flies again with the
    same options). ValueError naming a bad value."""
    given = dict(world=world, disturbances_file=disturbances_file, seed=seed, wind_mps=wind_mps,
                 wind_from_deg=wind_from_deg, turbulence=turbulence, ir_noise_m=ir_noise_m,
                 ir_dropout=ir_dropout, gps_noise_m=gps_noise_m, rotor_faults=rotor_faults)
    if all(v is None for v in given.values()):
        return None
    if world is not None and disturbances_file is not None:
        raise ValueError(f"world {world!r} and disturbance file {disturbances_file} both give the whole "
                         "world: give one (options on the command line change either)")
    base = world_file(world) if world is not None else disturbances_file
    s = load_disturbances(base) if base else DisturbanceSettings()
    if seed is not None:
        s = dataclasses.replace(s, seed=seed)
    wind = {k: v for k, v in (("speed_mps", wind_mps), ("from_deg", wind_from_deg),
                              ("turbulence", turbulence)) if v is not None}
    if wind:
        s = dataclasses.replace(s, wind=dataclasses.replace(s.wind, **wind))
    ir = {k: v for k, v in (("noise_m", ir_noise_m), ("dropout", ir_dropout)) if v is not None}
    if ir:
        s = dataclasses.replace(s, infrared=dataclasses.replace(s.infrared, **ir))
    if gps_noise_m is not None:
        s = dataclasses.replace(s, position_fix=dataclasses.replace(s.position_fix, noise_m=gps_noise_m))
    if rotor_faults:
        faults = []
        for rotor, fraction, time_s in rotor_faults:
            try:
                faults.append(RotorFault(int(rotor), float(fraction), float(time_s)))
            except ValueError as exc:
                msg = str(exc)
                if msg.startswith("rotor fault"):  # the fault's values, not its settings' names
                    msg = msg.removeprefix("rotor fault").lstrip(":. ")
                else:
                    msg = "give ROTOR (1-4) FRACTION (0-1) TIME (s) as numbers"
                raise ValueError(f"--rotor-fault {rotor} {fraction} {time_s}: {msg}") from None
        s = dataclasses.replace(s, vehicle=dataclasses.replace(s.vehicle, rotor_faults=tuple(faults)))
    return s
