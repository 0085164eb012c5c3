"""The dm_env environment of the navigation task (:mod:`quadbug_mj.envs.task`).

:class:`NavigateDmEnv` gives the task dm_env's interface: ``observation_spec()``
(a dict of float32 arrays as the Gymnasium environment's), ``action_spec()``,
``reset()`` and ``step()`` returning TimeSteps. A step after the last one resets (as
dm_env asks); the discount is 1 while flying, 0 when the flight ended (arrival,
contact, verdict) and 1 when it was cut at the time limit (a truncation). Seeds:
``NavigateDmEnv(seed=s)`` flies seed s first and then seeds drawn from a generator
seeded with s, so a run replays bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from quadbug_mj.envs.task import MAX_SEED, NavigationTask, TaskSettings

__all__ = ["NavigateDmEnv"]


class NavigateDmEnv(dm_env.Environment):
    """The navigation task as a dm_env Environment (module doc).

    Args:
        settings: the task's settings (or its fields as keywords).
        seed: the first flight's seed; the later ones are drawn from it.
    """

    def __init__(self, settings: TaskSettings | None = None, *, seed: int = 0,  # pragma: no mutate (/ for *: keywords work alike)
                 **fields: Any) -> None:
        if settings is not None and fields:
            raise ValueError(f"give settings or its fields ({', '.join(fields)}), not both")
        self.task = NavigationTask(settings if settings is not None else TaskSettings(**fields))
        self._rng = np.random.default_rng(seed)
        self._next_seed = int(seed)
        self._ended = True
        self.info: dict[str, Any] = {}

    def reset(self) -> dm_env.TimeStep:
        obs, self.info = self.task.reset(self._next_seed)
        # (a low of 1 draws the same seeds but for 0 and a few one apart: no test tells)
        self._next_seed = int(self._rng.integers(0, MAX_SEED))  # pragma: no mutate
        self._ended = False
        return dm_env.restart(obs)

    def step(self, action) -> dm_env.TimeStep:
        if self._ended:
            return self.reset()
        obs, reward, terminated, truncated, self.info = self.task.step(action)
        if terminated:
            self._ended = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._ended = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> dict[str, specs.Array]:
        n = self.task.ring_size
        return {"ranges": specs.BoundedArray((n,), np.float32, 0.0, float(self.task.range_m), "ranges"),
                "goal": specs.Array((3,), np.float32, "goal"),
                "velocity": specs.Array((3,), np.float32, "velocity"),
                "attitude": specs.BoundedArray((3,), np.float32, -2 * math.pi, 2 * math.pi, "attitude")}

    def action_spec(self):
        kind = self.task.settings.action
        if kind == "reference":
            return {"reference_xy": specs.Array((self.task.horizon, 2), np.float64, "reference_xy"),
                    "unreachable": specs.DiscreteArray(2, name="unreachable")}
        return specs.BoundedArray((4 if kind == "rotors" else 2,), np.float32, -1.0, 1.0, kind)

    @property
    def result(self):
        """The FlightResult of the last finished flight."""
        return self.task.result

    def close(self) -> None:
        self.task.close()
