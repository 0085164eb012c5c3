"""Environment steps per second: one environment, and 4 vectorised on the machine's cores.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_envs.py [--steps N]``

One step is one control period (20 ms of flight). The single environment flies
``quadbug/Navigate-v0`` (mixed families, calm world, the default constrained
controller) without rendering: random velocity commands (seeded) on one map of each
family, and Bug2 as a policy (the "reference" action) over consecutive maps; resets
(a generated map composed and compiled) are timed apart. The vector environments
(Sync, and Async: one process each, so on 2 cores two share a core) fly the same four
maps with the same commands. Prints steps/s (the target: 1500 single).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import time  # noqa: E402

import numpy as np  # noqa: E402
import gymnasium as gym  # noqa: E402

import quadbug_mj.envs  # noqa: E402,F401
from quadbug_mj.envs import PlannerPolicy  # noqa: E402


def single(steps: int, seeds: list[int]) -> float:
    """steps/s of one environment flying ``steps // len(seeds)`` periods of each seed
    with random velocity commands (seeded), one after the other; resets not timed."""
    env = gym.make("quadbug/Navigate-v0")
    rng = np.random.default_rng(0)
    per, flown, dt = steps // len(seeds), 0, 0.0
    for seed in seeds:
        env.reset(seed=seed)
        t = time.perf_counter()
        for _ in range(per):
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            flown += 1
            if term or trunc:
                break
        dt += time.perf_counter() - t
    env.close()
    return flown / dt


def planner_policy(steps: int) -> tuple[float, float, int]:
    """(steps/s, mean reset s, episodes) of Bug2 as a policy over consecutive maps."""
    env = gym.make("quadbug/Navigate-v0", action="reference")
    policy = PlannerPolicy("bug2")
    obs, info = env.reset(seed=100)
    resets, reset_s, fly_s, done = 1, 0.0, 0.0, 0
    t = time.perf_counter()
    while done < steps:
        obs, r, term, trunc, info = env.step(policy(obs, info))
        done += 1
        if term or trunc:
            fly_s += time.perf_counter() - t
            t = time.perf_counter()
            obs, info = env.reset()
            reset_s += time.perf_counter() - t
            resets += 1
            t = time.perf_counter()
    fly_s += time.perf_counter() - t
    env.close()
    return steps / fly_s, reset_s / max(resets - 1, 1), resets


def vectorised(steps: int, seeds: list[int], mode: str) -> float:
    """steps/s in all of a vector environment, one env a seed, random velocity commands."""
    n = len(seeds)
    envs = gym.make_vec("quadbug/Navigate-v0", num_envs=n, vectorization_mode=mode)
    envs.reset(seed=seeds)
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    for _ in range(steps // n):
        envs.step(rng.uniform(-1, 1, (n, 2)).astype(np.float32))
    dt = time.perf_counter() - t
    envs.close()
    return n * (steps // n) / dt


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=5000)
    args = p.parse_args()
    print(f"cores: {os.cpu_count()}, steps: {args.steps} (one step = one 20 ms control period)")
    seeds = [200, 201, 202, 203]  # one map of each family
    print(f"single, random velocity commands: {single(args.steps, seeds):7.0f} steps/s")
    rate, reset_s, resets = planner_policy(args.steps)
    print(f"single, Bug2 as a policy:         {rate:7.0f} steps/s ({resets} episodes, reset {reset_s * 1e3:.0f} ms)")
    for mode in ("sync", "async"):
        print(f"{mode} vector env of 4:           {vectorised(args.steps, seeds, mode):7.0f} steps/s in all "
              "(the same four maps and commands)")


if __name__ == "__main__":
    main()
