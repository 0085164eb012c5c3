"""``quadbug truth MAP``: can the vehicle's disc reach the goal, and the shortest path."""

from __future__ import annotations

import argparse

from quadbug_mj.cli.common import usage

__all__ = ["add_parser", "run", "print_truth"]


def add_parser(sub) -> argparse.ArgumentParser:
    from quadbug_mj.maps.generators import MIN_CLEARANCE_M

    tr = sub.add_parser("truth", help="whether any map's goal is reachable, and the shortest path",
                        description="The geometric truth of a map: can a disc of the vehicle radius plus "
                                    "the clearance go from start to goal, and the length of the shortest "
                                    "such path (a visibility graph over the grown footprints).")
    tr.add_argument("map", metavar="MAP", help="a built-in map or an MJCF file")
    tr.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "Z"), help="default: the map's")
    tr.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "Z"), help="default: the map's")
    tr.add_argument("--clearance", type=float, default=MIN_CLEARANCE_M, dest="clearance_m", metavar="M",
                    help="clearance beyond the vehicle radius [m] (default: %(default)s)")
    tr.set_defaults(func=run, no_video=True)
    return tr


def print_truth(spec, truth, clearance_m: float, prefix: str = "") -> None:
    from quadbug_mj.maps.generators.truth import MARGINAL_BAND_M

    s, g = spec.start_xyz, spec.goal_xyz
    what = (f"reachable, shortest path {truth.shortest_path_m:.3f} m" if truth.reachable
            else "NOT reachable")
    if truth.marginal:
        what += (f"; MARGINAL: a passage on the way is less than {MARGINAL_BAND_M * 100:.0f} cm wider than the "
                 "disc, so reached and 'unreachable' are both true verdicts here")
    print(f"{prefix}start ({s[0]:g}, {s[1]:g}) -> goal ({g[0]:g}, {g[1]:g}): {what} "
          f"(straight {truth.straight_m:.3f} m) for a disc of {truth.radius_m:.2f} m "
          f"(vehicle radius + {clearance_m:g} m clearance)")


def run(args) -> int:
    from quadbug_mj.errors import MapError
    from quadbug_mj.maps.generators import map_truth
    from quadbug_mj.maps.loading import load_map

    try:  # the endpoints judged as 'quadbug fly' judges them (inside, too near, outside the area, ...)
        spec = load_map(args.map, start_xyz=args.start, goal_xyz=args.goal, endpoints_required=True)
        truth = map_truth(spec, clearance_m=args.clearance_m)
    except (MapError, ValueError) as exc:
        raise usage(exc) from exc
    print_truth(spec, truth, args.clearance_m, prefix=f"{spec.name}: ")
    return 0



