"""The boundary-following fan of planning/base.py against its closed form.

The module docstring (step 4) defines arc ``j`` in the frame (tangent, toward
the obstacle) as the points ``(sin(kappa s) / kappa, (1 - cos(kappa s)) / kappa)``
at ``s = k v_j Ts``, ``v_j = min(v, sqrt(a_lat / |kappa|))``, ``kappa`` = the fan's
curvatures over the standoff. The code evaluates it with ``sinc`` (exact at
kappa = 0); here it is written out with sin and cos, the kappa = 0 arc as the
straight line, and each arc is checked to be a circle of radius 1 / kappa.
Non-default settings (range 0.3 m, 0.7 m/s, a_lat 3 m/s^2, following right)
keep a factor of 1 from hiding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadbug_mj.planning import Bug2Planner, OnlineBug2Planner, PlannerSettings
from quadbug_mj.planning.follow import FAN_CURVATURE_TIMES_STANDOFF as _FAN_CURVATURE_TIMES_STANDOFF


@pytest.mark.parametrize("cls", [Bug2Planner, OnlineBug2Planner])
@pytest.mark.parametrize("follow", ["left", "right"])
@pytest.mark.parametrize("geometry", ["_nominal", "_tight_geometry"])
def test_fan_arcs_are_the_documented_circles(cls, follow, geometry):
    s = PlannerSettings(sensor_range_m=0.3, speed_mps=0.7, max_lateral_accel_mps2=3.0, follow=follow)
    planner = cls((0.0, 0.0), (8.0, 1.0), s)
    g = getattr(planner, geometry)
    if g is None:
        pytest.skip("no tight geometry with these settings")
    rho, v = g["_rho"], g["_v"]
    side = 1.0 if follow == "left" else -1.0  # "left": the obstacle on the right of the tangent
    k = np.arange(1, s.horizon_steps + 1)
    fan = g["_fan"]
    assert fan.shape == (len(_FAN_CURVATURE_TIMES_STANDOFF), s.horizon_steps)
    for j, c in enumerate(_FAN_CURVATURE_TIMES_STANDOFF):
        kappa = c / rho
        vj = min(v, math.sqrt(s.max_lateral_accel_mps2 / abs(kappa))) if kappa else v
        arc_s = k * vj * s.sample_time_s
        if kappa == 0.0:
            x, y = arc_s, np.zeros_like(arc_s)
        else:
            x, y = np.sin(kappa * arc_s) / kappa, (1.0 - np.cos(kappa * arc_s)) / kappa
        # toward the obstacle is -side in the world's left-positive imaginary axis
        expected = x - 1j * side * y
        np.testing.assert_allclose(fan[j], expected, rtol=0, atol=1e-12)  # round-off of sinc
        if kappa != 0.0:  # every point on the circle of radius 1/kappa about (0, -side/kappa)
            centre = -1j * side / kappa
            np.testing.assert_allclose(np.abs(fan[j] - centre), 1.0 / abs(kappa), rtol=1e-12)
        # successive points are one step of arc apart (chord <= arc, equal on the line)
        chords = np.abs(np.diff(np.r_[0.0, fan[j]]))
        assert np.all(chords <= vj * s.sample_time_s + 1e-12)
        assert np.all(chords >= vj * s.sample_time_s * math.cos(abs(kappa) * vj * s.sample_time_s) - 1e-12)
