"""The video of a disturbed flight shows the wind (an arrow) and the estimate beside
the truth (issue 9), in their exact colours, and a calm flight shows neither."""

from __future__ import annotations

import numpy as np
import pytest

from quadbug_mj.outputs.gl_backend import configure_gl_backend

configure_gl_backend()

from quadbug_mj.disturbances import DisturbanceSettings, PositionFixSettings, WindSettings  # noqa: E402
from quadbug_mj.sim.dynamics import X, Y  # noqa: E402
from quadbug_mj.mission.assembly import MissionSettings, prepare_mission  # noqa: E402
from quadbug_mj.outputs.render import (ESTIMATE_RGBA, WIND_ARROW_M_PER_MPS, WIND_RGBA,  # noqa: E402
                               FlightRenderer, VideoSettings)


def _exact(img, rgba):
    return np.all(img == np.round(np.asarray(rgba[:3]) * 255).astype(np.uint8), axis=-1)


def _flight(disturbances):
    m = prepare_mission("paper-2", MissionSettings(max_time_s=1.0, disturbances=disturbances))
    return m, m.fly()


def test_wind_arrow_and_estimate_in_the_top_view():
    ds = DisturbanceSettings(seed=2, wind=WindSettings(speed_mps=4.0, from_deg=270.0),
                             position_fix=PositionFixSettings(noise_m=0.02))
    mission, result = _flight(ds)
    calm_mission, calm = _flight(None)
    k = len(result.times_s) - 1
    with FlightRenderer(result, mission.world, VideoSettings(progress=False)) as fr:
        img = fr.frame(k)
        top = img[:, fr.half_width:]
        scale = fr.height / fr._top_fovy
        est_px = fr._top_px(result.extra["disturbance_series"]["estimate"][k, [X, Y]])[0]
        base = np.array([0.18 * fr.half_width, 0.18 * fr.height])
    with FlightRenderer(calm, calm_mission.world, VideoSettings(progress=False)) as fr:
        calm_img = fr.frame(k)
    # the estimate's dot, where the estimate is (within a pixel of rounding)
    c, r = np.rint(est_px).astype(int)
    assert _exact(top[r - 1:r + 2, c - 1:c + 2], ESTIMATE_RGBA).any()
    # the arrow: from its base towards +x (a westerly wind), 4 m/s x 0.5 m per m/s long
    blue = _exact(top, WIND_RGBA)
    rows, cols = np.nonzero(blue)
    assert blue.sum() > 20
    length_px = 4.0 * WIND_ARROW_M_PER_MPS * scale
    assert cols.max() == pytest.approx(base[0] + length_px, abs=3)
    assert abs(rows.mean() - base[1]) < 3 and cols.min() >= base[0] - 4
    assert not _exact(calm_img, WIND_RGBA).any()
