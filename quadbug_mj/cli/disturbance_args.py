"""The command-line options of a disturbed world, without importing MuJoCo.

``quadbug fly MAP [--world NAME | --disturbances FILE.toml] [--seed N] [--wind MPS] [--wind-dir DEG]
[--turbulence LEVEL] [--ir-noise M] [--ir-dropout P] [--gps-noise M]
[--rotor-fault ROTOR FRACTION TIME]``. The file gives the whole set
(:mod:`quadbug_mj.disturbances.settings`, ``scenarios/disturbances.toml``), a named
world one of scenarios/worlds/ (calm, breezy, gusty, degraded); each option given on
the command line replaces the file's value. With none of them
the flight is the paper's calm world.
"""

from __future__ import annotations

import argparse

__all__ = ["add_disturbance_arguments", "disturbance_settings_from_args", "DISTURBANCE_DESTS",
           "DISTURBANCE_FLAGS"]

#: The parsed names these options fill (so other commands can pass them on).
DISTURBANCE_DESTS = ("world", "disturbances_file", "seed", "wind_mps", "wind_from_deg", "turbulence",
                     "ir_noise_m", "ir_dropout", "gps_noise_m", "rotor_faults")  # = settings.OPTION_NAMES
#: The flag of each parsed name: what an error names when the bad value came from the
#: command line (a value from --disturbances FILE is named by the file and its key).
DISTURBANCE_FLAGS = {"world": "--world", "disturbances_file": "--disturbances", "seed": "--seed", "wind_mps": "--wind",
                     "wind_from_deg": "--wind-dir", "turbulence": "--turbulence", "ir_noise_m": "--ir-noise",
                     "ir_dropout": "--ir-dropout", "gps_noise_m": "--gps-noise",
                     "rotor_faults": "--rotor-fault"}


def add_disturbance_arguments(p: argparse.ArgumentParser) -> None:
    """Add the disturbance options to a parser (one block; module doc)."""
    g = p.add_argument_group(
        "a real world (default: the paper's calm world, exact sensors and state)",
        "wind with measured drag and MIL-F-8785C turbulence, noisy and failing sensors, biased "
        "IMUs and late, correlated position fixes flown on an error-state Kalman estimate, "
        "rotor faults; every draw seeded from --seed. Options replace the values of --world "
        "or --disturbances.")
    g.add_argument("--world", metavar="NAME", default=None,
                   help="a named world: calm (the paper's), breezy, gusty, degraded "
                        "(scenarios/worlds/NAME.toml), or a FILE.toml")
    g.add_argument("--disturbances", metavar="FILE.toml", dest="disturbances_file",
                   help="the whole disturbance set from a TOML file (documented example: "
                        "scenarios/disturbances.toml)")
    g.add_argument("--seed", type=int, metavar="N", default=None,
                   help="seed of every random draw of the flight (default: the file's, else 0); "
                        "the same seed flies the same flight")
    g.add_argument("--wind", type=float, metavar="MPS", dest="wind_mps", default=None,
                   help="mean wind speed [m/s]; turns on aerodynamic drag")
    g.add_argument("--wind-dir", type=float, metavar="DEG", dest="wind_from_deg", default=None,
                   help="direction the wind blows FROM, degrees clockwise from north (+y): "
                        "270 = from the west, towards +x (default: 270)")
    g.add_argument("--turbulence", choices=("none", "light", "moderate", "severe", "mean_wind"), default=None,
                   help="Dryden turbulence, MIL-F-8785C low-altitude intensity: light, moderate, severe "
                        "(W20 15, 30, 45 kt) or mean_wind (W20 from --wind through the log profile; "
                        "default: none)")
    g.add_argument("--ir-noise", type=float, metavar="M", dest="ir_noise_m", default=None,
                   help="standard deviation of the infrared readings' noise [m]")
    g.add_argument("--ir-dropout", type=float, metavar="P", dest="ir_dropout", default=None,
                   help="probability that an infrared reading is lost in a period (reads nothing)")
    g.add_argument("--gps-noise", type=float, metavar="M", dest="gps_noise_m", default=None,
                   help="standard deviation of the position fix [m]; the controller and planner "
                        "then fly on a Kalman estimate (IMU + fix)")
    g.add_argument("--rotor-fault", nargs=3, action="append", metavar=("ROTOR", "FRACTION", "TIME"),
                   dest="rotor_faults", default=None,
                   help="rotor ROTOR (1-4) keeps FRACTION (0-1) of its thrust from TIME [s] on; repeatable")


def disturbance_settings_from_args(args: argparse.Namespace):
    """The :class:`~quadbug_mj.disturbances.DisturbanceSettings` of the parsed options,
    or None when none was given (ValueError naming a bad value, by its flag when the
    command line gave it): :func:`quadbug_mj.disturbances.settings.settings_from_options`
    of the options' values (commands that lack an option pass None for it)."""
    from quadbug_mj.disturbances.settings import name_option, settings_from_options

    values = {name: getattr(args, name, None) for name in DISTURBANCE_DESTS}
    try:
        return settings_from_options(**values)
    except ValueError as exc:
        given = {name: DISTURBANCE_FLAGS[name] for name, v in values.items() if v is not None}
        raise ValueError(name_option(str(exc), given)) from None
