"""Sensor faults: the infrared ring, the position fix, the IMU's noise.

Infrared (:class:`InfraredFaultModel`), applied to each planar reading d of a
:class:`~quadbug_mj.planning.scan.RangeScan` every control period, in this order:

1. a reading whose obstacle is nearer than ``min_range_m`` is lost;
2. a hit gets Gaussian noise, sigma = noise_m + noise_per_m * d (a reading is
   never below 0; one pushed beyond the range reads "nothing in range");
3. with probability ``dropout`` a reading is lost;
4. a stuck sensor repeats, from its time on, the reading it gave last before it.

A lost reading reads "nothing in range" (``inf``), the dangerous failure: the
planner then believes the way is free. Each period draws 32 normals and 32
uniforms whatever the readings are, so the stream of draws never depends on the
map.

Position fix (:class:`PositionFix`): every ``round(50 Hz / rate_hz)`` periods, the
true position ``latency`` periods ago plus white noise N(0, noise_m^2) and a bias
b_{k+1} = b_k + bias_walk sqrt(Ts) N(0, 1) on each axis.

IMU (:class:`ImuNoise`): white noise added to MuJoCo's accelerometer and gyro.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..planning.scan import RangeScan
from .settings import ImuSettings, InfraredFaults, PositionFixSettings

__all__ = ["InfraredFaultModel", "PositionFix", "ImuNoise"]


class InfraredFaultModel:
    """The infrared faults of one flight (module doc)."""

    def __init__(self, settings: InfraredFaults, n_sensors: int, rng: np.random.Generator) -> None:
        for index, _ in settings.stuck:
            if index >= n_sensors:
                raise ValueError(f"infrared.stuck sensor {index} does not exist: the ring has "
                                 f"{n_sensors} sensors (0-{n_sensors - 1})")
        self.settings, self.rng, self.n = settings, rng, n_sensors
        self._stuck = sorted(settings.stuck, key=lambda s: s[1])
        self._held = np.full(n_sensors, np.inf)
        self._stuck_mask = np.zeros(n_sensors, bool)
        self._last = np.full(n_sensors, np.inf)

    def apply(self, time_s: float, distances_m: np.ndarray, range_m: float) -> np.ndarray:
        """The faulty readings (a new array) for the exact ones at ``time_s``."""
        s = self.settings
        noise = self.rng.standard_normal(self.n)
        lost = self.rng.random(self.n) < s.dropout
        d = np.array(distances_m, float)
        hit = np.isfinite(d)
        if s.min_range_m > 0:
            d[hit & (d < s.min_range_m)] = np.inf
            hit = np.isfinite(d)
        if s.noise_m > 0 or s.noise_per_m > 0:
            sigma = s.noise_m + s.noise_per_m * np.where(hit, d, 0.0)
            d = np.where(hit, np.maximum(d + sigma * noise, 0.0), d)
            d[d >= range_m] = np.inf
        d[lost] = np.inf
        for index, t in self._stuck:
            if time_s >= t and not self._stuck_mask[index]:
                self._stuck_mask[index] = True
                self._held[index] = self._last[index]
        self._last = d.copy()
        d[self._stuck_mask] = self._held[self._stuck_mask]
        return d

    def apply_scan(self, time_s: float, scan: RangeScan) -> RangeScan:
        return RangeScan(origins_xy=scan.origins_xy, directions_xy=scan.directions_xy,
                         distances_m=self.apply(time_s, scan.distances_m, scan.range_m),
                         range_m=scan.range_m)


class PositionFix:
    """The position fix of one flight (module doc).

    ``measure(k, true_xyz)`` is called every control period k with the true position
    then; it returns the fix that arrives now (a position, with the period it
    measures) or None.
    """

    def __init__(self, settings: PositionFixSettings, sample_time_s: float,
                 rng: np.random.Generator) -> None:
        self.settings, self.rng = settings, rng
        self.every = max(1, int(round(1.0 / (settings.rate_hz * sample_time_s))))
        self.delay_steps = int(round(settings.latency_s / sample_time_s))
        self.sample_time_s = sample_time_s
        self._bias = np.zeros(3)
        self._truth: deque[np.ndarray] = deque(maxlen=self.delay_steps + 1)
        self._walk = settings.bias_walk_mps05 * math.sqrt(sample_time_s)

    @property
    def effective_rate_hz(self) -> float:
        return 1.0 / (self.every * self.sample_time_s)

    @property
    def effective_latency_s(self) -> float:
        return self.delay_steps * self.sample_time_s

    def measure(self, k: int, true_xyz: np.ndarray) -> tuple[int, np.ndarray] | None:
        s = self.settings
        n = self.rng.standard_normal(6)       # fixed draws a period: noise 3, bias walk 3
        self._bias += self._walk * n[3:]
        self._truth.append(np.array(true_xyz, float))
        measured_k = k - self.delay_steps
        if measured_k < 0 or measured_k % self.every:
            return None
        return measured_k, self._truth[0] + self._bias + s.noise_m * n[:3]


class ImuNoise:
    """White noise on the accelerometer and gyro readings (module doc)."""

    def __init__(self, settings: ImuSettings, rng: np.random.Generator) -> None:
        self.settings, self.rng = settings, rng

    def apply(self, accel_mps2: np.ndarray, gyro_radps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.rng.standard_normal(6)
        s = self.settings
        return (np.asarray(accel_mps2, float) + s.accel_noise_mps2 * n[:3],
                np.asarray(gyro_radps, float) + s.gyro_noise_radps * n[3:])
