"""The first flight of a process compiles (or loads) every numba kernel before
its clock starts, so its reported real-time factor is the flight's own (issue
8: a fresh environment printed "3x real time").

Checked without timing anything: in a fresh interpreter (no kernel has a
compiled signature yet), the signatures every kernel has when the flight's
clock starts are all it ever gets during the flight.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

SCRIPT = r'''
import json, sys, time
import numba
from quadbug_mj.control import _kernels as control_kernels
from quadbug_mj.sim import _kernels, sensing
from quadbug_mj.mission import flight
from quadbug_mj.control.constrained import _qp_kernels
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission

def dispatchers():
    out = {}
    for mod in (_kernels, control_kernels, sensing, _qp_kernels):
        for name in dir(mod):
            f = getattr(mod, name)
            if isinstance(f, numba.core.registry.CPUDispatcher):
                out[f"{mod.__name__}.{name}"] = f
    return out

kernels = dispatchers()
at_start = {}
real = time.perf_counter
import sys
def clock():  # the first reading made by the flight loop itself is the flight's t0
    if not at_start and sys._getframe(1).f_code.co_name == "flight_periods":
        at_start.update({k: len(f.signatures) for k, f in kernels.items()})
    return real()

mission = prepare_mission("paper-2", MissionSettings(planner="online-bug2", max_time_s=6.0,
                                                     controller=sys.argv[1]))
before = {k: len(f.signatures) for k, f in kernels.items()}
flight.time.perf_counter = clock
result = mission.fly()
flight.time.perf_counter = real
after = {k: len(f.signatures) for k, f in kernels.items()}
print(json.dumps({"before": before, "at_start": at_start, "after": after,
                  "min_clearance": result.min_clearance_m}))
'''


@pytest.mark.parametrize("controller, kernel", [
    ("pfc", "quadbug_mj.control._kernels.pfc_kernel"),
    ("constrained", "quadbug_mj.control.constrained._qp_kernels.assemble_qp"),  # pfc_problem inlined in it
])
def test_every_kernel_is_compiled_before_the_clock_starts(controller, kernel):
    proc = subprocess.run([sys.executable, "-c", SCRIPT, controller], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout.strip().splitlines()[-1])
    used = {k for k, n in d["after"].items() if n}
    # the flight used the controller, state, controls, scan, contact and gate kernels ...
    for k in (kernel, "quadbug_mj.sim._kernels.free_joint_state_kernel", "quadbug_mj.sim._kernels.controls_kernel",
              "quadbug_mj.sim._kernels.contacts_kernel", "quadbug_mj.sim.sensing.ring_kernel",
              "quadbug_mj.sim.sensing.reach_kernel"):
        assert k in used, k
    assert d["min_clearance"] is not None  # it came near a wall: contacts were read
    # ... and none got a new signature (a compile) after the clock started
    assert {k: d["at_start"][k] for k in used} == {k: d["after"][k] for k in used}
