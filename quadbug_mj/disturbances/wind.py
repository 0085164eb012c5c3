"""Wind: MuJoCo's drag model, a mean wind, Dryden turbulence and 1-cosine gusts.

Drag. The default is the measured rotor and body drag of :mod:`.drag`. The
earlier model, ``wind.drag_model = "inertia_box"``, kept to compare: MuJoCo's own
fluid model ("Fluid forces", inertia-based model, MuJoCo
documentation, Computation chapter) acts on the vehicle when ``opt.density`` and
``opt.viscosity`` are positive; ``opt.wind`` is the air's velocity, uniform in
space and changed here every physics step. The body is taken as the box with its
inertia: half-sizes r_i = sqrt(3 (I_j + I_k - I_i) / (2 m)), for Table 1
(0.173, 0.173, 0.068) m. In the body frame, with the air velocity relative to the
body v = R' (w - v_body) (R the body's orientation), the force is

    f_i = 2 rho r_j r_k |v_i| v_i + 6 pi mu r_eq v_i,    r_eq = (r_x + r_y + r_z) / 3

(quadratic form drag plus Stokes drag; MuJoCo adds the matching angular terms).
That is a drag coefficient of 1 on the box's cross-section 4 r_j r_k: a drag area
C_d A = 0.047 m^2 sideways and 0.12 m^2 vertically (0.46 N at 4 m/s sideways). It is
not fitted to a measured vehicle (0.46 N at 4 m/s where measured vehicles show 1.2-2 N,
and it follows a mass or inertia error); a per-axis quadratic
law, so a wind along a diagonal of the body pushes up to 29 % less than along an arm.
(:func:`inertia_box_drag` restates it for the tests.)

Turbulence. Dryden's model with the MIL-HDBK-1797 (MIL-F-8785C) low-altitude
intensities and scales, altitude h in feet:

    sigma_w = 0.1 W20,  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
    L_w = h,            L_u = L_v = h / (0.177 + 0.000823 h)^1.2,

W20 (the wind at 20 ft) 15 / 30 / 45 knots for light / moderate / severe, the
standard's meaning of the three words. The intensity follows the mean wind when
``turbulence = "mean_wind"``: MIL-F-8785C's mean wind at altitude is the log profile

    W(h) = W20 ln(h / z0) / ln(20 ft / z0),   z0 = 0.15 ft (Category C),

so a mean wind W at the Dryden altitude h gives W20 = W ln(20 ft / z0) / ln(h / z0)
(:func:`w20_from_mean_wind`; 4 m/s at 5 m: W20 = 4.17 m/s, 8.1 kt, sigma_u 0.81 m/s
where "light" would give 1.50 m/s); or W20 is given (``w20_mps``). With V
the speed through the frozen field, the one-sided spectra over omega [rad/s]:

    Phi_u(w) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u w / V)^2)
    Phi_v(w) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2

(Phi_w as Phi_v with w's scale). u lies along the mean wind, v across it, w up.
The shaping filters are discretised *exactly* at a step h (the control period): u is an
Ornstein-Uhlenbeck process, u_{k+1} = a u_k + sigma_u sqrt(1 - a^2) n_k with
a = exp(-h V / L_u); v and w are the two-state filter
(1 + sqrt(3) tau s) / (1 + tau s)^2, tau = L / V, with x_{k+1} = A_d x_k + chol(Q_d) n_k,
A_d = expm(A h) and Q_d from Van Loan's exponential, scaled so the stationary
variance is sigma^2. So the sampled sequence has exactly the Dryden
autocovariance at the sample times, whatever the step.

Gusts: ``(V_m / 2) (1 - cos(2 pi (t - t0) / T))`` over [t0, t0 + T], horizontal: the
discrete 1-cosine gust of CS-25.341(a) (EASA certification specifications for large
aeroplanes; MIL-F-8785C 3.7.4), its gradient distance given here as a duration.

Units SI; world frame z up; directions in degrees clockwise from north (+y).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy.linalg import cholesky, expm, solve_continuous_lyapunov

from quadbug_mj.disturbances.settings import Gust, WindSettings

__all__ = ["KNOT_MPS", "W20_KNOTS", "FOOT_M", "w20_from_mean_wind", "mean_wind_at", "dryden_parameters",
           "turbulence_parameters", "dryden_psd", "DrydenTurbulence",
           "wind_vector", "gust_speed", "WindField", "inertia_box_half_sizes", "inertia_box_drag"]

KNOT_MPS = 0.514444
FOOT_M = 0.3048
#: W20 of MIL-HDBK-1797's low-altitude model, knots.
W20_KNOTS = {"none": 0.0, "light": 15.0, "moderate": 30.0, "severe": 45.0}


def wind_vector(speed_mps: float, from_deg: float) -> np.ndarray:
    """World-frame velocity of a wind blowing *from* ``from_deg`` (clockwise from +y)."""
    a = math.radians(from_deg)
    return np.array([-speed_mps * math.sin(a), -speed_mps * math.cos(a), 0.0])


def w20_from_mean_wind(speed_mps: float, altitude_m: float, roughness_m: float) -> float:
    """W20 [m/s] whose log profile (module doc) gives ``speed_mps`` at ``altitude_m``
    over a surface of roughness z0 = ``roughness_m``; ValueError below z0."""
    if not altitude_m > roughness_m:
        raise ValueError(f"the mean wind's altitude {altitude_m:g} m is not above the surface "
                         f"roughness z0 = {roughness_m:g} m: fly higher or give wind.w20_mps")
    return speed_mps * math.log(20.0 * FOOT_M / roughness_m) / math.log(altitude_m / roughness_m)


def mean_wind_at(w20_mps: float, altitude_m: float, roughness_m: float) -> float:
    """The log profile's mean wind [m/s] at ``altitude_m`` for a wind W20 at 20 ft."""
    return w20_mps * math.log(altitude_m / roughness_m) / math.log(20.0 * FOOT_M / roughness_m)


def dryden_parameters(level: str | float, altitude_m: float) -> dict[str, float]:
    """sigma_u, sigma_v, sigma_w [m/s] and L_u, L_v, L_w [m] (module doc), MIL-HDBK-1797
    low altitude, for a named level (none, light, moderate, severe) or a W20 in m/s.
    The model holds from 10 ft (3.05 m) to 1000 ft: h is clamped to it."""
    if isinstance(level, str):
        if level not in W20_KNOTS:
            raise ValueError(f"turbulence level {level!r} is unknown: choose one of {', '.join(W20_KNOTS)}")
        w20 = W20_KNOTS[level] * KNOT_MPS
    else:
        w20 = float(level)
    h_ft = min(max(altitude_m / FOOT_M, 10.0), 1000.0)
    k = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / k ** 0.4
    l_uv = h_ft / k ** 1.2 * FOOT_M
    return {"sigma_u_mps": sigma_uv, "sigma_v_mps": sigma_uv, "sigma_w_mps": sigma_w,
            "L_u_m": l_uv, "L_v_m": l_uv, "L_w_m": h_ft * FOOT_M, "w20_mps": w20}


def turbulence_parameters(settings: WindSettings, altitude_m: float) -> dict[str, float]:
    """Dryden's parameters (:func:`dryden_parameters`) of a wind's settings at the
    mission's altitude (``settings.altitude_m`` when given): W20 given, from the mean
    wind (``turbulence = "mean_wind"``) or the named level's."""
    h = settings.altitude_m if settings.altitude_m is not None else altitude_m
    if settings.w20_mps is not None:
        w20: str | float = settings.w20_mps
    elif settings.turbulence == "mean_wind":
        w20 = w20_from_mean_wind(settings.speed_mps, h, settings.roughness_m)
    else:
        w20 = settings.turbulence
    return dryden_parameters(w20, h)


def dryden_psd(omega: np.ndarray, sigma: float, length_m: float, airspeed_mps: float,
               longitudinal: bool) -> np.ndarray:
    """The Dryden one-sided spectrum over omega [rad/s] (module doc); integrates to sigma^2."""
    a = length_m * np.asarray(omega, float) / airspeed_mps
    if longitudinal:
        return sigma ** 2 * (2 * length_m / (math.pi * airspeed_mps)) / (1 + a * a)
    return sigma ** 2 * (length_m / (math.pi * airspeed_mps)) * (1 + 3 * a * a) / (1 + a * a) ** 2


def _two_state_filter(tau: float, sigma: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_d, chol(Q_d), C) of (1 + sqrt(3) tau s) / (1 + tau s)^2 driven by white noise,
    scaled so that the stationary output variance is sigma^2 (module doc)."""
    a = np.array([[0.0, 1.0], [-1.0 / tau ** 2, -2.0 / tau]])
    b = np.array([[0.0], [1.0]])  # pragma: no mutate (q below rescales the noise to sigma^2: b's scale cancels)
    c = np.array([1.0 / tau ** 2, math.sqrt(3.0) / tau])
    p = solve_continuous_lyapunov(a, -b @ b.T)      # unit-intensity noise
    q = sigma ** 2 / float(c @ p @ c)               # intensity for variance sigma^2
    # Van Loan: expm([[-A, BqB'], [0, A']] h) = [[., G], [0, F']], Q_d = F G
    m = np.zeros((4, 4))
    m[:2, :2], m[:2, 2:], m[2:, 2:] = -a, q * (b @ b.T), a.T
    e = expm(m * h)
    ad = e[2:, 2:].T
    qd = ad @ e[:2, 2:]
    qd = 0.5 * (qd + qd.T)
    return ad, cholesky(qd, lower=True), c


class DrydenTurbulence:
    """Dryden turbulence (u, v, w) sampled every ``step_s``, exactly (module doc).

    Args:
        sigmas_mps, lengths_m: (sigma_u, sigma_v, sigma_w) and (L_u, L_v, L_w).
        airspeed_mps: V.
        step_s: the sample step (the physics timestep).
        rng: the flight's turbulence generator. Each step draws 5 normals
            (u: 1, v: 2, w: 2); the first sample is drawn from the stationary law.
    """

    def __init__(self, sigmas_mps, lengths_m, airspeed_mps: float, step_s: float,
                 rng: np.random.Generator) -> None:
        self.sigmas = tuple(float(s) for s in sigmas_mps)
        self.lengths = tuple(float(v) for v in lengths_m)
        self.airspeed_mps, self.step_s, self.rng = float(airspeed_mps), float(step_s), rng
        su, sv, sw = self.sigmas
        lu, lv, lw = self.lengths
        self._a_u = math.exp(-step_s * airspeed_mps / lu)
        self._b_u = su * math.sqrt(1.0 - self._a_u ** 2)
        self._v = _two_state_filter(lv / airspeed_mps, sv, step_s)
        self._w = _two_state_filter(lw / airspeed_mps, sw, step_s)
        # stationary start: u ~ N(0, su^2); the filter states from their covariance
        n = rng.standard_normal(5)
        self._u = su * n[0]
        self._xv = self._stationary_chol(self._v) @ n[1:3]
        self._xw = self._stationary_chol(self._w) @ n[3:5]

    @staticmethod
    def _stationary_chol(f) -> np.ndarray:
        ad, lq, _ = f
        p = _discrete_lyapunov(ad, lq @ lq.T)
        return cholesky(p + 1e-15 * np.eye(2), lower=True)

    def current(self) -> tuple[float, float, float]:
        """(u, v, w) now [m/s]."""
        return (self._u, float(self._v[2] @ self._xv), float(self._w[2] @ self._xw))

    def sample(self, n_steps: int) -> np.ndarray:
        """(n_steps, 3): (u, v, w) [m/s] over the next ``n_steps`` steps (the state advances;
        compiled: a flight draws its turbulence in blocks). Each step draws 5 normals."""
        noise = self.rng.standard_normal((n_steps, 5))
        out = np.empty((n_steps, 3))
        state = np.array([self._u, *self._xv, *self._xw])
        _dryden_block(self._a_u, self._b_u, self._v[0], self._v[1], self._v[2],
                      self._w[0], self._w[1], self._w[2], state, noise, out)
        self._u, self._xv, self._xw = float(state[0]), state[1:3].copy(), state[3:5].copy()
        return out


@numba.njit(cache=True)
def _dryden_block(au, bu, av, lv, cv, aw, lw, cw, state, noise, out):  # pragma: no cover - compiled
    u, v0, v1, w0, w1 = state[0], state[1], state[2], state[3], state[4]
    for k in range(noise.shape[0]):
        n = noise[k]
        u = au * u + bu * n[0]
        v0, v1 = (av[0, 0] * v0 + av[0, 1] * v1 + lv[0, 0] * n[1] + lv[0, 1] * n[2],
                  av[1, 0] * v0 + av[1, 1] * v1 + lv[1, 0] * n[1] + lv[1, 1] * n[2])
        w0, w1 = (aw[0, 0] * w0 + aw[0, 1] * w1 + lw[0, 0] * n[3] + lw[0, 1] * n[4],
                  aw[1, 0] * w0 + aw[1, 1] * w1 + lw[1, 0] * n[3] + lw[1, 1] * n[4])
        out[k, 0] = u
        out[k, 1] = cv[0] * v0 + cv[1] * v1
        out[k, 2] = cw[0] * w0 + cw[1] * w1
    state[0], state[1], state[2], state[3], state[4] = u, v0, v1, w0, w1


def _discrete_lyapunov(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    from scipy.linalg import solve_discrete_lyapunov

    return solve_discrete_lyapunov(a, q)


def gust_speed(gust: Gust, time_s: float) -> float:
    """Speed of a 1-cosine gust at ``time_s`` (0 outside it)."""
    s = (time_s - gust.start_s) / gust.duration_s
    if s < 0.0 or s > 1.0:
        return 0.0
    return 0.5 * gust.speed_mps * (1.0 - math.cos(2.0 * math.pi * s))


class WindField:
    """The air's world velocity over time: mean + Dryden + gusts (module doc).

    ``velocity(time_s)`` is called once per step h (the control period), in
    order: step i at time i h. Turbulence is drawn in blocks of :attr:`BLOCK_STEPS` steps (the
    draws, and so the wind, do not depend on the flight).
    """

    def __init__(self, settings: WindSettings, *, altitude_m: float, step_s: float,
                 rng: np.random.Generator) -> None:
        self.settings = settings
        self.mean_mps = wind_vector(settings.speed_mps, settings.from_deg)
        a = math.radians(settings.from_deg)
        self._along = np.array([-math.sin(a), -math.cos(a), 0.0])   # where the mean wind blows to
        self._across = np.array([-self._along[1], self._along[0], 0.0])  # z x along
        h = settings.altitude_m if settings.altitude_m is not None else altitude_m
        self.airspeed_mps = (settings.airspeed_mps if settings.airspeed_mps is not None
                             else max(1.0, settings.speed_mps + 1.0))
        self.dryden = turbulence_parameters(settings, altitude_m)
        self.dryden_altitude_m = h
        self.turbulence = None
        if self.dryden["sigma_w_mps"] > 0:
            d = self.dryden
            self.turbulence = DrydenTurbulence(
                (d["sigma_u_mps"], d["sigma_v_mps"], d["sigma_w_mps"]),
                (d["L_u_m"], d["L_v_m"], d["L_w_m"]), self.airspeed_mps, step_s, rng)
        self._gusts = [(g, wind_vector(1.0, settings.from_deg if g.from_deg is None else g.from_deg))
                       for g in settings.gusts]
        self.step_s = float(step_s)
        self._block = np.empty((0, 3))
        self._block_start = 0
        self._i = 0

    def _fill(self, first: int) -> None:
        """The world wind of steps first .. first + BLOCK - 1 (mean + Dryden + gusts)."""
        n = self.BLOCK_STEPS
        v = np.tile(self.mean_mps, (n, 1))
        if self.turbulence is not None:
            t = self.turbulence.sample(n)
            v += t[:, :1] * self._along + t[:, 1:2] * self._across
            v[:, 2] += t[:, 2]
        times = (first + np.arange(n)) * self.step_s
        for g, e in self._gusts:
            s = (times - g.start_s) / g.duration_s
            inside = (s >= 0) & (s <= 1)
            v[inside] += (0.5 * g.speed_mps * (1.0 - np.cos(2.0 * np.pi * s[inside])))[:, None] * e
        self._block, self._block_start = v, first

    #: steps drawn at once (20 s at 20 ms)
    BLOCK_STEPS = 1000

    def velocity(self, time_s: float) -> np.ndarray:
        """The air's world velocity over the next step (steps are taken in order,
        the i-th at time i h; ``time_s`` is that time, kept for the record)."""
        i = self._i - self._block_start
        if i >= len(self._block):
            self._fill(self._i)
            i = 0
        self._i += 1
        return self._block[i]

    def effective(self) -> dict[str, float]:
        """The derived figures a result records (Dryden's sigmas, scales, V, h)."""
        return {**self.dryden, "airspeed_mps": self.airspeed_mps, "altitude_m": self.dryden_altitude_m,
                "mean_wind_mps": self.mean_mps.tolist()}


def inertia_box_half_sizes(mass_kg: float, inertia_kgm2) -> np.ndarray:
    """Half-sizes of the box with the body's mass and principal inertia (module doc)."""
    i = np.asarray(inertia_kgm2, float)
    return np.sqrt(np.maximum(1.5 / mass_kg * (i.sum() - 2.0 * i), 0.0))


def inertia_box_drag(relative_air_body_mps, mass_kg: float, inertia_kgm2, density_kgpm3: float,
                     viscosity_pas: float) -> np.ndarray:
    """Body-frame force [N] of MuJoCo's inertia-box fluid model for the air's velocity
    relative to the body, in the body frame (module doc's formula)."""
    v = np.asarray(relative_air_body_mps, float)
    r = inertia_box_half_sizes(mass_kg, inertia_kgm2)
    area = np.array([r[1] * r[2], r[0] * r[2], r[0] * r[1]])
    return 2.0 * density_kgpm3 * area * np.abs(v) * v + 6.0 * math.pi * viscosity_pas * r.mean() * v
