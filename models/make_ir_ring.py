"""Write the infrared ring's cone rays into models/quadrotor.xml.

    python models/make_ir_ring.py

The ring is defined by the custom numerics of the vehicle file itself
(``ir_sensor_count``, ``ir_ring_radius``, ``ir_cone_half_angle`` in degrees,
``ir_rays_per_cone``, ``ir_range``): this script reads them and rewrites the
block between the ``BEGIN/END IR RING`` markers (sites, then rangefinders), so
the numbers and the rays cannot drift apart (tests/test_sensing_cones.py checks
the compiled model against the numerics).

Sensor ``i`` (``irNN``) points along ``2 pi i / n`` from +x; its axis ray keeps
the paper's single-ray site ``irNN``; the other rays of its cone, ``irNN_rK``
(K = 1 .. rays - 1), leave the same point at ``linspace(-h, h, rays)`` from the
axis (the axis itself excluded), ``h`` the cone half-angle. The axis
rangefinders come first in the sensor list (so the paper's ring is
``sensor 0..n-1``), the cone rays after them.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
VEHICLE = HERE / "quadrotor.xml"


def _numeric(text: str, name: str) -> float:
    m = re.search(rf'<numeric name="{name}" data="([^"]+)"', text)
    if m is None:
        raise SystemExit(f"{VEHICLE}: no <numeric name=\"{name}\"> in <custom>")
    return float(m.group(1))


def ray_offsets_deg(half_angle_deg: float, rays: int) -> list[float]:
    """Angles of a cone's rays from its axis [deg], axis (0) first."""
    if rays == 1:
        return [0.0]
    step = 2.0 * half_angle_deg / (rays - 1)
    offs = [-half_angle_deg + k * step for k in range(rays)]
    return [0.0] + [o for o in offs if abs(o) > 1e-9]


def main() -> None:
    text = VEHICLE.read_text()
    n = int(_numeric(text, "ir_sensor_count"))
    radius = _numeric(text, "ir_ring_radius")
    half = _numeric(text, "ir_cone_half_angle")
    rays = int(_numeric(text, "ir_rays_per_cone"))
    rng = _numeric(text, "ir_range")
    sites, sensors = [], []
    for i in range(n):
        a = 2.0 * math.pi * i / n
        pos = f"{radius * math.cos(a):.9g} {radius * math.sin(a):.9g} 0"
        for k, off in enumerate(ray_offsets_deg(half, rays)):
            b = a + math.radians(off)
            name = f"ir{i:02d}" if k == 0 else f"ir{i:02d}_r{k}"
            zaxis = f"{math.cos(b):.12g} {math.sin(b):.12g} 0"
            cls = "ir" if k == 0 else "ir_ray"
            sites.append(f'      <site name="{name}" pos="{pos}" zaxis="{zaxis}" class="{cls}"/>')
            sensors.append((k, f'    <rangefinder name="{name}" site="{name}" cutoff="{rng:g}"/>'))
    axis = [s for k, s in sensors if k == 0]
    cone = [s for k, s in sensors if k != 0]
    site_block = "\n".join(sites)
    sensor_block = "\n".join(axis + cone)
    text = re.sub(r"(<!-- BEGIN IR RING SITES -->\n).*?(\n\s*<!-- END IR RING SITES -->)",
                  lambda m: m.group(1) + site_block + m.group(2), text, flags=re.S)
    text = re.sub(r"(<!-- BEGIN IR RING SENSORS -->\n).*?(\n\s*<!-- END IR RING SENSORS -->)",
                  lambda m: m.group(1) + sensor_block + m.group(2), text, flags=re.S)
    VEHICLE.write_text(text)
    print(f"{VEHICLE.name}: {n} sensors x {rays} rays (half-angle {half:g} deg), {n * rays} rangefinders")


if __name__ == "__main__":
    main()
