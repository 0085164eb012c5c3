"""What a first run costs, and what every later one does (issue 13, item 3).

The compiled kernels (numba, ``cache=True``) are compiled at their first call
and written to numba's cache: beside the package's sources when that folder is
writable (an editable install, a virtual environment), else numba's user-wide
cache folder. Every later process loads them from there.

This script runs ``quadbug fly paper-2 --no-video`` (the Quick start's flight,
without its video) in fresh processes: first with an empty cache folder
(``NUMBA_CACHE_DIR`` pointed at a new temporary folder: what a fresh install
pays), then twice with that folder filled. It prints each run's wall time and
CPU time (user + system, from the child's resource usage) and the cache size.
The difference between the first run's CPU time and a cached one is the
compile cost.

    OPENBLAS_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_startup.py
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(cache: Path, out: Path) -> tuple[float, float]:
    """(wall s, CPU s) of one ``quadbug fly paper-2 --no-video`` in a new process."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), OPENBLAS_NUM_THREADS="1")
    env.setdefault("MUJOCO_GL", "egl")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "quadbug_mj", "fly", "paper-2", "--no-video", "--out", str(out)],
                          env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"quadbug fly failed (exit {proc.returncode}):\n{proc.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    root = Path(tempfile.mkdtemp(prefix="quadbug-startup-"))
    try:
        cache = root / "numba-cache"
        first = run(cache, root / "o1")
        size = sum(p.stat().st_size for p in cache.rglob("*") if p.is_file())
        cached = [run(cache, root / f"o{i}") for i in (2, 3)]
        print(f"first run (empty kernel cache): wall {first[0]:.1f} s, CPU {first[1]:.1f} s")
        for i, (w, c) in enumerate(cached, 1):
            print(f"cached run {i}: wall {w:.1f} s, CPU {c:.1f} s")
        best = min(c for _, c in cached)
        print(f"compile cost paid once: {first[1] - best:.1f} s CPU; cache {size / 1e6:.1f} MB "
              f"in {sum(1 for _ in cache.rglob('*.nbc'))} compiled kernels")
        print(f"(load: {os.getloadavg()[0]:.2f}; on a busy machine the wall times stretch, the CPU times less)")
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
