"""``quadbug list``: the built-in maps with their start, goal, sensor range and follow side."""

from __future__ import annotations

import argparse

from quadbug_mj.cli.common import one_line
from quadbug_mj.errors import MapError

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    lst = sub.add_parser("list", help="the built-in maps with start, goal and sensor range",
                         description="List the built-in maps (models/maps/).")
    lst.set_defaults(func=run, no_video=True)
    return lst


def run(args) -> int:
    from quadbug_mj.maps.loading import builtin_maps, load_map

    def fmt(v):
        return "-" if v is None else "(" + ", ".join(f"{x:g}" for x in v) + ")"

    print(f"{'map':10s} {'start [m]':16s} {'goal [m]':16s} {'range [m]':9s} {'follow':7s} file")
    status = 0
    for name, path in builtin_maps().items():
        try:
            spec = load_map(name)
        except MapError as exc:
            print(f"{name:10s} unusable: {one_line(exc)}")
            status = 1
            continue
        rng = "-" if spec.sensor_range_m is None else f"{spec.sensor_range_m:g}"
        follow = getattr(spec, "follow", None) or "-"
        print(f"{name:10s} {fmt(spec.start_xyz):16s} {fmt(spec.goal_xyz):16s} {rng:9s} {follow:7s} {path}")
    return status



