"""Mesh obstacles: CoACD decomposition time (cold and cached), its fidelity, and the
real-time factor of a flight among mesh obstacles without video.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_meshes.py``

* Decomposition of ``models/meshes/u_building.stl``: cold (a copy in a fresh temporary
  folder, so nothing is cached) and cached (the same call again: a SHA-256 of the file
  and one ``.npz`` read).
* Fidelity (:func:`quadbug_mj.maps.meshes.decomposition_fidelity`) at CoACD thresholds
  0.02, 0.05 (the default) and 0.2.
* Flights of ``models/maps/mesh-demo.xml`` (the U as a map mesh) with both planners,
  and of the same U built from three boxes (no meshes) for comparison; best of
  ``REPEATS`` real-time factors (simulated time / wall or process CPU time of
  ``Mission.fly``, the flight loop only; the median too, since this machine
  switches between a fast and a slow state and shares its two cores) and the time
  to prepare the mission (load, validate, compile, cached decomposition).
  Target: at least 50x real time on one core.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import shutil  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from quadbug_mj.maps.meshes import DecompositionSettings, decompose, decomposition_fidelity  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "models" / "meshes" / "u_building.stl"
DEMO = ROOT / "models" / "maps" / "mesh-demo.xml"
REPEATS = 5

# The U of mesh-demo.xml as three boxes (x 2..8, y 2.5..7.5; courtyard x 3.8..6.2, y 2.5..6.3)
BOXES_XML = (DEMO.read_text()
             .replace('<mesh name="u_building" file="../meshes/u_building.stl"/>', "")
             .replace('<geom name="u_building" type="mesh" mesh="u_building" material="obstacle" '
                      'pos="5 7.5 0" euler="0 0 180"/>',
                      '<geom name="base" type="box" material="obstacle" pos="5 6.9 5" size="3 0.6 5"/>'
                      '<geom name="arm_w" type="box" material="obstacle" pos="2.9 4.4 5" size="0.9 1.9 5"/>'
                      '<geom name="arm_e" type="box" material="obstacle" pos="7.1 4.4 5" size="0.9 1.9 5"/>'))


def time_decomposition() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / EXAMPLE.name
        shutil.copy(EXAMPLE, copy)
        t0 = time.perf_counter()
        parts = decompose(copy)
        cold = time.perf_counter() - t0
        t0 = time.perf_counter()
        decompose(copy)
        warm = time.perf_counter() - t0
    print(f"decomposition of {EXAMPLE.name}: {len(parts)} parts, cold {cold:.2f} s, cached {warm * 1e3:.1f} ms")


def fidelity() -> None:
    print("fidelity (threshold: parts, sum-of-parts volume / volume, union volume / volume, IoU, "
          "excess m, deficit m, time s)")
    for threshold in (0.02, 0.05, 0.2):
        with tempfile.TemporaryDirectory() as tmp:
            copy = Path(tmp) / EXAMPLE.name
            shutil.copy(EXAMPLE, copy)
            settings = DecompositionSettings(threshold=threshold)
            t0 = time.perf_counter()
            decompose(copy, settings)
            dt = time.perf_counter() - t0
            f = decomposition_fidelity(copy, settings)
        print(f"  {threshold:4.2f}: {f['parts']:.0f} parts, {f['volume_ratio']:.4f}, "
              f"{f['union_volume_ratio']:.3f}, {f['iou']:.4f}, {f['excess_m']:.4f}, {f['deficit_m']:.5f}, {dt:.2f}")


def flights(label: str, source) -> None:
    for planner in ("bug2", "online-bug2"):
        walls, cpus, prep = [], [], []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            mission = prepare_mission(source, MissionSettings(planner=planner))
            prep.append(time.perf_counter() - t0)
            t0, c0 = time.perf_counter(), time.process_time()
            r = mission.fly()
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        sim = r.times_s[-1]
        print(f"  {label:11s} {planner:12s} {r.outcome.value:8s} contacts {r.contacts} sim {sim:5.1f} s  "
              f"RTF wall best {sim / min(walls):5.1f}x median {sim / sorted(walls)[REPEATS // 2]:5.1f}x, "
              f"CPU best {sim / min(cpus):5.1f}x  prepare {min(prep) * 1e3:4.0f} ms")


def main() -> None:
    time_decomposition()
    fidelity()
    decompose(EXAMPLE)  # warm the example's own cache for the flights
    print("flights without video (one core):")
    flights("mesh U", DEMO)
    with tempfile.TemporaryDirectory() as tmp:
        boxes = Path(tmp) / "boxes.xml"
        boxes.write_text(BOXES_XML)
        flights("three boxes", boxes)


if __name__ == "__main__":
    main()
